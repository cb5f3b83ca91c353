//! The closed loop of a 6-DOF platform: the paper's PID on every winch angle
//! (`theta_ref = IK(pose_ref)`), the rigid or the elastic plant of
//! [`crate::platform_dynamics`], classical RK4 with a fixed step, and a trace
//! with the orientation columns.
//!
//! This is a separate, small loop beside [`crate::sim`] (which stays the 3T
//! path, unchanged): continuous-time PID only, the reference a straight line
//! at constant orientation, no events or sampled data.

use crate::dynamics::ElasticCable;
use crate::geometry::CableVector;
use crate::platform::{self, PlatformError, PlatformRobot, Pose, Twist};
use crate::platform_dynamics::{rk4_step_with, PlatformDynamics};
use crate::sim::Verdict;
use crate::trajectory::Trajectory;
use nalgebra::DVector;
use serde::Serialize;

/// Settings of [`run`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformSimSettings {
    /// PID gains per cable: `Kp` \[V/rad\], `Ki` \[V/(rad s)\], `Kd` \[V s/rad\].
    pub kp: Vec<f64>,
    /// Integral gains.
    pub ki: Vec<f64>,
    /// Derivative gains.
    pub kd: Vec<f64>,
    /// Voltage clamp \[V\].
    pub u_max_v: f64,
    /// RK4 step \[s\].
    pub h_s: f64,
    /// Output interval \[s\] (a multiple of `h_s` is used: the nearest).
    pub dt_out_s: f64,
    /// Simulated time \[s\].
    pub t_end_s: f64,
    /// Elastic cables, or `None` for rigid ones.
    pub elastic: Option<ElasticCable>,
    /// Position error beyond which tracking counts as lost \[m\]
    /// (`simulation.tracking_limit_m`).
    pub tracking_limit_m: f64,
}

/// One trace sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformSample {
    /// Time \[s\].
    pub t: f64,
    /// Position \[m\].
    pub position_m: [f64; 3],
    /// Orientation `(a, b, c)` \[rad\].
    pub angles_rad: [f64; 3],
    /// Reference position \[m\].
    pub position_ref_m: [f64; 3],
    /// Reference orientation \[rad\].
    pub angles_ref_rad: [f64; 3],
    /// Winch angles \[rad\].
    pub theta: Vec<f64>,
    /// Voltages \[V\].
    pub u: Vec<f64>,
    /// Tensions \[N\].
    pub tension: Vec<f64>,
}

/// The result of [`run`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformRun {
    /// The trace.
    pub samples: Vec<PlatformSample>,
    /// Why the run stopped early, if it did.
    pub error: Option<String>,
    /// Largest position error `|r - r_ref|` \[m\].
    pub max_position_error_m: f64,
    /// Largest orientation error (angle of `R_ref^T R`) \[rad\].
    pub max_orientation_error_rad: f64,
    /// Smallest tension \[N\] over the run.
    pub min_tension_n: f64,
    /// Largest `|u|` \[V\].
    pub max_abs_voltage_v: f64,
    /// Time in which any cable had a negative tension (rigid: the model let
    /// it push) or was slack (elastic) \[s\], at the RK4 steps.
    pub time_negative_or_slack_s: f64,
    /// Time in which any motor sat on the voltage clamp \[s\].
    pub time_saturated_s: f64,
    /// When the position error first passed the tracking limit \[s\].
    pub tracking_lost_at_s: Option<f64>,
    /// When the reference motion ends \[s\].
    pub motion_end_s: f64,
    /// Time reached \[s\].
    pub t_reached_s: f64,
    /// The overall verdict, as for 3T runs ([`crate::sim::Verdict`]).
    pub verdict: Verdict,
    /// Why the verdict is not `ok`.
    pub verdict_reasons: Vec<String>,
}

impl PlatformRun {
    /// The verdict and its reasons from the findings (see
    /// [`crate::sim::Summary::judge`] for the 3T runs).
    fn judge(&mut self, s: &PlatformSimSettings) {
        let mut reasons = Vec::new();
        if let Some(e) = &self.error {
            reasons.push(format!("stopped {e}"));
        } else if self.t_reached_s < self.motion_end_s {
            reasons.push(format!(
                "the run ends at t = {:.3} s, before the reference motion ends at {:.3} s",
                self.t_reached_s, self.motion_end_s
            ));
        }
        if self.time_saturated_s > 0.0 {
            reasons.push(format!(
                "a motor on the {} V voltage clamp for {:.3} s",
                s.u_max_v, self.time_saturated_s
            ));
        }
        if self.time_negative_or_slack_s > 0.0 {
            let what = if s.elastic.is_some() {
                "a slack cable"
            } else {
                "a negative tension (the rigid model lets the cable push)"
            };
            reasons.push(format!(
                "{what} for {:.3} s (min T = {:.3} N)",
                self.time_negative_or_slack_s, self.min_tension_n
            ));
        }
        if let Some(t) = self.tracking_lost_at_s {
            reasons.push(format!(
                "tracking lost: the position error passes {} m at t = {t:.3} s (max {:.4} m)",
                s.tracking_limit_m, self.max_position_error_m
            ));
        }
        self.verdict = if self.error.is_some() {
            Verdict::Failed
        } else if reasons.is_empty() {
            Verdict::Ok
        } else {
            Verdict::Warnings
        };
        self.verdict_reasons = reasons;
    }
}

/// The `t,x,y,z,a,b,c,x_ref,...` header of the trace CSV for `n` cables.
pub fn csv_header(n: usize) -> String {
    let mut h = String::from("t,x,y,z,a,b,c,x_ref,y_ref,z_ref,a_ref,b_ref,c_ref");
    for (name, _) in [("theta", 0), ("u", 0), ("T", 0)] {
        for i in 1..=n {
            h.push_str(&format!(",{name}{i}"));
        }
    }
    h
}

/// One evaluation of the loop: `xddot`, `zdot`, the voltages, the tensions
/// and the winch angles.
type Stage = (Twist, DVector<f64>, Vec<f64>, CableVector, CableVector);

struct Loop<'a> {
    d: &'a PlatformDynamics,
    path: &'a dyn Trajectory,
    s: &'a PlatformSimSettings,
    pose0: Pose,
}

impl Loop<'_> {
    fn n(&self) -> usize {
        self.d.robot.n_cables()
    }

    /// The reference pose, its winch angles and rates.
    fn reference(&self, t: f64) -> Result<(Pose, CableVector, CableVector), PlatformError> {
        let r = self.path.eval(t);
        let pose = Pose::new(r.p, self.pose0.orientation);
        let kin = &self.d.robot.kin;
        let theta = platform::ik(kin, &pose)?;
        let st = kin.eval_all(theta.as_slice())?;
        let a = platform::jacobian(&kin.geometry, &pose);
        let xd = Twist::new(r.pdot.x, r.pdot.y, r.pdot.z, 0.0, 0.0, 0.0);
        let rhodot = a * xd;
        let thd = CableVector::from_fn(self.n(), |i, _| -rhodot[i] / st[i].b(kin.accounting));
        Ok((pose, theta, thd))
    }

    /// PID voltages and the error (for the integrators).
    fn pid(
        &self,
        t: f64,
        theta: &[f64],
        thetadot: &[f64],
        z_int: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), PlatformError> {
        let (_, th_ref, thd_ref) = self.reference(t)?;
        let n = self.n();
        let mut u = vec![0.0; n];
        let mut e = vec![0.0; n];
        for i in 0..n {
            e[i] = th_ref[i] - theta[i];
            let v = self.s.kp[i] * e[i]
                + self.s.ki[i] * z_int[i]
                + self.s.kd[i] * (thd_ref[i] - thetadot[i]);
            u[i] = v.clamp(-self.s.u_max_v, self.s.u_max_v);
        }
        Ok((u, e))
    }
}

/// Simulate `robot` following `path` (at the start orientation) under the
/// PID of `settings`, from rest at `robot.pose0`.
pub fn run(
    robot: &PlatformRobot,
    path: &dyn Trajectory,
    settings: &PlatformSimSettings,
) -> PlatformRun {
    let d = PlatformDynamics::new(robot.clone());
    let lp = Loop {
        d: &d,
        path,
        s: settings,
        pose0: robot.pose0,
    };
    let n = robot.n_cables();
    let kin = &robot.kin;
    let acc = kin.accounting;
    let h = settings.h_s;
    let every = ((settings.dt_out_s / h).round() as usize).max(1);
    let steps = (settings.t_end_s / h).round() as usize;
    // State: pose, twist, z = [integrals (n)] (rigid) or
    // [theta, thetadot, integrals] (elastic).
    let elastic = settings.elastic;
    let l0: Vec<f64> = kin.lengths.iter().copied().collect();
    let mut z = match elastic {
        None => DVector::zeros(n),
        Some(_) => {
            let mut z = DVector::zeros(3 * n);
            z.rows_mut(0, n).copy_from(&robot.theta0);
            z
        }
    };
    // Elastic: the unstretched lengths are the calibrated L_i, so the
    // cables start unstretched (slack-free only once loaded).
    let mut pose = robot.pose0;
    let mut x = Twist::zeros();
    let mut out = PlatformRun {
        samples: Vec::with_capacity(steps / every + 2),
        error: None,
        max_position_error_m: 0.0,
        max_orientation_error_rad: 0.0,
        min_tension_n: f64::INFINITY,
        max_abs_voltage_v: 0.0,
        time_negative_or_slack_s: 0.0,
        time_saturated_s: 0.0,
        tracking_lost_at_s: None,
        motion_end_s: path.duration(),
        t_reached_s: 0.0,
        verdict: Verdict::Ok,
        verdict_reasons: Vec::new(),
    };
    let deriv = |t: f64, p: &Pose, xd: &Twist, z: &DVector<f64>| -> Result<Stage, PlatformError> {
        match elastic {
            None => {
                let theta = platform::ik(kin, p)?;
                let st = kin.eval_all(theta.as_slice())?;
                let a = platform::jacobian(&kin.geometry, p);
                let rd = a * xd;
                let thd: Vec<f64> = (0..n).map(|i| -rd[i] / st[i].b(acc)).collect();
                let (u, e) = lp.pid(t, theta.as_slice(), &thd, z.as_slice())?;
                let ev = d.rigid(p, xd, &u)?;
                Ok((ev.xddot, DVector::from_vec(e), u, ev.tension, theta))
            }
            Some(cable) => {
                let th: Vec<f64> = z.rows(0, n).iter().copied().collect();
                let thd: Vec<f64> = z.rows(n, n).iter().copied().collect();
                let zi: Vec<f64> = z.rows(2 * n, n).iter().copied().collect();
                let (u, e) = lp.pid(t, &th, &thd, &zi)?;
                let ev = d.elastic(&cable, &l0, p, xd, &th, &thd, &u)?;
                let mut zd = DVector::zeros(3 * n);
                zd.rows_mut(0, n).copy_from(&DVector::from_vec(thd));
                zd.rows_mut(n, n).copy_from(&ev.thetaddot);
                zd.rows_mut(2 * n, n).copy_from(&DVector::from_vec(e));
                Ok((ev.xddot, zd, u, ev.tension, DVector::from_vec(th)))
            }
        }
    };
    for k in 0..=steps {
        let t = k as f64 * h;
        if k % every == 0 || k == steps {
            match (deriv(t, &pose, &x, &z), lp.reference(t)) {
                (Ok((_, _, u, tension, theta)), Ok((pref, _, _))) => {
                    let ep = (pose.position_m - pref.position_m).norm();
                    let eo = pose.orientation.angle_to(&pref.orientation);
                    out.max_position_error_m = out.max_position_error_m.max(ep);
                    out.max_orientation_error_rad = out.max_orientation_error_rad.max(eo);
                    out.min_tension_n = out.min_tension_n.min(tension.min());
                    out.max_abs_voltage_v =
                        u.iter().fold(out.max_abs_voltage_v, |m, v| m.max(v.abs()));
                    out.t_reached_s = t;
                    if ep > settings.tracking_limit_m && out.tracking_lost_at_s.is_none() {
                        out.tracking_lost_at_s = Some(t);
                    }
                    out.samples.push(PlatformSample {
                        t,
                        position_m: pose.position_m.into(),
                        angles_rad: pose.angles_rad(),
                        position_ref_m: pref.position_m.into(),
                        angles_ref_rad: pref.angles_rad(),
                        theta: theta.iter().copied().collect(),
                        u,
                        tension: tension.iter().copied().collect(),
                    });
                }
                (Err(e), _) | (_, Err(e)) => {
                    out.error = Some(format!("at t = {t:.4} s: {e}"));
                    return finish(out, settings);
                }
            }
        }
        if k == steps {
            break;
        }
        let mut stage_t = [t, t + 0.5 * h, t + 0.5 * h, t + h].into_iter();
        // The step's first stage is the state at t: its tensions and
        // voltages count for the whole step (every step, not only samples).
        let mut first: Option<(f64, bool)> = None;
        let stepped = rk4_step_with(&pose, &x, &z, h, |p, xd, z| {
            let ts = stage_t.next().unwrap_or(t + h);
            deriv(ts, p, xd, z).map(|r| {
                if first.is_none() {
                    let clamped = r.2.iter().any(|v| v.abs() >= settings.u_max_v);
                    first = Some((r.3.min(), clamped));
                }
                (r.0, r.1)
            })
        });
        if let Some((t_min, clamped)) = first {
            out.min_tension_n = out.min_tension_n.min(t_min);
            let bad = if elastic.is_some() {
                t_min <= 0.0
            } else {
                t_min < 0.0
            };
            if bad {
                out.time_negative_or_slack_s += h;
            }
            if clamped {
                out.time_saturated_s += h;
            }
        }
        match stepped {
            Ok((p, xn, zn)) => {
                if !(p.position_m.iter().chain(xn.iter()).all(|v| v.is_finite())) {
                    out.error = Some(format!("non-finite state at t = {:.4} s", t + h));
                    return finish(out, settings);
                }
                (pose, x, z) = (p, xn, zn);
            }
            Err(e) => {
                out.error = Some(format!("at t = {t:.4} s: {e}"));
                return finish(out, settings);
            }
        }
    }
    finish(out, settings)
}

/// The run with its verdict.
fn finish(mut out: PlatformRun, settings: &PlatformSimSettings) -> PlatformRun {
    out.judge(settings);
    out
}

/// The trace as CSV ([`csv_header`]).
pub fn trace_csv(run: &PlatformRun, n: usize) -> String {
    let mut s = csv_header(n);
    s.push('\n');
    for x in &run.samples {
        let mut row: Vec<String> = vec![format!("{}", x.t)];
        for v in x
            .position_m
            .iter()
            .chain(&x.angles_rad)
            .chain(&x.position_ref_m)
            .chain(&x.angles_ref_rad)
            .chain(&x.theta)
            .chain(&x.u)
            .chain(&x.tension)
        {
            row.push(format!("{v}"));
        }
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn a_run_shorter_than_the_motion_and_a_bad_start_are_not_ok() {
        let (mut sc, _) = Scenario::preset("ipanema1").unwrap();
        sc.simulation.duration_s = 0.2;
        let (robot, settings, line) = sc.platform_simulation().unwrap();
        let r = run(&robot, line.as_ref(), &settings);
        assert!(r.error.is_none());
        assert!(r.motion_end_s > 0.2);
        assert!(r
            .verdict_reasons
            .iter()
            .any(|x| x.contains("before the reference motion ends")));
        let mut tight = settings.clone();
        tight.tracking_limit_m = 1e-6;
        let r = run(&robot, line.as_ref(), &tight);
        assert!(r.tracking_lost_at_s.is_some());
        assert_ne!(r.verdict, Verdict::Ok);
    }

    #[test]
    fn ipanema1_follows_its_line_rigid_and_elastic() {
        let (mut sc, _) = Scenario::preset("ipanema1").unwrap();
        sc.simulation.duration_s = 2.0;
        let (robot, mut settings, line) = sc.platform_simulation().unwrap();
        let rigid = run(&robot, line.as_ref(), &settings);
        assert!(rigid.error.is_none(), "{:?}", rigid.error);
        assert_eq!(rigid.samples.len(), 2001);
        let last = rigid.samples.last().unwrap();
        // The platform moved along the line and follows it closely.
        assert!(last.position_m[0] > 0.1, "{:?}", last.position_m);
        assert!(
            rigid.max_position_error_m < 0.01,
            "{}",
            rigid.max_position_error_m
        );
        assert!(rigid.max_orientation_error_rad < 0.01);
        settings.elastic = Some(ElasticCable {
            ea_n: 1e6,
            damping_time_s: 1e-3,
        });
        let el = run(&robot, line.as_ref(), &settings);
        assert!(el.error.is_none(), "{:?}", el.error);
        let le = el.samples.last().unwrap();
        let dx: f64 = (0..3)
            .map(|c| (le.position_m[c] - last.position_m[c]).powi(2))
            .sum::<f64>()
            .sqrt();
        eprintln!(
            "rigid: max position error {:.3e} m, orientation {:.3e} rad; elastic (EA 1e6 N) ends {dx:.3e} m from rigid",
            rigid.max_position_error_m, rigid.max_orientation_error_rad
        );
        assert!(dx < 0.02, "elastic vs rigid at 2 s: {dx}");
        assert!(
            el.max_position_error_m < 0.03,
            "{}",
            el.max_position_error_m
        );
        // 25 kg on cables limited to no tension at all: the lower cables
        // push, and the verdict says so.
        assert_eq!(rigid.verdict, Verdict::Warnings);
        assert!(rigid.min_tension_n < 0.0);
        assert!(rigid.time_negative_or_slack_s > 1.9);
        assert!(
            rigid
                .verdict_reasons
                .iter()
                .any(|r| r.contains("negative tension")),
            "{:?}",
            rigid.verdict_reasons
        );
        assert_eq!(el.verdict, Verdict::Warnings);
        assert!(el.verdict_reasons.iter().any(|r| r.contains("slack")));
        let csv = trace_csv(&rigid, 8);
        assert!(csv.starts_with("t,x,y,z,a,b,c,x_ref,y_ref,z_ref,a_ref,b_ref,c_ref,theta1,"));
    }
}
