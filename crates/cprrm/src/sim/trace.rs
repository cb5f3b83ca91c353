//! The trace of a run: [`Sample`]s, their columns (`trace.csv`'s order) and
//! the recorders that build them while the run goes.

use super::*;
use crate::winch::Region;
use smallvec::SmallVec;

/// Cables held inline in a [`Sample`] without a heap allocation.
pub const INLINE_CABLES: usize = 8;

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
pub(super) const ORIENTATION_COLUMNS: usize = 12;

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
pub(super) type CableField = (&'static str, &'static str, fn(&Sample) -> &CableValues);

/// The per-cable columns, in `trace.csv` order.
pub(super) const CABLE_FIELDS: [CableField; 14] = [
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
    pub(super) capacity: usize,
    /// Samples every column has room for.
    pub(super) room: usize,
    /// Samples that could not be allocated (`Some(len)` once it failed).
    pub(super) failed_at: Option<usize>,
    /// Cables of the recorded robot (set by the first sample).
    pub(super) n: usize,
    /// Whether the robot is a 6-DOF platform (set by the first sample).
    pub(super) platform: bool,
    /// The numeric columns, in order.
    pub(super) numbers: Vec<Vec<f64>>,
    /// The region columns, one per cable.
    pub(super) regions: Vec<Vec<&'static str>>,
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
    pub(super) fn grow(&mut self, more: usize) -> bool {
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
