//! A campaign input's distribution, as written in the campaign file, and its draws.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// A random (or fixed) value: `{ fixed = 1.0 }`, `{ uniform = [lo, hi] }`,
/// `{ normal = { mean = 0, std = 1, min = -2, max = 2 } }` (clipped to [min, max]),
/// `{ choice = [a, b, c] }` (equally likely).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Dist {
    /// Always this value.
    Fixed(f64),
    /// Uniform on [lo, hi].
    Uniform([f64; 2]),
    /// Normal, then clipped to [min, max].
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (>= 0).
        std: f64,
        /// Lower clip.
        min: f64,
        /// Upper clip.
        max: f64,
    },
    /// One of the values, equally likely.
    Choice(Vec<f64>),
}

impl Dist {
    /// Always `v`.
    pub const fn fixed(v: f64) -> Self {
        Dist::Fixed(v)
    }

    /// The smallest and largest value it can give, or why it is malformed.
    pub fn support(&self) -> Result<(f64, f64), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let (lo, hi) = match self {
            Dist::Fixed(v) => (*v, *v),
            Dist::Uniform([lo, hi]) => {
                if lo > hi {
                    return Err(format!("uniform [{lo}, {hi}]: low > high"));
                }
                (*lo, *hi)
            }
            Dist::Normal {
                mean,
                std,
                min,
                max,
            } => {
                if !finite(&[*mean, *std]) || *std < 0.0 {
                    return Err(format!("normal: std must be finite and >= 0, got {std}"));
                }
                if min > max {
                    return Err(format!("normal: min {min} > max {max}"));
                }
                (*min, *max)
            }
            Dist::Choice(v) => {
                if v.is_empty() {
                    return Err("choice: needs at least one value".into());
                }
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (lo, hi)
            }
        };
        if !finite(&[lo, hi]) {
            return Err("values must be finite".into());
        }
        Ok((lo, hi))
    }

    /// One value, drawn from `r`.
    pub fn draw(&self, r: &mut ChaCha8Rng) -> f64 {
        match self {
            Dist::Fixed(v) => *v,
            Dist::Uniform([lo, hi]) => lo + (hi - lo) * r.gen::<f64>(),
            Dist::Normal {
                mean,
                std,
                min,
                max,
            } => {
                let z: f64 = StandardNormal.sample(r);
                (mean + std * z).clamp(*min, *max)
            }
            Dist::Choice(v) => v[r.gen_range(0..v.len())],
        }
    }
}
