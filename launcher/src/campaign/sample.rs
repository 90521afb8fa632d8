//! Flight k's inputs, drawn from the campaign's distributions. Each field has its own ChaCha8
//! stream, keyed by the base seed, the field's name and k: flight k's inputs depend only on the
//! base seed and k, and changing one field's distribution leaves the others' draws alone.

use super::dist::Dist;
use super::spec::Spec;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The sampled inputs of one flight (the same for every controller).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
pub struct FlightInputs {
    /// Extra payload, kg.
    pub payload_kg: f64,
    /// When the payload is added, simulated s.
    pub payload_at_s: f64,
    /// Bias on every rotor.
    pub bias_all: f64,
    /// Per-rotor bias u1..u4.
    pub bias_rotor: [f64; 4],
    /// When the bias starts, simulated s.
    pub bias_at_s: f64,
    /// Constant wind force, ENU, N.
    pub wind_enu_n: [f64; 3],
    /// When the wind starts, simulated s.
    pub wind_at_s: f64,
    /// Gust standard deviation, N.
    pub gust_std_n: f64,
    /// Gust correlation time, s.
    pub gust_tau_s: f64,
    /// Gust generator seed.
    pub gust_seed: u64,
    /// Position, velocity, attitude, rate noise (std).
    pub noise_std: [f64; 4],
    /// Sensor-noise seed.
    pub noise_seed: u64,
    /// Truth mass / nominal.
    pub mass_scale: f64,
    /// Truth inertia / nominal.
    pub inertia_scale: f64,
}

/// FNV-1a of a field name: the stream key.
fn key(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn rng(seed: u64, name: &str, k: usize) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed ^ key(name));
    r.set_stream(k as u64);
    r
}

/// Flight k's inputs.
pub fn inputs(spec: &Spec, k: usize) -> FlightInputs {
    let s = spec.seed;
    let d = |name: &str, dist: &Dist| dist.draw(&mut rng(s, name, k));
    let (p, b, w, n, m) = (
        &spec.payload,
        &spec.rotor_bias,
        &spec.wind,
        &spec.noise,
        &spec.model_error,
    );
    FlightInputs {
        payload_kg: d("payload.mass_kg", &p.mass_kg),
        payload_at_s: d("payload.at_s", &p.at_s),
        bias_all: d("rotor_bias.all", &b.all),
        bias_rotor: [
            d("rotor_bias.u1", &b.u1),
            d("rotor_bias.u2", &b.u2),
            d("rotor_bias.u3", &b.u3),
            d("rotor_bias.u4", &b.u4),
        ],
        bias_at_s: d("rotor_bias.at_s", &b.at_s),
        wind_enu_n: [
            d("wind.e_n", &w.e_n),
            d("wind.n_n", &w.n_n),
            d("wind.u_n", &w.u_n),
        ],
        wind_at_s: d("wind.at_s", &w.at_s),
        gust_std_n: d("wind.gust_std_n", &w.gust_std_n),
        gust_tau_s: d("wind.gust_tau_s", &w.gust_tau_s),
        gust_seed: rng(s, "wind.gust_seed", k).gen(),
        noise_std: [
            d("noise.pos_m", &n.pos_m),
            d("noise.vel_m_s", &n.vel_m_s),
            d("noise.att_rad", &n.att_rad),
            d("noise.rate_rad_s", &n.rate_rad_s),
        ],
        noise_seed: rng(s, "noise.seed", k).gen(),
        mass_scale: d("model_error.mass_scale", &m.mass_scale),
        inertia_scale: d("model_error.inertia_scale", &m.inertia_scale),
    }
}

impl FlightInputs {
    /// The extra mass an estimator of the vertical disturbance should find, kg: the payload, the
    /// truth's mass mismatch, the thrust the rotor biases take away and the upward wind, each as
    /// the mass whose weight it equals (nominal vehicle, near hover).
    pub fn mass_equivalent_kg(&self) -> f64 {
        let p = quad_model::Params::nominal();
        let bias: f64 = 4.0 * self.bias_all + self.bias_rotor.iter().sum::<f64>();
        self.payload_kg + (self.mass_scale - 1.0) * p.mass_kg
            - (bias * p.k_f_n + self.wind_enu_n[2]) / p.g_m_s2
    }

    /// The plant's command-line options for these inputs (see `sitl-plant --help`).
    pub fn plant_args(&self) -> Vec<String> {
        let mut a: Vec<String> = Vec::new();
        let mut opt = |k: &str, v: String| a.extend([k.to_string(), v]);
        if self.payload_kg != 0.0 {
            opt("--payload-kg", self.payload_kg.to_string());
            opt("--payload-at", self.payload_at_s.to_string());
        }
        if self.bias_all != 0.0 {
            opt("--bias", self.bias_all.to_string());
        }
        if self.bias_rotor.iter().any(|b| *b != 0.0) {
            let o: Vec<String> = self.bias_rotor.iter().map(f64::to_string).collect();
            opt("--rotor-offsets", o.join(","));
        }
        opt("--bias-at", self.bias_at_s.to_string());
        if self.wind_enu_n.iter().any(|w| *w != 0.0) {
            let w: Vec<String> = self.wind_enu_n.iter().map(f64::to_string).collect();
            opt("--wind-n", w.join(","));
            opt("--wind-at", self.wind_at_s.to_string());
        }
        if self.gust_std_n > 0.0 {
            opt("--gust-std-n", self.gust_std_n.to_string());
            opt("--gust-tau-s", self.gust_tau_s.to_string());
            opt("--gust-seed", self.gust_seed.to_string());
        }
        let names = [
            "--pos-noise-m",
            "--vel-noise-m-s",
            "--att-noise-rad",
            "--rate-noise-rad-s",
        ];
        for (name, v) in names.iter().zip(self.noise_std) {
            if v > 0.0 {
                opt(name, v.to_string());
            }
        }
        opt("--seed", self.noise_seed.to_string());
        if self.mass_scale != 1.0 {
            opt("--mass-scale", self.mass_scale.to_string());
        }
        if self.inertia_scale != 1.0 {
            opt("--inertia-scale", self.inertia_scale.to_string());
        }
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(extra: &str) -> Spec {
        let text = format!(
            "flights = 10\nseed = 7\ncontrollers = [\"linear\"]\n{extra}\n\
             [payload]\nmass_kg = {{ uniform = [0.5, 1.5] }}\n\
             [wind]\ne_n = {{ normal = {{ mean = 0.0, std = 3.0, min = -2.0, max = 2.0 }} }}\n\
             n_n = {{ choice = [-1.0, 1.0] }}\n"
        );
        Spec::parse(&text, "t").unwrap()
    }

    #[test]
    fn flight_k_depends_only_on_the_seed_and_k() {
        let s = spec("");
        assert_eq!(inputs(&s, 3), inputs(&s, 3));
        assert_ne!(inputs(&s, 3), inputs(&s, 4));
        let mut more = s.clone();
        more.flights = 500;
        assert_eq!(
            inputs(&more, 3),
            inputs(&s, 3),
            "the flight count does not matter"
        );
        let other = spec("").clone();
        let mut reseeded = other;
        reseeded.seed = 8;
        assert_ne!(inputs(&reseeded, 3).payload_kg, inputs(&s, 3).payload_kg);
        // Changing one field's distribution leaves the other draws alone.
        let mut heavier = s.clone();
        heavier.payload.mass_kg = Dist::Fixed(1.0);
        let (a, b) = (inputs(&s, 3), inputs(&heavier, 3));
        assert_eq!((a.wind_enu_n, a.noise_seed), (b.wind_enu_n, b.noise_seed));
    }

    #[test]
    fn draws_respect_their_distributions() {
        let s = spec("");
        let all: Vec<FlightInputs> = (0..400).map(|k| inputs(&s, k)).collect();
        assert!(all.iter().all(|i| (0.5..=1.5).contains(&i.payload_kg)));
        assert!(all.iter().all(|i| (-2.0..=2.0).contains(&i.wind_enu_n[0])));
        assert!(
            all.iter().any(|i| i.wind_enu_n[0] == 2.0),
            "clipped, not redrawn"
        );
        assert!(all.iter().all(|i| i.wind_enu_n[1].abs() == 1.0));
        let mean = all.iter().map(|i| i.payload_kg).sum::<f64>() / 400.0;
        assert!((mean - 1.0).abs() < 0.06, "{mean}");
        assert!(all
            .iter()
            .all(|i| i.payload_at_s == 20.0 && i.mass_scale == 1.0));
    }

    #[test]
    fn the_mass_equivalent_counts_payload_mismatch_and_bias() {
        let mut i = inputs(&spec(""), 0);
        (i.payload_kg, i.mass_scale, i.bias_all, i.wind_enu_n) = (1.0, 1.0, 0.0, [0.0; 3]);
        assert!((i.mass_equivalent_kg() - 1.0).abs() < 1e-12);
        i.mass_scale = 1.05;
        assert!((i.mass_equivalent_kg() - 1.4).abs() < 1e-12);
        // -0.1 on every rotor takes 4 x 0.1 x 28 N = 11.2 N of thrust: 1.14 kg.
        (i.mass_scale, i.bias_all) = (1.0, -0.1);
        assert!((i.mass_equivalent_kg() - (1.0 + 11.2 / 9.81)).abs() < 1e-12);
    }

    #[test]
    fn plant_args_carry_the_inputs() {
        let i = inputs(&spec(""), 0);
        let a = i.plant_args().join(" ");
        assert!(a.contains(&format!("--payload-kg {}", i.payload_kg)), "{a}");
        assert!(a.contains("--wind-n "), "{a}");
        assert!(a.contains(&format!("--seed {}", i.noise_seed)), "{a}");
        assert!(!a.contains("--mass-scale"), "{a}");
    }
}
