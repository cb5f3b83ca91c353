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
                    return out;
                }
            }
        }
        if k == steps {
            break;
        }
        let mut stage_t = [t, t + 0.5 * h, t + 0.5 * h, t + h].into_iter();
        match rk4_step_with(&pose, &x, &z, h, |p, xd, z| {
            let ts = stage_t.next().unwrap_or(t + h);
            deriv(ts, p, xd, z).map(|r| (r.0, r.1))
        }) {
            Ok((p, xn, zn)) => {
                if !(p.position_m.iter().chain(xn.iter()).all(|v| v.is_finite())) {
                    out.error = Some(format!("non-finite state at t = {:.4} s", t + h));
                    return out;
                }
                (pose, x, z) = (p, xn, zn);
            }
            Err(e) => {
                out.error = Some(format!("at t = {t:.4} s: {e}"));
                return out;
            }
        }
    }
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
        let csv = trace_csv(&rigid, 8);
        assert!(csv.starts_with("t,x,y,z,a,b,c,x_ref,y_ref,z_ref,a_ref,b_ref,c_ref,theta1,"));
    }
}
