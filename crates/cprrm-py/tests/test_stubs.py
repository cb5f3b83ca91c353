"""The type stubs (python/cprrm/__init__.pyi) agree with the extension:
the same public functions and classes, each function and method with the
same parameters and defaults, the same properties. Read from the stub's
syntax tree (ast) and from the extension by inspect."""

import ast
import builtins
import inspect
import pathlib

import cprrm
import cprrm._cprrm as ext

STUB = pathlib.Path(__file__).resolve().parents[1] / "python" / "cprrm" / "__init__.pyi"


def stub_tree():
    return ast.parse(STUB.read_text(), filename=str(STUB))


def ast_params(fn):
    """(name, default-as-text or None) of a stub def, without self."""
    args = fn.args
    positional = args.posonlyargs + args.args
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    out = [(a.arg, None if d is None else ast.unparse(d)) for a, d in zip(positional, defaults)]
    out += [(a.arg, None if d is None else ast.unparse(d)) for a, d in zip(args.kwonlyargs, args.kw_defaults)]
    if out and out[0][0] in ("self", "cls"):
        out = out[1:]
    return out


def runtime_params(obj):
    """(name, default-as-text or None) of an extension callable, without self."""
    sig = inspect.signature(obj)
    out = []
    for p in sig.parameters.values():
        if p.name in ("self", "$self", "cls"):
            continue
        default = None if p.default is inspect.Parameter.empty else repr(p.default)
        out.append((p.name, default))
    return out


def normalise(params):
    # ast.unparse writes strings with single quotes, as repr does.
    return [(n, None if d is None else d.replace('"', "'")) for n, d in params]


def decorators(fn):
    return {ast.unparse(d) for d in fn.decorator_list}


def stub_api():
    functions, classes = {}, {}
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            functions[node.name] = node
        elif isinstance(node, ast.ClassDef):
            classes[node.name] = node
    return functions, classes


def test_the_stub_has_the_extensions_functions_and_classes():
    functions, classes = stub_api()
    public = set(cprrm.__all__) - {"__version__"}
    runtime_functions = {n for n in public if inspect.isroutine(getattr(ext, n))}
    runtime_classes = {n for n in public if inspect.isclass(getattr(ext, n))}
    assert set(functions) == runtime_functions, "functions: stub %s, extension %s" % (sorted(functions), sorted(runtime_functions))
    assert set(classes) == runtime_classes, "classes: stub %s, extension %s" % (sorted(classes), sorted(runtime_classes))
    assert "__version__" in STUB.read_text() and isinstance(cprrm.__version__, str)


def test_every_function_has_the_extensions_parameters_and_defaults():
    functions, _ = stub_api()
    for name, node in functions.items():
        # The callable a user calls: the extension's, or the Python wrapper
        # that takes its place (sweep and optimize, for their Dask client).
        assert normalise(ast_params(node)) == normalise(runtime_params(getattr(cprrm, name))), name


def test_every_class_has_the_extensions_methods_and_properties():
    _, classes = stub_api()
    for name, node in classes.items():
        cls = getattr(ext, name)
        if issubclass(cls, BaseException):
            # An exception: its attributes are set per instance; its bases agree.
            for base in node.bases:
                assert issubclass(cls, getattr(builtins, ast.unparse(base))), name
            continue
        stub_members = {f.name: f for f in node.body if isinstance(f, ast.FunctionDef) and not f.name.startswith("_")}
        runtime_members = {n: v for n, v in vars(cls).items() if not n.startswith("_")}
        assert set(stub_members) == set(runtime_members), "%s: stub %s, extension %s" % (name, sorted(stub_members), sorted(runtime_members))
        for member, fn in stub_members.items():
            raw = runtime_members[member]
            is_property = type(raw).__name__ == "getset_descriptor" or isinstance(raw, property)
            assert ("property" in decorators(fn)) == is_property, "%s.%s: property in one, not the other" % (name, member)
            if is_property:
                continue
            is_static = isinstance(inspect.getattr_static(cls, member), staticmethod) or type(raw).__name__ == "builtin_function_or_method"
            assert ("staticmethod" in decorators(fn)) == is_static, "%s.%s: staticmethod in one, not the other" % (name, member)
            assert normalise(ast_params(fn)) == normalise(runtime_params(getattr(cls, member))), "%s.%s" % (name, member)


def test_the_stub_names_only_presets_and_files_that_exist():
    text = STUB.read_text()
    root = STUB.parents[4]
    if "docs/scenario.md" in text:
        assert (root / "docs" / "scenario.md").is_file()
    for name in ("paper", "camera4", "ipanema1"):
        cprrm.Scenario.preset(name)
        assert '"%s"' % name in text, "the stub's Scenario.preset does not list %s" % name
