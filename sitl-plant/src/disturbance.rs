//! Disturbances acting on the truth vehicle, and the command-line schedule that switches them on.

use nalgebra::Vector3;
use quad_model::Input4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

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

/// Gusts: a seeded first-order Gauss-Markov force added to the wind, independently on each ENU
/// axis, with stationary standard deviation `std_n` and correlation time `tau_s`. Updated once per
/// control period, so a run is the same for the same seed and period.
#[derive(Clone, Debug)]
pub struct Gust {
    std_n: f64,
    tau_s: f64,
    rng: ChaCha8Rng,
    force_enu_n: Vector3<f64>,
}

impl Gust {
    /// A gust process starting at zero force.
    pub fn new(std_n: f64, tau_s: f64, seed: u64) -> Self {
        Self {
            std_n,
            tau_s,
            rng: ChaCha8Rng::seed_from_u64(seed),
            force_enu_n: Vector3::zeros(),
        }
    }

    /// The gust force in effect, world ENU, N.
    pub fn force_enu_n(&self) -> Vector3<f64> {
        self.force_enu_n
    }

    /// Advance by `dt_s`: f <- a f + std sqrt(1 - a^2) w, a = exp(-dt / tau), w unit normal.
    pub fn advance(&mut self, dt_s: f64) {
        let a = (-dt_s / self.tau_s).exp();
        let k = self.std_n * (1.0 - a * a).sqrt();
        for i in 0..3 {
            let w: f64 = StandardNormal.sample(&mut self.rng);
            self.force_enu_n[i] = a * self.force_enu_n[i] + k * w;
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn gusts_are_seeded_and_have_the_asked_spread() {
        let run = |seed| {
            let mut g = Gust::new(2.0, 1.0, seed);
            (0..20_000)
                .map(|_| {
                    g.advance(0.01);
                    g.force_enu_n()[0]
                })
                .collect::<Vec<f64>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
        let v = run(7);
        let var = v.iter().map(|f| f * f).sum::<f64>() / v.len() as f64;
        assert!((var.sqrt() - 2.0).abs() < 0.6, "std {}", var.sqrt());
    }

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
