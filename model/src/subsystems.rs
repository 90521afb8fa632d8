//! The four decoupled subsystems of `quad.decompose` (x, y, z, yaw) and their recombination.
//!
//! Each subsystem keeps a subset of the states and one scalar virtual input `w` in rotor units:
//! the rotors receive `u = u_s + T^T w`. At hover the linearised 12-state system is exactly the
//! sum of the four (see the `decomposition_is_lossless_at_hover` test).

use crate::discrete::zoh;
use crate::dynamics::{jacobians, trim_input};
use crate::params::Params;
use crate::state::{ix, Input4, State12};
use nalgebra::{DMatrix, DVector};

/// Which of the four subsystems.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// East position, through pitch: states [ωy, β, vx, x].
    X,
    /// North position, through roll: states [ωx, α, vy, y].
    Y,
    /// Altitude, through collective thrust: states [vz, z].
    Z,
    /// Heading: states [ωz, γ].
    Yaw,
}

impl Axis {
    /// All four, in the course's reference order [x, y, z, yaw].
    pub const ALL: [Axis; 4] = [Axis::X, Axis::Y, Axis::Z, Axis::Yaw];

    /// Position of this axis in `[x, y, z, yaw]` arrays.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
            Axis::Yaw => 3,
        }
    }

    /// Indices into the 12-state vector, in the subsystem's own order.
    pub fn states(self) -> &'static [usize] {
        match self {
            Axis::X => &[ix::WY, ix::PITCH, ix::VX, ix::X],
            Axis::Y => &[ix::WX, ix::ROLL, ix::VY, ix::Y],
            Axis::Z => &[ix::VZ, ix::Z],
            Axis::Yaw => &[ix::WZ, ix::YAW],
        }
    }

    /// The row `T_i`: how the virtual input spreads over the four rotors.
    pub fn t_row(self) -> [f64; 4] {
        match self {
            Axis::X => [-1.0, 0.0, 1.0, 0.0],
            Axis::Y => [0.0, 1.0, 0.0, -1.0],
            Axis::Z => [1.0, 1.0, 1.0, 1.0],
            Axis::Yaw => [-1.0, 1.0, -1.0, 1.0],
        }
    }

    /// The virtual-input box `[w_min, w_max]` of the project (rotor units, deviation from trim).
    pub fn input_box(self) -> (f64, f64) {
        match self {
            Axis::X | Axis::Y => (-0.3, 0.3),
            Axis::Z => (-0.2, 0.3),
            Axis::Yaw => (-0.2, 0.2),
        }
    }

    /// State bounds `(index in the subsystem, min, max)`: |α|, |β| <= 0.035 rad for x and y.
    pub fn state_bounds(self) -> &'static [(usize, f64, f64)] {
        match self {
            Axis::X | Axis::Y => &[(1, -0.035, 0.035)],
            Axis::Z | Axis::Yaw => &[],
        }
    }

    /// Index (in the subsystem) of the tracked output: position or yaw, always the last state.
    pub fn output_index(self) -> usize {
        self.states().len() - 1
    }
}

/// One subsystem's continuous linearisation at hover, `dx/dt = A x + B w`, `y = C x`.
#[derive(Clone, Debug)]
pub struct Subsystem {
    /// Which subsystem.
    pub axis: Axis,
    /// Continuous state matrix.
    pub a: DMatrix<f64>,
    /// Continuous input matrix (one column, rotor units).
    pub b: DMatrix<f64>,
    /// Output row picking the tracked state.
    pub c: DMatrix<f64>,
}

impl Subsystem {
    /// Linearise the full model at hover and extract this subsystem (`quad.decompose`).
    pub fn at_hover(p: &Params, axis: Axis) -> Self {
        let (a_full, b_full) = jacobians(p, &State12::zeros(), &trim_input(p));
        let s = axis.states();
        let t = axis.t_row();
        let n = s.len();
        let a = DMatrix::from_fn(n, n, |r, c| a_full[(s[r], s[c])]);
        let b = DMatrix::from_fn(n, 1, |r, _| (0..4).map(|j| b_full[(s[r], j)] * t[j]).sum());
        let mut c = DMatrix::zeros(1, n);
        c[(0, axis.output_index())] = 1.0;
        Self { axis, a, b, c }
    }

    /// Zero-order-hold discretisation with period `ts_s`: `(Ad, Bd)`.
    pub fn discrete(&self, ts_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
        zoh(&self.a, &self.b, ts_s)
    }

    /// This subsystem's part of a full state.
    pub fn extract(&self, x: &State12) -> DVector<f64> {
        DVector::from_iterator(
            self.axis.states().len(),
            self.axis.states().iter().map(|&i| x[i]),
        )
    }
}

/// `merge_controllers`: rotor commands from the trim and the four virtual inputs `[w_x, w_y, w_z, w_yaw]`.
pub fn recombine(u_trim: &Input4, w: &[f64; 4]) -> Input4 {
    let mut u = *u_trim;
    for axis in Axis::ALL {
        let t = axis.t_row();
        for (j, tj) in t.iter().enumerate() {
            u[j] += tj * w[axis.index()];
        }
    }
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: &DMatrix<f64>, want: &[f64], tol: f64, what: &str) {
        let w = DMatrix::from_row_slice(a.nrows(), a.ncols(), want);
        assert!((a - &w).amax() < tol, "{what}: got {a}, want {w}");
    }

    #[test]
    fn discrete_matrices_match_model_md_at_0_2_s() {
        let p = Params::nominal();
        let (ad, bd) = Subsystem::at_hover(&p, Axis::X).discrete(0.2);
        #[rustfmt::skip]
        assert_close(&ad, &[1.0, 0.0, 0.0, 0.0, 0.2, 1.0, 0.0, 0.0, 0.1962, 1.962, 1.0, 0.0, 0.01308, 0.1962, 0.2, 1.0], 1e-4, "Ad x");
        assert_close(&bd, &[0.224, 0.0224, 0.01465, 0.000732], 1e-4, "Bd x");
        let (ad, bd) = Subsystem::at_hover(&p, Axis::Y).discrete(0.2);
        #[rustfmt::skip]
        assert_close(&ad, &[1.0, 0.0, 0.0, 0.0, 0.2, 1.0, 0.0, 0.0, -0.1962, -1.962, 1.0, 0.0, -0.01308, -0.1962, 0.2, 1.0], 1e-4, "Ad y");
        assert_close(&bd, &[0.224, 0.0224, -0.01465, -0.000732], 1e-4, "Bd y");
        let (ad, bd) = Subsystem::at_hover(&p, Axis::Z).discrete(0.2);
        assert_close(&ad, &[1.0, 0.0, 0.2, 1.0], 1e-4, "Ad z");
        assert_close(&bd, &[2.8, 0.28], 1e-4, "Bd z");
        let (ad, bd) = Subsystem::at_hover(&p, Axis::Yaw).discrete(0.2);
        assert_close(&ad, &[1.0, 0.0, 0.2, 1.0], 1e-4, "Ad yaw");
        assert_close(&bd, &[-0.5867, -0.05867], 1e-4, "Bd yaw");
    }

    #[test]
    fn discrete_matrices_match_model_md_at_0_1_s() {
        let p = Params::nominal();
        let (_, bd) = Subsystem::at_hover(&p, Axis::X).discrete(0.1);
        assert_close(&bd, &[0.112, 0.0056, 0.001831, 4.578e-5], 1e-4, "Bd x");
        let (_, bd) = Subsystem::at_hover(&p, Axis::Z).discrete(0.1);
        assert_close(&bd, &[1.4, 0.07], 1e-4, "Bd z");
        let (_, bd) = Subsystem::at_hover(&p, Axis::Yaw).discrete(0.1);
        assert_close(&bd, &[-0.2933, -0.01467], 1e-4, "Bd yaw");
    }

    #[test]
    fn decomposition_is_lossless_at_hover() {
        // The four subsystems, re-embedded in 12 states through T, reassemble the full linearisation.
        let p = Params::nominal();
        let (a_full, b_full) = jacobians(&p, &State12::zeros(), &trim_input(&p));
        let mut a_sum = DMatrix::<f64>::zeros(12, 12);
        let mut covered = [false; 12];
        for axis in Axis::ALL {
            let sub = Subsystem::at_hover(&p, axis);
            let s = axis.states();
            for (r, &i) in s.iter().enumerate() {
                covered[i] = true;
                for (c, &j) in s.iter().enumerate() {
                    a_sum[(i, j)] += sub.a[(r, c)];
                }
            }
            // B_full * T^T must be zero outside the subsystem's own states and equal B_i inside.
            let t = axis.t_row();
            for i in 0..12 {
                let bi: f64 = (0..4).map(|j| b_full[(i, j)] * t[j]).sum();
                let want = s
                    .iter()
                    .position(|&k| k == i)
                    .map_or(0.0, |r| sub.b[(r, 0)]);
                assert!((bi - want).abs() < 1e-12, "{axis:?} state {i}");
            }
        }
        assert!(
            covered.iter().all(|&c| c),
            "every state in exactly one subsystem"
        );
        let a_dense = DMatrix::from_fn(12, 12, |r, c| a_full[(r, c)]);
        assert!((a_sum - a_dense).amax() < 1e-12);
        // and the four T rows span the input space, so nothing of u is lost
        let t = DMatrix::from_fn(4, 4, |r, c| Axis::ALL[r].t_row()[c]);
        assert!(t.determinant().abs() > 1.0);
    }

    #[test]
    fn zoh_prediction_matches_fine_rk4_of_the_linear_model() {
        let p = Params::nominal();
        for axis in Axis::ALL {
            let sub = Subsystem::at_hover(&p, axis);
            let n = sub.a.nrows();
            let (ad, bd) = sub.discrete(0.1);
            let x0 = DVector::from_fn(n, |i, _| 0.1 * (i as f64 + 1.0));
            let w = DVector::from_element(1, 0.05);
            let mut x = x0.clone();
            let steps = 1000;
            let h = 0.1 / steps as f64;
            let fl = |x: &DVector<f64>| &sub.a * x + &sub.b * &w;
            for _ in 0..steps {
                let k1 = fl(&x);
                let k2 = fl(&(&x + &k1 * (h / 2.0)));
                let k3 = fl(&(&x + &k2 * (h / 2.0)));
                let k4 = fl(&(&x + &k3 * h));
                x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
            let pred = &ad * &x0 + &bd * &w;
            assert!((pred - x).amax() < 1e-10, "{axis:?}");
        }
    }

    #[test]
    fn recombination_of_hover_and_pure_thrust() {
        let p = Params::nominal();
        let us = trim_input(&p);
        assert_eq!(recombine(&us, &[0.0; 4]), us);
        let u = recombine(&us, &[0.0, 0.0, 0.1, 0.0]);
        assert!((u - us - Input4::repeat(0.1)).amax() < 1e-15);
        let w = p.wrench_matrix() * recombine(&us, &[0.0, 0.0, 0.0, 0.1]);
        assert!(
            (w[3] - (-4.4)).abs() < 1e-12,
            "yaw input sign is negative: {w}"
        );
    }
}
