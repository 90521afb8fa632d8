//! MANUAL_CONTROL (a joystick, QGC's virtual sticks, MAVSDK's manual_control plugin): the four
//! axes normalised as PX4's mavlink receiver does (x pitch, y roll, r yaw in -1000..1000, z
//! throttle 0..1000 with 500 centred) and handed to the vehicle, which flies them in POSCTL /
//! ALTCTL. `COM_RC_IN_MODE` 0 (RC only) and 4 (sticks disabled) ignore them, with a
//! STATUSTEXT at most every [`TEXT_INTERVAL_S`] (clients send at 10-50 Hz). Messages for
//! another system are dropped.

use crate::core::notice::{Notice, Severity};
use crate::core::sticks::Sticks;
use crate::core::time::WallTime;
use crate::core::vehicle::Vehicle;
use mavlink::dialects::common::MANUAL_CONTROL_DATA;

/// Minimum wall time between two "ignored" texts, s.
pub const TEXT_INTERVAL_S: f64 = 5.0;

/// The refusal-text rate limit.
#[derive(Debug, Default)]
pub struct ManualControl {
    last_text: Option<WallTime>,
}

impl ManualControl {
    /// Handle one MANUAL_CONTROL for vehicle `sysid` at wall time `now`; a STATUSTEXT when one
    /// is due.
    pub fn on_message(
        &mut self,
        v: &mut Vehicle,
        m: &MANUAL_CONTROL_DATA,
        sysid: u8,
        now: WallTime,
    ) -> Option<Notice> {
        if m.target != 0 && m.target != sysid {
            return None;
        }
        if v.manual_control(Sticks::from_mavlink(m.x, m.y, m.z, m.r)) {
            return None;
        }
        if self
            .last_text
            .is_some_and(|t| now.since(t) < TEXT_INTERVAL_S)
        {
            return None;
        }
        self.last_text = Some(now);
        Some(Notice::new(
            Severity::Warning,
            "MANUAL_CONTROL ignored: COM_RC_IN_MODE takes no joystick input (set 1, 2 or 3)",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::NavMode;
    use crate::core::vehicle::Request;
    use crate::io::testing::vehicle;

    fn msg(target: u8) -> MANUAL_CONTROL_DATA {
        MANUAL_CONTROL_DATA {
            target,
            x: 0,
            y: 0,
            z: 500,
            r: 0,
            ..Default::default()
        }
    }

    /// Sticks for us make POSCTL selectable; another system's do not; COM_RC_IN_MODE 4 ignores
    /// them with one text per interval.
    #[test]
    fn sticks_reach_the_vehicle_unless_ignored() {
        let mut v = vehicle();
        let mut mc = ManualControl::default();
        let t = WallTime::from_s(1.0);
        assert!(mc.on_message(&mut v, &msg(7), 1, t).is_none());
        v.request(Request::Arm).unwrap();
        assert!(v.request(Request::SetMode(NavMode::Posctl)).is_err());
        assert!(mc.on_message(&mut v, &msg(1), 1, t).is_none());
        v.request(Request::SetMode(NavMode::Posctl)).unwrap();
        let mut v = vehicle();
        v.params.set("COM_RC_IN_MODE", 4.0, false).unwrap();
        assert!(mc.on_message(&mut v, &msg(0), 1, t).is_some());
        assert!(mc
            .on_message(&mut v, &msg(0), 1, WallTime::from_s(2.0))
            .is_none());
        assert!(mc
            .on_message(&mut v, &msg(0), 1, WallTime::from_s(7.0))
            .is_some());
    }
}
