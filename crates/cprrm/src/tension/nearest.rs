//! The dedicated solver of the nearest-tension QP ([`Objective::Nearest`]):
//!
//! ```text
//! minimise |T - f|^2 / 2   subject to   -A^T T = W,   t_min <= T <= t_max,
//! ```
//!
//! `n` cables, `k` degrees of freedom, a dense `n x k` `A` with `n` about
//! 4 to 12 and `k` 3 or 6.
//!
//! # Why not clarabel
//!
//! The crate's QPs and LPs go to clarabel ([`optimal`]). This one QP is
//! solved at every right-hand-side evaluation of a closed loop whose
//! feedforward uses [`Method::Optimal`] (the `ipanema1` preset), and at
//! every sample of the reference check. Measured with callgrind on
//! `cprrm simulate --preset ipanema1 --no-figures --quiet` (8 cables,
//! 3R3T; 4769 right-hand sides, 5001 samples, 5001 check samples):
//! clarabel's interior point with its sparse LDL and the polish took
//! 10.66 G of the run's 11.28 G instructions, about 720 000 instructions a
//! QP (it sets up, orders and factors a sparse KKT system each call). The
//! active-set method below solves the same QP to round-off in about 8 900
//! instructions a call in that run (13 975 calls, of which 15 needed the
//! cold start: the previous active set settled the others; the input
//! checks, the rank test and the check of the optimality conditions
//! included), 80 times fewer; it allocates nothing once its buffers have
//! the robot's size, and it is exact (no polish). The whole run went from
//! 11.28 G to 0.74 G instructions: `docs/performance.md`, "ipanema1 closed
//! loop (issue 17)".
//!
//! # The method
//!
//! Goldfarb and Idnani's dual active-set method (1983) for the Hessian `I`,
//! with the structure of the constraints used: the `k` equalities are
//! always active; a bound constraint is a cable held at `t_min` or `t_max`.
//! For the free cables `F` and the held cables `X` (at their bounds `T_X`)
//! the equality-constrained minimum is
//!
//! ```text
//! (A_F^T A_F) mu = -W - A_X^T T_X - A_F^T f_F,   T_F = f_F + A_F mu,
//! ```
//!
//! (for `X` empty, Pott 2009's closed form about `f`), and the multiplier
//! of a held cable `j` is `nu_j = s_j (T_j - f_j - a_j^T mu)` (`s_j = +1`
//! at `t_min`, `-1` at `t_max`). The method starts from `X` empty, adds the
//! most violated bound of a free cable, drops a held cable whose multiplier
//! would turn negative, and stops when no free cable violates its bounds:
//! finitely many steps, and a bound that cannot be added (its normal in the
//! span of the active ones, no held cable to drop) proves the QP
//! infeasible. The result is then recomputed from the final active set
//! alone and checked (free cables within the bounds, every `nu_j >= 0`), so
//! its bits do not depend on the path that found the set.
//!
//! A warm start tries the previous solve's active set first: along a
//! trajectory the set rarely changes, and one `k x k` solve and the check
//! settle the QP.
//!
//! Where the check fails (round-off on an ill-conditioned `A`) the solver
//! hands the QP to clarabel ([`optimal`]), so the answer is never worse
//! than before; an infeasible QP gets [`optimal`]'s answer for one, the
//! improved closed form's tensions with `feasible = false`.

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use super::{
    check_inputs, improved_closed_form_of, optimal, rank_deficiency, CableJacobian, Distribution,
    Method, Objective, TensionError, TensionLimits, EQUILIBRIUM_TOL,
};

/// Where a cable is in the active set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bound {
    Free,
    /// Held at `t_min` (`s = +1`).
    Lo,
    /// Held at `t_max` (`s = -1`).
    Hi,
}

impl Bound {
    /// The sign `s` of the bound's normal `s e_i`.
    fn sign(self) -> f64 {
        match self {
            Bound::Lo => 1.0,
            Bound::Hi => -1.0,
            Bound::Free => 0.0,
        }
    }
}

/// How a solve of the active-set method ended.
enum Outcome {
    /// Solved: the tensions are in the solver.
    Optimal,
    /// Proven infeasible.
    Infeasible,
    /// Round-off trouble (or the iteration cap): hand it to clarabel.
    Trouble,
}

/// The summary of a distribution whose tensions are in a
/// [`TensionSolver`] ([`TensionSolver::tensions`]): the fields of
/// [`Distribution`] but the tensions and the method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solved {
    /// As [`Distribution::feasible`].
    pub feasible: bool,
    /// As [`Distribution::margin_n`] \[N\].
    pub margin_n: f64,
    /// As [`Distribution::residual`] \[N or N m\].
    pub residual: f64,
}

/// A tension distribution with its buffers kept from one call to the next:
/// [`distribute`](super::distribute)'s answers, with [`Method::Optimal`]'s
/// nearest QP solved by the dedicated active-set method of this module
/// (warm-started from the last call's active set) instead of clarabel.
/// Once its buffers have the robot's size, a nearest QP allocates nothing.
///
/// One solver per run (or thread): the warm start makes it stateful, and a
/// run that owns its solver gets the same numbers whatever else runs.
#[derive(Debug, Clone, Default)]
pub struct TensionSolver {
    /// The active set of the last solve (the warm start).
    set: Vec<Bound>,
    /// The active set being worked on.
    work: Vec<Bound>,
    /// Tensions of the last solve \[N\].
    t: Vec<f64>,
    /// The reference tensions `f` \[N\].
    f: Vec<f64>,
    /// Multipliers of the held cables \[N\].
    u: Vec<f64>,
    /// Dual step directions of the held cables.
    r: Vec<f64>,
}

/// Iterations of the active-set method per cable before it gives up (to
/// clarabel); it needs about one per cable that ends at a bound.
const ITERATIONS_PER_CABLE: usize = 8;

/// A bound whose normal is this close to the span of the active normals
/// (`1 - a_i^T (A_F^T A_F)^-1 a_i`, between 0 and 1) with more than `k`
/// free cables is a degenerate case left to clarabel.
const DEPENDENT_TOL: f64 = 1e-11;

/// Violations of a bound and negative multipliers up to this fraction of
/// `1 + max(t_max, |f|)` \[N\] count as round-off.
const BOUND_TOL: f64 = 1e-11;

impl TensionSolver {
    /// An empty solver; its buffers grow to the robot's size on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// The tensions \[N\] of the last successful [`TensionSolver::distribute`].
    pub fn tensions(&self) -> &[f64] {
        &self.t
    }

    /// The distribution of `method` for the Jacobian `a`, the wrench `w` the
    /// cables must supply and the limits, as [`distribute`](super::distribute)
    /// (the same errors; the same answer for an infeasible nearest QP),
    /// with the tensions in [`TensionSolver::tensions`]. Methods other than
    /// the nearest QP are [`distribute`](super::distribute)'s, copied.
    pub fn distribute<const K: usize>(
        &mut self,
        a: &CableJacobian<K>,
        w: &SVector<f64, K>,
        limits: &TensionLimits,
        method: &Method,
    ) -> Result<Solved, TensionError> {
        match method {
            Method::Optimal(Objective::Nearest { f_ref }) => {
                self.nearest(a, w, limits, f_ref.as_ref(), method)
            }
            other => {
                let d = super::distribute(a, w, limits, other)?;
                Ok(self.take(&d))
            }
        }
    }

    /// [`TensionSolver::distribute`] as a [`Distribution`].
    pub fn distribution<const K: usize>(
        &mut self,
        a: &CableJacobian<K>,
        w: &SVector<f64, K>,
        limits: &TensionLimits,
        method: &Method,
    ) -> Result<Distribution, TensionError> {
        let s = self.distribute(a, w, limits, method)?;
        Ok(Distribution {
            tensions: nalgebra::DVector::from_column_slice(&self.t),
            feasible: s.feasible,
            margin_n: s.margin_n,
            residual: s.residual,
            method: method.clone(),
        })
    }

    /// Keep the tensions of `d`.
    fn take(&mut self, d: &Distribution) -> Solved {
        self.t.clear();
        self.t.extend(d.tensions.iter());
        Solved {
            feasible: d.feasible,
            margin_n: d.margin_n,
            residual: d.residual,
        }
    }

    /// The nearest QP (`method` is the one to name in a fallback).
    fn nearest<const K: usize>(
        &mut self,
        a: &CableJacobian<K>,
        w: &SVector<f64, K>,
        limits: &TensionLimits,
        f_ref: Option<&nalgebra::DVector<f64>>,
        method: &Method,
    ) -> Result<Solved, TensionError> {
        // The checks of `optimal`, in its order.
        check_inputs(a, w, limits)?;
        let n = a.nrows();
        // `A^T A` and its factor: the rank certificate, and the free
        // cables' factor whenever every cable is free.
        let (gram, gram_chol) = gram(a);
        if !full_rank(a, &gram, gram_chol.as_ref()) {
            if let Some(e) = rank_deficiency(a, w, limits) {
                return Err(e);
            }
        }
        let (lo, hi) = (limits.lo(), limits.hi());
        self.f.clear();
        match f_ref {
            None => self.f.extend((0..n).map(|i| 0.5 * (lo[i] + hi[i]))),
            Some(f) => {
                if f.len() != n {
                    return Err(TensionError::DimensionMismatch {
                        what: "reference tensions",
                        cables: n,
                        got: f.len(),
                    });
                }
                if let Some(i) = f.iter().position(|v| !v.is_finite()) {
                    return Err(TensionError::NonFiniteReference {
                        cable: i + 1,
                        value: f[i],
                    });
                }
                self.f.extend(f.iter());
            }
        }
        self.t.resize(n, 0.0);
        self.u.resize(n, 0.0);
        self.r.resize(n, 0.0);
        let b = -w;
        let scale = 1.0
            + (0..n)
                .map(|i| hi[i].max(self.f[i].abs()))
                .fold(0.0, f64::max);
        let tol = BOUND_TOL * scale;
        // The warm start: the last active set, if it settles this QP.
        let all = gram_chol.as_ref();
        let mut settled = None;
        if self.set.len() == n {
            self.work.clone_from(&self.set);
            settled = self.settle(a, &b, limits, tol, all);
        }
        // Without a settled warm start: the dual method, whose optimum must
        // settle too (else it is trouble).
        let mut outcome = Outcome::Optimal;
        if settled.is_none() {
            outcome = self.dual_active_set(a, &b, limits, tol, all);
            if matches!(outcome, Outcome::Optimal) {
                settled = self.settle(a, &b, limits, tol, all);
            }
        }
        if let Some(solved) = settled {
            self.set.clone_from(&self.work);
            return Ok(solved);
        }
        match outcome {
            Outcome::Infeasible => {
                self.set.clear();
                let d = improved_closed_form_of(a, w, limits, method.clone())?;
                Ok(self.take(&d))
            }
            Outcome::Optimal | Outcome::Trouble => {
                self.set.clear();
                let objective = Objective::Nearest {
                    f_ref: f_ref.cloned(),
                };
                let d = optimal(a, w, limits, &objective)?;
                Ok(self.take(&d))
            }
        }
    }

    /// The equality-constrained minimum for the active set `self.work`
    /// into `self.t` (the held cables at their bounds), with one step of
    /// iterative refinement; `None` when the free cables do not span `k`.
    fn solve_free<const K: usize>(
        &mut self,
        a: &CableJacobian<K>,
        b: &SVector<f64, K>,
        limits: &TensionLimits,
        all: Option<&Cholesky<f64, Const<K>>>,
    ) -> Option<SVector<f64, K>> {
        let (lo, hi) = (limits.lo(), limits.hi());
        let n = a.nrows();
        let free = self.work.iter().filter(|b| **b == Bound::Free).count();
        if free < K {
            return None;
        }
        // Every cable free: `A_F^T A_F` is `A^T A`, factored already (the
        // same sums in the same order as below).
        let all = all.filter(|_| free == n);
        let mut m = SMatrix::<f64, K, K>::zeros();
        let mut rhs = *b;
        for i in 0..n {
            let ai = row(a, i);
            let ti = match self.work[i] {
                Bound::Free => {
                    if all.is_none() {
                        m.ger(1.0, &ai, &ai, 1.0);
                    }
                    self.f[i]
                }
                Bound::Lo => lo[i],
                Bound::Hi => hi[i],
            };
            self.t[i] = ti;
            rhs -= ai * ti;
        }
        let chol = match all {
            Some(c) => conditioned(*c)?,
            None => well_conditioned(m)?,
        };
        let mut mu = chol.solve(&rhs);
        for i in 0..n {
            if self.work[i] == Bound::Free {
                self.t[i] += row(a, i).dot(&mu);
            }
        }
        // One step of iterative refinement of the equilibrium.
        let mut res = *b;
        for i in 0..n {
            res -= row(a, i) * self.t[i];
        }
        if !res.iter().all(|v| v.is_finite()) {
            return None;
        }
        let dmu = chol.solve(&res);
        for i in 0..n {
            if self.work[i] == Bound::Free {
                self.t[i] += row(a, i).dot(&dmu);
            }
        }
        mu += dmu;
        Some(mu)
    }

    /// Solve the active set `self.work` from scratch and check it: the free
    /// cables within their bounds (to `tol`, then clipped onto them) and
    /// every held cable's multiplier `>= -tol`.
    fn settle<const K: usize>(
        &mut self,
        a: &CableJacobian<K>,
        b: &SVector<f64, K>,
        limits: &TensionLimits,
        tol: f64,
        all: Option<&Cholesky<f64, Const<K>>>,
    ) -> Option<Solved> {
        let mu = self.solve_free(a, b, limits, all)?;
        let (lo, hi) = (limits.lo(), limits.hi());
        for i in 0..a.nrows() {
            let ti = self.t[i];
            match self.work[i] {
                Bound::Free => {
                    if !(ti >= lo[i] - tol && ti <= hi[i] + tol) {
                        return None;
                    }
                }
                held => {
                    let nu = held.sign() * (ti - self.f[i] - row(a, i).dot(&mu));
                    if !(nu >= -tol) {
                        return None;
                    }
                }
            }
        }
        for i in 0..a.nrows() {
            self.t[i] = self.t[i].clamp(lo[i], hi[i]);
        }
        // In equilibrium to the tolerance of a feasible distribution.
        let w = -b;
        let s = summary(a, &w, limits, &self.t);
        s.feasible.then_some(s)
    }

    /// Goldfarb and Idnani's dual method from the equality-constrained
    /// minimum, into `self.work` (and approximate tensions in `self.t`).
    fn dual_active_set<const K: usize>(
        &mut self,
        a: &CableJacobian<K>,
        b: &SVector<f64, K>,
        limits: &TensionLimits,
        tol: f64,
        all: Option<&Cholesky<f64, Const<K>>>,
    ) -> Outcome {
        let (lo, hi) = (limits.lo(), limits.hi());
        let n = a.nrows();
        self.work.clear();
        self.work.resize(n, Bound::Free);
        if self.solve_free(a, b, limits, all).is_none() {
            return Outcome::Trouble;
        }
        self.u.iter_mut().for_each(|u| *u = 0.0);
        let mut iterations = 0;
        loop {
            // The free cable that violates a bound most.
            let mut worst: Option<(usize, Bound, f64)> = None;
            for i in 0..n {
                if self.work[i] != Bound::Free {
                    continue;
                }
                let (below, above) = (lo[i] - self.t[i], self.t[i] - hi[i]);
                let (bound, v) = if below >= above {
                    (Bound::Lo, below)
                } else {
                    (Bound::Hi, above)
                };
                if v > tol && worst.is_none_or(|(_, _, w)| v > w) {
                    worst = Some((i, bound, v));
                }
            }
            let Some((i, bound, _)) = worst else {
                return Outcome::Optimal;
            };
            let s = bound.sign();
            let ai = row(a, i);
            // The multiplier of the bound being added.
            let mut u_p = 0.0;
            loop {
                iterations += 1;
                if iterations > ITERATIONS_PER_CABLE * n + 8 {
                    return Outcome::Trouble;
                }
                let Some(chol) = free_cholesky(a, &self.work) else {
                    return Outcome::Trouble;
                };
                let g = chol.solve(&ai);
                // With `k` free cables, holding one more leaves `A_F`
                // rank deficient: the bound's normal is in the span of the
                // active ones. With more, `q > 0` in exact arithmetic; a
                // `q` of round-off size is left to clarabel.
                let free = self.work.iter().filter(|b| **b == Bound::Free).count();
                let dependent = free <= K;
                let q = if dependent { 0.0 } else { 1.0 - ai.dot(&g) };
                if !dependent && q <= DEPENDENT_TOL {
                    return Outcome::Trouble;
                }
                // Dual steps of the held cables, and the first to reach 0.
                let mut t1 = f64::INFINITY;
                let mut drop = None;
                for j in 0..n {
                    let held = self.work[j];
                    if held == Bound::Free {
                        self.r[j] = 0.0;
                        continue;
                    }
                    let rj = -held.sign() * s * row(a, j).dot(&g);
                    self.r[j] = rj;
                    if rj > 0.0 {
                        let ratio = self.u[j] / rj;
                        if ratio < t1 {
                            t1 = ratio;
                            drop = Some(j);
                        }
                    }
                }
                let violation = match bound {
                    Bound::Lo => lo[i] - self.t[i],
                    _ => self.t[i] - hi[i],
                };
                let (step, full) = if dependent {
                    if drop.is_none() {
                        return Outcome::Infeasible;
                    }
                    (t1, false)
                } else {
                    let t2 = violation.max(0.0) / q;
                    if t2 <= t1 {
                        (t2, true)
                    } else {
                        (t1, false)
                    }
                };
                if !dependent {
                    // The primal step along z_F = s (e_i - A_F g).
                    for m in 0..n {
                        if self.work[m] == Bound::Free {
                            let zm = -s * row(a, m).dot(&g) + if m == i { s } else { 0.0 };
                            self.t[m] += step * zm;
                        }
                    }
                }
                for j in 0..n {
                    if self.work[j] != Bound::Free {
                        self.u[j] -= step * self.r[j];
                    }
                }
                u_p += step;
                if full {
                    self.work[i] = bound;
                    self.t[i] = if bound == Bound::Lo { lo[i] } else { hi[i] };
                    self.u[i] = u_p;
                    break;
                }
                let l = drop.expect("a partial step drops a cable");
                self.work[l] = Bound::Free;
                self.u[l] = 0.0;
            }
        }
    }
}

/// Row `i` of `a` as a column vector.
fn row<const K: usize>(a: &CableJacobian<K>, i: usize) -> SVector<f64, K> {
    SVector::<f64, K>::from_fn(|j, _| a[(i, j)])
}

/// The Cholesky factor of `A_F^T A_F` for the free cables of `set`.
fn free_cholesky<const K: usize>(
    a: &CableJacobian<K>,
    set: &[Bound],
) -> Option<Cholesky<f64, Const<K>>> {
    well_conditioned(gram_of(a, |i| set[i] == Bound::Free))
}

/// `A_F^T A_F` over the rows `i` with `free(i)`, summed row by row in
/// order (the sums of [`TensionSolver::solve_free`]).
fn gram_of<const K: usize>(
    a: &CableJacobian<K>,
    free: impl Fn(usize) -> bool,
) -> SMatrix<f64, K, K> {
    let mut m = SMatrix::<f64, K, K>::zeros();
    for i in (0..a.nrows()).filter(|&i| free(i)) {
        let ai = row(a, i);
        m.ger(1.0, &ai, &ai, 1.0);
    }
    m
}

/// The Cholesky factor of the `k x k` `m` (`A_F^T A_F`), or `None` when
/// its pivots say that `A_F` is nearly rank deficient
/// (`min L_ii / max L_ii <= 1e-7`): the solver's round-off would no longer
/// be small, and clarabel takes over.
fn well_conditioned<const K: usize>(m: SMatrix<f64, K, K>) -> Option<Cholesky<f64, Const<K>>> {
    conditioned(m.cholesky()?)
}

/// `chol` unless its pivots say that `A_F` is nearly rank deficient (as
/// [`well_conditioned`]).
fn conditioned<const K: usize>(chol: Cholesky<f64, Const<K>>) -> Option<Cholesky<f64, Const<K>>> {
    let l = chol.l_dirty();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for i in 0..K {
        lo = lo.min(l[(i, i)]);
        hi = hi.max(l[(i, i)]);
    }
    (lo > 1e-7 * hi).then_some(chol)
}

/// `M = A^T A` (summed row by row, as [`TensionSolver::solve_free`] sums
/// it for the free cables) and its Cholesky factor.
fn gram<const K: usize>(
    a: &CableJacobian<K>,
) -> (SMatrix<f64, K, K>, Option<Cholesky<f64, Const<K>>>) {
    let m = gram_of(a, |_| true);
    (m, m.cholesky())
}

/// Whether `A` certainly has full column rank by [`RANK_TOL`](super::RANK_TOL):
/// `sigma_min^2 / sigma_max^2 = lambda_min / lambda_max` of `M = A^T A` is
/// at least `1 / (tr(M^-1) |M|_F)`, since `tr(M^-1) >= lambda_max(M^-1)`
/// and `|M|_F >= lambda_max(M)`; a bound above `1e-10` (a singular-value
/// ratio above `1e-5`, far from round-off) settles it without the SVD.
/// `false` means "ask the SVD". `tr(M^-1) = |L^-1|_F^2` for the Cholesky
/// factor `L`, whose inverse is one forward substitution.
fn full_rank<const K: usize>(
    a: &CableJacobian<K>,
    m: &SMatrix<f64, K, K>,
    chol: Option<&Cholesky<f64, Const<K>>>,
) -> bool {
    if a.nrows() < K || K == 0 {
        return false;
    }
    let Some(chol) = chol else {
        return false;
    };
    let l = chol.l_dirty();
    // Column `j` of `L^-1`: `L x = e_j`, zero above `j`.
    let mut trace_inv = 0.0;
    for j in 0..K {
        let mut x = [0.0f64; K];
        for i in j..K {
            let mut v = if i == j { 1.0 } else { 0.0 };
            for c in j..i {
                v -= l[(i, c)] * x[c];
            }
            x[i] = v / l[(i, i)];
            trace_inv += x[i] * x[i];
        }
    }
    let bound = 1.0 / (trace_inv * m.norm());
    bound > 1e-10
}

/// The summary of the tensions `t` as [`Distribution`] states it, without
/// allocating.
fn summary<const K: usize>(
    a: &CableJacobian<K>,
    w: &SVector<f64, K>,
    limits: &TensionLimits,
    t: &[f64],
) -> Solved {
    let n = a.nrows();
    let mut res = *w;
    let mut forces = SVector::<f64, K>::zeros();
    // Column by column (the same sums, in the same order over `i`).
    let t = &t[..n];
    for (j, col) in a.as_slice().chunks_exact(n.max(1)).enumerate().take(K) {
        for (aij, ti) in col.iter().zip(t) {
            let f = aij * ti;
            res[j] += f;
            forces[j] += f.abs();
        }
    }
    let residual = res.amax();
    let (lo, hi) = (limits.lo(), limits.hi());
    let margin_n = (0..n)
        .map(|i| (t[i] - lo[i]).min(hi[i] - t[i]))
        .fold(f64::INFINITY, f64::min);
    let eq_tol = EQUILIBRIUM_TOL * (1.0 + w.amax() + forces.max());
    Solved {
        feasible: margin_n >= 0.0 && residual <= eq_tol,
        margin_n,
        residual,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tension::{distribute, optimal_tight};
    use nalgebra::{DVector, Vector3};
    use proptest::prelude::*;

    /// A 6-DOF platform's `A` at `R = I`: anchors `anchors`, attachments
    /// `b`, the platform at `p`; row `i` is `[e_i^T, (b_i x e_i)^T]`.
    fn platform_jacobian(
        anchors: &[Vector3<f64>],
        b: &[Vector3<f64>],
        p: &Vector3<f64>,
    ) -> CableJacobian<6> {
        let rows: Vec<_> = anchors
            .iter()
            .zip(b)
            .map(|(a, b)| {
                let e = (p + b - a).normalize();
                let m = b.cross(&e);
                nalgebra::RowSVector::<f64, 6>::from_row_slice(&[e.x, e.y, e.z, m.x, m.y, m.z])
            })
            .collect();
        CableJacobian::<6>::from_rows(&rows)
    }

    /// `n` anchors on the corners and edges of a `4 x 3 x 2` m frame,
    /// shifted by `jitter`, with attachments on a `0.12` m platform.
    fn frame(n: usize, jitter: &[f64]) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let mut anchors = Vec::new();
        let mut b = Vec::new();
        for i in 0..n {
            let corner = i % 8;
            let (sx, sy) = [(-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)][corner % 4];
            let z = if corner < 4 { 2.0 } else { 0.0 };
            let j = &jitter[3 * i..3 * i + 3];
            anchors.push(Vector3::new(
                2.0 * sx + j[0],
                1.5 * sy + j[1],
                z + 0.2 * j[2],
            ));
            let turn = if i >= 8 { 0.5 } else { 1.0 };
            b.push(Vector3::new(
                0.06 * sx * turn + 0.01 * j[1],
                0.06 * sy + 0.01 * j[0],
                0.02 * j[2],
            ));
        }
        (anchors, b)
    }

    /// The scale of the comparisons: `1 + max(t_max)`.
    fn scale(limits: &TensionLimits) -> f64 {
        1.0 + limits.hi().max()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// The active-set solver and clarabel agree on random 6-DOF
        /// platforms of 7 to 12 cables, random poses, limits and wrenches
        /// (most of them infeasible): the same feasibility (but within
        /// 1e-6 of the range of the boundary), the same tensions to 1e-9
        /// of the range as clarabel at tolerances of 1e-12, and nearer to
        /// `f`; the same tensions to the bit where both find the QP
        /// infeasible; the same errors.
        #[test]
        fn agrees_with_clarabel(
            n in 7usize..=12,
            jitter in proptest::collection::vec(-0.3f64..0.3, 36),
            (px, py, pz) in (-1.2f64..1.2, -0.9f64..0.9, 0.4f64..1.6),
            (lo, span) in (0.0f64..60.0, 20.0f64..1500.0),
            spread in proptest::collection::vec(0.0f64..1.0, 12),
            (fx, fy, mz) in (-300.0f64..300.0, -300.0f64..300.0, -40.0f64..40.0),
            (mass, tx, ty) in (0.0f64..120.0, -30.0f64..30.0, -30.0f64..30.0),
            with_ref in any::<bool>(),
        ) {
            let (anchors, b) = frame(n, &jitter);
            let a = platform_jacobian(&anchors, &b, &Vector3::new(px, py, pz));
            let lo_v = DVector::from_fn(n, |i, _| lo * spread[i]);
            let hi_v = DVector::from_fn(n, |i, _| lo * spread[i] + span * (0.5 + spread[11 - i]));
            let limits = TensionLimits::new(lo_v, hi_v).unwrap();
            let w = SVector::<f64, 6>::from_row_slice(&[fx, fy, mass * 9.81, tx, ty, mz]);
            let f_ref = with_ref.then(|| DVector::from_fn(n, |i, _| 100.0 * spread[(i + 3) % 12]));
            let objective = Objective::Nearest { f_ref: f_ref.clone() };
            let method = Method::Optimal(objective.clone());
            let clarabel = optimal(&a, &w, &limits, &objective);
            let mut solver = TensionSolver::new();
            let ours = solver.distribution(&a, &w, &limits, &method);
            match (&clarabel, &ours) {
                (Ok(c), Ok(o)) => {
                    let tol = 1e-6 * scale(&limits);
                    if c.feasible && o.feasible {
                        let f = f_ref.clone().unwrap_or_else(|| limits.mid());
                        // clarabel's defaults stop at a gap of 1e-8 (and
                        // accept 5e-5 as "almost solved"): compared at 1e-12.
                        // To clarabel's 1e-12 tolerances: 1e-9 of the range.
                        let tight = optimal_tight(&a, &w, &limits, &f).expect("solves");
                        let d = (&tight.tensions - &o.tensions).amax();
                        prop_assert!(d <= 1e-9 * scale(&limits),
                            "{d:e}: tight clarabel {} ours {}", tight.tensions, o.tensions);
                        // And ours is the nearer to f.
                        prop_assert!((&o.tensions - &f).norm() <= (&tight.tensions - &f).norm() + 1e-12 * scale(&limits));
                    } else if !c.feasible && !o.feasible {
                        prop_assert_eq!(&c.tensions, &o.tensions);
                    } else {
                        // Only at the boundary of the feasible set, where
                        // clarabel's certificate is approximate: the
                        // feasible one is barely so.
                        let feasible = if c.feasible { c } else { o };
                        prop_assert!(feasible.margin_n <= tol,
                            "feasible {} margin {}, the other not", feasible.method, feasible.margin_n);
                    }
                }
                // clarabel's failures at the boundary are the active set's
                // answers; errors of the inputs are the same.
                (Err(TensionError::SolverFailed { .. } | TensionError::PolishFailed { .. }), Ok(_)) => {}
                (c, o) => prop_assert_eq!(c.clone().map(|_| ()), o.clone().map(|_| ())),
            }
        }

        /// Warm starts give the answer of a cold solve, to the bit, along a
        /// path of poses.
        #[test]
        fn warm_start_is_cold_start(
            jitter in proptest::collection::vec(-0.3f64..0.3, 36),
            (px, py, pz) in (-1.0f64..1.0, -0.8f64..0.8, 0.5f64..1.5),
            (mass, step) in (5.0f64..80.0, 1e-4f64..0.05),
        ) {
            let (anchors, b) = frame(8, &jitter);
            let limits = TensionLimits::uniform(8, 10.0, 720.0).unwrap();
            let method = Method::Optimal(Objective::default());
            let mut warm = TensionSolver::new();
            for k in 0..20 {
                let s = k as f64 * step;
                let p = Vector3::new(px + s, py - 0.5 * s, pz + 0.3 * s);
                let a = platform_jacobian(&anchors, &b, &p);
                let w = SVector::<f64, 6>::from_row_slice(&[0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0]);
                let hot = warm.distribution(&a, &w, &limits, &method);
                let cold = TensionSolver::new().distribution(&a, &w, &limits, &method);
                prop_assert_eq!(hot, cold);
            }
        }
    }

    #[test]
    fn errors_are_those_of_optimal() {
        let (anchors, b) = frame(8, &[0.0; 36]);
        let a = platform_jacobian(&anchors, &b, &Vector3::new(0.0, 0.0, 1.0));
        let w = SVector::<f64, 6>::from_row_slice(&[0.0, 0.0, 250.0, 0.0, 0.0, 0.0]);
        let limits = TensionLimits::uniform(8, 10.0, 720.0).unwrap();
        let method = Method::Optimal(Objective::default());
        let mut solver = TensionSolver::new();
        // Rank deficient: the platform on the lower anchors' plane, with
        // every attachment at its centre (the moments vanish).
        let low = [Vector3::zeros(); 8];
        let flat = platform_jacobian(&anchors[4..], &low[4..], &Vector3::new(0.1, 0.2, 0.0));
        let l4 = TensionLimits::uniform(4, 10.0, 720.0).unwrap();
        assert_eq!(
            solver.distribution(&flat, &w, &l4, &method),
            optimal(&flat, &w, &l4, &Objective::default())
        );
        let bad = [
            TensionLimits::uniform(7, 10.0, 720.0).unwrap(),
            TensionLimits::uniform(8, 10.0, 1e200).unwrap(),
        ];
        for l in &bad {
            let e = solver.distribution(&a, &w, l, &method).unwrap_err();
            assert_eq!(Err(e), optimal(&a, &w, l, &Objective::default()));
        }
        let mut nan = w;
        nan[4] = f64::NAN;
        // (NaN is not equal to itself: compare the messages.)
        assert_eq!(
            solver
                .distribution(&a, &nan, &limits, &method)
                .unwrap_err()
                .to_string(),
            optimal(&a, &nan, &limits, &Objective::default())
                .unwrap_err()
                .to_string()
        );
        let short = Method::Optimal(Objective::Nearest {
            f_ref: Some(DVector::from_element(3, 1.0)),
        });
        assert!(matches!(
            solver.distribution(&a, &w, &limits, &short),
            Err(TensionError::DimensionMismatch {
                what: "reference tensions",
                ..
            })
        ));
        // The other methods are `distribute`'s.
        for m in [Method::ClosedForm, Method::ImprovedClosedForm] {
            assert_eq!(
                solver.distribution(&a, &w, &limits, &m),
                distribute(&a, &w, &limits, &m)
            );
        }
        // Infeasible: a downward pull the cables cannot balance within
        // 10..20 N is the improved closed form's answer, as for clarabel.
        let tight = TensionLimits::uniform(8, 10.0, 20.0).unwrap();
        let d = solver.distribution(&a, &w, &tight, &method).unwrap();
        assert!(!d.feasible);
        assert_eq!(Ok(d), optimal(&a, &w, &tight, &Objective::default()));
    }
}
