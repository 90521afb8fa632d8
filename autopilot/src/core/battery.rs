//! A simple simulated battery (4S LiPo, current from the rotor commands), integrated over the
//! plant's time stamps: pure, time passed in, so a lockstep flight drains it the same on every
//! machine. The shell calls [`Battery::on_state`] once per new plant state; telemetry reads it.

/// The battery's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    /// Capacity, mAh.
    pub capacity_mah: f64,
    /// Consumed, mAh.
    pub consumed_mah: f64,
    /// Current, A.
    pub current_a: f64,
    /// The plant time stamp of the last state integrated, µs.
    last_usec: Option<u64>,
}

impl Battery {
    /// Full battery.
    pub fn new(capacity_mah: f64) -> Self {
        Self {
            capacity_mah,
            consumed_mah: 0.0,
            current_a: 0.0,
            last_usec: None,
        }
    }

    /// A new plant state stamped `time_usec` (vehicle time, µs): integrate since the previous
    /// one with the rotor command sum (0..6) applied between them. The first state only starts
    /// the clock; a stamp older than the previous one (a plant restart) integrates nothing.
    pub fn on_state(&mut self, time_usec: u64, armed: bool, rotor_sum: f64) {
        if let Some(prev) = self.last_usec {
            let dt_s = time_usec.saturating_sub(prev) as f64 * 1e-6;
            self.step(dt_s, armed, rotor_sum);
        }
        self.last_usec = Some(time_usec);
    }

    /// Integrate over `dt_s` with the rotor command sum (0..6).
    pub fn step(&mut self, dt_s: f64, armed: bool, rotor_sum: f64) {
        self.current_a = if armed { 1.0 + 12.0 * rotor_sum } else { 0.3 };
        self.consumed_mah += self.current_a * dt_s.max(0.0) / 3.6;
    }

    /// Remaining, 0..=1.
    pub fn remaining(&self) -> f64 {
        (1.0 - self.consumed_mah / self.capacity_mah).clamp(0.0, 1.0)
    }

    /// Pack voltage, V (16.8 full to 13.2 empty, minus sag).
    pub fn voltage_v(&self) -> f64 {
        13.2 + 3.6 * self.remaining() - 0.01 * self.current_a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drains_with_vehicle_time_and_rotor_commands() {
        let mut b = Battery::new(1000.0);
        // The first state starts the clock.
        b.on_state(5_000_000, true, 2.0);
        assert_eq!((b.consumed_mah, b.current_a), (0.0, 0.0));
        // 1 h at 25 A (1 + 12 x 2) in 0.01 s steps: 25 Ah, beyond the capacity.
        let mut t = 5_000_000;
        for _ in 0..360_000 {
            t += 10_000;
            b.on_state(t, true, 2.0);
        }
        assert_eq!(b.current_a, 25.0);
        assert!(
            (b.consumed_mah - 25_000.0).abs() < 1e-6,
            "{}",
            b.consumed_mah
        );
        assert_eq!(b.remaining(), 0.0);
        assert!((b.voltage_v() - (13.2 - 0.25)).abs() < 1e-12);
        // Disarmed: 0.3 A; an older stamp (plant restart) integrates nothing.
        let mut b = Battery::new(1000.0);
        b.on_state(0, false, 0.0);
        b.on_state(3_600_000_000, false, 0.0);
        assert!((b.consumed_mah - 300.0).abs() < 1e-9);
        b.on_state(1_000, false, 0.0);
        assert!((b.consumed_mah - 300.0).abs() < 1e-9);
        assert!((b.remaining() - 0.7).abs() < 1e-12);
        assert!((b.voltage_v() - (13.2 + 3.6 * 0.7 - 0.003)).abs() < 1e-12);
    }
}
