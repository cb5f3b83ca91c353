//! Tension distribution of a cable robot with `n` cables and `k` degrees of
//! freedom (`model.md` section 10).
//!
//! `A = d rho / d x` is the `n x k` Jacobian of the cable free lengths: row `i`
//! is `e_i^T` for a point mass (`e_i` the unit vector from the anchor to the
//! platform point), `[e_i^T, (R b_i x e_i)^T]` for a 6-DOF platform. The
//! cables exert the wrench `-A^T T` on the platform, so for the wrench `W`
//! the cables must supply (for a platform at rest, `W = [0, 0, m g]`: they
//! hold it up) a tension distribution is a `T` with
//!
//! ```text
//! -A^T T = W,    t_min <= T <= t_max.
//! ```
//!
//! In the notation of Pott 2009 and Pott 2014 (and WireX) the structure
//! matrix is `AT = -A`, the external wrench `w = -W`, and the equilibrium
//! reads `AT^T T + w = 0`.
//!
//! The methods ([`Method`]):
//!
//! - [`Method::Unique`]: `n = k`, the solve of `A^T T = -W`;
//! - [`Method::ClosedForm`] (Pott 2009): `T = f_m - pinv(AT^T) (AT^T f_m + w)`
//!   with `f_m = (t_min + t_max)/2`, i.e. `T = f_m - pinv(A^T) (A^T f_m + W)`,
//!   the equilibrium closest to `f_m`; fast, continuous and conservative;
//! - [`Method::ImprovedClosedForm`] (Pott 2014): the closed form, then fix the
//!   cable that violates its bound most at that bound and solve again with
//!   the remaining cables;
//! - [`Method::Optimal`]: a QP (nearest to a reference) or an LP (least
//!   maximal tension), solved by the interior-point solver `clarabel` and
//!   polished onto the equilibrium.
//!
//! Every method returns a [`Distribution`]: the tensions, whether they are
//! feasible (within the bounds *and* in equilibrium to
//! [`EQUILIBRIUM_TOL`]` (1 + |W|_inf + max_j sum_i |A_ij T_i|)`, a tolerance
//! that scales with the forces summed, so that `T = 0` and `T = 1e11` N are
//! judged alike), the margin to the nearest bound and the equilibrium
//! residual.
//!
//! The task space `k` is a const generic (`k = 3` for a point mass, `6` for a
//! rigid platform); the cable space `n` is dynamic.
//!
//! ```
//! use cprrm::tension::{distribute, CableJacobian, Method, TensionLimits};
//! use nalgebra::{Vector3, SVector};
//!
//! // Four cables from the corners (+-1, +-1, 0) to a point mass at (0, 0, -1).
//! let p = Vector3::new(0.0, 0.0, -1.0);
//! let anchors = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
//! let rows: Vec<_> = anchors
//!     .iter()
//!     .map(|&(x, y)| (p - Vector3::new(x, y, 0.0)).normalize().transpose())
//!     .collect();
//! let a = CableJacobian::<3>::from_rows(&rows);
//! let w = SVector::<f64, 3>::new(0.0, 0.0, 2.0 * 9.81); // hold 2 kg up
//! let limits = TensionLimits::uniform(4, 1.0, 100.0)?;
//! let d = distribute(&a, &w, &limits, &Method::ClosedForm)?;
//! assert!(d.feasible && d.residual < 1e-12);
//! // By symmetry each cable carries m g sqrt(3) / 4.
//! assert!((d.tensions[0] - 2.0 * 9.81 * 3f64.sqrt() / 4.0).abs() < 1e-12);
//! # Ok::<(), cprrm::tension::TensionError>(())
//! ```

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{Const, DMatrix, DVector, Dyn, OMatrix, SVector};

mod nearest;

pub use nearest::{Solved, TensionSolver};

/// The `n x k` cable Jacobian `A = d rho / d x` (`n` cables, `k` degrees of
/// freedom): row `i` is cable `i`'s row, units \[-\] for the force and \[m\]
/// for the moment columns.
pub type CableJacobian<const K: usize> = OMatrix<f64, Dyn, Const<K>>;

/// Relative tolerance of the equilibrium: a distribution is feasible only if
/// `|A^T T + W|_inf <= EQUILIBRIUM_TOL (1 + |W|_inf + max_j sum_i |A_ij T_i|)`.
///
/// The last term is the size of the cable forces that `A^T T` sums: the
/// round-off of that sum grows with it (about `n 1e-16` of it), so an
/// absolute tolerance would call a distribution of `1e6` N infeasible for
/// round-off alone (issue 18: `0 .. 1e6` N limits with a zero wrench).
pub const EQUILIBRIUM_TOL: f64 = 1e-10;

/// Largest `|W|_inf` \[N, N m\] and tension limit \[N\] the distribution
/// accepts: beyond, `A^T T` can overflow `f64` (`1e308`) and no answer would
/// be a number.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// `A` (or the rows of its free cables) counts as rank deficient when its
/// smallest singular value is at most this fraction of its largest.
pub const RANK_TOL: f64 = 1e-12;

/// Errors of the tension distribution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TensionError {
    /// A tension limit is NaN or infinite.
    #[error("tension limits of cable {cable} must be finite: lo = {lo} N, hi = {hi} N")]
    LimitNotFinite {
        /// Cable number, 1..n.
        cable: usize,
        /// Lower limit \[N\].
        lo: f64,
        /// Upper limit \[N\].
        hi: f64,
    },
    /// A lower limit is negative: a cable cannot push.
    #[error("tension limits of cable {cable}: lo = {lo} N < 0")]
    NegativeLimit {
        /// Cable number, 1..n.
        cable: usize,
        /// Lower limit \[N\].
        lo: f64,
    },
    /// A lower limit is above its upper limit.
    #[error("tension limits of cable {cable}: lo = {lo} N > hi = {hi} N")]
    LimitsReversed {
        /// Cable number, 1..n.
        cable: usize,
        /// Lower limit \[N\].
        lo: f64,
        /// Upper limit \[N\].
        hi: f64,
    },
    /// The lower and upper limit vectors have different lengths.
    #[error("tension limits: {lo} lower limits but {hi} upper limits")]
    LimitsLength {
        /// Number of lower limits.
        lo: usize,
        /// Number of upper limits.
        hi: usize,
    },
    /// The limits (or the reference tensions) are not one per cable.
    #[error("{what}: {got} values for {cables} cables")]
    DimensionMismatch {
        /// What has the wrong length (`tension limits`, `reference tensions`).
        what: &'static str,
        /// Number of cables, the rows of `A`.
        cables: usize,
        /// Number of values given.
        got: usize,
    },
    /// An entry of `A` is NaN or infinite.
    #[error("cable Jacobian A has a non-finite entry at cable {cable}, column {column}: {value}")]
    NonFiniteJacobian {
        /// Cable (row) number, 1..n.
        cable: usize,
        /// Column number, 1..k.
        column: usize,
        /// The value.
        value: f64,
    },
    /// An entry of `W` is NaN or infinite.
    #[error("wrench W has a non-finite component {component}: {value}")]
    NonFiniteWrench {
        /// Component number, 1..k.
        component: usize,
        /// The value.
        value: f64,
    },
    /// A reference tension of [`Objective::Nearest`] is NaN or infinite.
    #[error("reference tension of cable {cable} is not finite: {value} N")]
    NonFiniteReference {
        /// Cable number, 1..n.
        cable: usize,
        /// The value \[N\].
        value: f64,
    },
    /// [`Method::Unique`] needs as many cables as degrees of freedom.
    #[error("the unique solve needs n = k, got n = {n} cables for k = {k} degrees of freedom")]
    NotSquare {
        /// Number of cables.
        n: usize,
        /// Degrees of freedom.
        k: usize,
    },
    /// The square `A` of [`Method::Unique`] is singular.
    #[error("cable Jacobian A ({k} x {k}) is singular: sigma_min / sigma_max = {ratio:e}")]
    Singular {
        /// Degrees of freedom (= cables).
        k: usize,
        /// Smallest over largest singular value.
        ratio: f64,
    },
    /// `A^T` does not have full row rank `k`: the cables do not span the
    /// task space.
    #[error("cable Jacobian A ({n} x {k}) is rank deficient: sigma_min / sigma_max = {ratio:e}")]
    RankDeficient {
        /// Number of cables.
        n: usize,
        /// Degrees of freedom.
        k: usize,
        /// Smallest over largest singular value (0 when `n < k`).
        ratio: f64,
    },
    /// The interior-point solver stopped without a solution or an
    /// infeasibility certificate.
    #[error("QP/LP solver (clarabel) failed: {status}")]
    SolverFailed {
        /// The solver's status.
        status: String,
    },
    /// The solver's solution could not be polished onto the equilibrium
    /// within the bounds.
    #[error("could not polish the solver's tensions onto the equilibrium: residual {residual:e}")]
    PolishFailed {
        /// The best equilibrium residual reached \[N or N m\].
        residual: f64,
    },
    /// A wrench component or a tension limit is too large to compute with
    /// ([`MAX_MAGNITUDE`]).
    #[error("{what} {value:e} is too large: the distribution accepts magnitudes up to {max:e} (beyond, A^T T overflows)")]
    TooLarge {
        /// `wrench component N` or `tension limit of cable N`.
        what: String,
        /// The value.
        value: f64,
        /// [`MAX_MAGNITUDE`].
        max: f64,
    },
    /// [`Method::parse`] got an unknown name.
    #[error(
        "unknown tension method {0:?} (expected unique, closed-form, improved-closed-form or optimal)"
    )]
    UnknownMethod(String),
}

/// Per-cable tension limits `t_min <= T <= t_max` \[N\].
///
/// Validated on construction: finite, `0 <= lo <= hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct TensionLimits {
    lo: DVector<f64>,
    hi: DVector<f64>,
}

impl TensionLimits {
    /// Limits from the lower `lo` and upper `hi` tensions \[N\] of each cable.
    pub fn new(lo: DVector<f64>, hi: DVector<f64>) -> Result<Self, TensionError> {
        if lo.len() != hi.len() {
            return Err(TensionError::LimitsLength {
                lo: lo.len(),
                hi: hi.len(),
            });
        }
        for (i, (&l, &h)) in lo.iter().zip(hi.iter()).enumerate() {
            let cable = i + 1;
            if !(l.is_finite() && h.is_finite()) {
                return Err(TensionError::LimitNotFinite {
                    cable,
                    lo: l,
                    hi: h,
                });
            }
            if l < 0.0 {
                return Err(TensionError::NegativeLimit { cable, lo: l });
            }
            if l > h {
                return Err(TensionError::LimitsReversed {
                    cable,
                    lo: l,
                    hi: h,
                });
            }
        }
        Ok(Self { lo, hi })
    }

    /// The same limits `lo..=hi` \[N\] for `n` cables.
    pub fn uniform(n: usize, lo: f64, hi: f64) -> Result<Self, TensionError> {
        Self::new(DVector::from_element(n, lo), DVector::from_element(n, hi))
    }

    /// Number of cables.
    pub fn len(&self) -> usize {
        self.lo.len()
    }

    /// Whether there are no cables.
    pub fn is_empty(&self) -> bool {
        self.lo.is_empty()
    }

    /// Lower limits `t_min` \[N\].
    pub fn lo(&self) -> &DVector<f64> {
        &self.lo
    }

    /// Upper limits `t_max` \[N\].
    pub fn hi(&self) -> &DVector<f64> {
        &self.hi
    }

    /// The mean tensions `f_m = (t_min + t_max)/2` \[N\] of Pott 2009.
    pub fn mid(&self) -> DVector<f64> {
        (&self.lo + &self.hi) * 0.5
    }

    /// `min_i min(T_i - t_min_i, t_max_i - T_i)` \[N\]: the distance to the
    /// nearest bound, negative when some cable is outside its limits
    /// (`+inf` for no cables).
    ///
    /// # Panics
    /// If `t` does not have one entry per cable.
    pub fn margin(&self, t: &DVector<f64>) -> f64 {
        assert_eq!(t.len(), self.len(), "one tension per cable");
        (0..t.len())
            .map(|i| (t[i] - self.lo[i]).min(self.hi[i] - t[i]))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The objective of [`Method::Optimal`].
#[derive(Debug, Clone, PartialEq)]
pub enum Objective {
    /// Minimise `|T - f_ref|_2^2` (a QP).
    Nearest {
        /// Reference tensions \[N\]; `None` for `f_m = (t_min + t_max)/2`.
        f_ref: Option<DVector<f64>>,
    },
    /// Minimise `max_i T_i` (an LP).
    MinMax,
}

impl Default for Objective {
    /// [`Objective::Nearest`] to `f_m`.
    fn default() -> Self {
        Self::Nearest { f_ref: None }
    }
}

/// A tension distribution method.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// `n = k` only: the solve of `A^T T = -W` (LU).
    Unique,
    /// Pott 2009's closed form `T = f_m - pinv(A^T) (A^T f_m + W)`.
    ClosedForm,
    /// Pott 2014's improved closed form: fix the worst violating cable at its
    /// bound and repeat with the others.
    ImprovedClosedForm,
    /// The optimum of an [`Objective`] within the bounds (clarabel).
    Optimal(Objective),
}

impl Method {
    /// The method's name: `unique`, `closed-form`, `improved-closed-form` or
    /// `optimal` (both objectives).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Unique => "unique",
            Self::ClosedForm => "closed-form",
            Self::ImprovedClosedForm => "improved-closed-form",
            Self::Optimal(_) => "optimal",
        }
    }

    /// The method of a name of [`Method::as_str`]; `optimal` is
    /// [`Objective::Nearest`] to `f_m`.
    pub fn parse(name: &str) -> Result<Self, TensionError> {
        match name {
            "unique" => Ok(Self::Unique),
            "closed-form" => Ok(Self::ClosedForm),
            "improved-closed-form" => Ok(Self::ImprovedClosedForm),
            "optimal" => Ok(Self::Optimal(Objective::default())),
            other => Err(TensionError::UnknownMethod(other.to_string())),
        }
    }
}

impl std::str::FromStr for Method {
    type Err = TensionError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The result of a tension distribution.
#[derive(Debug, Clone, PartialEq)]
pub struct Distribution {
    /// Cable tensions `T` \[N\], one per cable; never NaN.
    pub tensions: DVector<f64>,
    /// Whether `t_min <= T <= t_max` holds and `|A^T T + W|_inf <=`
    /// [`EQUILIBRIUM_TOL`]` (1 + |W|_inf + max_j sum_i |A_ij T_i|)`.
    pub feasible: bool,
    /// `min_i min(T_i - t_min_i, t_max_i - T_i)` \[N\]; negative when some
    /// cable is outside its limits.
    pub margin_n: f64,
    /// Equilibrium residual `|A^T T + W|_inf` \[N or N m\].
    pub residual: f64,
    /// The method that produced it.
    pub method: Method,
}

/// The tension distribution of `method` for the Jacobian `a` (`n x K`), the
/// wrench `w` \[N, N m\] the cables must supply (`-A^T T = W`) and the limits.
pub fn distribute<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    method: &Method,
) -> Result<Distribution, TensionError> {
    match method {
        Method::Unique => unique(a, w, limits),
        Method::ClosedForm => closed_form(a, w, limits),
        Method::ImprovedClosedForm => improved_closed_form(a, w, limits),
        Method::Optimal(objective) => optimal(a, w, limits, objective),
    }
}

/// [`distribute`], except that when [`Method::Optimal`]'s solver or polish
/// fails ([`TensionError::SolverFailed`], [`TensionError::PolishFailed`]:
/// this happens at the boundary of the feasible set, where the feasible
/// tensions degenerate) the improved closed form's distribution is returned
/// instead (its `method` says so): the pose is then feasible only if that
/// one is, a conservative answer. This is the one feasibility test of the
/// workspace, of `cprrm pose` and of the interference-free workspace, so that
/// they agree at every pose.
///
/// Errors: as [`distribute`], except the two solver failures.
pub fn distribute_or_fallback<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    method: &Method,
) -> Result<Distribution, TensionError> {
    match distribute(a, w, limits, method) {
        Err(TensionError::SolverFailed { .. } | TensionError::PolishFailed { .. })
            if matches!(method, Method::Optimal(_)) =>
        {
            improved_closed_form(a, w, limits)
        }
        other => other,
    }
}

/// Largest tension ratio `max T / min T` that [`wrench_closure`] looks for.
pub const CLOSURE_RATIO: f64 = 1e9;

/// Whether the cables of `a` are in wrench closure (CASPR's
/// `WrenchClosure`, Pott's "force closure"): every wrench can be balanced by
/// positive tensions, i.e. `A` has rank `k` and some `T > 0` has
/// `A^T T = 0`. Decided by the LP of [`optimal`] ([`Objective::MinMax`])
/// for `W = 0` and the limits `1 <= T <= `[`CLOSURE_RATIO`] (the problem is
/// scale-free: a `T > 0` exists iff one with `min T = 1` does), so a closure
/// that needs a tension ratio above `1e9` is reported as none.
///
/// Errors: the input errors of [`distribute`] (a non-finite `A`); a
/// rank-deficient `A` is `Ok(false)`.
pub fn wrench_closure<const K: usize>(a: &CableJacobian<K>) -> Result<bool, TensionError> {
    let limits = TensionLimits::uniform(a.nrows(), 1.0, CLOSURE_RATIO)?;
    match distribute_or_fallback(
        a,
        &SVector::<f64, K>::zeros(),
        &limits,
        &Method::Optimal(Objective::MinMax),
    ) {
        Ok(d) => Ok(d.feasible),
        Err(TensionError::RankDeficient { .. }) => Ok(false),
        Err(e) => Err(e),
    }
}

/// `n = k`: the solve of `A^T T = -W` (LU), feasible if and only if it is
/// within the limits.
///
/// Errors: [`TensionError::NotSquare`] for `n != k`,
/// [`TensionError::Singular`] for a singular `A`, and the input errors.
pub fn unique<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
) -> Result<Distribution, TensionError> {
    let p = Problem::new(a, w, limits)?;
    if p.n() != K {
        return Err(TensionError::NotSquare { n: p.n(), k: K });
    }
    // The LU's pivots tell a singular A (cheaper than the SVD the
    // rectangular methods need): the ratio of the smallest to the largest.
    let lu = p.a.transpose().lu();
    let d = lu.u().diagonal().map(f64::abs);
    let (d_min, d_max) = (d.min(), d.max());
    let ratio = if d_max > 0.0 { d_min / d_max } else { 0.0 };
    if !(ratio > RANK_TOL) {
        return Err(TensionError::Singular { k: K, ratio });
    }
    let t = lu
        .solve(&(-&p.w))
        .filter(|t| t.iter().all(|v| v.is_finite()))
        .ok_or(TensionError::Singular { k: K, ratio: 0.0 })?;
    Ok(p.finish(t, Method::Unique))
}

/// Pott 2009's closed form `T = f_m - pinv(A^T) (A^T f_m + W)` with
/// `f_m = (t_min + t_max)/2`: the equilibrium nearest to `f_m`, feasible if it
/// is within the limits. The unclipped `T` is returned either way.
///
/// Errors: [`TensionError::RankDeficient`] when `A^T` does not have rank `k`
/// (including `n < k`), and the input errors.
pub fn closed_form<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
) -> Result<Distribution, TensionError> {
    let p = Problem::new(a, w, limits)?;
    let t = p.closed_form_full()?;
    Ok(p.finish(t, Method::ClosedForm))
}

/// Pott 2014's improved closed form: start from the closed form; while some
/// cable violates its limits, fix the one with the largest violation at the
/// violated bound, move its force into the wrench and redo the closed form
/// over the remaining cables (with their own `f_m`).
///
/// It gives up when the remaining cables no longer span `k` dimensions (fewer
/// than `k` left, or rank deficient) and returns the last, unclipped solution
/// (in equilibrium, outside the limits) with `feasible = false`. It equals the
/// closed form whenever that is feasible.
///
/// Errors: as [`closed_form`].
pub fn improved_closed_form<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
) -> Result<Distribution, TensionError> {
    let p = Problem::new(a, w, limits)?;
    let t = p.improved_closed_form()?;
    Ok(p.finish(t, Method::ImprovedClosedForm))
}

/// The optimal distribution of `objective` within the limits, by the
/// interior-point solver clarabel:
///
/// - [`Objective::Nearest`]: minimise `|T - f_ref|_2^2` subject to
///   `-A^T T = W` and the limits (a QP);
/// - [`Objective::MinMax`]: minimise `t` subject to `T_i <= t`, `-A^T T = W`
///   and the limits (an LP).
///
/// The solver meets the equilibrium to about `1e-8` only, so its solution is
/// polished: clipped to the limits, cables within `1e-7 (1 + max T)` of a bound
/// fixed there, and the residual removed by the least-norm correction of the
/// other cables (repeated when that pushes a cable over a bound; alternating
/// projections onto the equilibrium and the box as a last resort). The
/// result is then checked like every other: in the limits and in equilibrium
/// to [`EQUILIBRIUM_TOL`].
///
/// When the solver reports the problem (primal) infeasible, the result is the
/// improved closed form's ([`improved_closed_form`]): in equilibrium, outside
/// the limits, `feasible = false`; should that one be feasible after all (the
/// solver's certificate is approximate), it is returned as feasible.
///
/// Errors: as [`closed_form`] (a rank-deficient `A` is rejected, as by the
/// closed forms); [`TensionError::DimensionMismatch`] or
/// [`TensionError::NonFiniteReference`] for a bad `f_ref`;
/// [`TensionError::SolverFailed`] when the solver stops on an iteration limit
/// or a numerical error; [`TensionError::PolishFailed`] when the polish cannot
/// reach the equilibrium within the limits.
pub fn optimal<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    objective: &Objective,
) -> Result<Distribution, TensionError> {
    let p = Problem::new(a, w, limits)?;
    let all: Vec<usize> = (0..p.n()).collect();
    PinvT::new(&p.a, &all).map_err(|ratio| p.rank_deficient(ratio))?;
    let method = Method::Optimal(objective.clone());
    let x = match objective {
        Objective::Nearest { f_ref } => {
            let f_ref = match f_ref {
                None => limits.mid(),
                Some(f) => {
                    if f.len() != p.n() {
                        return Err(TensionError::DimensionMismatch {
                            what: "reference tensions",
                            cables: p.n(),
                            got: f.len(),
                        });
                    }
                    if let Some(i) = f.iter().position(|v| !v.is_finite()) {
                        return Err(TensionError::NonFiniteReference {
                            cable: i + 1,
                            value: f[i],
                        });
                    }
                    f.clone()
                }
            };
            p.solve_qp(Some(&f_ref))?
        }
        Objective::MinMax => p.solve_qp(None)?,
    };
    match x {
        Some(x) => {
            let t = p.polish(x)?;
            Ok(p.finish(t, method))
        }
        None => {
            let t = p.improved_closed_form()?;
            Ok(p.finish(t, method))
        }
    }
}

/// The input checks of every method: one limit per cable, finite `A` and
/// `W`, magnitudes up to [`MAX_MAGNITUDE`].
fn check_inputs<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
) -> Result<(), TensionError> {
    let n = a.nrows();
    if limits.len() != n {
        return Err(TensionError::DimensionMismatch {
            what: "tension limits",
            cables: n,
            got: limits.len(),
        });
    }
    for i in 0..n {
        for j in 0..K {
            let value = a[(i, j)];
            if !value.is_finite() {
                return Err(TensionError::NonFiniteJacobian {
                    cable: i + 1,
                    column: j + 1,
                    value,
                });
            }
        }
    }
    if let Some(j) = w.iter().position(|v| !v.is_finite()) {
        return Err(TensionError::NonFiniteWrench {
            component: j + 1,
            value: w[j],
        });
    }
    if let Some(j) = w.iter().position(|v| v.abs() > MAX_MAGNITUDE) {
        return Err(TensionError::TooLarge {
            what: format!("wrench component {}", j + 1),
            value: w[j],
            max: MAX_MAGNITUDE,
        });
    }
    if let Some(i) = limits.hi().iter().position(|v| *v > MAX_MAGNITUDE) {
        return Err(TensionError::TooLarge {
            what: format!("tension limit of cable {}", i + 1),
            value: limits.hi()[i],
            max: MAX_MAGNITUDE,
        });
    }
    Ok(())
}

/// [`TensionError::RankDeficient`] when the rows of `a` do not span `K`
/// dimensions by [`RANK_TOL`] (the SVD test of the closed forms and of
/// [`optimal`]), or the input error; `None` for a full rank.
fn rank_deficiency<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
) -> Option<TensionError> {
    let p = match Problem::new(a, w, limits) {
        Ok(p) => p,
        Err(e) => return Some(e),
    };
    let all: Vec<usize> = (0..p.n()).collect();
    PinvT::new(&p.a, &all)
        .err()
        .map(|ratio| p.rank_deficient(ratio))
}

/// The improved closed form's distribution, named `method`: the answer of
/// [`optimal`] for an infeasible QP.
fn improved_closed_form_of<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    method: Method,
) -> Result<Distribution, TensionError> {
    let p = Problem::new(a, w, limits)?;
    let t = p.improved_closed_form()?;
    Ok(p.finish(t, method))
}

/// [`optimal`]'s nearest QP solved by clarabel to tolerances of `1e-12`
/// (its defaults are `1e-8`), polished the same way: the reference the
/// tests hold the active-set solver to.
#[cfg(test)]
pub(crate) fn optimal_tight<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    f_ref: &DVector<f64>,
) -> Result<Distribution, TensionError> {
    let p = Problem::new(a, w, limits)?;
    let settings = DefaultSettings {
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        tol_ktratio: 1e-10,
        max_iter: 500,
        ..DefaultSettings::default()
    };
    let method = Method::Optimal(Objective::Nearest {
        f_ref: Some(f_ref.clone()),
    });
    match p.solve_qp_to(Some(f_ref), settings)? {
        Some(x) => {
            let t = p.polish(x)?;
            Ok(p.finish(t, method))
        }
        None => {
            let t = p.improved_closed_form()?;
            Ok(p.finish(t, method))
        }
    }
}

/// The checked problem, in dynamic matrices.
struct Problem<'l> {
    /// `A`, `n x k`.
    a: DMatrix<f64>,
    /// `W`, `k`.
    w: DVector<f64>,
    limits: &'l TensionLimits,
}

/// `pinv(A_F^T)` for the rows `F` of `A`, from the thin SVD
/// `A_F = U S V^T`: `pinv(A_F^T) = U S^-1 V^T`.
struct PinvT {
    u: DMatrix<f64>,
    s_inv: DVector<f64>,
    v_t: DMatrix<f64>,
}

impl PinvT {
    /// The pseudo-inverse of the transposed rows `rows` of `a`, or the ratio
    /// `sigma_min / sigma_max` when they do not span `k` dimensions.
    fn new(a: &DMatrix<f64>, rows: &[usize]) -> Result<Self, f64> {
        let k = a.ncols();
        if rows.len() < k || k == 0 {
            return Err(0.0);
        }
        let a_f = a.select_rows(rows);
        let svd = a_f.svd(true, true);
        let s = &svd.singular_values;
        let s_max = s.max();
        let s_min = s.min();
        let ratio = if s_max > 0.0 { s_min / s_max } else { 0.0 };
        if !(ratio > RANK_TOL) {
            return Err(ratio);
        }
        match (svd.u, svd.v_t) {
            (Some(u), Some(v_t)) => Ok(Self {
                u,
                s_inv: s.map(|v| 1.0 / v),
                v_t,
            }),
            _ => Err(0.0),
        }
    }

    /// `pinv(A_F^T) y` for a `k`-vector `y`: the least-norm `x` with
    /// `A_F^T x = y`.
    fn apply(&self, y: &DVector<f64>) -> DVector<f64> {
        &self.u * (&self.v_t * y).component_mul(&self.s_inv)
    }
}

impl<'l> Problem<'l> {
    fn new<const K: usize>(
        a: &CableJacobian<K>,
        w: &SVector<f64, K>,
        limits: &'l TensionLimits,
    ) -> Result<Self, TensionError> {
        check_inputs(a, w, limits)?;
        let n = a.nrows();
        Ok(Self {
            a: DMatrix::from_column_slice(n, K, a.as_slice()),
            w: DVector::from_column_slice(w.as_slice()),
            limits,
        })
    }

    fn n(&self) -> usize {
        self.a.nrows()
    }

    fn k(&self) -> usize {
        self.a.ncols()
    }

    fn rank_deficient(&self, ratio: f64) -> TensionError {
        TensionError::RankDeficient {
            n: self.n(),
            k: self.k(),
            ratio,
        }
    }

    /// `A^T T + W`.
    fn residual_vec(&self, t: &DVector<f64>) -> DVector<f64> {
        self.a.tr_mul(t) + &self.w
    }

    /// The absolute equilibrium tolerance for the tensions `t`: relative to
    /// the wrench and to the cable forces summed ([`EQUILIBRIUM_TOL`]).
    fn eq_tol(&self, t: &DVector<f64>) -> f64 {
        let forces = (0..self.k())
            .map(|j| {
                (0..self.n())
                    .map(|i| (self.a[(i, j)] * t[i]).abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        EQUILIBRIUM_TOL * (1.0 + self.w.amax() + forces)
    }

    fn finish(&self, t: DVector<f64>, method: Method) -> Distribution {
        debug_assert!(t.iter().all(|v| v.is_finite()));
        let residual = self.residual_vec(&t).amax();
        let margin_n = self.limits.margin(&t);
        Distribution {
            feasible: margin_n >= 0.0 && residual <= self.eq_tol(&t),
            tensions: t,
            margin_n,
            residual,
            method,
        }
    }

    /// The closed form over the cables `free`, the others held at the
    /// tensions of `t`: returns the free cables' tensions, in the order of
    /// `free`, or the rank ratio when they do not span `k`.
    fn closed_form_subset(&self, t: &DVector<f64>, free: &[usize]) -> Result<DVector<f64>, f64> {
        let pinv = PinvT::new(&self.a, free)?;
        // The wrench left for the free cables: A_F^T T_F = -(W + A_X^T T_X).
        let mut w_eff = self.w.clone();
        let mut is_free = vec![false; self.n()];
        for &i in free {
            is_free[i] = true;
        }
        for i in (0..self.n()).filter(|&i| !is_free[i]) {
            w_eff += self.a.row(i).transpose() * t[i];
        }
        let lo = self.limits.lo();
        let hi = self.limits.hi();
        let f_m = DVector::from_iterator(free.len(), free.iter().map(|&i| 0.5 * (lo[i] + hi[i])));
        let a_f = self.a.select_rows(free);
        let mut t_f = &f_m - pinv.apply(&(a_f.tr_mul(&f_m) + &w_eff));
        // One step of iterative refinement of the equilibrium.
        let r = a_f.tr_mul(&t_f) + &w_eff;
        t_f -= pinv.apply(&r);
        Ok(t_f)
    }

    fn closed_form_full(&self) -> Result<DVector<f64>, TensionError> {
        let all: Vec<usize> = (0..self.n()).collect();
        self.closed_form_subset(&DVector::zeros(self.n()), &all)
            .map_err(|ratio| self.rank_deficient(ratio))
    }

    fn improved_closed_form(&self) -> Result<DVector<f64>, TensionError> {
        let lo = self.limits.lo();
        let hi = self.limits.hi();
        let mut t = self.closed_form_full()?;
        let mut free: Vec<usize> = (0..self.n()).collect();
        loop {
            // The free cable that violates its limits most, and the bound.
            let worst = free
                .iter()
                .enumerate()
                .map(|(j, &i)| {
                    let below = lo[i] - t[i];
                    let above = t[i] - hi[i];
                    if below >= above {
                        (j, below, lo[i])
                    } else {
                        (j, above, hi[i])
                    }
                })
                .filter(|&(_, violation, _)| violation > 0.0)
                .max_by(|x, y| x.1.total_cmp(&y.1));
            let Some((j, _, bound)) = worst else {
                return Ok(t);
            };
            let mut next = t.clone();
            next[free[j]] = bound;
            let mut rest = free.clone();
            rest.remove(j);
            match self.closed_form_subset(&next, &rest) {
                Ok(t_rest) => {
                    for (&i, &v) in rest.iter().zip(t_rest.iter()) {
                        next[i] = v;
                    }
                    t = next;
                    free = rest;
                }
                // The remaining cables do not span k: give up with the last
                // solution, which is in equilibrium.
                Err(_) => return Ok(t),
            }
        }
    }

    /// Solve the QP (`f_ref` given: nearest) or the LP (`None`: min-max) with
    /// clarabel. `Ok(None)` when the solver finds the problem infeasible.
    fn solve_qp(&self, f_ref: Option<&DVector<f64>>) -> Result<Option<DVector<f64>>, TensionError> {
        self.solve_qp_to(f_ref, DefaultSettings::default())
    }

    /// [`Problem::solve_qp`] with clarabel's `settings` (its defaults, or
    /// tighter tolerances for the tests' reference solutions).
    fn solve_qp_to(
        &self,
        f_ref: Option<&DVector<f64>>,
        settings: DefaultSettings<f64>,
    ) -> Result<Option<DVector<f64>>, TensionError> {
        let n = self.n();
        let k = self.k();
        let lo = self.limits.lo();
        let hi = self.limits.hi();
        // Variables x = T (nearest) or x = [T; t] (min-max).
        let nx = if f_ref.is_some() { n } else { n + 1 };
        let (p_mat, q) = match f_ref {
            // |T - f|^2 / 2 = T^T T / 2 - f^T T + const.
            Some(f) => (
                CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), vec![1.0; n]),
                f.iter().map(|v| -v).collect::<Vec<_>>(),
            ),
            None => {
                let mut q = vec![0.0; nx];
                q[n] = 1.0;
                (CscMatrix::zeros((nx, nx)), q)
            }
        };
        // Constraints A_c x + s = b: k equalities (zero cone), then the
        // inequalities (non-negative cone): T <= hi, -T <= -lo, T - t <= 0.
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        for j in 0..k {
            for i in 0..n {
                if self.a[(i, j)] != 0.0 {
                    rows.push(j);
                    cols.push(i);
                    vals.push(self.a[(i, j)]);
                }
            }
            b.push(-self.w[j]);
        }
        let mut m = k;
        for i in 0..n {
            rows.push(m);
            cols.push(i);
            vals.push(1.0);
            b.push(hi[i]);
            m += 1;
            rows.push(m);
            cols.push(i);
            vals.push(-1.0);
            b.push(-lo[i]);
            m += 1;
        }
        if f_ref.is_none() {
            for i in 0..n {
                rows.push(m);
                cols.push(i);
                vals.push(1.0);
                rows.push(m);
                cols.push(n);
                vals.push(-1.0);
                b.push(0.0);
                m += 1;
            }
        }
        let a_c = CscMatrix::new_from_triplets(m, nx, rows, cols, vals);
        let cones = [
            SupportedConeT::ZeroConeT(k),
            SupportedConeT::NonnegativeConeT(m - k),
        ];
        let settings = DefaultSettings {
            verbose: false,
            ..settings
        };
        let mut solver =
            DefaultSolver::new(&p_mat, &q, &a_c, &b, &cones, settings).map_err(|e| {
                TensionError::SolverFailed {
                    status: e.to_string(),
                }
            })?;
        solver.solve();
        let status = solver.solution.status;
        match status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = DVector::from_iterator(n, solver.solution.x.iter().take(n).copied());
                if x.iter().all(|v| v.is_finite()) {
                    Ok(Some(x))
                } else {
                    Err(TensionError::SolverFailed {
                        status: format!("{status} with a non-finite solution"),
                    })
                }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(None),
            other => Err(TensionError::SolverFailed {
                status: other.to_string(),
            }),
        }
    }

    /// Move the solver's `x` onto the equilibrium within the limits.
    fn polish(&self, x: DVector<f64>) -> Result<DVector<f64>, TensionError> {
        let n = self.n();
        let lo = self.limits.lo();
        let hi = self.limits.hi();
        let snap = 1e-7 * (1.0 + x.amax());
        let mut t = x;
        let mut fixed = vec![false; n];
        for i in 0..n {
            if t[i] <= lo[i] + snap {
                t[i] = lo[i];
                fixed[i] = true;
            } else if t[i] >= hi[i] - snap {
                t[i] = hi[i];
                fixed[i] = true;
            }
        }
        let start = t.clone();
        // Active set: correct the free cables by the least-norm step; a cable
        // that the step pushes over a bound is fixed there and the step redone.
        for _ in 0..=n {
            let free: Vec<usize> = (0..n).filter(|&i| !fixed[i]).collect();
            let Ok(pinv) = PinvT::new(&self.a, &free) else {
                break;
            };
            for _ in 0..2 {
                let step = pinv.apply(&self.residual_vec(&t));
                for (&i, &d) in free.iter().zip(step.iter()) {
                    t[i] -= d;
                }
            }
            let mut moved = false;
            for &i in &free {
                if t[i] < lo[i] {
                    t[i] = lo[i];
                    fixed[i] = true;
                    moved = true;
                } else if t[i] > hi[i] {
                    t[i] = hi[i];
                    fixed[i] = true;
                    moved = true;
                }
            }
            if !moved && self.residual_vec(&t).amax() <= self.eq_tol(&t) {
                return Ok(t);
            }
        }
        // Last resort: alternating projections onto the equilibrium (all
        // cables) and the box, from the clipped solver solution.
        let all: Vec<usize> = (0..n).collect();
        let pinv = PinvT::new(&self.a, &all).map_err(|ratio| self.rank_deficient(ratio))?;
        let mut t = start;
        let mut residual = self.residual_vec(&t).amax();
        for _ in 0..1000 {
            if residual <= self.eq_tol(&t) {
                return Ok(t);
            }
            t -= pinv.apply(&self.residual_vec(&t));
            for i in 0..n {
                t[i] = t[i].clamp(lo[i], hi[i]);
            }
            residual = self.residual_vec(&t).amax();
        }
        Err(TensionError::PolishFailed { residual })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};
    use proptest::prelude::*;

    const G: f64 = 9.81;

    /// `A` of a point mass at `p` hung from `anchors`: rows `e_i^T`, `e_i`
    /// the unit vector from anchor `i` to `p`.
    fn point_mass_jacobian(anchors: &[Vector3<f64>], p: &Vector3<f64>) -> CableJacobian<3> {
        let rows: Vec<_> = anchors
            .iter()
            .map(|a| (p - a).normalize().transpose())
            .collect();
        CableJacobian::<3>::from_rows(&rows)
    }

    /// `|A^T T + W|_inf`, computed here, not by the module.
    fn residual_of(a: &CableJacobian<3>, w: &Vector3<f64>, t: &DVector<f64>) -> f64 {
        let mut r = *w;
        for i in 0..a.nrows() {
            for c in 0..3 {
                r[c] += a[(i, c)] * t[i];
            }
        }
        r.amax()
    }

    fn within(limits: &TensionLimits, t: &DVector<f64>) -> bool {
        (0..t.len()).all(|i| limits.lo()[i] <= t[i] && t[i] <= limits.hi()[i])
    }

    fn all_methods() -> [Method; 4] {
        [
            Method::ClosedForm,
            Method::ImprovedClosedForm,
            Method::Optimal(Objective::Nearest { f_ref: None }),
            Method::Optimal(Objective::MinMax),
        ]
    }

    /// Pott 2009 in the literature's notation, from nalgebra's SVD
    /// pseudo-inverse: `AT = -A`, `w = -W`,
    /// `T = f_m - pinv(AT^T) (AT^T f_m + w)`.
    fn pott_closed_form(
        a: &CableJacobian<3>,
        w: &Vector3<f64>,
        f_m: &DVector<f64>,
    ) -> DVector<f64> {
        let at = -DMatrix::from_fn(a.nrows(), 3, |i, j| a[(i, j)]);
        let w_ext = -DVector::from_column_slice(w.as_slice());
        let at_t = at.transpose();
        let pinv = at_t.clone().pseudo_inverse(1e-14).expect("svd");
        f_m - pinv * (at_t * f_m + w_ext)
    }

    /// A random point-mass robot: 4 to 8 anchors on the upper edges of the box
    /// `[-hx, hx] x [-hy, hy] x [-hz, 0]` (the 4 corners first, then points on
    /// the edges), a platform point inside it below the anchors, a wrench near
    /// the gravity wrench `[0, 0, m g]`, and per-cable limits.
    #[derive(Debug, Clone)]
    struct Case {
        anchors: Vec<Vector3<f64>>,
        p: Vector3<f64>,
        w: Vector3<f64>,
        limits: TensionLimits,
    }

    fn case() -> impl Strategy<Value = Case> {
        (
            (0.5f64..3.0, 0.5f64..3.0, 0.5f64..3.0),
            prop::collection::vec((0usize..4, 0.05f64..0.95), 0..=4),
            (-0.8f64..0.8, -0.8f64..0.8, 0.1f64..0.95),
            0.5f64..20.0,
            (-0.3f64..0.3, -0.3f64..0.3, -0.3f64..0.3),
            prop::collection::vec((0.0f64..5.0, 10.0f64..400.0), 8),
        )
            .prop_map(
                |((hx, hy, hz), edges, (px, py, pz), m, (dx, dy, dz), lims)| {
                    let corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)];
                    let mut anchors: Vec<_> = corners
                        .iter()
                        .map(|&(x, y)| Vector3::new(x, y, 0.0))
                        .collect();
                    for (e, s) in edges {
                        let (x0, y0) = corners[e];
                        let (x1, y1) = corners[(e + 1) % 4];
                        anchors.push(Vector3::new(x0 + s * (x1 - x0), y0 + s * (y1 - y0), 0.0));
                    }
                    let n = anchors.len();
                    let p = Vector3::new(px * hx, py * hy, -pz * hz);
                    let mg = m * G;
                    let w = Vector3::new(dx * mg, dy * mg, (1.0 + dz) * mg);
                    let lo = DVector::from_iterator(n, lims.iter().take(n).map(|l| l.0));
                    let hi = DVector::from_iterator(n, lims.iter().take(n).map(|l| l.0 + l.1));
                    Case {
                        anchors,
                        p,
                        w,
                        limits: TensionLimits::new(lo, hi).expect("valid limits"),
                    }
                },
            )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn every_method_is_in_equilibrium_and_feasible_within_bounds(c in case()) {
            let a = point_mass_jacobian(&c.anchors, &c.p);
            let tol = 1e-10 * (c.w.norm() + 1.0);
            for method in all_methods() {
                let d = distribute(&a, &c.w, &c.limits, &method).expect("solves");
                prop_assert!(d.tensions.iter().all(|v| v.is_finite()), "{method}: NaN");
                let r = residual_of(&a, &c.w, &d.tensions);
                prop_assert!(r <= tol, "{method:?}: residual {r:e} > {tol:e}");
                // The reported residual is this one, up to the rounding of the sums.
                let rounding = 1e-12 * (1.0 + c.w.norm() + d.tensions.amax());
                prop_assert!((d.residual - r).abs() <= rounding, "{method}: residual field");
                prop_assert_eq!(d.feasible, within(&c.limits, &d.tensions), "{:?}", method);
                prop_assert_eq!(d.margin_n >= 0.0, d.feasible);
                prop_assert_eq!(&d.method, &method);
            }
        }

        #[test]
        fn closed_form_is_potts_formula(c in case()) {
            let a = point_mass_jacobian(&c.anchors, &c.p);
            let d = closed_form(&a, &c.w, &c.limits).expect("full rank");
            let expected = pott_closed_form(&a, &c.w, &c.limits.mid());
            let scale = 1.0 + expected.amax();
            prop_assert!((&d.tensions - &expected).amax() <= 1e-9 * scale,
                "closed form {} vs Pott {}", d.tensions, expected);
            prop_assert_eq!(d.feasible, within(&c.limits, &expected));
        }

        #[test]
        fn optimal_is_nearest_and_feasible_when_a_closed_form_is(c in case()) {
            let a = point_mass_jacobian(&c.anchors, &c.p);
            let f_m = c.limits.mid();
            let cf = closed_form(&a, &c.w, &c.limits).expect("full rank");
            let icf = improved_closed_form(&a, &c.w, &c.limits).expect("full rank");
            let opt = optimal(&a, &c.w, &c.limits, &Objective::default()).expect("solves");
            if cf.feasible || icf.feasible {
                prop_assert!(opt.feasible, "cf {} icf {} but optimal infeasible", cf.feasible, icf.feasible);
            }
            // The optimum is never farther from f_m than a feasible closed form
            // (which is the equilibrium nearest f_m, so they agree).
            let d_opt = (&opt.tensions - &f_m).norm();
            for other in [&cf, &icf] {
                if other.feasible {
                    let d_other = (&other.tensions - &f_m).norm();
                    prop_assert!(d_opt <= d_other + 1e-6 * (1.0 + d_other),
                        "optimal {d_opt} farther from f_m than {} {d_other}", other.method);
                }
            }
        }

        #[test]
        fn improved_closed_form_is_feasible_and_equal_when_closed_form_is(c in case()) {
            let a = point_mass_jacobian(&c.anchors, &c.p);
            let cf = closed_form(&a, &c.w, &c.limits).expect("full rank");
            let icf = improved_closed_form(&a, &c.w, &c.limits).expect("full rank");
            if cf.feasible {
                prop_assert!(icf.feasible);
                prop_assert!((&cf.tensions - &icf.tensions).amax() <= 1e-12 * (1.0 + cf.tensions.amax()));
            }
        }

        #[test]
        fn min_max_is_not_above_nearest(c in case()) {
            let a = point_mass_jacobian(&c.anchors, &c.p);
            let near = optimal(&a, &c.w, &c.limits, &Objective::default()).expect("solves");
            let mm = optimal(&a, &c.w, &c.limits, &Objective::MinMax).expect("solves");
            prop_assert_eq!(near.feasible, mm.feasible);
            if near.feasible {
                let (max_near, max_mm) = (near.tensions.max(), mm.tensions.max());
                prop_assert!(max_mm <= max_near + 1e-6 * (1.0 + max_near),
                    "min-max {max_mm} above nearest {max_near}");
            }
        }

        #[test]
        fn unique_is_the_direct_solve(
            (hx, hy, hz) in (0.5f64..3.0, 0.5f64..3.0, 0.5f64..3.0),
            (px, py, pz) in (-0.3f64..0.3, -0.3f64..0.3, 0.1f64..0.95),
            m in 0.5f64..20.0,
        ) {
            // Three anchors: two corners and the middle of the opposite edge.
            let anchors = [
                Vector3::new(-hx, -hy, 0.0),
                Vector3::new(hx, -hy, 0.0),
                Vector3::new(0.0, hy, 0.0),
            ];
            let p = Vector3::new(px * hx, py * hy, -pz * hz);
            let a = point_mass_jacobian(&anchors, &p);
            let w = Vector3::new(0.0, 0.0, m * G);
            let limits = TensionLimits::uniform(3, 0.0, 1e4).expect("valid");
            let d = unique(&a, &w, &limits).expect("regular");
            let a3 = Matrix3::from_fn(|i, j| a[(i, j)]);
            let direct = a3.transpose().try_inverse().expect("regular") * (-w);
            for i in 0..3 {
                prop_assert!((d.tensions[i] - direct[i]).abs() <= 1e-10 * (1.0 + direct.amax()));
            }
            // Inside the triangle of the anchors every cable pulls.
            prop_assert!(d.feasible);
            prop_assert!(d.tensions.iter().all(|&t| t > 0.0));
        }
    }

    fn square() -> [Vector3<f64>; 4] {
        [
            Vector3::new(1.0, 1.0, 0.0),
            Vector3::new(1.0, -1.0, 0.0),
            Vector3::new(-1.0, 1.0, 0.0),
            Vector3::new(-1.0, -1.0, 0.0),
        ]
    }

    #[test]
    fn symmetric_square_by_hand() {
        // Cables from (+-1, +-1, 0) to p = (0, 0, -1): each length sqrt(3),
        // e_i = (p - a_i)/sqrt(3) = (-+1, -+1, -1)/sqrt(3). The cables supply
        // -A^T T = -sum_i T_i e_i; its z component is sum_i T_i / sqrt(3), its
        // x and y components cancel for equal T_i. So -A^T T = [0, 0, m g]
        // with T_i = T gives 4 T / sqrt(3) = m g, T = m g sqrt(3) / 4
        // = m g / (4 (1/sqrt(3))).
        // The closed form with equal limits: f_m is the same for every cable,
        // A^T A = (4/3) I by symmetry, A^T f_m + W = [0, 0, m g - 4 f_m/sqrt(3)],
        // and pinv(A^T) = A (A^T A)^-1 = (3/4) A changes every cable by
        // (3/4)(-1/sqrt(3))(m g - 4 f_m/sqrt(3)): T_i = sqrt(3) m g / 4 again.
        let m = 2.5;
        let t_expected = m * G / (4.0 * (1.0 / 3f64.sqrt()));
        let a = point_mass_jacobian(&square(), &Vector3::new(0.0, 0.0, -1.0));
        let w = Vector3::new(0.0, 0.0, m * G);
        let limits = TensionLimits::uniform(4, 1.0, 50.0).expect("valid");
        for method in all_methods() {
            let d = distribute(&a, &w, &limits, &method).expect("solves");
            assert!(d.feasible, "{method}");
            for i in 0..4 {
                let tol = if matches!(method, Method::Optimal(_)) {
                    1e-6
                } else {
                    1e-12
                };
                assert!(
                    (d.tensions[i] - t_expected).abs() <= tol,
                    "{method}: cable {}: {} vs {t_expected}",
                    i + 1,
                    d.tensions[i]
                );
            }
            // The nearest bound is the lower one, 1 N.
            assert!((d.margin_n - (t_expected - 1.0)).abs() <= 1e-6);
        }
        // Four cables for three DOF: no unique solve.
        assert_eq!(
            unique(&a, &w, &limits),
            Err(TensionError::NotSquare { n: 4, k: 3 })
        );
    }

    #[test]
    fn improved_closed_form_fixes_the_violating_cable() {
        // Off-centre under the square, with the closed form's f_m = 50 N:
        // with lo = 0 and a light mass, the cable farthest from p needs to
        // push in the closed form; the improved closed form holds it at 0 N.
        let a = point_mass_jacobian(&square(), &Vector3::new(0.7, 0.7, -0.3));
        let w = Vector3::new(0.0, 0.0, 1.0 * G);
        let limits = TensionLimits::uniform(4, 0.0, 100.0).expect("valid");
        let cf = closed_form(&a, &w, &limits).unwrap();
        assert!(!cf.feasible && cf.margin_n < 0.0, "{}", cf.tensions);
        let icf = improved_closed_form(&a, &w, &limits).unwrap();
        assert!(icf.feasible, "{}", icf.tensions);
        assert!(icf.residual <= 1e-12 * (1.0 + w.norm()));
        // Cable 4 at (-1, -1, 0) is the far one; it sits at its bound.
        assert_eq!(icf.tensions[3], 0.0);
        let opt = optimal(&a, &w, &limits, &Objective::default()).unwrap();
        assert!(opt.feasible);
        let f_m = limits.mid();
        assert!((&opt.tensions - &f_m).norm() <= (&icf.tensions - &f_m).norm() + 1e-6);
    }

    #[test]
    fn wrenches_outside_the_cable_cone_are_infeasible_everywhere() {
        // Every cable pulls along -e_i = (+-1, +-1, 1)/sqrt(3): up, and at most
        // as much sideways (along x or y) as up. A downward wrench, or one
        // twice as much sideways as up, lies outside that cone.
        let m = 2.0;
        let a = point_mass_jacobian(&square(), &Vector3::new(0.0, 0.0, -1.0));
        let limits = TensionLimits::uniform(4, 1.0, 1000.0).expect("valid");
        for w in [
            Vector3::new(0.0, 0.0, -m * G),
            Vector3::new(2.0 * m * G, 0.0, m * G),
        ] {
            for method in all_methods() {
                let d = distribute(&a, &w, &limits, &method).expect("no error");
                assert!(!d.feasible, "{method} feasible for {w}");
                assert!(d.margin_n < 0.0, "{method}: margin {}", d.margin_n);
                assert!(d.tensions.iter().all(|v| v.is_finite()), "{method}: NaN");
                assert!(d.margin_n.is_finite() && d.residual.is_finite());
                // Still in equilibrium: only the bounds are broken.
                assert!(residual_of(&a, &w, &d.tensions) <= 1e-10 * (1.0 + w.norm()));
            }
            // Three of the cables, solved uniquely.
            let a3 = point_mass_jacobian(&square()[..3], &Vector3::new(0.0, 0.0, -1.0));
            let l3 = TensionLimits::uniform(3, 1.0, 1000.0).expect("valid");
            let d = unique(&a3, &w, &l3).expect("regular");
            assert!(!d.feasible && d.margin_n < 0.0 && d.tensions.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn singular_and_rank_deficient_jacobians_are_errors() {
        // The point on the anchor plane: every e_i is horizontal, A has rank 2.
        let a = point_mass_jacobian(&square(), &Vector3::new(0.2, 0.1, 0.0));
        let w = Vector3::new(0.0, 0.0, G);
        let limits = TensionLimits::uniform(4, 0.0, 100.0).unwrap();
        for method in all_methods() {
            assert!(
                matches!(
                    distribute(&a, &w, &limits, &method),
                    Err(TensionError::RankDeficient { n: 4, k: 3, .. })
                ),
                "{method}"
            );
        }
        let a3 = point_mass_jacobian(&square()[..3], &Vector3::new(0.2, 0.1, 0.0));
        let l3 = TensionLimits::uniform(3, 0.0, 100.0).unwrap();
        let e = unique(&a3, &w, &l3).unwrap_err();
        assert!(matches!(e, TensionError::Singular { k: 3, .. }), "{e}");
        assert!(e.to_string().contains("singular"), "{e}");
        // Two cables cannot span three dimensions.
        let a2 = point_mass_jacobian(&square()[..2], &Vector3::new(0.0, 0.0, -1.0));
        let l2 = TensionLimits::uniform(2, 0.0, 100.0).unwrap();
        assert!(matches!(
            closed_form(&a2, &w, &l2),
            Err(TensionError::RankDeficient { n: 2, k: 3, .. })
        ));
    }

    #[test]
    fn bad_inputs_are_errors_naming_the_value() {
        let e = TensionLimits::new(
            DVector::from_vec(vec![0.0, 5.0, 0.0]),
            DVector::from_vec(vec![10.0, 1.0, 10.0]),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "tension limits of cable 2: lo = 5 N > hi = 1 N"
        );
        assert_eq!(
            TensionLimits::uniform(2, -1.0, 1.0).unwrap_err(),
            TensionError::NegativeLimit { cable: 1, lo: -1.0 }
        );
        assert!(matches!(
            TensionLimits::new(
                DVector::from_element(2, 0.0),
                DVector::from_vec(vec![1.0, f64::NAN])
            ),
            Err(TensionError::LimitNotFinite { cable: 2, .. })
        ));
        assert!(matches!(
            TensionLimits::new(DVector::from_element(2, 0.0), DVector::from_element(3, 1.0)),
            Err(TensionError::LimitsLength { lo: 2, hi: 3 })
        ));

        let mut a = point_mass_jacobian(&square(), &Vector3::new(0.0, 0.0, -1.0));
        let w = Vector3::new(0.0, 0.0, G);
        let limits3 = TensionLimits::uniform(3, 0.0, 100.0).unwrap();
        for method in all_methods() {
            assert_eq!(
                distribute(&a, &w, &limits3, &method),
                Err(TensionError::DimensionMismatch {
                    what: "tension limits",
                    cables: 4,
                    got: 3
                })
            );
        }
        let limits = TensionLimits::uniform(4, 0.0, 100.0).unwrap();
        let e = distribute(
            &a,
            &Vector3::new(0.0, f64::NAN, G),
            &limits,
            &Method::ClosedForm,
        )
        .unwrap_err();
        assert!(
            matches!(e, TensionError::NonFiniteWrench { component: 2, .. }),
            "{e}"
        );
        let f_ref = Some(DVector::from_element(3, 1.0));
        assert!(matches!(
            optimal(&a, &w, &limits, &Objective::Nearest { f_ref }),
            Err(TensionError::DimensionMismatch {
                what: "reference tensions",
                ..
            })
        ));
        a[(2, 1)] = f64::NAN;
        for method in all_methods() {
            let e = distribute(&a, &w, &limits, &method).unwrap_err();
            assert!(
                matches!(
                    e,
                    TensionError::NonFiniteJacobian {
                        cable: 3,
                        column: 2,
                        ..
                    }
                ),
                "{e}"
            );
            assert!(e.to_string().contains("cable 3"), "{e}");
        }
    }

    #[test]
    fn nearest_follows_its_reference() {
        // With a reference inside the feasible set that is in equilibrium,
        // the nearest solution is the reference itself.
        let a = point_mass_jacobian(&square(), &Vector3::new(0.1, -0.2, -0.8));
        let limits = TensionLimits::uniform(4, 0.0, 100.0).unwrap();
        let f_ref = DVector::from_vec(vec![10.0, 20.0, 15.0, 12.0]);
        let w = -(a.transpose() * &f_ref);
        let d = optimal(
            &a,
            &w,
            &limits,
            &Objective::Nearest {
                f_ref: Some(f_ref.clone()),
            },
        )
        .unwrap();
        assert!(d.feasible);
        assert!((&d.tensions - &f_ref).amax() <= 1e-6, "{}", d.tensions);
    }

    #[test]
    fn six_dof_platform() {
        // A cube frame [-1, 1]^3 with 8 cables, the platform's attachment
        // points b_i on a 0.2 m cube, each turned by +-30 degrees about z
        // (the sign of x y, so that equal tensions exert no net moment): the
        // cables are skew and A has rank 6. R = I and row i is
        // [e_i^T, (b_i x e_i)^T].
        let mut rows = Vec::new();
        for &(x, y, z) in &[
            (1.0, 1.0, 1.0),
            (1.0, -1.0, 1.0),
            (-1.0, 1.0, 1.0),
            (-1.0, -1.0, 1.0),
            (1.0, 1.0, -1.0),
            (1.0, -1.0, -1.0),
            (-1.0, 1.0, -1.0),
            (-1.0, -1.0, -1.0),
        ] {
            let anchor = Vector3::new(x, y, z);
            let b = nalgebra::Rotation3::from_axis_angle(
                &Vector3::z_axis(),
                (x * y) * 30f64.to_radians(),
            ) * (anchor * 0.1);
            let e = (b - anchor).normalize();
            let moment = b.cross(&e);
            rows.push(nalgebra::RowSVector::<f64, 6>::from_row_slice(&[
                e.x, e.y, e.z, moment.x, moment.y, moment.z,
            ]));
        }
        let a = CableJacobian::<6>::from_rows(&rows);
        let m = 3.0;
        let w = SVector::<f64, 6>::from_row_slice(&[1.0, -2.0, m * G, 0.1, 0.2, -0.3]);
        let limits = TensionLimits::uniform(8, 5.0, 500.0).unwrap();
        for method in all_methods() {
            let d = distribute(&a, &w, &limits, &method).expect("rank 6");
            assert!(d.feasible, "{method}: {}", d.tensions);
            let r = (a.transpose() * &d.tensions + w).amax();
            assert!(r <= 1e-10 * (1.0 + w.norm()), "{method}: residual {r:e}");
        }
        assert!(matches!(
            unique(&a, &w, &limits),
            Err(TensionError::NotSquare { n: 8, k: 6 })
        ));
    }

    #[test]
    fn method_names_round_trip() {
        for method in [
            Method::Unique,
            Method::ClosedForm,
            Method::ImprovedClosedForm,
        ] {
            assert_eq!(Method::parse(method.as_str()), Ok(method.clone()));
        }
        assert_eq!(
            "optimal".parse::<Method>(),
            Ok(Method::Optimal(Objective::Nearest { f_ref: None }))
        );
        assert_eq!(Method::Optimal(Objective::MinMax).as_str(), "optimal");
        assert!(matches!(
            Method::parse("pott"),
            Err(TensionError::UnknownMethod(_))
        ));
    }

    #[test]
    fn fully_prescribed_tensions() {
        // t_min = t_max = the symmetric solution m g sqrt(3) / 4 of the square:
        // the bounds leave a single point, which is in equilibrium.
        let m = 1.5;
        let t0 = m * G * 3f64.sqrt() / 4.0;
        let a = point_mass_jacobian(&square(), &Vector3::new(0.0, 0.0, -1.0));
        let w = Vector3::new(0.0, 0.0, m * G);
        let limits = TensionLimits::uniform(4, t0, t0).unwrap();
        for method in all_methods() {
            let d = distribute(&a, &w, &limits, &method).expect("solves");
            assert!(d.feasible, "{method}: {}", d.tensions);
            assert!(
                d.tensions.iter().all(|&t| t == t0),
                "{method}: {}",
                d.tensions
            );
            assert_eq!(d.margin_n, 0.0);
        }
        // A little more weight and the point is no longer in equilibrium.
        let heavier = Vector3::new(0.0, 0.0, 1.01 * m * G);
        for method in all_methods() {
            let d = distribute(&a, &heavier, &limits, &method).expect("solves");
            assert!(!d.feasible && d.margin_n < 0.0, "{method}: {}", d.tensions);
        }
    }
}
