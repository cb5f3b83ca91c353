"""cprrm: the CPRRM cable-robot simulator from Python.

Scenarios, runs with their traces as numpy arrays, parameter sweeps run in
parallel in Rust, the wrench-feasible workspace, and controllers written in
Python. Units are SI throughout (the key or column name's suffix says which).

>>> import cprrm
>>> s = cprrm.Scenario.preset("paper")
>>> s.set("controller.kp", 60)
>>> r = cprrm.simulate(s)
>>> r.trace["x"]          # numpy array [m], one value per output sample
>>> r.summary["max_position_error_m"]

Sweeps and optimisations can run their simulations on a Dask cluster
(``dask.distributed``): pass ``client=`` to :func:`sweep` or
:func:`optimize`. The scenario's TOML text and each batch of run numbers
(sweeps) or designs (optimisations) are sent to the workers; each worker
imports cprrm and runs the same Rust function as the local path, so the
results are bit for bit those of the local run. Any client works:

>>> from dask.distributed import Client, LocalCluster
>>> client = Client(LocalCluster(n_workers=2, threads_per_worker=1))  # this machine
>>> client = Client("tcp://scheduler:8786")  # a running cluster's scheduler
>>> res = cprrm.sweep(s, vary={"controller.kp": [40, 60, 80]}, client=client)
>>> opt = cprrm.optimize(s, vary=["controller.kp=10:300"],
...                      minimize="max_position_error_m", client=client)

Every worker needs the same cprrm version installed (``pip install
./crates/cprrm-py`` in the workers' environment).
"""

from ._cprrm import (
    Distribute,
    Result,
    Scenario,
    SimulationError,
    __version__,
    import_robot,
    pose,
    simulate,
    workspace,
)
from . import _cprrm


def _sweep_chunk(scenario_toml, vary, indices):
    """One Dask task of a sweep: the runs ``indices`` of the product."""
    from cprrm import _cprrm as native

    s = native.Scenario.from_toml(scenario_toml)
    return native.sweep(s, vary, threads=1, indices=indices)


def _concat_columns(parts):
    import numpy as np

    out = {}
    for key in parts[0]:
        vals = [p[key] for p in parts]
        if isinstance(vals[0], np.ndarray):
            out[key] = np.concatenate(vals)
        else:
            out[key] = [v for part in vals for v in part]
    return out


def sweep(scenario, vary, threads=None, client=None):
    """Run ``scenario`` over the product of ``vary`` (see the native
    ``cprrm._cprrm.sweep`` for the columns returned). With ``client`` (a
    ``dask.distributed.Client``) the runs are split into chunks of run
    numbers evaluated on the cluster's workers, one thread each; the
    columns are the same, bit for bit, as without."""
    if client is None:
        return _cprrm.sweep(scenario, vary, threads)
    vary = {k: list(v) for k, v in vary.items()}
    # Keys and value types are checked here, before anything is sent.
    _cprrm.sweep(scenario, vary, threads=1, indices=[])
    total = 1
    for v in vary.values():
        total *= len(v)
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    n = max(1, min(total, 4 * workers))
    chunks = [list(range(k * total // n, (k + 1) * total // n)) for k in range(n)]
    chunks = [c for c in chunks if c]
    text = scenario.to_toml()
    futures = client.map(
        _sweep_chunk, [text] * len(chunks), [vary] * len(chunks), chunks, pure=False
    )
    return _concat_columns(client.gather(futures))


def _optimize_batch(spec, items):
    """One Dask task of an optimisation: a list of (index, x) designs."""
    from cprrm import _cprrm as native

    return [native._optimize_point(*spec, i, list(x)) for i, x in items]


def optimize(
    scenario,
    vary,
    minimize=None,
    maximize=None,
    constraints=(),
    verdict="ok",
    check=False,
    budget=100,
    seed=1,
    threads=None,
    workspace_resolution=12,
    population=None,
    client=None,
):
    """Choose scenario values by CMA-ES with IPOP restarts, as ``cprrm
    optimize`` does: ``vary`` a list of ``"KEYS=LO:HI"``, ``minimize`` or
    ``maximize`` a metric or weighted sum, ``constraints`` a list of
    ``"METRIC<=VALUE"``. Returns a dict with ``history`` (columns),
    ``best`` (index), ``best_scenario``, ``restarts`` and ``ending``. With
    ``client`` (a ``dask.distributed.Client``) each generation's designs
    are evaluated on the cluster; the history is the same as without."""
    constraints = list(constraints)
    vary = list(vary)
    evaluate = None
    if client is not None:
        spec = (
            scenario.to_toml(),
            vary,
            minimize,
            maximize,
            constraints,
            verdict,
            check,
            workspace_resolution,
        )

        def evaluate(items):
            items = [(i, list(x)) for i, x in items]
            futures = client.map(_optimize_batch, [spec] * len(items), [[it] for it in items], pure=False)
            return [r for part in client.gather(futures) for r in part]

    return _cprrm.optimize(
        scenario,
        vary,
        minimize=minimize,
        maximize=maximize,
        constraints=constraints,
        verdict=verdict,
        check=check,
        budget=budget,
        seed=seed,
        threads=threads,
        workspace_resolution=workspace_resolution,
        population=population,
        evaluate=evaluate,
    )


__all__ = [
    "Distribute",
    "Result",
    "Scenario",
    "SimulationError",
    "__version__",
    "import_robot",
    "optimize",
    "pose",
    "simulate",
    "sweep",
    "workspace",
]
