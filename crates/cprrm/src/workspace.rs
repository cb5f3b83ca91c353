//! Workspace feasibility: where the carrier can be held at all
//! (`model.md` sections 1, 3, 4 and 7).
//!
//! Two questions, both answered from the model without simulating:
//!
//! - [`map`] / [`map_with`]: on a grid over the workspace box, the static
//!   tension distribution for `-A^T T = W`, `W = m g e_z` (the wrench the
//!   cables must supply), whether it is feasible ([`FeasibilitySpec`]: a
//!   distribution method of [`tension`], per-cable limits and optional extra
//!   wrenches), and the motor voltages that hold the carrier at rest, eq. (42)
//!   with `thetadot = thetaddot = 0`: `u_i = S_v,i M_i`.
//! - [`volume`]: the wrench-feasible volume of the box (`model.md` section
//!   10), from a grid refined at the boundary by bisection.
//! - [`path_feasibility`]: along the reference trajectory, the static or
//!   dynamic tensions, and the stretches of the path where some cable would
//!   have to push, with their ends located by bisection.
//!
//! A rigid, bilateral model lets a cable push; a real cable goes slack. The
//! case study starts in such a region: at `(0.1, 0.1, -0.3)` m cable 3 would
//! need `T3 = -0.669` N.

use crate::dynamics::{DynamicsError, Formulation};
use crate::geometry::{CableVector, Geometry, GeometryError};
use crate::kinematics::{Kinematics, KinematicsError};
use crate::sim::{Model, ReferenceSolver};
use crate::tension::{self, Method, Objective, TensionError, TensionLimits};
use crate::trajectory::Reference;
use crate::winch::WinchState;
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;

/// Largest number of grid points [`map`] accepts.
pub const MAX_GRID_POINTS: u128 = 100_000_000;

/// Time tolerance \[s\] of the bisection that locates the ends of an
/// infeasible stretch.
pub const STRETCH_TIME_TOLERANCE_S: f64 = 1e-9;

/// Errors of the workspace analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WorkspaceError {
    /// A grid axis has fewer than two points.
    #[error("resolution must be >= 2 per axis, got {value} ({axis})")]
    Resolution {
        /// Axis name (`nx`, `ny`, `nz`).
        axis: &'static str,
        /// The value given.
        value: usize,
    },
    /// The grid has more than [`MAX_GRID_POINTS`] points.
    #[error("grid of {nx} x {ny} x {nz} = {count} points exceeds the limit of {max} points")]
    TooManyPoints {
        /// Points along x.
        nx: usize,
        /// Points along y.
        ny: usize,
        /// Points along z.
        nz: usize,
        /// Their product.
        count: u128,
        /// The limit ([`MAX_GRID_POINTS`]).
        max: u128,
    },
    /// Too few samples along the path.
    #[error("path samples must be >= 2, got {0}")]
    Samples(usize),
    /// The cable Jacobian `A` is singular (the carrier on a hanging point or
    /// on the cable plane `z = 0`).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The reference path leaves the box or the drums' range (dynamic mode).
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// The torque map failed along the reference (the literal eq. (41) map
    /// can be singular; `model.md` section 7).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The tension distribution failed (e.g. [`Method::Unique`] for `n != 3`
    /// cables, limits not one per cable, or a solver failure).
    #[error(transparent)]
    Tension(#[from] TensionError),
    /// A workspace metric failed ([`crate::metrics`]).
    #[error(transparent)]
    Metric(#[from] crate::metrics::MetricError),
    /// A setting of the hull method is out of range.
    #[error("{key} = {value}: {why}")]
    HullSetting {
        /// The option (`--hull-depth`, `--hull-center`, ...).
        key: &'static str,
        /// The value given.
        value: f64,
        /// The rule it breaks.
        why: String,
    },
    /// The hull's centre is not in the feasible set, so no ray starts inside.
    #[error("--hull-center ({}, {}, {}) m is not feasible: the hull's rays must start inside the workspace (try a point that `cprrm pose` finds feasible)", .center[0], .center[1], .center[2])]
    HullCenter {
        /// The centre \[m\].
        center: [f64; 3],
    },
}

/// Upper tension limit \[N\] that stands for "no upper limit" in
/// [`FeasibilitySpec::positive`] (the limits must be finite).
pub const UNBOUNDED_TENSION_N: f64 = 1e9;

/// Where [`volume`] probes an end half-cell: at this fraction of the cell
/// size from the box face (the faces themselves can be singular).
pub const FACE_PROBE: f64 = 1e-6;

/// Bisection steps of [`volume`] on each cell-pair segment whose ends differ
/// in feasibility (locates the switch to `dx / 2^30`).
pub const VOLUME_BISECTION_STEPS: usize = 30;

/// How a carrier position is judged wrench-feasible (`model.md` section 10).
///
/// A point is feasible when [`tension::distribute`] with `method` and
/// `limits` returns a feasible distribution for the gravity wrench
/// `W_g = m g e_z` \[N\] and, in addition, for every `W_g + w_e` with `w_e`
/// in `extra_wrenches` (a failure of the optimal method's solver counts as
/// infeasible unless the improved closed form is feasible). With the corners of a box of extra forces this is
/// the box's wrench-feasibility: for the closed and convex feasible wrench
/// set of a point, all corners feasible means the whole box is.
#[derive(Debug, Clone, PartialEq)]
pub struct FeasibilitySpec {
    /// The distribution method.
    pub method: Method,
    /// Per-cable tension limits \[N\], one per cable.
    pub limits: TensionLimits,
    /// Extra forces \[N\] added to the gravity wrench, e.g. the corners of a
    /// box of disturbance forces ([`FeasibilitySpec::box_corners`]); empty
    /// for gravity only.
    pub extra_wrenches: Vec<Vector3<f64>>,
}

impl FeasibilitySpec {
    /// Gravity only, with `method` and `limits`.
    pub fn new(method: Method, limits: TensionLimits) -> Self {
        Self {
            method,
            limits,
            extra_wrenches: Vec::new(),
        }
    }

    /// The classic "all cables pull" test for `n` cables: limits
    /// `0 ..= `[`UNBOUNDED_TENSION_N`] \[N\], gravity only, with
    /// [`Method::Unique`] for `n = 3` (the one solution; feasible iff all
    /// `T_i >= 0`) and [`Method::Optimal`] with [`Objective::MinMax`]
    /// otherwise (feasible iff some equilibrium has all `T_i >= 0`).
    ///
    /// # Panics
    /// Never for valid `n` (the limits are valid by construction).
    pub fn positive(n: usize) -> Self {
        let limits =
            TensionLimits::uniform(n, 0.0, UNBOUNDED_TENSION_N).expect("0 <= 1e9 is valid");
        let method = if n == 3 {
            Method::Unique
        } else {
            Method::Optimal(Objective::MinMax)
        };
        Self::new(method, limits)
    }

    /// The test of a set of external wrenches and of bounded accelerations
    /// (a dynamic-feasible workspace): for every vertex `w_j` \[N\] of
    /// `external_n` (forces on the carrier from outside; none: `{0}`) and
    /// every corner `a_c` of the box `|a_x|, |a_y|, |a_z| <= a_max` \[m/s^2\]
    /// (none: `{0}`), the cables must supply `W_g - w_j + m a_c` (d'Alembert:
    /// `-A^T T = m (a + g e_z) - w`), the Minkowski sum of the two vertex
    /// sets added to [`FeasibilitySpec::extra_wrenches`]. The feasible set
    /// of wrenches is convex, so the vertices stand for the whole polytope.
    /// With neither, `self` is unchanged.
    pub fn with_wrench_set(
        mut self,
        external_n: &[Vector3<f64>],
        mass_kg: f64,
        a_max_m_per_s2: Option<f64>,
    ) -> Self {
        let accel: Vec<Vector3<f64>> = match a_max_m_per_s2 {
            Some(a) if a > 0.0 => {
                let m = mass_kg * a;
                Self::box_corners(Vector3::repeat(-m), Vector3::repeat(m))
            }
            _ => vec![Vector3::zeros()],
        };
        let external: Vec<Vector3<f64>> = if external_n.is_empty() {
            vec![Vector3::zeros()]
        } else {
            external_n.to_vec()
        };
        if external.len() == 1 && accel.len() == 1 && external[0] == accel[0] {
            return self;
        }
        for w in &external {
            for m_a in &accel {
                self.extra_wrenches.push(m_a - w);
            }
        }
        self
    }

    /// The 8 corners \[N\] of the box of forces `lo ..= hi` (component-wise),
    /// in the order `x` fastest, then `y`, then `z`.
    pub fn box_corners(lo: Vector3<f64>, hi: Vector3<f64>) -> Vec<Vector3<f64>> {
        (0..8)
            .map(|c| {
                Vector3::new(
                    if c & 1 == 0 { lo.x } else { hi.x },
                    if c & 2 == 0 { lo.y } else { hi.y },
                    if c & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect()
    }
}

/// Grid resolution: points per axis over the workspace box.
///
/// The points are cell centres: axis `x` is cut into `nx` equal cells and
/// sampled at `x_i = (i + 1/2) d / nx`, so no point lies on a box face or on
/// the cable plane `z = 0`, where `A` is singular. Likewise
/// `y_j = (j + 1/2) s / ny` and `z_k = -v + (k + 1/2) v / nz` (ascending).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct GridSpec {
    /// Points along x (>= 2).
    pub nx: usize,
    /// Points along y (>= 2).
    pub ny: usize,
    /// Points along z (>= 2).
    pub nz: usize,
}

impl GridSpec {
    /// The same resolution `n` on every axis.
    pub fn uniform(n: usize) -> Self {
        Self {
            nx: n,
            ny: n,
            nz: n,
        }
    }

    /// Check the resolution and return the number of points.
    pub fn validate(&self) -> Result<usize, WorkspaceError> {
        for (axis, value) in [("nx", self.nx), ("ny", self.ny), ("nz", self.nz)] {
            if value < 2 {
                return Err(WorkspaceError::Resolution { axis, value });
            }
        }
        // Saturates (at u128::MAX) only for absurd sizes near usize::MAX.
        let count = (self.nx as u128)
            .saturating_mul(self.ny as u128)
            .saturating_mul(self.nz as u128);
        if count > MAX_GRID_POINTS {
            return Err(WorkspaceError::TooManyPoints {
                nx: self.nx,
                ny: self.ny,
                nz: self.nz,
                count,
                max: MAX_GRID_POINTS,
            });
        }
        // count <= 1e8 fits in usize on every supported target.
        Ok(count as usize)
    }
}

/// The analysis of one carrier position. Index `i` is cable/winch `i+1`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointResult {
    /// Carrier position \[m\].
    pub p: [f64; 3],
    /// Static tensions \[N\] of the distribution for the gravity wrench,
    /// `-A^T T = m g e_z` (for [`Method::Unique`] the one solution; negative:
    /// the cable would have to push).
    pub tensions: Vec<f64>,
    /// `min_i T_i` \[N\].
    pub min_tension_n: f64,
    /// Distance \[N\] of the gravity distribution to the nearest tension
    /// limit, `min_i min(T_i - lo_i, hi_i - T_i)` (negative: outside).
    pub margin_n: f64,
    /// Whether the point is wrench-feasible ([`FeasibilitySpec`]); with
    /// [`FeasibilitySpec::positive`] and 3 cables: all `T_i >= 0`.
    pub feasible: bool,
    /// Motor voltages \[V\] that hold the carrier at rest, `u_i = S_v,i M_i`;
    /// `None` when the inverse kinematics fails (a drum does not hold, or
    /// has paid out, the cable this point needs).
    pub hold_voltage_v: Option<Vec<f64>>,
    /// `rated - max_i |u_i|` \[V\]; `None` with `hold_voltage_v`.
    pub voltage_margin_v: Option<f64>,
    /// Whether the point can be held: statically feasible, reachable by the
    /// drums, and within the rated voltage (`voltage_margin_v >= 0`).
    pub holdable: bool,
}

/// Feasibility map over the workspace box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkspaceMap {
    /// The grid.
    pub spec: GridSpec,
    /// The frame and the box that was sampled.
    #[serde(skip)]
    pub geometry: Geometry,
    /// Rated voltage \[V\] the margins refer to.
    pub rated_voltage_v: f64,
    /// x coordinates \[m\], ascending.
    pub xs: Vec<f64>,
    /// y coordinates \[m\], ascending.
    pub ys: Vec<f64>,
    /// z coordinates \[m\], ascending (from the bottom `-v` up to the top).
    pub zs: Vec<f64>,
    /// One result per point, index `ix + nx (iy + ny iz)`.
    pub points: Vec<PointResult>,
    /// Name of the distribution method ([`Method::as_str`]).
    pub method: &'static str,
    /// Tension limits `(lo, hi)` \[N\] per cable.
    pub tension_limits: Vec<(f64, f64)>,
    /// Fraction of feasible points; for this uniform grid it estimates the
    /// feasible fraction of the box volume (see [`volume`] for a refined one).
    pub feasible_fraction: f64,
    /// Fraction of points that are [`PointResult::holdable`].
    pub holdable_fraction: f64,
}

/// A grid axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Axis {
    /// x (length `d`).
    X,
    /// y (width `s`).
    Y,
    /// z (height `v`, negative inside the box).
    Z,
}

/// A per-point quantity to slice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Field {
    /// `min_i T_i` \[N\].
    MinTension,
    /// Tension of one cable, 0-based \[N\].
    Tension(usize),
    /// Hold-voltage margin `rated - max |u|` \[V\] (`None` where IK fails).
    VoltageMargin,
    /// Hold voltage of one motor, 0-based \[V\] (`None` where IK fails).
    HoldVoltage(usize),
}

impl Field {
    fn of(self, r: &PointResult) -> Option<f64> {
        match self {
            Field::MinTension => Some(r.min_tension_n),
            Field::Tension(i) => Some(r.tensions[i]),
            Field::VoltageMargin => r.voltage_margin_v,
            Field::HoldVoltage(i) => r.hold_voltage_v.as_ref().map(|u| u[i]),
        }
    }
}

/// A plane of the map, normal to `axis` at `level`.
///
/// The in-plane axes are the two remaining ones in x, y, z order: a z slice
/// has `us = xs`, `vs = ys`; a y slice `us = xs`, `vs = zs`; an x slice
/// `us = ys`, `vs = zs`. `values[iv][iu]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Slice {
    /// The normal axis.
    pub axis: Axis,
    /// Index along the normal axis.
    pub index: usize,
    /// Coordinate of the plane \[m\].
    pub level: f64,
    /// Coordinates of the first in-plane axis \[m\].
    pub us: Vec<f64>,
    /// Coordinates of the second in-plane axis \[m\].
    pub vs: Vec<f64>,
    /// The field, `values[iv][iu]`.
    pub values: Vec<Vec<Option<f64>>>,
}

impl WorkspaceMap {
    /// Flat index of grid point `(ix, iy, iz)`.
    pub fn index(&self, ix: usize, iy: usize, iz: usize) -> usize {
        ix + self.spec.nx * (iy + self.spec.ny * iz)
    }

    /// The result at grid point `(ix, iy, iz)`.
    ///
    /// # Panics
    /// If an index is out of range.
    pub fn at(&self, ix: usize, iy: usize, iz: usize) -> &PointResult {
        assert!(
            ix < self.spec.nx && iy < self.spec.ny && iz < self.spec.nz,
            "grid index ({ix}, {iy}, {iz}) out of range {:?}",
            self.spec
        );
        &self.points[self.index(ix, iy, iz)]
    }

    /// Coordinates \[m\] along `axis`.
    pub fn coords(&self, axis: Axis) -> &[f64] {
        match axis {
            Axis::X => &self.xs,
            Axis::Y => &self.ys,
            Axis::Z => &self.zs,
        }
    }

    /// Index of the grid coordinate along `axis` nearest to `value` \[m\].
    pub fn nearest(&self, axis: Axis, value: f64) -> usize {
        let c = self.coords(axis);
        (0..c.len())
            .min_by(|&a, &b| (c[a] - value).abs().total_cmp(&(c[b] - value).abs()))
            .expect("a validated grid has >= 2 points per axis")
    }

    /// The plane normal to `axis` at grid index `index`, for `field`.
    ///
    /// # Panics
    /// If `index` is out of range along `axis`, or a cable index in `field`
    /// is not 0-2.
    pub fn slice(&self, axis: Axis, index: usize, field: Field) -> Slice {
        let level = self.coords(axis)[index];
        let (ua, va) = match axis {
            Axis::X => (Axis::Y, Axis::Z),
            Axis::Y => (Axis::X, Axis::Z),
            Axis::Z => (Axis::X, Axis::Y),
        };
        let (us, vs) = (self.coords(ua).to_vec(), self.coords(va).to_vec());
        let values = (0..vs.len())
            .map(|iv| {
                (0..us.len())
                    .map(|iu| {
                        let r = match axis {
                            Axis::X => self.at(index, iu, iv),
                            Axis::Y => self.at(iu, index, iv),
                            Axis::Z => self.at(iu, iv, index),
                        };
                        field.of(r)
                    })
                    .collect()
            })
            .collect();
        Slice {
            axis,
            index,
            level,
            us,
            vs,
            values,
        }
    }

    /// The feasible grid points on the boundary of the feasible set
    /// ([`grid_boundary`]), as coordinates \[m\].
    pub fn boundary_points(&self) -> Vec<[f64; 3]> {
        let feasible: Vec<bool> = self.points.iter().map(|r| r.feasible).collect();
        grid_boundary(&self.spec, &feasible)
            .into_iter()
            .map(|i| self.points[i].p)
            .collect()
    }

    /// Minimum tension \[N\] on the horizontal plane `iz`, `[iy][ix]`.
    pub fn slice_z(&self, iz: usize) -> Vec<Vec<f64>> {
        min_tension_grid(self.slice(Axis::Z, iz, Field::MinTension))
    }

    /// Minimum tension \[N\] on the vertical plane `iy`, `[iz][ix]`.
    pub fn slice_y(&self, iy: usize) -> Vec<Vec<f64>> {
        min_tension_grid(self.slice(Axis::Y, iy, Field::MinTension))
    }
}

/// The boundary of a feasible set sampled on a grid: the flat indices
/// (`ix + nx (iy + ny iz)`, ascending) of the feasible points with an
/// infeasible neighbour along x, y or z, or on the grid's outer layer (where
/// the box clips the set). An empty set has no boundary; a full grid's is
/// its outer layer, `nx ny nz - (nx - 2)(ny - 2)(nz - 2)` points.
///
/// # Panics
/// If `feasible` does not have one flag per grid point.
pub fn grid_boundary(spec: &GridSpec, feasible: &[bool]) -> Vec<usize> {
    let (nx, ny, nz) = (spec.nx, spec.ny, spec.nz);
    assert_eq!(
        feasible.len(),
        nx * ny * nz,
        "one feasibility flag per grid point"
    );
    let at = |ix: usize, iy: usize, iz: usize| feasible[ix + nx * (iy + ny * iz)];
    let mut out = Vec::new();
    for iz in 0..nz {
        for iy in 0..ny {
            for ix in 0..nx {
                if !at(ix, iy, iz) {
                    continue;
                }
                let outer =
                    ix == 0 || iy == 0 || iz == 0 || ix + 1 == nx || iy + 1 == ny || iz + 1 == nz;
                if outer
                    || !at(ix - 1, iy, iz)
                    || !at(ix + 1, iy, iz)
                    || !at(ix, iy - 1, iz)
                    || !at(ix, iy + 1, iz)
                    || !at(ix, iy, iz - 1)
                    || !at(ix, iy, iz + 1)
                {
                    out.push(ix + nx * (iy + ny * iz));
                }
            }
        }
    }
    out
}

fn min_tension_grid(s: Slice) -> Vec<Vec<f64>> {
    s.values
        .into_iter()
        .map(|row| {
            row.into_iter()
                .map(|v| v.expect("the minimum tension is always defined"))
                .collect()
        })
        .collect()
}

/// `m g e_z` \[N\]: the force the cables must exert on the carrier at rest.
pub fn gravity_force(model: &Model) -> Vector3<f64> {
    let c = &model.dynamics.carrier;
    Vector3::new(0.0, 0.0, c.mass_kg * c.gravity_m_per_s2)
}

/// Winch load torques [N m] that hold the carrier at rest with tensions `t`.
///
/// Virtual work gives `M_i = B_i T_i` ([`Formulation::Exact`]: `B = R`;
/// [`Formulation::PaperVw`]: `B = R + theta R' + lw'`). The literal eq. (41)
/// map ([`Formulation::Paper`]) at rest has `thetadot = 0`, so `E = 0` and
/// its `E_d P_d^-1` term is dropped; it reduces to `N = J_M` and
/// `M_i = R_i T_i`.
fn hold_torques(
    formulation: Formulation,
    kin: &Kinematics,
    st: &[WinchState],
    t: &CableVector,
) -> CableVector {
    let arm = match formulation {
        Formulation::Paper => CableVector::from_fn(st.len(), |i, _| st[i].r),
        Formulation::Exact | Formulation::PaperVw => kin.b_all(st),
    };
    arm.component_mul(t)
}

/// Rated voltage minus the largest `|u_i|` \[V\].
fn margin(model: &Model, u: &[f64]) -> f64 {
    model.rated_voltage_v - u.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

/// Analyse one carrier position `p` \[m\] with
/// [`FeasibilitySpec::positive`]: static tensions and hold voltages.
///
/// Errors when `A` is singular at `p` (as [`WorkspaceError::Tension`]); a
/// failed inverse kinematics gives `hold_voltage_v = None`.
pub fn evaluate(model: &Model, p: &Vector3<f64>) -> Result<PointResult, WorkspaceError> {
    evaluate_with(model, p, &FeasibilitySpec::positive(model.n_cables()))
}

/// The gravity distribution at `p` \[m\] and whether `p` is wrench-feasible
/// under `feas` (the gravity wrench and every extra wrench feasible).
fn distribution_at(
    model: &Model,
    p: &Vector3<f64>,
    feas: &FeasibilitySpec,
) -> Result<(tension::Distribution, bool), WorkspaceError> {
    let a = model.dynamics.kin.geometry.jacobian(p);
    let w = gravity_force(model);
    let d = distribute(&a, &w, feas)?;
    let mut feasible = d.feasible;
    for e in &feas.extra_wrenches {
        if !feasible {
            break;
        }
        feasible = distribute(&a, &(w + e), feas)?.feasible;
    }
    Ok((d, feasible))
}

/// [`tension::distribute_or_fallback`] with the method and limits of `feas`.
/// The metrics ([`crate::metrics::evaluate`]) of a pose of a task space of
/// dimension `K` with the tension distribution `d` of its required wrench;
/// where `A` is singular there is no distribution, and only the metrics
/// that need no tensions (capacity margin, condition number) are given.
#[allow(clippy::too_many_arguments)]
pub(crate) fn metrics_at<const K: usize>(
    which: &[crate::metrics::Metric],
    a: &tension::CableJacobian<K>,
    wrenches: &[nalgebra::SVector<f64, K>],
    d: Result<tension::Distribution, TensionError>,
    limits: &TensionLimits,
    geometry: &crate::geometry::Geometry,
    pose: &crate::platform::Pose,
    ea_n: f64,
) -> Result<crate::metrics::PoseMetrics, WorkspaceError> {
    use crate::metrics::Metric;
    let d = match d {
        Ok(d) => Some(d),
        Err(TensionError::RankDeficient { .. } | TensionError::Singular { .. }) => None,
        Err(e) => return Err(e.into()),
    };
    let tensions: Vec<f64> = d.as_ref().map_or_else(
        || vec![0.0; a.nrows()],
        |d| d.tensions.iter().copied().collect(),
    );
    let mut m =
        crate::metrics::evaluate(which, a, wrenches, &tensions, limits, geometry, pose, ea_n)?;
    if d.is_none() {
        // No distribution at a singular A: no tension factor, no stiffness.
        for (metric, v) in &mut m.values {
            if !matches!(metric, Metric::CapacityMargin | Metric::ConditionNumber) {
                *v = None;
            }
        }
    }
    Ok(m)
}

fn distribute(
    a: &tension::CableJacobian<3>,
    w: &Vector3<f64>,
    feas: &FeasibilitySpec,
) -> Result<tension::Distribution, TensionError> {
    tension::distribute_or_fallback(a, w, &feas.limits, &feas.method)
}

/// Whether `p` \[m\] is wrench-feasible under `feas`.
///
/// Errors: as [`evaluate_with`].
pub fn is_feasible(
    model: &Model,
    p: &Vector3<f64>,
    feas: &FeasibilitySpec,
) -> Result<bool, WorkspaceError> {
    Ok(distribution_at(model, p, feas)?.1)
}

/// Analyse one carrier position `p` \[m\]: the tension distribution of
/// `feas` for the gravity wrench, the wrench-feasibility and the hold
/// voltages of those tensions.
///
/// Errors when the distribution fails ([`WorkspaceError::Tension`]: a
/// singular or rank-deficient `A`, [`Method::Unique`] for `n != 3`, limits
/// not one per cable, a solver failure); a failed inverse kinematics gives
/// `hold_voltage_v = None`.
pub fn evaluate_with(
    model: &Model,
    p: &Vector3<f64>,
    feas: &FeasibilitySpec,
) -> Result<PointResult, WorkspaceError> {
    let dynamics = &model.dynamics;
    let kin = &dynamics.kin;
    let (d, feasible) = distribution_at(model, p, feas)?;
    let t = CableVector::from_column_slice(d.tensions.as_slice());
    let min_tension_n = t.min();
    let hold_voltage_v = kin
        .ik(p)
        .and_then(|theta| kin.eval_all(theta.as_slice()))
        .ok()
        .map(|st| {
            let m = hold_torques(dynamics.formulation, kin, &st, &t);
            let c = dynamics.coefficients();
            (0..kin.n()).map(|i| c[i].s_v * m[i]).collect::<Vec<f64>>()
        });
    let voltage_margin_v = hold_voltage_v.as_ref().map(|u| margin(model, u));
    Ok(PointResult {
        p: [p.x, p.y, p.z],
        tensions: t.iter().copied().collect(),
        min_tension_n,
        margin_n: d.margin_n,
        feasible,
        hold_voltage_v,
        voltage_margin_v,
        holdable: feasible && voltage_margin_v.is_some_and(|m| m >= 0.0),
    })
}

/// The metrics `which` ([`crate::metrics`]) at the carrier position `p`
/// \[m\]: the capacity margin of the gravity wrench and of every extra
/// wrench of `feas` (the least), and the tension factor and stiffness of
/// the distribution of `feas` for gravity; `ea_n` \[N\] is the cables'
/// axial stiffness `EA`.
///
/// Errors: as [`evaluate_with`], or a metric's ([`crate::metrics::evaluate`]).
pub fn point_metrics(
    model: &Model,
    p: &Vector3<f64>,
    feas: &FeasibilitySpec,
    which: &[crate::metrics::Metric],
    ea_n: f64,
) -> Result<crate::metrics::PoseMetrics, WorkspaceError> {
    let geometry = &model.dynamics.kin.geometry;
    let a = geometry.jacobian(p);
    let w = gravity_force(model);
    let wrenches: Vec<Vector3<f64>> = std::iter::once(w)
        .chain(feas.extra_wrenches.iter().map(|e| w + e))
        .collect();
    let pose = crate::platform::Pose::new(*p, nalgebra::UnitQuaternion::identity());
    metrics_at(
        which,
        &a,
        &wrenches,
        distribute(&a, &w, feas),
        &feas.limits,
        geometry,
        &pose,
        ea_n,
    )
}

/// Cell-centre coordinates of `n` cells over `[lo, lo + len]`.
fn cell_centres(lo: f64, len: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (i as f64 + 0.5) * len / n as f64)
        .collect()
}

/// Feasibility map of the whole box on the grid `spec` (see [`GridSpec`] for
/// the point placement) with [`FeasibilitySpec::positive`]: for 3 cables the
/// unique static tensions, feasible when all are `>= 0`.
pub fn map(model: &Model, spec: &GridSpec) -> Result<WorkspaceMap, WorkspaceError> {
    map_with(model, spec, &FeasibilitySpec::positive(model.n_cables()))
}

/// Feasibility map of the whole box on the grid `spec` (see [`GridSpec`] for
/// the point placement), every point judged by `feas` ([`evaluate_with`]).
/// The points are evaluated in parallel; the order of
/// [`WorkspaceMap::points`] is deterministic.
pub fn map_with(
    model: &Model,
    spec: &GridSpec,
    feas: &FeasibilitySpec,
) -> Result<WorkspaceMap, WorkspaceError> {
    let count = spec.validate()?;
    let geometry = model.dynamics.kin.geometry.clone();
    let (xs, ys, zs) = grid_axes(&geometry, spec);
    let points = (0..count)
        .into_par_iter()
        .map(|idx| {
            let ix = idx % spec.nx;
            let iy = (idx / spec.nx) % spec.ny;
            let iz = idx / (spec.nx * spec.ny);
            evaluate_with(model, &Vector3::new(xs[ix], ys[iy], zs[iz]), feas)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let fraction = |pred: fn(&PointResult) -> bool| {
        points.iter().filter(|r| pred(r)).count() as f64 / count as f64
    };
    let feasible_fraction = fraction(|r| r.feasible);
    let holdable_fraction = fraction(|r| r.holdable);
    let tension_limits = (0..feas.limits.len())
        .map(|i| (feas.limits.lo()[i], feas.limits.hi()[i]))
        .collect();
    Ok(WorkspaceMap {
        spec: *spec,
        geometry,
        rated_voltage_v: model.rated_voltage_v,
        xs,
        ys,
        zs,
        points,
        method: feas.method.as_str(),
        tension_limits,
        feasible_fraction,
        holdable_fraction,
    })
}

/// The coordinates \[m\] of the grid `spec` over `geometry`'s box: the
/// cell centres `lo + (i + 1/2) extent / n` along x, y and z (the points of
/// [`map_with`]).
pub fn grid_axes(geometry: &Geometry, spec: &GridSpec) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (lo, ext) = (geometry.lower(), geometry.extent());
    (
        cell_centres(lo.x, ext.x, spec.nx),
        cell_centres(lo.y, ext.y, spec.ny),
        cell_centres(lo.z, ext.z, spec.nz),
    )
}

/// The wrench-feasible volume of the workspace box ([`volume`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkspaceVolume {
    /// Wrench-feasible volume \[m^3\] (see [`volume`]).
    pub volume_m3: f64,
    /// The estimates \[m^3\] refined along x only, y only and z only (see
    /// [`volume`]).
    pub estimates_m3: [f64; 3],
    /// Volume of the workspace box \[m^3\].
    pub box_volume_m3: f64,
    /// `volume_m3 / box_volume_m3`, in \[0, 1\].
    pub fraction: f64,
    /// Cells per axis of the grid.
    pub n_per_axis: usize,
    /// Number of cells, `n_per_axis^3`.
    pub cells: usize,
    /// Number of feasible cell centres.
    pub feasible_cells: usize,
    /// Number of neighbouring cell-centre pairs (along x, y and z) whose
    /// feasibility differs (each located by bisection).
    pub switches: usize,
    /// Name of the distribution method ([`Method::as_str`]).
    pub method: &'static str,
    /// Feasibility evaluations made (centres, face probes, bisections).
    pub evaluations: usize,
    /// The feasible cell centres on the boundary of the feasible set
    /// ([`grid_boundary`]) \[m\], for a picture of it; not serialised.
    #[serde(skip)]
    pub boundary_m: Vec<[f64; 3]>,
}

/// The wrench-feasible volume \[m^3\] of the workspace box under `feas`, on
/// the grid [`GridSpec::uniform`]`(n_per_axis)` of cells `dx x dy x dz`,
/// refined at the boundary by bisection.
///
/// Precisely:
///
/// 1. The feasibility of every cell centre is evaluated.
/// 2. For each axis (say x) and each row of centres `x_0 < ... < x_{n-1}`
///    along it, the switch in each gap is located by
///    [`VOLUME_BISECTION_STEPS`] bisection steps: in every segment
///    `[x_i, x_{i+1}]` whose ends differ, and in each end half-cell
///    (`[lo_x, x_0]`, `[x_{n-1}, hi_x]`) whose probe at [`FACE_PROBE`]` dx`
///    from the face differs from its centre (a probe that cannot be evaluated,
///    e.g. a singular `A` on the face, counts as agreeing). At most one switch
///    per gap is assumed.
/// 3. Cell `i` of the row, `[x_i - dx/2, x_i + dx/2]`, then has the 1-D
///    feasible fraction `f_x` along x: its length on the centre's side of the
///    switches of its two half-cells, over `dx` (for an infeasible centre,
///    one minus that).
/// 4. With `f_x, f_y, f_z` of each cell, the cell counts as
///    `min(f_x, f_y, f_z)` when its centre is feasible and
///    `max(f_x, f_y, f_z)` when it is not: a planar boundary crossing the
///    cell is located by the rows normal to it, while the other two axes'
///    rows, parallel to it, see no switch (`f = 1` or `0`). So a flat
///    boundary is resolved to the bisection tolerance whatever its
///    orientation, and a curved one to second order in the cell size.
///
/// `volume = dx dy dz sum_cells (min or max)`. Without any switch this is
/// exactly the number of feasible centres times `dx dy dz`.
/// [`WorkspaceVolume::estimates_m3`] also gives the per-axis sums
/// `dx dy dz sum f_x` (and y, z), each refined along one axis only.
///
/// Errors: the grid's ([`GridSpec::validate`]) and those of
/// [`evaluate_with`].
pub fn volume(
    model: &Model,
    feas: &FeasibilitySpec,
    n_per_axis: usize,
) -> Result<WorkspaceVolume, WorkspaceError> {
    let geometry = &model.dynamics.kin.geometry;
    volume_of(
        geometry.lower(),
        geometry.extent(),
        n_per_axis,
        feas.method.as_str(),
        |p| is_feasible(model, p, feas),
    )
}

/// The volume \[m^3\] of the part of the box `[lower, lower + extent]`
/// where `feasible` holds, by the grid and the bisection of [`volume`]
/// (which is this function with [`is_feasible`]); `method` names the test
/// in the result. The 6-DOF workspace uses it with a platform's test
/// ([`crate::platform_workspace`]).
///
/// Errors: the grid's ([`GridSpec::validate`]) and those of `feasible`.
pub fn volume_of<F>(
    lower: Vector3<f64>,
    extent: Vector3<f64>,
    n_per_axis: usize,
    method: &'static str,
    feasible: F,
) -> Result<WorkspaceVolume, WorkspaceError>
where
    F: Fn(&Vector3<f64>) -> Result<bool, WorkspaceError> + Sync,
{
    let spec = GridSpec::uniform(n_per_axis);
    let count = spec.validate()?;
    let evaluations = std::sync::atomic::AtomicUsize::new(0);
    let feasible = |p: &Vector3<f64>| {
        evaluations.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        feasible(p)
    };
    let n = n_per_axis;
    let ext = extent;
    let (xs, ys, zs) = (
        cell_centres(lower.x, ext.x, n),
        cell_centres(lower.y, ext.y, n),
        cell_centres(lower.z, ext.z, n),
    );
    let (dx, dy, dz) = (ext.x / n as f64, ext.y / n as f64, ext.z / n as f64);
    let flags = (0..count)
        .into_par_iter()
        .map(|idx| {
            let (ix, iy, iz) = (idx % n, (idx / n) % n, idx / (n * n));
            feasible(&Vector3::new(xs[ix], ys[iy], zs[iz]))
        })
        .collect::<Result<Vec<bool>, _>>()?;
    let h = [dx, dy, dz];
    let axes = [&xs, &ys, &zs];
    let mut cell_fraction = vec![vec![0.0; count]; 3];
    let mut switches = 0;
    for axis in 0..3 {
        // Rows along `axis`: (per-cell fractions, switches) of each.
        let rows = (0..n * n)
            .into_par_iter()
            .map(|row| -> Result<(Vec<f64>, usize), WorkspaceError> {
                let (u, w) = (row % n, row / n);
                let index = |i: usize| match axis {
                    0 => [i, u, w],
                    1 => [u, i, w],
                    _ => [u, w, i],
                };
                let flag = |i: usize| {
                    let [ix, iy, iz] = index(i);
                    flags[ix + n * (iy + n * iz)]
                };
                let point = |i: usize, c: f64| {
                    let [ix, iy, iz] = index(i);
                    let mut p = Vector3::new(xs[ix], ys[iy], zs[iz]);
                    p[axis] = c;
                    p
                };
                let c = axes[axis];
                let d = h[axis];
                // The switch in (a, b) from feasibility `fa` at a, by bisection.
                let bisect = |i: usize, mut a: f64, mut b: f64, fa: bool| {
                    for _ in 0..VOLUME_BISECTION_STEPS {
                        let mid = 0.5 * (a + b);
                        if feasible(&point(i, mid))? == fa {
                            a = mid;
                        } else {
                            b = mid;
                        }
                    }
                    Ok::<f64, WorkspaceError>(0.5 * (a + b))
                };
                // Switch position in each gap: gap 0 is the lower end
                // half-cell, gap i + 1 the segment (c_i, c_{i+1}), gap n the
                // upper end half-cell; None where nothing switches.
                let mut gaps: Vec<Option<f64>> = vec![None; n + 1];
                for (g, i, face) in [
                    (0, 0, c[0] - 0.5 * d * (1.0 - FACE_PROBE)),
                    (n, n - 1, c[n - 1] + 0.5 * d * (1.0 - FACE_PROBE)),
                ] {
                    let f = flag(i);
                    if feasible(&point(i, face)).unwrap_or(f) != f {
                        gaps[g] = Some(bisect(i, c[i], face, f)?);
                    }
                }
                for i in 0..n - 1 {
                    if flag(i) != flag(i + 1) {
                        gaps[i + 1] = Some(bisect(i, c[i], c[i + 1], flag(i))?);
                    }
                }
                // Feasible fraction of each cell along this axis.
                let fractions: Vec<f64> = (0..n)
                    .map(|i| {
                        let (lo, hi) = (c[i] - 0.5 * d, c[i] + 0.5 * d);
                        // Length of the cell with the centre's feasibility.
                        let mut same = d;
                        if let Some(sw) = gaps[i] {
                            same -= (sw - lo).clamp(0.0, 0.5 * d);
                        }
                        if let Some(sw) = gaps[i + 1] {
                            same -= (hi - sw).clamp(0.0, 0.5 * d);
                        }
                        let f = same / d;
                        if flag(i) {
                            f
                        } else {
                            1.0 - f
                        }
                    })
                    .collect();
                Ok((fractions, gaps.iter().filter(|g| g.is_some()).count()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (row, (fr, k)) in rows.into_iter().enumerate() {
            let (u, w) = (row % n, row / n);
            for (i, f) in fr.into_iter().enumerate() {
                let [ix, iy, iz] = match axis {
                    0 => [i, u, w],
                    1 => [u, i, w],
                    _ => [u, w, i],
                };
                cell_fraction[axis][ix + n * (iy + n * iz)] = f;
            }
            switches += k;
        }
    }
    let cell = dx * dy * dz;
    let mut estimates = [0.0; 3];
    for (axis, e) in estimates.iter_mut().enumerate() {
        *e = cell_fraction[axis].iter().sum::<f64>() * cell;
    }
    let volume_m3 = (0..count)
        .map(|k| {
            let f = [
                cell_fraction[0][k],
                cell_fraction[1][k],
                cell_fraction[2][k],
            ];
            if flags[k] {
                f[0].min(f[1]).min(f[2])
            } else {
                f[0].max(f[1]).max(f[2])
            }
        })
        .sum::<f64>()
        * cell;
    let box_volume_m3 = ext.x * ext.y * ext.z;
    Ok(WorkspaceVolume {
        volume_m3,
        estimates_m3: estimates,
        box_volume_m3,
        fraction: volume_m3 / box_volume_m3,
        n_per_axis: n,
        cells: count,
        feasible_cells: flags.iter().filter(|&&f| f).count(),
        switches,
        method,
        evaluations: evaluations.into_inner(),
        boundary_m: grid_boundary(&spec, &flags)
            .into_iter()
            .map(|k| {
                let (ix, iy, iz) = (k % n, (k / n) % n, k / (n * n));
                [xs[ix], ys[iy], zs[iz]]
            })
            .collect(),
    })
}

/// Deepest subdivision [`hull_of`] accepts: `8 4^D` triangles, 524 288 at
/// depth 8 (about 2.6e5 rays of bisection, a few seconds).
pub const MAX_HULL_DEPTH: usize = 8;

/// Largest ray length \[m\] [`hull_of`] accepts.
pub const MAX_HULL_RAY_M: f64 = 1e4;

/// The settings of the hull method ([`hull_of`]), WireX's defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HullSpec {
    /// The centre \[m\] the rays start from; it must be feasible.
    pub center_m: [f64; 3],
    /// Subdivision depth `D` of the octahedron (`8 4^D` triangles,
    /// `4^(D+1) + 2` vertices), at most [`MAX_HULL_DEPTH`].
    pub depth: usize,
    /// Length \[m\] of every ray, the upper end of the bisection (WireX's
    /// `searchMax`; 12 m).
    pub ray_m: f64,
    /// The bisection stops when its interval is at most this long \[m\]
    /// (WireX's `eps`; 1e-4 m).
    pub tolerance_m: f64,
}

impl HullSpec {
    /// WireX's settings around `center_m` at `depth`: rays of 12 m,
    /// bisection to 1e-4 m.
    pub fn wirex(center_m: [f64; 3], depth: usize) -> Self {
        Self {
            center_m,
            depth,
            ray_m: 12.0,
            tolerance_m: 1e-4,
        }
    }
}

/// A star-shaped hull of the feasible set around a centre ([`hull_of`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkspaceHull {
    /// The settings.
    pub spec: HullSpec,
    /// Boundary points \[m\], one per ray.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, indices into `vertices`, counter-clockwise seen from
    /// outside.
    pub triangles: Vec<[usize; 3]>,
    /// Enclosed volume \[m^3\]: the sum over the triangles of the
    /// tetrahedra `(c, v_i, v_j, v_k)`, `((v_i - c) x (v_j - c)) . (v_k - c) / 6`.
    pub volume_m3: f64,
    /// Surface \[m^2\]: the sum of the triangles' areas.
    pub surface_m2: f64,
    /// Rays whose whole length is feasible (the boundary is beyond
    /// `ray_m`, or the set is not bounded).
    pub open_rays: usize,
    /// Feasibility evaluations made.
    pub evaluations: usize,
}

/// Errors of the hull's settings.
fn hull_check(spec: &HullSpec) -> Result<(), WorkspaceError> {
    if spec.depth > MAX_HULL_DEPTH {
        return Err(WorkspaceError::HullSetting {
            key: "--hull-depth",
            value: spec.depth as f64,
            why: format!(
                "the limit is {MAX_HULL_DEPTH} ({} triangles)",
                8usize << (2 * MAX_HULL_DEPTH)
            ),
        });
    }
    if !(spec.ray_m > 0.0 && spec.ray_m <= MAX_HULL_RAY_M) {
        return Err(WorkspaceError::HullSetting {
            key: "--hull-ray",
            value: spec.ray_m,
            why: format!("the ray length must be in (0, {MAX_HULL_RAY_M}] m"),
        });
    }
    if !(spec.tolerance_m > 0.0 && spec.tolerance_m < spec.ray_m) {
        return Err(WorkspaceError::HullSetting {
            key: "--hull-tolerance",
            value: spec.tolerance_m,
            why: format!("the bisection tolerance must be in (0, {}) m", spec.ray_m),
        });
    }
    if let Some(i) = spec.center_m.iter().position(|v| !v.is_finite()) {
        return Err(WorkspaceError::HullSetting {
            key: "--hull-center",
            value: spec.center_m[i],
            why: "the centre must be finite".to_string(),
        });
    }
    Ok(())
}

/// The unit sphere of WireX's `makeSphere`: the octahedron
/// `(+-1, 0, 0), (0, +-1, 0), (0, 0, +-1)`, each triangle cut into four
/// `depth` times, the new vertices (edge midpoints) pushed onto the sphere.
/// Shared edges share their midpoint. Returns the unit vectors and the
/// triangles (counter-clockwise from outside).
pub fn subdivided_octahedron(depth: usize) -> (Vec<Vector3<f64>>, Vec<[usize; 3]>) {
    let mut v = vec![
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, -1.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
    ];
    let mut t: Vec<[usize; 3]> = vec![
        [0, 1, 2],
        [1, 3, 2],
        [3, 4, 2],
        [4, 0, 2],
        [1, 0, 5],
        [3, 1, 5],
        [4, 3, 5],
        [0, 4, 5],
    ];
    for _ in 0..depth {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(4 * t.len());
        let mut midpoint = |a: usize, b: usize, v: &mut Vec<Vector3<f64>>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push((v[a] + v[b]).normalize());
                v.len() - 1
            })
        };
        for &[a, b, c] in &t {
            let ab = midpoint(a, b, &mut v);
            let bc = midpoint(b, c, &mut v);
            let ca = midpoint(c, a, &mut v);
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        t = next;
    }
    (v, t)
}

/// The hull of the feasible set seen from `spec.center_m` (WireX's
/// `CWorkspaceHull`): one ray from the centre through each vertex of
/// [`subdivided_octahedron`]`(depth)`, its boundary found by WireX's line
/// search (test the far end `ray_m`, then bisect `[lo, hi]`, starting from
/// `[0, ray_m]`, until `hi - lo <= tolerance_m`, and take the midpoint), and
/// the triangles' volume and surface. The rays run in parallel.
///
/// The hull is exact for a set that is star-shaped about the centre (every
/// ray leaves it once); otherwise it finds one crossing per ray. It is not
/// clipped to any box: `feasible` decides alone.
///
/// Errors: a setting out of range ([`WorkspaceError::HullSetting`]: depth
/// above [`MAX_HULL_DEPTH`], a ray not in `(0, 1e4]` m, a tolerance not below
/// the ray), an infeasible centre ([`WorkspaceError::HullCenter`]), and those
/// of `feasible`.
pub fn hull_of<F>(spec: &HullSpec, feasible: F) -> Result<WorkspaceHull, WorkspaceError>
where
    F: Fn(&Vector3<f64>) -> Result<bool, WorkspaceError> + Sync,
{
    hull_check(spec)?;
    let c = Vector3::from(spec.center_m);
    if !feasible(&c)? {
        return Err(WorkspaceError::HullCenter {
            center: spec.center_m,
        });
    }
    let (dirs, triangles) = subdivided_octahedron(spec.depth);
    let rays = dirs
        .par_iter()
        .map(|u| -> Result<(Vector3<f64>, bool, usize), WorkspaceError> {
            let (mut lo, mut hi) = (0.0, spec.ray_m);
            let mut lambda = hi;
            let mut evaluations = 0;
            let mut open = false;
            while hi - lo > spec.tolerance_m {
                evaluations += 1;
                if feasible(&(c + lambda * u))? {
                    if lambda == spec.ray_m {
                        open = true;
                    }
                    lo = lambda;
                } else {
                    hi = lambda;
                }
                lambda = 0.5 * (lo + hi);
            }
            Ok((c + lambda * u, open, evaluations))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let vertices: Vec<Vector3<f64>> = rays.iter().map(|r| r.0).collect();
    let (mut volume_m3, mut surface_m2) = (0.0, 0.0);
    for &[i, j, k] in &triangles {
        let (a, b, d) = (vertices[i] - c, vertices[j] - c, vertices[k] - c);
        volume_m3 += a.cross(&b).dot(&d) / 6.0;
        surface_m2 += 0.5 * (a - b).cross(&(a - d)).norm();
    }
    Ok(WorkspaceHull {
        spec: *spec,
        vertices: vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
        triangles,
        volume_m3,
        surface_m2,
        open_rays: rays.iter().filter(|r| r.1).count(),
        evaluations: 1 + rays.iter().map(|r| r.2).sum::<usize>(),
    })
}

/// The hull ([`hull_of`]) of the point mass's wrench-feasible set under
/// `feas`, not clipped to the box.
pub fn hull(
    model: &Model,
    feas: &FeasibilitySpec,
    spec: &HullSpec,
) -> Result<WorkspaceHull, WorkspaceError> {
    hull_of(spec, |p| is_feasible_or_singular(model, p, feas))
}

/// [`is_feasible`], with a singular `A` (a hanging point, the cable plane)
/// counted as infeasible, for searches that may cross such points.
pub fn is_feasible_or_singular(
    model: &Model,
    p: &Vector3<f64>,
    feas: &FeasibilitySpec,
) -> Result<bool, WorkspaceError> {
    match is_feasible(model, p, feas) {
        Err(WorkspaceError::Tension(
            TensionError::RankDeficient { .. } | TensionError::Singular { .. },
        )) => Ok(false),
        other => other,
    }
}

/// Reference winch motion at one instant: `theta_ref = IK(p_ref)` and its
/// time derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct WinchReference {
    /// Winch angles \[rad\].
    pub theta: CableVector,
    /// Winch rates [rad/s]: `thetadot = -diag(1/B) A pdot`.
    pub thetadot: CableVector,
    /// Winch accelerations [rad/s^2]: the time derivative of
    /// `A pdot + B thetadot = 0`,
    /// `thetaddot_i = -((A pddot + Adot pdot)_i + B_i' thetadot_i^2) / B_i`.
    pub thetaddot: CableVector,
}

/// The reference winch motion at `t` through the one reference solver
/// ([`ReferenceSolver`], with the accelerations), and its winch states.
fn winch_motion(
    model: &Model,
    t: f64,
) -> Result<(Vec<WinchState>, WinchReference), WorkspaceError> {
    let mut solver = ReferenceSolver::with_accelerations(model)?;
    solver.solve_at(model, t)?;
    let st = solver.states().to_vec();
    let n = st.len();
    Ok((
        st.clone(),
        WinchReference {
            theta: CableVector::from_fn(n, |i, _| st[i].theta),
            thetadot: CableVector::from_column_slice(solver.rates()),
            thetaddot: CableVector::from_column_slice(solver.accelerations()),
        },
    ))
}

/// The reference winch motion at time `t` \[s\] of the model's trajectory,
/// under the model's accounting.
pub fn reference_winch_motion(model: &Model, t: f64) -> Result<WinchReference, WorkspaceError> {
    Ok(winch_motion(model, t)?.1)
}

/// One sample of the path analysis. Index `i` is cable/winch `i+1`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathSample {
    /// Path fraction in [0, 1] (distance travelled / path length).
    pub f: f64,
    /// Time \[s\].
    pub t: f64,
    /// Reference position \[m\].
    pub p: [f64; 3],
    /// Tensions \[N\] of the [`FeasibilitySpec`]'s method (the same as at
    /// that point of the map and of `cprrm pose --method`): static, or with
    /// the reference acceleration in dynamic mode.
    pub tensions: Vec<f64>,
    /// `min_i T_i` \[N\].
    pub min_tension_n: f64,
    /// Whether that distribution is feasible: within the limits and in
    /// equilibrium ([`tension::Distribution::feasible`]).
    pub feasible: bool,
    /// Motor voltages \[V\]: the hold voltage at rest (static mode) or the
    /// feed-forward voltage of eq. (42) along the reference (dynamic mode).
    /// `None` when the inverse kinematics fails.
    pub voltage: Option<Vec<f64>>,
}

/// A stretch of the path on which the distribution is not feasible.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathStretch {
    /// Path fraction where it starts, in [0, 1].
    pub f_start: f64,
    /// Path fraction where it ends, in [0, 1].
    pub f_end: f64,
    /// Start time \[s\] (0, or located to [`STRETCH_TIME_TOLERANCE_S`]).
    pub t_start_s: f64,
    /// End time \[s\] (the duration, or located to
    /// [`STRETCH_TIME_TOLERANCE_S`]).
    pub t_end_s: f64,
    /// The cables (1-based) below their lower tension limit at some sample
    /// of the stretch (with a lower limit of 0 N: that would have to push).
    pub cables: Vec<usize>,
    /// The cables (1-based) above their upper tension limit at some sample.
    pub cables_above: Vec<usize>,
    /// The smallest tension at the stretch's samples \[N\].
    pub min_tension_n: f64,
}

/// Feasibility of the reference path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathReport {
    /// Samples, evenly spaced in time from 0 to the duration.
    pub samples: Vec<PathSample>,
    /// The infeasible stretches, in path order.
    pub infeasible: Vec<PathStretch>,
    /// Whether the tensions include the reference acceleration.
    pub dynamic: bool,
    /// Path length \[m\] (sum of the chords between samples).
    pub length_m: f64,
    /// Duration \[s\].
    pub duration_s: f64,
}

/// The distribution of `feas` at reference `r` for the force
/// `W = m (pddot + g e_z)` (dynamic) or the static one (`pddot = 0`).
pub fn path_distribution(
    model: &Model,
    r: &Reference,
    dynamic: bool,
    feas: &FeasibilitySpec,
) -> Result<tension::Distribution, WorkspaceError> {
    let mut force = gravity_force(model);
    if dynamic {
        force += model.dynamics.carrier.mass_kg * r.pddot;
    }
    let a = model.dynamics.kin.geometry.jacobian(&r.p);
    Ok(distribute(&a, &force, feas)?)
}

fn path_sample(
    model: &Model,
    t: f64,
    f: f64,
    r: &Reference,
    dynamic: bool,
    feas: &FeasibilitySpec,
) -> Result<PathSample, WorkspaceError> {
    let d = path_distribution(model, r, dynamic, feas)?;
    let tension = CableVector::from_column_slice(d.tensions.as_slice());
    let dynamics = &model.dynamics;
    let kin = &dynamics.kin;
    let voltage = match winch_motion(model, t) {
        Err(_) => None,
        Ok((st, w)) => {
            let c = dynamics.coefficients();
            let n = kin.n();
            if dynamic {
                let m: Vec<f64> = if n == 3 {
                    let td = Vector3::new(w.thetadot[0], w.thetadot[1], w.thetadot[2]);
                    let m = dynamics.reference_torques(t, &r.p, &r.pdot, &r.pddot, &st, &td)?;
                    m.iter().copied().collect()
                } else {
                    // Virtual work with the least-norm tensions: M = B T.
                    let acc = kin.accounting;
                    (0..n).map(|i| st[i].b(acc) * tension[i]).collect()
                };
                Some(
                    (0..n)
                        .map(|i| {
                            c[i].g_v * w.thetaddot[i] + c[i].l_v * w.thetadot[i] + c[i].s_v * m[i]
                        })
                        .collect(),
                )
            } else {
                let m = hold_torques(dynamics.formulation, kin, &st, &tension);
                Some((0..n).map(|i| c[i].s_v * m[i]).collect())
            }
        }
    };
    Ok(PathSample {
        f,
        t,
        p: [r.p.x, r.p.y, r.p.z],
        tensions: tension.iter().copied().collect(),
        min_tension_n: tension.min(),
        feasible: d.feasible,
        voltage,
    })
}

/// Feasibility of the model's reference path at `n_samples` instants evenly
/// spaced over `[0, duration]` (`n_samples >= 2`), by the test `feas` (its
/// method and limits; its extra wrenches are not used along the path).
///
/// With `dynamic = false` the tensions are the static distribution of
/// `feas` (`-A^T T = m g e_z`), the same as [`evaluate_with`] at that point;
/// with `dynamic = true` they balance the reference acceleration too,
/// `-A^T T = m (pddot_ref + g e_z)`, and the voltages are eq. (42) along the
/// reference, `u = G_v thetaddot_ref + L_v thetadot_ref + S_v M_ref`, with
/// `M_ref` from the formulation's torque map.
///
/// The path fraction is the distance travelled over the path length, both
/// summed over the chords between samples (exact for a straight line).
/// Between two samples of different feasibility, the switch is located by
/// bisection on `t` to [`STRETCH_TIME_TOLERANCE_S`]; in dynamic mode it may be
/// a jump of the acceleration at a breakpoint. A stretch shorter than the
/// sample spacing, or a second switch between two samples, can be missed.
pub fn path_feasibility(
    model: &Model,
    n_samples: usize,
    dynamic: bool,
    feas: &FeasibilitySpec,
) -> Result<PathReport, WorkspaceError> {
    if n_samples < 2 {
        return Err(WorkspaceError::Samples(n_samples));
    }
    let traj = &model.trajectory;
    let duration = traj.duration();
    let last = n_samples - 1;
    let times: Vec<f64> = (0..n_samples)
        .map(|j| {
            if j == last {
                duration
            } else {
                duration * j as f64 / last as f64
            }
        })
        .collect();
    let refs: Vec<Reference> = times.iter().map(|&t| traj.eval(t)).collect();
    let mut cum = vec![0.0; n_samples];
    for j in 1..n_samples {
        cum[j] = cum[j - 1] + (refs[j].p - refs[j - 1].p).norm();
    }
    let length = cum[last];
    // Path fraction of a point p reached after sample j.
    let fraction = |j: usize, p: &Vector3<f64>| {
        if length > 0.0 {
            ((cum[j] + (p - refs[j].p).norm()) / length).min(1.0)
        } else {
            0.0
        }
    };
    let samples = (0..n_samples)
        .into_par_iter()
        .map(|j| {
            path_sample(
                model,
                times[j],
                fraction(j, &refs[j].p),
                &refs[j],
                dynamic,
                feas,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;

    // Locate the feasibility switch in (times[j], times[j + 1]): returns its
    // time and path fraction.
    let locate = |j: usize| -> Result<(f64, f64), WorkspaceError> {
        let feasible_lo = samples[j].feasible;
        let (mut lo, mut hi) = (times[j], times[j + 1]);
        while hi - lo > STRETCH_TIME_TOLERANCE_S {
            let mid = 0.5 * (lo + hi);
            let r = traj.eval(mid);
            let feasible = path_distribution(model, &r, dynamic, feas)?.feasible;
            if feasible == feasible_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t = 0.5 * (lo + hi);
        Ok((t, fraction(j, &traj.eval(t).p)))
    };

    let mut infeasible = Vec::new();
    let mut j = 0;
    while j < n_samples {
        if samples[j].feasible {
            j += 1;
            continue;
        }
        let first = j;
        while j < n_samples && !samples[j].feasible {
            j += 1;
        }
        let end = j - 1;
        let (t_start_s, f_start) = if first == 0 {
            (times[0], samples[0].f)
        } else {
            locate(first - 1)?
        };
        let (t_end_s, f_end) = if end == last {
            (times[last], samples[last].f)
        } else {
            locate(end)?
        };
        let stretch = &samples[first..=end];
        let (lo, hi) = (feas.limits.lo(), feas.limits.hi());
        let cables = (0..model.n_cables())
            .filter(|&i| stretch.iter().any(|s| s.tensions[i] < lo[i]))
            .map(|i| i + 1)
            .collect();
        let cables_above = (0..model.n_cables())
            .filter(|&i| stretch.iter().any(|s| s.tensions[i] > hi[i]))
            .map(|i| i + 1)
            .collect();
        let min_tension_n = stretch
            .iter()
            .map(|s| s.min_tension_n)
            .fold(f64::INFINITY, f64::min);
        infeasible.push(PathStretch {
            f_start,
            f_end,
            t_start_s,
            t_end_s,
            cables,
            cables_above,
            min_tension_n,
        });
    }
    Ok(PathReport {
        samples,
        infeasible,
        dynamic,
        length_m: length,
        duration_s: duration,
    })
}
