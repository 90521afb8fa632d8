//! MAV_CMD_INJECT_FAILURE (420): p1 failure unit, p2 failure type, p3 instance. PX4's MAVLink
//! receiver answers DENIED while `SYS_FAILURE_EN` is 0 (`mavlink_receiver.cpp`); otherwise the
//! injector answers ACCEPTED for what it implements and UNSUPPORTED for the rest
//! (`core/failure.rs` has the table).

use super::command::{Cmd, Reply};
use crate::core::notice::{Notice, Severity};
use crate::core::vehicle::Vehicle;
use mavlink::dialects::common::MavResult;

/// A parameter as PX4 reads it: rounded to the nearest whole number (`param + 0.5f`).
fn whole(v: f32) -> Option<u32> {
    (v > -0.5 && v < 65535.5).then_some((v + 0.5) as u32)
}

/// Handle one INJECT_FAILURE.
pub fn handle(v: &mut Vehicle, c: &Cmd) -> Reply {
    let answer = |result, text: Option<Notice>| Reply {
        result,
        follow: vec![],
        text,
    };
    if !v.params.config().failures.injection_enabled {
        return answer(
            MavResult::MAV_RESULT_DENIED,
            Some(Notice::new(
                Severity::Warning,
                "failure injection disabled (set SYS_FAILURE_EN to 1)",
            )),
        );
    }
    let (Some(unit), Some(kind), Some(instance)) = (whole(c.p[0]), whole(c.p[1]), whole(c.p[2]))
    else {
        return answer(
            MavResult::MAV_RESULT_DENIED,
            Some(Notice::new(
                Severity::Warning,
                "INJECT_FAILURE: unit, type and instance must be whole numbers",
            )),
        );
    };
    match v.inject_failure(unit, kind, instance) {
        Ok(()) => answer(MavResult::MAV_RESULT_ACCEPTED, None),
        Err(n) => answer(MavResult::MAV_RESULT_UNSUPPORTED, Some(n)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::command::Pos;
    use crate::io::testing::vehicle;
    use mavlink::dialects::common::MavCmd;

    fn cmd(p: [f32; 3]) -> Cmd {
        Cmd {
            command: MavCmd::MAV_CMD_INJECT_FAILURE,
            p: [p[0], p[1], p[2], 0.0],
            pos: Pos::Long([0.0; 3]),
        }
    }

    #[test]
    fn denied_until_enabled_then_px4s_answers() {
        use MavResult::*;
        let mut v = vehicle();
        let motor_off = cmd([101.0, 1.0, 1.0]);
        let r = handle(&mut v, &motor_off);
        assert_eq!(r.result, MAV_RESULT_DENIED);
        assert!(r.text.unwrap().text.contains("SYS_FAILURE_EN"));
        assert_eq!(v.failures.motors_off(), 0);
        v.params.set("SYS_FAILURE_EN", 1.0, false).unwrap();
        let rows = [
            ([101.0, 1.0, 1.0], MAV_RESULT_ACCEPTED),
            ([101.0, 2.0, 1.0], MAV_RESULT_UNSUPPORTED), // stuck
            ([4.0, 1.0, 0.0], MAV_RESULT_ACCEPTED),
            ([100.0, 1.0, 0.0], MAV_RESULT_ACCEPTED),
            ([7.0, 1.0, 0.0], MAV_RESULT_UNSUPPORTED), // distance sensor
            ([f32::NAN, 1.0, 0.0], MAV_RESULT_DENIED),
        ];
        for (p, want) in rows {
            assert_eq!(handle(&mut v, &cmd(p)).result, want, "{p:?}");
        }
        assert_eq!(v.failures.motors_off(), 0b0001);
        assert!(!v.failures.position_valid());
    }
}
