//! The clock heartbeats and stream rates run on: it advances by the larger of the wall-clock and
//! the vehicle-time steps. In real time both agree; in a lockstep run faster than real time the
//! streams keep their rates in vehicle time (as PX4 in lockstep does), so a recorder sees every
//! second of the flight; while the vehicle is paused, heartbeats still go out on the wall clock,
//! which is what keeps MAVSDK's 3 s link timeout happy. Pure: both times are passed in.

use crate::core::time::{VehicleTime, WallTime};

/// The telemetry clock's state.
#[derive(Clone, Copy, Debug, Default)]
pub struct TelemetryClock {
    now_s: f64,
    last_wall: WallTime,
    last_vehicle: Option<VehicleTime>,
}

impl TelemetryClock {
    /// Advance to wall time `wall` and, when a plant state came, vehicle time `vehicle`; the
    /// telemetry time, s (its own clock: the sum of the larger steps).
    pub fn advance(&mut self, wall: WallTime, vehicle: Option<VehicleTime>) -> f64 {
        let dw = wall.since(self.last_wall).max(0.0);
        let dv = match (vehicle, self.last_vehicle) {
            (Some(v), Some(last)) => v.since(last).max(0.0),
            _ => 0.0,
        };
        self.last_wall = wall;
        if vehicle.is_some() {
            self.last_vehicle = vehicle;
        }
        self.now_s += dw.max(dv);
        self.now_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_faster_clock_drives_it() {
        let mut c = TelemetryClock::default();
        let (w, v) = (WallTime::from_s, VehicleTime::from_s);
        // (wall, vehicle) -> telemetry time.
        let steps = [
            (1.0, Some(0.0), 1.0),  // first vehicle time: only the wall step counts
            (1.1, Some(1.0), 2.0),  // lockstep 10x: vehicle time leads
            (2.1, None, 3.0),       // paused: the wall clock goes on
            (2.2, Some(1.01), 3.1), // slower than real time: wall time leads
            (2.0, Some(0.5), 3.1),  // neither goes back
        ];
        for (wall, vehicle, want) in steps {
            let t = c.advance(w(wall), vehicle.map(v));
            assert!((t - want).abs() < 1e-9, "{wall} {vehicle:?}: {t}");
        }
    }
}
