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
use crate::workspace::{self, HullSpec, WorkspaceError, WorkspaceHull, WorkspaceVolume};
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

    /// The test of a set of external wrench vertices `external` \[N, N m\]
    /// (about the reference point; none: `{0}`) and of bounded translational
    /// accelerations `|a_x|, |a_y|, |a_z| <= a_max` \[m/s^2\] at the constant
    /// orientation `q` with zero angular velocity (none: `{0}`): every
    /// `w_j + w_a`, with the d'Alembert wrench of each corner `a_c`,
    /// `w_a = -[m a_c; (R c) x m a_c]` (`c` the centre of mass), must be
    /// balanced together with gravity (if set). With neither, `self` is
    /// unchanged.
    pub fn with_wrench_set(
        mut self,
        external: &[Twist],
        body: &platform::Platform,
        q: &UnitQuaternion<f64>,
        a_max_m_per_s2: Option<f64>,
    ) -> Self {
        let accel: Vec<Twist> = match a_max_m_per_s2 {
            Some(a) if a > 0.0 => {
                let lever = q * body.com_m();
                crate::workspace::FeasibilitySpec::box_corners(
                    Vector3::repeat(-a),
                    Vector3::repeat(a),
                )
                .into_iter()
                .map(|ac| {
                    let f = -body.mass_kg() * ac;
                    let m = lever.cross(&f);
                    Twist::new(f.x, f.y, f.z, m.x, m.y, m.z)
                })
                .collect()
            }
            _ => Vec::new(),
        };
        if external.is_empty() && accel.is_empty() {
            return self;
        }
        let external: Vec<Twist> = if external.is_empty() {
            vec![Twist::zeros()]
        } else {
            external.to_vec()
        };
        let accel = if accel.is_empty() {
            vec![Twist::zeros()]
        } else {
            accel
        };
        let base = if self.wrenches.is_empty() {
            vec![Twist::zeros()]
        } else {
            std::mem::take(&mut self.wrenches)
        };
        for b in &base {
            for w in &external {
                for a in &accel {
                    self.wrenches.push(b + w + a);
                }
            }
        }
        self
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
        match tension::distribute_or_fallback(&a, &big_w, &feas.limits, &feas.method) {
            Ok(d) if d.feasible => {}
            Ok(_) | Err(TensionError::RankDeficient { .. } | TensionError::Singular { .. }) => {
                return Ok(false)
            }
            Err(e) => return Err(e.into()),
        }
    }
    Ok(true)
}

/// The metrics `which` ([`crate::metrics`]) at `pose`: the capacity
/// margin of every wrench of `feas` (the least), and the tension factor and
/// stiffness of the distribution of the first one; `ea_n` \[N\] is the
/// cables' axial stiffness `EA`.
///
/// Errors: as [`is_feasible`], or a metric's.
pub fn pose_metrics(
    robot: &PlatformRobot,
    pose: &Pose,
    feas: &PlatformFeasibility,
    which: &[crate::metrics::Metric],
    ea_n: f64,
) -> Result<crate::metrics::PoseMetrics, WorkspaceError> {
    let geometry = &robot.kin.geometry;
    let a = platform::jacobian(geometry, pose);
    let g = if feas.gravity {
        robot.gravity_wrench(pose)
    } else {
        Twist::zeros()
    };
    let wrenches: Vec<Twist> = if feas.wrenches.is_empty() {
        vec![-g]
    } else {
        feas.wrenches.iter().map(|w| -(w + g)).collect()
    };
    let d = tension::distribute_or_fallback(&a, &wrenches[0], &feas.limits, &feas.method);
    workspace::metrics_at(which, &a, &wrenches, d, &feas.limits, geometry, pose, ea_n)
}

/// The orientations a position must be feasible at (WireX's orientation
/// workspaces).
#[derive(Debug, Clone, PartialEq)]
pub enum OrientationSet {
    /// One fixed orientation: the constant orientation workspace.
    Constant(UnitQuaternion<f64>),
    /// Every orientation of the set must be feasible: the total orientation
    /// workspace.
    Total(Vec<UnitQuaternion<f64>>),
    /// At least one orientation of the set must be feasible: the inclusion
    /// orientation workspace.
    Inclusion(Vec<UnitQuaternion<f64>>),
}

impl OrientationSet {
    /// `constant`, `total` or `inclusion`.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Constant(_) => "constant",
            Self::Total(_) => "total",
            Self::Inclusion(_) => "inclusion",
        }
    }

    /// Number of orientations tested per position.
    pub fn len(&self) -> usize {
        match self {
            Self::Constant(_) => 1,
            Self::Total(v) | Self::Inclusion(v) => v.len(),
        }
    }

    /// Whether the set holds no orientation (an empty total set holds at
    /// every position, an empty inclusion set at none).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Whether `position` \[m\] is feasible for the orientations of `set`
/// (all of them for [`OrientationSet::Total`], one for
/// [`OrientationSet::Inclusion`]), each judged by [`is_feasible`].
///
/// Errors: as [`is_feasible`].
pub fn is_feasible_for(
    robot: &PlatformRobot,
    position: &Vector3<f64>,
    set: &OrientationSet,
    feas: &PlatformFeasibility,
) -> Result<bool, WorkspaceError> {
    let ok = |q: &UnitQuaternion<f64>| is_feasible(robot, &Pose::new(*position, *q), feas);
    match set {
        OrientationSet::Constant(q) => ok(q),
        OrientationSet::Total(qs) => {
            for q in qs {
                if !ok(q)? {
                    return Ok(false);
                }
            }
            Ok(true)
        }
        OrientationSet::Inclusion(qs) => {
            for q in qs {
                if ok(q)? {
                    return Ok(true);
                }
            }
            Ok(false)
        }
    }
}

/// The hull ([`workspace::hull_of`]) of the positions feasible for the
/// orientations of `set` ([`is_feasible_for`]), not clipped to the frame.
///
/// Errors: as [`workspace::hull_of`].
pub fn hull(
    robot: &PlatformRobot,
    set: &OrientationSet,
    feas: &PlatformFeasibility,
    spec: &HullSpec,
) -> Result<WorkspaceHull, WorkspaceError> {
    workspace::hull_of(spec, |p| is_feasible_for(robot, p, set, feas))
}

/// The volume ([`workspace::volume_of`]) of the robot's box feasible for the
/// orientations of `set` ([`is_feasible_for`]).
///
/// Errors: as [`volume`].
pub fn volume_for(
    robot: &PlatformRobot,
    set: &OrientationSet,
    feas: &PlatformFeasibility,
    n_per_axis: usize,
) -> Result<WorkspaceVolume, WorkspaceError> {
    let g = &robot.kin.geometry;
    workspace::volume_of(
        g.lower(),
        g.extent(),
        n_per_axis,
        feas.method.as_str(),
        |p| is_feasible_for(robot, p, set, feas),
    )
}

/// Whether the cables hold `pose` in wrench closure
/// ([`tension::wrench_closure`]): every wrench can be balanced by positive
/// tensions, whatever the limits.
///
/// Errors: as [`tension::wrench_closure`].
pub fn is_wrench_closure(robot: &PlatformRobot, pose: &Pose) -> Result<bool, WorkspaceError> {
    let a = platform::jacobian(&robot.kin.geometry, pose);
    Ok(tension::wrench_closure(&a)?)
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
    volume_for(
        robot,
        &OrientationSet::Constant(*orientation),
        feas,
        n_per_axis,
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
