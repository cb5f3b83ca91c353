//! Python bindings of cprrm: the extension module `cprrm._cprrm`, re-exported
//! by the Python package `cprrm` (`python/cprrm/__init__.py`, with type
//! stubs in `__init__.pyi`).
//!
//! - [`PyScenario`] (`cprrm.Scenario`): presets, files, TOML text, `set`.
//! - [`simulate`]: one run, its trace as numpy arrays ([`PyRunResult`],
//!   `cprrm.Result`), optionally with a controller written in Python
//!   (`PyController`, run as a sampled-data controller).
//! - [`sweep`]: parameter sweeps in parallel, the GIL released.
//! - [`workspace`] and [`pose`]: the wrench-feasible volume (and the
//!   workspace metrics on a grid), and the statics and kinematics of one
//!   carrier position.
//! - [`import_robot`]: a scenario from a WireX or CASPR robot file.
//!
//! Errors never cross the FFI boundary as panics: a panic in the library is
//! caught and raised as `RuntimeError`; scenario errors are `ValueError`s
//! with the CLI's one-line message; a failed run is `cprrm.SimulationError`.

// The doc comments of the functions and classes are their Python
// docstrings, which write units as `[m]`, `[s]`, `[N]`: rustdoc would take
// those for links, and escaping them would put backslashes into `help()`.
#![allow(rustdoc::broken_intra_doc_links)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use cprrm::control::{self as ctl, ControlContext, ControlOutput, Controller};
use cprrm::geometry::CableJacobian;
use cprrm::sim::{self, Column, ColumnRecorder, ColumnValues, Observer, RunOutput, Summary, Trace};
use cprrm::task::{PointMass, RigidBody};
use cprrm::tension::{self, Method, TensionLimits};
use cprrm::workspace::{self as ws, FeasibilitySpec};
use cprrm_plot::figures::{self, Format, RobotSketch, Run};
use cprrm_scenario::optimize as opt;
use cprrm_scenario::sweep::{Axis, Plan, METRIC_COLUMNS};
use cprrm_scenario::Scenario;
use nalgebra::{DVector, Vector3};
use numpy::{PyArray1, PyArray2, PyFixedUnicode, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyImportError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyList, PyString, PyTuple};

create_exception!(
    cprrm,
    SimulationError,
    pyo3::exceptions::PyRuntimeError,
    "A run that stopped on an error (numerical failure, a cable leaving its drum, ...). `.trace` holds the partial trace (a dict of numpy arrays, as `Result.trace`) and `.summary` the summary dict, up to where the run stopped."
);

/// Output samples between two checks for Ctrl-C (`py.check_signals()`).
const SIGNAL_CHECK_EVERY: u64 = 100;

/// A `ValueError` with the one-line message of a scenario error.
fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The message of a caught panic.
fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Run `f` with the GIL released, turning a panic into a `RuntimeError`.
fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|p| {
            PyRuntimeError::new_err(format!(
                "internal error in cprrm (a panic, please report it): {}",
                panic_message(&*p)
            ))
        })
}

// ---------------------------------------------------------------------------
// Python values as TOML value text
// ---------------------------------------------------------------------------

/// A Python value as the TOML value text of [`Scenario::set`]: bool, int,
/// float (`nan`, `inf` included), str (quoted, so a string for a number is
/// the scenario's type error), or a list/tuple/numpy array of these.
fn toml_text(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.is_truthy()? { "true" } else { "false" }.into());
    }
    if let Ok(s) = v.cast::<PyString>() {
        let s = s.to_cow()?;
        // A JSON string is a TOML basic string.
        return serde_json::to_string(&*s).map_err(|e| PyValueError::new_err(e.to_string()));
    }
    if v.is_instance_of::<PyList>()
        || v.is_instance_of::<PyTuple>()
        || v.hasattr("tolist")? && v.hasattr("ndim")? && v.getattr("ndim")?.extract::<usize>()? > 0
    {
        let items = if v.hasattr("tolist")? && !v.is_instance_of::<PyList>() {
            v.call_method0("tolist")?
        } else {
            v.clone()
        };
        let mut parts = Vec::new();
        for item in items.try_iter()? {
            parts.push(toml_text(&item?)?);
        }
        return Ok(format!("[{}]", parts.join(", ")));
    }
    let is_float = v.is_instance_of::<pyo3::types::PyFloat>();
    if !is_float {
        if let Ok(i) = v.extract::<i64>() {
            return Ok(i.to_string());
        }
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(if x.is_nan() {
            "nan".into()
        } else if x.is_infinite() {
            if x > 0.0 { "inf" } else { "-inf" }.into()
        } else {
            // Debug keeps the shortest round trip and a `.0` or exponent,
            // both valid TOML floats.
            format!("{x:?}")
        });
    }
    Err(PyTypeError::new_err(format!(
        "cannot use a value of type {} for a scenario key: give an int, float, str, bool or a list of them",
        v.get_type().name()?
    )))
}

// ---------------------------------------------------------------------------
// Scenario
// ---------------------------------------------------------------------------

/// A scenario: robot, winches, motors, controller, trajectory and simulation
/// settings, as in a scenario TOML file (see `docs/scenario.md`).
#[pyclass(name = "Scenario", module = "cprrm")]
#[derive(Clone)]
pub struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// A built-in preset: `"paper"` (the paper's 3-cable case study) or
    /// `"camera4"` (a 4-cable camera robot). An unknown name raises
    /// ValueError listing the presets.
    #[staticmethod]
    fn preset(name: &str) -> PyResult<Self> {
        let (inner, _) = Scenario::preset(name).map_err(value_error)?;
        Ok(Self { inner })
    }

    /// Read a scenario TOML file. Errors (unreadable file, bad TOML, unknown
    /// key) raise ValueError naming the file and line.
    #[staticmethod]
    fn from_file(path: std::path::PathBuf) -> PyResult<Self> {
        let inner = Scenario::from_file(path).map_err(value_error)?;
        Ok(Self { inner })
    }

    /// Parse a scenario from TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        let inner = Scenario::from_toml_str(text).map_err(value_error)?;
        Ok(Self { inner })
    }

    /// Set one value by its dotted key, as `cprrm simulate --set key=value`:
    /// `s.set("controller.kp", 60)`, `s.set("winch[2].r0_m", 0.02)`,
    /// `s.set("trajectory.end_m", [0.4, 0.3, -0.2])`,
    /// `s.set("model.formulation", "paper")`. Values in SI units (the key's
    /// suffix names it). An unknown key or a value of the wrong type raises
    /// ValueError with the CLI's message; the scenario is then unchanged.
    /// Ranges are checked when the scenario is run.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let text = toml_text(value)?;
        self.inner.set(key, &text).map_err(value_error)
    }

    /// Check every value (as a run does) without running: raises ValueError
    /// on the first problem.
    fn validate(&self) -> PyResult<()> {
        self.inner.build().map(|_| ()).map_err(value_error)
    }

    /// The scenario as TOML text (no comments); `Scenario.from_toml` reads
    /// it back unchanged.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// A copy (`set` on it leaves this one unchanged).
    fn copy(&self) -> Self {
        self.clone()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Number of cables.
    #[getter]
    fn n_cables(&self) -> usize {
        self.inner.n_cables()
    }

    fn __repr__(&self) -> String {
        format!(
            "cprrm.Scenario(name={:?}, n_cables={})",
            self.inner.name,
            self.inner.n_cables()
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

// ---------------------------------------------------------------------------
// Python values of Rust results
// ---------------------------------------------------------------------------

/// A serializable value as a Python object, through the json module.
fn to_py_json<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// Characters of a region name in the trace's numpy str arrays (`smvar`,
/// the longest).
const REGION_CHARS: usize = 5;

/// A region name as a numpy str element.
fn region_char(name: &str) -> PyResult<PyFixedUnicode<REGION_CHARS>> {
    let mut out = [0u32; REGION_CHARS];
    if name.chars().count() > REGION_CHARS {
        return Err(PyRuntimeError::new_err(format!(
            "region name `{name}` is longer than {REGION_CHARS} characters"
        )));
    }
    for (o, c) in out.iter_mut().zip(name.chars()) {
        *o = c as u32;
    }
    Ok(PyFixedUnicode(out))
}

/// The trace as a dict of columns, named as in `trace.csv`: numpy float64
/// arrays, and numpy str arrays for the regions. The arrays take the
/// columns' memory over, without a copy.
fn trace_dict(py: Python<'_>, columns: Vec<Column>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for c in columns {
        match c.values {
            ColumnValues::Numbers(v) => d.set_item(c.name, PyArray1::from_vec(py, v))?,
            ColumnValues::Names(v) => {
                // Few distinct names: convert each once.
                let mut seen: Vec<(&'static str, PyFixedUnicode<REGION_CHARS>)> = Vec::new();
                let mut out = Vec::with_capacity(v.len());
                for s in v {
                    let u = match seen.iter().find(|(n, _)| *n == s) {
                        Some((_, u)) => *u,
                        None => {
                            let u = region_char(s)?;
                            seen.push((s, u));
                            u
                        }
                    };
                    out.push(u);
                }
                d.set_item(c.name, PyArray1::from_vec(py, out))?
            }
        }
    }
    Ok(d)
}

/// The Rust trace of a trace dict made by [`trace_dict`] (as the user may
/// have changed it: the arrays must keep their names, lengths and types).
fn trace_of_dict(d: &Bound<'_, PyDict>, n: usize, platform: bool) -> PyResult<Trace> {
    let mut columns = Vec::new();
    for (name, unit) in Trace::column_names_of(n, platform) {
        let item = d.get_item(&name)?.ok_or_else(|| {
            PyValueError::new_err(format!("the trace has no column `{name}` any more"))
        })?;
        let values = if name.starts_with("region") {
            let a: PyReadonlyArray1<'_, PyFixedUnicode<REGION_CHARS>> =
                item.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "trace column `{name}` must stay a numpy array of dtype <U{REGION_CHARS}"
                    ))
                })?;
            let names = a
                .as_array()
                .iter()
                .map(|u| match u.to_string().as_str() {
                    "con" => Ok("con"),
                    "smvar" => Ok("smvar"),
                    other => Err(PyValueError::new_err(format!(
                        "trace column `{name}`: `{other}` is not con or smvar"
                    ))),
                })
                .collect::<PyResult<Vec<&'static str>>>()?;
            ColumnValues::Names(names)
        } else {
            let a: PyReadonlyArray1<'_, f64> = item.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "trace column `{name}` must stay a 1-D numpy float64 array"
                ))
            })?;
            ColumnValues::Numbers(a.as_array().to_vec())
        };
        columns.push(Column { name, unit, values });
    }
    Trace::from_columns(&columns).map_err(|e| PyValueError::new_err(format!("the trace: {e}")))
}

/// Units of the trace columns, name -> unit.
fn units_dict<'py>(py: Python<'py>, n: usize, platform: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, unit) in Trace::column_names_of(n, platform) {
        d.set_item(name, unit)?;
    }
    Ok(d)
}

// ---------------------------------------------------------------------------
// Results
// ---------------------------------------------------------------------------

/// The result of `cprrm.simulate`: the trace, its units, the summary,
/// figures.
#[pyclass(name = "Result", module = "cprrm", frozen)]
pub struct PyRunResult {
    n_cables: usize,
    /// Whether the robot is a 6-DOF platform (the trace has orientation
    /// columns).
    platform: bool,
    n_samples: usize,
    summary: Summary,
    sketch: RobotSketch,
    label: String,
    elapsed_s: f64,
    controller_calls: u64,
    trace_py: Py<PyDict>,
    summary_py: Py<PyAny>,
}

#[pymethods]
impl PyRunResult {
    /// The trace: a dict of numpy arrays, one per `trace.csv` column (`t`
    /// [s], `x` [m], ..., `T1` [N], ..., `region1`), in SI units (see
    /// `units`), one value per output sample.
    #[getter]
    fn trace(&self, py: Python<'_>) -> Py<PyDict> {
        self.trace_py.clone_ref(py)
    }

    /// Unit of each trace column: name -> SI unit (`s`, `m`, `m/s`, `rad`,
    /// `rad/s`, `V`, `A`, `N m`, `N`, `-`).
    #[getter]
    fn units<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        units_dict(py, self.n_cables, self.platform)
    }

    /// The summary as a dict (the CLI's `summary.json`): tracking errors [m,
    /// rad], voltages [V], tensions [N], regions, integrator statistics.
    #[getter]
    fn summary(&self, py: Python<'_>) -> Py<PyAny> {
        self.summary_py.clone_ref(py)
    }

    /// The summary in words, as `cprrm simulate` prints it.
    fn summary_text(&self) -> String {
        self.summary.to_string()
    }

    /// Wall time of the simulation in Rust [s] (without building the
    /// Python objects).
    #[getter]
    fn elapsed_s(&self) -> f64 {
        self.elapsed_s
    }

    /// Number of calls of the Python controller (0 without one).
    #[getter]
    fn controller_calls(&self) -> u64 {
        self.controller_calls
    }

    /// The trace as CSV text, byte for byte the CLI's `trace.csv` (from
    /// `.trace` as it is now).
    fn to_csv(&self, py: Python<'_>) -> PyResult<String> {
        let trace = self.rust_trace(py)?;
        Ok(cprrm_plot::output::trace_csv(&trace))
    }

    /// The trace as a pandas DataFrame (needs pandas).
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let pd = py.import("pandas").map_err(|_| {
            PyImportError::new_err(
                "Result.to_pandas() needs pandas (pip install pandas); without it, Result.trace is a dict of numpy arrays",
            )
        })?;
        pd.call_method1("DataFrame", (self.trace_py.bind(py),))
    }

    /// Figures 3-19 of the run (the CLI's figures): a dict stem -> bytes,
    /// e.g. `"fig03_speed"` -> SVG text (`format="svg"`, UTF-8) or PNG
    /// image (`format="png"`).
    #[pyo3(signature = (format = "svg"))]
    fn figures<'py>(&self, py: Python<'py>, format: &str) -> PyResult<Bound<'py, PyDict>> {
        let fmt = Format::parse(format).map_err(value_error)?;
        let trace = self.rust_trace(py)?;
        let figs = detached(py, || {
            figures::render_run_figures(
                &[Run {
                    label: &self.label,
                    trace: &trace,
                }],
                &self.sketch,
                fmt,
            )
        })?
        .map_err(|e| PyRuntimeError::new_err(format!("{e:#}")))?;
        let d = PyDict::new(py);
        for (stem, bytes) in figs {
            d.set_item(stem, PyBytes::new(py, &bytes))?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "cprrm.Result({:?}, {} samples to t = {} s, max |p_ref - p| = {:.4} mm)",
            self.label,
            self.n_samples,
            self.summary.t_reached_s,
            self.summary.max_position_error_m * 1e3
        )
    }
}

impl PyRunResult {
    /// The Rust trace of `.trace` (for the CSV and the figures).
    fn rust_trace(&self, py: Python<'_>) -> PyResult<Trace> {
        trace_of_dict(self.trace_py.bind(py), self.n_cables, self.platform)
    }
}

// ---------------------------------------------------------------------------
// A controller written in Python
// ---------------------------------------------------------------------------

/// What a Python controller and the run's watcher share.
#[derive(Default)]
struct Abort {
    /// Set when the run must stop (an error in the controller, Ctrl-C).
    flag: AtomicBool,
    /// The Python error that stopped it.
    error: Mutex<Option<PyErr>>,
}

impl Abort {
    /// Keep the first error and ask the run to stop.
    fn fail(&self, e: PyErr) {
        if let Ok(mut slot) = self.error.lock() {
            if slot.is_none() {
                *slot = Some(e);
            }
        }
        self.flag.store(true, Ordering::SeqCst);
    }

    fn take(&self) -> Option<PyErr> {
        self.error.lock().ok().and_then(|mut s| s.take())
    }
}

/// A controller `f(t, measured, reference) -> voltages` written in Python,
/// called (with the GIL) at each control instant of a sampled-data run.
/// An exception in `f`, or a result of the wrong length, is kept and stops
/// the run (the voltages are then 0 until it stops, at the next output
/// sample), and `simulate` raises it.
struct PyController {
    func: Py<PyAny>,
    abort: Arc<Abort>,
    calls: AtomicU64,
    /// The scenario's tension limits, for `measured["distribute"]`.
    limits: TensionLimits,
    /// The scenario's `controller.tension_method` (`unique` for a square
    /// structure matrix), for `measured["distribute"]`.
    method: Method,
}

/// The structure matrix of one estimate, in its task space's dimension.
#[derive(Clone)]
enum Jacobian {
    Point(CableJacobian<3>),
    Platform(CableJacobian<6>),
}

/// `measured["distribute"]`: `distribute(w) -> tensions`, the tension
/// distribution of the wrench `w` the cables must exert on the carrier
/// ([N] for a point mass, [N, N, N, N m, N m, N m] for a platform) at the
/// estimated pose, with the scenario's method and limits.
#[pyclass(name = "Distribute", module = "cprrm", frozen)]
struct PyDistribute {
    a: Jacobian,
    limits: TensionLimits,
    method: Method,
}

#[pymethods]
impl PyDistribute {
    /// Tensions [N], one per cable, with `structure_matrix.T @ T = w`
    /// within the limits; ValueError naming the reason where no such
    /// tensions exist (outside the wrench-feasible set, or a singular
    /// structure matrix).
    fn __call__<'py>(&self, py: Python<'py>, w: Vec<f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let k = match &self.a {
            Jacobian::Point(_) => 3,
            Jacobian::Platform(_) => 6,
        };
        if w.len() != k || w.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "the wrench must be {k} finite values (N{}), got {w:?}",
                if k == 6 { " and N m" } else { "" }
            )));
        }
        // The library's A is d rho / dx: the cables' wrench is -A^T T = w.
        let d = match &self.a {
            Jacobian::Point(a) => tension::distribute(
                a,
                &nalgebra::SVector::<f64, 3>::from_column_slice(&w),
                &self.limits,
                &self.method,
            ),
            Jacobian::Platform(a) => tension::distribute(
                a,
                &nalgebra::SVector::<f64, 6>::from_column_slice(&w),
                &self.limits,
                &self.method,
            ),
        }
        .map_err(value_error)?;
        if !d.feasible {
            return Err(PyValueError::new_err(format!(
                "the wrench {w:?} is not feasible within the tension limits at the estimated pose (tension margin {:.6} N)",
                d.margin_n
            )));
        }
        Ok(PyArray1::from_slice(py, d.tensions.as_slice()))
    }
}

/// Rows of `-a` (the structure matrix, cables' wrench `= S^T T`) as lists.
fn structure_rows<const K: usize>(a: &CableJacobian<K>) -> Vec<Vec<f64>> {
    (0..a.nrows())
        .map(|i| (0..K).map(|j| -a[(i, j)]).collect())
        .collect()
}

impl PyController {
    /// `measured`'s estimate entries: the pose and twist by forward
    /// kinematics of the measured angles, the structure matrix there and
    /// the tension distribution (`cprrm::control::estimate`, as computed
    /// torque uses them).
    fn estimate_into(
        &self,
        py: Python<'_>,
        ctx: &ControlContext,
        measured: &Bound<'_, PyDict>,
    ) -> PyResult<()> {
        let (pose, xdot, rows, a) = match ctx.platform {
            None => {
                let e = ctl::estimate::<PointMass, 3>(ctx);
                let rows = structure_rows(&e.structure_matrix);
                (
                    e.pose,
                    e.xdot.as_slice().to_vec(),
                    rows,
                    Jacobian::Point(e.structure_matrix),
                )
            }
            Some(_) => {
                let e = ctl::estimate::<RigidBody, 6>(ctx);
                let rows = structure_rows(&e.structure_matrix);
                (
                    e.pose,
                    e.xdot.as_slice().to_vec(),
                    rows,
                    Jacobian::Platform(e.structure_matrix),
                )
            }
        };
        measured.set_item("p", PyArray1::from_slice(py, pose.position_m.as_slice()))?;
        measured.set_item("pdot", PyArray1::from_slice(py, &xdot[..3]))?;
        if xdot.len() == 6 {
            measured.set_item("orientation", PyArray1::from_slice(py, &pose.angles_rad()))?;
            measured.set_item("omega", PyArray1::from_slice(py, &xdot[3..]))?;
        }
        measured.set_item(
            "structure_matrix",
            PyArray2::from_vec2(py, &rows).map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
        )?;
        let n = ctx.theta.len();
        let method = ctl::method_for(n, xdot.len(), &self.method).clone();
        measured.set_item(
            "distribute",
            Py::new(
                py,
                PyDistribute {
                    a,
                    limits: self.limits.clone(),
                    method,
                },
            )?,
        )?;
        Ok(())
    }

    fn call(&self, ctx: &ControlContext, out: &mut ControlOutput) -> PyResult<()> {
        Python::attach(|py| {
            let n = ctx.theta.len();
            let measured = PyDict::new(py);
            measured.set_item("theta", PyArray1::from_slice(py, ctx.theta))?;
            measured.set_item("thetadot", PyArray1::from_slice(py, ctx.thetadot))?;
            self.estimate_into(py, ctx, &measured)?;
            let r = &ctx.reference;
            let reference = PyDict::new(py);
            reference.set_item("p", PyArray1::from_slice(py, r.p.as_slice()))?;
            reference.set_item("pdot", PyArray1::from_slice(py, r.pdot.as_slice()))?;
            reference.set_item("pddot", PyArray1::from_slice(py, r.pddot.as_slice()))?;
            reference.set_item("theta", PyArray1::from_slice(py, r.theta))?;
            reference.set_item("thetadot", PyArray1::from_slice(py, r.thetadot))?;
            reference.set_item("thetaddot", PyArray1::from_slice(py, r.thetaddot))?;
            let result = self.func.bind(py).call1((ctx.t, measured, reference))?;
            let u: Vec<f64> = result.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "the controller must return {n} voltages [V] (a sequence of floats, one per cable), got {}",
                    result.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                ))
            })?;
            if u.len() != n {
                return Err(PyValueError::new_err(format!(
                    "the controller returned {} voltages, expected {n} (one per cable)",
                    u.len()
                )));
            }
            out.u.copy_from_slice(&u);
            Ok(())
        })
    }
}

impl Controller for PyController {
    fn n_states(&self, _n: usize) -> usize {
        0
    }

    fn output(&self, ctx: &ControlContext, _z: &[f64], out: &mut ControlOutput) {
        out.u.iter_mut().for_each(|u| *u = 0.0);
        out.saturated.iter_mut().for_each(|s| *s = false);
        if self.abort.flag.load(Ordering::SeqCst) {
            return;
        }
        self.calls.fetch_add(1, Ordering::Relaxed);
        if let Err(e) = self.call(ctx, out) {
            out.u.iter_mut().for_each(|u| *u = 0.0);
            self.abort.fail(e);
        }
    }

    fn name(&self) -> &'static str {
        "python"
    }
}

/// Watches a run: Ctrl-C every [`SIGNAL_CHECK_EVERY`] output samples, and
/// the abort flag after every sample.
struct Watch {
    abort: Arc<Abort>,
    samples: u64,
}

impl Observer for Watch {
    fn progress(&mut self, _t: f64) {
        self.samples += 1;
        if self.samples % SIGNAL_CHECK_EVERY == 0 {
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.abort.fail(e);
            }
        }
    }

    fn keep_going(&self) -> bool {
        !self.abort.flag.load(Ordering::SeqCst)
    }
}

// ---------------------------------------------------------------------------
// simulate
// ---------------------------------------------------------------------------

/// Run a scenario and return its `Result`.
///
/// With `controller`, a function `f(t, measured, reference) -> voltages`
/// replaces the scenario's controller: `t` [s]; `measured` a dict with
/// `theta` [rad] and `thetadot` [rad/s] (numpy arrays, one value per
/// cable), and what the controller can estimate from them: `p` [m] and
/// `pdot` [m/s] (forward kinematics of the measured angles, least squares
/// for more cables than degrees of freedom), for a 6-DOF platform also
/// `orientation` (a, b, c) [rad] (R = Rx(a) Ry(b) Rz(c)) and `omega`
/// [rad/s] (world frame), `structure_matrix` (n x 3 or n x 6: the cables'
/// wrench on the carrier is `structure_matrix.T @ T`) at that pose, and
/// `distribute`, a function `distribute(w) -> T` that shares the wrench
/// `w` the cables must exert out as tensions [N] within the scenario's
/// limits by its `controller.tension_method`; `reference` a dict with `p` [m], `pdot` [m/s], `pddot` [m/s^2]
/// (3 each) and `theta` [rad], `thetadot` [rad/s], `thetaddot` [rad/s^2]
/// (per cable); it returns the motor voltages [V], one per cable (not
/// clamped: clamp them yourself). It runs as a sampled-data controller at
/// the scenario's `controller.period_s` [s] (required), with the scenario's
/// encoder, voltage resolution and delay.
///
/// Raises ValueError for a bad scenario, `cprrm.SimulationError` (with
/// `.trace` and `.summary`) for a run that stopped on an error, the
/// controller's own exception if it raised, and KeyboardInterrupt on Ctrl-C.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None))]
fn simulate(
    py: Python<'_>,
    scenario: &PyScenario,
    controller: Option<Py<PyAny>>,
) -> PyResult<PyRunResult> {
    let sc = &scenario.inner;
    let mut model = sc.build().map_err(value_error)?;
    let abort = Arc::new(Abort::default());
    let py_ctrl = match controller {
        None => None,
        Some(f) => {
            if !f.bind(py).is_callable() {
                return Err(PyTypeError::new_err(
                    "controller must be a function f(t, measured, reference) -> voltages",
                ));
            }
            if model.sampling.is_none() {
                return Err(PyValueError::new_err(
                    "a Python controller runs as a sampled-data controller: set controller.period_s (e.g. s.set(\"controller.period_s\", 0.001))",
                ));
            }
            let limits = sc.tension_limits().map_err(value_error)?;
            let c = Arc::new(PyController {
                func: f,
                abort: abort.clone(),
                calls: AtomicU64::new(0),
                limits: TensionLimits::new(
                    limits.iter().map(|l| l.0).collect::<Vec<_>>().into(),
                    limits.iter().map(|l| l.1).collect::<Vec<_>>().into(),
                )
                .map_err(value_error)?,
                method: sc.controller.tension_method.method(),
            });
            model.controller = c.clone();
            Some(c)
        }
    };
    let (out, columns, elapsed_s) = {
        let model = &model;
        let abort = abort.clone();
        detached(py, move || {
            let start = Instant::now();
            // The trace recorded as columns, handed to numpy as they are.
            let mut observer = (
                Watch { abort, samples: 0 },
                ColumnRecorder::for_model(model),
            );
            let out: RunOutput = sim::run_observed(model, None, &mut observer);
            (out, observer.1, start.elapsed().as_secs_f64())
        })?
    };
    if let Some(e) = abort.take() {
        return Err(e);
    }
    let n_samples = columns.len();
    let trace_py = trace_dict(py, columns.into_columns())?;
    let summary_py = to_py_json(py, &out.summary)?;
    if let Some(e) = &out.error {
        let err = SimulationError::new_err(format!(
            "{e} (at t = {:.4} s; the partial trace is in .trace)",
            out.summary.t_reached_s
        ));
        let v = err.value(py);
        v.setattr("trace", trace_py)?;
        v.setattr("summary", summary_py)?;
        return Err(err);
    }
    Ok(PyRunResult {
        sketch: RobotSketch::of(&model),
        label: sc.name.clone(),
        elapsed_s,
        controller_calls: py_ctrl.map_or(0, |c| c.calls.load(Ordering::Relaxed)),
        n_cables: model.n_cables(),
        platform: model.platform.is_some(),
        n_samples,
        summary: out.summary,
        trace_py: trace_py.unbind(),
        summary_py: summary_py.unbind(),
    })
}

// ---------------------------------------------------------------------------
// sweep
// ---------------------------------------------------------------------------

/// Run `scenario` over the Cartesian product of `vary` (a dict key -> list
/// of values, e.g. `{"controller.kp": [40, 60, 80]}`; the last key varies
/// fastest), in parallel in Rust on `threads` threads (default: all cores)
/// with the GIL released, as `cprrm sweep` does.
///
/// Returns a dict of columns, one entry per run: `index`, each varied key
/// (the values given), then the metrics `completed`, `verdict` (`ok`,
/// `warnings` or `failed`), `t_reached_s` [s], `max_position_error_m` [m],
/// `max_theta_error_rad` [rad], `max_abs_voltage_v` [V], `time_saturated_s`
/// [s] (the longest a motor sat on the voltage clamp), `min_tension_n` [N],
/// `time_negative_or_slack_s` [s], `region_switches`, `rhs_evals` (numpy
/// arrays; NaN for a run that did not start), `verdict_reasons` (a list of
/// str per run) and `error` (None or the message). A run that fails does not
/// stop the sweep; a misspelt key or a value of the wrong type raises
/// ValueError before any run. A sweep runs to its end: Ctrl-C during it
/// raises KeyboardInterrupt once it returns.
///
/// `indices` (run numbers of the product) runs only those runs, in the order
/// given: the unit of work the Python `cprrm.sweep(..., client=...)` sends
/// to each Dask worker. Each run is the same bit for bit whichever process
/// runs it and with which others.
#[pyfunction]
#[pyo3(signature = (scenario, vary, threads = None, indices = None))]
fn sweep<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    vary: &Bound<'py, PyDict>,
    threads: Option<usize>,
    indices: Option<Vec<usize>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut axes = Vec::new();
    let mut originals: Vec<Vec<Bound<'py, PyAny>>> = Vec::new();
    for (k, vs) in vary.iter() {
        let key: String = k
            .extract()
            .map_err(|_| PyTypeError::new_err("vary keys must be scenario keys (str)"))?;
        let items: Vec<Bound<'py, PyAny>> = vs
            .try_iter()
            .map_err(|_| PyTypeError::new_err(format!("vary[{key:?}] must be a list of values")))?
            .collect::<PyResult<_>>()?;
        let values = items.iter().map(toml_text).collect::<PyResult<Vec<_>>>()?;
        let numeric: Option<Vec<f64>> = items
            .iter()
            .map(|v| {
                (!v.is_instance_of::<PyBool>() && !v.is_instance_of::<PyString>())
                    .then(|| v.extract::<f64>().ok())
                    .flatten()
            })
            .collect();
        axes.push(Axis {
            key,
            values,
            numeric,
        });
        originals.push(items);
    }
    let base = &scenario.inner;
    let plan = Plan::new(base, axes).map_err(value_error)?;
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads must be >= 1 (or None for all cores)",
        ));
    }
    if let Some(bad) = indices.iter().flatten().find(|&&i| i >= plan.total) {
        return Err(PyValueError::new_err(format!(
            "indices: run {bad} is outside the sweep's {} runs",
            plan.total
        )));
    }
    let rows = {
        let plan = &plan;
        detached(
            py,
            move || -> Result<Vec<cprrm_scenario::sweep::Row>, String> {
                let all: Vec<usize> = indices.unwrap_or_else(|| (0..plan.total).collect());
                let go = || {
                    cprrm_scenario::sweep::run_sweep(base, plan, &all, false, &|_| {})
                        .into_iter()
                        .map(|(row, _)| row)
                        .collect::<Vec<_>>()
                };
                match threads {
                    None => Ok(go()),
                    Some(t) => rayon::ThreadPoolBuilder::new()
                        .num_threads(t)
                        .build()
                        .map(|pool| pool.install(go))
                        .map_err(|e| e.to_string()),
                }
            },
        )?
        .map_err(PyRuntimeError::new_err)?
    };
    let out = PyDict::new(py);
    out.set_item("index", rows.iter().map(|r| r.index).collect::<Vec<_>>())?;
    for (a, axis) in plan.axes.iter().enumerate() {
        let col = PyList::empty(py);
        for r in &rows {
            col.append(&originals[a][plan.coords(r.index)[a]])?;
        }
        out.set_item(&axis.key, col)?;
    }
    let metric = |f: &dyn Fn(&cprrm_scenario::sweep::Metrics) -> f64| -> Vec<f64> {
        rows.iter()
            .map(|r| r.metrics.as_ref().map_or(f64::NAN, f))
            .collect()
    };
    for name in METRIC_COLUMNS {
        match name {
            "completed" => {
                out.set_item(name, rows.iter().map(|r| r.completed()).collect::<Vec<_>>())?
            }
            "error" => out.set_item(
                name,
                rows.iter().map(|r| r.error.clone()).collect::<Vec<_>>(),
            )?,
            "verdict" => out.set_item(
                name,
                rows.iter()
                    .map(|r| r.verdict().as_str())
                    .collect::<Vec<_>>(),
            )?,
            "verdict_reasons" => out.set_item(
                name,
                rows.iter().map(|r| r.verdict_reasons()).collect::<Vec<_>>(),
            )?,
            _ => {
                let v = metric(&|m| match name {
                    "t_reached_s" => m.t_reached_s,
                    "max_position_error_m" => m.max_position_error_m,
                    "max_theta_error_rad" => m.max_theta_error_rad,
                    "max_abs_voltage_v" => m.max_abs_voltage_v,
                    "time_saturated_s" => m.time_saturated_s,
                    "min_tension_n" => m.min_tension_n,
                    "time_negative_or_slack_s" => m.time_negative_or_slack_s,
                    "region_switches" => m.region_switches as f64,
                    "rhs_evals" => m.rhs_evals as f64,
                    _ => f64::NAN,
                });
                out.set_item(name, PyArray1::from_vec(py, v))?;
            }
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// optimize
// ---------------------------------------------------------------------------

/// The problem of `cprrm.optimize`'s arguments (the CLI's vocabulary).
#[allow(clippy::too_many_arguments)]
fn optimize_problem(
    base: Scenario,
    vary: &[String],
    minimize: Option<&str>,
    maximize: Option<&str>,
    constraints: &[String],
    verdict: &str,
    check: bool,
    workspace_resolution: usize,
) -> PyResult<opt::Problem> {
    let vars = vary
        .iter()
        .map(|t| opt::Variable::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(value_error)?;
    let objective = match (minimize, maximize) {
        (Some(t), None) => opt::Objective::parse(opt::Sense::Minimize, t),
        (None, Some(t)) => opt::Objective::parse(opt::Sense::Maximize, t),
        _ => return Err(PyValueError::new_err("give one of minimize= or maximize=")),
    }
    .map_err(value_error)?;
    let constraints = constraints
        .iter()
        .map(|t| opt::Constraint::parse(t))
        .collect::<Result<Vec<_>, _>>()
        .map_err(value_error)?;
    let verdict = match verdict {
        "ok" => Some(sim::Verdict::Ok),
        "warnings" => Some(sim::Verdict::Warnings),
        "failed" => Some(sim::Verdict::Failed),
        "none" => None,
        other => {
            return Err(PyValueError::new_err(format!(
                "verdict must be ok, warnings, failed or none, got {other:?}"
            )))
        }
    };
    opt::Problem::new(
        base,
        vars,
        objective,
        constraints,
        verdict,
        check,
        workspace_resolution,
    )
    .map_err(value_error)
}

/// One evaluation of an optimisation, as a record string (the unit of
/// work of `cprrm.optimize(..., client=...)` on a Dask worker): the problem
/// from the scenario TOML and the options, the design `x` as evaluation
/// `index`. The same Rust function as the local path.
#[pyfunction]
#[pyo3(signature = (scenario_toml, vary, minimize, maximize, constraints, verdict, check, workspace_resolution, index, x))]
#[allow(clippy::too_many_arguments)]
fn _optimize_point(
    py: Python<'_>,
    scenario_toml: &str,
    vary: Vec<String>,
    minimize: Option<String>,
    maximize: Option<String>,
    constraints: Vec<String>,
    verdict: &str,
    check: bool,
    workspace_resolution: usize,
    index: usize,
    x: Vec<f64>,
) -> PyResult<String> {
    let base = Scenario::from_toml_str(scenario_toml).map_err(value_error)?;
    let problem = optimize_problem(
        base,
        &vary,
        minimize.as_deref(),
        maximize.as_deref(),
        &constraints,
        verdict,
        check,
        workspace_resolution,
    )?;
    if x.len() != problem.variables.len() {
        return Err(PyValueError::new_err(format!(
            "x has {} values for {} variables",
            x.len(),
            problem.variables.len()
        )));
    }
    detached(py, || opt::evaluate(&problem, index, &x).to_record())
}

/// Optimise scenario values by CMA-ES with IPOP restarts, as `cprrm
/// optimize` does (see its `--help` for the vocabulary). `vary` is a list
/// of `"KEYS=LO:HI"`; give `minimize` or `maximize` (a metric or a weighted
/// sum); `constraints` a list of `"METRIC<=VALUE"`. `evaluate`, if given,
/// is called with each batch, a list of `(index, x)`, and must return one
/// record per item (`cprrm._cprrm._optimize_point`'s), in order: the
/// executor hook that `cprrm.optimize(..., client=...)` uses for Dask.
///
/// Returns a dict: `history` (columns, as history.csv), `best` (the index
/// of the best feasible evaluation, or None), `best_scenario` (a Scenario
/// or None), `restarts`, `ending`.
#[pyfunction]
#[pyo3(signature = (scenario, vary, minimize = None, maximize = None, constraints = Vec::new(), verdict = "ok", check = false, budget = 100, seed = 1, threads = None, workspace_resolution = 12, population = None, evaluate = None))]
#[allow(clippy::too_many_arguments)]
fn optimize<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    vary: Vec<String>,
    minimize: Option<String>,
    maximize: Option<String>,
    constraints: Vec<String>,
    verdict: &str,
    check: bool,
    budget: usize,
    seed: u64,
    threads: Option<usize>,
    workspace_resolution: usize,
    population: Option<usize>,
    evaluate: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let problem = optimize_problem(
        scenario.inner.clone(),
        &vary,
        minimize.as_deref(),
        maximize.as_deref(),
        &constraints,
        verdict,
        check,
        workspace_resolution,
    )?;
    if budget == 0 || threads == Some(0) || population.is_some_and(|p| p < 2) {
        return Err(PyValueError::new_err(
            "budget and threads must be >= 1, population >= 2",
        ));
    }
    let settings = opt::Settings {
        seed,
        budget,
        lambda: population,
    };
    let outcome = match &evaluate {
        Some(callback) => {
            let failure: std::cell::RefCell<Option<PyErr>> = std::cell::RefCell::new(None);
            let remote = |batch: &[(usize, Vec<f64>)]| -> PyResult<Vec<opt::Evaluation>> {
                let items: Vec<(usize, Vec<f64>)> = batch.to_vec();
                let records: Vec<String> = callback.call1((items,))?.extract()?;
                if records.len() != batch.len() {
                    return Err(PyValueError::new_err(format!(
                        "evaluate returned {} records for {} designs",
                        records.len(),
                        batch.len()
                    )));
                }
                records
                    .iter()
                    .zip(batch)
                    .map(|(r, (i, _))| {
                        let e = opt::Evaluation::from_record(r).map_err(value_error)?;
                        if e.index != *i {
                            return Err(PyValueError::new_err(format!(
                                "evaluate returned evaluation {} in the place of {i}",
                                e.index
                            )));
                        }
                        Ok(e)
                    })
                    .collect()
            };
            // Placeholders after a failed batch, never used: the batch
            // handler then aborts the search.
            let placeholder = |i: usize, x: &Vec<f64>| opt::Evaluation {
                index: i,
                restart: 0,
                generation: 0,
                x: x.clone(),
                values: problem.values_text(x),
                metrics: vec![None; opt::Metric::ALL.len()],
                verdict: None,
                verdict_reasons: Vec::new(),
                check_passes: None,
                error: Some("evaluate failed".into()),
                objective: None,
                violation: 0.0,
                feasible: false,
            };
            let out = opt::run(
                &problem,
                &settings,
                &[],
                &|| false,
                &mut |b| match remote(b) {
                    Ok(v) => v,
                    Err(e) => {
                        failure.borrow_mut().get_or_insert(e);
                        b.iter().map(|(i, x)| placeholder(*i, x)).collect()
                    }
                },
                &mut |_| failure.borrow().is_none(),
            )
            .map_err(value_error)?;
            if let Some(e) = failure.into_inner() {
                return Err(e);
            }
            out
        }
        None => {
            let problem = &problem;
            detached(py, move || -> Result<opt::Outcome, String> {
                let go = || {
                    opt::run(
                        problem,
                        &settings,
                        &[],
                        &|| false,
                        &mut |b| opt::evaluate_batch(problem, b),
                        &mut |_| true,
                    )
                    .map_err(|e| e.to_string())
                };
                match threads {
                    None => go(),
                    Some(t) => rayon::ThreadPoolBuilder::new()
                        .num_threads(t)
                        .build()
                        .map_err(|e| e.to_string())
                        .and_then(|pool| pool.install(go)),
                }
            })?
            .map_err(PyRuntimeError::new_err)?
        }
    };
    let h = &outcome.history;
    let cols = PyDict::new(py);
    cols.set_item("index", h.iter().map(|e| e.index).collect::<Vec<_>>())?;
    cols.set_item("restart", h.iter().map(|e| e.restart).collect::<Vec<_>>())?;
    cols.set_item(
        "generation",
        h.iter().map(|e| e.generation).collect::<Vec<_>>(),
    )?;
    for (j, v) in problem.variables.iter().enumerate() {
        cols.set_item(
            &v.name,
            PyArray1::from_vec(py, h.iter().map(|e| e.x[j]).collect()),
        )?;
    }
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    cols.set_item(
        "objective",
        PyArray1::from_vec(py, h.iter().map(|e| nan(e.objective)).collect()),
    )?;
    cols.set_item("feasible", h.iter().map(|e| e.feasible).collect::<Vec<_>>())?;
    cols.set_item(
        "violation",
        PyArray1::from_vec(py, h.iter().map(|e| e.violation).collect()),
    )?;
    cols.set_item(
        "verdict",
        h.iter()
            .map(|e| e.verdict.map(sim::Verdict::as_str))
            .collect::<Vec<_>>(),
    )?;
    for (k, m) in opt::Metric::ALL.iter().enumerate() {
        cols.set_item(
            m.name(),
            PyArray1::from_vec(py, h.iter().map(|e| nan(e.metrics[k])).collect()),
        )?;
    }
    cols.set_item(
        "verdict_reasons",
        h.iter()
            .map(|e| e.verdict_reasons.clone())
            .collect::<Vec<_>>(),
    )?;
    cols.set_item(
        "error",
        h.iter().map(|e| e.error.clone()).collect::<Vec<_>>(),
    )?;
    let out = PyDict::new(py);
    out.set_item("history", cols)?;
    let best = outcome.best(&problem);
    out.set_item("best", best.map(|b| b.index))?;
    match best {
        Some(b) => out.set_item(
            "best_scenario",
            PyScenario {
                inner: problem.scenario_at(&b.x).map_err(value_error)?,
            },
        )?,
        None => out.set_item("best_scenario", py.None())?,
    }
    out.set_item("restarts", outcome.restarts)?;
    out.set_item(
        "ending",
        match outcome.ending {
            opt::Ending::Budget => "budget",
            opt::Ending::Stopped => "stopped",
            opt::Ending::Aborted => "aborted",
        },
    )?;
    Ok(out)
}

// ---------------------------------------------------------------------------
// workspace, pose
// ---------------------------------------------------------------------------

/// The tension limits and the method of the workspace functions.
fn feasibility(
    sc: &Scenario,
    n: usize,
    method: Option<&str>,
) -> PyResult<(Vec<(f64, f64)>, Method)> {
    let limits = sc.tension_limits().map_err(value_error)?;
    let method = match method {
        Some(name) => Method::parse(name).map_err(value_error)?,
        None if n == 3 => Method::Unique,
        None => Method::Optimal(tension::Objective::default()),
    };
    if method == Method::Unique && n != 3 {
        return Err(PyValueError::new_err(format!(
            "method \"unique\" needs 3 cables, the scenario has {n}"
        )));
    }
    Ok((limits, method))
}

fn tension_limits(limits: &[(f64, f64)]) -> PyResult<TensionLimits> {
    TensionLimits::new(
        DVector::from_iterator(limits.len(), limits.iter().map(|l| l.0)),
        DVector::from_iterator(limits.len(), limits.iter().map(|l| l.1)),
    )
    .map_err(value_error)
}

/// The metrics of `metric`: one name (`"capacity-margin"`,
/// `"tension-factor"`, `"condition-number"`, `"stiffness-translational"`,
/// `"stiffness-rotational"`), a list of them, or `"all"` (those that apply
/// to `k` degrees of freedom), in the order given, without repeats.
fn parse_metrics(metric: &Bound<'_, PyAny>, k: usize) -> PyResult<Vec<cprrm::metrics::Metric>> {
    use cprrm::metrics::Metric;
    let names: Vec<String> = if let Ok(s) = metric.extract::<String>() {
        vec![s]
    } else {
        metric
            .extract::<Vec<String>>()
            .map_err(|_| PyTypeError::new_err("metric must be a metric name or a list of names"))?
    };
    let mut out: Vec<Metric> = Vec::new();
    for name in &names {
        let add: Vec<Metric> = if name == "all" {
            Metric::ALL
                .into_iter()
                .filter(|m| m.applies_to(k))
                .collect()
        } else {
            let m = Metric::parse(name)
                .map_err(|e| PyValueError::new_err(format!("metric: {e}, or all")))?;
            if !m.applies_to(k) {
                return Err(PyValueError::new_err(format!(
                    "metric {}: a 3T point mass has no orientation; the rotational stiffness needs a 6-DOF scenario (robot.pattern = \"3R3T\")",
                    m.as_str()
                )));
            }
            vec![m]
        };
        for m in add {
            if !out.contains(&m) {
                out.push(m);
            }
        }
    }
    if out.is_empty() {
        return Err(PyValueError::new_err(
            "metric: give at least one metric name",
        ));
    }
    Ok(out)
}

/// The grid of `resolution`: `N` for every axis or `(NX, NY, NZ)`, each >= 2.
fn parse_grid(resolution: &Bound<'_, PyAny>) -> PyResult<ws::GridSpec> {
    let spec = if let Ok(n) = resolution.extract::<usize>() {
        ws::GridSpec::uniform(n)
    } else if let Ok((nx, ny, nz)) = resolution.extract::<(usize, usize, usize)>() {
        ws::GridSpec { nx, ny, nz }
    } else {
        return Err(PyTypeError::new_err(
            "resolution must be an int N or a tuple (NX, NY, NZ)",
        ));
    };
    spec.validate()
        .map_err(|e| PyValueError::new_err(format!("resolution: {e}")))?;
    Ok(spec)
}

/// The wrench-feasible volume of the workspace box: the points where the
/// cables hold the carrier at rest (gravity) with tensions within the
/// scenario's limits (`[tension]`), on `n`^3 cells refined by bisection, as
/// `cprrm workspace`. `method`: `"unique"` (default for 3 cables),
/// `"closed-form"`, `"improved-closed-form"` or `"optimal"` (default for
/// more). Returns a dict: `volume_m3` [m^3], `box_volume_m3` [m^3],
/// `fraction`, `estimates_m3`, `n_per_axis`, `cells`, `feasible_cells`,
/// `switches`, `method`, `tension_limits_n` [N].
///
/// With `metric` (a name such as `"capacity-margin"`, a list of names, or
/// `"all"`; as `cprrm workspace --metric`), also `grid`: a dict of numpy
/// arrays over the points of the `resolution` grid (an int N or a tuple
/// (NX, NY, NZ), default `n`; cell centres, x fastest, then y, then z, the
/// rows of the CLI's `grid.csv`): `x`, `y`, `z` [m], `feasible` (bool) and
/// one float array per metric, named by its column (`capacity_margin` [N],
/// `tension_factor`, `condition_number`, `stiffness_translational_n_per_m`
/// [N/m], `stiffness_rotational_nm_per_rad` [N m/rad]; NaN where the value
/// does not exist); and `metrics`, the column names in order. 3R3T: at the
/// scenario's orientation.
#[pyfunction]
#[pyo3(signature = (scenario, n = 20, method = None, metric = None, resolution = None))]
fn workspace<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    n: usize,
    method: Option<&str>,
    metric: Option<&Bound<'py, PyAny>>,
    resolution: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let sc = &scenario.inner;
    let model = sc.build().map_err(value_error)?;
    let k = if model.platform.is_some() { 6 } else { 3 };
    let metrics = metric.map(|m| parse_metrics(m, k)).transpose()?;
    let grid_spec = match resolution {
        Some(r) => parse_grid(r)?,
        None => parse_grid(&n.into_pyobject(py)?.into_any())?,
    };
    let (limits, method) = feasibility(sc, model.n_cables(), method)?;
    let vol = if model.platform.is_some() {
        // A 6-DOF platform at its scenario's orientation, under gravity, as
        // `cprrm workspace` computes it.
        let robot = sc.platform_robot().map_err(value_error)?;
        let feas = cprrm::platform_workspace::PlatformFeasibility {
            gravity: true,
            ..cprrm::platform_workspace::PlatformFeasibility::zero_wrench(
                method.clone(),
                tension_limits(&limits)?,
            )
        };
        let orientation = robot.pose0.orientation;
        detached(py, || {
            cprrm::platform_workspace::volume(&robot, &orientation, &feas, n)
        })?
        .map_err(value_error)?
    } else {
        let spec = FeasibilitySpec::new(method.clone(), tension_limits(&limits)?);
        detached(py, || ws::volume(&model, &spec, n))?.map_err(value_error)?
    };
    let d = to_py_json(py, &vol)?;
    d.set_item(
        "tension_limits_n",
        limits.iter().map(|l| vec![l.0, l.1]).collect::<Vec<_>>(),
    )?;
    if let Some(metrics) = metrics {
        let grid = workspace_grid(py, sc, &model, &grid_spec, &limits, method, &metrics)?;
        d.set_item("grid", grid)?;
        d.set_item(
            "metrics",
            metrics.iter().map(|m| m.column()).collect::<Vec<_>>(),
        )?;
    }
    Ok(d)
}

/// The feasibility and the `metrics` at every point of the grid `spec`
/// (the points and values of `cprrm workspace --metric`'s `grid.csv`), as
/// a dict of numpy arrays.
fn workspace_grid<'py>(
    py: Python<'py>,
    sc: &Scenario,
    model: &sim::Model,
    spec: &ws::GridSpec,
    limits: &[(f64, f64)],
    method: Method,
    metrics: &[cprrm::metrics::Metric],
) -> PyResult<Bound<'py, PyDict>> {
    use cprrm::platform_workspace as pw;
    use rayon::prelude::*;
    let ea_n = sc.model.elastic.ea_n;
    let geometry = model.dynamics.kin.geometry.clone();
    let (xs, ys, zs) = ws::grid_axes(&geometry, spec);
    let mut points = Vec::with_capacity(xs.len() * ys.len() * zs.len());
    for &z in &zs {
        for &y in &ys {
            for &x in &xs {
                points.push(Vector3::new(x, y, z));
            }
        }
    }
    let limits = tension_limits(limits)?;
    let rows: Vec<(bool, cprrm::metrics::PoseMetrics)> = if model.platform.is_some() {
        let robot = sc.platform_robot().map_err(value_error)?;
        let feas = pw::PlatformFeasibility {
            gravity: true,
            ..pw::PlatformFeasibility::zero_wrench(method, limits)
        };
        let q = robot.pose0.orientation;
        let set = pw::OrientationSet::Constant(q);
        detached(py, || {
            points
                .par_iter()
                .map(|p| {
                    let ok = pw::is_feasible_for(&robot, p, &set, &feas)?;
                    let pose = cprrm::platform::Pose::new(*p, q);
                    Ok((ok, pw::pose_metrics(&robot, &pose, &feas, metrics, ea_n)?))
                })
                .collect::<Result<Vec<_>, ws::WorkspaceError>>()
        })?
    } else {
        let feas = FeasibilitySpec::new(method, limits);
        detached(py, || {
            points
                .par_iter()
                .map(|p| {
                    let ok = ws::is_feasible(model, p, &feas)?;
                    Ok((ok, ws::point_metrics(model, p, &feas, metrics, ea_n)?))
                })
                .collect::<Result<Vec<_>, ws::WorkspaceError>>()
        })?
    }
    .map_err(value_error)?;
    let d = PyDict::new(py);
    for (name, axis) in [("x", 0), ("y", 1), ("z", 2)] {
        let v: Vec<f64> = points.iter().map(|p| p[axis]).collect();
        d.set_item(name, PyArray1::from_vec(py, v))?;
    }
    let feasible: Vec<bool> = rows.iter().map(|r| r.0).collect();
    d.set_item("feasible", PyArray1::from_vec(py, feasible))?;
    for (j, m) in metrics.iter().enumerate() {
        let v: Vec<f64> = rows
            .iter()
            .map(|r| r.1.values[j].1.unwrap_or(f64::NAN))
            .collect();
        d.set_item(m.column(), PyArray1::from_vec(py, v))?;
    }
    Ok(d)
}

// ---------------------------------------------------------------------------
// import
// ---------------------------------------------------------------------------

/// `<model>_bodies.xml` beside `<model>_cables.xml` and back.
fn sibling(path: &std::path::Path, from: &str, to: &str) -> Option<std::path::PathBuf> {
    let name = path.file_name()?.to_str()?;
    let stem = name.strip_suffix(from)?;
    Some(path.with_file_name(format!("{stem}{to}")))
}

/// A scenario from another tool's robot file, as `cprrm import`: a WireX
/// `.wcrfx` robot, or a CASPR model given by its bodies or its cables XML
/// (`cables`: the model's other file; default `<model>_cables.xml` beside
/// `<model>_bodies.xml`, and back). Returns a dict: `toml` (the scenario's
/// TOML text, for `Scenario.from_toml`, with the notes and unmapped values
/// as comments at the top), `unmapped` (every value of the file without a
/// counterpart in the scenario, `path@attribute = value: why`), `notes`
/// (the values chosen because the file lacks them), `name`, `pattern`
/// (`"3T"` or `"3R3T"`), `n_cables` and `source`. `name` replaces the
/// robot's name. Errors: `ValueError` with the importer's one line (file,
/// line, element), or `OSError` for a file that cannot be read.
#[pyfunction]
#[pyo3(signature = (path, cables = None, name = None))]
fn import_robot<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    cables: Option<std::path::PathBuf>,
    name: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    use cprrm_scenario::import::{self as imp, Format};
    let read = |p: &std::path::Path| -> PyResult<String> {
        std::fs::read_to_string(p).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("cannot read {}: {e}", p.display()))
        })
    };
    let file_name = path.display().to_string();
    let text = read(&path)?;
    let format = imp::detect(&text, &file_name).map_err(value_error)?;
    let mut robot = match format {
        Format::WireX => {
            if let Some(c) = &cables {
                return Err(PyValueError::new_err(format!(
                    "cables={}: {file_name} is a WireX robot file, which holds the cables itself; cables= is for CASPR models",
                    c.display()
                )));
            }
            imp::wirex(&text, &file_name).map_err(value_error)?
        }
        Format::CasprBodies | Format::CasprCables => {
            let bodies = format == Format::CasprBodies;
            let (from, to, want) = if bodies {
                ("_bodies.xml", "_cables.xml", "cables")
            } else {
                ("_cables.xml", "_bodies.xml", "bodies")
            };
            let other = match &cables {
                Some(p) => p.clone(),
                None => match sibling(&path, from, to) {
                    Some(p) if p.exists() => p,
                    guess => {
                        return Err(PyValueError::new_err(format!(
                            "{file_name} is a CASPR {} file: give the model's {want} file with cables=PATH{}",
                            if bodies { "bodies" } else { "cables" },
                            guess.map_or(String::new(), |g| format!(" ({} does not exist)", g.display()))
                        )))
                    }
                },
            };
            let other_name = other.display().to_string();
            let other_text = read(&other)?;
            let other_format = imp::detect(&other_text, &other_name).map_err(value_error)?;
            match (format, other_format) {
                (Format::CasprBodies, Format::CasprCables) => {
                    imp::caspr(&text, &file_name, &other_text, &other_name)
                }
                (Format::CasprCables, Format::CasprBodies) => {
                    imp::caspr(&other_text, &other_name, &text, &file_name)
                }
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "cables={other_name}: expected a CASPR {want} file (root <{}>) to go with {file_name}",
                        if want == "cables" { "cables" } else { "links" }
                    )))
                }
            }
            .map_err(value_error)?
        }
    };
    if let Some(n) = name {
        robot.name = n;
    }
    let toml = robot.to_toml();
    let d = PyDict::new(py);
    d.set_item("toml", toml)?;
    d.set_item("unmapped", robot.unmapped.clone())?;
    d.set_item("notes", robot.notes.clone())?;
    d.set_item("name", robot.name.clone())?;
    d.set_item(
        "pattern",
        match robot.pattern {
            cprrm_scenario::PatternKind::R3T3 => "3R3T",
            cprrm_scenario::PatternKind::T3 => "3T",
        },
    )?;
    d.set_item("n_cables", robot.cables.len())?;
    d.set_item("source", robot.source.clone())?;
    Ok(d)
}

/// Statics and kinematics of the carrier at rest at `position` [m]
/// (`[x, y, z]`, inside the box): `lengths_m` (free cable lengths [m]),
/// `structure_matrix` (n x 3: row i is `u_i = -d rho_i / d p`, for a cable
/// straight from its anchor the unit vector from the carrier to the anchor;
/// the cables pull the carrier with `sum_i T_i u_i`),
/// `tensions_n` [N] that hold gravity (`method` as for `workspace`),
/// `feasible` (within the tension limits), `margin_n` [N] (to the nearest
/// limit; negative outside), `residual` [N] (equilibrium residual), and
/// `winch_angles_rad` [rad] (inverse kinematics; None when a drum cannot
/// reach the point, with the reason in `ik_error`).
///
/// For a 6-DOF platform (`3R3T`): `orientation` `(a, b, c)` [rad]
/// (`R = Rx(a) Ry(b) Rz(c)`, default the identity) and the structure matrix
/// is n x 6. `wrench`: the external wrench on the body instead of gravity's,
/// `[fx, fy, fz]` [N] (3T) or `[fx, fy, fz, mx, my, mz]` [N, N m] (3R3T).
/// `tension_limits`: `(lo, hi)` [N] for every cable instead of the
/// scenario's. The dict also holds `wrench` (the external wrench the cables
/// balance, `A^T T = -wrench`) and `orientation_rad` (None for 3T).
#[pyfunction]
#[pyo3(signature = (scenario, position, method = None, orientation = None, wrench = None, tension_limits = None))]
fn pose<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    position: [f64; 3],
    method: Option<&str>,
    orientation: Option<[f64; 3]>,
    wrench: Option<Vec<f64>>,
    tension_limits: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = &scenario.inner;
    let model = sc.build().map_err(value_error)?;
    let n = model.n_cables();
    let platform = model.platform.is_some();
    let k = if platform { 6 } else { 3 };
    let p = Vector3::from(position);
    if !position.iter().all(|v| v.is_finite()) || !model.dynamics.kin.geometry.contains(&p) {
        return Err(PyValueError::new_err(format!(
            "position {position:?} m is not inside the workspace box"
        )));
    }
    if let Some(w) = &wrench {
        if w.len() != k {
            return Err(PyValueError::new_err(format!(
                "wrench has {} values; this robot takes {k} ({})",
                w.len(),
                if platform {
                    "fx, fy, fz [N], mx, my, mz [N m]"
                } else {
                    "fx, fy, fz [N]: a point mass takes no moment"
                }
            )));
        }
    }
    if orientation.is_some() && !platform {
        return Err(PyValueError::new_err(
            "orientation needs a 6-DOF scenario (robot.pattern = \"3R3T\"); this one is a 3T point mass",
        ));
    }
    let (mut limits, method) = feasibility(sc, n, method)?;
    if let Some((lo, hi)) = tension_limits {
        limits = vec![(lo, hi); n];
    }
    let limits = self::tension_limits(&limits)
        .map_err(|e| PyValueError::new_err(format!("tension_limits: {e}")))?;
    // The same numbers as `cprrm pose`.
    let s = if platform {
        let robot = sc.platform_robot().map_err(value_error)?;
        let pose = cprrm::platform::Pose::from_angles(p, orientation.unwrap_or([0.0; 3]))
            .map_err(|e| PyValueError::new_err(format!("orientation: {e}")))?;
        cprrm::statics::platform_statics(&robot, &pose, wrench.as_deref(), &limits, &method)
    } else {
        cprrm::statics::point_statics(&model, &p, wrench.as_deref(), &limits, &method)
    }
    .map_err(value_error)?;
    let d = PyDict::new(py);
    d.set_item("position_m", PyArray1::from_slice(py, &position))?;
    d.set_item("lengths_m", PyArray1::from_slice(py, &s.lengths_m))?;
    d.set_item(
        "structure_matrix",
        PyArray2::from_vec2(py, &s.structure_matrix)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
    )?;
    d.set_item("tensions_n", PyArray1::from_slice(py, &s.tensions_n))?;
    d.set_item("feasible", s.feasible)?;
    d.set_item("margin_n", s.margin_n)?;
    d.set_item("residual", s.residual)?;
    d.set_item("method", s.method)?;
    d.set_item("wrench", PyArray1::from_slice(py, &s.wrench))?;
    d.set_item("orientation_rad", s.orientation_rad)?;
    match &s.winch_angles_rad {
        Some(theta) => d.set_item("winch_angles_rad", PyArray1::from_slice(py, theta))?,
        None => d.set_item("winch_angles_rad", py.None())?,
    }
    d.set_item("ik_error", s.ik_error.clone())?;
    Ok(d)
}

/// The extension module `cprrm._cprrm`.
#[pymodule]
fn _cprrm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRunResult>()?;
    m.add_class::<PyDistribute>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(_optimize_point, m)?)?;
    m.add_function(wrap_pyfunction!(workspace, m)?)?;
    m.add_function(wrap_pyfunction!(pose, m)?)?;
    m.add_function(wrap_pyfunction!(import_robot, m)?)?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
