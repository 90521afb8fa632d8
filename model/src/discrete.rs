//! Zero-order-hold discretisation by matrix exponential.

use nalgebra::DMatrix;

/// Matrix exponential by scaling and squaring with a Taylor series (accurate to machine precision
/// for the small, well-conditioned matrices of this model).
pub fn expm(m: &DMatrix<f64>) -> DMatrix<f64> {
    assert!(m.is_square(), "expm needs a square matrix");
    let n = m.nrows();
    let norm = m.iter().map(|v| v.abs()).sum::<f64>().max(1e-300);
    let squarings = (norm / 0.25).log2().ceil().max(0.0) as u32;
    let scaled = m / 2f64.powi(squarings as i32);
    let mut result = DMatrix::<f64>::identity(n, n);
    let mut term = DMatrix::<f64>::identity(n, n);
    for k in 1..=24 {
        term = &term * &scaled / k as f64;
        result += &term;
        if term.amax() < 1e-18 * result.amax() {
            break;
        }
    }
    for _ in 0..squarings {
        result = &result * &result;
    }
    result
}

/// ZOH discretisation of `dx/dt = A x + B u` with sample time `ts_s`: returns `(Ad, Bd)`
/// from `expm([[A, B], [0, 0]] ts)`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, ts_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let e = expm(&(aug * ts_s));
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expm_of_rotation_generator() {
        let t = 1.3;
        let m = DMatrix::from_row_slice(2, 2, &[0.0, -t, t, 0.0]);
        let e = expm(&m);
        let want = DMatrix::from_row_slice(2, 2, &[t.cos(), -t.sin(), t.sin(), t.cos()]);
        assert!((e - want).amax() < 1e-13);
    }

    #[test]
    fn zoh_of_double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 1.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let (ad, bd) = zoh(&a, &b, 0.5);
        assert!((ad - DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.5, 1.0])).amax() < 1e-14);
        assert!((bd - DMatrix::from_row_slice(2, 1, &[0.5, 0.125])).amax() < 1e-14);
    }
}
