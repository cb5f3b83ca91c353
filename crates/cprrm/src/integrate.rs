//! ODE integrators for hybrid (mode-switching) systems: fixed-step classical
//! Runge-Kutta ([`Method::Rk4`]) and adaptive Dormand-Prince 5(4) with
//! Hairer's 4th-order dense output ([`Method::DormandPrince`]).
//!
//! The integrator knows nothing about robots. A model implements
//! [`HybridSystem`]: a right-hand side `dy/dt = f(t, y)` that is smooth while
//! the system stays in one *mode*, event functions `g_k(t, y)` whose zero
//! crossings are located to about 1e-13 relative and handed to
//! [`HybridSystem::on_event`] (which may switch the mode and snap the state),
//! and *breakpoints*: known times at which `f` is non-smooth in `t`, on which
//! steps land exactly.
//!
//! All times are in seconds; the state has whatever units the system gives it.
//!
//! Work vectors are allocated once per [`integrate`] call; a step allocates
//! nothing, and the system is used through generics (no `Box<dyn>`).

use serde::{Deserialize, Serialize};

/// Direction in which an event function must cross zero to trigger.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// `g` goes from negative to zero or positive.
    Rising,
    /// `g` goes from positive to zero or negative.
    Falling,
    /// Either direction.
    Both,
}

/// What the integrator does after an event or an output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventAction {
    /// Go on integrating.
    Continue,
    /// End the run now (the run still returns `Ok`).
    Stop,
}

/// A system of ODEs `dy/dt = f(t, y)` that is smooth between events and
/// breakpoints.
///
/// Between events the system is in a fixed *mode*; `rhs` must not switch mode
/// by itself (that is what [`HybridSystem::on_event`] is for), otherwise the
/// integrator steps over kinks and loses order.
pub trait HybridSystem {
    /// Error returned by `rhs`, `on_event` or the observer.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of state variables.
    fn dim(&self) -> usize;

    /// Right-hand side: writes `dy/dt` at `(t, y)` into `dydt` (length
    /// [`HybridSystem::dim`]).
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), Self::Error>;

    /// Number of event functions (default 0).
    fn n_events(&self) -> usize {
        0
    }

    /// Event functions g_k(t, y); the system is in a fixed mode between events.
    /// Writes `n_events()` values into `g`.
    fn events(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) {}

    /// Direction in which event `k` must cross zero to trigger (default
    /// [`Direction::Both`]).
    fn event_direction(&self, _k: usize) -> Direction {
        Direction::Both
    }

    /// Called when event k is located at t; may change the mode and snap y
    /// (e.g. set a coordinate exactly onto a boundary). Afterwards the
    /// integrator restarts (recompute derivatives; DOPRI drops FSAL).
    fn on_event(&mut self, _k: usize, _t: f64, _y: &mut [f64]) -> Result<EventAction, Self::Error> {
        Ok(EventAction::Continue)
    }

    /// Called when a step has landed on a breakpoint at `t`, before the
    /// derivatives are recomputed there: a sampled-data controller updates
    /// its held output here. May change `y` (default: nothing).
    fn on_breakpoint(&mut self, _t: f64, _y: &mut [f64]) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Called after each accepted step with the state `y` at its end `t`
    /// (after an event shortened the step, at the event), before the outputs
    /// inside the step are emitted and before the event is handled. The last
    /// call of [`HybridSystem::rhs`] was at this `(t, y)`, so a system may
    /// read what it computed there instead of evaluating again (the system
    /// reductions between output samples use it). `next_output` is the next
    /// output time not yet emitted (`None` after the last), so the step
    /// holds an output time exactly when `next_output <= t`. Default:
    /// nothing.
    fn on_step(&mut self, _t: f64, _y: &[f64], _next_output: Option<f64>) {}

    /// Next time strictly after t at which the rhs is non-smooth in t (e.g.
    /// corners of a speed profile). Steps must land exactly on it and restart
    /// there. Values `<= t` or non-finite are ignored.
    fn next_breakpoint(&self, _t: f64) -> Option<f64> {
        None
    }
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Method {
    /// Classical 4th-order Runge-Kutta with step `h` \[s\]. Steps are shortened
    /// to land exactly on output times, breakpoints and located events.
    Rk4 {
        /// Step size \[s\], > 0.
        h: f64,
    },
    /// Adaptive Dormand-Prince 5(4) with dense output.
    DormandPrince(DpOptions),
}

/// Options of the adaptive Dormand-Prince 5(4) method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DpOptions {
    /// Relative tolerance [-], > 0 (default 1e-8).
    pub rtol: f64,
    /// Absolute tolerance [state units], > 0 (default 1e-10).
    pub atol: f64,
    /// Initial step \[s\]; `None` uses Hairer's heuristic (one extra rhs
    /// evaluation). Default `None`.
    pub h_init: Option<f64>,
    /// Largest step \[s\] (default 0.01).
    pub h_max: f64,
    /// Smallest step the controller may propose before giving up with
    /// [`IntegrateError::StepTooSmall`] \[s\] (default 1e-12). Steps shortened to
    /// land on an event, breakpoint or `t_end` may be shorter.
    pub h_min: f64,
    /// Largest number of attempted steps (accepted + rejected) (default 10^7).
    pub max_steps: usize,
}

impl Default for DpOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-8,
            atol: 1e-10,
            h_init: None,
            h_max: 0.01,
            h_min: 1e-12,
            max_steps: 10_000_000,
        }
    }
}

/// Counters of one run.
///
/// Exact identities (asserted by the tests):
/// - RK4: `rhs_evals == 4 * (accepted + rejected) + 1 + restarts`
///   (every step evaluates three inner stages plus `f` at its end, which is
///   the first stage of the next step);
/// - Dormand-Prince: `rhs_evals == 6 * (accepted + rejected) + 1 + restarts
///   + (h_init.is_none() as u64)` (FSAL: six new stages per attempted step).
///
/// `restarts == events + breakpoints landed on`: each restart re-evaluates
/// `f` at the restart point.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Stats {
    /// Number of calls of [`HybridSystem::rhs`].
    pub rhs_evals: u64,
    /// Steps the solution is made of (including steps re-taken to end on an
    /// event).
    pub accepted: u64,
    /// Steps thrown away: error estimate too large (DOPRI), or a step that
    /// overshot an event and was re-taken shorter (both methods).
    pub rejected: u64,
    /// Number of located events (calls of [`HybridSystem::on_event`]).
    pub events: u64,
    /// Restarts (derivatives recomputed): one per event and one per
    /// breakpoint landed on.
    pub restarts: u64,
}

/// Errors of the integrators.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IntegrateError<E> {
    /// Error from `rhs`, `on_event` or the observer.
    #[error(transparent)]
    System(E),
    /// A state or derivative component is NaN or infinite.
    #[error("non-finite state at t = {t:.6} s (state index {index})")]
    NonFinite {
        /// Time \[s\] of the evaluation that produced it.
        t: f64,
        /// Index of the first non-finite component.
        index: usize,
    },
    /// The step controller wants a step below `h_min`.
    #[error("step size {h:.3e} s below the minimum at t = {t:.6} s")]
    StepTooSmall {
        /// Time \[s\] of the step start.
        t: f64,
        /// Proposed step \[s\].
        h: f64,
    },
    /// Dormand-Prince: the step size is held down by stability, not by
    /// accuracy (Hairer's test: `h |lambda| > 3.25` at 15 checks in a row),
    /// so far that `max_steps` steps of that size would not reach `t_end`:
    /// the problem is too stiff for an explicit method.
    #[error("the equations are stiff at t = {t:.6} s: the explicit method is held to steps of about {h:.3e} s by stability, not accuracy, too short to reach the end within the step limit")]
    Stiff {
        /// Time \[s\] reached.
        t: f64,
        /// The last accepted step \[s\].
        h: f64,
    },
    /// RK4: a step failed (a stage left the system's domain or came out
    /// non-finite) where a step 64 times shorter from the same state did
    /// not: the fixed step is too long for the dynamics, the failure is
    /// numerical.
    #[error("the fixed step {h:.3e} s is too long at t = {t:.6} s: the step fails ({cause}) where a step of {h_short:.3e} s does not")]
    StepTooLong {
        /// Time \[s\] of the step start.
        t: f64,
        /// The fixed step \[s\].
        h: f64,
        /// The shorter step that got through \[s\].
        h_short: f64,
        /// What the long step met.
        cause: String,
    },
    /// More than `max_steps` attempted steps.
    #[error("more than {max_steps} steps before t = {t:.6} s")]
    TooManySteps {
        /// Time \[s\] reached.
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// An argument or option is out of range; the message names it.
    #[error("invalid integrator option: {0}")]
    InvalidOption(String),
}

/// Result of [`integrate`]: final state, final time \[s\], counters.
pub type IntegrateResult<E> = Result<(Vec<f64>, f64, Stats), IntegrateError<E>>;

/// Integrate from t0 to t_end.
///
/// `observer(system, t, y)` is called at `t0` and at the output times
/// `t0 + k * dt_out` for `k = 1..=n`, `n = floor((t_end - t0) / dt_out + 1e-9)`
/// (the last one is snapped to `t_end` when within `1e-9 * dt_out` of it),
/// plus `t_end` when the last grid time is more than `1e-9 * dt_out` short of
/// it. So `t_end` is always the last output. An output at the time of an event
/// shows the state before [`HybridSystem::on_event`].
///
/// For RK4, steps are clamped so they land exactly on output times, events and
/// breakpoints (the output grid need not be a multiple of `h`). For
/// Dormand-Prince, outputs come from Hairer's 4th-order dense output; steps are
/// not shortened for outputs.
///
/// Returns the final state and time: `t_end`, or the time at which the
/// observer or `on_event` returned [`EventAction::Stop`] (with the state the
/// observer saw, resp. the state after `on_event`).
///
/// # Errors
/// [`IntegrateError::InvalidOption`] for bad arguments (`h`, `dt_out`, `t0`,
/// `t_end`, `y0` length, tolerances, step limits; NaN included),
/// [`IntegrateError::NonFinite`] when a state or derivative component is not
/// finite, [`IntegrateError::StepTooSmall`] / [`IntegrateError::TooManySteps`]
/// from the adaptive controller and [`IntegrateError::System`] from the
/// system or the observer.
pub fn integrate<S: HybridSystem>(
    system: &mut S,
    method: &Method,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    dt_out: f64,
    observer: impl FnMut(&mut S, f64, &[f64]) -> Result<EventAction, S::Error>,
) -> IntegrateResult<S::Error> {
    let mut stats = Stats::default();
    let (y, t) = integrate_with_stats(system, method, t0, y0, t_end, dt_out, &mut stats, observer)?;
    Ok((y, t, stats))
}

/// [`integrate`] with the counters kept in `stats`, so that they are known
/// also when the run fails: the steps accepted and rejected up to the error.
/// Returns the final state and time.
///
/// # Errors
/// As [`integrate`].
#[allow(clippy::too_many_arguments)]
pub fn integrate_with_stats<S: HybridSystem>(
    system: &mut S,
    method: &Method,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    dt_out: f64,
    stats: &mut Stats,
    mut observer: impl FnMut(&mut S, f64, &[f64]) -> Result<EventAction, S::Error>,
) -> Result<(Vec<f64>, f64), IntegrateError<S::Error>> {
    validate_common(system, t0, y0, t_end, dt_out)?;
    match method {
        Method::Rk4 { h } => {
            if !(h.is_finite() && *h > 0.0) {
                return Err(invalid(format!("Rk4.h must be > 0 and finite, got {h}")));
            }
            run_rk4(system, *h, t0, y0, t_end, dt_out, stats, &mut observer)
        }
        Method::DormandPrince(o) => {
            validate_dp(o)?;
            run_dopri(system, o, t0, y0, t_end, dt_out, stats, &mut observer)
        }
    }
}

fn invalid<E>(msg: String) -> IntegrateError<E> {
    IntegrateError::InvalidOption(msg)
}

fn validate_common<S: HybridSystem>(
    system: &S,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    dt_out: f64,
) -> Result<(), IntegrateError<S::Error>> {
    if !t0.is_finite() {
        return Err(invalid(format!("t0 must be finite, got {t0}")));
    }
    if !(t_end.is_finite() && t_end >= t0) {
        return Err(invalid(format!(
            "t_end must be finite and >= t0 = {t0}, got {t_end}"
        )));
    }
    if !(dt_out.is_finite() && dt_out > 0.0) {
        return Err(invalid(format!(
            "dt_out must be > 0 and finite, got {dt_out}"
        )));
    }
    if y0.len() != system.dim() {
        return Err(invalid(format!(
            "y0 must have length dim() = {}, got {}",
            system.dim(),
            y0.len()
        )));
    }
    check_finite(t0, y0)
}

fn validate_dp<E>(o: &DpOptions) -> Result<(), IntegrateError<E>> {
    let positive = |name: &str, v: f64| -> Result<(), IntegrateError<E>> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(invalid(format!("{name} must be > 0 and finite, got {v}")))
        }
    };
    positive("rtol", o.rtol)?;
    positive("atol", o.atol)?;
    positive("h_max", o.h_max)?;
    if let Some(h) = o.h_init {
        positive("h_init", h)?;
    }
    if !(o.h_min.is_finite() && o.h_min >= 0.0 && o.h_min <= o.h_max) {
        return Err(invalid(format!(
            "h_min must be >= 0 and <= h_max = {}, got {}",
            o.h_max, o.h_min
        )));
    }
    if o.max_steps == 0 {
        return Err(invalid("max_steps must be > 0, got 0".to_string()));
    }
    Ok(())
}

#[inline]
fn check_finite<E>(t: f64, v: &[f64]) -> Result<(), IntegrateError<E>> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(IntegrateError::NonFinite { t, index }),
        None => Ok(()),
    }
}

/// Calls `rhs`, counts it and checks the result for finiteness.
#[inline]
fn eval_rhs<S: HybridSystem>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    dydt: &mut [f64],
    stats: &mut Stats,
) -> Result<(), IntegrateError<S::Error>> {
    stats.rhs_evals += 1;
    sys.rhs(t, y, dydt).map_err(IntegrateError::System)?;
    check_finite(t, dydt)
}

/// The next breakpoint strictly inside `(t, t_end)`.
fn next_bp<S: HybridSystem>(sys: &S, t: f64, t_end: f64) -> Option<f64> {
    sys.next_breakpoint(t).filter(|&b| b > t && b < t_end)
}

/// The output times `t0 + k dt_out`, see [`integrate`].
struct OutputGrid {
    t0: f64,
    dt: f64,
    t_end: f64,
    /// Index of the last grid time.
    n: u64,
    /// Whether `t_end` is an extra output after the grid.
    extra: bool,
    /// Index of the next output to emit.
    next: u64,
}

impl OutputGrid {
    fn new(t0: f64, t_end: f64, dt: f64) -> Self {
        let n = ((t_end - t0) / dt + 1e-9).floor().max(0.0) as u64;
        let extra = t_end - (t0 + n as f64 * dt) > 1e-9 * dt;
        Self {
            t0,
            dt,
            t_end,
            n,
            extra,
            next: 1,
        }
    }

    /// Time of the next output, `None` when all are emitted.
    #[inline]
    fn peek(&self) -> Option<f64> {
        let k = self.next;
        if k < self.n || (k == self.n && self.extra) {
            Some((self.t0 + k as f64 * self.dt).min(self.t_end))
        } else if k == self.n || (k == self.n + 1 && self.extra) {
            Some(self.t_end)
        } else {
            None
        }
    }
}

impl Iterator for OutputGrid {
    type Item = f64;

    fn next(&mut self) -> Option<f64> {
        let t = self.peek()?;
        self.next += 1;
        Some(t)
    }
}

/// The output times after `t0` at which [`integrate`] calls its observer
/// (it also calls it at `t0`): `t0 + k dt_out`, then `t_end`, exactly as the
/// integrator computes them.
pub fn output_times(t0: f64, t_end: f64, dt_out: f64) -> impl Iterator<Item = f64> {
    OutputGrid::new(t0, t_end, dt_out)
}

/// Whether event `k` triggers between `g0` and `g1`.
#[inline]
fn triggers(dir: Direction, g0: f64, g1: f64) -> bool {
    let rising = g0 < 0.0 && g1 >= 0.0;
    let falling = g0 > 0.0 && g1 <= 0.0;
    match dir {
        Direction::Rising => rising,
        Direction::Falling => falling,
        Direction::Both => rising || falling,
    }
}

/// Where, as a fraction of the step, the sign of an event function is taken
/// when the step starts exactly on its zero. A root closer than this to such a
/// start is not seen.
const ZERO_START_OFFSET: f64 = 1e-4;

/// Finds the earliest triggered event between `(ta, g0)` and `(tb, g1)`,
/// locating each candidate on the interpolant `interp(t, y_out)`.
/// Returns `(k, t_e)`; `t_e` is on the far side of the crossing (or at a zero).
#[allow(clippy::too_many_arguments)]
fn earliest_event<S: HybridSystem>(
    sys: &mut S,
    ta: f64,
    tb: f64,
    g0: &[f64],
    g1: &[f64],
    ybuf: &mut [f64],
    gbuf: &mut [f64],
    interp: impl Fn(f64, &mut [f64]),
) -> Option<(usize, f64)> {
    let mut best: Option<(usize, f64)> = None;
    for k in 0..g0.len() {
        let dir = sys.event_direction(k);
        let (mut a, mut ga) = (ta, g0[k]);
        let mut phi = |t: f64| {
            interp(t, ybuf);
            sys.events(t, ybuf, gbuf);
            gbuf[k]
        };
        if ga == 0.0 && g1[k] != 0.0 {
            // The step starts on the surface (e.g. right after an event that
            // snapped the state onto it): take the sign just after the start.
            a = ta + ZERO_START_OFFSET * (tb - ta);
            ga = phi(a);
        }
        if !triggers(dir, ga, g1[k]) {
            continue;
        }
        let te = if g1[k] == 0.0 {
            tb
        } else {
            illinois(a, ga, tb, g1[k], &mut phi)
        };
        if best.is_none_or(|(_, tbest)| te < tbest) {
            best = Some((k, te));
        }
    }
    best
}

/// Illinois (modified regula falsi) root finder on the bracket `[a, b]` with
/// `fa != 0` and `fa`, `fb` of opposite signs. Returns a time on `b`'s side
/// of the root (or at an exact zero), within about 4 ulp of it.
fn illinois(
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    f: &mut impl FnMut(f64) -> f64,
) -> f64 {
    let scale = a.abs().max(b.abs()).max(b - a);
    let tol = 4.0 * f64::EPSILON * scale;
    let mut side = 0i8;
    for _ in 0..200 {
        if b - a <= tol {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    b
}

/// After `on_event(k)`, makes sure event `k` does not trigger again at once
/// because the state at `t_e` still lies (by rounding) on the pre-event side:
/// then its value is treated as zero for the next step. A system that moves
/// the state back onto the pre-event side on purpose therefore sees the next
/// crossing of `k` one step later.
#[inline]
fn mask_event(g_pre: f64, g_new: &mut f64) {
    if (g_pre > 0.0 && *g_new > 0.0) || (g_pre < 0.0 && *g_new < 0.0) {
        *g_new = 0.0;
    }
}

/// Emits the outputs up to and including `t`, reading states from `interp`.
/// Returns `Some(t_out)` if the observer asked to stop (state in `yout`).
fn emit_outputs<S: HybridSystem>(
    sys: &mut S,
    grid: &mut OutputGrid,
    t: f64,
    yout: &mut [f64],
    interp: impl Fn(f64, &mut [f64]),
    observer: &mut impl FnMut(&mut S, f64, &[f64]) -> Result<EventAction, S::Error>,
) -> Result<Option<f64>, IntegrateError<S::Error>> {
    while let Some(to) = grid.peek() {
        if to > t {
            break;
        }
        grid.next += 1;
        interp(to, yout);
        if observer(sys, to, yout).map_err(IntegrateError::System)? == EventAction::Stop {
            return Ok(Some(to));
        }
    }
    Ok(None)
}

/// One classical RK4 step from `(t, y)` with `k1 = f(t, y)` given; `t1` is the
/// end time (exactly `t + h` up to rounding, used for the last stage).
#[allow(clippy::too_many_arguments)]
#[inline]
fn rk4_step<S: HybridSystem>(
    sys: &mut S,
    t: f64,
    h: f64,
    t1: f64,
    y: &[f64],
    k1: &[f64],
    w: &mut Rk4Work,
    stats: &mut Stats,
) -> Result<(), IntegrateError<S::Error>> {
    let n = y.len();
    let hh = 0.5 * h;
    for i in 0..n {
        w.ytmp[i] = y[i] + hh * k1[i];
    }
    eval_rhs(sys, t + hh, &w.ytmp, &mut w.k2, stats)?;
    for ((yt, &yi), &k) in w.ytmp.iter_mut().zip(y).zip(&w.k2) {
        *yt = yi + hh * k;
    }
    eval_rhs(sys, t + hh, &w.ytmp, &mut w.k3, stats)?;
    for ((yt, &yi), &k) in w.ytmp.iter_mut().zip(y).zip(&w.k3) {
        *yt = yi + h * k;
    }
    eval_rhs(sys, t1, &w.ytmp, &mut w.k4, stats)?;
    let h6 = h / 6.0;
    for i in 0..n {
        w.y_new[i] = y[i] + h6 * (k1[i] + 2.0 * (w.k2[i] + w.k3[i]) + w.k4[i]);
    }
    check_finite(t1, &w.y_new)
}

struct Rk4Work {
    ytmp: Vec<f64>,
    y_new: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
}

/// Cubic Hermite interpolation on `[t0, t0 + h]` from values and slopes.
#[inline]
fn hermite(t0: f64, h: f64, [y0, f0, y1, f1]: [&[f64]; 4], t: f64, out: &mut [f64]) {
    let s = ((t - t0) / h).clamp(0.0, 1.0);
    let s2 = s * s;
    let s3 = s2 * s;
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    for i in 0..out.len() {
        out[i] = h00 * y0[i] + h * (h10 * f0[i] + h11 * f1[i]) + h01 * y1[i];
    }
}

#[allow(clippy::too_many_arguments)]
fn run_rk4<S: HybridSystem>(
    sys: &mut S,
    h: f64,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    dt_out: f64,
    stats: &mut Stats,
    observer: &mut impl FnMut(&mut S, f64, &[f64]) -> Result<EventAction, S::Error>,
) -> Result<(Vec<f64>, f64), IntegrateError<S::Error>> {
    let n = y0.len();
    let ne = sys.n_events();
    let mut y = y0.to_vec();
    let mut f0 = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    let mut yout = vec![0.0; n];
    let mut g0 = vec![0.0; ne];
    let mut g1 = vec![0.0; ne];
    let mut gtmp = vec![0.0; ne];
    let mut w = Rk4Work {
        ytmp: vec![0.0; n],
        y_new: vec![0.0; n],
        k2: vec![0.0; n],
        k3: vec![0.0; n],
        k4: vec![0.0; n],
    };
    let mut grid = OutputGrid::new(t0, t_end, dt_out);
    let mut t = t0;

    if observer(sys, t, &y).map_err(IntegrateError::System)? == EventAction::Stop || t_end == t0 {
        return Ok((y, t));
    }
    eval_rhs(sys, t, &y, &mut f0, stats)?;
    if ne > 0 {
        sys.events(t, &y, &mut g0);
    }
    let mut bp = next_bp(sys, t, t_end);

    loop {
        let next_out = grid.peek().unwrap_or(t_end);
        let stop = bp.map_or(next_out, |b| b.min(next_out));
        let (hs, t1) = if stop - t <= h * (1.0 + 1e-9) {
            (stop - t, stop)
        } else {
            (h, t + h)
        };
        let step = rk4_step(sys, t, hs, t1, &y, &f0, &mut w, stats)
            .and_then(|()| eval_rhs(sys, t1, &w.y_new, &mut f1, stats));
        if let Err(e) = step {
            return Err(diagnose_rk4(sys, t, hs, &y, &f0, &mut w, e));
        }
        let mut t_new = t1;

        let mut event = None;
        if ne > 0 {
            sys.events(t_new, &w.y_new, &mut g1);
            let (yn, ff0, ff1, yy) = (&w.y_new, &f0, &f1, &y);
            event = earliest_event(sys, t, t_new, &g0, &g1, &mut yout, &mut gtmp, |tt, out| {
                hermite(t, hs, [yy, ff0, yn, ff1], tt, out)
            });
            if let Some((_, te)) = event {
                if te < t_new {
                    // Re-take the step so the state at the event is the
                    // integrator's own solution.
                    stats.rejected += 1;
                    rk4_step(sys, t, te - t, te, &y, &f0, &mut w, stats)?;
                    t_new = te;
                    eval_rhs(sys, t_new, &w.y_new, &mut f1, stats)?;
                }
            }
        }
        stats.accepted += 1;
        sys.on_step(t_new, &w.y_new, grid.peek());
        t = t_new;
        std::mem::swap(&mut y, &mut w.y_new);
        std::mem::swap(&mut f0, &mut f1);

        // RK4 steps never pass an output time, so only an output exactly at
        // `t` can be due.
        if let Some(to) = emit_outputs(
            sys,
            &mut grid,
            t,
            &mut yout,
            |_, out| out.copy_from_slice(&y),
            observer,
        )? {
            return Ok((yout, to));
        }

        if let Some((k, _)) = event {
            stats.events += 1;
            let action = sys.on_event(k, t, &mut y).map_err(IntegrateError::System)?;
            check_finite(t, &y)?;
            stats.restarts += 1;
            eval_rhs(sys, t, &y, &mut f0, stats)?;
            let g_pre = g0[k];
            sys.events(t, &y, &mut g0);
            mask_event(g_pre, &mut g0[k]);
            bp = next_bp(sys, t, t_end);
            if action == EventAction::Stop || t >= t_end {
                return Ok((y, t));
            }
            continue;
        }
        std::mem::swap(&mut g0, &mut g1);
        if t >= t_end {
            return Ok((y, t));
        }
        if bp == Some(t) {
            sys.on_breakpoint(t, &mut y)
                .map_err(IntegrateError::System)?;
            check_finite(t, &y)?;
            stats.restarts += 1;
            eval_rhs(sys, t, &y, &mut f0, stats)?;
            bp = next_bp(sys, t, t_end);
        }
    }
}

/// A failed RK4 step of `h` from `(t, y)`: one step of `h / 64` from the
/// same state getting through is taken as evidence that the failure is numerical (the
/// fixed step too long for the dynamics), and reported as
/// [`IntegrateError::StepTooLong`]; otherwise the original error stands.
fn diagnose_rk4<S: HybridSystem>(
    sys: &mut S,
    t: f64,
    h: f64,
    y: &[f64],
    f0: &[f64],
    w: &mut Rk4Work,
    e: IntegrateError<S::Error>,
) -> IntegrateError<S::Error> {
    let h_short = h / 64.0;
    let mut scratch = Stats::default();
    let mut f1 = vec![0.0; y.len()];
    let short = rk4_step(sys, t, h_short, t + h_short, y, f0, w, &mut scratch)
        .and_then(|()| eval_rhs(sys, t + h_short, &w.y_new, &mut f1, &mut scratch));
    match short {
        Ok(()) if h_short > 0.0 => IntegrateError::StepTooLong {
            t,
            h,
            h_short,
            cause: e.to_string(),
        },
        _ => e,
    }
}

// Dormand-Prince 5(4) coefficients (Hairer, Norsett & Wanner, dopri5.f).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

struct DpWork {
    ytmp: Vec<f64>,
    y_new: Vec<f64>,
    /// Stages k2..k7 (k1 is held outside, FSAL).
    k: [Vec<f64>; 6],
    /// Dense-output coefficients of the last step.
    rcont: [Vec<f64>; 5],
    /// Start time and length of the step `rcont` belongs to.
    dense_t: f64,
    dense_h: f64,
}

impl DpWork {
    fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        Self {
            ytmp: z(),
            y_new: z(),
            k: [z(), z(), z(), z(), z(), z()],
            rcont: [z(), z(), z(), z(), z()],
            dense_t: 0.0,
            dense_h: 1.0,
        }
    }

    /// One DOPRI5 step of length `h` from `(t, y)` with `k1 = f(t, y)`; `t1` is
    /// the end time used for the stages with `c = 1`. Fills `y_new`, `k2..k7`
    /// (`k7 = f(t1, y_new)`) and returns the error norm.
    #[allow(clippy::too_many_arguments)]
    fn step<S: HybridSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        h: f64,
        t1: f64,
        y: &[f64],
        k1: &[f64],
        rtol: f64,
        atol: f64,
        stats: &mut Stats,
    ) -> Result<f64, IntegrateError<S::Error>> {
        let n = y.len();
        let [k2, k3, k4, k5, k6, k7] = &mut self.k;
        let ytmp = &mut self.ytmp;
        for i in 0..n {
            ytmp[i] = y[i] + h * A21 * k1[i];
        }
        eval_rhs(sys, t + C2 * h, ytmp, k2, stats)?;
        for i in 0..n {
            ytmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        eval_rhs(sys, t + C3 * h, ytmp, k3, stats)?;
        for i in 0..n {
            ytmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        eval_rhs(sys, t + C4 * h, ytmp, k4, stats)?;
        for i in 0..n {
            ytmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        eval_rhs(sys, t + C5 * h, ytmp, k5, stats)?;
        for i in 0..n {
            ytmp[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        eval_rhs(sys, t1, ytmp, k6, stats)?;
        let y_new = &mut self.y_new;
        for i in 0..n {
            y_new[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        check_finite(t1, y_new)?;
        eval_rhs(sys, t1, y_new, k7, stats)?;
        let mut sum = 0.0;
        for i in 0..n {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
            sum += (e / sk) * (e / sk);
        }
        Ok((sum / n.max(1) as f64).sqrt())
    }

    /// Prepares Hairer's dense output for the step just taken.
    fn prepare_dense(&mut self, t: f64, h: f64, y: &[f64], k1: &[f64]) {
        let [_, k3, k4, k5, k6, k7] = &self.k;
        let [r0, r1, r2, r3, r4] = &mut self.rcont;
        for i in 0..y.len() {
            let ydiff = self.y_new[i] - y[i];
            let bspl = h * k1[i] - ydiff;
            r0[i] = y[i];
            r1[i] = ydiff;
            r2[i] = bspl;
            r3[i] = ydiff - h * k7[i] - bspl;
            r4[i] =
                h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
        }
        self.dense_t = t;
        self.dense_h = h;
    }
}

/// Evaluates the dense output prepared by [`DpWork::prepare_dense`] at `t`.
#[inline]
fn dense_eval(rcont: &[Vec<f64>; 5], t0: f64, h: f64, t: f64, out: &mut [f64]) {
    let th = ((t - t0) / h).clamp(0.0, 1.0);
    let th1 = 1.0 - th;
    let [r0, r1, r2, r3, r4] = rcont;
    for i in 0..out.len() {
        out[i] = r0[i] + th * (r1[i] + th1 * (r2[i] + th * (r3[i] + th1 * r4[i])));
    }
}

/// Hairer's initial step heuristic (dopri5.f, HINIT); one rhs evaluation.
#[allow(clippy::too_many_arguments)]
fn initial_step<S: HybridSystem>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    f0: &[f64],
    o: &DpOptions,
    ytmp: &mut [f64],
    f1: &mut [f64],
    stats: &mut Stats,
) -> Result<f64, IntegrateError<S::Error>> {
    let n = y.len();
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..n {
        let sk = o.atol + o.rtol * y[i].abs();
        dnf += (f0[i] / sk).powi(2);
        dny += (y[i] / sk).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(o.h_max);
    for i in 0..n {
        ytmp[i] = y[i] + h * f0[i];
    }
    eval_rhs(sys, t + h, ytmp, f1, stats)?;
    let mut der2 = 0.0;
    for i in 0..n {
        let sk = o.atol + o.rtol * y[i].abs();
        der2 += ((f1[i] - f0[i]) / sk).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    Ok((100.0 * h).min(h1).min(o.h_max))
}

#[allow(clippy::too_many_arguments)]
fn run_dopri<S: HybridSystem>(
    sys: &mut S,
    o: &DpOptions,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    dt_out: f64,
    stats: &mut Stats,
    observer: &mut impl FnMut(&mut S, f64, &[f64]) -> Result<EventAction, S::Error>,
) -> Result<(Vec<f64>, f64), IntegrateError<S::Error>> {
    const SAFETY: f64 = 0.9;
    const FAC_MIN: f64 = 0.2;
    const FAC_MAX: f64 = 5.0;
    // Hairer's stiffness test (dopri5.f): checked every NSTIFF accepted
    // steps, and at every step once it has fired.
    const NSTIFF: u64 = 1000;

    let n = y0.len();
    let ne = sys.n_events();
    let mut y = y0.to_vec();
    let mut k1 = vec![0.0; n];
    let mut yout = vec![0.0; n];
    let mut g0 = vec![0.0; ne];
    let mut g1 = vec![0.0; ne];
    let mut gtmp = vec![0.0; ne];
    let mut w = DpWork::new(n);
    let mut grid = OutputGrid::new(t0, t_end, dt_out);
    let mut t = t0;

    if observer(sys, t, &y).map_err(IntegrateError::System)? == EventAction::Stop || t_end == t0 {
        return Ok((y, t));
    }
    eval_rhs(sys, t, &y, &mut k1, stats)?;
    let mut h = match o.h_init {
        Some(h) => h.min(o.h_max),
        None => {
            let [k2, ..] = &mut w.k;
            initial_step(sys, t, &y, &k1, o, &mut w.ytmp, k2, stats)?
        }
    };
    if ne > 0 {
        sys.events(t, &y, &mut g0);
    }
    let mut bp = next_bp(sys, t, t_end);
    let mut last_rejected = false;
    // Consecutive stiff (`iasti`) and non-stiff (`nonsti`) checks.
    let (mut iasti, mut nonsti) = (0u32, 0u32);
    // The last stage failure, reported if the step size collapses on it.
    let mut stage_error: Option<IntegrateError<S::Error>> = None;

    loop {
        if (stats.accepted + stats.rejected) as usize >= o.max_steps {
            return Err(IntegrateError::TooManySteps {
                t,
                max_steps: o.max_steps,
            });
        }
        let stop = bp.unwrap_or(t_end);
        let (hs, t1, land) = if t + 1.01 * h >= stop {
            (stop - t, stop, true)
        } else {
            (h, t + h, false)
        };
        let err = match w.step(sys, t, hs, t1, &y, &k1, o.rtol, o.atol, stats) {
            Ok(err) => err,
            Err(e) => {
                // A stage left the system's domain or came out non-finite:
                // not yet the solution's doing, so shorten the step. If that
                // does not help, the accepted state itself is at the edge,
                // and the error stands.
                stats.rejected += 1;
                last_rejected = true;
                h = hs * FAC_MIN;
                if h < o.h_min.max(1e-14 * t.abs()) {
                    return Err(e);
                }
                stage_error = Some(e);
                continue;
            }
        };
        let fac = if err == 0.0 {
            FAC_MAX
        } else {
            (SAFETY * err.powf(-0.2)).clamp(FAC_MIN, FAC_MAX)
        };

        if err > 1.0 {
            stats.rejected += 1;
            last_rejected = true;
            h = hs * fac;
            if h < o.h_min {
                return Err(stage_error
                    .take()
                    .unwrap_or(IntegrateError::StepTooSmall { t, h }));
            }
            continue;
        }
        stage_error = None;

        // Accepted.
        let mut h_next = hs * if last_rejected { fac.min(1.0) } else { fac };
        if land {
            // A step clipped to land is no evidence against the previous h.
            h_next = h_next.max(h);
        }
        last_rejected = false;
        if stats.accepted % NSTIFF == 0 || iasti > 0 {
            // `h |lambda|` from the last two stages, both at `t1`.
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..n {
                num += (w.k[5][i] - w.k[4][i]).powi(2);
                den += (w.y_new[i] - w.ytmp[i]).powi(2);
            }
            if den > 0.0 && hs * (num / den).sqrt() > 3.25 {
                nonsti = 0;
                iasti += 1;
                // Stiff: an error only if steps of this size would not
                // reach t_end within max_steps (Hairer stops at once; here
                // a stiff run that can finish does).
                let needed = (t_end - t) / hs + (stats.accepted + stats.rejected) as f64;
                if iasti >= 15 && needed > o.max_steps as f64 {
                    return Err(IntegrateError::Stiff { t, h: hs });
                }
            } else {
                nonsti += 1;
                if nonsti == 6 {
                    iasti = 0;
                }
            }
        }
        let mut t_new = t1;
        w.prepare_dense(t, hs, &y, &k1);

        let mut event = None;
        if ne > 0 {
            sys.events(t_new, &w.y_new, &mut g1);
            let (rc, dt, dh) = (&w.rcont, w.dense_t, w.dense_h);
            event = earliest_event(sys, t, t_new, &g0, &g1, &mut yout, &mut gtmp, |tt, out| {
                dense_eval(rc, dt, dh, tt, out)
            });
            if let Some((_, te)) = event {
                if te < t_new {
                    // Re-take the step to land exactly on the event; it is
                    // shorter than an accepted step, so it is accepted as is.
                    stats.rejected += 1;
                    let he = te - t;
                    w.step(sys, t, he, te, &y, &k1, o.rtol, o.atol, stats)?;
                    w.prepare_dense(t, he, &y, &k1);
                    t_new = te;
                }
            }
        }
        stats.accepted += 1;
        sys.on_step(t_new, &w.y_new, grid.peek());
        let t_prev = t;
        t = t_new;
        {
            let (rc, dt, dh, yn) = (&w.rcont, w.dense_t, w.dense_h, &w.y_new);
            let stopped = emit_outputs(
                sys,
                &mut grid,
                t,
                &mut yout,
                |tt, out| {
                    if tt == t {
                        out.copy_from_slice(yn)
                    } else {
                        dense_eval(rc, dt, dh, tt, out)
                    }
                },
                observer,
            )?;
            debug_assert!(t > t_prev);
            if let Some(to) = stopped {
                return Ok((yout, to));
            }
        }
        std::mem::swap(&mut y, &mut w.y_new);
        h = h_next.min(o.h_max);

        if let Some((k, _)) = event {
            stats.events += 1;
            let action = sys.on_event(k, t, &mut y).map_err(IntegrateError::System)?;
            check_finite(t, &y)?;
            stats.restarts += 1;
            eval_rhs(sys, t, &y, &mut k1, stats)?;
            let g_pre = g0[k];
            sys.events(t, &y, &mut g0);
            mask_event(g_pre, &mut g0[k]);
            bp = next_bp(sys, t, t_end);
            if action == EventAction::Stop || t >= t_end {
                return Ok((y, t));
            }
            continue;
        }
        // FSAL: the last stage is f at the new point.
        std::mem::swap(&mut k1, &mut w.k[5]);
        std::mem::swap(&mut g0, &mut g1);
        if t >= t_end {
            return Ok((y, t));
        }
        if land && bp == Some(t) {
            sys.on_breakpoint(t, &mut y)
                .map_err(IntegrateError::System)?;
            check_finite(t, &y)?;
            stats.restarts += 1;
            eval_rhs(sys, t, &y, &mut k1, stats)?;
            bp = next_bp(sys, t, t_end);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Error type of the test systems.
    #[derive(Debug, thiserror::Error)]
    #[error("test system error")]
    struct Never;

    type R<T> = Result<T, Never>;

    fn rk4(h: f64) -> Method {
        Method::Rk4 { h }
    }

    fn dp(rtol: f64, atol: f64, h_max: f64) -> Method {
        Method::DormandPrince(DpOptions {
            rtol,
            atol,
            h_max,
            ..DpOptions::default()
        })
    }

    fn run<S: HybridSystem>(
        s: &mut S,
        m: &Method,
        y0: &[f64],
        t_end: f64,
    ) -> (Vec<f64>, f64, Stats) {
        integrate(s, m, 0.0, y0, t_end, t_end, |_, _, _| {
            Ok(EventAction::Continue)
        })
        .unwrap_or_else(|e| panic!("integration failed: {e}"))
    }

    /// x'' = -x, y = [x, v]; counts its rhs calls.
    #[derive(Default)]
    struct Oscillator {
        calls: u64,
    }
    impl HybridSystem for Oscillator {
        type Error = Never;
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) -> R<()> {
            self.calls += 1;
            d[0] = y[1];
            d[1] = -y[0];
            Ok(())
        }
    }
    /// Error of the oscillator started at [1, 0] against [cos t, -sin t].
    fn osc_err(y: &[f64], t: f64) -> f64 {
        (y[0] - t.cos()).abs().max((y[1] + t.sin()).abs())
    }

    /// y' = -2 t y, y = exp(-t^2).
    struct Gauss;
    impl HybridSystem for Gauss {
        type Error = Never;
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) -> R<()> {
            d[0] = -2.0 * t * y[0];
            Ok(())
        }
    }

    #[test]
    fn rk4_is_fourth_order_on_oscillator() {
        let e: Vec<f64> = [0.1, 0.05, 0.025]
            .iter()
            .map(|&h| {
                let (y, t, _) = run(&mut Oscillator::default(), &rk4(h), &[1.0, 0.0], 10.0);
                assert_eq!(t, 10.0);
                osc_err(&y, t)
            })
            .collect();
        assert!(e[0] > 1e-7, "error too small to measure the order: {e:?}");
        for r in [e[0] / e[1], e[1] / e[2]] {
            assert!((14.0..18.0).contains(&r), "error ratio {r} (errors {e:?})");
        }
    }

    #[test]
    fn dopri_meets_tolerance_and_beats_fixed_steps() {
        let mut prev = (f64::INFINITY, f64::INFINITY);
        for rtol in [1e-6, 1e-9] {
            let m = dp(rtol, rtol, 1.0);
            let (y, t, sg) = run(&mut Gauss, &m, &[1.0], 2.0);
            let eg = (y[0] - (-t * t).exp()).abs();
            let (y, t, so) = run(&mut Oscillator::default(), &m, &[1.0, 0.0], 10.0);
            let eo = osc_err(&y, t);
            assert!(eg < 10.0 * rtol, "gauss rtol {rtol}: error {eg}");
            assert!(eo < 10.0 * rtol, "oscillator rtol {rtol}: error {eo}");
            assert!(
                eg < prev.0 && eo < prev.1,
                "error did not decrease with rtol"
            );
            prev = (eg, eo);
            // A fixed-step RK4 run with as many rhs evaluations misses the
            // tolerance DOPRI met.
            let h_fixed = 10.0 / (so.rhs_evals as f64 / 4.0);
            let (y, t, _) = run(&mut Oscillator::default(), &rk4(h_fixed), &[1.0, 0.0], 10.0);
            assert!(osc_err(&y, t) > eo, "rtol {rtol}: fixed step as good");
            // Far fewer steps than the fixed step needed for the same error:
            // RK4 error ~ 0.017 * h^4 over 10 s (from the order test).
            let h_eq = (eo / 0.017).powf(0.25);
            assert!(
                (so.accepted as f64) < 0.5 * 10.0 / h_eq,
                "rtol {rtol}: {} steps vs {} fixed",
                so.accepted,
                10.0 / h_eq
            );
            assert!(sg.accepted < 200, "gauss took {} steps", sg.accepted);
        }
    }

    #[test]
    fn dense_output_matches_analytic() {
        let mut n = 0usize;
        let mut worst: f64 = 0.0;
        let (_, _, st) = integrate(
            &mut Oscillator::default(),
            &dp(1e-10, 1e-12, 1.0),
            0.0,
            &[1.0, 0.0],
            10.0,
            0.001,
            |_, t, y| {
                assert!(
                    (t - n as f64 * 0.001).abs() < 1e-12,
                    "output time {t} at {n}"
                );
                worst = worst.max(osc_err(y, t));
                n += 1;
                Ok(EventAction::Continue)
            },
        )
        .unwrap();
        assert_eq!(n, 10_001);
        assert!(worst < 1e-7, "dense output error {worst}");
        // Precondition: steps span many outputs, so the interpolant was used.
        assert!(st.accepted < 2000, "{} steps", st.accepted);
    }

    const G: f64 = 9.81;

    /// Falling body y = [height, v], bouncing with restitution 0.8.
    #[derive(Default)]
    struct Ball {
        impacts: Vec<f64>,
        calls: u64,
        stop_after: Option<usize>,
        bp: Option<f64>,
    }
    impl HybridSystem for Ball {
        type Error = Never;
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) -> R<()> {
            self.calls += 1;
            d[0] = y[1];
            d[1] = -G;
            Ok(())
        }
        fn n_events(&self) -> usize {
            1
        }
        fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0];
        }
        fn event_direction(&self, _k: usize) -> Direction {
            Direction::Falling
        }
        fn on_event(&mut self, k: usize, t: f64, y: &mut [f64]) -> R<EventAction> {
            assert_eq!(k, 0);
            self.impacts.push(t);
            y[0] = 0.0;
            y[1] *= -0.8;
            Ok(match self.stop_after {
                Some(n) if self.impacts.len() >= n => EventAction::Stop,
                _ => EventAction::Continue,
            })
        }
        fn next_breakpoint(&self, t: f64) -> Option<f64> {
            self.bp.filter(|&b| b > t)
        }
    }

    #[test]
    fn bouncing_ball_impacts_are_located() {
        let t1 = (2.0 / G).sqrt();
        let t2 = 2.6 * t1; // flight time after the bounce: 2 * 0.8 * G t1 / G
        for m in [rk4(0.01), dp(1e-10, 1e-12, 0.01), dp(1e-8, 1e-10, 1.0)] {
            let mut ball = Ball::default();
            let (y, t, st) = run(&mut ball, &m, &[1.0, 0.0], t2 + 0.1);
            assert_eq!(t, t2 + 0.1);
            assert_eq!(ball.impacts.len(), 2, "{m:?}: {:?}", ball.impacts);
            assert_eq!(st.events, 2);
            assert!(
                (ball.impacts[0] - t1).abs() < 1e-12,
                "{m:?}: {}",
                ball.impacts[0] - t1
            );
            assert!(
                (ball.impacts[1] - t2).abs() < 1e-9,
                "{m:?}: {}",
                ball.impacts[1] - t2
            );
            // After the second bounce: v0 = 0.64 G t1, up from 0.
            let (dt, v0) = (t - t2, 0.64 * G * t1);
            assert!((y[0] - (v0 * dt - 0.5 * G * dt * dt)).abs() < 1e-9);
            assert!((y[1] - (v0 - G * dt)).abs() < 1e-9);

            // Stop from on_event ends the run at the impact.
            let mut ball = Ball {
                stop_after: Some(1),
                ..Ball::default()
            };
            let (y, t, st) = run(&mut ball, &m, &[1.0, 0.0], 2.0);
            assert_eq!(t, ball.impacts[0]);
            assert_eq!((y[0], st.events), (0.0, 1));
        }
    }

    /// y' = y until y = 2 (mode 0), then y' = -2 y (mode 1).
    #[derive(Default)]
    struct Switch {
        mode: u8,
        t_switch: f64,
    }
    impl HybridSystem for Switch {
        type Error = Never;
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) -> R<()> {
            d[0] = if self.mode == 0 { y[0] } else { -2.0 * y[0] };
            Ok(())
        }
        fn n_events(&self) -> usize {
            1
        }
        fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0] - 2.0;
        }
        fn event_direction(&self, _k: usize) -> Direction {
            Direction::Rising
        }
        fn on_event(&mut self, _k: usize, t: f64, _y: &mut [f64]) -> R<EventAction> {
            assert_eq!(self.mode, 0, "switched twice");
            self.mode = 1;
            self.t_switch = t;
            Ok(EventAction::Continue)
        }
    }
    fn switch_exact(t: f64) -> f64 {
        2.0 * (-2.0 * (t - 2f64.ln())).exp()
    }

    #[test]
    fn mode_switch_keeps_order() {
        let e: Vec<f64> = [0.1, 0.05, 0.025]
            .iter()
            .map(|&h| {
                let mut s = Switch::default();
                let (y, t, st) = run(&mut s, &rk4(h), &[1.0], 2.0);
                assert_eq!((s.mode, st.events), (1, 1));
                (y[0] - switch_exact(t)).abs()
            })
            .collect();
        for r in [e[0] / e[1], e[1] / e[2]] {
            assert!((13.0..19.0).contains(&r), "error ratio {r} (errors {e:?})");
        }
        let mut s = Switch::default();
        let (y, t, st) = run(&mut s, &dp(1e-12, 1e-14, 0.1), &[1.0], 2.0);
        assert_eq!(st.events, 1);
        assert!(
            (s.t_switch - 2f64.ln()).abs() < 1e-10,
            "switch at {}",
            s.t_switch
        );
        let err = (y[0] - switch_exact(t)).abs();
        assert!(err < 1e-10, "DOPRI error {err}");
    }

    /// y' = t for t < 1, 1 after; breakpoint at 1 (optional). Records rhs times.
    struct Ramp {
        with_bp: bool,
        times: Vec<f64>,
    }
    impl HybridSystem for Ramp {
        type Error = Never;
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, _y: &[f64], d: &mut [f64]) -> R<()> {
            self.times.push(t);
            d[0] = if t < 1.0 { t } else { 1.0 };
            Ok(())
        }
        fn next_breakpoint(&self, t: f64) -> Option<f64> {
            (self.with_bp && t < 1.0).then_some(1.0)
        }
    }

    #[test]
    fn breakpoints_are_landed_on() {
        let exact = |t: f64| 0.5 + (t - 1.0);
        for m in [rk4(0.35), dp(1e-8, 1e-10, 0.35)] {
            let mut s = Ramp {
                with_bp: false,
                times: vec![],
            };
            let (y, t, _) = run(&mut s, &m, &[0.0], 2.0);
            assert!(
                (y[0] - exact(t)).abs() > 1e-9,
                "{m:?}: precondition: the kink must hurt"
            );

            let mut s = Ramp {
                with_bp: true,
                times: vec![],
            };
            let (y, t, st) = run(&mut s, &m, &[0.0], 2.0);
            assert!(
                (y[0] - exact(t)).abs() < 1e-12,
                "{m:?}: error {}",
                y[0] - exact(t)
            );
            assert_eq!(st.restarts, 1);
            // A step ends exactly at 1.0, before any stage beyond it.
            let first_after = s.times.iter().position(|&x| x > 1.0).unwrap();
            assert!(
                s.times[..first_after].contains(&1.0),
                "{m:?}: no step end at 1.0"
            );
        }
    }

    /// y' = [1, 1], second derivative NaN after t = 0.5.
    struct Poison;
    impl HybridSystem for Poison {
        type Error = Never;
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, _y: &[f64], d: &mut [f64]) -> R<()> {
            d[0] = 1.0;
            d[1] = if t > 0.5 { f64::NAN } else { 1.0 };
            Ok(())
        }
    }

    #[test]
    fn non_finite_derivative_is_an_error() {
        for m in [rk4(0.01), dp(1e-8, 1e-10, 0.01)] {
            match integrate(&mut Poison, &m, 0.0, &[0.0, 0.0], 1.0, 0.1, |_, _, _| {
                Ok(EventAction::Continue)
            }) {
                Err(IntegrateError::NonFinite { t, index }) => {
                    assert_eq!(index, 1);
                    assert!(t > 0.5 && t <= 0.51 + 1e-12, "{m:?}: t = {t}");
                }
                other => panic!("{m:?}: expected NonFinite, got {other:?}"),
            }
        }
        let r = integrate(
            &mut Gauss,
            &rk4(0.1),
            0.0,
            &[f64::INFINITY],
            1.0,
            0.1,
            |_, _, _| Ok(EventAction::Continue),
        );
        assert!(
            matches!(r, Err(IntegrateError::NonFinite { t: 0.0, index: 0 })),
            "{r:?}"
        );
    }

    #[test]
    fn observer_stop_and_invalid_options() {
        for m in [rk4(0.07), dp(1e-8, 1e-10, 1.0)] {
            let mut seen = vec![];
            let (y, t, _) = integrate(
                &mut Oscillator::default(),
                &m,
                0.0,
                &[1.0, 0.0],
                10.0,
                0.1,
                |_, t, _| {
                    seen.push(t);
                    Ok(if t >= 0.3 - 1e-12 {
                        EventAction::Stop
                    } else {
                        EventAction::Continue
                    })
                },
            )
            .unwrap();
            assert_eq!(seen.len(), 4, "{seen:?}");
            assert!((t - 0.3).abs() < 1e-12);
            assert!(osc_err(&y, t) < 1e-5);
        }
        // t_end not on the grid: it is the extra last output.
        let mut seen = vec![];
        integrate(
            &mut Oscillator::default(),
            &rk4(0.1),
            0.0,
            &[1.0, 0.0],
            0.25,
            0.1,
            |_, t, _| {
                seen.push(t);
                Ok(EventAction::Continue)
            },
        )
        .unwrap();
        assert_eq!(seen, vec![0.0, 0.1, 0.2, 0.25]);

        let bad = |m: Method, t_end: f64, dt_out: f64, y0: &[f64], name: &str| match integrate(
            &mut Oscillator::default(),
            &m,
            0.0,
            y0,
            t_end,
            dt_out,
            |_, _, _| Ok(EventAction::Continue),
        ) {
            Err(IntegrateError::InvalidOption(msg)) => assert!(msg.contains(name), "{msg}"),
            other => panic!("expected InvalidOption({name}), got {other:?}"),
        };
        let ok = [1.0, 0.0];
        let with = |f: fn(&mut DpOptions)| {
            let mut o = DpOptions::default();
            f(&mut o);
            Method::DormandPrince(o)
        };
        bad(rk4(0.0), 1.0, 0.1, &ok, "h");
        bad(rk4(-0.1), 1.0, 0.1, &ok, "h");
        bad(rk4(f64::NAN), 1.0, 0.1, &ok, "h");
        bad(rk4(0.1), 1.0, 0.0, &ok, "dt_out");
        bad(rk4(0.1), 1.0, f64::NAN, &ok, "dt_out");
        bad(rk4(0.1), -1.0, 0.1, &ok, "t_end");
        bad(rk4(0.1), f64::NAN, 0.1, &ok, "t_end");
        bad(rk4(0.1), 1.0, 0.1, &[1.0], "y0");
        bad(with(|o| o.rtol = 0.0), 1.0, 0.1, &ok, "rtol");
        bad(with(|o| o.rtol = f64::NAN), 1.0, 0.1, &ok, "rtol");
        bad(with(|o| o.atol = -1.0), 1.0, 0.1, &ok, "atol");
        bad(with(|o| o.h_max = 0.0), 1.0, 0.1, &ok, "h_max");
        bad(with(|o| o.h_min = 1.0), 1.0, 0.1, &ok, "h_min");
        bad(with(|o| o.h_init = Some(0.0)), 1.0, 0.1, &ok, "h_init");
        bad(with(|o| o.max_steps = 0), 1.0, 0.1, &ok, "max_steps");

        let r = integrate(
            &mut Oscillator::default(),
            &with(|o| o.max_steps = 10),
            0.0,
            &ok,
            10.0,
            1.0,
            |_, _, _| Ok(EventAction::Continue),
        );
        assert!(
            matches!(r, Err(IntegrateError::TooManySteps { max_steps: 10, .. })),
            "{r:?}"
        );
    }

    #[test]
    fn counters_are_exact() {
        let t_end = 2.0;
        let cases = [
            (dp(1e-8, 1e-10, 0.05), 1),
            (
                Method::DormandPrince(DpOptions {
                    h_init: Some(0.5),
                    h_max: 1.0,
                    ..DpOptions::default()
                }),
                0,
            ),
            (rk4(0.013), 0),
        ];
        for (m, hinit) in cases {
            let mut ball = Ball {
                bp: Some(0.3),
                ..Ball::default()
            };
            let (_, _, st) = run(&mut ball, &m, &[1.0, 0.0], t_end);
            assert_eq!(st.rhs_evals, ball.calls, "{m:?}");
            assert_eq!(st.events, ball.impacts.len() as u64);
            assert!(st.events >= 2);
            assert_eq!(st.restarts, st.events + 1, "{m:?}: one breakpoint");
            let per_step = if matches!(m, Method::Rk4 { .. }) {
                4
            } else {
                6
            };
            assert_eq!(
                st.rhs_evals,
                per_step * (st.accepted + st.rejected) + 1 + st.restarts + hinit,
                "{m:?}: {st:?}"
            );
        }
        // Error rejections are counted too: a too-large first step.
        let mut osc = Oscillator::default();
        let m = Method::DormandPrince(DpOptions {
            h_init: Some(1.0),
            h_max: 1.0,
            ..DpOptions::default()
        });
        let (_, _, st) = run(&mut osc, &m, &[1.0, 0.0], 10.0);
        assert!(st.rejected > 0);
        assert_eq!(st.rhs_evals, osc.calls);
        assert_eq!(st.rhs_evals, 6 * (st.accepted + st.rejected) + 1);
    }

    /// `y' = -lambda (y - cos t)`: stiff for large `lambda`.
    struct Stiff {
        lambda: f64,
    }

    impl HybridSystem for Stiff {
        type Error = Never;
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, t: f64, y: &[f64], d: &mut [f64]) -> R<()> {
            d[0] = -self.lambda * (y[0] - t.cos());
            Ok(())
        }
    }

    #[test]
    fn a_stiff_problem_too_long_for_the_step_limit_is_reported_as_stiff() {
        let m = Method::DormandPrince(DpOptions {
            rtol: 1e-6,
            atol: 1e-9,
            h_max: 1.0,
            max_steps: 100_000,
            ..DpOptions::default()
        });
        let mut stats = Stats::default();
        let mut s = Stiff { lambda: 1e7 };
        let e = integrate_with_stats(
            &mut s,
            &m,
            0.0,
            &[1.0],
            100.0,
            100.0,
            &mut stats,
            |_, _, _| Ok(EventAction::Continue),
        )
        .unwrap_err();
        match e {
            IntegrateError::Stiff { h, .. } => assert!(h * 1e7 > 2.0 && h * 1e7 < 4.0, "{h}"),
            e => panic!("expected stiffness, got {e}"),
        }
        // The counters are kept up to the error.
        assert!(stats.accepted >= 15 && stats.accepted < 2000, "{stats:?}");
        // Mildly stiff, it runs through (Hairer would stop it).
        let mut s = Stiff { lambda: 1e3 };
        let (y, t, _) = integrate(&mut s, &m, 0.0, &[1.0], 10.0, 10.0, |_, _, _| {
            Ok(EventAction::Continue)
        })
        .unwrap();
        assert_eq!(t, 10.0);
        assert!((y[0] - 10f64.cos()).abs() < 1e-3, "{}", y[0]);
    }

    /// `y' = 1` whose rhs refuses `y > 1` (a domain like a drum's range).
    struct Domain;

    #[derive(Debug, thiserror::Error)]
    #[error("y = {0} out of the domain")]
    struct Out(f64);

    impl HybridSystem for Domain {
        type Error = Out;
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], d: &mut [f64]) -> Result<(), Out> {
            if y[0] > 1.0 {
                return Err(Out(y[0]));
            }
            d[0] = 1.0;
            Ok(())
        }
    }

    #[test]
    fn a_stage_out_of_the_domain_shortens_the_step_until_the_solution_is_there() {
        let m = dp(1e-8, 1e-10, 0.3);
        let mut stats = Stats::default();
        let e = integrate_with_stats(
            &mut Domain,
            &m,
            0.0,
            &[0.0],
            5.0,
            5.0,
            &mut stats,
            |_, _, _| Ok(EventAction::Continue),
        )
        .unwrap_err();
        // The error stands once the accepted state is at the edge, y = t = 1.
        let IntegrateError::System(Out(y)) = e else {
            panic!("expected the domain error, got {e}")
        };
        assert!(y > 1.0 && y < 1.0 + 1e-9, "{y}");
        assert!(stats.accepted > 3 && stats.rejected > 3, "{stats:?}");
    }

    #[test]
    fn a_fixed_step_too_long_for_the_dynamics_is_named() {
        let mut stats = Stats::default();
        let e = integrate_with_stats(
            &mut Stiff { lambda: 1e6 },
            &rk4(0.1),
            0.0,
            &[1.0],
            10.0,
            10.0,
            &mut stats,
            |_, _, _| Ok(EventAction::Continue),
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                IntegrateError::StepTooLong { .. } | IntegrateError::NonFinite { .. }
            ),
            "{e}"
        );
    }
}
