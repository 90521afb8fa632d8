//! The two clocks, as two types that do not mix.
//!
//! - [`VehicleTime`]: the plant's simulated time (ODOMETRY's `time_usec`), s. Everything the
//!   vehicle does (control steps, mission timers, landing detection, offboard setpoint age)
//!   runs on it, so a lockstep flight is the same on every machine and every run.
//! - [`WallTime`]: the autopilot process's monotonic clock, s since it started. Only the shell in
//!   `io/` reads it (link-loss and protocol timeouts, rate limits, HEARTBEAT pacing), and it
//!   never reaches the control core.
//!
//! Both are seconds as `f64` inside; a difference of two times of one clock is a duration in
//! seconds (`f64`); adding a time of one clock to a time of the other does not compile.

macro_rules! clock {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
        pub struct $name(f64);

        impl $name {
            /// The clock's zero.
            pub const ZERO: $name = $name(0.0);

            /// The time `s` seconds after the clock's zero.
            pub const fn from_s(s: f64) -> Self {
                $name(s)
            }

            /// Seconds since the clock's zero.
            pub const fn as_s(self) -> f64 {
                self.0
            }

            /// Seconds from `earlier` to `self` (negative if `earlier` is later).
            pub fn since(self, earlier: $name) -> f64 {
                self.0 - earlier.0
            }

            /// The time `dt_s` seconds later.
            pub fn plus_s(self, dt_s: f64) -> Self {
                $name(self.0 + dt_s)
            }
        }
    };
}

clock!(
    /// Simulated (plant) time, s: the clock of the vehicle and its controller.
    VehicleTime
);
clock!(
    /// The autopilot process's monotonic wall clock, s since start: the shell's clock only.
    WallTime
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_are_seconds_of_one_clock() {
        let t0 = VehicleTime::from_s(1.5);
        let t1 = t0.plus_s(0.25);
        assert_eq!(t1.since(t0), 0.25);
        assert_eq!(t1.as_s(), 1.75);
        assert!(t1 > t0);
        assert_eq!(WallTime::ZERO.plus_s(2.0).since(WallTime::from_s(0.5)), 1.5);
    }
}
