//! Discrete algebraic Riccati equation and the LQR gain.

use nalgebra::DMatrix;

/// Solution of the DARE `P = Q + A'PA - A'PB (R + B'PB)^-1 B'PA`, with gain `K` (u = -K x).
#[derive(Clone, Debug)]
pub struct DareSolution {
    /// Cost-to-go matrix.
    pub p: DMatrix<f64>,
    /// LQR gain, u = -K x.
    pub k: DMatrix<f64>,
    /// Iterations used.
    pub iterations: usize,
    /// Max-abs residual of the Riccati equation at the returned P.
    pub residual: f64,
}

/// Solve the DARE by fixed-point iteration to convergence; `None` if it does not converge.
///
/// Converged means the relative change per iteration fell below 1e-13, or stopped falling (for
/// 200 iterations) below 1e-9: with large weights the round-off floor of the iteration sits
/// near 1e-11 relative, and demanding 1e-13 there failed good designs.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DareSolution> {
    let mut p = q.clone();
    let (mut best, mut stalled) = (f64::INFINITY, 0);
    for it in 1..=100_000 {
        let (next, _) = riccati_step(a, b, q, r, &p)?;
        let change = (&next - &p).amax() / next.amax().max(1.0);
        p = next;
        if change < best * 0.999 {
            (best, stalled) = (change, 0);
        } else {
            stalled += 1;
        }
        if change < 1e-13 || (stalled >= 200 && best < 1e-9) {
            let (check, k) = riccati_step(a, b, q, r, &p)?;
            let residual = (&check - &p).amax();
            return Some(DareSolution {
                p,
                k,
                iterations: it,
                residual,
            });
        }
    }
    None
}

fn riccati_step(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let bt_p = b.transpose() * p;
    let s = r + &bt_p * b;
    let k = s.try_inverse()? * &bt_p * a;
    let next = q + a.transpose() * p * a - a.transpose() * p * b * &k;
    Some(((&next + next.transpose()) * 0.5, k))
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::{Axis, Params, Subsystem};

    #[test]
    fn dare_residual_is_small_and_closed_loop_is_stable() {
        let p = Params::nominal();
        for axis in Axis::ALL {
            let (a, b) = Subsystem::at_hover(&p, axis).discrete(0.1);
            let n = a.nrows();
            let sol = dare(
                &a,
                &b,
                &DMatrix::identity(n, n),
                &DMatrix::from_element(1, 1, 10.0),
            )
            .unwrap();
            assert!(sol.residual < 1e-8, "{axis:?} residual {}", sol.residual);
            let acl = &a - &b * &sol.k;
            let rho = acl
                .complex_eigenvalues()
                .iter()
                .map(|e| e.norm())
                .fold(0.0, f64::max);
            assert!(rho < 1.0, "{axis:?} spectral radius {rho}");
        }
    }
}
