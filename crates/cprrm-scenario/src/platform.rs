//! `[platform]` and the checks of a `3R3T` scenario
//! ([`Scenario::platform_robot`]).

use super::{finite_all, invalid, nums, positive, Scenario, ScenarioError};
use super::{Carrier, KinematicsError, PatternKind};
use cprrm::geometry::Geometry;
use cprrm::platform::{self, Platform, PlatformError, PlatformRobot, Pose, DOF_3R3T};
use cprrm::tension::TensionLimits;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// `[platform]`: the rigid body of a `3R3T` robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformSection {
    /// Mass `m` \[kg\], > 0. Required.
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass, platform frame \[kg m^2\],
    /// rows; symmetric and positive definite. Required.
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Centre of mass in the platform frame \[m\] (default `[0, 0, 0]`: the
    /// reference point).
    #[serde(default)]
    pub com_m: [f64; 3],
    /// Gravity `g` \[m/s^2\], >= 0 (default 9.81).
    #[serde(default = "default_gravity")]
    pub gravity_m_per_s2: f64,
    /// Orientation `(a, b, c)` \[rad\], `R = Rx(a) Ry(b) Rz(c)`, held along the
    /// reference path (default `[0, 0, 0]`).
    #[serde(default)]
    pub orientation_rad: [f64; 3],
    /// Orientation `(a, b, c)` \[rad\] at the end of the path: the
    /// reference turns from `orientation_rad` to it by slerp about a fixed
    /// axis, with the path's time scaling (omitted: constant orientation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_end_rad: Option<[f64; 3]>,
}

fn default_gravity() -> f64 {
    cprrm::geometry::STANDARD_GRAVITY
}

/// Bisection-free reach check: points sampled along the reference line.
const REACH_SAMPLES: usize = 32;

impl Scenario {
    /// Errors for `3T` scenarios that set `3R3T`-only keys.
    pub(super) fn check_point_mass_keys(&self) -> Result<(), ScenarioError> {
        if self.platform.is_some() {
            return Err(invalid(
                "platform",
                "is the rigid body of a 6-DOF robot: set robot.pattern = \"3R3T\", or remove [platform] (a 3T point mass is [carrier])",
            ));
        }
        for (key, v) in [
            ("workspace.lower_m", self.workspace.lower_m),
            ("workspace.upper_m", self.workspace.upper_m),
        ] {
            if v.is_some() {
                return Err(invalid(
                    key,
                    "is for robot.pattern = \"3R3T\"; a 3T box is workspace.d_m, s_m and v_m",
                ));
            }
        }
        Ok(())
    }

    /// The 6-DOF robot of a `3R3T` scenario, checked and calibrated at the
    /// start of the reference line.
    ///
    /// Checks, each a one-line error naming the key: `robot.pattern` is
    /// `3R3T`; at least 6 `[[cable]]` tables; `[platform]` given, its mass
    /// positive, its inertia finite, symmetric and positive definite, its
    /// centre of mass and angles finite; `[carrier]` left at its default (it
    /// is the 3T point mass); the box `workspace.lower_m`/`upper_m` (or
    /// `d_m`, `s_m`, `v_m`); the tension limits; the drums and drives; the
    /// start and end of the line (`trajectory.start_m`, `end_m`) inside the
    /// box, the structure matrix regular at the start, and the line within
    /// the drums' reach.
    pub fn platform_robot(&self) -> Result<PlatformRobot, ScenarioError> {
        if self.robot.pattern != PatternKind::R3T3 {
            return Err(invalid(
                "robot.pattern",
                "= \"3T\" (a point mass): a 6-DOF platform needs robot.pattern = \"3R3T\"",
            ));
        }
        let n = self.cable.len();
        if n < DOF_3R3T {
            return Err(invalid(
                "cable",
                format!(
                    "has {n} [[cable]] tables, fewer than the {DOF_3R3T} degrees of freedom of a 3R3T platform; a cable robot needs at least as many cables as degrees of freedom"
                ),
            ));
        }
        if self.carrier != Carrier::default() {
            return Err(invalid(
                "carrier",
                "is the 3T point mass; a 3R3T platform's mass and gravity are platform.mass_kg and platform.gravity_m_per_s2",
            ));
        }
        if self.model.formulation == super::Formulation::Paper {
            return Err(invalid(
                "model.formulation",
                "= \"paper\" (the literal eq. (41) torque map) is defined only for the paper's 3-cable CPRRM: use \"exact\" or \"paper-vw\"",
            ));
        }
        let sec = self.platform.as_ref().ok_or_else(|| {
            invalid(
                "platform",
                "is required for robot.pattern = \"3R3T\" (mass_kg, inertia_kg_m2, com_m)",
            )
        })?;
        positive("platform.mass_kg", sec.mass_kg)?;
        for (r, row) in sec.inertia_kg_m2.iter().enumerate() {
            finite_all(&format!("platform.inertia_kg_m2[{}]", r + 1), row)?;
        }
        finite_all("platform.com_m", &sec.com_m)?;
        finite_all("platform.orientation_rad", &sec.orientation_rad)?;
        let g = sec.gravity_m_per_s2;
        if !(g.is_finite() && g >= 0.0) {
            return Err(invalid(
                "platform.gravity_m_per_s2",
                format!("must be finite and >= 0, got {g}"),
            ));
        }
        let inertia = Matrix3::from_fn(|r, c| sec.inertia_kg_m2[r][c]);
        let body = Platform::new(sec.mass_kg, inertia, Vector3::from(sec.com_m))
            .map_err(|e| invalid("platform.inertia_kg_m2", e.to_string()))?;

        // The box.
        let ws = &self.workspace;
        let (lower, upper) = match (ws.lower_m, ws.upper_m) {
            (Some(lo), Some(hi)) => {
                finite_all("workspace.lower_m", &lo)?;
                finite_all("workspace.upper_m", &hi)?;
                if let Some(c) = (0..3).find(|&c| lo[c] >= hi[c]) {
                    return Err(invalid(
                        "workspace.upper_m",
                        format!(
                            "= {} m must exceed workspace.lower_m = {} m in every coordinate (not in {})",
                            nums(&hi),
                            nums(&lo),
                            ["x", "y", "z"][c]
                        ),
                    ));
                }
                (Vector3::from(lo), Vector3::from(hi))
            }
            (None, None) => {
                positive("workspace.d_m", ws.d_m)?;
                positive("workspace.s_m", ws.s_m)?;
                positive("workspace.v_m", ws.v_m)?;
                (
                    Vector3::new(0.0, 0.0, -ws.v_m),
                    Vector3::new(ws.d_m, ws.s_m, 0.0),
                )
            }
            (Some(_), None) => {
                return Err(invalid(
                    "workspace.upper_m",
                    "is required with workspace.lower_m",
                ))
            }
            (None, Some(_)) => {
                return Err(invalid(
                    "workspace.lower_m",
                    "is required with workspace.upper_m",
                ))
            }
        };
        let routes = self.routes()?;
        let geometry = Geometry::general(routes, lower, upper, DOF_3R3T)
            .map_err(|e| invalid("cable", e.to_string()))?;

        let lim = self.tension_limits()?;
        let limits = TensionLimits::new(
            lim.iter().map(|l| l.0).collect::<Vec<_>>().into(),
            lim.iter().map(|l| l.1).collect::<Vec<_>>().into(),
        )
        .map_err(|e| invalid("tension", e.to_string()))?;
        let winches = self.winch_models()?;
        let drives = (0..n)
            .map(|i| self.drive(i))
            .collect::<Result<Vec<_>, _>>()?;

        // The reference line at constant orientation.
        let tr = &self.trajectory;
        let pose_of = |key: &str, p: [f64; 3]| -> Result<Pose, ScenarioError> {
            finite_all(key, &p)?;
            let pose = Pose::from_angles(Vector3::from(p), sec.orientation_rad)
                .map_err(|e| invalid("platform.orientation_rad", e.to_string()))?;
            if !geometry.contains(&pose.position_m) {
                return Err(invalid(
                    key,
                    format!(
                        "= {} m is outside the workspace box {} .. {} m",
                        nums(&p),
                        nums(lower.as_slice()),
                        nums(upper.as_slice())
                    ),
                ));
            }
            Ok(pose)
        };
        let pose0 = pose_of("trajectory.start_m", tr.start_m)?;
        let pose_end = pose_of("trajectory.end_m", tr.end_m)?;
        platform::check_regular(&geometry, &pose0).map_err(|e| {
            invalid(
                "trajectory.start_m",
                format!("= {} m cannot be the initial pose: {e}", nums(&tr.start_m)),
            )
        })?;
        let wound0: Vec<f64> = (0..n).map(|i| self.initial_wound(i)).collect();
        let (kin, theta0) = platform::calibrate(
            geometry,
            winches,
            self.model.formulation.accounting(),
            &pose0,
            &wound0,
        )
        .map_err(|e| match e {
            PlatformError::Kinematics(KinematicsError::Winch { winch, source }) => invalid(
                format!("cable[{winch}].initial_wound_m"),
                format!("is invalid: {source}"),
            ),
            other => invalid(
                "trajectory.start_m",
                format!("cannot be the initial pose: {other}"),
            ),
        })?;
        for k in 0..=REACH_SAMPLES {
            let f = k as f64 / REACH_SAMPLES as f64;
            let p = pose0.position_m.lerp(&pose_end.position_m, f);
            let pose = Pose::new(p, pose0.orientation);
            if let Err(e) = platform::ik(&kin, &pose) {
                return Err(invalid(
                    "trajectory",
                    format!(
                        "leaves the drums' reach at {} m ({:.0}% along the line): {e}",
                        nums(p.as_slice()),
                        100.0 * f
                    ),
                ));
            }
        }
        Ok(PlatformRobot {
            kin,
            platform: body,
            gravity_m_per_s2: g,
            drives,
            limits,
            pose0,
            pose_end,
            theta0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ipanema1() -> Scenario {
        Scenario::preset("ipanema1").unwrap().0
    }

    fn err(sc: &Scenario) -> String {
        let e = sc.platform_robot().unwrap_err().to_string();
        assert!(!e.contains('\n'), "one line: {e}");
        e
    }

    #[test]
    fn ipanema1_is_the_issue_s_robot() {
        let robot = ipanema1().platform_robot().unwrap();
        let routes = robot.kin.geometry.routes();
        assert_eq!(routes.len(), 8);
        let corners = [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)];
        for (i, r) in routes.iter().enumerate() {
            let (sx, sy) = corners[i % 4];
            let z = if i < 4 { 2.0 } else { 0.0 };
            assert_eq!(r.anchor_m, Vector3::new(2.0 * sx, 1.5 * sy, z));
            assert_eq!(r.attachment_m, Vector3::new(0.06 * sx, 0.06 * sy, 0.0));
        }
        assert_eq!(robot.platform.mass_kg(), 25.0);
        assert_eq!(robot.limits.lo()[0], 10.0);
        assert_eq!(robot.limits.hi()[7], 720.0);
        // The calibration: IK at the start gives back theta0.
        let theta = platform::ik(&robot.kin, &robot.pose0).unwrap();
        assert!((theta - &robot.theta0).amax() < 1e-12);
    }

    #[test]
    fn ipanema1_builds_one_model_for_the_one_closed_loop() {
        let model = ipanema1().build().unwrap();
        assert_eq!(model.dof(), 6);
        assert_eq!(model.n_cables(), 8);
        let pb = model.platform.as_ref().unwrap();
        assert_eq!(pb.body.platform.mass_kg(), 25.0);
        assert_eq!(model.dynamics.carrier.mass_kg, 25.0);
    }

    #[test]
    fn fewer_than_six_cables_names_the_key() {
        let mut sc = ipanema1();
        sc.cable.truncate(5);
        let e = err(&sc);
        assert!(e.starts_with("cable has 5 [[cable]] tables"), "{e}");
        // build() reports the same.
        assert_eq!(sc.build().unwrap_err().to_string(), e);
    }

    #[test]
    fn non_positive_definite_inertia_names_the_key() {
        let mut sc = ipanema1();
        sc.platform.as_mut().unwrap().inertia_kg_m2[2][2] = -0.01;
        let e = err(&sc);
        assert!(
            e.starts_with("platform.inertia_kg_m2 inertia must be positive definite"),
            "{e}"
        );
        sc.set(
            "platform.inertia_kg_m2",
            "[[1.0, 0.0, 0.0], [0.0, nan, 0.0], [0.0, 0.0, 1.0]]",
        )
        .unwrap();
        assert!(err(&sc).starts_with("platform.inertia_kg_m2[2]"));
    }

    #[test]
    fn nan_angles_name_the_key() {
        let mut sc = ipanema1();
        sc.set("platform.orientation_rad", "[0.0, nan, 0.0]")
            .unwrap();
        let e = err(&sc);
        assert!(e.starts_with("platform.orientation_rad"), "{e}");
    }

    #[test]
    fn singular_structure_matrix_at_the_start_names_the_key() {
        // All attachments at the reference point: the cables exert no
        // moment, rank 3.
        let mut sc = ipanema1();
        for c in &mut sc.cable {
            c.attachment_m = Some([0.0; 3]);
        }
        let e = err(&sc);
        assert!(
            e.starts_with("trajectory.start_m = [0, 0, 1] m cannot be the initial pose: structure matrix is singular"),
            "{e}"
        );
    }

    #[test]
    fn platform_keys_are_refused_for_a_point_mass() {
        let (mut sc, _) = Scenario::preset("camera4").unwrap();
        sc.platform = ipanema1().platform;
        let e = sc.build().unwrap_err().to_string();
        assert!(e.starts_with("platform is the rigid body"), "{e}");
        let e = Scenario::paper().platform_robot().unwrap_err().to_string();
        assert!(e.starts_with("robot.pattern"), "{e}");
    }

    #[test]
    fn ipanema1_round_trips_through_toml() {
        let sc = ipanema1();
        let back = Scenario::from_toml_str(&sc.to_toml_string()).unwrap();
        assert_eq!(back, sc);
    }
}
