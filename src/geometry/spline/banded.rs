//! O(n) solvers for the tridiagonal and cyclic tridiagonal systems of spline
//! interpolation (Thomas algorithm; Sherman–Morrison for the cyclic corners).
//!
//! The right-hand sides are generic over the value type, so one factorisation
//! solves for 2D points (`DVec2`) and for scalars (`f64`) alike.

use std::ops::{Add, Mul, Sub};

/// Values a banded solve can carry: points or scalars.
pub(crate) trait Value:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<f64, Output = Self>
{
}
impl<T: Copy + Add<Output = T> + Sub<Output = T> + Mul<f64, Output = T>> Value for T {}

/// Smallest pivot magnitude accepted, relative to the row's largest entry.
const PIVOT_TOL: f64 = 1e-13;

/// Why a banded system could not be solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Singular;

/// LU factorisation (no pivoting) of a tridiagonal matrix with rows
/// `sub[i] x[i-1] + diag[i] x[i] + sup[i] x[i+1]` (`sub[0]`, `sup[n-1]` unused).
#[derive(Debug, Clone)]
pub(crate) struct TridiagLu<'a> {
    sub: &'a [f64],
    /// Modified super-diagonal `c'[i] = sup[i] / pivot[i]`.
    sup_mod: Vec<f64>,
    /// `1 / pivot[i]`.
    inv_pivot: Vec<f64>,
}

impl<'a> TridiagLu<'a> {
    /// Factorises the matrix; fails when a pivot is (numerically) zero.
    pub(crate) fn factor(
        sub: &'a [f64],
        diag: &[f64],
        sup: &[f64],
    ) -> Result<TridiagLu<'a>, Singular> {
        let n = diag.len();
        if sub.len() != n || sup.len() != n {
            return Err(Singular);
        }
        let mut sup_mod = vec![0.0; n];
        let mut inv_pivot = vec![0.0; n];
        let mut prev_sup = 0.0;
        for i in 0..n {
            let s = if i > 0 { sub[i] } else { 0.0 };
            let pivot = diag[i] - s * prev_sup;
            let scale = diag[i].abs().max(s.abs()).max(sup[i].abs());
            if !pivot.is_finite() || pivot.abs() <= PIVOT_TOL * scale || scale == 0.0 {
                return Err(Singular);
            }
            inv_pivot[i] = 1.0 / pivot;
            sup_mod[i] = if i + 1 < n {
                sup[i] * inv_pivot[i]
            } else {
                0.0
            };
            prev_sup = sup_mod[i];
        }
        Ok(TridiagLu {
            sub,
            sup_mod,
            inv_pivot,
        })
    }

    /// Solves in place: `rhs` holds the right-hand side on entry, the solution on exit.
    pub(crate) fn solve<T: Value>(&self, rhs: &mut [T]) {
        let n = self.inv_pivot.len();
        if rhs.len() != n || n == 0 {
            return;
        }
        rhs[0] = rhs[0] * self.inv_pivot[0];
        for i in 1..n {
            rhs[i] = (rhs[i] - rhs[i - 1] * self.sub[i]) * self.inv_pivot[i];
        }
        for i in (0..n - 1).rev() {
            rhs[i] = rhs[i] - rhs[i + 1] * self.sup_mod[i];
        }
    }
}

/// A cyclic tridiagonal matrix: row `i` is
/// `sub[i] x[i-1] + diag[i] x[i] + sup[i] x[i+1]`, indices modulo `n` (`n >= 3`).
#[derive(Debug, Clone)]
pub(crate) struct CyclicTridiag {
    sub: Vec<f64>,
    diag: Vec<f64>,
    sup: Vec<f64>,
}

impl CyclicTridiag {
    /// Builds the matrix from its three cyclic diagonals (all of length `n`).
    pub(crate) fn new(sub: Vec<f64>, diag: Vec<f64>, sup: Vec<f64>) -> CyclicTridiag {
        CyclicTridiag { sub, diag, sup }
    }

    /// `A x`.
    #[cfg(test)]
    pub(crate) fn mul<T: Value>(&self, x: &[T]) -> Vec<T> {
        let n = x.len();
        (0..n)
            .map(|i| {
                let prev = x[(i + n - 1) % n];
                let next = x[(i + 1) % n];
                prev * self.sub[i] + x[i] * self.diag[i] + next * self.sup[i]
            })
            .collect()
    }

    /// Solves `A x = rhs` in O(n) by Sherman–Morrison: `A = T + u vᵀ` with `T`
    /// tridiagonal. One step of iterative refinement follows, which costs one
    /// more O(n) pass and brings the residual to rounding level even for very
    /// uneven parameter spacing.
    pub(crate) fn solve<T: Value>(&self, rhs: &[T]) -> Result<Vec<T>, Singular> {
        let n = self.diag.len();
        if n < 3 || rhs.len() != n || self.sub.len() != n || self.sup.len() != n {
            return Err(Singular);
        }
        // Corner entries: A[0][n-1] = alpha, A[n-1][0] = beta.
        let alpha = self.sub[0];
        let beta = self.sup[n - 1];
        let gamma = -self.diag[0];
        if gamma == 0.0 {
            return Err(Singular);
        }
        let mut diag = self.diag.clone();
        diag[0] -= gamma;
        diag[n - 1] -= alpha * beta / gamma;
        let lu = TridiagLu::factor(&self.sub, &diag, &self.sup)?;
        // z = T^-1 u, u = [gamma, 0, .., 0, beta]
        let mut z = vec![0.0f64; n];
        z[0] = gamma;
        z[n - 1] = beta;
        lu.solve(&mut z);
        // v = [1, 0, .., 0, alpha / gamma]
        let vz = z[0] + z[n - 1] * (alpha / gamma);
        let denom = 1.0 + vz;
        if !denom.is_finite() || denom.abs() < PIVOT_TOL {
            return Err(Singular);
        }
        let solve_in_place = |y: &mut [T]| {
            lu.solve(y);
            let f = (y[0] + y[n - 1] * (alpha / gamma)) * (1.0 / denom);
            for (yi, &zi) in y.iter_mut().zip(&z) {
                *yi = *yi - f * zi;
            }
        };
        let mut x = rhs.to_vec();
        solve_in_place(&mut x);
        // One step of iterative refinement: r = rhs - A x, x += A^-1 r.
        let mut r: Vec<T> = (0..n)
            .map(|i| {
                let prev = x[(i + n - 1) % n];
                let next = x[(i + 1) % n];
                rhs[i] - (prev * self.sub[i] + x[i] * self.diag[i] + next * self.sup[i])
            })
            .collect();
        solve_in_place(&mut r);
        for (xi, ri) in x.iter_mut().zip(r) {
            *xi = *xi + ri;
        }
        Ok(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tridiagonal_solves_a_known_system() {
        // [2 1 0; 1 3 1; 0 1 2] x = [4, 10, 8] -> x = [1, 2, 3]
        let lu = TridiagLu::factor(&[0.0, 1.0, 1.0], &[2.0, 3.0, 2.0], &[1.0, 1.0, 0.0]).unwrap();
        let mut r = vec![4.0, 10.0, 8.0];
        lu.solve(&mut r);
        for (a, b) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((a - b).abs() < 1e-14, "{r:?}");
        }
    }

    #[test]
    fn cyclic_solve_matches_multiplication() {
        let n = 7;
        let sub: Vec<f64> = (0..n).map(|i| 0.1 + 0.05 * i as f64).collect();
        let sup: Vec<f64> = (0..n).map(|i| 0.3 - 0.02 * i as f64).collect();
        let diag: Vec<f64> = (0..n).map(|i| 1.0 - sub[i] - sup[i]).collect();
        let a = CyclicTridiag::new(sub, diag, sup);
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 2.0).collect();
        let rhs = a.mul(&x_true);
        let x = a.solve(&rhs).unwrap();
        for (a, b) in x.iter().zip(&x_true) {
            assert!((a - b).abs() < 1e-13, "{x:?} vs {x_true:?}");
        }
    }

    #[test]
    fn singular_matrices_are_reported() {
        assert_eq!(
            TridiagLu::factor(&[0.0, 1.0], &[0.0, 1.0], &[1.0, 0.0]).unwrap_err(),
            Singular
        );
        let a = CyclicTridiag::new(vec![0.0; 3], vec![0.0; 3], vec![0.0; 3]);
        assert!(a.solve(&[1.0, 2.0, 3.0]).is_err());
    }
}
