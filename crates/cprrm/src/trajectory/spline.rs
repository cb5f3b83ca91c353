//! Interpolating cubic splines over strictly increasing knots, the common
//! core of [`super::CubicSpline`] (points over chord length),
//! [`super::Timed`] (distance over time) and [`super::TimedSpline`] (points
//! over time).

use nalgebra::SVector;

/// End conditions of an interpolating cubic spline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Ends<const D: usize> {
    /// Zero second derivative at both ends.
    Natural,
    /// Given first derivatives at the first and the last knot.
    Clamped(SVector<f64, D>, SVector<f64, D>),
}

/// A C2 piecewise cubic through `(u_k, y_k)`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Spline<const D: usize> {
    u: Vec<f64>,
    y: Vec<SVector<f64, D>>,
    /// Second derivatives at the knots.
    m: Vec<SVector<f64, D>>,
}

impl<const D: usize> Spline<D> {
    /// The spline through `(u[k], y[k])`; `u` strictly increasing, at least
    /// two knots (checked by the callers).
    pub(crate) fn new(u: Vec<f64>, y: Vec<SVector<f64, D>>, ends: Ends<D>) -> Self {
        let n = u.len();
        debug_assert!(n >= 2 && y.len() == n);
        let h: Vec<f64> = u.windows(2).map(|w| w[1] - w[0]).collect();
        let slope = |k: usize| (y[k + 1] - y[k]) / h[k];
        // Tridiagonal system sub[i] m[i-1] + diag[i] m[i] + sup[i] m[i+1] = rhs[i].
        let mut sub = vec![0.0; n];
        let mut diag = vec![1.0; n];
        let mut sup = vec![0.0; n];
        let mut rhs = vec![SVector::<f64, D>::zeros(); n];
        for i in 1..n - 1 {
            sub[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            sup[i] = h[i];
            rhs[i] = (slope(i) - slope(i - 1)) * 6.0;
        }
        if let Ends::Clamped(d0, d1) = ends {
            diag[0] = 2.0 * h[0];
            sup[0] = h[0];
            rhs[0] = (slope(0) - d0) * 6.0;
            sub[n - 1] = h[n - 2];
            diag[n - 1] = 2.0 * h[n - 2];
            rhs[n - 1] = (d1 - slope(n - 2)) * 6.0;
        }
        // Thomas algorithm (diagonally dominant: stable without pivoting).
        for i in 1..n {
            let w = sub[i] / diag[i - 1];
            diag[i] -= w * sup[i - 1];
            let r = rhs[i - 1] * w;
            rhs[i] -= r;
        }
        let mut m = vec![SVector::<f64, D>::zeros(); n];
        m[n - 1] = rhs[n - 1] / diag[n - 1];
        for i in (0..n - 1).rev() {
            m[i] = (rhs[i] - m[i + 1] * sup[i]) / diag[i];
        }
        Self { u, y, m }
    }

    /// The knots.
    pub(crate) fn knots(&self) -> &[f64] {
        &self.u
    }

    /// The values at the knots.
    pub(crate) fn values(&self) -> &[SVector<f64, D>] {
        &self.y
    }

    /// Index of the segment holding `u` (clamped to the range).
    fn segment(&self, u: f64) -> usize {
        let n = self.u.len();
        match self.u.partition_point(|&k| k <= u) {
            0 => 0,
            i => (i - 1).min(n - 2),
        }
    }

    /// Value, first and second derivative at `u`, which may lie a little
    /// outside the knots (the end cubics are extended).
    pub(crate) fn eval(&self, u: f64) -> [SVector<f64, D>; 3] {
        let k = self.segment(u);
        let h = self.u[k + 1] - self.u[k];
        let a = (self.u[k + 1] - u) / h;
        let b = (u - self.u[k]) / h;
        let (m0, m1) = (self.m[k], self.m[k + 1]);
        let (y0, y1) = (self.y[k], self.y[k + 1]);
        let y = y0 * a + y1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / 6.0);
        let d = (y1 - y0) / h - m0 * ((3.0 * a * a - 1.0) * h / 6.0)
            + m1 * ((3.0 * b * b - 1.0) * h / 6.0);
        let dd = m0 * a + m1 * b;
        [y, d, dd]
    }
}
