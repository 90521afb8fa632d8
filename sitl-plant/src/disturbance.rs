//! Disturbances acting on the truth vehicle, and the command-line schedule that switches them on.

use nalgebra::Vector3;
use quad_model::Input4;

/// The disturbances in effect at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disturbances {
    /// Payload added to the vehicle mass, kg (inertia unchanged: a point mass at the centre).
    pub extra_mass_kg: f64,
    /// Added to every rotor input before the clip to [0, 1.5] (the course's -0.1 case).
    pub rotor_bias: f64,
    /// Added to each rotor's input as well, before the clip: an imbalance (a constant moment on
    /// x, y or yaw). Zero in the simulator process; the in-process flights set it.
    pub rotor_offsets: Input4,
    /// Constant external force, world ENU, N.
    pub wind_enu_n: Vector3<f64>,
}

impl Default for Disturbances {
    fn default() -> Self {
        Self {
            extra_mass_kg: 0.0,
            rotor_bias: 0.0,
            rotor_offsets: Input4::zeros(),
            wind_enu_n: Vector3::zeros(),
        }
    }
}

/// One scheduled change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Change {
    /// Set the payload, kg.
    Payload(f64),
    /// Set the rotor bias.
    RotorBias(f64),
    /// Set the per-rotor offsets.
    RotorOffsets(Input4),
    /// Set the wind force, ENU, N.
    Wind(Vector3<f64>),
}

/// Changes that fire once, each at its simulated time.
#[derive(Clone, Debug, Default)]
pub struct Schedule {
    pending: Vec<(f64, Change)>,
}

impl Schedule {
    /// Add `change` at simulated time `at_s`.
    pub fn at(mut self, at_s: f64, change: Change) -> Self {
        self.pending.push((at_s, change));
        self.pending.sort_by(|a, b| a.0.total_cmp(&b.0));
        self
    }

    /// Apply (and forget) every change due at or before `t_s`.
    pub fn apply_due(&mut self, t_s: f64, d: &mut Disturbances) {
        while let Some(&(at, change)) = self.pending.first() {
            if at > t_s {
                break;
            }
            match change {
                Change::Payload(kg) => d.extra_mass_kg = kg,
                Change::RotorBias(b) => d.rotor_bias = b,
                Change::RotorOffsets(o) => d.rotor_offsets = o,
                Change::Wind(w) => d.wind_enu_n = w,
            }
            self.pending.remove(0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changes_fire_in_time_order_once() {
        let mut s = Schedule::default()
            .at(2.0, Change::RotorBias(-0.1))
            .at(1.0, Change::Payload(2.0));
        let mut d = Disturbances::default();
        s.apply_due(0.5, &mut d);
        assert_eq!(d, Disturbances::default());
        s.apply_due(1.0, &mut d);
        assert_eq!(d.extra_mass_kg, 2.0);
        assert_eq!(d.rotor_bias, 0.0);
        d.extra_mass_kg = 0.0; // a sim-control override wins from now on
        s.apply_due(5.0, &mut d);
        assert_eq!((d.extra_mass_kg, d.rotor_bias), (0.0, -0.1));
    }
}
