//! A minimal force-disturbance estimate from one-step prediction errors of the nonlinear model.
//!
//! It makes the NMPC offset-free on its own: the velocity the model predicted for this period
//! (from the last state and the command actually applied) is compared with the new estimate, and
//! the force that explains the difference is integrated with gain `gain` (0 < gain <= 1, the
//! fraction of the error removed per period). A constant rotor bias or a payload shows up as a
//! downward force, reported as an extra mass. The linear cascade's observer can replace it: the
//! [`Switcher`](super::Switcher) only needs a [`Disturbance`].

use super::model::StepModel;
use super::Disturbance;
use nalgebra::Vector3;
use quad_model::{ix, Input4, State12};

/// Integrating estimate of a constant world-frame force on the vehicle.
#[derive(Clone, Debug)]
pub struct DisturbanceObserver {
    model: StepModel,
    gain: f64,
    force_enu_n: Vector3<f64>,
    last: Option<(State12, Input4)>,
    updates: u32,
}

impl DisturbanceObserver {
    /// `model` is the NMPC's prediction model (one control period per step).
    pub fn new(model: StepModel, gain: f64) -> Self {
        Self {
            model,
            gain: gain.clamp(0.0, 1.0),
            force_enu_n: Vector3::zeros(),
            last: None,
            updates: 0,
        }
    }

    /// Forget the estimate and the last state (a new flight).
    pub fn reset(&mut self) {
        self.force_enu_n = Vector3::zeros();
        self.last = None;
        self.updates = 0;
    }

    /// Update the estimate with the new state estimate (compared with the prediction from the
    /// pair given to the last [`DisturbanceObserver::record`]) and return it.
    pub fn observe(&mut self, x: &State12) -> Disturbance {
        if let Some((x_prev, u_prev)) = self.last.take() {
            let pred = self.model.step(&x_prev, &u_prev, &self.force_enu_n);
            let m = self.model.params().mass_kg;
            let ts = self.model.ts_s();
            for a in 0..3 {
                let err = x[ix::VX + a] - pred[ix::VX + a];
                self.force_enu_n[a] += self.gain * m * err / ts;
            }
            self.updates += 1;
        }
        self.estimate()
    }

    /// The state of this period and the command applied from it until the next `observe`.
    pub fn record(&mut self, x: &State12, u_applied: &Input4) {
        self.last = Some((*x, *u_applied));
    }

    /// The estimate; `None` fields until the first prediction error was seen.
    pub fn estimate(&self) -> Disturbance {
        if self.updates == 0 {
            return Disturbance::default();
        }
        let g = self.model.params().g_m_s2;
        Disturbance {
            extra_mass_kg: Some(-self.force_enu_n[2] / g),
            force_xy_n: Some([self.force_enu_n[0], self.force_enu_n[1]]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::{Params, State12};

    #[test]
    fn rotor_bias_is_seen_as_about_1_14_kg() {
        let model = StepModel::new(Params::nominal(), 0.1, 1);
        let mut obs = DisturbanceObserver::new(model.clone(), 0.5);
        let u = Input4::repeat(Params::nominal().hover_input());
        let biased = u.add_scalar(-0.1);
        let mut x = State12::zeros();
        for _ in 0..40 {
            obs.observe(&x);
            obs.record(&x, &u);
            x = model.step(&x, &biased, &Vector3::zeros());
        }
        let dm = obs.estimate().extra_mass_kg.unwrap();
        assert!((dm - 11.2 / 9.81).abs() < 1e-3, "extra mass {dm}");
    }
}
