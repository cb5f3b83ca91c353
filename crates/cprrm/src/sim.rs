//! The closed loop, the [`Trace`] it records and the run [`Summary`].
//!
//! [`run`] integrates the closed loop (plant + controller along the
//! reference) for a robot with any number `n` of cables. The plant is one of
//! three ([`Plant`]); its state comes first in the ODE state, the controller
//! states `z` last:
//!
//! - [`Plant::WinchAngles`]: rigid cables with the winch angles as state,
//!   `[theta, thetadot, z]` (`model.md` section 4; 3 cables, square `A`; the
//!   literal eq. (41) map needs it);
//! - [`Plant::Carrier`]: rigid cables in carrier coordinates,
//!   `[p, pdot, z]`, any `n >= 3` (`model.md` section 9);
//! - [`Plant::Elastic`]: elastic cables, `[theta, thetadot, p, pdot, z]`,
//!   any `n`.
//!
//! The drum arc of each winch is held fixed over a step; arc junctions are
//! integration events (`model.md` section 4), so one-sided derivatives are
//! used on each side. What a run records goes through [`Observer`]s: the
//! trace, the summary's reductions, progress and the power balance.

use crate::actuator::Drive;
use crate::control::{
    ControlContext, ControlOutput, Controller, ElasticContext, ReferencePoint, SampledData,
};
use crate::dynamics::{CableModel, Dynamics, DynamicsError, ElasticCable, ElasticOut, Formulation};
use crate::geometry::{CableJacobian, CableVector, DOF_3T};
use crate::integrate::{
    integrate_with_stats, output_times, Direction, EventAction, HybridSystem, IntegrateError,
    Method, Stats,
};
use crate::kinematics::{KinematicsError, WinchStates};
use crate::platform::{self, Pose};
use crate::task::{OrientationProfile, OrientationReference, PointMass, RigidBody, TaskSpace};
use crate::trajectory::{Reference, Trajectory};
use crate::winch::{Accounting, Region, Winch, WinchError, WinchState};
use nalgebra::{SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;
use std::sync::Arc;

/// Cables held inline in a [`Sample`] without a heap allocation.
pub const INLINE_CABLES: usize = 4;

/// Values over the cables of one sample, one per cable (inline up to
/// [`INLINE_CABLES`] cables, so that recording a sample of the paper's or
/// `camera4`'s robot allocates nothing).
pub type CableValues = SmallVec<[f64; INLINE_CABLES]>;

/// One recorded instant of a run. All quantities SI; vectors over the cables
/// have one entry per cable, index `i` being cable/winch `i+1`. `dr_dt` and
/// `dlw_dt` are time derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Time \[s\].
    pub t: f64,
    /// Carrier position `p` \[m\].
    pub p: [f64; 3],
    /// Reference position \[m\].
    pub p_ref: [f64; 3],
    /// Carrier velocity [m/s].
    pub v: [f64; 3],
    /// Reference velocity [m/s].
    pub v_ref: [f64; 3],
    /// Composite speed `|pdot|` [m/s].
    pub vc: f64,
    /// Reference composite speed [m/s].
    pub vc_ref: f64,
    /// Winch angles \[rad\].
    pub theta: CableValues,
    /// Reference winch angles \[rad\].
    pub theta_ref: CableValues,
    /// Winch angular velocities [rad/s].
    pub omega: CableValues,
    /// Reference winch angular velocities [rad/s].
    pub omega_ref: CableValues,
    /// Motor voltages \[V\].
    pub u: CableValues,
    /// Motor currents \[A\].
    pub i: CableValues,
    /// Winch load torques `M_M` [N m].
    pub m: CableValues,
    /// Reference load torques [N m].
    pub m_ref: CableValues,
    /// Cable tensions \[N\] (negative = the rigid model lets the cable push).
    pub tension: CableValues,
    /// Moment arms `R` \[m\].
    pub r: CableValues,
    /// `dR/dt` [m/s].
    pub dr_dt: CableValues,
    /// Free lengths `lw` \[m\].
    pub lw: CableValues,
    /// `dlw/dt` [m/s].
    pub dlw_dt: CableValues,
    /// Inclinations `gamma` \[rad\].
    pub gamma: CableValues,
    /// Winch regions.
    pub region: SmallVec<[Region; INLINE_CABLES]>,
    /// The orientation of a 6-DOF platform (`3R3T`; `None` for a point
    /// mass).
    pub orientation: Option<OrientationSample>,
}

/// The orientation columns of a 6-DOF platform's sample (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationSample {
    /// Angles `(a, b, c)` \[rad\], `R = Rx(a) Ry(b) Rz(c)`.
    pub angles: [f64; 3],
    /// Reference angles \[rad\].
    pub angles_ref: [f64; 3],
    /// Angular velocity `omega` [rad/s].
    pub w: [f64; 3],
    /// Reference angular velocity [rad/s].
    pub w_ref: [f64; 3],
}

/// The orientation columns of a `3R3T` trace, after `vc_ref`: name stems
/// (`a`, `a_ref`, `wx`, `wx_ref`, ...), units and fields.
const ORIENTATION_COLUMNS: usize = 12;

/// The recorded samples of a run, at the output interval.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Samples in time order.
    pub samples: Vec<Sample>,
}

/// The values of one trace column.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnValues {
    /// Numbers, in the column's unit.
    Numbers(Vec<f64>),
    /// Names (the winch regions `con`/`smvar`).
    Names(Vec<&'static str>),
}

/// One column of a trace: its name (as in `trace.csv`), unit and values.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Column name, e.g. `T2` (cable numbers are 1-based).
    pub name: String,
    /// SI unit (`m`, `m/s`, `rad`, `V`, `A`, `N m`, `N`, `s`, or `-`).
    pub unit: &'static str,
    /// The values, one per sample.
    pub values: ColumnValues,
}

/// A per-cable quantity of a [`Sample`]: column stem, unit and accessor.
type CableField = (&'static str, &'static str, fn(&Sample) -> &CableValues);

/// The per-cable columns, in `trace.csv` order.
const CABLE_FIELDS: [CableField; 14] = [
    ("theta{}", "rad", |s| &s.theta),
    ("theta{}_ref", "rad", |s| &s.theta_ref),
    ("omega{}", "rad/s", |s| &s.omega),
    ("omega{}_ref", "rad/s", |s| &s.omega_ref),
    ("u{}", "V", |s| &s.u),
    ("i{}", "A", |s| &s.i),
    ("M{}", "N m", |s| &s.m),
    ("M{}_ref", "N m", |s| &s.m_ref),
    ("T{}", "N", |s| &s.tension),
    ("R{}", "m", |s| &s.r),
    ("dR{}", "m/s", |s| &s.dr_dt),
    ("lw{}", "m", |s| &s.lw),
    ("dlw{}", "m/s", |s| &s.dlw_dt),
    ("gamma{}", "rad", |s| &s.gamma),
];

impl Trace {
    /// Number of cables of the recorded robot (0 for an empty trace).
    pub fn n_cables(&self) -> usize {
        self.samples.first().map_or(0, |s| s.tension.len())
    }

    /// Whether the trace is of a 6-DOF platform (it has orientation
    /// columns).
    pub fn is_platform(&self) -> bool {
        self.samples
            .first()
            .is_some_and(|s| s.orientation.is_some())
    }

    /// [`Trace::column_names`] of this trace's robot.
    pub fn names(&self) -> Vec<(String, &'static str)> {
        Self::column_names_of(self.n_cables(), self.is_platform())
    }

    /// Column names with units, in `trace.csv` order, for a robot of `n`
    /// cables: `t`, the carrier position, velocity and speed with their
    /// references, then per cable (numbered 1..n) the winch angles, rates,
    /// voltages, currents, torques, tensions, moment arms, free lengths,
    /// inclinations and regions.
    pub fn column_names(n: usize) -> Vec<(String, &'static str)> {
        Self::column_names_of(n, false)
    }

    /// [`Trace::column_names`] for a point mass (`platform = false`) or a
    /// 6-DOF platform, whose trace has the orientation columns
    /// `a, b, c, a_ref, b_ref, c_ref` \[rad\] (`R = Rx(a) Ry(b) Rz(c)`) and
    /// `wx, wy, wz, wx_ref, wy_ref, wz_ref` [rad/s] after `vc_ref`.
    pub fn column_names_of(n: usize, platform: bool) -> Vec<(String, &'static str)> {
        let mut out: Vec<(String, &'static str)> = vec![("t".into(), "s")];
        for (stem, unit) in [("", "m"), ("_ref", "m")] {
            for a in ["x", "y", "z"] {
                out.push((format!("{a}{stem}"), unit));
            }
        }
        for (stem, unit) in [("", "m/s"), ("_ref", "m/s")] {
            for a in ["vx", "vy", "vz"] {
                out.push((format!("{a}{stem}"), unit));
            }
        }
        out.push(("vc".into(), "m/s"));
        out.push(("vc_ref".into(), "m/s"));
        if platform {
            for (names, unit) in [
                (["a", "b", "c"], "rad"),
                (["a_ref", "b_ref", "c_ref"], "rad"),
                (["wx", "wy", "wz"], "rad/s"),
                (["wx_ref", "wy_ref", "wz_ref"], "rad/s"),
            ] {
                for a in names {
                    out.push((a.into(), unit));
                }
            }
        }
        for (stem, unit, _) in CABLE_FIELDS {
            for i in 1..=n {
                out.push((stem.replace("{}", &i.to_string()), unit));
            }
        }
        for i in 1..=n {
            out.push((format!("region{i}"), "-"));
        }
        out
    }

    /// The trace as columns (struct of arrays), with names and units, in
    /// `trace.csv` order (see [`Trace::column_names`]). One pass over the
    /// samples, through a [`ColumnRecorder`].
    pub fn columns(&self) -> Vec<Column> {
        let mut rec = ColumnRecorder::with_capacity(self.samples.len());
        for s in &self.samples {
            rec.push(s);
        }
        rec.into_columns()
    }

    /// The trace of `columns`, as [`Trace::columns`] gives them (the round
    /// trip is exact): the names must be those of [`Trace::column_names`]
    /// for some number of cables, in order, all of one length.
    ///
    /// # Errors
    /// A message naming the first column that is missing, misnamed, of
    /// another length or kind, or a region that is not `con`/`smvar`.
    pub fn from_columns(columns: &[Column]) -> Result<Trace, String> {
        let len = columns.len();
        let platform = columns.get(15).is_some_and(|c| c.name == "a");
        let head = if platform {
            15 + ORIENTATION_COLUMNS
        } else {
            15
        };
        if len < head || (len - head) % 15 != 0 {
            return Err(format!(
                "{len} columns: a trace has {head} + 15 n (n cables)"
            ));
        }
        let n = (len - head) / 15;
        let names = Self::column_names_of(n, platform);
        let m = columns.first().map_or(0, |c| c.len());
        let mut numbers: Vec<&[f64]> = Vec::with_capacity(len - n);
        let mut regions: Vec<&[&'static str]> = Vec::with_capacity(n);
        for (c, (name, _)) in columns.iter().zip(&names) {
            if &c.name != name {
                return Err(format!("column `{}` where `{name}` belongs", c.name));
            }
            if c.len() != m {
                return Err(format!(
                    "column `{name}` has {} values, `t` has {m}",
                    c.len()
                ));
            }
            match (&c.values, numbers.len() < len - n) {
                (ColumnValues::Numbers(v), true) => numbers.push(v),
                (ColumnValues::Names(v), false) => regions.push(v),
                _ => return Err(format!("column `{name}` holds the wrong kind of values")),
            }
        }
        let cable = |first: usize, k: usize| -> CableValues {
            (0..n).map(|i| numbers[first + i][k]).collect()
        };
        let xyz = |first: usize, k: usize| [0, 1, 2].map(|a| numbers[first + a][k]);
        let mut samples = Vec::with_capacity(m);
        for k in 0..m {
            let region = (0..n)
                .map(|i| {
                    [Region::Con, Region::Smvar]
                        .into_iter()
                        .find(|r| r.as_str() == regions[i][k])
                        .ok_or_else(|| {
                            format!(
                                "column `region{}` row {k}: `{}` is not con or smvar",
                                i + 1,
                                regions[i][k]
                            )
                        })
                })
                .collect::<Result<_, _>>()?;
            let c = |j: usize| cable(head + j * n, k);
            let orientation = platform.then(|| OrientationSample {
                angles: xyz(15, k),
                angles_ref: xyz(18, k),
                w: xyz(21, k),
                w_ref: xyz(24, k),
            });
            samples.push(Sample {
                orientation,
                t: numbers[0][k],
                p: xyz(1, k),
                p_ref: xyz(4, k),
                v: xyz(7, k),
                v_ref: xyz(10, k),
                vc: numbers[13][k],
                vc_ref: numbers[14][k],
                theta: c(0),
                theta_ref: c(1),
                omega: c(2),
                omega_ref: c(3),
                u: c(4),
                i: c(5),
                m: c(6),
                m_ref: c(7),
                tension: c(8),
                r: c(9),
                dr_dt: c(10),
                lw: c(11),
                dlw_dt: c(12),
                gamma: c(13),
                region,
            });
        }
        Ok(Trace { samples })
    }
}

impl Column {
    /// Number of values.
    pub fn len(&self) -> usize {
        match &self.values {
            ColumnValues::Numbers(v) => v.len(),
            ColumnValues::Names(v) => v.len(),
        }
    }

    /// Whether the column holds no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Records the trace as columns (struct of arrays) while the run goes, in
/// [`Trace::columns`]' order, without keeping the samples: for front ends
/// that hand columns on (numpy arrays), with no conversion after the run.
/// [`ColumnRecorder::into_columns`] gives them, named and with units. Like
/// the [`TraceRecorder`], it grows by fallible reservations: columns that
/// do not fit in memory end the run as failed ([`Observer::failure`]).
#[derive(Debug, Default)]
pub struct ColumnRecorder {
    /// Samples to reserve room for.
    capacity: usize,
    /// Samples every column has room for.
    room: usize,
    /// Samples that could not be allocated (`Some(len)` once it failed).
    failed_at: Option<usize>,
    /// Cables of the recorded robot (set by the first sample).
    n: usize,
    /// Whether the robot is a 6-DOF platform (set by the first sample).
    platform: bool,
    /// The numeric columns, in order.
    numbers: Vec<Vec<f64>>,
    /// The region columns, one per cable.
    regions: Vec<Vec<&'static str>>,
}

impl ColumnRecorder {
    /// A recorder with room for `samples` samples.
    pub fn with_capacity(samples: usize) -> Self {
        Self {
            capacity: samples,
            ..Self::default()
        }
    }

    /// A recorder with room for the samples a run of `model` records.
    pub fn for_model(model: &Model) -> Self {
        Self::with_capacity(trace_capacity(model).unwrap_or(0))
    }

    /// Samples recorded.
    pub fn len(&self) -> usize {
        self.numbers.first().map_or(0, Vec::len)
    }

    /// Whether no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Room for `more` samples in every column; `false` (and the failure
    /// noted) when the memory cannot be had.
    #[cold]
    fn grow(&mut self, more: usize) -> bool {
        if self.failed_at.is_some() {
            return false;
        }
        let len = self.len();
        let ok = self
            .numbers
            .iter_mut()
            .all(|c| c.try_reserve_exact(more).is_ok())
            && self
                .regions
                .iter_mut()
                .all(|c| c.try_reserve_exact(more).is_ok());
        if !ok {
            self.failed_at = Some(len + more);
            return false;
        }
        self.room = self
            .numbers
            .iter()
            .map(Vec::capacity)
            .chain(self.regions.iter().map(Vec::capacity))
            .min()
            .unwrap_or(0);
        true
    }

    /// Append one sample (nothing once the memory ran out: see
    /// [`Observer::failure`]).
    pub fn push(&mut self, s: &Sample) {
        if self.numbers.is_empty() {
            self.n = s.tension.len();
            self.platform = s.orientation.is_some();
            let head = if self.platform {
                15 + ORIENTATION_COLUMNS
            } else {
                15
            };
            self.numbers = vec![Vec::new(); head + 14 * self.n];
            self.regions = vec![Vec::new(); self.n];
            if !self.grow(self.capacity.max(1)) {
                return;
            }
        }
        if self.len() == self.room && !self.grow(self.len().max(1024)) {
            return;
        }
        debug_assert_eq!(s.tension.len(), self.n, "one robot per recorder");
        let mut cols = self.numbers.iter_mut();
        let mut put = |values: &[f64]| {
            // `values` first: zip stops on it without taking a column.
            for (v, c) in values.iter().zip(cols.by_ref()) {
                c.push(*v);
            }
        };
        put(&[s.t]);
        for xyz in [&s.p, &s.p_ref, &s.v, &s.v_ref] {
            put(xyz);
        }
        put(&[s.vc, s.vc_ref]);
        if self.platform {
            let o = s.orientation.unwrap_or(OrientationSample {
                angles: [f64::NAN; 3],
                angles_ref: [f64::NAN; 3],
                w: [f64::NAN; 3],
                w_ref: [f64::NAN; 3],
            });
            for xyz in [&o.angles, &o.angles_ref, &o.w, &o.w_ref] {
                put(xyz);
            }
        }
        for (_, _, field) in CABLE_FIELDS {
            put(field(s));
        }
        for (col, r) in self.regions.iter_mut().zip(&s.region) {
            col.push(r.as_str());
        }
    }

    /// The columns, named and with units as in `trace.csv` (every column,
    /// empty, for a robot of no cables if nothing was recorded).
    pub fn into_columns(self) -> Vec<Column> {
        let names = Trace::column_names_of(self.n, self.platform);
        let numbers = if self.numbers.is_empty() {
            vec![Vec::new(); names.len()]
        } else {
            self.numbers
        };
        let values = numbers
            .into_iter()
            .map(ColumnValues::Numbers)
            .chain(self.regions.into_iter().map(ColumnValues::Names));
        names
            .into_iter()
            .zip(values)
            .map(|((name, unit), values)| Column { name, unit, values })
            .collect()
    }
}

impl Observer for ColumnRecorder {
    fn wants_samples(&self) -> bool {
        true
    }
    fn sample(&mut self, sample: &Sample, _power: Option<&PowerBalance>) {
        self.push(sample);
    }
    fn keep_going(&self) -> bool {
        self.failed_at.is_none()
    }
    fn failure(&self) -> Option<String> {
        self.failed_at.map(|n| {
            let head = if self.platform {
                15 + ORIENTATION_COLUMNS
            } else {
                15
            };
            let bytes = (head + 15 * self.n) * std::mem::size_of::<f64>();
            format!(
                "the trace does not fit in memory: {n} samples of {bytes} bytes ({:.0} MiB) could not be allocated; raise simulation.output_interval_s or lower simulation.duration_s",
                n as f64 * bytes as f64 / (1u64 << 20) as f64
            )
        })
    }
}

/// Errors of a simulation run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The model failed (singular map, kinematics out of range, ...).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The integrator failed.
    #[error("{0}")]
    Integrate(String),
    /// Invalid run options.
    #[error("{0}")]
    Invalid(String),
    /// A numerical failure (a blow-up to non-finite values, a stiff
    /// problem, a step too long): not a physical event. The message names
    /// the keys that likely cause it.
    #[error("{0}")]
    Numerical(String),
}

/// The name of state `index` of `plant` for `n` cables, 1-based per cable
/// (`thetadot2`, `pz`), with its unit.
fn state_name(plant: Plant, n: usize, platform: bool, index: usize) -> String {
    let xyz = ["x", "y", "z"];
    let body = if platform { 13 } else { 6 };
    let (angles, carrier) = match plant {
        Plant::WinchAngles => (Some(0), None),
        Plant::Carrier => (None, Some(0)),
        Plant::Elastic(_) => (Some(0), Some(2 * n)),
    };
    if let Some(a) = angles {
        if (a..a + n).contains(&index) {
            return format!("theta{} [rad]", index - a + 1);
        }
        if (a + n..a + 2 * n).contains(&index) {
            return format!("thetadot{} [rad/s]", index - a - n + 1);
        }
    }
    if let Some(c) = carrier {
        if (c..c + 3).contains(&index) {
            return format!("carrier position {} [m]", xyz[index - c]);
        }
        if platform {
            if (c + 3..c + 7).contains(&index) {
                return format!(
                    "platform quaternion q{} [-]",
                    ["w", "x", "y", "z"][index - c - 3]
                );
            }
            if (c + 7..c + 10).contains(&index) {
                return format!("platform velocity v{} [m/s]", xyz[index - c - 7]);
            }
            if (c + 10..c + 13).contains(&index) {
                return format!("platform angular velocity w{} [rad/s]", xyz[index - c - 10]);
            }
        } else if (c + 3..c + 6).contains(&index) {
            return format!("carrier velocity v{} [m/s]", xyz[index - c - 3]);
        }
    }
    format!("controller state {}", index + 1 - plant.dim(n, body))
}

/// The model's fastest time constant and the keys that set it: where a
/// numerical failure most likely comes from.
fn stiffness_hint(model: &Model) -> String {
    let mut fastest: Option<(f64, String)> = None;
    let mut consider = |tau: f64, what: String| {
        if tau.is_finite() && fastest.as_ref().is_none_or(|(t, _)| tau < *t) {
            fastest = Some((tau, what));
        }
    };
    for (i, d) in model.dynamics.drives.iter().enumerate() {
        let c = d.coefficients();
        let m = &d.motor;
        let friction = d.gear.ratio * m.resistance_ohm * m.viscous_friction_nm_s_per_rad
            / m.torque_constant_nm_per_a;
        let keys = if friction > d.gear.ratio * m.back_emf_v_s_per_rad {
            format!(
                "motor.viscous_friction_nm_s_per_rad = {:e} N m s/rad against the inertias motor.rotor_inertia_kg_m2 = {:e} kg m^2 and gear.drum_inertia_kg_m2",
                m.viscous_friction_nm_s_per_rad, m.rotor_inertia_kg_m2
            )
        } else {
            format!(
                "motor.back_emf_v_s_per_rad, motor.torque_constant_nm_per_a and motor.resistance_ohm against the inertias motor.rotor_inertia_kg_m2 = {:e} kg m^2 and gear.drum_inertia_kg_m2, with gear.ratio and gear.efficiency",
                m.rotor_inertia_kg_m2
            )
        };
        consider(
            c.g_v / c.l_v,
            format!("the drive of cable {} (G_v / L_v), set by {keys}", i + 1),
        );
    }
    if let Plant::Elastic(e) = model.plant() {
        let l = model
            .dynamics
            .kin
            .lengths
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let m = model.dynamics.carrier.mass_kg;
        consider(
            (m * l / e.ea_n).sqrt(),
            format!(
                "the elastic cable (sqrt(m L / EA)), set by model.elastic.ea_n = {:e} N and carrier.mass_kg = {:e} kg",
                e.ea_n, m
            ),
        );
    }
    match fastest {
        Some((tau, what)) => format!(
            "the model's fastest time constant is {tau:.3e} s, {what} (the paper's drive: 5.5e-3 s): check those keys, and the controller gains (controller.kp, controller.kd), whose very high values make the closed loop stiff too"
        ),
        None => "check the motor, gear and carrier keys for implausible values".to_string(),
    }
}

/// An integrator error as a run error: a numerical failure names the
/// state and the keys that likely cause it.
fn integrate_error(model: &Model, plant: Plant, e: IntegrateError<DynamicsError>) -> SimError {
    match e {
        IntegrateError::System(d) => SimError::Dynamics(d),
        IntegrateError::NonFinite { t, index } => SimError::Numerical(format!(
            "the state {} became non-finite at t = {t:.6} s: a numerical blow-up, not a physical event; {}",
            state_name(plant, model.n_cables(), model.platform.is_some(), index),
            stiffness_hint(model)
        )),
        e @ IntegrateError::TooManySteps { .. } => SimError::Numerical(format!(
            "{e} (simulation.max_steps): a numerical failure, not a physical event; the step size collapsed, as when very high controller gains make the clamped voltage switch at every step; {}; raise simulation.max_steps only if the run needs that many steps",
            stiffness_hint(model)
        )),
        e @ (IntegrateError::Stiff { .. }
        | IntegrateError::StepTooLong { .. }
        | IntegrateError::StepTooSmall { .. }) => SimError::Numerical(format!(
            "{e}: a numerical failure, not a physical event; {}",
            stiffness_hint(model)
        )),
        other => SimError::Integrate(other.to_string()),
    }
}

/// Whether every number of `s` is finite: a sum is finite only if its terms
/// are (a sum that overflows says no, and the caller then looks closer).
#[inline]
// All 14 fields at one cable index per pass: a range loop reads clearest.
#[allow(clippy::needless_range_loop)]
fn sample_is_finite(s: &Sample) -> bool {
    let n = s.tension.len();
    let f: [&[f64]; 14] = [
        &s.theta,
        &s.theta_ref,
        &s.omega,
        &s.omega_ref,
        &s.u,
        &s.i,
        &s.m,
        &s.m_ref,
        &s.tension,
        &s.r,
        &s.dr_dt,
        &s.lw,
        &s.dlw_dt,
        &s.gamma,
    ];
    if f.iter().any(|v| v.len() != n) {
        return false;
    }
    let mut acc = s.t + s.vc + s.vc_ref;
    for k in 0..3 {
        acc += s.p[k] + s.p_ref[k] + s.v[k] + s.v_ref[k];
    }
    if let Some(o) = &s.orientation {
        for k in 0..3 {
            acc += o.angles[k] + o.angles_ref[k] + o.w[k] + o.w_ref[k];
        }
    }
    for i in 0..n {
        acc += f[0][i] + f[1][i] + f[2][i] + f[3][i] + f[4][i] + f[5][i] + f[6][i];
        acc += f[7][i] + f[8][i] + f[9][i] + f[10][i] + f[11][i] + f[12][i] + f[13][i];
    }
    acc.is_finite()
}

/// The first trace column of `s` holding a non-finite value, by its
/// `trace.csv` name.
fn non_finite_column(s: &Sample) -> Option<String> {
    if sample_is_finite(s) {
        return None;
    }
    let bad = |v: &[f64]| v.iter().any(|x| !x.is_finite());
    if !s.t.is_finite() {
        return Some("t".into());
    }
    for (name, v) in [
        ("x", &s.p[..]),
        ("x_ref", &s.p_ref[..]),
        ("vx", &s.v[..]),
        ("vx_ref", &s.v_ref[..]),
    ] {
        if bad(v) {
            return Some(format!("the carrier column {name} (or its y, z)"));
        }
    }
    if !(s.vc.is_finite() && s.vc_ref.is_finite()) {
        return Some("vc".into());
    }
    if let Some(o) = &s.orientation {
        for (name, v) in [
            ("a", &o.angles[..]),
            ("a_ref", &o.angles_ref[..]),
            ("wx", &o.w[..]),
            ("wx_ref", &o.w_ref[..]),
        ] {
            if bad(v) {
                return Some(format!("the platform column {name} (or its siblings)"));
            }
        }
    }
    for (stem, _, field) in CABLE_FIELDS {
        if let Some(i) = field(s).iter().position(|x| !x.is_finite()) {
            return Some(stem.replace("{}", &(i + 1).to_string()));
        }
    }
    None
}

impl From<IntegrateError<DynamicsError>> for SimError {
    fn from(e: IntegrateError<DynamicsError>) -> Self {
        match e {
            IntegrateError::System(d) => SimError::Dynamics(d),
            other => SimError::Integrate(other.to_string()),
        }
    }
}

/// Which state describes rigid cables (`model.cable = "rigid"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize, Default)]
pub enum RigidState {
    /// The winch angles `theta`, with the carrier from the forward
    /// kinematics (`model.md` section 4): 3 cables only. The paper's
    /// formulation, and the only one for the literal eq. (41) map.
    #[serde(rename = "winch-angles")]
    WinchAngles,
    /// The carrier's position and velocity, with `theta = IK(x)` (`model.md`
    /// section 9): any `n >= 3`.
    #[serde(rename = "carrier")]
    Carrier,
    /// [`RigidState::WinchAngles`] for 3 cables, else
    /// [`RigidState::Carrier`] (default).
    #[default]
    #[serde(rename = "auto")]
    Auto,
}

impl RigidState {
    /// All choices.
    pub const ALL: [RigidState; 3] = [
        RigidState::Auto,
        RigidState::WinchAngles,
        RigidState::Carrier,
    ];

    /// Name used in scenarios.
    pub fn as_str(self) -> &'static str {
        match self {
            RigidState::WinchAngles => "winch-angles",
            RigidState::Carrier => "carrier",
            RigidState::Auto => "auto",
        }
    }
}

/// The plant a run integrates: the cable model and, for rigid cables, the
/// state that describes them. One interface for all three: the closed loop
/// asks it for the winch states, the accelerations and the tensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plant {
    /// Rigid cables, state `[theta, thetadot]` (3 cables).
    WinchAngles,
    /// Rigid cables, state `[p, pdot]` (any `n >= 3`).
    Carrier,
    /// Elastic cables, state `[theta, thetadot, p, pdot]` (any `n`).
    Elastic(ElasticCable),
}

impl Plant {
    /// The plant of `cable` with rigid state `rigid` for an `n`-cable robot.
    pub fn select(cable: CableModel, rigid: RigidState, n: usize) -> Self {
        match (cable, rigid) {
            (CableModel::Elastic(c), _) => Plant::Elastic(c),
            (CableModel::Rigid, RigidState::WinchAngles) => Plant::WinchAngles,
            (CableModel::Rigid, RigidState::Carrier) => Plant::Carrier,
            (CableModel::Rigid, RigidState::Auto) => {
                if n == 3 {
                    Plant::WinchAngles
                } else {
                    Plant::Carrier
                }
            }
        }
    }

    /// Short name (`winch-angles`, `carrier`, `elastic`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Plant::WinchAngles => "winch-angles",
            Plant::Carrier => "carrier",
            Plant::Elastic(_) => "elastic",
        }
    }

    /// Number of plant states for `n` cables and a body of `body` states
    /// (6 for a point mass, 13 for a rigid body).
    pub fn dim(&self, n: usize, body: usize) -> usize {
        match self {
            Plant::WinchAngles => 2 * n,
            Plant::Carrier => body,
            Plant::Elastic(_) => 2 * n + body,
        }
    }

    /// Whether the winch angles are states (else they follow from `p`).
    fn angles_are_states(&self) -> bool {
        !matches!(self, Plant::Carrier)
    }

    /// Check that this plant can simulate `dynamics`; the message names the
    /// keys to change.
    pub fn check(&self, dynamics: &Dynamics, platform: bool) -> Result<(), SimError> {
        let n = dynamics.kin.n();
        if platform && matches!(self, Plant::WinchAngles) {
            return Err(SimError::Invalid(
                "model.rigid_state = \"winch-angles\" is the 3-cable point mass's state; a 6-DOF platform (robot.pattern = \"3R3T\") runs in carrier coordinates: use \"carrier\" or \"auto\"".into(),
            ));
        }
        if platform && n < 6 && !matches!(self, Plant::Elastic(_)) {
            return Err(SimError::Invalid(format!(
                "a 6-DOF platform with rigid cables needs at least 6 cables (a full-rank n x 6 A), this one has {n}: add [[cable]] tables or use model.cable = \"elastic\""
            )));
        }
        let literal = dynamics.formulation == Formulation::Paper;
        if literal && !dynamics.kin.geometry.is_cprrm() {
            return Err(SimError::Invalid(format!(
                "model.formulation = \"paper\" (the literal eq. (41) map) is defined only for the 3-cable CPRRM of the paper; this robot has {n} cables on its own routes: use formulation \"exact\" or \"paper-vw\""
            )));
        }
        match self {
            Plant::WinchAngles if n != 3 => Err(SimError::Invalid(format!(
                "model.rigid_state = \"winch-angles\" needs exactly 3 cables (a square A), this robot has {n}: use \"carrier\" or \"auto\""
            ))),
            Plant::Carrier if literal => Err(SimError::Invalid(
                "model.formulation = \"paper\" (the literal eq. (41) map) needs model.rigid_state = \"winch-angles\" (or \"auto\")".into(),
            )),
            Plant::Elastic(_) if literal => Err(SimError::Invalid(
                "the literal eq. (41) torque map (formulation `paper`) needs rigid cables; use `exact` or `paper-vw` with elastic cables".into(),
            )),
            _ => Ok(()),
        }
    }
}

/// Everything a run needs: the plant, the reference, the controller and the
/// integration settings.
#[derive(Clone)]
pub struct Model {
    /// Plant dynamics (kinematics with the robot's routes and winches,
    /// carrier, one drive per cable, formulation).
    pub dynamics: Dynamics,
    /// The controller's model of the dynamics (`[controller.model]`): what
    /// the controller believes, seen by it through
    /// [`ControlContext::dynamics`]; equal to `dynamics` without overrides.
    pub controller_dynamics: Dynamics,
    /// The controller's sensors (offsets and noise of sampled data).
    pub sensors: crate::noise::Sensors,
    /// Cable model.
    pub cable: CableModel,
    /// The state of rigid cables (default [`RigidState::Auto`]).
    pub rigid_state: RigidState,
    /// Reference trajectory of the carrier.
    pub trajectory: Arc<dyn Trajectory>,
    /// Controller of the winch drives.
    pub controller: Arc<dyn Controller>,
    /// Sampled-data control (`None`: continuous time, the paper's).
    pub sampling: Option<SampledData>,
    /// Initial carrier position \[m\] (at rest).
    pub p0: Vector3<f64>,
    /// Initial winch angles \[rad\] (from the calibration), one per cable.
    pub theta0: CableVector,
    /// Simulated time \[s\] (paper: 6.3).
    pub t_end_s: f64,
    /// Output (trace) interval \[s\] (default 1e-3).
    pub dt_out_s: f64,
    /// Integration method.
    pub method: Method,
    /// Rated motor voltage \[V\] (for the summary's margin).
    pub rated_voltage_v: f64,
    /// Tracking limit \[m\]: the run's tracking is lost (a verdict reason)
    /// where `|p_ref - p|` exceeds it (`simulation.tracking_limit_m`,
    /// default [`DEFAULT_TRACKING_LIMIT_M`]).
    pub tracking_limit_m: f64,
    /// The rigid body and its reference orientation for a 6-DOF platform
    /// (`3R3T`); `None` for a point mass (`3T`), whose mass is
    /// `dynamics.carrier`'s. For a platform, `dynamics.carrier` holds the
    /// platform's mass and gravity too.
    pub platform: Option<PlatformBody>,
    /// The rigid body the controller believes in (`[controller.model.platform]`,
    /// else the plant's); `None` for a point mass.
    pub controller_platform: Option<RigidBody>,
    /// How the run starts (`simulation.start`).
    pub start: Start,
    /// Tension limits `(min, max)` \[N\] per cable, against which the
    /// summary judges the tensions (`tension.min_n`, `tension.max_n` and
    /// the per-cable overrides; empty: 0 to infinity).
    pub tension_limits_n: Vec<(f64, f64)>,
    /// The severity of each finding kind (`[verdict]`).
    pub severities: Severities,
}

/// The body of a 6-DOF platform in a [`Model`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformBody {
    /// Mass, inertia and centre of mass, with gravity.
    pub body: RigidBody,
    /// The reference orientation along the path.
    pub orientation: OrientationProfile,
    /// Orientation tracking limit \[rad\] (`simulation.tracking_limit_rad`):
    /// tracking is lost where the angle of `R_ref R^T` exceeds it.
    pub tracking_limit_rad: f64,
}

/// Default tracking limit \[m\] (`simulation.tracking_limit_m`): 10 mm,
/// about six times the paper case's largest error (1.76 mm), so that a
/// run tracking as well as the case study is `ok` and one that drifts by
/// centimetres (a motor on its clamp) is not.
pub const DEFAULT_TRACKING_LIMIT_M: f64 = 0.01;

impl Model {
    /// Number of cables `n`.
    pub fn n_cables(&self) -> usize {
        self.dynamics.kin.n()
    }

    /// The plant this model runs on.
    pub fn plant(&self) -> Plant {
        Plant::select(self.cable, self.rigid_state, self.n_cables())
    }

    /// Degrees of freedom of the task space: 3 (`3T`) or 6 (`3R3T`).
    pub fn dof(&self) -> usize {
        if self.platform.is_some() {
            6
        } else {
            3
        }
    }

    /// The reference orientation at `t` \[s\] (the identity at rest for a
    /// point mass), on the path's own time scaling.
    pub fn reference_orientation(&self, t: f64) -> OrientationReference {
        match &self.platform {
            None => OrientationReference::identity(),
            Some(pb) => {
                let (s, sdot, sddot) = self.trajectory.progress(t);
                pb.orientation.eval(s, sdot, sddot)
            }
        }
    }

    /// The reference pose at `t` \[s\].
    pub fn reference_pose(&self, t: f64) -> Pose {
        Pose::new(self.trajectory.eval(t).p, self.reference_orientation(t).q)
    }
}

impl std::fmt::Debug for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Model")
            .field("dynamics", &self.dynamics)
            .field("cable", &self.cable)
            .field("rigid_state", &self.rigid_state)
            .field("controller", &self.controller.name())
            .field("sampling", &self.sampling)
            .field("p0", &self.p0)
            .field("theta0", &self.theta0)
            .field("t_end_s", &self.t_end_s)
            .field("dt_out_s", &self.dt_out_s)
            .field("method", &self.method)
            .field("rated_voltage_v", &self.rated_voltage_v)
            .field("tracking_limit_m", &self.tracking_limit_m)
            .field("tension_limits_n", &self.tension_limits_n)
            .field("severities", &self.severities)
            .finish_non_exhaustive()
    }
}

/// A closed time interval `[t_start, t_end]` \[s\] in which cable `cable`
/// (1-based) had a negative tension (rigid) or was slack (elastic).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TensionInterval {
    /// Cable number (1-based).
    pub cable: usize,
    /// Start \[s\].
    pub t_start_s: f64,
    /// End \[s\].
    pub t_end_s: f64,
    /// Smallest tension in the interval \[N\].
    pub min_tension_n: f64,
}

/// A closed interval `[t_start, t_end]` \[s\] of output samples in which
/// motor `motor` sat on the controller's voltage clamp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SaturationInterval {
    /// Motor number (1-based).
    pub motor: usize,
    /// First clamped sample \[s\].
    pub t_start_s: f64,
    /// Last clamped sample \[s\].
    pub t_end_s: f64,
}

/// One region change of a winch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RegionSwitch {
    /// Time \[s\] (located as an integration event).
    pub t_s: f64,
    /// The region entered.
    pub region: Region,
    /// Arc entered.
    pub arc: usize,
    /// Moment arm `R` at the switch \[m\].
    pub r_m: f64,
}

/// A change of cable layer within one region: a standard multi-layer drum's
/// step from one layer to the next, where `R` jumps by one cable diameter
/// (on the two-cylinder winch every arc change is a region switch instead).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LayerChange {
    /// Time \[s\] (located as an integration event).
    pub t_s: f64,
    /// Arc (layer) entered.
    pub arc: usize,
    /// Moment arm `R` just before the change \[m\].
    pub r_before_m: f64,
    /// Moment arm `R` just after the change \[m\].
    pub r_m: f64,
}

/// An interval in which a winch's reference cannot be followed: the target
/// cable length lies inside a jump of the taken-up length `w + lw`, so no
/// winch angle gives it. This happens on a standard multi-layer drum under
/// the paper's accounting `w = theta R`: `R` jumps by one cable diameter at
/// each layer change, so `w` jumps by `theta dc` (about 15 mm at 19 rad).
/// Over the interval the reference angle holds at the junction, with zero
/// rate, until the target leaves the jump. Intervals are resolved to the
/// output samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceGap {
    /// Winch number (1-based).
    pub winch: usize,
    /// First sample in the jump \[s\].
    pub t_start_s: f64,
    /// Last sample in the jump \[s\].
    pub t_end_s: f64,
    /// The junction angle the reference holds at \[rad\].
    pub theta_rad: f64,
}

/// The region timeline of one winch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegionTimeline {
    /// Winch number (1-based).
    pub winch: usize,
    /// Region at t = 0.
    pub initial_region: Region,
    /// `R` at t = 0 \[m\].
    pub initial_r_m: f64,
    /// Switches in time order.
    pub switches: Vec<RegionSwitch>,
    /// Layer changes within a region, in time order.
    pub layer_changes: Vec<LayerChange>,
}

/// A singularity of the literal torque map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Singularity {
    /// Time \[s\].
    pub t_s: f64,
    /// Condition number.
    pub cond: f64,
}

/// The overall verdict of a run, from its [`Finding`]s and their
/// [`Severity`]: `failed` if any finding fails (by default a numerical
/// failure, a run stopped mid-path, lost tracking), `warnings` if any warns
/// (a clamped motor, a cable below its minimum tension, a current above its
/// rating, ...), else `ok`. The reasons are in [`Summary::verdict_reasons`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Completed, with no finding against it.
    Ok,
    /// A finding warns (see the reasons).
    Warnings,
    /// A finding fails (see the reasons).
    Failed,
}

impl Verdict {
    /// `ok`, `warnings` or `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Ok => "ok",
            Verdict::Warnings => "warnings",
            Verdict::Failed => "failed",
        }
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What a finding of a run is about (`docs/model.md` section 14). Its
/// `[verdict]` key, and its name in `summary.json`, is the snake_case name
/// (`tension_below_min`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FindingKind {
    /// The run stopped on an error (a numerical failure, or a state the
    /// model cannot continue from). Default `fail`: nothing after it was
    /// computed, so no number of the run describes the motion.
    NumericalFailure,
    /// The run ended before the reference motion did. Default `fail`: the
    /// robot did not perform the motion asked of it, and the extremes miss
    /// the rest of the path.
    StoppedMidPath,
    /// `|p_ref - p|` exceeded `simulation.tracking_limit_m`. Default
    /// `fail`: the robot did not follow the path.
    TrackingLost,
    /// A cable's tension below its minimum (`tension.min_n`; with a minimum
    /// of 0, a rigid cable pushing or an elastic one slack). Default `warn`:
    /// the rigid model keeps the numbers computable, so the run says where
    /// a real cable would have gone slack, rather than hiding the rest.
    TensionBelowMin,
    /// A cable's tension above its maximum (`tension.max_n`). Default
    /// `warn`: a limit with a safety factor, which a design study probes.
    TensionAboveMax,
    /// A motor on the controller's voltage clamp. Default `warn`: the clamp
    /// is designed behaviour (the motor gives what it can); its effect on
    /// the motion is judged by `tracking_lost`.
    VoltageClamp,
    /// The voltage above the motor's `rated_voltage_v` (a clamp set above
    /// the rating). Default `warn`: short excursions are common practice.
    VoltageRating,
    /// Peak current above `motor.rated_current_a`. Default `warn`: a peak
    /// rating is a short-time one, and a drive limits its current.
    PeakCurrent,
    /// RMS current over the run above `motor.rated_continuous_current_a`.
    /// Default `warn`: the thermal limit depends on the duty cycle, of which
    /// one run is a sample.
    RmsCurrent,
    /// Motor speed `N |thetadot|` above `motor.rated_speed_rad_per_s`.
    /// Default `warn`: a rating with margin, not a breakage.
    Speed,
    /// A winch's reference held at a layer junction (a jump of `w + lw`).
    /// Default `warn`: the reference, not the robot, is unfollowable there.
    ReferenceGap,
}

impl FindingKind {
    /// Every kind, in the order of the verdict's reasons.
    pub const ALL: [FindingKind; 11] = [
        FindingKind::NumericalFailure,
        FindingKind::StoppedMidPath,
        FindingKind::VoltageClamp,
        FindingKind::VoltageRating,
        FindingKind::PeakCurrent,
        FindingKind::RmsCurrent,
        FindingKind::Speed,
        FindingKind::TrackingLost,
        FindingKind::TensionBelowMin,
        FindingKind::TensionAboveMax,
        FindingKind::ReferenceGap,
    ];

    /// The `[verdict]` key: `tension_below_min`, ...
    pub fn key(self) -> &'static str {
        match self {
            FindingKind::NumericalFailure => "numerical_failure",
            FindingKind::StoppedMidPath => "stopped_mid_path",
            FindingKind::TrackingLost => "tracking_lost",
            FindingKind::TensionBelowMin => "tension_below_min",
            FindingKind::TensionAboveMax => "tension_above_max",
            FindingKind::VoltageClamp => "voltage_clamp",
            FindingKind::VoltageRating => "voltage_rating",
            FindingKind::PeakCurrent => "peak_current",
            FindingKind::RmsCurrent => "rms_current",
            FindingKind::Speed => "speed",
            FindingKind::ReferenceGap => "reference_gap",
        }
    }

    /// The default severity (documented on each kind).
    pub fn default_severity(self) -> Severity {
        match self {
            FindingKind::NumericalFailure
            | FindingKind::StoppedMidPath
            | FindingKind::TrackingLost => Severity::Fail,
            _ => Severity::Warn,
        }
    }
}

/// How much a finding counts: `ignore` (listed, but no reason), `warn` or
/// `fail`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Listed among the findings; not a reason of the verdict.
    Ignore,
    /// Makes the verdict at least `warnings`.
    Warn,
    /// Makes the verdict `failed`.
    Fail,
}

impl Severity {
    /// `ignore`, `warn` or `fail`.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Ignore => "ignore",
            Severity::Warn => "warn",
            Severity::Fail => "fail",
        }
    }
}

/// The severity of each finding kind: the scenario's `[verdict]` table
/// (every key optional, defaults in [`FindingKind::default_severity`]),
/// and `strict`, which makes every finding fail (`--strict`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Severities {
    /// [`FindingKind::NumericalFailure`] (default `fail`).
    pub numerical_failure: Severity,
    /// [`FindingKind::StoppedMidPath`] (default `fail`).
    pub stopped_mid_path: Severity,
    /// [`FindingKind::TrackingLost`] (default `fail`).
    pub tracking_lost: Severity,
    /// [`FindingKind::TensionBelowMin`] (default `warn`).
    pub tension_below_min: Severity,
    /// [`FindingKind::TensionAboveMax`] (default `warn`).
    pub tension_above_max: Severity,
    /// [`FindingKind::VoltageClamp`] (default `warn`).
    pub voltage_clamp: Severity,
    /// [`FindingKind::VoltageRating`] (default `warn`).
    pub voltage_rating: Severity,
    /// [`FindingKind::PeakCurrent`] (default `warn`).
    pub peak_current: Severity,
    /// [`FindingKind::RmsCurrent`] (default `warn`).
    pub rms_current: Severity,
    /// [`FindingKind::Speed`] (default `warn`).
    pub speed: Severity,
    /// [`FindingKind::ReferenceGap`] (default `warn`).
    pub reference_gap: Severity,
    /// Every finding fails, whatever its severity (default false;
    /// `--strict`).
    pub strict: bool,
}

impl Default for Severities {
    fn default() -> Self {
        let d = FindingKind::default_severity;
        Self {
            numerical_failure: d(FindingKind::NumericalFailure),
            stopped_mid_path: d(FindingKind::StoppedMidPath),
            tracking_lost: d(FindingKind::TrackingLost),
            tension_below_min: d(FindingKind::TensionBelowMin),
            tension_above_max: d(FindingKind::TensionAboveMax),
            voltage_clamp: d(FindingKind::VoltageClamp),
            voltage_rating: d(FindingKind::VoltageRating),
            peak_current: d(FindingKind::PeakCurrent),
            rms_current: d(FindingKind::RmsCurrent),
            speed: d(FindingKind::Speed),
            reference_gap: d(FindingKind::ReferenceGap),
            strict: false,
        }
    }
}

impl Severities {
    /// The severity a finding of `kind` gets (`fail` for all when strict).
    pub fn of(&self, kind: FindingKind) -> Severity {
        if self.strict {
            return Severity::Fail;
        }
        match kind {
            FindingKind::NumericalFailure => self.numerical_failure,
            FindingKind::StoppedMidPath => self.stopped_mid_path,
            FindingKind::TrackingLost => self.tracking_lost,
            FindingKind::TensionBelowMin => self.tension_below_min,
            FindingKind::TensionAboveMax => self.tension_above_max,
            FindingKind::VoltageClamp => self.voltage_clamp,
            FindingKind::VoltageRating => self.voltage_rating,
            FindingKind::PeakCurrent => self.peak_current,
            FindingKind::RmsCurrent => self.rms_current,
            FindingKind::Speed => self.speed,
            FindingKind::ReferenceGap => self.reference_gap,
        }
    }
}

/// A closed interval `[t_start, t_end]` \[s\] of the summary's points in
/// which one quantity of cable (or motor) `cable` was beyond its limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LimitInterval {
    /// Cable or motor number (1-based; 0 for the whole robot, as for the
    /// tracking error).
    pub cable: usize,
    /// First point beyond the limit \[s\].
    pub t_start_s: f64,
    /// Last point beyond the limit \[s\].
    pub t_end_s: f64,
    /// The worst value in the interval, in the unit of its finding.
    pub worst: f64,
}

/// One finding of a run: its kind and severity, the cables or motors
/// concerned, the intervals, the worst value against its limit, and the
/// reason in words.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// What it is about.
    pub kind: FindingKind,
    /// How much it counts (from `[verdict]`).
    pub severity: Severity,
    /// Cables (or their motors), 1-based; empty when the finding concerns
    /// the whole run.
    pub cables: Vec<usize>,
    /// Where it holds, in time order (empty for a finding over the whole
    /// run, such as the RMS current).
    pub intervals: Vec<LimitInterval>,
    /// The worst value, in `unit` (`None` when there is none, as for a
    /// numerical failure).
    pub worst: Option<f64>,
    /// The limit it breaks, in `unit`.
    pub limit: Option<f64>,
    /// Unit of `worst` and `limit` (`N`, `A`, `rad/s`, `V`, `m`, `s`).
    pub unit: &'static str,
    /// The finding in words.
    pub reason: String,
}

/// Intervals per cable in which a quantity is beyond its limit, with the
/// worst value of each: the summary's running reduction for one finding.
#[derive(Debug, Clone, Default)]
struct Exceedances {
    open: Vec<Option<LimitInterval>>,
    closed: Vec<LimitInterval>,
}

impl Exceedances {
    fn new(n: usize) -> Self {
        Self {
            open: vec![None; n],
            closed: Vec::new(),
        }
    }

    /// Fold in `value` of cable `i` (0-based) at `t`: `bad` whether it is
    /// beyond its limit; `lower` whether smaller values are worse.
    fn push(&mut self, i: usize, t: f64, bad: bool, value: f64, lower: bool) {
        match (&mut self.open[i], bad) {
            (Some(iv), true) => {
                iv.t_end_s = t;
                let worse = if lower {
                    value < iv.worst
                } else {
                    value > iv.worst
                };
                if worse {
                    iv.worst = value;
                }
            }
            (None, true) => {
                self.open[i] = Some(LimitInterval {
                    cable: i + 1,
                    t_start_s: t,
                    t_end_s: t,
                    worst: value,
                })
            }
            (Some(_), false) => self.closed.push(self.open[i].take().expect("open")),
            (None, false) => {}
        }
    }

    /// The intervals, in time order then by cable.
    fn finish(mut self) -> Vec<LimitInterval> {
        for iv in self.open.iter_mut().filter_map(Option::take) {
            self.closed.push(iv);
        }
        self.closed.sort_by(|a, b| {
            a.t_start_s
                .total_cmp(&b.t_start_s)
                .then(a.cable.cmp(&b.cable))
        });
        self.closed
    }
}

/// What a run found, in numbers. Serialized to `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The overall verdict (see [`Verdict`]).
    pub verdict: Verdict,
    /// Why the verdict is not `ok`: the findings that warn or fail, one
    /// per entry, in words after their severity (`fail: tracking lost:
    /// ...`; empty for `ok`).
    pub verdict_reasons: Vec<String>,
    /// Every finding of the run (also those whose severity is `ignore`),
    /// with its kind, severity, cables, intervals and worst value.
    pub findings: Vec<Finding>,
    /// The severities the findings were judged with (`[verdict]`).
    pub severities: Severities,
    /// Formulation name.
    pub formulation: &'static str,
    /// Cable model name.
    pub cable: &'static str,
    /// Plant name (`winch-angles`, `carrier` or `elastic`).
    pub plant: &'static str,
    /// Number of cables.
    pub n_cables: usize,
    /// Whether the run reached `t_end`.
    pub completed: bool,
    /// The error that stopped the run, if any.
    pub error: Option<String>,
    /// Time reached \[s\].
    pub t_reached_s: f64,
    /// When the reference motion ends \[s\] (the trajectory's duration).
    pub motion_end_s: f64,
    /// Whether the run ended before the motion did (`simulation.duration_s`
    /// shorter than the trajectory): the carrier was stopped mid-path.
    pub stopped_mid_path: bool,
    /// Largest `|p_ref - p|` (Euclidean) \[m\]. Like every extreme of the
    /// summary, taken at the output samples and at the end of each
    /// accepted integration step that holds no output sample, so that a
    /// coarse output interval hides nothing the integrator resolved.
    pub max_position_error_m: f64,
    /// Largest `|p_ref - p|` per axis \[m\].
    pub max_position_error_xyz_m: [f64; 3],
    /// The motion pattern, `3T` (point mass) or `3R3T` (6-DOF platform).
    pub pattern: &'static str,
    /// Largest orientation error, the angle of `R_ref R^T` \[rad\]
    /// (platforms only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_orientation_error_rad: Option<f64>,
    /// The orientation tracking limit \[rad\] (platforms only,
    /// `simulation.tracking_limit_rad`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking_limit_rad: Option<f64>,
    /// Largest `|theta_ref - theta|` per winch \[rad\] (at the output
    /// samples, and at the step ends too where the angles are states and
    /// the control continuous).
    pub max_theta_error_rad: Vec<f64>,
    /// The tracking limit \[m\] (`simulation.tracking_limit_m`).
    pub tracking_limit_m: f64,
    /// Whether `|p_ref - p|` exceeded the tracking limit.
    pub tracking_lost: bool,
    /// When `|p_ref - p|` first exceeded the tracking limit \[s\].
    pub tracking_lost_at_s: Option<f64>,
    /// Largest `|u|` per motor \[V\].
    pub max_abs_voltage_v: Vec<f64>,
    /// Rated voltage \[V\].
    pub rated_voltage_v: f64,
    /// `rated - max |u|` over all motors \[V\]; negative means the rating was
    /// exceeded (the controller clamps at its own limit).
    pub voltage_margin_v: f64,
    /// Time each motor spent on the controller's voltage clamp \[s\]
    /// (resolved to the output samples).
    pub time_saturated_s: Vec<f64>,
    /// The intervals of clamping, by motor and time.
    pub saturation_intervals: Vec<SaturationInterval>,
    /// Largest `|i|` per motor \[A\].
    pub max_abs_current_a: Vec<f64>,
    /// Peak current rating per motor \[A\] (`motor.rated_current_a`).
    pub rated_current_a: Vec<f64>,
    /// Intervals with `|i|` above the peak current rating (worst: `|i|`
    /// \[A\]).
    pub current_intervals: Vec<LimitInterval>,
    /// RMS current per motor over the run \[A\] (trapezoidal rule over
    /// the summary's points).
    pub rms_current_a: Vec<f64>,
    /// Continuous current rating per motor \[A\]
    /// (`motor.rated_continuous_current_a`).
    pub rated_continuous_current_a: Vec<f64>,
    /// Largest motor speed `N |thetadot|` per motor [rad/s].
    pub max_motor_speed_rad_per_s: Vec<f64>,
    /// Speed rating per motor [rad/s] (`motor.rated_speed_rad_per_s`).
    pub rated_speed_rad_per_s: Vec<f64>,
    /// Intervals with the motor speed above its rating (worst: [rad/s]).
    pub speed_intervals: Vec<LimitInterval>,
    /// Smallest tension per cable \[N\].
    pub min_tension_n: Vec<f64>,
    /// Intervals of negative tension (rigid) or slack cable (elastic).
    pub tension_intervals: Vec<TensionInterval>,
    /// Total time in which any cable had a negative tension or was slack \[s\].
    pub time_negative_or_slack_s: f64,
    /// Largest tension per cable \[N\].
    pub max_tension_n: Vec<f64>,
    /// Tension limits `[min, max]` per cable \[N\] (`tension.min_n`,
    /// `tension.max_n`, per-cable overrides).
    pub tension_limits_n: Vec<[f64; 2]>,
    /// Intervals with a tension below the cable's minimum (with a minimum
    /// of 0: negative for rigid cables, slack for elastic ones; worst: the
    /// smallest tension \[N\]).
    pub tension_below_min_intervals: Vec<LimitInterval>,
    /// Intervals with a tension above the cable's maximum (worst: the
    /// largest tension \[N\]).
    pub tension_above_max_intervals: Vec<LimitInterval>,
    /// Intervals with `|p_ref - p|` above the tracking limit (cable 0;
    /// worst \[m\]).
    pub tracking_intervals: Vec<LimitInterval>,
    /// Intervals in which a reference cable length lies in a jump of the
    /// taken-up length (see [`ReferenceGap`]); empty unless a drum's `R`
    /// jumps under the paper's accounting.
    pub reference_gaps: Vec<ReferenceGap>,
    /// Region timeline per winch.
    pub regions: Vec<RegionTimeline>,
    /// Number of region switches over all winches.
    pub region_switches: usize,
    /// Number of layer changes within a region over all winches (standard
    /// multi-layer drums; 0 for two-cylinder winches).
    pub layer_changes: usize,
    /// The literal map's singularity, if one stopped the run.
    pub singularity: Option<Singularity>,
    /// Largest condition number of the torque map met (1 for virtual work).
    pub max_torque_map_cond: f64,
    /// Largest cable-length bookkeeping residual `|rho + w + lw - L|` over
    /// the samples \[m\] (rigid cables; for elastic cables, the largest stretch).
    pub max_constraint_residual_m: f64,
    /// Integrator work counters, up to where the run ended or stopped.
    pub stats: Stats,
}

/// Ratings as written in a scenario: `5` when all motors share it, else
/// `5, 5, 2.5`.
fn ratings(v: &[f64]) -> String {
    match v.split_first() {
        Some((first, rest)) if rest.iter().all(|x| x == first) => format!("{first}"),
        _ => list(v, |x| format!("{x}")),
    }
}

/// `a, b, c` of the values formatted by `f`.
fn list(v: &[f64], f: impl Fn(f64) -> String) -> String {
    v.iter().map(|x| f(*x)).collect::<Vec<_>>().join(", ")
}

impl Summary {
    /// What exceeded its tracking limit, from when (`t` \[s\]), with the
    /// largest errors: the position, the orientation (platforms), or both.
    fn tracking_lost_text(&self, t: f64) -> String {
        let mut what = Vec::new();
        if self.max_position_error_m > self.tracking_limit_m {
            what.push(format!(
                "|p_ref - p| exceeds the {:.4} mm limit (simulation.tracking_limit_m), max {:.4} mm",
                self.tracking_limit_m * 1e3,
                self.max_position_error_m * 1e3
            ));
        }
        if let (Some(e), Some(limit)) = (self.max_orientation_error_rad, self.tracking_limit_rad) {
            if e > limit {
                what.push(format!(
                    "the orientation error (the angle of R_ref R^T) exceeds the {:.4} mrad limit (simulation.tracking_limit_rad), max {:.4} mrad",
                    limit * 1e3,
                    e * 1e3
                ));
            }
        }
        format!("{} from t = {t:.4} s", what.join(" and "))
    }

    /// The findings, the verdict and its reasons, from the numbers of this
    /// summary and its [`Summary::severities`]. Run by [`run_observed`];
    /// call it again after changing a number or a severity.
    pub fn judge(&mut self) {
        let mut findings = Vec::new();
        let mut add = |kind: FindingKind,
                       cables: Vec<usize>,
                       intervals: Vec<LimitInterval>,
                       worst: Option<f64>,
                       limit: Option<f64>,
                       unit: &'static str,
                       reason: String| {
            findings.push(Finding {
                kind,
                severity: self.severities.of(kind),
                cables,
                intervals,
                worst,
                limit,
                unit,
                reason,
            });
        };
        let of_cable = |ivs: &[LimitInterval], c: usize| -> Vec<LimitInterval> {
            ivs.iter().filter(|iv| iv.cable == c).copied().collect()
        };
        let span =
            |ivs: &[LimitInterval]| -> f64 { ivs.iter().map(|iv| iv.t_end_s - iv.t_start_s).sum() };
        let count = |k: usize| if k == 1 { "" } else { "s" };
        if let Some(e) = &self.error {
            add(
                FindingKind::NumericalFailure,
                Vec::new(),
                Vec::new(),
                None,
                None,
                "s",
                format!("stopped at t = {:.4} s: {e}", self.t_reached_s),
            );
        }
        if self.stopped_mid_path {
            add(
                FindingKind::StoppedMidPath,
                Vec::new(),
                Vec::new(),
                Some(self.t_reached_s),
                Some(self.motion_end_s),
                "s",
                format!(
                    "the run ends at t = {:.3} s, before the reference motion ends at {:.3} s",
                    self.t_reached_s, self.motion_end_s
                ),
            );
        }
        for (i, t) in self.time_saturated_s.iter().enumerate() {
            if *t > 0.0 {
                let ivs: Vec<LimitInterval> = self
                    .saturation_intervals
                    .iter()
                    .filter(|iv| iv.motor == i + 1)
                    .map(|iv| LimitInterval {
                        cable: iv.motor,
                        t_start_s: iv.t_start_s,
                        t_end_s: iv.t_end_s,
                        worst: self.max_abs_voltage_v[i],
                    })
                    .collect();
                add(
                    FindingKind::VoltageClamp,
                    vec![i + 1],
                    ivs,
                    Some(*t),
                    None,
                    "s",
                    format!("motor {} on the voltage clamp for {t:.3} s", i + 1),
                );
            }
        }
        if self.voltage_margin_v < 0.0 {
            let motors: Vec<usize> = (0..self.max_abs_voltage_v.len())
                .filter(|&i| self.max_abs_voltage_v[i] > self.rated_voltage_v)
                .map(|i| i + 1)
                .collect();
            add(
                FindingKind::VoltageRating,
                motors,
                Vec::new(),
                Some(self.rated_voltage_v - self.voltage_margin_v),
                Some(self.rated_voltage_v),
                "V",
                format!(
                    "the voltage exceeds the {} V rating by {:.3} V",
                    self.rated_voltage_v, -self.voltage_margin_v
                ),
            );
        }
        for (k, (i, rated)) in self
            .max_abs_current_a
            .iter()
            .zip(&self.rated_current_a)
            .enumerate()
        {
            if i > rated {
                add(
                    FindingKind::PeakCurrent,
                    vec![k + 1],
                    of_cable(&self.current_intervals, k + 1),
                    Some(*i),
                    Some(*rated),
                    "A",
                    format!(
                        "motor {}: peak current {i:.3} A exceeds its {rated} A rating (motor.rated_current_a)",
                        k + 1
                    ),
                );
            }
        }
        for (k, (i, rated)) in self
            .rms_current_a
            .iter()
            .zip(&self.rated_continuous_current_a)
            .enumerate()
        {
            if i > rated {
                add(
                    FindingKind::RmsCurrent,
                    vec![k + 1],
                    Vec::new(),
                    Some(*i),
                    Some(*rated),
                    "A",
                    format!(
                        "motor {}: RMS current {i:.3} A over the run exceeds its {rated} A continuous rating (motor.rated_continuous_current_a)",
                        k + 1
                    ),
                );
            }
        }
        for (k, (w, rated)) in self
            .max_motor_speed_rad_per_s
            .iter()
            .zip(&self.rated_speed_rad_per_s)
            .enumerate()
        {
            if w > rated {
                let ivs = of_cable(&self.speed_intervals, k + 1);
                let first = ivs.first().map_or(0.0, |iv| iv.t_start_s);
                add(
                    FindingKind::Speed,
                    vec![k + 1],
                    ivs.clone(),
                    Some(*w),
                    Some(*rated),
                    "rad/s",
                    format!(
                        "motor {}: speed {w:.1} rad/s exceeds its {rated} rad/s rating (motor.rated_speed_rad_per_s) for {:.3} s from t = {first:.3} s",
                        k + 1,
                        span(&ivs)
                    ),
                );
            }
        }
        if let Some(t) = self.tracking_lost_at_s {
            add(
                FindingKind::TrackingLost,
                Vec::new(),
                self.tracking_intervals.clone(),
                Some(self.max_position_error_m),
                Some(self.tracking_limit_m),
                "m",
                format!("tracking lost: {}", self.tracking_lost_text(t)),
            );
        }
        let elastic = self.cable == "elastic";
        for c in 1..=self.n_cables {
            let [lo, hi] = self
                .tension_limits_n
                .get(c - 1)
                .copied()
                .unwrap_or([0.0, f64::INFINITY]);
            let ivs = of_cable(&self.tension_below_min_intervals, c);
            if let Some(first) = ivs.first() {
                let worst = ivs.iter().map(|iv| iv.worst).fold(f64::INFINITY, f64::min);
                let what = if lo > 0.0 {
                    format!("tension below its {lo} N minimum (tension.min_n)")
                } else if elastic {
                    "slack".to_string()
                } else {
                    "negative tension (the rigid model lets it push)".to_string()
                };
                let reason = format!(
                    "cable {c}: {what} for {:.3} s in {} interval{} (first from t = {:.3} s, min {worst:.4} N)",
                    span(&ivs),
                    ivs.len(),
                    count(ivs.len()),
                    first.t_start_s,
                );
                add(
                    FindingKind::TensionBelowMin,
                    vec![c],
                    ivs,
                    Some(worst),
                    Some(lo),
                    "N",
                    reason,
                );
            }
            let ivs = of_cable(&self.tension_above_max_intervals, c);
            if let Some(first) = ivs.first() {
                let worst = ivs
                    .iter()
                    .map(|iv| iv.worst)
                    .fold(f64::NEG_INFINITY, f64::max);
                let reason = format!(
                    "cable {c}: tension above its {hi} N maximum (tension.max_n) for {:.3} s in {} interval{} (first from t = {:.3} s, max {worst:.4} N)",
                    span(&ivs),
                    ivs.len(),
                    count(ivs.len()),
                    first.t_start_s,
                );
                add(
                    FindingKind::TensionAboveMax,
                    vec![c],
                    ivs,
                    Some(worst),
                    Some(hi),
                    "N",
                    reason,
                );
            }
        }
        for g in &self.reference_gaps {
            add(
                FindingKind::ReferenceGap,
                vec![g.winch],
                vec![LimitInterval {
                    cable: g.winch,
                    t_start_s: g.t_start_s,
                    t_end_s: g.t_end_s,
                    worst: g.theta_rad,
                }],
                None,
                None,
                "rad",
                format!(
                    "winch {}: the reference holds at a layer junction from t = {:.3} s to {:.3} s",
                    g.winch, g.t_start_s, g.t_end_s
                ),
            );
        }
        let worst = findings
            .iter()
            .map(|f| f.severity)
            .max()
            .unwrap_or(Severity::Ignore);
        self.verdict = match worst {
            Severity::Fail => Verdict::Failed,
            Severity::Warn => Verdict::Warnings,
            Severity::Ignore => Verdict::Ok,
        };
        self.verdict_reasons = findings
            .iter()
            .filter(|f| f.severity != Severity::Ignore)
            .map(|f| format!("{}: {}", f.severity.as_str(), f.reason))
            .collect();
        self.findings = findings;
    }

    /// `FAIL`, `WARN` or `IGNORE`: the severity of a finding of `kind`.
    fn severity_word(&self, kind: FindingKind) -> String {
        self.findings
            .iter()
            .find(|x| x.kind == kind)
            .map_or(self.severities.of(kind), |x| x.severity)
            .as_str()
            .to_uppercase()
    }

    /// `, 4 cables in carrier coordinates` and the like; empty for the
    /// paper's 3-cable winch-angle plant, whose first line stays as it was.
    fn plant_note(&self) -> String {
        match self.plant {
            "winch-angles" | "elastic" if self.n_cables == 3 => String::new(),
            "elastic" => format!(", {} cables", self.n_cables),
            p => format!(", {} cables, rigid state {p}", self.n_cables),
        }
    }
}

impl std::fmt::Display for Summary {
    /// The summary in words, one finding per line.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mm = |x: f64| x * 1e3;
        match &self.error {
            None => writeln!(
                f,
                "run: completed to t = {:.3} s (formulation {}, {} cables{})",
                self.t_reached_s,
                self.formulation,
                self.cable,
                self.plant_note()
            )?,
            Some(e) => writeln!(
                f,
                "run: STOPPED at t = {:.4} s (formulation {}, {} cables{}): {e}",
                self.t_reached_s,
                self.formulation,
                self.cable,
                self.plant_note()
            )?,
        }
        if self.stopped_mid_path && self.error.is_none() {
            writeln!(
                f,
                "  {}: the run ends at t = {:.3} s, before the reference motion ends at {:.3} s: the carrier stops mid-path (raise simulation.duration_s)",
                self.severity_word(FindingKind::StoppedMidPath),
                self.t_reached_s,
                self.motion_end_s
            )?;
        }
        let [ex, ey, ez] = self.max_position_error_xyz_m.map(mm);
        writeln!(
            f,
            "tracking: max |p_ref - p| = {:.4} mm (x {ex:.4}, y {ey:.4}, z {ez:.4} mm); max |theta_ref - theta| = {} rad",
            mm(self.max_position_error_m),
            list(&self.max_theta_error_rad, |v| format!("{v:.3e}"))
        )?;
        if let (Some(e), Some(limit)) = (self.max_orientation_error_rad, self.tracking_limit_rad) {
            writeln!(
                f,
                "orientation: max angle of R_ref R^T = {:.4} mrad (limit {:.4} mrad, simulation.tracking_limit_rad)",
                e * 1e3,
                limit * 1e3
            )?;
        }
        if let Some(t) = self.tracking_lost_at_s {
            writeln!(
                f,
                "  {}: tracking lost: {}",
                self.severity_word(FindingKind::TrackingLost),
                self.tracking_lost_text(t)
            )?;
        }
        let umax = self.max_abs_voltage_v.iter().copied().fold(0.0, f64::max);
        let clamped: f64 = self.time_saturated_s.iter().sum();
        let verdict = if clamped > 0.0 {
            "CLAMPED"
        } else if umax <= self.rated_voltage_v {
            "within"
        } else {
            "EXCEEDED"
        };
        writeln!(
            f,
            "voltage: max |u| = {} V against the {} V rating ({verdict}, margin {:.3} V)",
            list(&self.max_abs_voltage_v, |v| format!("{v:.3}")),
            self.rated_voltage_v,
            self.voltage_margin_v
        )?;
        if clamped > 0.0 {
            for (i, t) in self
                .time_saturated_s
                .iter()
                .enumerate()
                .filter(|(_, t)| **t > 0.0)
            {
                let ivs: Vec<String> = self
                    .saturation_intervals
                    .iter()
                    .filter(|iv| iv.motor == i + 1)
                    .take(3)
                    .map(|iv| format!("{:.3}-{:.3} s", iv.t_start_s, iv.t_end_s))
                    .collect();
                writeln!(
                    f,
                    "  motor {}: on the voltage clamp for {t:.3} s ({}{})",
                    i + 1,
                    ivs.join(", "),
                    if self
                        .saturation_intervals
                        .iter()
                        .filter(|iv| iv.motor == i + 1)
                        .count()
                        > 3
                    {
                        ", ..."
                    } else {
                        ""
                    }
                )?;
            }
        }
        let imax_over = self
            .max_abs_current_a
            .iter()
            .zip(&self.rated_current_a)
            .any(|(i, r)| i > r);
        let rms_over = self
            .rms_current_a
            .iter()
            .zip(&self.rated_continuous_current_a)
            .any(|(i, r)| i > r);
        writeln!(
            f,
            "current: max |i| = {} A against the {} A rating ({}); RMS {} A against the {} A continuous rating ({})",
            list(&self.max_abs_current_a, |v| format!("{v:.3}")),
            ratings(&self.rated_current_a),
            if imax_over { "EXCEEDED" } else { "within" },
            list(&self.rms_current_a, |v| format!("{v:.3}")),
            ratings(&self.rated_continuous_current_a),
            if rms_over { "EXCEEDED" } else { "within" }
        )?;
        let speed_over = self
            .max_motor_speed_rad_per_s
            .iter()
            .zip(&self.rated_speed_rad_per_s)
            .any(|(w, r)| w > r);
        writeln!(
            f,
            "speed: max N |thetadot| = {} rad/s against the {} rad/s rating ({})",
            list(&self.max_motor_speed_rad_per_s, |v| format!("{v:.1}")),
            ratings(&self.rated_speed_rad_per_s),
            if speed_over { "EXCEEDED" } else { "within" }
        )?;
        writeln!(
            f,
            "tensions: min T = {} N, max T = {} N, limits {} N",
            list(&self.min_tension_n, |v| format!("{v:.4}")),
            list(&self.max_tension_n, |v| format!("{v:.4}")),
            match self.tension_limits_n.split_first() {
                Some((first, rest)) if rest.iter().all(|x| x == first) =>
                    format!("{} to {}", first[0], first[1]),
                _ => self
                    .tension_limits_n
                    .iter()
                    .map(|[lo, hi]| format!("{lo} to {hi}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }
        )?;
        for (name, ivs) in [
            ("below", &self.tension_below_min_intervals),
            ("above", &self.tension_above_max_intervals),
        ] {
            for iv in ivs.iter() {
                let [lo, hi] = self
                    .tension_limits_n
                    .get(iv.cable - 1)
                    .copied()
                    .unwrap_or([0.0, f64::INFINITY]);
                let limit = if name == "below" { lo } else { hi };
                // A minimum of 0 is the sign check listed below.
                if name == "below" && limit <= 0.0 {
                    continue;
                }
                writeln!(
                    f,
                    "  cable {}: tension {name} its {limit} N limit from t = {:.3} s to {:.3} s (worst {:.4} N)",
                    iv.cable, iv.t_start_s, iv.t_end_s, iv.worst
                )?;
            }
        }
        let what = if self.cable == "elastic" {
            "slack"
        } else {
            "negative tension (the rigid model lets the cable push)"
        };
        if self.tension_intervals.is_empty() {
            writeln!(f, "  no interval with {what}")?;
        }
        for iv in &self.tension_intervals {
            writeln!(
                f,
                "  cable {}: {what} from t = {:.3} s to {:.3} s (min {:.4} N)",
                iv.cable, iv.t_start_s, iv.t_end_s, iv.min_tension_n
            )?;
        }
        for g in &self.reference_gaps {
            writeln!(
                f,
                "winch {}: the reference cable length lies in the jump of w + lw at the layer change at theta = {:.4} rad from t = {:.3} s to {:.3} s; no angle reaches it, so the reference holds at the junction",
                g.winch, g.theta_rad, g.t_start_s, g.t_end_s
            )?;
        }
        for tl in &self.regions {
            write!(
                f,
                "winch {}: starts in {} at R = {:.4} m",
                tl.winch, tl.initial_region, tl.initial_r_m
            )?;
            for sw in &tl.switches {
                write!(
                    f,
                    "; {} at t = {:.3} s (R = {:.4} m)",
                    sw.region, sw.t_s, sw.r_m
                )?;
            }
            if let Some(first) = tl.layer_changes.first() {
                let n = tl.layer_changes.len();
                let step = tl
                    .layer_changes
                    .iter()
                    .map(|c| (c.r_m - c.r_before_m).abs())
                    .fold(0.0, f64::max);
                write!(
                    f,
                    "; {n} layer change{}, R jumping by up to {step:.4} m (first at t = {:.3} s, R {:.4} -> {:.4} m)",
                    if n == 1 { "" } else { "s" },
                    first.t_s,
                    first.r_before_m,
                    first.r_m
                )?;
            }
            writeln!(f)?;
        }
        if let Some(sg) = &self.singularity {
            writeln!(
                f,
                "singularity: the literal eq. (41) torque map is singular at t = {:.4} s (condition number {:.3e})",
                sg.t_s, sg.cond
            )?;
        }
        let st = &self.stats;
        writeln!(
            f,
            "integrator: {} rhs evaluations, {} accepted and {} rejected steps, {} events",
            st.rhs_evals, st.accepted, st.rejected, st.events
        )?;
        write!(f, "verdict: {}", self.verdict.as_str().to_uppercase())?;
        let ignored = self
            .findings
            .iter()
            .filter(|x| x.severity == Severity::Ignore)
            .count();
        match self.verdict_reasons.as_slice() {
            [] => {}
            [one] => write!(f, ": {one}")?,
            many => {
                write!(f, ", {} findings:", many.len())?;
                for r in many {
                    write!(f, "\n  - {r}")?;
                }
            }
        }
        if ignored > 0 {
            write!(
                f,
                "{}({ignored} finding{} ignored by [verdict])",
                if self.verdict_reasons.len() > 1 {
                    "\n  "
                } else {
                    " "
                },
                if ignored == 1 { "" } else { "s" }
            )?;
        }
        Ok(())
    }
}

/// The result of [`run`]: the trace (if recorded) and the summary, also when
/// the run stopped on an error.
#[derive(Debug)]
pub struct RunOutput {
    /// Samples at the output interval, up to where the run stopped.
    pub trace: Trace,
    /// The summary.
    pub summary: Summary,
    /// The error that stopped the run, if any.
    pub error: Option<SimError>,
}

/// The reference in winch coordinates at one instant: `theta_ref =
/// IK(p_ref)` and `thetadot_ref`, with the winch states.
#[derive(Debug, Clone)]
struct RefPoint {
    /// Time \[s\].
    t: f64,
    /// `p_ref(t)` \[m\], the point the angles belong to.
    p: Vector3<f64>,
    /// Reference winch rates [rad/s].
    thetadot: Vec<f64>,
    /// Reference winch accelerations [rad/s^2].
    thetaddot: Vec<f64>,
    /// Reference winch states (with the angles).
    st: WinchStates,
    /// Per winch: the target length lies in a jump of `w + lw`.
    gap: Vec<bool>,
}

/// The reference motion in winch coordinates (`theta_ref = IK(p_ref)`,
/// `thetadot_ref` and the winch states) at a model's output times.
///
/// Every run computes these at each output sample. Runs that share the
/// robot, the winches and their calibration, the path, the duration and the
/// output interval (a sweep over controller, motor, gear or carrier
/// parameters) can share one table through [`run_observed`] instead: each
/// run then solves the reference inverse kinematics only at its integration
/// stages. The table holds the same Newton solutions, so results agree with
/// [`run`] to round-off.
///
/// The table stops at the first output time where the reference cannot be
/// solved (for example, a path that leaves the box); a run computes what
/// lies beyond, and reports that error itself.
#[derive(Debug, Clone)]
pub struct ReferenceSamples {
    points: Vec<RefPoint>,
    /// Model fingerprint: calibrated lengths \[m\], start angles \[rad\],
    /// accounting, output interval and duration \[s\].
    lengths: CableVector,
    theta0: CableVector,
    accounting: Accounting,
    dt_out_s: f64,
    t_end_s: f64,
}

impl ReferenceSamples {
    /// Solve the reference of `model` at its output times.
    pub fn new(model: &Model) -> Result<Self, SimError> {
        let mut solver = ReferenceSolver::new(model)?;
        let kin = &model.dynamics.kin;
        let mut points = Vec::new();
        let times = std::iter::once(0.0).chain(output_times(0.0, model.t_end_s, model.dt_out_s));
        for t in times {
            let r = model.trajectory.eval(t);
            let o = model.reference_orientation(t);
            if solver.solve(model, t, &r, &o, None).is_err() {
                break;
            }
            points.push(RefPoint {
                t,
                p: r.p,
                thetadot: solver.thetadot.clone(),
                thetaddot: solver.thetaddot.clone(),
                st: solver.st.clone(),
                gap: solver.gap.clone(),
            });
        }
        Ok(Self {
            points,
            lengths: kin.lengths.clone(),
            theta0: model.theta0.clone(),
            accounting: kin.accounting,
            dt_out_s: model.dt_out_s,
            t_end_s: model.t_end_s,
        })
    }

    /// Number of output times covered (from `t = 0`).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether no output time is covered (the reference fails at `t = 0`).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Whether the table was made for a model like `model`: the same
    /// calibrated cable lengths, start angles, accounting, output interval
    /// and duration. (At each use, the point `p_ref` is also compared
    /// exactly.)
    pub fn fits(&self, model: &Model) -> bool {
        let kin = &model.dynamics.kin;
        self.lengths == kin.lengths
            && self.theta0 == model.theta0
            && self.accounting == kin.accounting
            && self.dt_out_s == model.dt_out_s
            && self.t_end_s == model.t_end_s
    }
}

/// If `len` lies inside an upward jump of the taken-up length `w + lw` at
/// either end of `arc` (so that no angle gives it), the state at that
/// junction on the arc below it.
fn jump_at(w: &dyn Winch, len: f64, acc: Accounting, arc: usize) -> Option<WinchState> {
    [arc, arc + 1]
        .into_iter()
        .filter(|&j| j >= 1 && j < w.n_arcs())
        .find_map(|j| {
            let th = w.arc_start(j);
            let below = w.eval_on_arc(th, j - 1);
            let above = w.eval_on_arc(th, j);
            (below.taken_up(acc) < len && len < above.taken_up(acc)).then_some(below)
        })
}

fn winch_err(i: usize, source: WinchError) -> DynamicsError {
    DynamicsError::Kinematics(KinematicsError::Winch {
        winch: i + 1,
        source,
    })
}

/// The one task-to-joint reference solver: `theta_ref = IK(p_ref)` per
/// winch, warm-started from the last solution, with `thetadot_ref =
/// -D^-1 A pdot_ref`. A length inside a jump of `w + lw` has no angle: the
/// reference holds at the junction, with zero rate, and `gap` says so (see
/// [`ReferenceGap`]).
#[derive(Debug, Clone)]
pub struct ReferenceSolver {
    /// Time \[s\] of the last solution (NaN: none); Dormand-Prince evaluates
    /// its last two stages at the same time.
    t: f64,
    /// Reference winch states (with the angles) at `t`; also the warm start
    /// of the next solve.
    st: WinchStates,
    /// Reference winch rates [rad/s] at `t`.
    thetadot: Vec<f64>,
    /// Reference winch accelerations [rad/s^2] at `t` (zero unless
    /// `accelerations` is set).
    thetaddot: Vec<f64>,
    /// Whether to solve the accelerations (the controller uses them).
    accelerations: bool,
    /// Per winch: the reference at `t` lies in a jump of `w + lw`.
    gap: Vec<bool>,
    /// Buffers for `rho(p_ref)` and `A(p_ref)` (robots of other than 3
    /// cables; 3-cable robots use fixed-size ones).
    rho: CableVector,
    a: CableJacobian<DOF_3T>,
    ap: Vec<f64>,
}

impl ReferenceSolver {
    /// A solver warm-started at the model's initial angles.
    pub fn new(model: &Model) -> Result<Self, DynamicsError> {
        let kin = &model.dynamics.kin;
        let st0 = kin
            .eval_all(model.theta0.as_slice())
            .map_err(DynamicsError::from)?;
        let n = kin.n();
        Ok(Self {
            t: f64::NAN,
            st: st0,
            thetadot: vec![0.0; n],
            thetaddot: vec![0.0; n],
            accelerations: model.controller.uses_reference_acceleration(),
            gap: vec![false; n],
            rho: CableVector::zeros(n),
            a: CableJacobian::<DOF_3T>::zeros(n),
            ap: vec![0.0; n],
        })
    }

    /// A solver that also solves the reference accelerations
    /// `thetaddot_ref`, whatever the model's controller needs.
    pub fn with_accelerations(model: &Model) -> Result<Self, DynamicsError> {
        let mut s = Self::new(model)?;
        s.accelerations = true;
        Ok(s)
    }

    /// Solve the reference of `model` at `t` \[s\] (warm-started from the
    /// last solve).
    pub fn solve_at(&mut self, model: &Model, t: f64) -> Result<(), DynamicsError> {
        let r = model.trajectory.eval(t);
        let o = model.reference_orientation(t);
        self.solve(model, t, &r, &o, None)
    }

    /// Reference winch states (with the angles) of the last solve.
    pub fn states(&self) -> &[WinchState] {
        &self.st
    }

    /// Reference winch rates [rad/s] of the last solve.
    pub fn rates(&self) -> &[f64] {
        &self.thetadot
    }

    /// Reference winch accelerations [rad/s^2] of the last solve: the time
    /// derivative of `A pdot + B thetadot = 0`,
    /// `thetaddot_i = -((A pddot + Adot pdot)_i + B_i' thetadot_i^2) / B_i`
    /// (zero where the reference holds in a jump, and zero when the
    /// controller does not use them, see
    /// [`Controller::uses_reference_acceleration`]).
    pub fn accelerations(&self) -> &[f64] {
        &self.thetaddot
    }

    /// Per winch, whether the last reference lies in a jump of `w + lw`.
    pub fn gaps(&self) -> &[bool] {
        &self.gap
    }

    /// Solve the reference at `t` (point `p_ref`, velocity `pdot_ref`), or
    /// take it from `shared` when that holds this instant.
    // Several arrays indexed by cable: range loops read clearest.
    #[allow(clippy::needless_range_loop)]
    fn solve(
        &mut self,
        model: &Model,
        t: f64,
        r: &Reference,
        o: &OrientationReference,
        shared: Option<&RefPoint>,
    ) -> Result<(), DynamicsError> {
        if self.t == t {
            return Ok(());
        }
        let (p_ref, pdot_ref) = (&r.p, &r.pdot);
        if let Some(rp) = shared.filter(|rp| rp.t == t && rp.p == *p_ref) {
            self.thetadot.copy_from_slice(&rp.thetadot);
            self.thetaddot.copy_from_slice(&rp.thetaddot);
            self.gap.copy_from_slice(&rp.gap);
            self.st.copy_from_slice(&rp.st);
            self.t = t;
            return Ok(());
        }
        // Invalid until every winch is solved.
        self.t = f64::NAN;
        let kin = &model.dynamics.kin;
        kin.check_box(p_ref)?;
        let n = kin.n();
        let fixed;
        // A 6-DOF platform: `rho`, `A xdot` and `A xddot + Adot xdot` at
        // the reference pose and twist.
        let platform_terms = model.platform.is_some().then(|| {
            let pose = Pose::new(*p_ref, o.q);
            let (xdot, xddot) = RigidBody::reference_twist(pdot_ref, &r.pddot, o);
            let (rho, a) = platform::rho_jacobian(&kin.geometry, &pose);
            let ap = &a * xdot;
            let apdd = if self.accelerations {
                &a * xddot + platform::adot_xdot(&kin.geometry, &pose, &xdot)
            } else {
                CableVector::zeros(n)
            };
            (rho, ap, apdd)
        });
        let (rho, ap): (&[f64], &[f64]) = if let Some((rho, ap, _)) = &platform_terms {
            (rho.as_slice(), ap.as_slice())
        } else if n == 3 {
            // Fixed-size types for the 3-cable robots (the same numbers).
            let (rho, a) = kin.geometry.rho_jacobian3(p_ref);
            fixed = (rho, a * pdot_ref);
            (fixed.0.as_slice(), fixed.1.as_slice())
        } else {
            kin.geometry
                .rho_jacobian_into(p_ref, &mut self.rho, &mut self.a);
            for i in 0..n {
                self.ap[i] = (0..3).map(|c| self.a[(i, c)] * pdot_ref[c]).sum();
            }
            (self.rho.as_slice(), &self.ap)
        };
        let acc = kin.accounting;
        for i in 0..n {
            let target = kin.lengths[i] - rho[i];
            let w = &kin.winches[i];
            let guess = &self.st[i];
            let arc = guess.arc;
            let warm = w
                .solve_taken_up_on_arc(target, acc, arc, guess)
                .or_else(|| {
                    arc.checked_sub(1)
                        .and_then(|a| w.solve_taken_up_on_arc(target, acc, a, guess))
                })
                .or_else(|| w.solve_taken_up_on_arc(target, acc, arc + 1, guess));
            let (st, gap) = match warm {
                Some(st) => (st, false),
                None => match jump_at(w.as_ref(), target, acc, arc) {
                    Some(st) => (st, true),
                    None => {
                        let th = w
                            .theta_from_taken_up(target, acc)
                            .map_err(|e| winch_err(i, e))?;
                        let st = w.eval(th).map_err(|e| winch_err(i, e))?;
                        // A value inside a jump maps to the junction angle.
                        match jump_at(w.as_ref(), target, acc, st.arc) {
                            Some(held) => (held, true),
                            None => (st, false),
                        }
                    }
                },
            };
            self.st[i] = st;
            self.gap[i] = gap;
        }
        for i in 0..n {
            // The angle holds at a junction inside a jump: its rate is zero.
            self.thetadot[i] = if self.gap[i] {
                0.0
            } else {
                -ap[i] / self.st[i].b(acc)
            };
        }
        if self.accelerations {
            let fixed;
            let general;
            let zeros;
            let (apdd, adot): (&[f64], &[f64]) = if let Some((_, _, apdd)) = &platform_terms {
                // `A xddot + Adot xdot` in one, from the solve above.
                zeros = CableVector::zeros(n);
                (apdd.as_slice(), zeros.as_slice())
            } else if n == 3 {
                let (_, a, adot) = kin.geometry.rho_jacobian_curvature3(p_ref, pdot_ref);
                fixed = (a * r.pddot, adot);
                (fixed.0.as_slice(), fixed.1.as_slice())
            } else {
                let (_, a, adot) = kin.geometry.rho_jacobian_curvature(p_ref, pdot_ref);
                general = (&a * r.pddot, adot);
                (general.0.as_slice(), general.1.as_slice())
            };
            for i in 0..n {
                let td = self.thetadot[i];
                self.thetaddot[i] = if self.gap[i] {
                    0.0
                } else {
                    -(apdd[i] + adot[i] + self.st[i].db(acc) * td * td) / self.st[i].b(acc)
                };
            }
        }
        self.t = t;
        Ok(())
    }
}

/// Crossings of one drum junction within [`CHATTER_WINDOW_S`] that stop a
/// run as chattering. A winch crosses a junction once per pass (every `pi`
/// rad on the two-cylinder winch: about twice a second in the case study),
/// or twice when it turns back there; fifty within 10 ms is a sliding mode.
pub const CHATTER_CROSSINGS: usize = 50;

/// The window \[s\] of [`CHATTER_CROSSINGS`].
pub const CHATTER_WINDOW_S: f64 = 0.01;

/// Everything the closed loop computes at one instant besides the winch
/// states (which stay in [`ClosedLoop::st`] and the reference solver). Kept
/// in the closed loop and overwritten in place, so an evaluation allocates
/// nothing for the 3-cable plant.
#[derive(Debug, Clone)]
struct Eval<const K: usize> {
    r: Reference,
    /// The reference orientation (the identity for a point mass).
    r_rot: OrientationReference,
    /// The pose `x` (identity orientation for a point mass).
    pose: Pose,
    /// The twist `xdot` (`pdot` for a point mass).
    xdot: SVector<f64, K>,
    /// `xddot`.
    xddot: SVector<f64, K>,
    /// The angle of `R_ref R^T` \[rad\] (0 for a point mass).
    orientation_error: f64,
    theta: Vec<f64>,
    thetadot: Vec<f64>,
    thetaddot: Vec<f64>,
    theta_ref: Vec<f64>,
    thetadot_ref: Vec<f64>,
    ctrl: ControlOutput,
    m_m: Vec<f64>,
    tension: Vec<f64>,
    cond: f64,
    residual: f64,
}

impl<const K: usize> Eval<K> {
    fn new(n: usize, nz: usize) -> Self {
        Self {
            r: Reference {
                p: Vector3::zeros(),
                pdot: Vector3::zeros(),
                pddot: Vector3::zeros(),
            },
            r_rot: OrientationReference::identity(),
            pose: Pose::at(Vector3::zeros()),
            xdot: SVector::zeros(),
            xddot: SVector::zeros(),
            orientation_error: 0.0,
            theta: vec![0.0; n],
            thetadot: vec![0.0; n],
            thetaddot: vec![0.0; n],
            theta_ref: vec![0.0; n],
            thetadot_ref: vec![0.0; n],
            ctrl: ControlOutput::new(n, nz),
            m_m: vec![0.0; n],
            tension: vec![0.0; n],
            cond: 1.0,
            residual: 0.0,
        }
    }
}

/// The state of a sampled-data controller between its instants.
#[derive(Debug, Clone)]
struct Sampled {
    spec: SampledData,
    /// Index of the next control instant `k h`.
    k: u64,
    /// Voltages held now \[V\].
    held: Vec<f64>,
    /// Voltages computed but not yet applied (with a one-period delay) \[V\].
    pending: Vec<f64>,
    /// Saturation flags of the held voltages.
    saturated: Vec<bool>,
    /// Controller states, advanced by forward Euler at each instant.
    z: Vec<f64>,
    /// Measured angles of the last instant \[rad\] (`None` before the first).
    last_measured: Option<Vec<f64>>,
    measured: Vec<f64>,
    rates: Vec<f64>,
    out: ControlOutput,
}

/// The closed loop as an ODE system: the plant, the reference solver and the
/// controller joined. It knows the drums only through the [`Winch`] trait.
struct ClosedLoop<'m, S: TaskSpace<K>, const K: usize> {
    model: &'m Model,
    /// The body of the task space (point mass or rigid body).
    body: S,
    plant: Plant,
    n: usize,
    /// Unstretched cable lengths for the elastic model \[m\].
    unstretched: Vec<f64>,
    arcs: Vec<usize>,
    p_guess: Vector3<f64>,
    pdot_guess: Vector3<f64>,
    t_guess: f64,
    /// Plant winch states of the last evaluation (also the warm start of
    /// `theta -> u` and, for the carrier plant, of `p -> theta`).
    st: WinchStates,
    reference: ReferenceSolver,
    nz: usize,
    ev: Eval<K>,
    /// Sampled-data state (`None`: continuous time).
    sampled: Option<Sampled>,
    /// Buffers of the carrier and elastic plants: `rho`, `A`, `Adot xdot`,
    /// and the elastic cables' stretch.
    rho: CableVector,
    a: CableJacobian<K>,
    adot: CableVector,
    stretch: Vec<f64>,
    switches: Vec<(usize, RegionSwitch)>,
    layer_changes: Vec<(usize, LayerChange)>,
    /// Per winch: the junction crossed last, how often in a row, and the
    /// time of the first of those crossings \[s\] (chattering detection).
    crossings: Vec<(usize, usize, f64)>,
    /// The summary's reductions: fed at the output samples by the run's
    /// observer and at the ends of accepted steps without a sample by
    /// [`HybridSystem::on_step`].
    reducer: Reducer,
    /// Whether the plant is elastic (slack is `T <= 0`, not `T < 0`).
    elastic: bool,
}

impl<S: TaskSpace<K>, const K: usize> ClosedLoop<'_, S, K> {
    fn kin(&self) -> &crate::kinematics::Kinematics {
        &self.model.dynamics.kin
    }

    /// Offset of the controller states in the ODE state.
    fn zoff(&self) -> usize {
        self.plant.dim(self.n, S::NPOS + K)
    }

    /// Controller states in the ODE state: all of them in continuous time,
    /// none in sampled data (they advance at the control instants).
    fn ode_controller_states(&self) -> usize {
        if self.sampled.is_some() {
            0
        } else {
            self.nz
        }
    }

    /// One control instant of the sampled-data controller at `(t, y)`:
    /// measure, compute, hold (`model.md` section 11).
    fn control_sample(&mut self, t: f64, y: &[f64]) -> Result<(), DynamicsError> {
        let model = self.model;
        // The plant's angles and rates, and the reference, at t.
        self.evaluate(t, y, None, true)?;
        let n = self.n;
        let reference = ReferencePoint {
            p: self.ev.r.p,
            pdot: self.ev.r.pdot,
            pddot: self.ev.r.pddot,
            orientation: self.ev.r_rot,
            theta: &self.ev.theta_ref,
            thetadot: &self.ev.thetadot_ref,
            thetaddot: &self.reference.thetaddot,
            states: &self.reference.st,
        };
        let sd = self.sampled.as_mut().expect("sampled-data state");
        let h = sd.spec.period_s;
        let sensors = &model.sensors;
        for i in 0..n {
            sd.measured[i] = sd
                .spec
                .measure_angle(sensors.angle(i, sd.k, self.ev.theta[i]));
        }
        for i in 0..n {
            sd.rates[i] = if sd.spec.quantizes() {
                sd.last_measured
                    .as_ref()
                    .map_or(0.0, |last| (sd.measured[i] - last[i]) / h)
            } else {
                sensors.rate(i, sd.k, self.ev.thetadot[i])
            };
        }
        let ctx = ControlContext {
            t,
            theta: &sd.measured,
            thetadot: &sd.rates,
            reference,
            dynamics: &model.controller_dynamics,
            platform: model.controller_platform.as_ref(),
            elastic: match &self.plant {
                Plant::Elastic(cable) => Some(ElasticContext {
                    cable,
                    unstretched: &self.unstretched,
                }),
                _ => None,
            },
        };
        model.controller.output(&ctx, &sd.z, &mut sd.out);
        for (z, dz) in sd.z.iter_mut().zip(&sd.out.dz) {
            *z += h * dz;
        }
        let applied: Vec<f64> = sd.out.u.iter().map(|&u| sd.spec.apply_voltage(u)).collect();
        if sd.spec.delay {
            sd.held = std::mem::replace(&mut sd.pending, applied);
        } else {
            sd.held = applied;
        }
        sd.saturated.copy_from_slice(&sd.out.saturated);
        sd.last_measured = Some(sd.measured.clone());
        sd.k += 1;
        Ok(())
    }

    /// Winch states on the held arcs at the angles `theta`, with the drum's
    /// range checked, into `self.st`.
    fn update_states(&mut self, theta: &[f64]) -> Result<(), DynamicsError> {
        let kin = &self.model.dynamics.kin;
        for (i, &th) in theta[..self.n].iter().enumerate() {
            let w = &kin.winches[i];
            // Allow the held arc's extension a hair beyond the drum ends only
            // within an integration stage; a real excursion is an error.
            let slack = 1e-9;
            if th < -slack || th > w.theta_max() + slack || !th.is_finite() {
                w.check_theta(th).map_err(|e| winch_err(i, e))?;
            }
            self.st[i] = w.eval_on_arc_near(th, self.arcs[i], &self.st[i]);
        }
        Ok(())
    }

    /// The carrier plant's inverse kinematics: on each held arc (extended
    /// beyond its ends within a stage), Newton for `w + lw = L - rho(p)`
    /// from the last state, into `self.st`. Needs `self.rho` at `p`.
    fn solve_states_from_lengths(&mut self) -> Result<(), DynamicsError> {
        let kin = &self.model.dynamics.kin;
        let acc = kin.accounting;
        for i in 0..self.n {
            let w = &kin.winches[i];
            let target = kin.lengths[i] - self.rho[i];
            let arc = self.arcs[i];
            let mut st = self.st[i];
            let mut th = st.theta;
            let mut converged = false;
            for _ in 0..40 {
                st = w.eval_on_arc_near(th, arc, &st);
                let f = st.taken_up(acc) - target;
                let b = st.b(acc);
                if !(b > 0.0) || !f.is_finite() {
                    break;
                }
                let dth = f / b;
                th -= dth;
                if dth.abs() <= 1e-14 * (1.0 + th.abs()) {
                    converged = true;
                    break;
                }
            }
            let slack = 1e-9;
            if !converged || !th.is_finite() || th < -slack || th > w.theta_max() + slack {
                // Out of the drum's range (or no angle on the held arc):
                // name it through the drum's own inversion.
                w.check_theta(th).map_err(|e| winch_err(i, e))?;
                let th = w
                    .theta_from_taken_up(target, acc)
                    .map_err(|e| winch_err(i, e))?;
                w.check_theta(th).map_err(|e| winch_err(i, e))?;
            }
            self.st[i] = w.eval_on_arc_near(th, arc, &st);
        }
        Ok(())
    }

    /// The winch angles at the state `y` into `self.ev.theta` (the carrier
    /// plant solves them from `p`), with `self.st` updated.
    fn angles(&mut self, y: &[f64]) -> Result<(), DynamicsError> {
        if self.plant.angles_are_states() {
            self.update_states(y)?;
            self.ev.theta.copy_from_slice(&y[..self.n]);
        } else {
            let (pose, xdot) = S::read(y);
            self.kin().check_box(&pose.position_m)?;
            let geo = &self.model.dynamics.kin.geometry;
            S::rho_jacobian_curvature_into(
                geo,
                &pose,
                &xdot,
                &mut self.rho,
                &mut self.a,
                &mut self.adot,
            );
            self.solve_states_from_lengths()?;
            for i in 0..self.n {
                self.ev.theta[i] = self.st[i].theta;
            }
        }
        Ok(())
    }

    /// The closed loop at `(t, y)` into `self.ev`; the reference from
    /// `shared` when it holds `t`.
    fn evaluate(
        &mut self,
        t: f64,
        y: &[f64],
        shared: Option<&RefPoint>,
        with_reference: bool,
    ) -> Result<(), DynamicsError> {
        let model = self.model;
        let dynamics = &model.dynamics;
        let n = self.n;
        self.angles(y)?;
        let r = model.trajectory.eval(t);
        let r_rot = model.reference_orientation(t);
        let acc = dynamics.kin.accounting;
        // Winch rates: states, or from the body's twist.
        match self.plant {
            Plant::Carrier => {
                let (_, xdot) = S::read(y);
                let ap = &self.a * xdot;
                for i in 0..n {
                    self.ev.thetadot[i] = -ap[i] / self.st[i].b(acc);
                }
            }
            _ => self.ev.thetadot.copy_from_slice(&y[n..2 * n]),
        }
        if self.sampled.is_none() || with_reference {
            self.reference.solve(model, t, &r, &r_rot, shared)?;
            for i in 0..n {
                self.ev.theta_ref[i] = self.reference.st[i].theta;
                self.ev.thetadot_ref[i] = self.reference.thetadot[i];
            }
        }
        match &self.sampled {
            None => {
                let zoff = self.zoff();
                let z = &y[zoff..zoff + self.nz];
                let ctx = ControlContext {
                    t,
                    theta: &self.ev.theta,
                    thetadot: &self.ev.thetadot,
                    reference: ReferencePoint {
                        p: r.p,
                        pdot: r.pdot,
                        pddot: r.pddot,
                        orientation: r_rot,
                        theta: &self.ev.theta_ref,
                        thetadot: &self.ev.thetadot_ref,
                        thetaddot: &self.reference.thetaddot,
                        states: &self.reference.st,
                    },
                    dynamics: &model.controller_dynamics,
                    platform: model.controller_platform.as_ref(),
                    elastic: match &self.plant {
                        Plant::Elastic(cable) => Some(ElasticContext {
                            cable,
                            unstretched: &self.unstretched,
                        }),
                        _ => None,
                    },
                };
                model.controller.output(&ctx, z, &mut self.ev.ctrl);
            }
            Some(sd) => {
                self.ev.ctrl.u.copy_from_slice(&sd.held);
                self.ev.ctrl.saturated.copy_from_slice(&sd.saturated);
            }
        }
        let u = &self.ev.ctrl.u;
        match self.plant {
            Plant::WinchAngles => {
                let thetadot = Vector3::new(y[3], y[4], y[5]);
                let u3 = Vector3::new(u[0], u[1], u[2]);
                let st = &self.st;
                // Predict from the last solution to save a Newton step.
                let guess = self.p_guess + self.pdot_guess * (t - self.t_guess);
                let (p, a) = match dynamics.kin.fk_states_jacobian(st, &guess) {
                    Ok(pa) => pa,
                    Err(_) => dynamics.kin.fk_states_jacobian(st, &self.p_guess)?,
                };
                let ev = dynamics.rigid_with_jacobian(t, &p, &a, st, &thetadot, &u3, &r.pdot)?;
                self.p_guess = p;
                self.pdot_guess = ev.pdot;
                self.t_guess = t;
                let out = &mut self.ev;
                // Only a point mass has this plant (`Plant::check`): K = 3.
                let widen = |v: &Vector3<f64>| SVector::<f64, K>::from_fn(|i, _| v[i]);
                out.pose = Pose::at(p);
                out.xdot = widen(&ev.pdot);
                out.xddot = widen(&ev.pddot);
                out.thetaddot.copy_from_slice(ev.thetaddot.as_slice());
                out.m_m.copy_from_slice(ev.m_m.as_slice());
                out.tension.copy_from_slice(ev.tension.as_slice());
                out.cond = ev.cond;
                // The bookkeeping residual is a diagnostic of the samples
                // only (see `bookkeeping_residual`), not of every stage.
                out.residual = f64::NAN;
            }
            Plant::Carrier => {
                let (pose, xdot) = S::read(y);
                let mass_free = self.body.mass_and_free_wrench(&pose, &xdot);
                let ev = dynamics.carrier_rigid(
                    t,
                    &self.a,
                    self.adot.as_slice(),
                    &self.st,
                    &xdot,
                    u,
                    mass_free,
                )?;
                let out = &mut self.ev;
                out.pose = pose;
                out.xdot = xdot;
                out.xddot = ev.pddot;
                out.thetaddot.copy_from_slice(ev.thetaddot.as_slice());
                out.m_m.copy_from_slice(ev.m_m.as_slice());
                out.tension.copy_from_slice(ev.tension.as_slice());
                out.cond = 1.0;
                out.residual = f64::NAN;
            }
            Plant::Elastic(cable) => {
                let (pose, xdot) = S::read(&y[2 * n..]);
                dynamics.kin.check_box(&pose.position_m)?;
                S::rho_jacobian_into(&dynamics.kin.geometry, &pose, &mut self.rho, &mut self.a);
                let force = dynamics.elastic_into(
                    &cable,
                    &self.unstretched,
                    self.rho.as_slice(),
                    &self.a,
                    &xdot,
                    &self.st,
                    &y[n..2 * n],
                    u,
                    ElasticOut {
                        tension: &mut self.ev.tension,
                        stretch: &mut self.stretch,
                        m_m: &mut self.ev.m_m,
                        thetaddot: &mut self.ev.thetaddot,
                    },
                );
                let xddot = self.body.acceleration(&pose, &xdot, &force).ok_or(
                    DynamicsError::Singular {
                        what: "platform mass matrix",
                        t,
                    },
                )?;
                let out = &mut self.ev;
                out.pose = pose;
                out.xdot = xdot;
                out.xddot = xddot;
                out.cond = 1.0;
                out.residual = self.stretch.iter().fold(0.0, |m: f64, s| m.max(s.abs()));
            }
        }
        self.ev.r = r;
        self.ev.r_rot = r_rot;
        if model.platform.is_some() {
            self.ev.orientation_error = self.ev.pose.orientation.angle_to(&r_rot.q);
        }
        Ok(())
    }
}

impl<S: TaskSpace<K>, const K: usize> HybridSystem for ClosedLoop<'_, S, K> {
    type Error = DynamicsError;

    fn dim(&self) -> usize {
        self.plant.dim(self.n, S::NPOS + K) + self.ode_controller_states()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64]) -> Result<(), DynamicsError> {
        self.evaluate(t, y, None, false)?;
        let n = self.n;
        let ev = &self.ev;
        match self.plant {
            Plant::WinchAngles => {
                dydt[..n].copy_from_slice(&y[n..2 * n]);
                dydt[n..2 * n].copy_from_slice(&ev.thetaddot);
            }
            Plant::Carrier => {
                S::pose_rate(y, &mut dydt[..S::NPOS]);
                dydt[S::NPOS..S::NPOS + K].copy_from_slice(ev.xddot.as_slice());
            }
            Plant::Elastic(_) => {
                dydt[..n].copy_from_slice(&y[n..2 * n]);
                dydt[n..2 * n].copy_from_slice(&ev.thetaddot);
                let b = 2 * n;
                S::pose_rate(&y[b..], &mut dydt[b..b + S::NPOS]);
                dydt[b + S::NPOS..b + S::NPOS + K].copy_from_slice(ev.xddot.as_slice());
            }
        }
        if self.sampled.is_none() {
            let zoff = self.zoff();
            dydt[zoff..zoff + self.nz].copy_from_slice(&ev.ctrl.dz[..self.nz]);
        }
        Ok(())
    }

    fn on_step(&mut self, t: f64, _y: &[f64], next_output: Option<f64>) {
        // A step that holds an output time is resolved by its samples; one
        // that holds none (a step longer than the output interval, or a
        // coarse interval) adds its end point, which the last rhs call
        // evaluated: the states of `self.ev` read here (tensions, voltages,
        // rates, carrier and reference position) are not touched by the
        // event functions evaluated since.
        if next_output.is_none_or(|to| to > t) {
            // The angles are those of the step end where they are states
            // (the carrier plant's event functions solve them anew), and
            // the reference angles are solved at every rhs call in
            // continuous time only.
            let theta = self.plant.angles_are_states() && self.sampled.is_none();
            let drives = &self.model.dynamics.drives;
            self.reducer.fold(t, &self.ev, self.elastic, drives, theta);
        }
    }

    fn n_events(&self) -> usize {
        2 * self.n
    }

    fn events(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        if !self.plant.angles_are_states() {
            // The angles follow from p; where they cannot be solved the
            // next evaluation reports it, so keep the last ones here.
            let _ = self.angles(y);
        }
        let kin = &self.model.dynamics.kin;
        for i in 0..self.n {
            let w = &kin.winches[i];
            let th = if self.plant.angles_are_states() {
                y[i]
            } else {
                self.st[i].theta
            };
            g[2 * i] = th - w.arc_start(self.arcs[i]);
            g[2 * i + 1] = th - w.arc_start(self.arcs[i] + 1);
        }
    }

    fn event_direction(&self, k: usize) -> Direction {
        if k % 2 == 0 {
            Direction::Falling
        } else {
            Direction::Rising
        }
    }

    fn on_event(&mut self, k: usize, t: f64, y: &mut [f64]) -> Result<EventAction, DynamicsError> {
        let i = k / 2;
        let model = self.model;
        let kin = &model.dynamics.kin;
        let w = &kin.winches[i];
        let arc = self.arcs[i];
        let theta = if self.plant.angles_are_states() {
            y[i]
        } else {
            self.st[i].theta
        };
        let new_arc = if k % 2 == 0 {
            if arc == 0 {
                return Err(winch_err(i, WinchError::BelowAttachment { theta }));
            }
            arc - 1
        } else {
            if arc + 1 >= w.n_arcs() {
                return Err(winch_err(
                    i,
                    WinchError::OverCapacity {
                        theta,
                        theta_max: w.theta_max(),
                        layers: w.layers(),
                    },
                ));
            }
            arc + 1
        };
        let junction = arc.max(new_arc);
        let th_j = w.arc_start(junction);
        if self.plant.angles_are_states() {
            // Snap the angle onto the junction.
            y[i] = th_j;
        }
        // Chattering: the same junction crossed back and forth many times
        // within a short window.
        let c = &mut self.crossings[i];
        if c.0 == junction && t - c.2 <= CHATTER_WINDOW_S {
            c.1 += 1;
        } else {
            *c = (junction, 1, t);
        }
        if c.1 >= CHATTER_CROSSINGS {
            return Err(DynamicsError::Chattering {
                winch: i + 1,
                theta: th_j,
                crossings: c.1,
                t_start: c.2,
                t,
            });
        }
        self.arcs[i] = new_arc;
        let st = w.eval_on_arc(th_j, new_arc);
        let prev = w.eval_on_arc(th_j, arc);
        if !self.plant.angles_are_states() {
            // The carrier plant's angle is solved on the new arc from here.
            self.st[i] = st;
        }
        if st.region != prev.region {
            self.switches.push((
                i,
                RegionSwitch {
                    t_s: t,
                    region: st.region,
                    arc: new_arc,
                    r_m: st.r,
                },
            ));
        } else {
            self.layer_changes.push((
                i,
                LayerChange {
                    t_s: t,
                    arc: new_arc,
                    r_before_m: prev.r,
                    r_m: st.r,
                },
            ));
        }
        Ok(EventAction::Continue)
    }

    fn on_breakpoint(&mut self, t: f64, y: &mut [f64]) -> Result<(), DynamicsError> {
        if let Some(sd) = &self.sampled {
            let due = sd.spec.instant(sd.k);
            if t >= due - 1e-12 * due.abs().max(1.0) {
                self.control_sample(t, y)?;
            }
        }
        Ok(())
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let path = self.model.trajectory.next_breakpoint(t);
        let control = self.sampled.as_ref().map(|sd| {
            let mut k = sd.k;
            while sd.spec.instant(k) <= t {
                k += 1;
            }
            sd.spec.instant(k)
        });
        match (path, control) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

/// Running reductions over the samples and the ends of accepted steps
/// between them (the summary without a trace). Points come in time order.
#[derive(Debug, Clone)]
struct Reducer {
    max_pos_err: f64,
    /// Largest angle of `R_ref R^T` \[rad\] (platforms).
    max_orient_err: f64,
    /// The angle above which tracking is lost \[rad\] (infinite for a
    /// point mass).
    orient_limit: f64,
    /// `|p_ref - p|` above which tracking is lost \[m\].
    tracking_limit: f64,
    tracking_lost_at: Option<f64>,
    max_i: Vec<f64>,
    max_pos_err_xyz: [f64; 3],
    max_theta_err: Vec<f64>,
    max_u: Vec<f64>,
    min_t: Vec<f64>,
    max_cond: f64,
    max_residual: f64,
    open: Vec<Option<TensionInterval>>,
    intervals: Vec<TensionInterval>,
    any_bad_since: Option<f64>,
    bad_time: f64,
    last_t: f64,
    gap_open: Vec<Option<ReferenceGap>>,
    gaps: Vec<ReferenceGap>,
    sat_open: Vec<Option<SaturationInterval>>,
    saturation: Vec<SaturationInterval>,
    time_saturated: Vec<f64>,
    /// Time \[s\] of the previous sample (NaN before the first).
    prev_t: f64,
    /// Findings against the scenario's limits and ratings.
    limits: Vec<(f64, f64)>,
    rated_current: Vec<f64>,
    rated_speed: Vec<f64>,
    max_t: Vec<f64>,
    max_speed: Vec<f64>,
    below_min: Exceedances,
    above_max: Exceedances,
    over_current: Exceedances,
    over_speed: Exceedances,
    lost: Exceedances,
    /// `int i^2 dt` per motor \[A^2 s\], the last `i^2`, and the first time.
    i2_int: Vec<f64>,
    last_i2: Vec<f64>,
    t_first: f64,
}

impl Reducer {
    fn new(n: usize, tracking_limit: f64, orient_limit: f64) -> Self {
        Self {
            max_pos_err: 0.0,
            max_orient_err: 0.0,
            orient_limit,
            tracking_limit,
            tracking_lost_at: None,
            max_i: vec![0.0; n],
            max_pos_err_xyz: [0.0; 3],
            max_theta_err: vec![0.0; n],
            max_u: vec![0.0; n],
            min_t: vec![f64::INFINITY; n],
            max_cond: 1.0,
            max_residual: 0.0,
            open: vec![None; n],
            intervals: Vec::new(),
            any_bad_since: None,
            bad_time: 0.0,
            last_t: 0.0,
            gap_open: vec![None; n],
            gaps: Vec::new(),
            sat_open: vec![None; n],
            saturation: Vec::new(),
            time_saturated: vec![0.0; n],
            prev_t: f64::NAN,
            limits: vec![(0.0, f64::INFINITY); n],
            rated_current: vec![f64::INFINITY; n],
            rated_speed: vec![f64::INFINITY; n],
            max_t: vec![f64::NEG_INFINITY; n],
            max_speed: vec![0.0; n],
            below_min: Exceedances::new(n),
            above_max: Exceedances::new(n),
            over_current: Exceedances::new(n),
            over_speed: Exceedances::new(n),
            lost: Exceedances::new(1),
            i2_int: vec![0.0; n],
            last_i2: vec![0.0; n],
            t_first: f64::NAN,
        }
    }

    /// The reductions of a run of `model`, judged against its tension
    /// limits and its motors' ratings.
    fn for_model(model: &Model) -> Self {
        let n = model.n_cables();
        let orient_limit = model
            .platform
            .as_ref()
            .map_or(f64::INFINITY, |pb| pb.tracking_limit_rad);
        let mut r = Self::new(n, model.tracking_limit_m, orient_limit);
        if model.tension_limits_n.len() == n {
            r.limits.clone_from(&model.tension_limits_n);
        }
        let drives = &model.dynamics.drives;
        r.rated_current = drives.iter().map(|d| d.motor.rated_current_a).collect();
        r.rated_speed = drives
            .iter()
            .map(|d| d.motor.rated_speed_rad_per_s)
            .collect();
        r
    }

    /// Fold in the closed loop `ev` at `t`: an output sample
    /// (`with_theta`), or the end of an accepted step, whose winch angles
    /// `ev.theta` may have been overwritten since by the event functions.
    // Several arrays indexed by cable: range loops read clearest.
    #[allow(clippy::needless_range_loop)]
    fn fold<const K: usize>(
        &mut self,
        t: f64,
        ev: &Eval<K>,
        elastic: bool,
        drives: &[Drive],
        with_theta: bool,
    ) {
        let dp = ev.r.p - ev.pose.position_m;
        let err = dp.norm();
        self.max_pos_err = self.max_pos_err.max(err);
        self.max_orient_err = self.max_orient_err.max(ev.orientation_error);
        let lost = err > self.tracking_limit || ev.orientation_error > self.orient_limit;
        if self.tracking_lost_at.is_none() && lost {
            self.tracking_lost_at = Some(t);
        }
        self.lost.push(0, t, lost, err, false);
        if self.t_first.is_nan() {
            self.t_first = t;
        }
        let dt_i2 = if self.prev_t.is_nan() {
            0.0
        } else {
            t - self.prev_t
        };
        for i in 0..3 {
            self.max_pos_err_xyz[i] = self.max_pos_err_xyz[i].max(dp[i].abs());
        }
        for i in 0..ev.tension.len() {
            if with_theta {
                self.max_theta_err[i] =
                    self.max_theta_err[i].max((ev.theta_ref[i] - ev.theta[i]).abs());
            }
            self.max_u[i] = self.max_u[i].max(ev.ctrl.u[i].abs());
            let current = drives[i].current(ev.ctrl.u[i], ev.thetadot[i]);
            self.max_i[i] = self.max_i[i].max(current.abs());
            self.min_t[i] = self.min_t[i].min(ev.tension[i]);
            self.max_t[i] = self.max_t[i].max(ev.tension[i]);
            let (lo, hi) = self.limits[i];
            let tension = ev.tension[i];
            let low = if elastic && lo <= 0.0 {
                tension <= 0.0
            } else {
                tension < lo
            };
            self.below_min.push(i, t, low, tension, true);
            self.above_max.push(i, t, tension > hi, tension, false);
            let i_abs = current.abs();
            let over = i_abs > self.rated_current[i];
            self.over_current.push(i, t, over, i_abs, false);
            let speed = (drives[i].gear.ratio * ev.thetadot[i]).abs();
            self.max_speed[i] = self.max_speed[i].max(speed);
            let fast = speed > self.rated_speed[i];
            self.over_speed.push(i, t, fast, speed, false);
            let i2 = current * current;
            self.i2_int[i] += 0.5 * (self.last_i2[i] + i2) * dt_i2;
            self.last_i2[i] = i2;
            let bad = if elastic {
                ev.tension[i] <= 0.0
            } else {
                ev.tension[i] < 0.0
            };
            match (&mut self.open[i], bad) {
                (Some(iv), true) => {
                    iv.t_end_s = t;
                    iv.min_tension_n = iv.min_tension_n.min(ev.tension[i]);
                }
                (None, true) => {
                    self.open[i] = Some(TensionInterval {
                        cable: i + 1,
                        t_start_s: t,
                        t_end_s: t,
                        min_tension_n: ev.tension[i],
                    })
                }
                (Some(_), false) => self.intervals.push(self.open[i].take().expect("open")),
                (None, false) => {}
            }
        }
        let dt = if self.prev_t.is_nan() {
            0.0
        } else {
            t - self.prev_t
        };
        self.prev_t = t;
        for i in 0..ev.ctrl.saturated.len() {
            let sat = ev.ctrl.saturated[i];
            if sat {
                self.time_saturated[i] += dt;
            }
            match (&mut self.sat_open[i], sat) {
                (Some(iv), true) => iv.t_end_s = t,
                (None, true) => {
                    self.sat_open[i] = Some(SaturationInterval {
                        motor: i + 1,
                        t_start_s: t,
                        t_end_s: t,
                    })
                }
                (Some(_), false) => self.saturation.push(self.sat_open[i].take().expect("open")),
                (None, false) => {}
            }
        }
        let any_bad = self.open.iter().any(Option::is_some);
        match (self.any_bad_since, any_bad) {
            (None, true) => self.any_bad_since = Some(t),
            (Some(t0), false) => {
                self.bad_time += self.last_t - t0;
                self.any_bad_since = None;
            }
            _ => {}
        }
        self.last_t = t;
        self.max_cond = self.max_cond.max(ev.cond);
        self.max_residual = self.max_residual.max(ev.residual);
    }

    /// Fold in which winches' references lie in a jump at sample `t`.
    fn push_gaps(&mut self, t: f64, gap: &[bool], theta_ref: &[f64]) {
        for (i, &in_gap) in gap.iter().enumerate() {
            match (&mut self.gap_open[i], in_gap) {
                (Some(g), true) => g.t_end_s = t,
                (None, true) => {
                    self.gap_open[i] = Some(ReferenceGap {
                        winch: i + 1,
                        t_start_s: t,
                        t_end_s: t,
                        theta_rad: theta_ref[i],
                    })
                }
                (Some(_), false) => self.gaps.push(self.gap_open[i].take().expect("open")),
                (None, false) => {}
            }
        }
    }

    fn finish(mut self) -> Self {
        for g in self.gap_open.iter_mut().filter_map(Option::take) {
            self.gaps.push(g);
        }
        self.gaps.sort_by(|a, b| {
            a.t_start_s
                .total_cmp(&b.t_start_s)
                .then(a.winch.cmp(&b.winch))
        });
        for iv in self.open.iter_mut().filter_map(Option::take) {
            self.intervals.push(iv);
        }
        for iv in self.sat_open.iter_mut().filter_map(Option::take) {
            self.saturation.push(iv);
        }
        self.saturation.sort_by(|a, b| {
            a.t_start_s
                .total_cmp(&b.t_start_s)
                .then(a.motor.cmp(&b.motor))
        });
        if let Some(t0) = self.any_bad_since.take() {
            self.bad_time += self.last_t - t0;
        }
        self.intervals.sort_by(|a, b| {
            a.t_start_s
                .total_cmp(&b.t_start_s)
                .then(a.cable.cmp(&b.cable))
        });
        self
    }
}

/// `max_i |rho_i(p) + w_i + lw_i - L_i|` \[m\]: how well a rigid-cable
/// sample keeps the cable-length bookkeeping.
fn bookkeeping_residual<S: TaskSpace<K>, const K: usize>(sys: &ClosedLoop<S, K>) -> f64 {
    let kin = sys.kin();
    let residual = |rho: &[f64]| {
        (0..sys.n)
            .map(|i| (rho[i] + sys.st[i].taken_up(kin.accounting) - kin.lengths[i]).abs())
            .fold(0.0, f64::max)
    };
    if sys.n == 3 && sys.model.platform.is_none() {
        return residual(
            kin.geometry
                .rho_jacobian3(&sys.ev.pose.position_m)
                .0
                .as_slice(),
        );
    }
    let rho = S::rho_jacobian(&kin.geometry, &sys.ev.pose).0;
    (0..sys.n)
        .map(|i| (rho[i] + sys.st[i].taken_up(kin.accounting) - kin.lengths[i]).abs())
        .fold(0.0, f64::max)
}

/// The sample at `t`, after `sys.evaluate(t, y)`.
fn sample_of<S: TaskSpace<K>, const K: usize>(
    sys: &ClosedLoop<S, K>,
    t: f64,
) -> Result<Sample, DynamicsError> {
    let dynamics = &sys.model.dynamics;
    let ev = &sys.ev;
    let r = &ev.r;
    let n = sys.n;
    let m_ref = reference_torques(sys, t)?;
    let st = &sys.st;
    let a3 = |v: &Vector3<f64>| [v[0], v[1], v[2]];
    let omega = vals(&ev.thetadot);
    fn per(n: usize, f: impl Fn(usize) -> f64) -> CableValues {
        if n <= INLINE_CABLES {
            let mut buf = [0.0; INLINE_CABLES];
            for (i, b) in buf.iter_mut().enumerate().take(n) {
                *b = f(i);
            }
            CableValues::from_buf_and_len(buf, n)
        } else {
            (0..n).map(f).collect()
        }
    }
    fn vals(v: &[f64]) -> CableValues {
        if v.len() <= INLINE_CABLES {
            let mut buf = [0.0; INLINE_CABLES];
            buf[..v.len()].copy_from_slice(v);
            CableValues::from_buf_and_len(buf, v.len())
        } else {
            CableValues::from_slice(v)
        }
    }
    let v = S::linear(&ev.xdot);
    let orientation = sys.model.platform.as_ref().map(|_| OrientationSample {
        angles: ev.pose.angles_rad(),
        angles_ref: Pose::new(r.p, ev.r_rot.q).angles_rad(),
        w: [ev.xdot[3], ev.xdot[4], ev.xdot[5]],
        w_ref: a3(&ev.r_rot.omega),
    });
    Ok(Sample {
        t,
        p: a3(&ev.pose.position_m),
        p_ref: a3(&r.p),
        v: a3(&v),
        v_ref: a3(&r.pdot),
        vc: v.norm(),
        vc_ref: r.pdot.norm(),
        orientation,
        theta: vals(&ev.theta),
        theta_ref: vals(&ev.theta_ref),
        i: per(n, |i| dynamics.drives[i].current(ev.ctrl.u[i], omega[i])),
        omega_ref: vals(&ev.thetadot_ref),
        u: vals(&ev.ctrl.u),
        m: vals(&ev.m_m),
        m_ref,
        tension: vals(&ev.tension),
        r: per(n, |i| st[i].r),
        dr_dt: per(n, |i| st[i].dr * omega[i]),
        lw: per(n, |i| st[i].lw),
        dlw_dt: per(n, |i| st[i].dlw * omega[i]),
        gamma: per(n, |i| st[i].gamma),
        region: st.iter().map(|s| s.region).collect(),
        omega,
    })
}

/// Load torques `M_ref` [N m] of the reference motion: through the
/// formulation's torque map for the 3-cable winch-angle plant; for any other
/// robot `M_ref,i = B_i T_ref,i` with `T_ref` the least-norm solution of
/// `-A^T T = m (pddot_ref + g e_z)`.
fn reference_torques<S: TaskSpace<K>, const K: usize>(
    sys: &ClosedLoop<S, K>,
    t: f64,
) -> Result<CableValues, DynamicsError> {
    let dynamics = &sys.model.dynamics;
    let r = &sys.ev.r;
    let st = sys.reference.states();
    if sys.n == 3 && sys.model.platform.is_none() {
        let td = Vector3::new(
            sys.ev.thetadot_ref[0],
            sys.ev.thetadot_ref[1],
            sys.ev.thetadot_ref[2],
        );
        let m = dynamics.reference_torques(t, &r.p, &r.pdot, &r.pddot, st, &td)?;
        return Ok(CableValues::from_slice(m.as_slice()));
    }
    // The wrench the cables supply, `-A^T T = W = M xddot_ref + c - w_g`.
    let pose = Pose::new(r.p, sys.ev.r_rot.q);
    let (xdot, xddot) = S::reference_twist(&r.pdot, &r.pddot, &sys.ev.r_rot);
    let (mm, free) = sys.body.mass_and_free_wrench(&pose, &xdot);
    let force = mm * xddot - free;
    let (_, a) = S::rho_jacobian(&dynamics.kin.geometry, &pose);
    let ata: SMatrix<f64, K, K> = a.transpose() * &a;
    let y = ata
        .cholesky()
        .ok_or(DynamicsError::Singular {
            what: "cable Jacobian A",
            t,
        })?
        .solve(&-force);
    let tension = &a * y;
    let acc = dynamics.kin.accounting;
    Ok((0..sys.n).map(|i| st[i].b(acc) * tension[i]).collect())
}

/// Instantaneous power terms of a rigid-cable sample \[W\], for checking the
/// power balance: electrical input = resistive + friction + gear loss +
/// kinetic-energy rate (drives and carrier) + potential-energy rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerBalance {
    /// Time \[s\].
    pub t: f64,
    /// `sum u i` \[W\].
    pub electrical: f64,
    /// Resistive, friction and gear losses \[W\].
    pub losses: f64,
    /// Rate of kinetic energy of drives and carrier \[W\].
    pub kinetic_rate: f64,
    /// Rate of potential energy `m g zdot` \[W\].
    pub potential_rate: f64,
}

impl PowerBalance {
    /// `electrical - (losses + kinetic_rate + potential_rate)` \[W\].
    pub fn residual(&self) -> f64 {
        self.electrical - (self.losses + self.kinetic_rate + self.potential_rate)
    }
}

/// What a run reports as it goes, besides its summary: the trace, progress,
/// the power balance. Every method has a no-op default, and `()` observes
/// nothing; a pair `(A, B)` observes with both.
pub trait Observer {
    /// Whether [`Observer::sample`] wants full samples (building them costs
    /// a little at every output time).
    fn wants_samples(&self) -> bool {
        false
    }

    /// A recorded sample and, for rigid cables, its power balance (`None`
    /// for elastic cables, whose stored elastic energy it does not count).
    fn sample(&mut self, _sample: &Sample, _power: Option<&PowerBalance>) {}

    /// [`Observer::sample`] with the sample given away (the trace recorder
    /// keeps it without a copy). The default lends it to
    /// [`Observer::sample`].
    fn sample_owned(&mut self, sample: Sample, power: Option<&PowerBalance>) {
        self.sample(&sample, power);
    }

    /// The simulated time \[s\] reached at each output sample.
    fn progress(&mut self, _t: f64) {}

    /// Whether the run should go on; asked after each output sample (after
    /// [`Observer::progress`]). Returning `false` ends the run there, as a
    /// completed run of the time reached (`Summary::t_reached_s`): a way for
    /// a front end to abort (Ctrl-C, an error in a user callback). The
    /// default always goes on.
    fn keep_going(&self) -> bool {
        true
    }

    /// Why the observer could not go on (a trace recorder out of memory):
    /// asked when [`Observer::keep_going`] said no, it turns the end of the
    /// run into a failure with this message. The default: none.
    fn failure(&self) -> Option<String> {
        None
    }
}

impl Observer for () {}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn wants_samples(&self) -> bool {
        self.0.wants_samples() || self.1.wants_samples()
    }
    fn sample(&mut self, sample: &Sample, power: Option<&PowerBalance>) {
        self.0.sample(sample, power);
        self.1.sample(sample, power);
    }
    fn sample_owned(&mut self, sample: Sample, power: Option<&PowerBalance>) {
        // The second observer gets the sample itself: put a recorder last.
        if self.0.wants_samples() {
            self.0.sample(&sample, power);
        }
        self.1.sample_owned(sample, power);
    }
    fn progress(&mut self, t: f64) {
        self.0.progress(t);
        self.1.progress(t);
    }
    fn keep_going(&self) -> bool {
        self.0.keep_going() && self.1.keep_going()
    }
    fn failure(&self) -> Option<String> {
        self.0.failure().or_else(|| self.1.failure())
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn wants_samples(&self) -> bool {
        (**self).wants_samples()
    }
    fn sample(&mut self, sample: &Sample, power: Option<&PowerBalance>) {
        (**self).sample(sample, power);
    }
    fn sample_owned(&mut self, sample: Sample, power: Option<&PowerBalance>) {
        (**self).sample_owned(sample, power);
    }
    fn progress(&mut self, t: f64) {
        (**self).progress(t);
    }
    fn keep_going(&self) -> bool {
        (**self).keep_going()
    }
    fn failure(&self) -> Option<String> {
        (**self).failure()
    }
}

/// Records the [`Trace`]. Its memory grows by fallible reservations: a
/// trace that does not fit in memory ends the run as failed (see
/// [`Observer::failure`]) instead of aborting the process.
#[derive(Debug, Default)]
pub struct TraceRecorder {
    /// The samples so far.
    pub trace: Trace,
    /// Samples that could not be allocated (`Some(len)` once it failed).
    failed_at: Option<usize>,
}

impl TraceRecorder {
    /// A recorder with room for the trace of `model` reserved up front
    /// (capped at 2^24 samples); if that cannot be allocated, the run fails
    /// at its first sample with the size named.
    pub fn for_model(model: &Model) -> Self {
        let mut rec = Self::default();
        if let Some(n) = trace_capacity(model) {
            if rec.trace.samples.try_reserve_exact(n).is_err() {
                rec.failed_at = Some(n);
            }
        }
        rec
    }

    /// Room for more samples; `false` (and the failure noted) when the
    /// memory cannot be had.
    #[cold]
    fn grow(&mut self) -> bool {
        if self.failed_at.is_some() {
            return false;
        }
        let v = &mut self.trace.samples;
        let more = v.len().max(1024);
        if v.try_reserve(more).is_err() {
            self.failed_at = Some(v.len() + more);
            return false;
        }
        true
    }
}

impl Observer for TraceRecorder {
    fn wants_samples(&self) -> bool {
        true
    }
    fn sample(&mut self, sample: &Sample, _power: Option<&PowerBalance>) {
        let v = &self.trace.samples;
        if v.len() < v.capacity() || self.grow() {
            self.trace.samples.push(sample.clone());
        }
    }
    fn sample_owned(&mut self, sample: Sample, _power: Option<&PowerBalance>) {
        // A failed recorder has len == capacity, so `grow` says no again.
        let v = &self.trace.samples;
        if v.len() < v.capacity() || self.grow() {
            self.trace.samples.push(sample);
        }
    }
    fn keep_going(&self) -> bool {
        self.failed_at.is_none()
    }
    fn failure(&self) -> Option<String> {
        self.failed_at.map(|n| {
            format!(
                "the trace does not fit in memory: {n} samples of {} bytes ({:.0} MiB) could not be allocated; raise simulation.output_interval_s or lower simulation.duration_s",
                std::mem::size_of::<Sample>(),
                (n as f64 * std::mem::size_of::<Sample>() as f64) / (1u64 << 20) as f64
            )
        })
    }
}

/// Records the power balance at every output sample (rigid cables).
#[derive(Debug, Default)]
pub struct PowerRecorder {
    /// The balances so far.
    pub balance: Vec<PowerBalance>,
}

impl Observer for PowerRecorder {
    fn wants_samples(&self) -> bool {
        true
    }
    fn sample(&mut self, _sample: &Sample, power: Option<&PowerBalance>) {
        if let Some(p) = power {
            self.balance.push(*p);
        }
    }
}

/// Calls a function with the simulated time \[s\] at each output sample (for
/// progress bars).
pub struct Progress<F: FnMut(f64)>(pub F);

impl<F: FnMut(f64)> Observer for Progress<F> {
    fn progress(&mut self, t: f64) {
        (self.0)(t);
    }
}

/// The initial pose of `model`: `p0` with the reference's first
/// orientation.
fn initial_pose(model: &Model) -> Pose {
    Pose::new(model.p0, model.reference_orientation(0.0).q)
}

fn initial_state<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    plant: Plant,
    nz: usize,
) -> Vec<f64> {
    let n = model.n_cables();
    let nz = if model.sampling.is_some() { 0 } else { nz };
    let mut y = vec![0.0; plant.dim(n, S::NPOS + K) + nz];
    let pose = initial_pose(model);
    match plant {
        Plant::WinchAngles => y[..n].copy_from_slice(model.theta0.as_slice()),
        Plant::Carrier => S::write_pose(&pose, &mut y),
        Plant::Elastic(_) => {
            y[..n].copy_from_slice(model.theta0.as_slice());
            S::write_pose(&pose, &mut y[2 * n..]);
        }
    }
    y
}

/// How a run starts (`simulation.start`, `model.md` section 13).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Start {
    /// The paper's start: winch angles from the calibration, the
    /// controller's states zero, elastic cables pre-stretched by the
    /// least-norm static tensions (those that are positive).
    #[default]
    Rest,
    /// Static equilibrium at the reference's first pose: the tensions
    /// `T0` of the static wrench by `method` within `limits` (refused if
    /// infeasible), elastic cables pre-stretched to carry them, the drives
    /// at their holding voltages `u_i = S_v,i B_i T0_i`, and the
    /// controller's states set so that its first output is that voltage.
    Equilibrium {
        /// The tension limits of the cables \[N\].
        limits: crate::tension::TensionLimits,
        /// The tension distribution method.
        method: crate::tension::Method,
    },
}

impl Start {
    /// `rest` or `equilibrium`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Start::Rest => "rest",
            Start::Equilibrium { .. } => "equilibrium",
        }
    }
}

/// The static tensions \[N\] at the initial pose of `model`: the least-norm
/// solution of `-A^T T = -w_g` (at rest: `c = 0`).
fn least_norm_static<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: &S,
    pose: &Pose,
) -> Result<CableVector, DynamicsError> {
    let (_, a) = S::rho_jacobian(&model.dynamics.kin.geometry, pose);
    let (_, free) = body.mass_and_free_wrench(pose, &SVector::zeros());
    let ata: SMatrix<f64, K, K> = a.transpose() * &a;
    let y = ata
        .cholesky()
        .ok_or(DynamicsError::Singular {
            what: "cable Jacobian A at the start",
            t: 0.0,
        })?
        .solve(&free);
    Ok(&a * y)
}

/// The equilibrium tensions \[N\] at the initial pose, by `method` within
/// `limits`; an error naming the pose and the limits if none is feasible.
fn equilibrium_tensions<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: &S,
    pose: &Pose,
    limits: &crate::tension::TensionLimits,
    method: &crate::tension::Method,
) -> Result<CableVector, SimError> {
    let (_, a) = S::rho_jacobian(&model.dynamics.kin.geometry, pose);
    let (_, free) = body.mass_and_free_wrench(pose, &SVector::zeros());
    let d = crate::tension::distribute(&a, &(-free), limits, method).map_err(|e| {
        SimError::Invalid(format!(
            "simulation.start = \"equilibrium\": no tension distribution at the start pose: {e}"
        ))
    })?;
    if !d.feasible {
        let p = pose.position_m;
        return Err(SimError::Invalid(format!(
            "simulation.start = \"equilibrium\": no feasible tensions hold the body still at the start pose ({:.4}, {:.4}, {:.4}) m within the tension limits {:.4}..{:.4} N (method {}: margin {:.4} N); move trajectory.start_m, widen tension.min_n/max_n, or use simulation.start = \"rest\"",
            p.x,
            p.y,
            p.z,
            limits.lo().min(),
            limits.hi().max(),
            method.as_str(),
            d.margin_n
        )));
    }
    Ok(d.tensions)
}

fn new_system<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: S,
) -> Result<(ClosedLoop<'_, S, K>, Option<Vec<f64>>), SimError> {
    let n = model.n_cables();
    let nz = model.controller.n_states(n);
    let plant = model.plant();
    plant.check(&model.dynamics, model.platform.is_some())?;
    let kin = &model.dynamics.kin;
    if model.theta0.len() != n {
        return Err(SimError::Invalid(format!(
            "the model has {n} cables but {} initial winch angles",
            model.theta0.len()
        )));
    }
    let st0 = kin
        .eval_all(model.theta0.as_slice())
        .map_err(DynamicsError::from)?;
    let pose0 = initial_pose(model);
    // The tensions the run starts with, and (in equilibrium) the drives'
    // holding voltages.
    let (t0, hold) = match &model.start {
        Start::Rest => {
            let t0 = if model.platform.is_none() {
                let ts = kin
                    .geometry
                    .static_tensions(
                        &model.p0,
                        model.dynamics.carrier.mass_kg,
                        model.dynamics.carrier.gravity_m_per_s2,
                    )
                    .map_err(|e| DynamicsError::Kinematics(e.into()))?;
                CableVector::from_column_slice(ts.t.as_slice())
            } else {
                least_norm_static(model, &body, &pose0)?
            };
            (t0, None)
        }
        Start::Equilibrium { limits, method } => {
            let t0 = equilibrium_tensions(model, &body, &pose0, limits, method)?;
            let acc = kin.accounting;
            let c = model.dynamics.coefficients();
            let hold: Vec<f64> = (0..n).map(|i| c[i].s_v * st0[i].b(acc) * t0[i]).collect();
            (t0, Some(hold))
        }
    };
    // Elastic cables start pre-stretched by the start tensions (those that
    // are positive): L0 = (rho + w + lw) / (1 + T+/EA).
    let mut unstretched: Vec<f64> = kin.lengths.iter().copied().collect();
    if let Plant::Elastic(c) = plant {
        for (i, l0) in unstretched.iter_mut().enumerate() {
            *l0 = kin.lengths[i] / (1.0 + t0[i].max(0.0) / c.ea_n);
        }
    }
    let sys = ClosedLoop {
        model,
        body,
        plant,
        n,
        unstretched,
        arcs: st0.iter().map(|s| s.arc).collect(),
        p_guess: model.p0,
        pdot_guess: Vector3::zeros(),
        t_guess: 0.0,
        st: st0,
        reference: ReferenceSolver::new(model)?,
        nz,
        ev: Eval::new(n, nz),
        sampled: model.sampling.map(|spec| Sampled {
            spec,
            k: 0,
            held: hold.clone().unwrap_or_else(|| vec![0.0; n]),
            pending: hold.clone().unwrap_or_else(|| vec![0.0; n]),
            saturated: vec![false; n],
            z: vec![0.0; nz],
            last_measured: None,
            measured: vec![0.0; n],
            rates: vec![0.0; n],
            out: ControlOutput::new(n, nz),
        }),
        rho: CableVector::zeros(n),
        a: CableJacobian::<K>::zeros(n),
        adot: CableVector::zeros(n),
        stretch: vec![0.0; n],
        switches: Vec::new(),
        layer_changes: Vec::new(),
        crossings: vec![(usize::MAX, 0, 0.0); n],
        reducer: Reducer::for_model(model),
        elastic: matches!(plant, Plant::Elastic(_)),
    };
    Ok((sys, hold))
}

/// Simulate `model` and record its trace.
pub fn run(model: &Model) -> RunOutput {
    let mut rec = TraceRecorder::for_model(model);
    let mut out = run_observed(model, None, &mut rec);
    out.trace = rec.trace;
    out
}

/// Samples a trace of `model` will hold (capped), for reserving memory.
fn trace_capacity(model: &Model) -> Option<usize> {
    let n = (model.t_end_s / model.dt_out_s).ceil();
    n.is_finite().then(|| (n as usize + 2).min(1 << 24))
}

/// Simulate `model`, reporting to `observer` (for example a
/// [`TraceRecorder`], a [`PowerRecorder`], a [`Progress`] or `()`; the
/// returned [`RunOutput::trace`] is empty). With `reference`, the
/// reference at the output samples is taken from a shared
/// [`ReferenceSamples`] table made for a model like this one (see
/// [`ReferenceSamples::fits`]); a table that does not fit stops the run
/// with [`SimError::Invalid`] before it starts.
pub fn run_observed(
    model: &Model,
    reference: Option<&ReferenceSamples>,
    observer: &mut dyn Observer,
) -> RunOutput {
    // The one place that branches on the motion pattern.
    match &model.platform {
        None => run_in(
            model,
            PointMass {
                mass_kg: model.dynamics.carrier.mass_kg,
                gravity_m_per_s2: model.dynamics.carrier.gravity_m_per_s2,
            },
            reference,
            observer,
        ),
        Some(pb) => run_in(model, pb.body.clone(), reference, observer),
    }
}

/// [`run_observed`] in the task space `S` of dimension `K`.
fn run_in<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: S,
    reference: Option<&ReferenceSamples>,
    observer: &mut dyn Observer,
) -> RunOutput {
    let n = model.n_cables();
    let plant = model.plant();
    let elastic = matches!(plant, Plant::Elastic(_));
    let want_samples = observer.wants_samples();
    let started = match reference {
        Some(table) if !table.fits(model) => Err(SimError::Invalid(
            "the shared reference table was made for another robot, path or output grid".into(),
        )),
        _ => new_system(model, body),
    };
    let table: &[RefPoint] = reference.map_or(&[], |s| &s.points);
    let mut cursor = 0;
    let mut stats = Stats::default();
    let (result, regions0, (switches, layer_changes), t_reached, reducer) = match started {
        Err(e) => (
            Err(e),
            Vec::new(),
            (Vec::new(), Vec::new()),
            0.0,
            Reducer::for_model(model),
        ),
        Ok((mut sys, hold)) => {
            let regions0: Vec<(Region, f64)> = (0..n)
                .map(|i| {
                    let st = sys.kin().winches[i].eval_on_arc(model.theta0[i], sys.arcs[i]);
                    (st.region, st.r)
                })
                .collect();
            let mut y0 = initial_state::<S, K>(model, plant, sys.nz);
            if let Some(hold) = &hold {
                // A bumpless start: the controller's states give the
                // holding voltages as its first output.
                match &mut sys.sampled {
                    Some(sd) => model.controller.bumpless_states(hold, &mut sd.z),
                    None => {
                        let zoff = sys.zoff();
                        model
                            .controller
                            .bumpless_states(hold, &mut y0[zoff..zoff + sys.nz]);
                    }
                }
            }
            let mut t_last = 0.0;
            let mut bad_output: Option<(f64, String)> = None;
            let mut failure: Option<String> = None;
            let first = if sys.sampled.is_some() {
                sys.control_sample(0.0, &y0)
            } else {
                Ok(())
            };
            let res = first.map_err(IntegrateError::System).and_then(|()| {
                integrate_with_stats(
                    &mut sys,
                    &model.method,
                    0.0,
                    &y0,
                    model.t_end_s,
                    model.dt_out_s,
                    &mut stats,
                    |sys, t, y| {
                        // Output times only increase; the table holds them in order.
                        while cursor < table.len() && table[cursor].t < t {
                            cursor += 1;
                        }
                        sys.evaluate(t, y, table.get(cursor), true)?;
                        if !elastic {
                            sys.ev.residual = bookkeeping_residual(sys);
                        }
                        let drives = &sys.model.dynamics.drives;
                        sys.reducer.fold(t, &sys.ev, elastic, drives, true);
                        sys.reducer
                            .push_gaps(t, &sys.reference.gap, &sys.ev.theta_ref);
                        if want_samples {
                            let s = sample_of(sys, t)?;
                            if let Some(column) = non_finite_column(&s) {
                                // Stop before recording it: no output holds
                                // a non-finite value.
                                bad_output = Some((t, column));
                                return Ok(EventAction::Stop);
                            }
                            let power = (!elastic)
                                .then(|| power_balance(sys.model, &sys.body, &s, &sys.ev));
                            observer.sample_owned(s, power.as_ref());
                        }
                        t_last = t;
                        observer.progress(t);
                        if !observer.keep_going() {
                            failure = observer.failure();
                            return Ok(EventAction::Stop);
                        }
                        Ok(EventAction::Continue)
                    },
                )
            });
            let switches = std::mem::take(&mut sys.switches);
            let layer_changes = std::mem::take(&mut sys.layer_changes);
            let res = res.map_err(|e| integrate_error(model, plant, e));
            let res = match (res, bad_output, failure) {
                (Ok(_), Some((t, column)), _) => Err(SimError::Numerical(format!(
                    "{column} is not finite at t = {t:.6} s: a numerical blow-up, not a physical event (the trace stops before it); {}",
                    stiffness_hint(model)
                ))),
                (Ok(_), None, Some(msg)) => Err(SimError::Invalid(msg)),
                (res, _, _) => res,
            };
            let reducer = std::mem::replace(&mut sys.reducer, Reducer::new(0, 0.0, 0.0));
            (
                res.map(|(_, t)| t),
                regions0,
                (switches, layer_changes),
                t_last,
                reducer,
            )
        }
    };
    let reducer = reducer.finish();
    let (error, t_reached) = match result {
        Ok(t) => (None, t),
        Err(e) => (Some(e), t_reached),
    };
    let singularity = match &error {
        Some(SimError::Dynamics(DynamicsError::SingularTorqueMap { t, cond })) => {
            Some(Singularity {
                t_s: *t,
                cond: *cond,
            })
        }
        _ => None,
    };
    let regions: Vec<RegionTimeline> = regions0
        .iter()
        .enumerate()
        .map(|(i, &(region, r))| RegionTimeline {
            winch: i + 1,
            initial_region: region,
            initial_r_m: r,
            switches: switches
                .iter()
                .filter(|(w, _)| *w == i)
                .map(|(_, s)| *s)
                .collect(),
            layer_changes: layer_changes
                .iter()
                .filter(|(w, _)| *w == i)
                .map(|(_, c)| *c)
                .collect(),
        })
        .collect();
    let max_u_all = reducer.max_u.iter().copied().fold(0.0, f64::max);
    let t_span = reducer.last_t - reducer.t_first;
    let rms_current_a: Vec<f64> = if t_span > 0.0 {
        reducer.i2_int.iter().map(|q| (q / t_span).sqrt()).collect()
    } else {
        reducer.last_i2.iter().map(|q| q.sqrt()).collect()
    };
    let drives = &model.dynamics.drives;
    let mut summary = Summary {
        verdict: Verdict::Ok,
        verdict_reasons: Vec::new(),
        findings: Vec::new(),
        severities: model.severities,
        formulation: model.dynamics.formulation.as_str(),
        cable: model.cable.as_str(),
        plant: plant.as_str(),
        n_cables: n,
        completed: error.is_none(),
        error: error.as_ref().map(|e| e.to_string()),
        t_reached_s: t_reached,
        motion_end_s: model.trajectory.duration(),
        stopped_mid_path: t_reached < model.trajectory.duration(),
        pattern: if model.platform.is_some() {
            "3R3T"
        } else {
            "3T"
        },
        max_position_error_m: reducer.max_pos_err,
        max_orientation_error_rad: model.platform.as_ref().map(|_| reducer.max_orient_err),
        tracking_limit_rad: model.platform.as_ref().map(|pb| pb.tracking_limit_rad),
        max_position_error_xyz_m: reducer.max_pos_err_xyz,
        max_theta_error_rad: reducer.max_theta_err,
        tracking_limit_m: model.tracking_limit_m,
        tracking_lost: reducer.tracking_lost_at.is_some(),
        tracking_lost_at_s: reducer.tracking_lost_at,
        max_abs_voltage_v: reducer.max_u,
        rated_voltage_v: model.rated_voltage_v,
        voltage_margin_v: model.rated_voltage_v - max_u_all,
        time_saturated_s: reducer.time_saturated,
        saturation_intervals: reducer.saturation,
        max_abs_current_a: reducer.max_i,
        rated_current_a: model
            .dynamics
            .drives
            .iter()
            .map(|d| d.motor.rated_current_a)
            .collect(),
        current_intervals: reducer.over_current.finish(),
        rms_current_a,
        rated_continuous_current_a: drives
            .iter()
            .map(|d| d.motor.continuous_current_a())
            .collect(),
        max_motor_speed_rad_per_s: reducer.max_speed,
        rated_speed_rad_per_s: drives
            .iter()
            .map(|d| d.motor.rated_speed_rad_per_s)
            .collect(),
        speed_intervals: reducer.over_speed.finish(),
        min_tension_n: reducer.min_t,
        tension_intervals: reducer.intervals,
        time_negative_or_slack_s: reducer.bad_time,
        max_tension_n: reducer.max_t,
        tension_limits_n: reducer.limits.iter().map(|&(lo, hi)| [lo, hi]).collect(),
        tension_below_min_intervals: reducer.below_min.finish(),
        tension_above_max_intervals: reducer.above_max.finish(),
        tracking_intervals: reducer.lost.finish(),
        reference_gaps: reducer.gaps,
        region_switches: switches.len(),
        layer_changes: layer_changes.len(),
        regions,
        singularity,
        max_torque_map_cond: reducer.max_cond,
        max_constraint_residual_m: reducer.max_residual,
        stats,
    };
    summary.judge();
    RunOutput {
        trace: Trace::default(),
        summary,
        error,
    }
}

fn power_balance<S: TaskSpace<K>, const K: usize>(
    model: &Model,
    body: &S,
    s: &Sample,
    ev: &Eval<K>,
) -> PowerBalance {
    let d = &model.dynamics;
    let mut electrical = 0.0;
    let mut losses = 0.0;
    let mut kinetic = 0.0;
    for i in 0..s.u.len() {
        let pb = d.drives[i].power(s.u[i], s.omega[i], ev.thetaddot[i], ev.m_m[i]);
        electrical += pb.electrical;
        losses += pb.resistive + pb.friction + pb.gear_loss + pb.conversion;
        kinetic += pb.kinetic_rate;
    }
    let (body_kinetic, potential) = body.energy_rates(&ev.pose, &ev.xdot, &ev.xddot);
    kinetic += body_kinetic;
    PowerBalance {
        t: s.t,
        electrical,
        losses,
        kinetic_rate: kinetic,
        potential_rate: potential,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::actuator::Drive;
    use crate::control::Pid;
    use crate::dynamics::{Carrier, LiteralMap, PdSource};
    use crate::geometry::Geometry;
    use crate::integrate::DpOptions;
    use crate::kinematics::Kinematics;
    use crate::trajectory::StraightLine;
    use crate::winch::{Accounting, TwoCylinderWinch, Winch};

    /// The case study, built by hand (independent of the scenario parser).
    pub(crate) fn paper_model(
        formulation: Formulation,
        cable: CableModel,
        method: Method,
    ) -> Model {
        let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
        let p0 = Vector3::new(0.1, 0.1, -0.3);
        let (kin, theta0) = Kinematics::calibrate(
            Geometry::default(),
            vec![w.clone(), w.clone(), w],
            formulation.accounting(),
            &p0,
            &[0.256180, 0.241903, 0.241903],
        )
        .unwrap();
        let dynamics = Dynamics::new(
            kin,
            Carrier::default(),
            vec![Drive::default(); 3],
            formulation,
            LiteralMap::default(),
        );
        Model {
            controller_dynamics: dynamics.clone(),
            dynamics,
            sensors: crate::noise::Sensors::default(),
            cable,
            rigid_state: RigidState::Auto,
            trajectory: Arc::new(StraightLine::paper()),
            controller: Arc::new(Pid::default()),
            sampling: None,
            p0,
            theta0,
            t_end_s: 6.3,
            dt_out_s: 1e-3,
            method,
            rated_voltage_v: 12.0,
            tracking_limit_m: DEFAULT_TRACKING_LIMIT_M,
            platform: None,
            controller_platform: None,
            start: Start::Rest,
            tension_limits_n: Vec::new(),
            severities: Severities::default(),
        }
    }

    pub(crate) fn dp(rtol: f64) -> Method {
        Method::DormandPrince(DpOptions {
            rtol,
            atol: rtol * 1e-2,
            ..DpOptions::default()
        })
    }

    /// A run that records no trace.
    pub(crate) fn run_untraced(model: &Model) -> RunOutput {
        run_observed(model, None, &mut ())
    }

    /// A run on a shared reference table, with or without its trace.
    fn run_with_reference(model: &Model, record: bool, table: &ReferenceSamples) -> RunOutput {
        if record {
            let mut rec = TraceRecorder::default();
            let mut out = run_observed(model, Some(table), &mut rec);
            assert!(
                out.trace.samples.is_empty(),
                "run_observed returns no trace"
            );
            out.trace = rec.trace;
            out
        } else {
            run_observed(model, Some(table), &mut ())
        }
    }

    /// A run with its trace and the power balance at every sample.
    fn run_with_power(model: &Model) -> (RunOutput, Vec<PowerBalance>) {
        let mut obs = (TraceRecorder::default(), PowerRecorder::default());
        let mut out = run_observed(model, None, &mut obs);
        out.trace = obs.0.trace;
        (out, obs.1.balance)
    }

    fn with_winches(mut m: Model, w: Arc<dyn Winch>) -> Model {
        let (kin, theta0) = Kinematics::calibrate(
            m.dynamics.kin.geometry.clone(),
            vec![w.clone(), w.clone(), w],
            m.dynamics.formulation.accounting(),
            &m.p0,
            &[0.256180, 0.241903, 0.241903],
        )
        .unwrap();
        m.dynamics = Dynamics::new(
            kin,
            m.dynamics.carrier,
            m.dynamics.drives,
            m.dynamics.formulation,
            m.dynamics.literal,
        );
        m.theta0 = theta0;
        m
    }

    #[test]
    fn case_study_facts() {
        let m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
        let out = run(&m);
        assert!(out.error.is_none(), "{:?}", out.error);
        let s = &out.summary;
        // On the two-cylinder winch every arc change is a region switch, and
        // every reference length has its angle.
        assert_eq!(s.layer_changes, 0);
        assert!(s.reference_gaps.is_empty(), "{:?}", s.reference_gaps);
        assert!(s.regions.iter().all(|tl| tl.layer_changes.is_empty()));
        assert_eq!(out.trace.samples.len(), 6301, "1 ms trace over 6.3 s");
        assert!(
            s.max_abs_voltage_v.iter().all(|u| *u < 12.0),
            "{:?}",
            s.max_abs_voltage_v
        );
        // Winch 1 starts in con on the 0.018 m layer and leaves it ~0.8 s in.
        let w1 = &s.regions[0];
        assert_eq!(w1.initial_region, Region::Con);
        assert!((w1.initial_r_m - 0.018).abs() < 1e-12);
        let first = w1.switches[0];
        assert_eq!(first.region, Region::Smvar);
        assert!(
            (first.t_s - 0.8).abs() < 0.05,
            "leaves con at {}",
            first.t_s
        );
        // Cable 3 would have to push over the first part of the path.
        let iv = s
            .tension_intervals
            .iter()
            .find(|iv| iv.cable == 3)
            .expect("T3 < 0 interval");
        assert!(
            iv.t_start_s < 0.05 && iv.t_end_s > 0.5 && iv.min_tension_n < -0.5,
            "{iv:?}"
        );
        // The region switches in the trace happen where the summary says.
        let k = out
            .trace
            .samples
            .iter()
            .position(|x| x.region[0] == Region::Smvar)
            .unwrap();
        assert!((out.trace.samples[k].t - first.t_s).abs() <= 1e-3 + 1e-12);
    }

    #[test]
    fn default_tolerance_matches_a_tight_run() {
        // The scenario default (rtol 1e-5, atol 1e-7) against rtol 1e-11.
        let default = run(&crate::scenario::Scenario::paper().build().unwrap());
        let tight = run(&paper_model(
            Formulation::Exact,
            CableModel::Rigid,
            dp(1e-11),
        ));
        assert_eq!(default.trace.samples.len(), tight.trace.samples.len());
        let mut worst_p = 0.0f64;
        let mut worst_u = 0.0f64;
        for (a, b) in default.trace.samples.iter().zip(&tight.trace.samples) {
            assert_eq!(a.u.len(), 3);
            assert_eq!(b.u.len(), 3);
            worst_p = worst_p.max((Vector3::from(a.p) - Vector3::from(b.p)).amax());
            for (ua, ub) in a.u.iter().zip(&b.u) {
                worst_u = worst_u.max((ua - ub).abs());
            }
        }
        assert!(
            worst_p < 1e-8 && worst_u < 1e-4,
            "position {worst_p:e} m, voltage {worst_u:e} V"
        );
    }

    #[test]
    fn rigid_exact_keeps_the_cable_length_bookkeeping() {
        let m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
        let out = run(&m);
        assert!(out.error.is_none());
        assert!(
            out.summary.max_constraint_residual_m < 1e-9,
            "{}",
            out.summary.max_constraint_residual_m
        );
        // Independently of the loop's own check: rho(p) + s + lw = L at every sample.
        let kin = &m.dynamics.kin;
        for x in out.trace.samples.iter().step_by(97) {
            let rho = kin.geometry.rho(&Vector3::from(x.p));
            for i in 0..3 {
                let st = kin.eval(i, x.theta[i]).unwrap();
                let res = rho[i] + st.s + st.lw - kin.lengths[i];
                assert!(
                    res.abs() < 1e-9,
                    "t = {}: cable {} residual {res}",
                    x.t,
                    i + 1
                );
            }
        }
    }

    #[test]
    fn power_balance_closes_for_virtual_work_maps() {
        for f in [Formulation::Exact, Formulation::PaperVw] {
            let m = paper_model(f, CableModel::Rigid, dp(1e-8));
            let (out, power) = run_with_power(&m);
            assert!(out.error.is_none());
            assert_eq!(power.len(), out.trace.samples.len());
            let peak = power.iter().map(|p| p.electrical.abs()).fold(0.0, f64::max);
            assert!(peak > 0.1, "precondition: the motors draw power ({peak} W)");
            let worst = power.iter().map(|p| p.residual().abs()).fold(0.0, f64::max);
            assert!(
                worst < 1e-6 * peak,
                "{f:?}: residual {worst} W of peak {peak} W"
            );
        }
    }

    #[test]
    fn literal_map_balances_power_only_with_the_actual_velocity() {
        //! Eq. (41) with `P_d = diag(pdot)` of the actual motion satisfies the
        //! virtual-work identity (34) by construction, so power balances up to
        //! the singularity. With the reference velocity in `P_d` it does not:
        //! the motors then do work that the carrier never receives.
        let balance = |src: PdSource| {
            let mut m = paper_model(Formulation::Paper, CableModel::Rigid, dp(1e-8));
            m.dynamics.literal.pd_source = src;
            m.t_end_s = 4.0;
            let (out, power) = run_with_power(&m);
            assert!(out.error.is_none(), "{src:?}: {:?}", out.error);
            let peak = power.iter().map(|p| p.electrical.abs()).fold(0.0, f64::max);
            let worst = power.iter().map(|p| p.residual().abs()).fold(0.0, f64::max);
            worst / peak
        };
        let actual = balance(PdSource::Actual);
        let reference = balance(PdSource::Reference);
        assert!(actual < 1e-6, "actual P_d: relative residual {actual}");
        assert!(
            reference > 1e-5 && reference > 1e3 * actual,
            "reference P_d: relative residual {reference} (actual {actual})"
        );
    }

    #[test]
    fn a_shared_reference_table_is_used_and_changes_nothing() {
        let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6));
        m.t_end_s = 2.0;
        let table = ReferenceSamples::new(&m).unwrap();
        assert_eq!(table.len(), 2001, "t = 0 and every 1 ms to 2 s");
        assert!(table.fits(&m));
        let a = run(&m);
        let b = run_with_reference(&m, true, &table);
        assert!(
            a.error.is_none() && b.error.is_none(),
            "{:?} {:?}",
            a.error,
            b.error
        );
        assert_eq!(a.trace.samples.len(), b.trace.samples.len());
        let max_diff = |f: &dyn Fn(&Sample) -> Vec<f64>| {
            a.trace
                .samples
                .iter()
                .zip(&b.trace.samples)
                .flat_map(|(x, y)| {
                    let (fx, fy) = (f(x), f(y));
                    assert_eq!((fx.len(), fy.len()), (3, 3));
                    (0..3).map(move |i| (fx[i] - fy[i]).abs())
                })
                .fold(0.0, f64::max)
        };
        // Same Newton solutions, reached from other warm starts: round-off.
        assert!(max_diff(&|s| s.theta_ref.to_vec()) < 1e-13, "theta_ref");
        assert!(max_diff(&|s| s.omega_ref.to_vec()) < 1e-11, "omega_ref");
        assert!(max_diff(&|s| s.p.to_vec()) < 1e-12, "p");
        assert!(max_diff(&|s| s.u.to_vec()) < 1e-9, "u");
        assert!(max_diff(&|s| s.tension.to_vec()) < 1e-9, "tension");

        // The samples really come from the table: a tampered entry shows.
        let mut tampered = table.clone();
        tampered.points[1000].st[0].theta += 1e-3;
        let c = run_with_reference(&m, true, &tampered);
        let s = &c.trace.samples[1000];
        assert!((s.t - 1.0).abs() < 1e-12);
        let honest = b.trace.samples[1000].theta_ref[0];
        assert!((s.theta_ref[0] - honest - 1e-3).abs() < 1e-12, "{s:?}");

        // Other gains share the robot, path and grid, so the table fits.
        let mut other = m.clone();
        other.controller = Arc::new(Pid::uniform(40.0, 10.5, 0.9, 12.0));
        assert!(table.fits(&other));
        let d = run_with_reference(&other, false, &table);
        assert!(d.error.is_none(), "{:?}", d.error);
        assert!(d.summary.max_position_error_m > a.summary.max_position_error_m);
    }

    #[test]
    fn a_reference_table_of_another_robot_or_grid_is_refused() {
        let m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6));
        let table = ReferenceSamples::new(&m).unwrap();
        let w: Arc<dyn Winch> =
            Arc::new(TwoCylinderWinch::new(0.015, 0.0008, [0.0, 0.12], 12).unwrap());
        let mut coarse = m.clone();
        coarse.dt_out_s = 2e-3;
        let paper_acc = paper_model(Formulation::PaperVw, CableModel::Rigid, dp(1e-6));
        for other in [with_winches(m.clone(), w), coarse, paper_acc] {
            assert!(!table.fits(&other));
            let out = run_with_reference(&other, false, &table);
            match out.error {
                Some(SimError::Invalid(msg)) => {
                    assert!(msg.contains("another robot, path or output grid"), "{msg}")
                }
                e => panic!("expected a refusal, got {e:?}"),
            }
            assert!(!out.summary.completed);
        }
    }

    #[test]
    fn a_reference_table_stops_where_the_path_leaves_the_box() {
        let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6));
        // Run the line on past its end, out of the box (y > s = 0.44 m).
        m.trajectory = Arc::new(
            StraightLine::new(
                Vector3::new(0.1, 0.1, -0.3),
                Vector3::new(0.1, 1.0, -0.3),
                0.2,
                0.5,
            )
            .unwrap(),
        );
        m.t_end_s = 4.0;
        let table = ReferenceSamples::new(&m).unwrap();
        assert!(table.len() > 100 && table.len() < 4001, "{}", table.len());
        let last = table.points.last().unwrap();
        assert!(last.p.y <= 0.44 && last.p.y > 0.43, "{:?}", last.p);
        // The run reports the box error itself, as without a table.
        let a = run_untraced(&m);
        let b = run_with_reference(&m, false, &table);
        assert_eq!(
            a.error.as_ref().map(|e| e.to_string()),
            b.error.as_ref().map(|e| e.to_string())
        );
        assert!(b.error.is_some());
    }

    #[test]
    fn rk4_is_fourth_order_against_tight_dopri() {
        let mut reference = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-12));
        reference.t_end_s = 1.5;
        reference.dt_out_s = 0.5;
        let end = |m: &Model| {
            let out = run(m);
            assert!(out.error.is_none(), "{:?}", out.error);
            let x = out.trace.samples.last().unwrap();
            assert!((x.t - 1.5).abs() < 1e-12);
            [&x.theta[..], &x.omega[..]].concat()
        };
        let y_ref = end(&reference);
        let err = |h: f64| {
            let mut m = reference.clone();
            m.method = Method::Rk4 { h };
            let y = end(&m);
            y.iter()
                .zip(&y_ref)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
        let (r1, r2) = (e1 / e2, e2 / e3);
        assert!(
            (12.0..20.0).contains(&r1) && (12.0..20.0).contains(&r2),
            "errors {e1:e} {e2:e} {e3:e}: ratios {r1} {r2}"
        );
    }

    #[test]
    fn a_standard_drum_reports_its_layer_changes() {
        let dc = 0.0008;
        let w: Arc<dyn Winch> =
            Arc::new(crate::winch::MultiLayerDrum::new(0.0164, dc, [0.0, 0.12], 12).unwrap());
        let m = with_winches(
            paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-6)),
            w,
        );
        let out = run(&m);
        assert!(out.error.is_none(), "{:?}", out.error);
        let s = &out.summary;
        assert_eq!(s.region_switches, 0, "one region: con");
        let n: usize = s.regions.iter().map(|tl| tl.layer_changes.len()).sum();
        assert_eq!(s.layer_changes, n);
        assert!(n >= 3, "{n} layer changes");
        for tl in &s.regions {
            for c in &tl.layer_changes {
                // R jumps by one cable diameter, and the trace shows it.
                assert!(((c.r_m - c.r_before_m).abs() - dc).abs() < 1e-12, "{c:?}");
                let k = out.trace.samples.iter().position(|x| x.t > c.t_s).unwrap();
                let r = |x: &Sample| x.r[tl.winch - 1];
                let before = r(&out.trace.samples[k - 1]);
                assert!(
                    (before - c.r_before_m).abs() < 1e-12
                        && (r(&out.trace.samples[k]) - c.r_m).abs() < 1e-12
                );
            }
        }
        let text = s.to_string();
        assert!(
            text.contains("layer changes, R jumping by up to 0.0008 m"),
            "{text}"
        );
        // Exact accounting: w + lw steps down by the change of lw only, so
        // every length has an angle.
        assert!(s.reference_gaps.is_empty(), "{:?}", s.reference_gaps);
    }

    #[test]
    fn paper_accounting_on_a_standard_drum_holds_the_reference_in_the_jumps() {
        let dc = 0.0008;
        let w: Arc<dyn Winch> =
            Arc::new(crate::winch::MultiLayerDrum::new(0.0164, dc, [0.0, 0.12], 12).unwrap());
        let m = with_winches(
            paper_model(Formulation::PaperVw, CableModel::Rigid, dp(1e-5)),
            w.clone(),
        );
        let out = run(&m);
        assert!(out.error.is_none(), "{:?}", out.error);
        let s = &out.summary;
        assert!(s.reference_gaps.len() >= 3, "{:?}", s.reference_gaps);
        let junctions: Vec<f64> = (1..w.n_arcs()).map(|j| w.arc_start(j)).collect();
        for g in &s.reference_gaps {
            assert!(
                junctions.iter().any(|j| (j - g.theta_rad).abs() < 1e-12),
                "{g:?}"
            );
            let k = g.winch - 1;
            let inside: Vec<&Sample> = out
                .trace
                .samples
                .iter()
                .filter(|x| x.t >= g.t_start_s && x.t <= g.t_end_s)
                .collect();
            assert!(!inside.is_empty());
            for x in inside {
                assert_eq!(x.theta_ref[k], g.theta_rad, "held at t = {}", x.t);
                assert_eq!(x.omega_ref[k], 0.0, "zero rate at t = {}", x.t);
            }
            // The sample after is outside the jump.
            let after = out.trace.samples.iter().find(|x| x.t > g.t_end_s).unwrap();
            assert!(after.theta_ref[k] != g.theta_rad);
        }
        // A held reference is continuous in time, so the integrator takes an
        // ordinary number of steps (a reference switching between the two
        // sides of the jump took 600 times as many).
        assert!(s.stats.rhs_evals < 30_000, "{}", s.stats.rhs_evals);
        let text = s.to_string();
        assert!(
            text.contains("lies in the jump of w + lw at the layer change"),
            "{text}"
        );
    }

    #[test]
    fn chattering_across_a_jump_stops_the_run_with_the_junction() {
        // Elastic cables turn the jump of w = theta R (standard drum, paper
        // accounting) into a force jump; the winch slides along the junction.
        let w: Arc<dyn Winch> =
            Arc::new(crate::winch::MultiLayerDrum::new(0.0164, 0.0008, [0.0, 0.12], 12).unwrap());
        let cable = CableModel::Elastic(ElasticCable {
            ea_n: 2000.0,
            damping_time_s: 1e-3,
        });
        let m = with_winches(
            paper_model(Formulation::PaperVw, cable, dp(1e-5)),
            w.clone(),
        );
        let out = run_untraced(&m);
        match &out.error {
            Some(SimError::Dynamics(DynamicsError::Chattering {
                winch,
                theta,
                crossings,
                t_start,
                t,
            })) => {
                let junctions: Vec<f64> = (1..w.n_arcs()).map(|j| w.arc_start(j)).collect();
                assert!(junctions.contains(theta), "{theta}");
                assert!((1..=3).contains(winch));
                assert_eq!(*crossings, CHATTER_CROSSINGS);
                assert!(t - t_start <= CHATTER_WINDOW_S, "{t_start} {t}");
            }
            e => panic!("expected chattering, got {e:?}"),
        }
        assert!(!out.summary.completed);
        let msg = out.summary.error.as_deref().unwrap();
        assert!(msg.contains("chatters across the drum junction"), "{msg}");
        // The same drum with exact accounting runs through.
        let m = with_winches(paper_model(Formulation::Exact, cable, dp(1e-5)), w);
        let out = run_untraced(&m);
        assert!(out.error.is_none(), "{:?}", out.error);
    }

    #[test]
    fn single_layer_drum_makes_the_formulations_agree() {
        let w: Arc<dyn Winch> =
            Arc::new(crate::winch::SingleLayerDrum::new(0.018, [0.0, 0.12], 40).unwrap());
        let traces: Vec<Trace> = Formulation::ALL
            .iter()
            .map(|&f| {
                let mut m = with_winches(paper_model(f, CableModel::Rigid, dp(1e-10)), w.clone());
                m.t_end_s = 3.0;
                let out = run(&m);
                assert!(out.error.is_none(), "{f:?}: {:?}", out.error);
                out.trace
            })
            .collect();
        for other in &traces[1..] {
            assert_eq!(other.samples.len(), traces[0].samples.len());
            for (a, b) in traces[0].samples.iter().zip(&other.samples) {
                for i in 0..3 {
                    assert!((a.theta[i] - b.theta[i]).abs() < 1e-9, "t = {}", a.t);
                    assert!((a.m[i] - b.m[i]).abs() < 1e-9);
                    assert!((a.p[i] - b.p[i]).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn elastic_converges_to_rigid_as_ea_grows() {
        // Start at 25 % of the case-study path, where all static tensions are
        // positive, so that neither model has a slack or pushing cable.
        let line = StraightLine::paper();
        let start = line.point_at_fraction(0.25);
        let mut rigid = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-9));
        rigid.trajectory = Arc::new(StraightLine::new(start, line.end(), 0.083, 1.0).unwrap());
        rigid.p0 = start;
        let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
        rigid = with_winches(rigid, w);
        rigid.t_end_s = 3.0;
        let r = run(&rigid);
        assert!(r.error.is_none(), "{:?}", r.error);
        assert!(
            r.summary.tension_intervals.is_empty(),
            "precondition: tensions positive throughout"
        );
        let mut errs = Vec::new();
        for ea in [2e3, 2e4, 2e5] {
            let mut m = rigid.clone();
            m.cable = CableModel::Elastic(ElasticCable {
                ea_n: ea,
                damping_time_s: 1e-3,
            });
            let e = run(&m);
            assert!(e.error.is_none(), "EA {ea}: {:?}", e.error);
            assert!(e.summary.tension_intervals.is_empty(), "EA {ea}: no slack");
            let err = r
                .trace
                .samples
                .iter()
                .zip(&e.trace.samples)
                .map(|(a, b)| (Vector3::from(a.p) - Vector3::from(b.p)).norm())
                .fold(0.0, f64::max);
            errs.push(err);
        }
        // Stretch ~ T L / EA: the difference falls about tenfold per decade.
        assert!(
            errs[1] < 0.2 * errs[0] && errs[2] < 0.2 * errs[1],
            "position differences {errs:?}"
        );
    }

    #[test]
    fn paper_formulation_stops_at_the_singularity_with_a_partial_trace() {
        let m = paper_model(Formulation::Paper, CableModel::Rigid, dp(1e-8));
        let out = run(&m);
        let Some(SimError::Dynamics(DynamicsError::SingularTorqueMap { t, cond })) = out.error
        else {
            panic!("expected the singularity, got {:?}", out.error)
        };
        assert!(
            (t - 4.29).abs() < 0.05 && cond > 100.0,
            "t = {t}, cond = {cond}"
        );
        assert!(
            out.summary.stats.rhs_evals > 1000,
            "work counted up to the stop"
        );
        let s = out.summary.singularity.expect("reported in the summary");
        assert_eq!(s.t_s, t);
        let last = out.trace.samples.last().unwrap();
        assert!(
            last.t > 4.2 && last.t <= t,
            "trace up to the singularity, last {}",
            last.t
        );
        assert!(out
            .trace
            .samples
            .iter()
            .all(|x| x.m.iter().all(|v| v.is_finite())));
    }

    #[test]
    fn driving_out_of_the_box_is_a_clear_error() {
        let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
        // A reference that leaves the box through its top face (z > 0); all
        // cables wind, so the drums hold enough cable.
        m.trajectory = Arc::new(
            StraightLine::new(
                Vector3::new(0.1, 0.1, -0.3),
                Vector3::new(0.2, 0.15, 0.05),
                0.1,
                0.5,
            )
            .unwrap(),
        );
        let out = run(&m);
        let msg = out.error.expect("must fail").to_string();
        assert!(msg.contains("outside the workspace box"), "{msg}");
        assert!(!out.summary.completed);
    }

    #[test]
    fn paying_out_past_the_wound_length_is_a_clear_error() {
        let mut m = paper_model(Formulation::Exact, CableModel::Rigid, dp(1e-8));
        // Little cable on drum 1; a move away from its hanging point needs more.
        let w: Arc<dyn Winch> = Arc::new(TwoCylinderWinch::paper_default());
        let (kin, theta0) = Kinematics::calibrate(
            m.dynamics.kin.geometry.clone(),
            vec![w.clone(), w.clone(), w],
            Accounting::Exact,
            &m.p0,
            &[0.02, 0.241903, 0.241903],
        )
        .unwrap();
        m.dynamics = Dynamics::new(
            kin,
            m.dynamics.carrier,
            m.dynamics.drives,
            m.dynamics.formulation,
            m.dynamics.literal,
        );
        m.theta0 = theta0;
        let out = run(&m);
        let msg = out.error.expect("must fail").to_string();
        assert!(msg.contains("winch 1") && msg.contains("unwound"), "{msg}");
    }
}
