//! The NMPC's prediction model: RK4 over one control period (optionally in sub-steps) with the
//! analytic Jacobian of that discrete step.
//!
//! The sensitivities are propagated through the four RK4 stages with the model's own continuous
//! Jacobians, so the discrete Jacobian is exact for the integrator the QP predicts with (not an
//! approximation such as `I + A Ts`). That is what makes one SQP iteration per period converge.

use nalgebra::{SMatrix, Vector3};
use quad_model::dynamics::f_unclipped;
use quad_model::{jacobians, rk4_step, Input4, Params, State12};

/// d(x+)/dx of one discrete step.
pub type Jx = SMatrix<f64, 12, 12>;
/// d(x+)/du of one discrete step.
pub type Ju = SMatrix<f64, 12, 4>;

/// One control period of the nonlinear model, held input, constant external force.
#[derive(Clone, Debug)]
pub struct StepModel {
    params: Params,
    ts_s: f64,
    substeps: usize,
}

impl StepModel {
    /// `substeps` RK4 steps of `ts_s / substeps` each (at least one).
    pub fn new(params: Params, ts_s: f64, substeps: usize) -> Self {
        Self {
            params,
            ts_s,
            substeps: substeps.max(1),
        }
    }

    /// The vehicle parameters the model predicts with.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The period one step covers, s.
    pub fn ts_s(&self) -> f64 {
        self.ts_s
    }

    /// x(t + Ts) from x(t) with `u` held and `force_enu_n` (world ENU, N) acting throughout.
    pub fn step(&self, x: &State12, u: &Input4, force_enu_n: &Vector3<f64>) -> State12 {
        let h = self.ts_s / self.substeps as f64;
        let mut x = *x;
        for _ in 0..self.substeps {
            x = rk4_step(&self.params, &x, u, force_enu_n, h);
        }
        x
    }

    /// The step and its Jacobians `(x+, d x+/dx, d x+/du)`, without the input clip (the QP keeps
    /// the inputs inside the bounds, where the clip is the identity).
    pub fn step_with_jacobians(
        &self,
        x: &State12,
        u: &Input4,
        force_enu_n: &Vector3<f64>,
    ) -> (State12, Jx, Ju) {
        let h = self.ts_s / self.substeps as f64;
        let p = &self.params;
        let eye = Jx::identity();
        let mut x = *x;
        let mut sx = eye;
        let mut su = Ju::zeros();
        for _ in 0..self.substeps {
            let k1 = f_unclipped(p, &x, u, force_enu_n);
            let (a1, b1) = jacobians(p, &x, u);
            let x2 = x + k1 * (h / 2.0);
            let k2 = f_unclipped(p, &x2, u, force_enu_n);
            let (a2, b2) = jacobians(p, &x2, u);
            let x3 = x + k2 * (h / 2.0);
            let k3 = f_unclipped(p, &x3, u, force_enu_n);
            let (a3, b3) = jacobians(p, &x3, u);
            let x4 = x + k3 * h;
            let k4 = f_unclipped(p, &x4, u, force_enu_n);
            let (a4, b4) = jacobians(p, &x4, u);
            // Stage sensitivities with respect to the sub-step's start state and the input.
            let dk1x = a1;
            let dk1u = b1;
            let dk2x = a2 * (eye + dk1x * (h / 2.0));
            let dk2u = a2 * dk1u * (h / 2.0) + b2;
            let dk3x = a3 * (eye + dk2x * (h / 2.0));
            let dk3u = a3 * dk2u * (h / 2.0) + b3;
            let dk4x = a4 * (eye + dk3x * h);
            let dk4u = a4 * dk3u * h + b4;
            let phi = eye + (dk1x + dk2x * 2.0 + dk3x * 2.0 + dk4x) * (h / 6.0);
            let gamma = (dk1u + dk2u * 2.0 + dk3u * 2.0 + dk4u) * (h / 6.0);
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            su = phi * su + gamma;
            sx = phi * sx;
        }
        (x, sx, su)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::ix;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_point(rng: &mut ChaCha8Rng) -> (State12, Input4) {
        let mut x = State12::from_fn(|_, _| rng.gen_range(-0.6..0.6));
        x[ix::X] = rng.gen_range(-3.0..3.0);
        let u = Input4::from_fn(|_, _| rng.gen_range(0.2..1.3));
        (x, u)
    }

    #[test]
    fn step_matches_quad_model_rk4() {
        let m = StepModel::new(Params::nominal(), 0.1, 2);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let f = Vector3::new(1.0, -2.0, -5.0);
        for _ in 0..20 {
            let (x, u) = random_point(&mut rng);
            let (xn, _, _) = m.step_with_jacobians(&x, &u, &f);
            assert!((xn - m.step(&x, &u, &f)).amax() < 1e-12);
        }
    }

    #[test]
    fn jacobian_of_the_rk4_step_matches_central_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for substeps in [1, 3] {
            let m = StepModel::new(Params::nominal(), 0.1, substeps);
            let f = Vector3::new(0.5, 0.3, -11.2);
            for _ in 0..30 {
                let (x, u) = random_point(&mut rng);
                let (_, jx, ju) = m.step_with_jacobians(&x, &u, &f);
                let h = 1e-6;
                for j in 0..12 {
                    let (mut xp, mut xm) = (x, x);
                    xp[j] += h;
                    xm[j] -= h;
                    let col = (m.step(&xp, &u, &f) - m.step(&xm, &u, &f)) / (2.0 * h);
                    let err = (col - jx.column(j)).amax();
                    assert!(err < 1e-7, "dx column {j}, substeps {substeps}: {err}");
                }
                for j in 0..4 {
                    let (mut up, mut um) = (u, u);
                    up[j] += h;
                    um[j] -= h;
                    let col = (m.step(&x, &up, &f) - m.step(&x, &um, &f)) / (2.0 * h);
                    let err = (col - ju.column(j)).amax();
                    assert!(err < 1e-7, "du column {j}, substeps {substeps}: {err}");
                }
            }
        }
    }

    #[test]
    fn a_wrong_jacobian_would_be_caught() {
        // The first-order approximation I + A Ts is what a lazy implementation would use; the
        // finite-difference check above must be able to tell it apart from the exact one.
        let m = StepModel::new(Params::nominal(), 0.1, 1);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (x, u) = random_point(&mut rng);
        let (_, jx, _) = m.step_with_jacobians(&x, &u, &Vector3::zeros());
        let (a, _) = jacobians(m.params(), &x, &u);
        let euler = Jx::identity() + a * 0.1;
        assert!((euler - jx).amax() > 1e-3);
    }
}
