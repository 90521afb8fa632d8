//! Seeded Gaussian noise on the state the plant reports (the truth log stays exact).

use quad_model::{ix, State12};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Standard deviations of the reported-state noise; zero switches a group off.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseStd {
    /// Position, each ENU axis, m.
    pub pos_m: f64,
    /// Velocity, each ENU axis, m/s.
    pub vel_m_s: f64,
    /// Roll, pitch and yaw, rad.
    pub att_rad: f64,
    /// Body rates, rad/s.
    pub rate_rad_s: f64,
}

/// The noise source: one ChaCha8 stream from `--seed`, twelve draws per reported state.
#[derive(Clone, Debug)]
pub struct Noise {
    std: NoiseStd,
    rng: ChaCha8Rng,
}

impl Noise {
    /// A noise source with the given standard deviations and seed.
    pub fn new(std: NoiseStd, seed: u64) -> Self {
        Self {
            std,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The standard deviations.
    pub fn std(&self) -> &NoiseStd {
        &self.std
    }

    /// `x` plus noise. Always draws twelve samples, so the stream does not depend on which groups are on.
    pub fn apply(&mut self, x: &State12) -> State12 {
        let unit = Normal::new(0.0, 1.0).expect("unit normal is valid");
        let mut y = *x;
        for i in 0..12 {
            let sigma = match i {
                ix::WX | ix::WY | ix::WZ => self.std.rate_rad_s,
                ix::ROLL | ix::PITCH | ix::YAW => self.std.att_rad,
                ix::VX | ix::VY | ix::VZ => self.std.vel_m_s,
                _ => self.std.pos_m,
            };
            y[i] += sigma * unit.sample(&mut self.rng);
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_noise_and_std_is_respected() {
        let std = NoiseStd {
            pos_m: 0.1,
            ..Default::default()
        };
        let mut a = Noise::new(std, 3);
        let mut b = Noise::new(std, 3);
        let x = State12::zeros();
        let mut sum_sq = 0.0;
        for _ in 0..2000 {
            let (ya, yb) = (a.apply(&x), b.apply(&x));
            assert_eq!(ya, yb);
            assert_eq!(ya.fixed_rows::<9>(0).amax(), 0.0);
            sum_sq += ya[ix::X] * ya[ix::X];
        }
        let sd = (sum_sq / 2000.0).sqrt();
        assert!((sd - 0.1).abs() < 0.01, "sample std {sd}");
        assert_ne!(Noise::new(std, 4).apply(&x), Noise::new(std, 3).apply(&x));
    }
}
