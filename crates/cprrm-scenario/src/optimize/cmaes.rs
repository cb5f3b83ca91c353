//! CMA-ES (Hansen's covariance matrix adaptation evolution strategy) with
//! IPOP restarts, as an ask/tell state machine over the unit box
//! `[0, 1]^d`, and the seeded random numbers it draws.
//!
//! Why our own and not the `cmaes` crate or argmin: argmin has no CMA-ES;
//! the `cmaes` crate drives the objective itself (a closure it calls, in
//! parallel as it chooses) and has not had a release since 2022, whereas a
//! resumable, thread-count-independent optimiser needs the generation as
//! data: [`Cmaes::ask`] gives the `lambda` candidates of a generation, the
//! caller evaluates them anywhere (rayon, a Dask cluster, or the history of
//! a killed run read back) and [`Cmaes::tell`] takes their ranks. Every
//! number comes from the seeded [`Rng`] (xoshiro256** seeded by
//! SplitMix64, normal deviates by Box-Muller) and from arithmetic in a
//! fixed order, so that the same seed gives the same candidates on any
//! thread count. The update follows Hansen's tutorial ("The CMA Evolution
//! Strategy: A Tutorial", 2016, Table 1 and eqs. 9-47) with its default
//! parameters; candidates outside the box are reflected into it and the
//! reflected points are told (the update sees what was evaluated).

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// A seeded random number generator: xoshiro256** (Blackman and Vigna),
/// its state seeded by SplitMix64. The same seed gives the same numbers on
/// every machine.
#[derive(Debug, Clone, PartialEq)]
pub struct Rng {
    s: [u64; 4],
    /// A second normal deviate of Box-Muller, kept for the next call.
    spare: Option<f64>,
}

impl Rng {
    /// The generator of `seed`.
    pub fn new(seed: u64) -> Rng {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        Rng {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A uniform deviate in `[0, 1)` (53 random bits).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal deviate (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 - u is in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }
}

/// Reflect `y` into `[0, 1]` (a mirror at each face, periodic beyond).
pub fn reflect_unit(y: f64) -> f64 {
    let m = y.rem_euclid(2.0);
    if m <= 1.0 {
        m
    } else {
        2.0 - m
    }
}

/// Why a CMA-ES run restarts (IPOP: with twice the population).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The step size fell below the tolerance: converged.
    TolX,
    /// The best value did not improve for many generations.
    Stagnation,
    /// The covariance matrix became ill-conditioned (> 1e14).
    Condition,
}

impl Stop {
    /// A short word for the history (`tolx`, `stagnation`, `condition`).
    pub fn as_str(self) -> &'static str {
        match self {
            Stop::TolX => "tolx",
            Stop::Stagnation => "stagnation",
            Stop::Condition => "condition",
        }
    }
}

/// Smallest step size, in units of the box's side, before a restart.
const TOL_X: f64 = 1e-6;

/// Largest condition number of the covariance before a restart.
const MAX_CONDITION: f64 = 1e14;

/// One CMA-ES run in `[0, 1]^d`: mean, step size, covariance and paths.
#[derive(Debug, Clone)]
pub struct Cmaes {
    d: usize,
    /// Population size `lambda`.
    pub lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
    mean: DVector<f64>,
    /// Step size `sigma` (units of the box's side).
    pub sigma: f64,
    c: DMatrix<f64>,
    b: DMatrix<f64>,
    dvec: DVector<f64>,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    /// Generations told so far.
    pub generation: usize,
    /// The last candidates asked, in unit-box coordinates.
    asked: Vec<DVector<f64>>,
    best_key: Option<(u8, f64)>,
    best_generation: usize,
}

impl Cmaes {
    /// A run of population `lambda` (>= 2) from `mean` (in `[0, 1]^d`) with
    /// step size `sigma`.
    ///
    /// # Panics
    /// If `mean` is empty or `lambda < 2` (programmer error).
    pub fn new(mean: &[f64], sigma: f64, lambda: usize) -> Cmaes {
        let d = mean.len();
        assert!(d >= 1 && lambda >= 2, "CMA-ES needs d >= 1 and lambda >= 2");
        let n = d as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| (lambda as f64 / 2.0 + 0.5).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
        let c_1 = 2.0 / ((n + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0).powi(2) + mu_eff));
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        Cmaes {
            d,
            lambda,
            mu,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            mean: DVector::from_column_slice(mean),
            sigma,
            c: DMatrix::identity(d, d),
            b: DMatrix::identity(d, d),
            dvec: DVector::from_element(d, 1.0),
            p_sigma: DVector::zeros(d),
            p_c: DVector::zeros(d),
            generation: 0,
            asked: Vec::new(),
            best_key: None,
            best_generation: 0,
        }
    }

    /// The default population of dimension `d`: `4 + floor(3 ln d)`.
    pub fn default_lambda(d: usize) -> usize {
        4 + (3.0 * (d.max(1) as f64).ln()).floor() as usize
    }

    /// The `lambda` candidates of the next generation, in `[0, 1]^d`
    /// (reflected into the box), drawn from `rng`.
    pub fn ask(&mut self, rng: &mut Rng) -> Vec<Vec<f64>> {
        self.asked.clear();
        for _ in 0..self.lambda {
            let z = DVector::from_fn(self.d, |_, _| rng.normal());
            let y = &self.b * z.component_mul(&self.dvec);
            let x = (&self.mean + self.sigma * y).map(reflect_unit);
            self.asked.push(x);
        }
        self.asked.iter().map(|x| x.as_slice().to_vec()).collect()
    }

    /// Update from the ranks of the candidates of the last [`Cmaes::ask`]:
    /// `keys[j]` orders candidate `j` (smaller is better; ties go to the
    /// earlier candidate). Returns why the run should restart, if it
    /// should.
    ///
    /// # Panics
    /// If `keys` does not have one entry per candidate asked.
    pub fn tell(&mut self, keys: &[(u8, f64)]) -> Option<Stop> {
        assert_eq!(keys.len(), self.asked.len(), "one key per candidate");
        let mut order: Vec<usize> = (0..keys.len()).collect();
        order.sort_by(|&a, &b| {
            keys[a]
                .0
                .cmp(&keys[b].0)
                .then(keys[a].1.total_cmp(&keys[b].1))
                .then(a.cmp(&b))
        });
        let n = self.d as f64;
        let old = self.mean.clone();
        let ys: Vec<DVector<f64>> = order[..self.mu]
            .iter()
            .map(|&j| (&self.asked[j] - &old) / self.sigma)
            .collect();
        let mut y_w = DVector::zeros(self.d);
        for (w, y) in self.weights.iter().zip(&ys) {
            y_w += *w * y;
        }
        self.mean = &old + self.sigma * &y_w;
        // C^{-1/2} y_w = B D^{-1} B^T y_w.
        let inv_sqrt = &self.b * (self.b.transpose() * &y_w).component_div(&self.dvec);
        self.p_sigma = (1.0 - self.c_sigma) * &self.p_sigma
            + (self.c_sigma * (2.0 - self.c_sigma) * self.mu_eff).sqrt() * inv_sqrt;
        let g = (self.generation + 1) as f64;
        let ps_norm = self.p_sigma.norm();
        let h_sigma = ps_norm / (1.0 - (1.0 - self.c_sigma).powf(2.0 * g)).sqrt()
            < (1.4 + 2.0 / (n + 1.0)) * self.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };
        self.p_c = (1.0 - self.c_c) * &self.p_c
            + h * (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt() * &y_w;
        let mut rank_mu = DMatrix::zeros(self.d, self.d);
        for (w, y) in self.weights.iter().zip(&ys) {
            rank_mu += *w * y * y.transpose();
        }
        let delta_h = (1.0 - h) * self.c_c * (2.0 - self.c_c);
        self.c = (1.0 - self.c_1 - self.c_mu) * &self.c
            + self.c_1 * (&self.p_c * self.p_c.transpose() + delta_h * &self.c)
            + self.c_mu * rank_mu;
        // Keep C exactly symmetric for the eigensolver.
        self.c = (&self.c + self.c.transpose()) * 0.5;
        self.sigma *= ((self.c_sigma / self.d_sigma) * (ps_norm / self.chi_n - 1.0)).exp();
        let eig = SymmetricEigen::new(self.c.clone());
        self.b = eig.eigenvectors;
        self.dvec = eig.eigenvalues.map(|e| e.max(1e-300).sqrt());
        self.generation += 1;

        let best = keys[order[0]];
        let better = match self.best_key {
            None => true,
            Some(b) => best.0 < b.0 || (best.0 == b.0 && best.1 < b.1),
        };
        if better {
            self.best_key = Some(best);
            self.best_generation = self.generation;
        }
        let max_sd = self
            .c
            .diagonal()
            .iter()
            .fold(0.0f64, |m, &v| m.max(v.sqrt()));
        let (dmin, dmax) = self
            .dvec
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let patience = 10 + (30.0 * n / self.lambda as f64).ceil() as usize;
        if !(self.sigma * max_sd).is_finite() || self.sigma * max_sd < TOL_X {
            Some(Stop::TolX)
        } else if (dmax / dmin).powi(2) > MAX_CONDITION {
            Some(Stop::Condition)
        } else if self.generation - self.best_generation > patience {
            Some(Stop::Stagnation)
        } else {
            None
        }
    }

    /// The mean of the search distribution, in `[0, 1]^d` coordinates (not
    /// reflected).
    pub fn mean(&self) -> &[f64] {
        self.mean.as_slice()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_key(x: &[f64], centre: &[f64]) -> (u8, f64) {
        (0, x.iter().zip(centre).map(|(a, b)| (a - b).powi(2)).sum())
    }

    #[test]
    fn the_same_seed_gives_the_same_numbers_and_normals_have_unit_variance() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        let xs: Vec<u64> = (0..5).map(|_| a.next_u64()).collect();
        let ys: Vec<u64> = (0..5).map(|_| b.next_u64()).collect();
        assert_eq!(xs, ys);
        assert_ne!(Rng::new(8).next_u64(), xs[0]);
        let mut r = Rng::new(1);
        let n = 200_000;
        let z: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = z.iter().sum::<f64>() / n as f64;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
    }

    #[test]
    fn reflection_keeps_points_in_the_box_and_the_box_fixed() {
        for (y, r) in [
            (0.3, 0.3),
            (1.2, 0.8),
            (-0.25, 0.25),
            (2.5, 0.5),
            (1.0, 1.0),
        ] {
            assert!((reflect_unit(y) - r).abs() < 1e-15, "{y}");
        }
    }

    #[test]
    fn converges_on_a_shifted_ellipsoid_in_a_few_hundred_evaluations() {
        // f = sum 10^(i/(d-1)*3) (x_i - c_i)^2: an ill-conditioned bowl
        // whose minimum is inside the box.
        let c = [0.3, 0.7, 0.55, 0.2];
        let d = c.len();
        let f = |x: &[f64]| -> f64 {
            x.iter()
                .zip(&c)
                .enumerate()
                .map(|(i, (a, b))| 10f64.powf(3.0 * i as f64 / (d - 1) as f64) * (a - b).powi(2))
                .sum()
        };
        let mut rng = Rng::new(3);
        let mut es = Cmaes::new(&[0.5; 4], 0.3, Cmaes::default_lambda(d));
        let mut best = f64::INFINITY;
        let mut evals = 0;
        while evals < 3000 {
            let xs = es.ask(&mut rng);
            let keys: Vec<(u8, f64)> = xs.iter().map(|x| (0, f(x))).collect();
            evals += xs.len();
            best = keys.iter().fold(best, |m, k| m.min(k.1));
            if es.tell(&keys).is_some() {
                break;
            }
        }
        assert!(best < 1e-10, "best {best} after {evals} evaluations");
        assert!(evals < 3000, "took {evals} evaluations");
        let m = es.mean();
        assert!(sphere_key(m, &c).1 < 1e-8, "mean {m:?}");
    }

    #[test]
    fn infeasible_ranks_come_after_every_feasible_one() {
        // The optimum of f is at 0.9, but x > 0.5 is infeasible: the search
        // must settle on the boundary 0.5 from the feasible side.
        let mut rng = Rng::new(11);
        let mut es = Cmaes::new(&[0.2, 0.2], 0.2, 8);
        let mut best = (f64::INFINITY, 0.0);
        for _ in 0..200 {
            let xs = es.ask(&mut rng);
            let keys: Vec<(u8, f64)> = xs
                .iter()
                .map(|x| {
                    let f = (x[0] - 0.9).powi(2) + (x[1] - 0.4).powi(2);
                    if x[0] > 0.5 {
                        (1, x[0] - 0.5)
                    } else {
                        (0, f)
                    }
                })
                .collect();
            for (x, k) in xs.iter().zip(&keys) {
                if k.0 == 0 && k.1 < best.0 {
                    best = (k.1, x[0]);
                }
            }
            if es.tell(&keys).is_some() {
                break;
            }
        }
        assert!(best.1 <= 0.5 && best.1 > 0.49, "best x0 {}", best.1);
    }
}
