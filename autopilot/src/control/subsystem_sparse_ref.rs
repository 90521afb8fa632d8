//! Test-only: the earlier sparse formulation of the subsystem QP (states as variables, equality
//! dynamics), kept as the reference the condensed QP must reproduce.

use super::super::polytope::Polytope;
use super::super::qp::{loop_settings, Qp, QpOutcome, Triplets};
use super::{SLACK_L1_REL, SLACK_L2_REL};
use nalgebra::DMatrix;

/// The sparse QP and the per-step data it needs.
pub struct SparseReference {
    qp: Qp,
    n: usize,
    horizon: usize,
    tilt: Option<(usize, f64, f64)>,
    input_box: (f64, f64),
    q_vec: Vec<f64>,
    b_vec: Vec<f64>,
    row_u: usize,
    row_tilt: usize,
}

impl SparseReference {
    /// Build from the same ingredients as the condensed QP.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &[f64],
        r: f64,
        p: &DMatrix<f64>,
        term: &Polytope,
        tilt: Option<(usize, f64, f64)>,
        input_box: (f64, f64),
        horizon: usize,
    ) -> Self {
        let n = a.nrows();
        let x = |k: usize, i: usize| k * n + i;
        let nx = n * (horizon + 1);
        let u0 = nx;
        let s0 = u0 + horizon;
        let st = s0 + if tilt.is_some() { horizon } else { 0 };
        let n_vars = st + 1;
        let row_u = nx;
        let row_tilt = row_u + 2 * horizon;
        let row_term = row_tilt + if tilt.is_some() { 3 * horizon } else { 0 };
        let mut pu = Triplets::new();
        for k in 0..horizon {
            for (i, &qi) in q.iter().enumerate() {
                pu.push((x(k, i), x(k, i), 2.0 * qi));
            }
            pu.push((u0 + k, u0 + k, 2.0 * r));
        }
        for i in 0..n {
            for j in i..n {
                pu.push((x(horizon, i), x(horizon, j), 2.0 * p[(i, j)]));
            }
        }
        let mut qv = vec![0.0; n_vars];
        let scale = p.amax().max(1.0);
        for (s, qs) in qv.iter_mut().enumerate().skip(s0) {
            pu.push((s, s, SLACK_L2_REL * scale));
            *qs = SLACK_L1_REL * scale;
        }
        let mut at = Triplets::new();
        let n_rows = row_term + term.n_rows() + 1;
        let mut bv = vec![0.0; n_rows];
        for i in 0..n {
            at.push((i, x(0, i), 1.0));
        }
        for k in 0..horizon {
            for i in 0..n {
                let row = n + k * n + i;
                at.push((row, x(k + 1, i), 1.0));
                for j in 0..n {
                    at.push((row, x(k, j), -a[(i, j)]));
                }
                at.push((row, u0 + k, -b[(i, 0)]));
            }
        }
        for k in 0..horizon {
            at.push((row_u + 2 * k, u0 + k, 1.0));
            at.push((row_u + 2 * k + 1, u0 + k, -1.0));
        }
        if let Some((ti, _, _)) = tilt {
            for k in 0..horizon {
                let row = row_tilt + 3 * k;
                let s = s0 + k;
                at.push((row, x(k + 1, ti), 1.0));
                at.push((row, s, -1.0));
                at.push((row + 1, x(k + 1, ti), -1.0));
                at.push((row + 1, s, -1.0));
                at.push((row + 2, s, -1.0));
            }
        }
        for rr in 0..term.n_rows() {
            for j in 0..n {
                at.push((row_term + rr, x(horizon, j), term.h[(rr, j)]));
            }
            at.push((row_term + rr, st, -1.0));
            bv[row_term + rr] = term.k[rr];
        }
        at.push((row_term + term.n_rows(), st, -1.0));
        let qp = Qp::new(n_vars, &pu, &qv, &at, &bv, nx, loop_settings(100.0)).unwrap();
        Self {
            qp,
            n,
            horizon,
            tilt,
            input_box,
            q_vec: qv,
            b_vec: bv,
            row_u,
            row_tilt,
        }
    }

    /// Solve for the initial delta `dx0`, the reference `xr` (node-major), `ur` and the
    /// residuals `resid`; the input moves `Δw_0 .. Δw_{N-1}` on success.
    pub fn solve(
        &mut self,
        dx0: &[f64],
        xr: &[f64],
        ur: &[f64],
        resid: &[f64],
    ) -> Option<Vec<f64>> {
        let (n, h) = (self.n, self.horizon);
        self.b_vec[..n].copy_from_slice(dx0);
        self.b_vec[n..n + h * n].copy_from_slice(resid);
        let (lo, hi) = self.input_box;
        for k in 0..h {
            self.b_vec[self.row_u + 2 * k] = hi - ur[k];
            self.b_vec[self.row_u + 2 * k + 1] = ur[k] - lo;
        }
        if let Some((ti, tlo, thi)) = self.tilt {
            for k in 0..h {
                let t = xr[(k + 1) * n + ti];
                self.b_vec[self.row_tilt + 3 * k] = thi - t;
                self.b_vec[self.row_tilt + 3 * k + 1] = t - tlo;
            }
        }
        let out = self.qp.solve(&self.q_vec, &self.b_vec).ok()?;
        matches!(out, QpOutcome::Optimal)
            .then(|| self.qp.x()[n * (h + 1)..n * (h + 1) + h].to_vec())
    }
}
