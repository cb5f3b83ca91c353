//! Running reductions over the samples and step ends: the summary without a
//! trace.

use super::*;
use crate::actuator::Drive;
use crate::geometry::Geometry;
use crate::interference::{self, InterferenceSpec, Pair};
use crate::platform::Pose;

/// The interference of the cables at the summary's points: the contacts
/// per pair as intervals, and the smallest clearance.
///
/// Between two points two straight cables can pass through each other
/// (the rigid model lets them) although neither point finds them within
/// the clearance: their signed distance, `(a_j - a_i) . (d_i x d_j) /
/// |d_i x d_j|` (the lines' distance with the side of the crossing), then
/// changes sign while the closest points stay inside both segments. Such a
/// crossing is a contact at distance 0, at the time interpolated linearly
/// in the signed distance.
#[derive(Debug, Clone)]
pub(super) struct ContactReducer {
    checker: interference::Checker,
    /// Pairs in contact at the last point.
    open: Vec<ContactInterval>,
    closed: Vec<ContactInterval>,
    min: Option<Clearance>,
    points: usize,
    /// Time of the last point \[s\] (NaN before the first).
    last_t: f64,
    /// Per pair of segments (in [`interference::cable_segments`] order):
    /// its signed distance at the last point when the closest
    /// points were inside both segments, else NaN.
    sides: Vec<f64>,
    /// The crossings since the last point: pair and interpolated time.
    crossed: Vec<(Pair, f64)>,
    /// Per open interval: whether the current point continues it.
    still: Vec<bool>,
}

/// The signed distance of the lines of segments `p1 q1` and `p2 q2` \[m\],
/// when their closest points lie inside both segments (the segments'
/// distance `seg` equals the lines'); NaN otherwise or for parallel lines.
fn signed_distance(
    p1: &nalgebra::Vector3<f64>,
    q1: &nalgebra::Vector3<f64>,
    p2: &nalgebra::Vector3<f64>,
    q2: &nalgebra::Vector3<f64>,
    seg: f64,
) -> f64 {
    let n = (q1 - p1).cross(&(q2 - p2));
    let norm = n.norm();
    if !(norm > 1e-12 * (q1 - p1).norm() * (q2 - p2).norm()) {
        return f64::NAN;
    }
    let line = (p2 - p1).dot(&n) / norm;
    if (seg - line.abs()).abs() <= 1e-9 * seg.max(1e-3) {
        line
    } else {
        f64::NAN
    }
}

impl ContactReducer {
    pub(super) fn new(geometry: &Geometry, spec: &InterferenceSpec) -> Self {
        Self {
            checker: interference::Checker::new(geometry, spec),
            open: Vec::new(),
            closed: Vec::new(),
            min: None,
            points: 0,
            last_t: f64::NAN,
            sides: Vec::new(),
            crossed: Vec::new(),
            still: Vec::new(),
        }
    }

    /// Fold in the simulated pose at `t`: the contacts there, and the cable
    /// pairs that passed through each other since the last point (with the
    /// interpolated time of the crossing, from the signed distances of the
    /// pairs, kept in `sides`).
    pub(super) fn fold(&mut self, t: f64, pose: &Pose) {
        let Self {
            checker,
            sides,
            crossed,
            last_t,
            ..
        } = self;
        crossed.clear();
        let s = checker.at_pose_with(pose, |k, (ci, pi, ai), (cj, pj, aj), d| {
            // One slot per pair of segments, compared or not.
            if k >= sides.len() {
                sides.resize(k + 1, f64::NAN);
            }
            let side = signed_distance(pi, ai, pj, aj, d);
            let before = sides[k];
            if before * side < 0.0 {
                let f = before / (before - side);
                crossed.push((
                    Pair::CableCable {
                        a: ci.min(cj) + 1,
                        b: ci.max(cj) + 1,
                    },
                    *last_t + f * (t - *last_t),
                ));
            }
            sides[k] = side;
        });
        self.last_t = t;
        self.points += 1;
        let through = s
            .through_platform
            .first()
            .map(|&c| (Pair::CablePlatform { cable: c }, 0.0));
        for (pair, d) in s
            .cable_cable
            .iter()
            .chain(s.cable_obstacle.iter())
            .chain(through.iter())
        {
            if self.min.as_ref().is_none_or(|m| *d < m.distance_m) {
                self.min = Some(Clearance {
                    pair: pair.clone(),
                    distance_m: *d,
                    t_s: t,
                });
            }
        }
        if s.contacts.is_empty() && self.crossed.is_empty() && self.open.is_empty() {
            return;
        }
        self.still.clear();
        self.still.resize(self.open.len(), false);
        // Contacts at this point (at `t`), and crossings since the last
        // one (at their interpolated time, distance 0).
        let at_t = s.contacts.into_iter().map(|(pair, d)| (pair, d, t, t));
        let between = self.crossed.drain(..).map(|(pair, tc)| (pair, 0.0, tc, tc));
        for (pair, d, t0, t1) in at_t.chain(between) {
            if d < self.min.as_ref().map_or(f64::INFINITY, |m| m.distance_m) {
                self.min = Some(Clearance {
                    pair: pair.clone(),
                    distance_m: d,
                    t_s: t0,
                });
            }
            match self.open.iter().position(|iv| iv.pair == pair) {
                Some(k) => {
                    self.still[k] = true;
                    let iv = &mut self.open[k];
                    iv.t_start_s = iv.t_start_s.min(t0);
                    iv.t_end_s = iv.t_end_s.max(t1);
                    iv.min_distance_m = iv.min_distance_m.min(d);
                }
                None => {
                    self.open.push(ContactInterval {
                        pair,
                        t_start_s: t0,
                        t_end_s: t1,
                        min_distance_m: d,
                    });
                    self.still.push(true);
                }
            }
        }
        let mut k = 0;
        let still = &self.still;
        let closed = &mut self.closed;
        self.open.retain(|iv| {
            let keep = still[k];
            k += 1;
            if !keep {
                closed.push(iv.clone());
            }
            keep
        });
    }

    pub(super) fn finish(mut self) -> InterferenceSummary {
        self.closed.append(&mut self.open);
        self.closed
            .sort_by(|a, b| a.t_start_s.total_cmp(&b.t_start_s));
        InterferenceSummary {
            clearance_m: self.checker.spec().clearance_m,
            points: self.points,
            min_clearance: self.min,
            contacts: self.closed,
        }
    }
}

/// Running reductions over the samples and the ends of accepted steps
/// between them (the summary without a trace). Points come in time order.
#[derive(Debug, Clone)]
pub(super) struct Reducer {
    pub(super) max_pos_err: f64,
    /// Largest angle of `R_ref R^T` \[rad\] (platforms).
    pub(super) max_orient_err: f64,
    /// The angle above which tracking is lost \[rad\] (infinite for a
    /// point mass).
    pub(super) orient_limit: f64,
    /// `|p_ref - p|` above which tracking is lost \[m\].
    pub(super) tracking_limit: f64,
    pub(super) tracking_lost_at: Option<f64>,
    pub(super) max_i: Vec<f64>,
    pub(super) max_pos_err_xyz: [f64; 3],
    pub(super) max_theta_err: Vec<f64>,
    pub(super) max_u: Vec<f64>,
    pub(super) min_t: Vec<f64>,
    pub(super) max_cond: f64,
    pub(super) max_residual: f64,
    pub(super) open: Vec<Option<TensionInterval>>,
    pub(super) intervals: Vec<TensionInterval>,
    pub(super) any_bad_since: Option<f64>,
    pub(super) bad_time: f64,
    pub(super) last_t: f64,
    pub(super) gap_open: Vec<Option<ReferenceGap>>,
    pub(super) gaps: Vec<ReferenceGap>,
    pub(super) sat_open: Vec<Option<SaturationInterval>>,
    pub(super) saturation: Vec<SaturationInterval>,
    pub(super) time_saturated: Vec<f64>,
    /// Time \[s\] of the previous sample (NaN before the first).
    pub(super) prev_t: f64,
    /// Findings against the scenario's limits and ratings.
    pub(super) limits: Vec<(f64, f64)>,
    pub(super) rated_current: Vec<f64>,
    pub(super) rated_speed: Vec<f64>,
    pub(super) max_t: Vec<f64>,
    pub(super) max_speed: Vec<f64>,
    pub(super) below_min: Exceedances,
    pub(super) above_max: Exceedances,
    pub(super) over_current: Exceedances,
    pub(super) over_speed: Exceedances,
    pub(super) lost: Exceedances,
    /// `int i^2 dt` per motor \[A^2 s\], the last `i^2`, and the first time.
    pub(super) i2_int: Vec<f64>,
    pub(super) last_i2: Vec<f64>,
    pub(super) t_first: f64,
    /// Interference at the simulated poses (`None`: not checked).
    pub(super) contacts: Option<ContactReducer>,
}

impl Reducer {
    pub(super) fn new(n: usize, tracking_limit: f64, orient_limit: f64) -> Self {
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
            contacts: None,
        }
    }

    /// The reductions of a run of `model`, judged against its tension
    /// limits and its motors' ratings.
    pub(super) fn for_model(model: &Model) -> Self {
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
        r.contacts = Some(ContactReducer::new(
            &model.dynamics.kin.geometry,
            &model.interference,
        ));
        r
    }

    /// Fold in the closed loop `ev` at `t`: an output sample
    /// (`with_theta`), or the end of an accepted step, whose winch angles
    /// `ev.theta` may have been overwritten since by the event functions.
    // Several arrays indexed by cable: range loops read clearest.
    #[allow(clippy::needless_range_loop)]
    pub(super) fn fold<const K: usize>(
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
        if let Some(c) = &mut self.contacts {
            c.fold(t, &ev.pose);
        }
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
    pub(super) fn push_gaps(&mut self, t: f64, gap: &[bool], theta_ref: &[f64]) {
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

    pub(super) fn finish(mut self) -> Self {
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
