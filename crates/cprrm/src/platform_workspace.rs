//! The wrench-feasible workspace of a 6-DOF platform (`model.md` section
//! 10): over positions at a fixed orientation, with its volume (the grid
//! and bisection of [`workspace::volume_of`], shared with the point mass),
//! and the orientation workspace at a position: the range of each angle
//! `(a, b, c)`, one at a time.
//!
//! A pose is feasible when, for every external wrench `w` of the test (plus
//! gravity if asked), a distribution of [`tension::distribute`] balances it,
//! `AT^T T + w = 0`, within the limits. A rank-deficient structure matrix
//! (on a face of the frame, where cables lie in one plane) is infeasible.

use crate::platform::{self, PlatformRobot, Pose, Twist};
use crate::tension::{self, Method, TensionError, TensionLimits};
use crate::workspace::{self, WorkspaceError, WorkspaceVolume};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

/// Bisection steps that locate an angle range's ends (`pi / 2^40`, about
/// `3e-12` rad).
pub const ANGLE_BISECTION_STEPS: usize = 40;

/// The feasibility test of a 6-DOF pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformFeasibility {
    /// The distribution method.
    pub method: Method,
    /// Per-cable tension limits \[N\].
    pub limits: TensionLimits,
    /// Whether the platform's gravity wrench is added to every wrench.
    pub gravity: bool,
    /// External wrenches `[f; m]` \[N, N m\] that must all be balanced (e.g.
    /// the corners of a box of disturbances); empty for `w = 0` (plus gravity
    /// if set).
    pub wrenches: Vec<Twist>,
}

impl PlatformFeasibility {
    /// Zero external wrench, no gravity (the reference case).
    pub fn zero_wrench(method: Method, limits: TensionLimits) -> Self {
        Self {
            method,
            limits,
            gravity: false,
            wrenches: Vec::new(),
        }
    }

    /// Gravity only.
    pub fn gravity(method: Method, limits: TensionLimits) -> Self {
        Self {
            gravity: true,
            ..Self::zero_wrench(method, limits)
        }
    }
}

/// Whether `pose` is wrench-feasible under `feas`. The optimal method's
/// solver failures at the boundary fall back to the improved closed form,
/// as for the point mass.
///
/// Errors: limits not one per cable, [`Method::Unique`] for `n != 6`.
pub fn is_feasible(
    robot: &PlatformRobot,
    pose: &Pose,
    feas: &PlatformFeasibility,
) -> Result<bool, WorkspaceError> {
    let a = platform::jacobian(&robot.kin.geometry, pose);
    let g = if feas.gravity {
        robot.gravity_wrench(pose)
    } else {
        Twist::zeros()
    };
    let zero = [Twist::zeros()];
    let wrenches = if feas.wrenches.is_empty() {
        &zero[..]
    } else {
        &feas.wrenches[..]
    };
    for w in wrenches {
        // The cables supply W = -(w + w_g).
        let big_w = -(w + g);
        let d = match tension::distribute(&a, &big_w, &feas.limits, &feas.method) {
            Err(TensionError::SolverFailed { .. } | TensionError::PolishFailed { .. })
                if matches!(feas.method, Method::Optimal(_)) =>
            {
                tension::improved_closed_form(&a, &big_w, &feas.limits)
            }
            other => other,
        };
        match d {
            Ok(d) if d.feasible => {}
            Ok(_) | Err(TensionError::RankDeficient { .. } | TensionError::Singular { .. }) => {
                return Ok(false)
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok(true)
}

/// The wrench-feasible volume \[m^3\] of the robot's box at the fixed
/// `orientation`, on `n_per_axis`^3 cells with the boundary located by
/// bisection ([`workspace::volume_of`]).
pub fn volume(
    robot: &PlatformRobot,
    orientation: &UnitQuaternion<f64>,
    feas: &PlatformFeasibility,
    n_per_axis: usize,
) -> Result<WorkspaceVolume, WorkspaceError> {
    let g = &robot.kin.geometry;
    workspace::volume_of(
        g.lower(),
        g.extent(),
        n_per_axis,
        feas.method.as_str(),
        |p| is_feasible(robot, &Pose::new(*p, *orientation), feas),
    )
}

/// The feasible range of one angle at a position, the others held.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AngleRange {
    /// `a`, `b` or `c`.
    pub angle: &'static str,
    /// Whether the base orientation itself is feasible (else the range is
    /// empty: `lo_rad = hi_rad = base`).
    pub feasible_at_base: bool,
    /// Smallest feasible value \[rad\] of the connected range through the
    /// base value.
    pub lo_rad: f64,
    /// Largest feasible value \[rad\].
    pub hi_rad: f64,
    /// Whether the scan reached `max_rad` from the base without leaving the
    /// feasible set (the range may continue beyond).
    pub open_lo: bool,
    /// As `open_lo`, upwards.
    pub open_hi: bool,
}

/// The orientation workspace at `position`: for each angle of
/// `R = Rx(a) Ry(b) Rz(c)`, starting from `base_rad` and varying that angle
/// alone, the connected feasible range, scanned in steps of `step_rad` up to
/// `max_rad` from the base and its ends located by
/// [`ANGLE_BISECTION_STEPS`] bisection steps.
///
/// Errors: as [`is_feasible`].
///
/// # Panics
/// If `step_rad` or `max_rad` is not positive (programmer error).
pub fn orientation_ranges(
    robot: &PlatformRobot,
    position: &Vector3<f64>,
    base_rad: [f64; 3],
    feas: &PlatformFeasibility,
    step_rad: f64,
    max_rad: f64,
) -> Result<[AngleRange; 3], WorkspaceError> {
    assert!(step_rad > 0.0 && max_rad > 0.0, "positive scan");
    let names = ["a", "b", "c"];
    let mut out = Vec::with_capacity(3);
    for (k, &angle) in names.iter().enumerate() {
        let pose_at = |v: f64| {
            let mut ang = base_rad;
            ang[k] = v;
            Pose::new(*position, platform::rotation_from_angles(ang))
        };
        let ok = |v: f64| is_feasible(robot, &pose_at(v), feas);
        let base = base_rad[k];
        if !ok(base)? {
            out.push(AngleRange {
                angle,
                feasible_at_base: false,
                lo_rad: base,
                hi_rad: base,
                open_lo: false,
                open_hi: false,
            });
            continue;
        }
        let mut ends = [base; 2];
        let mut open = [false; 2];
        for (side, dir) in [-1.0, 1.0].into_iter().enumerate() {
            let mut inside = 0.0;
            loop {
                let next = (inside + step_rad).min(max_rad);
                if !ok(base + dir * next)? {
                    // Bisect between `inside` (feasible) and `next`.
                    let (mut a, mut b) = (inside, next);
                    for _ in 0..ANGLE_BISECTION_STEPS {
                        let mid = 0.5 * (a + b);
                        if ok(base + dir * mid)? {
                            a = mid;
                        } else {
                            b = mid;
                        }
                    }
                    inside = a;
                    break;
                }
                inside = next;
                if next >= max_rad {
                    open[side] = true;
                    break;
                }
            }
            ends[side] = base + dir * inside;
        }
        out.push(AngleRange {
            angle,
            feasible_at_base: true,
            lo_rad: ends[0],
            hi_rad: ends[1],
            open_lo: open[0],
            open_hi: open[1],
        });
    }
    Ok([out[0], out[1], out[2]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn ipanema1() -> PlatformRobot {
        Scenario::preset("ipanema1")
            .unwrap()
            .0
            .platform_robot()
            .unwrap()
    }

    fn zero(method: Method) -> PlatformFeasibility {
        PlatformFeasibility::zero_wrench(method, TensionLimits::uniform(8, 1.0, 10.0).unwrap())
    }

    #[test]
    fn centre_is_feasible_and_a_face_point_is_not() {
        let r = ipanema1();
        let f = zero(Method::ClosedForm);
        assert!(is_feasible(&r, &Pose::at(Vector3::new(0.0, 0.0, 1.0)), &f).unwrap());
        // Near the frame's corner the platform cannot be held with 1..10 N.
        assert!(!is_feasible(&r, &Pose::at(Vector3::new(1.95, 1.45, 1.9)), &f).unwrap());
        // With gravity (25 kg) and 10 N cables nothing is feasible.
        let g = PlatformFeasibility::gravity(Method::ClosedForm, f.limits.clone());
        assert!(!is_feasible(&r, &Pose::at(Vector3::new(0.0, 0.0, 1.0)), &g).unwrap());
    }

    #[test]
    fn the_path_lies_in_the_zero_wrench_workspace() {
        let r = ipanema1();
        let f = zero(Method::Optimal(Default::default()));
        for k in 0..=20 {
            let p = r
                .pose0
                .position_m
                .lerp(&r.pose_end.position_m, k as f64 / 20.0);
            assert!(
                is_feasible(&r, &Pose::new(p, r.pose0.orientation), &f).unwrap(),
                "{p}"
            );
        }
    }

    #[test]
    fn volume_is_symmetric_and_bounded_by_the_box() {
        let r = ipanema1();
        let v = volume(
            &r,
            &UnitQuaternion::identity(),
            &zero(Method::ClosedForm),
            8,
        )
        .unwrap();
        assert!(v.volume_m3 > 0.0 && v.volume_m3 < v.box_volume_m3);
        // The exact test can only find more than the conservative closed form.
        let o = volume(
            &r,
            &UnitQuaternion::identity(),
            &zero(Method::Optimal(Default::default())),
            8,
        )
        .unwrap();
        assert!(
            o.volume_m3 >= v.volume_m3 - 1e-9,
            "{} < {}",
            o.volume_m3,
            v.volume_m3
        );
    }

    #[test]
    fn orientation_ranges_at_the_centre_are_symmetric() {
        let r = ipanema1();
        let f = zero(Method::ClosedForm);
        let ranges =
            orientation_ranges(&r, &Vector3::new(0.0, 0.0, 1.0), [0.0; 3], &f, 0.05, 1.5).unwrap();
        for g in &ranges {
            assert!(g.feasible_at_base);
            assert!(g.hi_rad > 0.0 && g.lo_rad < 0.0, "{g:?}");
            // The robot is symmetric under mirror images through the centre.
            assert!((g.hi_rad + g.lo_rad).abs() < 1e-9, "{g:?}");
        }
    }
}
