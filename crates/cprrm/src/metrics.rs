//! Performance metrics of a pose, for the workspace grid and the path
//! (`cprrm workspace --metric NAME`; `model.md` section "Workspace
//! metrics"), for a point mass (`k = 3`) and a 6-DOF platform (`k = 6`):
//!
//! - [`Metric::CapacityMargin`]: the signed distance of the wrench `W` the
//!   cables must supply to the boundary of the available wrench set
//!   `{ -A^T T : t_min <= T <= t_max }` (a zonotope), by the hyperplane
//!   shifting method of Bouchard, Gosselin and Moore (2010): the zonotope is
//!   the intersection of the slabs normal to every `k - 1` of its
//!   generators `g_i = -A_i^T`, and [`capacity_margin`] is the least slack
//!   of `W` over them. Inside (`W` feasible) it is the Euclidean distance to
//!   the boundary; outside it is negative, the distance to the farthest
//!   violated facet plane (a lower bound on the distance to the set). Units:
//!   N for 3T; for 3R3T the wrench space mixes N and N m, unscaled. Not the
//!   "tension margin" (the distribution's distance to the limits, the
//!   workspace's `margin_n`), which depends on the distribution method.
//! - [`Metric::TensionFactor`]: `min_i T_i / max_i T_i` of the distribution
//!   (Pham et al. 2009), 1 for evenly loaded cables.
//! - [`Metric::ConditionNumber`]: `sigma_max / sigma_min` of `A` (n x k),
//!   as it is (3R3T: its moment columns carry a length, m).
//! - [`Metric::StiffnessTranslational`], [`Metric::StiffnessRotational`]:
//!   the smallest eigenvalue of the symmetric part of the translational
//!   (N/m) and rotational (N m/rad) block of the stiffness matrix
//!   [`stiffness`]: `K = A^T diag(EA / rho_i) A + K_g`, the elastic term of
//!   cables of axial stiffness `k_i = EA / rho_i` plus the geometric term of
//!   the tensions `K_g` (each stretched segment of length `l` and tension
//!   `T` adds `T / l (I - u u^T)` translationally, and the moment terms of
//!   its lever `r = R b`, see [`stiffness`]).

use crate::geometry::Geometry;
use crate::platform::{self, Pose, DOF_3R3T};
use crate::tension::{CableJacobian, TensionLimits, RANK_TOL};
use nalgebra::{DMatrix, Matrix3, Matrix6, SVector, Vector3};
use std::ops::AddAssign as _;

/// Most `k - 1` subsets of cables [`capacity_margin`] enumerates.
pub const MAX_FACET_SUBSETS: usize = 2_000_000;

/// Errors of the metrics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MetricError {
    /// A metric name that is not one of [`Metric::ALL`].
    #[error("unknown metric `{0}`: expected one of {names}", names = Metric::names())]
    Unknown(String),
    /// Too many cables for the facet enumeration.
    #[error("capacity margin of {n} cables and k = {k}: {subsets} facet subsets exceed the limit of {MAX_FACET_SUBSETS}")]
    TooManyFacets {
        /// Cables.
        n: usize,
        /// Degrees of freedom.
        k: usize,
        /// `C(n, k - 1)`.
        subsets: u128,
    },
    /// Limits not one per cable, or a non-finite wrench.
    #[error("{0}")]
    Input(String),
}

/// A per-pose metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// [`capacity_margin`] \[N; N, N m for 3R3T\].
    CapacityMargin,
    /// [`tension_factor`] \[-\].
    TensionFactor,
    /// [`condition_number`] \[-\].
    ConditionNumber,
    /// Smallest translational stiffness \[N/m\] ([`Stiffness`]).
    StiffnessTranslational,
    /// Smallest rotational stiffness \[N m/rad\] ([`Stiffness`]; 3R3T).
    StiffnessRotational,
}

impl Metric {
    /// Every metric, in column order.
    pub const ALL: [Metric; 5] = [
        Metric::CapacityMargin,
        Metric::TensionFactor,
        Metric::ConditionNumber,
        Metric::StiffnessTranslational,
        Metric::StiffnessRotational,
    ];

    /// The name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Metric::CapacityMargin => "capacity-margin",
            Metric::TensionFactor => "tension-factor",
            Metric::ConditionNumber => "condition-number",
            Metric::StiffnessTranslational => "stiffness-translational",
            Metric::StiffnessRotational => "stiffness-rotational",
        }
    }

    /// The CSV column and JSON key, with the unit.
    pub fn column(self) -> &'static str {
        match self {
            Metric::CapacityMargin => "capacity_margin",
            Metric::TensionFactor => "tension_factor",
            Metric::ConditionNumber => "condition_number",
            Metric::StiffnessTranslational => "stiffness_translational_n_per_m",
            Metric::StiffnessRotational => "stiffness_rotational_nm_per_rad",
        }
    }

    /// Whether the metric applies to a robot with `k` degrees of freedom
    /// (the rotational stiffness needs a platform).
    pub fn applies_to(self, k: usize) -> bool {
        self != Metric::StiffnessRotational || k == DOF_3R3T
    }

    /// Parse a name ([`Metric::as_str`] or [`Metric::column`]).
    ///
    /// # Errors
    /// [`MetricError::Unknown`], listing the names.
    pub fn parse(name: &str) -> Result<Self, MetricError> {
        let n = name.trim();
        Metric::ALL
            .into_iter()
            .find(|m| m.as_str() == n || m.column() == n)
            .ok_or_else(|| MetricError::Unknown(n.to_string()))
    }

    fn names() -> String {
        let v: Vec<&str> = Metric::ALL.iter().map(|m| m.as_str()).collect();
        v.join(", ")
    }
}

/// `C(n, r)`, saturating.
fn binomial(n: usize, r: usize) -> u128 {
    if r > n {
        return 0;
    }
    let r = r.min(n - r);
    let mut c: u128 = 1;
    for i in 0..r {
        c = c.saturating_mul((n - i) as u128) / (i as u128 + 1);
    }
    c
}

/// The capacity margin of the wrench `w_req` \[N, N m\] that the cables
/// must supply (`-A^T T = w_req`) under `limits`: the least slack of
/// `w_req` over the facets of the available wrench set (module docs).
/// Positive inside the set (the Euclidean distance to its boundary), zero on
/// it, negative outside. `None` when `A` has rank below `k` (the set is
/// flat and has no interior) or a non-finite entry (a cable of zero
/// length).
///
/// # Errors
/// Limits not one per cable, a non-finite wrench, or more than
/// [`MAX_FACET_SUBSETS`] subsets.
pub fn capacity_margin<const K: usize>(
    a: &CableJacobian<K>,
    w_req: &SVector<f64, K>,
    limits: &TensionLimits,
) -> Result<Option<f64>, MetricError> {
    let n = a.nrows();
    if limits.len() != n {
        return Err(MetricError::Input(format!(
            "tension limits for {} cables, the robot has {n}",
            limits.len()
        )));
    }
    if a.iter().any(|v| !v.is_finite()) {
        // A cable of zero length (the platform on an anchor): no set.
        return Ok(None);
    }
    if w_req.iter().any(|v| !v.is_finite()) {
        return Err(MetricError::Input(format!(
            "the required wrench must be finite, got {:?}",
            w_req.as_slice()
        )));
    }
    if n < K {
        // Fewer cables than degrees of freedom: rank below k.
        return Ok(None);
    }
    let subsets = binomial(n, K - 1);
    if subsets > MAX_FACET_SUBSETS as u128 {
        return Err(MetricError::TooManyFacets { n, k: K, subsets });
    }
    // Generators g_i = -A_i^T, centre c = sum g_i mid_i, half widths h_i.
    let g: Vec<SVector<f64, K>> = (0..n).map(|i| -a.row(i).transpose()).collect();
    let mid = limits.mid();
    let c: SVector<f64, K> = (0..n).fold(SVector::zeros(), |s, i| s + g[i] * mid[i]);
    let h: Vec<f64> = (0..n)
        .map(|i| 0.5 * (limits.hi()[i] - limits.lo()[i]))
        .collect();
    let d = w_req - c;
    let scale = g.iter().map(|v| v.norm()).fold(0.0, f64::max);
    if scale == 0.0 {
        return Ok(None);
    }
    let mut best: Option<f64> = None;
    let mut idx: Vec<usize> = (0..K - 1).collect();
    loop {
        if let Some(normal) = facet_normal::<K>(&g, &idx, scale) {
            let s: f64 = (0..n).map(|i| h[i] * normal.dot(&g[i]).abs()).sum();
            let slack = s - normal.dot(&d).abs();
            best = Some(best.map_or(slack, |b: f64| b.min(slack)));
        }
        // Next combination of K - 1 of n.
        let mut j = K - 1;
        loop {
            if j == 0 {
                return Ok(best);
            }
            j -= 1;
            if idx[j] < n - (K - 1 - j) {
                idx[j] += 1;
                for m in j + 1..K - 1 {
                    idx[m] = idx[m - 1] + 1;
                }
                break;
            }
        }
        if idx[K - 2] >= n {
            return Ok(best);
        }
    }
}

/// The unit normal to the generators `g[idx]` (`k - 1` of them), by the
/// generalized cross product (cofactors); `None` when they are dependent.
fn facet_normal<const K: usize>(
    g: &[SVector<f64, K>],
    idx: &[usize],
    scale: f64,
) -> Option<SVector<f64, K>> {
    let m = K - 1;
    let mut normal = SVector::<f64, K>::zeros();
    for col in 0..K {
        let minor = DMatrix::from_fn(m, m, |r, c| {
            let cc = if c < col { c } else { c + 1 };
            g[idx[r]][cc]
        });
        let sign = if col % 2 == 0 { 1.0 } else { -1.0 };
        normal[col] = sign * minor.determinant();
    }
    let len = normal.norm();
    // Dependent generators: the cofactors vanish relative to |g|^(k-1).
    if !(len > 1e-10 * scale.powi(m as i32)) {
        return None;
    }
    Some(normal / len)
}

/// `min_i T_i / max_i T_i` (Pham et al. 2009); `None` when no tension is
/// positive.
pub fn tension_factor(tensions: &[f64]) -> Option<f64> {
    let max = tensions.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = tensions.iter().copied().fold(f64::INFINITY, f64::min);
    (max > 0.0 && min.is_finite()).then(|| min / max)
}

/// `sigma_max / sigma_min` of `a`; `None` when `a` has rank below `k`
/// (`sigma_min <= RANK_TOL sigma_max`).
pub fn condition_number<const K: usize>(a: &CableJacobian<K>) -> Option<f64> {
    if a.iter().any(|v| !v.is_finite()) || a.nrows() < K {
        return None;
    }
    let sv = a.clone().svd(false, false).singular_values;
    let max = sv.max();
    let min = sv.min();
    (max > 0.0 && min > RANK_TOL * max).then(|| max / min)
}

/// The stiffness of a pose: `K` and its smallest directional values.
#[derive(Debug, Clone, PartialEq)]
pub struct Stiffness {
    /// `K = -dw/dx` \[N/m, N, N m/rad\] in the twist coordinates
    /// `[dr; dphi]` (world frame); not symmetric in general away from
    /// equilibrium (the geometric moment term).
    pub matrix: Matrix6<f64>,
    /// Smallest eigenvalue of the symmetric part of the translational
    /// block \[N/m\]: the stiffness against a translation in the weakest
    /// direction with the orientation held.
    pub translational_n_per_m: f64,
    /// Smallest eigenvalue of the symmetric part of the rotational block
    /// \[N m/rad\], the position held.
    pub rotational_nm_per_rad: f64,
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The stiffness of the cables at `pose` with tensions `tensions` \[N\] and
/// axial stiffness `EA` = `ea_n` \[N\]: `K = A^T diag(EA / rho_i) A + K_g`.
///
/// Per segment (unit vector `u` from the attachment towards its anchor,
/// length `l`, lever `r = R b`, tension `T`, `P = I - u u^T`, `[x]` the
/// cross-product matrix), from `w = T [u; r x u]` with `T` held:
///
/// ```text
/// K_g = T / l [  P      -P [r]    ]  -  [ 0    0      ]
///             [ [r] P   -[r] P [r] ]     [ 0  T [u][r] ]
/// ```
///
/// For a point mass (`r = 0`) only the translational block
/// `sum k_i e_i e_i^T + sum T / l P` remains. A ring route's two segments
/// each add their term, with the one tension and `k = EA / rho_i` of the
/// whole free length.
///
/// # Panics
/// If `tensions` does not have one value per cable (programmer error).
pub fn stiffness(geometry: &Geometry, pose: &Pose, tensions: &[f64], ea_n: f64) -> Stiffness {
    assert_eq!(tensions.len(), geometry.n(), "one tension per cable");
    let (rho, a) = platform::rho_jacobian(geometry, pose);
    let mut k = Matrix6::<f64>::zeros();
    for i in 0..geometry.n() {
        let row = a.row(i).transpose();
        let row6 = SVector::<f64, 6>::from_iterator(row.iter().copied());
        k += (ea_n / rho[i]) * row6 * row6.transpose();
    }
    for (i, route) in geometry.routes().iter().enumerate() {
        let t = tensions[i];
        let r = pose.orientation * route.attachment_m;
        let p = pose.position_m + r;
        let rx = skew(&r);
        for anchor in route.anchors() {
            let d = anchor - p;
            let l = d.norm();
            let u = d / l;
            let pm = Matrix3::identity() - u * u.transpose();
            let tl = t / l;
            let tt = tl * pm;
            let tr = -tl * pm * rx;
            let rt = tl * rx * pm;
            let rr = -tl * rx * pm * rx - t * skew(&u) * rx;
            k.fixed_view_mut::<3, 3>(0, 0).add_assign(&tt);
            k.fixed_view_mut::<3, 3>(0, 3).add_assign(&tr);
            k.fixed_view_mut::<3, 3>(3, 0).add_assign(&rt);
            k.fixed_view_mut::<3, 3>(3, 3).add_assign(&rr);
        }
    }
    let least = |b: Matrix3<f64>| {
        let s = 0.5 * (b + b.transpose());
        s.symmetric_eigenvalues().min()
    };
    Stiffness {
        translational_n_per_m: least(k.fixed_view::<3, 3>(0, 0).into_owned()),
        rotational_nm_per_rad: least(k.fixed_view::<3, 3>(3, 3).into_owned()),
        matrix: k,
    }
}

/// The values of the asked metrics at one pose, in the order asked; `None`
/// where a value does not exist (a singular `A`, no positive tension).
#[derive(Debug, Clone, PartialEq)]
pub struct PoseMetrics {
    /// `(metric, value)`.
    pub values: Vec<(Metric, Option<f64>)>,
}

/// The metrics `which` at a pose from its Jacobian `a`, the required
/// wrenches `w_req` (the cables must supply each: the capacity margin is
/// the least over them), the distribution's tensions, the limits, and the
/// stiffness inputs (`geometry`, `pose`, `ea_n`).
///
/// # Errors
/// As [`capacity_margin`].
#[allow(clippy::too_many_arguments)]
pub fn evaluate<const K: usize>(
    which: &[Metric],
    a: &CableJacobian<K>,
    w_req: &[SVector<f64, K>],
    tensions: &[f64],
    limits: &TensionLimits,
    geometry: &Geometry,
    pose: &Pose,
    ea_n: f64,
) -> Result<PoseMetrics, MetricError> {
    let mut stiff: Option<Stiffness> = None;
    let mut values = Vec::with_capacity(which.len());
    for &m in which {
        let v = match m {
            Metric::CapacityMargin => {
                let mut least: Option<f64> = None;
                for w in w_req {
                    match capacity_margin(a, w, limits)? {
                        None => {
                            least = None;
                            break;
                        }
                        Some(s) => least = Some(least.map_or(s, |l: f64| l.min(s))),
                    }
                }
                least
            }
            Metric::TensionFactor => tension_factor(tensions),
            Metric::ConditionNumber => condition_number(a),
            Metric::StiffnessTranslational | Metric::StiffnessRotational => {
                let s = stiff.get_or_insert_with(|| stiffness(geometry, pose, tensions, ea_n));
                let v = if m == Metric::StiffnessTranslational {
                    s.translational_n_per_m
                } else {
                    s.rotational_nm_per_rad
                };
                v.is_finite().then_some(v)
            }
        };
        values.push((m, v));
    }
    Ok(PoseMetrics { values })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Route;
    use crate::platform::Twist;

    fn four_cables() -> Geometry {
        // hang4 of the import tests: anchors at z = 0 on a 0.8 x 0.6 m frame.
        let anchors = [
            [0.0, 0.0, 0.0],
            [0.8, 0.0, 0.0],
            [0.8, 0.6, 0.0],
            [0.0, 0.6, 0.0],
        ];
        let routes = anchors
            .iter()
            .map(|a| Route::to_point(Vector3::from(*a)))
            .collect();
        Geometry::general(
            routes,
            Vector3::new(0.0, 0.0, -0.8),
            Vector3::new(0.8, 0.6, 0.0),
            3,
        )
        .unwrap()
    }

    #[test]
    fn condition_number_of_the_symmetric_pose_is_the_hand_derived_4_over_3() {
        // At the centre (0.4, 0.3, -0.4) every e_i = (+-0.4, +-0.3, -0.4) /
        // sqrt(0.41); the cross terms of A^T A cancel, A^T A = diag(0.64,
        // 0.36, 0.64) / 0.41, so cond A = sqrt(0.64 / 0.36) = 4/3.
        let g = four_cables();
        let a = g.jacobian(&Vector3::new(0.4, 0.3, -0.4));
        let c = condition_number(&a).unwrap();
        assert!((c - 4.0 / 3.0).abs() < 1e-12, "{c}");
    }

    #[test]
    fn capacity_margin_of_one_cable_per_axis_is_the_box_distance() {
        // Three orthogonal cables: the wrench set is the box [lo, hi]^3 of
        // the generators -e_i = the unit axes; the margin is the distance to
        // the nearest face.
        let a = CableJacobian::<3>::from_rows(&[
            nalgebra::RowVector3::new(-1.0, 0.0, 0.0),
            nalgebra::RowVector3::new(0.0, -1.0, 0.0),
            nalgebra::RowVector3::new(0.0, 0.0, -1.0),
        ]);
        let lim = TensionLimits::uniform(3, 1.0, 11.0).unwrap();
        let m = capacity_margin(&a, &SVector::<f64, 3>::new(3.0, 6.0, 9.5), &lim)
            .unwrap()
            .unwrap();
        assert!((m - 1.5).abs() < 1e-12, "{m}");
        let out = capacity_margin(&a, &SVector::<f64, 3>::new(3.0, 6.0, 12.0), &lim)
            .unwrap()
            .unwrap();
        assert!((out + 1.0).abs() < 1e-12, "{out}");
    }

    #[test]
    fn a_carrier_on_an_anchor_has_no_values_rather_than_nan() {
        // A zero-length cable: A has a NaN row; every metric is None.
        let g = four_cables();
        let p = Vector3::new(0.0, 0.0, 0.0);
        let a = g.jacobian(&p);
        let lim = TensionLimits::uniform(4, 0.0, 10.0).unwrap();
        let w = [SVector::<f64, 3>::new(0.0, 0.0, 5.0)];
        let pose = Pose::new(p, nalgebra::UnitQuaternion::identity());
        let m = evaluate(&Metric::ALL, &a, &w, &[1.0; 4], &lim, &g, &pose, 100.0).unwrap();
        for (metric, v) in &m.values {
            assert!(v.is_none() || v.unwrap().is_finite(), "{metric:?}: {v:?}");
        }
        assert_eq!(m.values[0].1, None);
        assert_eq!(m.values[2].1, None);
    }

    #[test]
    fn tension_factor_is_min_over_max() {
        assert_eq!(tension_factor(&[2.0, 4.0, 8.0]), Some(0.25));
        assert_eq!(tension_factor(&[0.0, 0.0]), None);
    }

    /// The cable wrench `w(x) = sum T_i(x) [u_i; r_i x u_i]` with linear
    /// springs `T_i(x) = T_i0 + EA / rho_i0 (rho_i(x) - rho_i0)`.
    fn wrench(g: &Geometry, pose: &Pose, t0: &[f64], rho0: &[f64], ea: f64) -> Twist {
        let rho = platform::rho(g, pose);
        let at = platform::structure_matrix(g, pose);
        let t = nalgebra::DVector::from_fn(g.n(), |i, _| t0[i] + ea / rho0[i] * (rho[i] - rho0[i]));
        at.transpose() * t
    }

    #[test]
    fn stiffness_is_the_finite_difference_of_the_cable_wrench() {
        let anchors = [
            [-1.5, 1.2, 1.8],
            [1.5, 1.2, 1.8],
            [1.5, -1.2, 1.8],
            [-1.5, -1.2, 1.8],
            [-1.5, 1.2, 0.0],
            [1.5, 1.2, 0.0],
            [1.5, -1.2, 0.0],
            [-1.5, -1.2, 0.0],
        ];
        let att = [
            [-0.1, 0.1, 0.05],
            [0.1, 0.1, 0.05],
            [0.1, -0.1, 0.05],
            [-0.1, -0.1, 0.05],
            [-0.1, 0.1, -0.05],
            [0.1, 0.1, -0.05],
            [0.1, -0.1, -0.05],
            [-0.1, -0.1, -0.05],
        ];
        let routes = anchors
            .iter()
            .zip(att)
            .map(|(a, b)| Route {
                anchor_m: Vector3::from(*a),
                ring_end_m: None,
                attachment_m: Vector3::from(b),
            })
            .collect();
        let g = Geometry::general(
            routes,
            Vector3::new(-1.5, -1.2, 0.0),
            Vector3::new(1.5, 1.2, 1.8),
            6,
        )
        .unwrap();
        let pose = Pose::from_angles(Vector3::new(0.2, -0.1, 0.8), [0.1, -0.05, 0.2]).unwrap();
        let t0: Vec<f64> = (0..8).map(|i| 20.0 + 7.0 * i as f64).collect();
        let rho0: Vec<f64> = platform::rho(&g, &pose).iter().copied().collect();
        let ea = 5000.0;
        let k = stiffness(&g, &pose, &t0, ea).matrix;
        let h = 1e-6;
        for j in 0..6 {
            let mut dx = Twist::zeros();
            dx[j] = h;
            let wp = wrench(&g, &pose.step(&dx), &t0, &rho0, ea);
            let wm = wrench(&g, &pose.step(&(-dx)), &t0, &rho0, ea);
            let col = -(wp - wm) / (2.0 * h);
            for i in 0..6 {
                let tol = 1e-5 * (1.0 + k[(i, j)].abs());
                assert!(
                    (col[i] - k[(i, j)]).abs() < tol,
                    "K[{i}][{j}] = {} vs finite difference {}",
                    k[(i, j)],
                    col[i]
                );
            }
        }
        // The precondition: the geometric term matters here.
        let elastic_only = stiffness(&g, &pose, &[0.0; 8], ea).matrix;
        assert!((k - elastic_only).abs().max() > 1.0);
    }
}
