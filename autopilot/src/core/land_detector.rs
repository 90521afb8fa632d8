//! The land detector: this close to the ground and this slow, for this long.

/// Height above home's ground level below which the vehicle may be on the ground, m.
pub const LAND_ALT_M: f64 = 0.35;
/// Vertical speed below which the vehicle may be on the ground, m/s.
pub const LAND_SPEED_M_S: f64 = 0.25;
/// How long both must hold before the vehicle counts as landed, s.
pub const LAND_TIME_S: f64 = 1.0;

/// Watches height and vertical speed on vehicle time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LandDetector {
    low_since_s: Option<f64>,
}

impl LandDetector {
    /// A new estimate: height `up_m` above the ground, vertical speed `vz_m_s`, at `now_s`.
    pub fn update(&mut self, now_s: f64, up_m: f64, vz_m_s: f64) {
        if up_m < LAND_ALT_M && vz_m_s.abs() < LAND_SPEED_M_S {
            self.low_since_s.get_or_insert(now_s);
        } else {
            self.low_since_s = None;
        }
    }

    /// Low and slow now (not yet for long enough, perhaps).
    pub fn low(&self) -> bool {
        self.low_since_s.is_some()
    }

    /// Low and slow for `LAND_TIME_S`: on the ground.
    pub fn landed(&self, now_s: f64) -> bool {
        self.low_since_s
            .map(|t| now_s - t >= LAND_TIME_S)
            .unwrap_or(false)
    }

    /// Forget (taking off: the time on the ground so far must not count).
    pub fn reset(&mut self) {
        self.low_since_s = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn landed_after_low_and_slow_for_the_time() {
        // (height m, vz m/s, time s, low, landed)
        let rows = [
            (1.0, 0.0, 0.0, false, false),
            (0.2, 0.5, 0.125, false, false),
            (0.2, 0.1, 0.25, true, false),
            (0.1, 0.0, 1.0, true, false),
            (0.1, 0.0, 1.25, true, true),
            (0.5, 0.0, 1.5, false, false),
        ];
        let mut d = LandDetector::default();
        for (up, vz, t, low, landed) in rows {
            d.update(t, up, vz);
            assert_eq!((d.low(), d.landed(t)), (low, landed), "at {t} s");
        }
        d.update(2.0, 0.0, 0.0);
        d.reset();
        assert!(!d.low());
    }
}
