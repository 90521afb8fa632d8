//! Continuous nonlinear dynamics `f(x, u)`, trim, analytic Jacobians and a fixed-step RK4.

use crate::params::Params;
use crate::state::{ix, Input4, State12};
use nalgebra::{SMatrix, Vector3};

/// Clip each rotor input to `[u_min, u_max]`, as the course's `quad.f` does for numeric inputs.
pub fn clip_input(p: &Params, u: &Input4) -> Input4 {
    u.map(|ui| ui.clamp(p.u_min, p.u_max))
}

/// `dx/dt = f(x, u)` with the input clip, plus an optional external force (world ENU, N), e.g. wind.
pub fn f_with_force(p: &Params, x: &State12, u: &Input4, force_enu_n: &Vector3<f64>) -> State12 {
    f_unclipped(p, x, &clip_input(p, u), force_enu_n)
}

/// `dx/dt = f(x, u)` with the input clip (the course's `quad.f`).
pub fn f(p: &Params, x: &State12, u: &Input4) -> State12 {
    f_with_force(p, x, u, &Vector3::zeros())
}

/// The smooth part of the dynamics, without the input clip. The Jacobians are those of this function.
pub fn f_unclipped(p: &Params, x: &State12, u: &Input4, force_enu_n: &Vector3<f64>) -> State12 {
    let wrench = p.wrench_matrix() * u;
    let thrust_n = wrench[0];
    let (wx, wy, wz) = (x[ix::WX], x[ix::WY], x[ix::WZ]);
    let (sa, ca) = x[ix::ROLL].sin_cos();
    let (sb, cb) = x[ix::PITCH].sin_cos();
    let i = &p.inertia_kg_m2;
    let a_per_n = thrust_n / p.mass_kg;
    let mut dx = State12::zeros();
    // I w_dot = -w x (I w) + M
    dx[ix::WX] = ((i[1] - i[2]) * wy * wz + wrench[1]) / i[0];
    dx[ix::WY] = ((i[2] - i[0]) * wx * wz + wrench[2]) / i[1];
    dx[ix::WZ] = ((i[0] - i[1]) * wx * wy + wrench[3]) / i[2];
    // Euler rates equal body rates (the course model).
    dx[ix::ROLL] = wx;
    dx[ix::PITCH] = wy;
    dx[ix::YAW] = wz;
    // v_dot = (-m g e3 + F R e3 + F_ext) / m, with R e3 = [sin b, -sin a cos b, cos a cos b].
    dx[ix::VX] = a_per_n * sb + force_enu_n[0] / p.mass_kg;
    dx[ix::VY] = -a_per_n * sa * cb + force_enu_n[1] / p.mass_kg;
    dx[ix::VZ] = a_per_n * ca * cb - p.g_m_s2 + force_enu_n[2] / p.mass_kg;
    dx[ix::X] = x[ix::VX];
    dx[ix::Y] = x[ix::VY];
    dx[ix::Z] = x[ix::VZ];
    dx
}

/// The hover trim: every rotor at m g / (4 kF) (0.70071 nominal), with x_s = 0.
pub fn trim_input(p: &Params) -> Input4 {
    Input4::repeat(p.hover_input())
}

/// Analytic Jacobians `(df/dx, df/du)` of [`f_unclipped`] (no external force) at any `(x, u)`.
pub fn jacobians(
    p: &Params,
    x: &State12,
    u: &Input4,
) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 4>) {
    let k = p.wrench_matrix();
    let thrust_n = (k.row(0) * u)[0];
    let (wx, wy, wz) = (x[ix::WX], x[ix::WY], x[ix::WZ]);
    let (sa, ca) = x[ix::ROLL].sin_cos();
    let (sb, cb) = x[ix::PITCH].sin_cos();
    let i = &p.inertia_kg_m2;
    let m = p.mass_kg;
    let mut a = SMatrix::<f64, 12, 12>::zeros();
    a[(ix::WX, ix::WY)] = (i[1] - i[2]) * wz / i[0];
    a[(ix::WX, ix::WZ)] = (i[1] - i[2]) * wy / i[0];
    a[(ix::WY, ix::WX)] = (i[2] - i[0]) * wz / i[1];
    a[(ix::WY, ix::WZ)] = (i[2] - i[0]) * wx / i[1];
    a[(ix::WZ, ix::WX)] = (i[0] - i[1]) * wy / i[2];
    a[(ix::WZ, ix::WY)] = (i[0] - i[1]) * wx / i[2];
    a[(ix::ROLL, ix::WX)] = 1.0;
    a[(ix::PITCH, ix::WY)] = 1.0;
    a[(ix::YAW, ix::WZ)] = 1.0;
    let fm = thrust_n / m;
    a[(ix::VX, ix::PITCH)] = fm * cb;
    a[(ix::VY, ix::ROLL)] = -fm * ca * cb;
    a[(ix::VY, ix::PITCH)] = fm * sa * sb;
    a[(ix::VZ, ix::ROLL)] = -fm * sa * cb;
    a[(ix::VZ, ix::PITCH)] = -fm * ca * sb;
    a[(ix::X, ix::VX)] = 1.0;
    a[(ix::Y, ix::VY)] = 1.0;
    a[(ix::Z, ix::VZ)] = 1.0;

    let mut b = SMatrix::<f64, 12, 4>::zeros();
    for j in 0..4 {
        b[(ix::WX, j)] = k[(1, j)] / i[0];
        b[(ix::WY, j)] = k[(2, j)] / i[1];
        b[(ix::WZ, j)] = k[(3, j)] / i[2];
        let df = k[(0, j)] / m;
        b[(ix::VX, j)] = df * sb;
        b[(ix::VY, j)] = -df * sa * cb;
        b[(ix::VZ, j)] = df * ca * cb;
    }
    (a, b)
}

/// One classical RK4 step of `dt` seconds with `u` held (zero-order hold) and a constant external force.
pub fn rk4_step(
    p: &Params,
    x: &State12,
    u: &Input4,
    force_enu_n: &Vector3<f64>,
    dt: f64,
) -> State12 {
    let uc = clip_input(p, u);
    let k1 = f_unclipped(p, x, &uc, force_enu_n);
    let k2 = f_unclipped(p, &(x + k1 * (dt / 2.0)), &uc, force_enu_n);
    let k3 = f_unclipped(p, &(x + k2 * (dt / 2.0)), &uc, force_enu_n);
    let k4 = f_unclipped(p, &(x + k3 * dt), &uc, force_enu_n);
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn hover_trim_is_an_equilibrium() {
        let p = Params::nominal();
        let us = trim_input(&p);
        assert!((us[0] - 0.700_714_285_7).abs() < 1e-9);
        let dx = f(&p, &State12::zeros(), &us);
        assert!(dx.norm() < 1e-12, "f(x_s, u_s) = {dx}");
        // yaw and position are free at equilibrium
        let mut x = State12::zeros();
        x[ix::X] = 3.0;
        x[ix::YAW] = 1.0;
        assert!(f(&p, &x, &us).norm() < 1e-12);
    }

    #[test]
    fn input_is_clipped() {
        let p = Params::nominal();
        let x = State12::zeros();
        let a = f(&p, &x, &Input4::repeat(3.0));
        let b = f(&p, &x, &Input4::repeat(1.5));
        assert_eq!(a, b);
        assert_eq!(f(&p, &x, &Input4::repeat(-1.0))[ix::VZ], -9.81);
    }

    #[test]
    fn jacobians_match_central_differences() {
        let p = Params::nominal();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let zero = Vector3::zeros();
        for _ in 0..50 {
            let x = State12::from_fn(|_, _| rng.gen_range(-0.8..0.8));
            let u = Input4::from_fn(|_, _| rng.gen_range(0.1..1.4));
            let (a, b) = jacobians(&p, &x, &u);
            let h = 1e-6;
            for j in 0..12 {
                let mut xp = x;
                let mut xm = x;
                xp[j] += h;
                xm[j] -= h;
                let col =
                    (f_unclipped(&p, &xp, &u, &zero) - f_unclipped(&p, &xm, &u, &zero)) / (2.0 * h);
                assert!((col - a.column(j)).amax() < 1e-6, "A column {j}");
            }
            for j in 0..4 {
                let mut up = u;
                let mut um = u;
                up[j] += h;
                um[j] -= h;
                let col =
                    (f_unclipped(&p, &x, &up, &zero) - f_unclipped(&p, &x, &um, &zero)) / (2.0 * h);
                assert!((col - b.column(j)).amax() < 1e-6, "B column {j}");
            }
        }
    }

    #[test]
    fn hover_linearisation_matches_the_course_printout() {
        let p = Params::nominal();
        let (a, b) = jacobians(&p, &State12::zeros(), &trim_input(&p));
        assert!((a[(ix::VX, ix::PITCH)] - 9.81).abs() < 1e-12);
        assert!((a[(ix::VY, ix::ROLL)] + 9.81).abs() < 1e-12);
        assert!((b[(ix::WX, 1)] - 0.56).abs() < 1e-12);
        assert!((b[(ix::WY, 0)] + 0.56).abs() < 1e-12);
        assert!((b[(ix::WZ, 0)] - 11.0 / 15.0).abs() < 1e-12);
        assert!((b[(ix::VZ, 2)] - 3.5).abs() < 1e-12);
    }

    #[test]
    fn rk4_is_fourth_order() {
        let p = Params::nominal();
        let mut x0 = State12::zeros();
        x0[ix::WX] = 0.3;
        x0[ix::WZ] = 0.5;
        x0[ix::ROLL] = 0.2;
        let u = Input4::new(0.8, 0.6, 0.75, 0.7);
        let run = |n: usize| {
            let mut x = x0;
            for _ in 0..n {
                x = rk4_step(&p, &x, &u, &Vector3::zeros(), 1.0 / n as f64);
            }
            x
        };
        let reference = run(4096);
        let e1 = (run(16) - reference).norm();
        let e2 = (run(32) - reference).norm();
        assert!(e1 / e2 > 12.0, "error ratio {}", e1 / e2);
    }
}
