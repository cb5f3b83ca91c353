//! Checking a reference before running it (`docs/model.md`, section 6;
//! the specification's section 12).
//!
//! Along the reference, at every `dt`, the inverse dynamics gives what the
//! robot needs to follow it exactly: the tensions (the wrench
//! `m (pddot_ref + g e_z)` shared out by the tension distribution), and per
//! drive the voltage `u = G_v thetaddot_ref + L_v thetadot_ref + S_v B T`
//! (eq. 42 with the virtual-work map), the current `i = (u - C_E N
//! thetadot) / R_r` and the motor speed `N thetadot`. Each is compared with
//! its limit: the cable's tension limits, and the motor's rated voltage,
//! current and speed. The report lists the stretches where a limit is
//! broken, per quantity and cable, with the worst value.

use crate::interference::{self, Pair};
use crate::sim::{Model, ReferenceSolver};
use crate::task::{PointMass, ReferenceDistribution, RigidBody, TaskSpace};
use crate::tension::{Method, TensionLimits};
use nalgebra::Vector3;
use serde::Serialize;

/// Errors of the check.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    /// The sample interval is not finite and positive.
    #[error("the check's sample interval must be > 0 s, got {0}")]
    Interval(f64),
    /// The tension limits do not have one entry per cable.
    #[error("the check needs tension limits for {n} cables, got {got}")]
    Limits {
        /// Cables.
        n: usize,
        /// Limits given.
        got: usize,
    },
}

/// What the check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// Cable tension \[N\] against the cable's limits.
    Tension,
    /// Motor voltage \[V\] against the rated voltage.
    Voltage,
    /// Motor current \[A\] against the current rating.
    Current,
    /// Motor shaft speed [rad/s] against the speed rating.
    Speed,
}

impl Quantity {
    /// Name and unit (`tension`, `N`).
    pub fn name_unit(self) -> (&'static str, &'static str) {
        match self {
            Quantity::Tension => ("tension", "N"),
            Quantity::Voltage => ("voltage", "V"),
            Quantity::Current => ("current", "A"),
            Quantity::Speed => ("motor speed", "rad/s"),
        }
    }
}

/// A stretch of the reference on which one limit is broken.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// What is out of its limit.
    pub quantity: Quantity,
    /// Cable (and drive) number, 1-based.
    pub cable: usize,
    /// First sample out of the limit \[s\].
    pub t_start_s: f64,
    /// Last sample out of the limit \[s\].
    pub t_end_s: f64,
    /// The worst value in the stretch (in the quantity's unit; signed for
    /// tensions, magnitude otherwise).
    pub worst: f64,
    /// The limit it breaks (the lower or upper tension limit, or the
    /// rating).
    pub limit: f64,
}

/// A stretch of the reference on which two things touch: cables, a cable
/// and the platform, or a cable and an obstacle (within the scenario's
/// `interference.clearance_m`), at the reference's poses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactStretch {
    /// What touches.
    pub pair: Pair,
    /// First sample in contact \[s\].
    pub t_start_s: f64,
    /// Last sample in contact \[s\].
    pub t_end_s: f64,
    /// Smallest distance in the stretch \[m\] (0 for a cable through the
    /// platform).
    pub min_distance_m: f64,
}

/// The result of [`check_reference`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckReport {
    /// Samples checked.
    pub samples: usize,
    /// Sample interval \[s\].
    pub dt_s: f64,
    /// Tension distribution used (`unique` for 3 cables).
    pub method: String,
    /// The stretches out of a limit, in time order.
    pub violations: Vec<Violation>,
    /// The stretches in which two things touch, in time order.
    pub contacts: Vec<ContactStretch>,
    /// Smallest and largest tension per cable \[N\].
    pub tension_range_n: Vec<[f64; 2]>,
    /// Largest `|u|` per drive \[V\].
    pub max_abs_voltage_v: Vec<f64>,
    /// Largest `|i|` per drive \[A\].
    pub max_abs_current_a: Vec<f64>,
    /// Largest motor speed per drive [rad/s].
    pub max_abs_speed_rad_per_s: Vec<f64>,
    /// Where the reference leaves the drums' reach or the box, if it does:
    /// the time \[s\] and why. The check stops there.
    pub stopped: Option<(f64, String)>,
    /// The inverse-dynamics cost of the reference, as CASPR scores a design
    /// along a trajectory: the sum over the samples checked of `sum_i
    /// T_i^2` \[N^2\]. Left out of the JSON (summary.json keeps its form).
    #[serde(skip_serializing)]
    pub sum_squared_tension_n2: f64,
}

impl CheckReport {
    /// Whether every limit holds along the whole reference.
    pub fn passes(&self) -> bool {
        self.violations.is_empty() && self.contacts.is_empty() && self.stopped.is_none()
    }
}

/// How the check's report is headed: what it is, so that it is not read as
/// the run's own finding (a run's controller does not track the reference
/// ideally, and its peaks differ).
pub const CHECK_NAME: &str = "check (ideal inverse dynamics of the reference)";

impl std::fmt::Display for CheckReport {
    /// One line per violating stretch.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.passes() {
            return write!(
                f,
                "{CHECK_NAME}: the reference stays within the tension limits and the motor ratings, free of interference ({} samples every {} s, tensions by {})",
                self.samples, self.dt_s, self.method
            );
        }
        write!(
            f,
            "{CHECK_NAME}: {} stretch{} out of a limit, {} in contact ({} samples every {} s, tensions by {})",
            self.violations.len(),
            if self.violations.len() == 1 { "" } else { "es" },
            self.contacts.len(),
            self.samples,
            self.dt_s,
            self.method
        )?;
        for v in &self.violations {
            let (name, unit) = v.quantity.name_unit();
            let what = match v.quantity {
                Quantity::Tension if v.worst < v.limit => "below",
                Quantity::Tension => "above",
                _ => "over",
            };
            write!(
                f,
                "\n  cable {}: {name} {what} {} {unit} from t = {:.3} s to {:.3} s (worst {:.4} {unit})",
                v.cable, v.limit, v.t_start_s, v.t_end_s, v.worst
            )?;
        }
        for c in &self.contacts {
            write!(
                f,
                "\n  {} touch from t = {:.3} s to {:.3} s (closest {:.4} m)",
                c.pair, c.t_start_s, c.t_end_s, c.min_distance_m
            )?;
        }
        if let Some((t, why)) = &self.stopped {
            write!(f, "\n  stopped at t = {t:.3} s: {why}")?;
        }
        Ok(())
    }
}

/// Check `model`'s reference from `t = 0` to the end of the run, every
/// `dt_s` \[s\], against `limits` (one pair per cable) and each drive's
/// ratings, with the tension distribution `method` (for 3 cables the unique
/// solve is used whatever `method` says).
pub fn check_reference(
    model: &Model,
    dt_s: f64,
    method: &Method,
    limits: &TensionLimits,
) -> Result<CheckReport, CheckError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(CheckError::Interval(dt_s));
    }
    let d = &model.dynamics;
    let kin = &d.kin;
    let n = kin.n();
    if limits.len() != n {
        return Err(CheckError::Limits {
            n,
            got: limits.len(),
        });
    }
    let method = if n == model.dof() {
        Method::Unique
    } else {
        method.clone()
    };
    let coeffs = d.coefficients();
    let acc = kin.accounting;
    let mut solver = match ReferenceSolver::with_accelerations(model) {
        Ok(s) => s,
        Err(e) => {
            return Ok(empty_report(n, dt_s, &method, Some((0.0, e.to_string()))));
        }
    };
    let mut report = empty_report(n, dt_s, &method, None);
    // Open stretches per (quantity, cable).
    let quantities = [
        Quantity::Tension,
        Quantity::Voltage,
        Quantity::Current,
        Quantity::Speed,
    ];
    let mut open: Vec<Option<Violation>> = vec![None; quantities.len() * n];
    // Open contact stretches, each with whether it touched at this sample.
    let mut open_contacts: Vec<(ContactStretch, bool)> = Vec::new();
    let mut checker = interference::Checker::new(&kin.geometry, &model.interference);
    let steps = (model.t_end_s / dt_s - 1e-9).ceil().max(0.0) as usize;
    // The inverse dynamics of the reference, with their buffers and the
    // tension solver's warm start kept from sample to sample.
    let mut point_mass_dist = ReferenceDistribution::<3>::new();
    let mut platform_dist = ReferenceDistribution::<6>::new();
    for k in 0..=steps {
        let t = (k as f64 * dt_s).min(model.t_end_s);
        if let Err(e) = solver.solve_at(model, t) {
            report.stopped = Some((t, e.to_string()));
            break;
        }
        let r = model.trajectory.eval(t);
        let solved = if n == 3 && model.platform.is_none() {
            // The unique solve in fixed-size types (what `distribute` with
            // `Method::Unique` computes, without its allocations).
            let c = &d.carrier;
            let w = c.mass_kg * (r.pddot + Vector3::new(0.0, 0.0, c.gravity_m_per_s2));
            let (_, a3) = kin.geometry.rho_jacobian3(&r.p);
            a3.transpose()
                .lu()
                .solve(&-w)
                .filter(|t| t.iter().all(|v| v.is_finite()))
                .map(|t| crate::geometry::CableVector::from_column_slice(t.as_slice()))
                .ok_or_else(|| "the cable Jacobian A is singular".to_string())
        } else {
            // The one inverse dynamics of the reference, for either pattern.
            let o = model.reference_orientation(t);
            let dist = match &model.platform {
                Some(pb) => platform_dist
                    .solve(&pb.body, &kin.geometry, &r, &o, limits, &method, None)
                    .map(|_| platform_dist.tensions()),
                None => {
                    let c = &d.carrier;
                    let body = PointMass {
                        mass_kg: c.mass_kg,
                        gravity_m_per_s2: c.gravity_m_per_s2,
                    };
                    point_mass_dist
                        .solve(&body, &kin.geometry, &r, &o, limits, &method, None)
                        .map(|_| point_mass_dist.tensions())
                }
            };
            dist.map(crate::geometry::CableVector::from_column_slice)
                .map_err(|e| e.to_string())
        };
        let tensions = match solved {
            Ok(t) => t,
            Err(e) => {
                report.stopped = Some((t, format!("tension distribution: {e}")));
                break;
            }
        };
        report.samples += 1;
        let o = model.reference_orientation(t);
        let pose = match &model.platform {
            Some(_) => RigidBody::reference_pose(&r.p, &o),
            None => PointMass::reference_pose(&r.p, &o),
        };
        let touching = checker.at_pose(&pose).contacts;
        for c in open_contacts.iter_mut() {
            c.1 = false;
        }
        for (pair, dist) in touching {
            match open_contacts.iter_mut().find(|c| c.0.pair == pair) {
                Some(c) => {
                    c.0.t_end_s = t;
                    c.0.min_distance_m = c.0.min_distance_m.min(dist);
                    c.1 = true;
                }
                None => open_contacts.push((
                    ContactStretch {
                        pair,
                        t_start_s: t,
                        t_end_s: t,
                        min_distance_m: dist,
                    },
                    true,
                )),
            }
        }
        // Stretches that ended at this sample are closed.
        let (still, ended): (Vec<_>, Vec<_>) = open_contacts.drain(..).partition(|c| c.1);
        report.contacts.extend(ended.into_iter().map(|c| c.0));
        open_contacts = still;
        report.sum_squared_tension_n2 += tensions.iter().map(|t| t * t).sum::<f64>();
        let st = solver.states();
        let (td, tdd) = (solver.rates(), solver.accelerations());
        for i in 0..n {
            let drive = &d.drives[i];
            let u = coeffs[i].g_v * tdd[i]
                + coeffs[i].l_v * td[i]
                + coeffs[i].s_v * st[i].b(acc) * tensions[i];
            let current = drive.current(u, td[i]);
            let speed = drive.gear.ratio * td[i];
            let range = &mut report.tension_range_n[i];
            range[0] = range[0].min(tensions[i]);
            range[1] = range[1].max(tensions[i]);
            report.max_abs_voltage_v[i] = report.max_abs_voltage_v[i].max(u.abs());
            report.max_abs_current_a[i] = report.max_abs_current_a[i].max(current.abs());
            report.max_abs_speed_rad_per_s[i] = report.max_abs_speed_rad_per_s[i].max(speed.abs());
            let m = &drive.motor;
            let (lo, hi) = (limits.lo()[i], limits.hi()[i]);
            let checks = [
                (
                    tensions[i] < lo || tensions[i] > hi,
                    tensions[i],
                    if tensions[i] < lo { lo } else { hi },
                ),
                (u.abs() > m.rated_voltage_v, u.abs(), m.rated_voltage_v),
                (
                    current.abs() > m.rated_current_a,
                    current.abs(),
                    m.rated_current_a,
                ),
                (
                    speed.abs() > m.rated_speed_rad_per_s,
                    speed.abs(),
                    m.rated_speed_rad_per_s,
                ),
            ];
            for (q, (bad, value, limit)) in checks.into_iter().enumerate() {
                let slot = &mut open[q * n + i];
                match (slot.as_mut(), bad) {
                    (Some(v), true) => {
                        v.t_end_s = t;
                        let worse = if quantities[q] == Quantity::Tension && value < limit {
                            value < v.worst
                        } else {
                            value > v.worst
                        };
                        if worse {
                            v.worst = value;
                        }
                    }
                    (None, true) => {
                        *slot = Some(Violation {
                            quantity: quantities[q],
                            cable: i + 1,
                            t_start_s: t,
                            t_end_s: t,
                            worst: value,
                            limit,
                        })
                    }
                    (Some(_), false) => report.violations.push(slot.take().expect("open")),
                    (None, false) => {}
                }
            }
        }
        if t >= model.t_end_s {
            break;
        }
    }
    report.violations.extend(open.into_iter().flatten());
    report
        .contacts
        .extend(open_contacts.into_iter().map(|c| c.0));
    report
        .contacts
        .sort_by(|a, b| a.t_start_s.total_cmp(&b.t_start_s));
    report.violations.sort_by(|a, b| {
        a.t_start_s
            .total_cmp(&b.t_start_s)
            .then(a.cable.cmp(&b.cable))
    });
    Ok(report)
}

fn empty_report(
    n: usize,
    dt_s: f64,
    method: &Method,
    stopped: Option<(f64, String)>,
) -> CheckReport {
    CheckReport {
        samples: 0,
        dt_s,
        method: method.as_str().to_string(),
        violations: Vec::new(),
        contacts: Vec::new(),
        tension_range_n: vec![[f64::INFINITY, f64::NEG_INFINITY]; n],
        max_abs_voltage_v: vec![0.0; n],
        max_abs_current_a: vec![0.0; n],
        max_abs_speed_rad_per_s: vec![0.0; n],
        stopped,
        sum_squared_tension_n2: 0.0,
    }
}
