//! MAV_CMD_PREFLIGHT_CALIBRATION (241) as PX4's commander answers it (`Commander.cpp`):
//! TEMPORARILY_REJECTED while armed or while a calibration runs, ACCEPTED at once for gyro
//! (p1 = 1), magnetometer (p2 = 1), accelerometer (p5 = 1) and level horizon (p5 = 2), whose
//! `[cal]` texts then follow in vehicle time (`core/calibration.rs`); all parameters 0 cancels
//! a running calibration. The sensors this vehicle does not have (baro p3, RC p4, airspeed p6,
//! ESC p7, temperature) are UNSUPPORTED.

use super::command::{Cmd, Reply};
use crate::core::calibration::Sensor;
use crate::core::notice::{Notice, Severity};
use crate::core::vehicle::Vehicle;
use mavlink::dialects::common::MavResult;

/// Handle one PREFLIGHT_CALIBRATION.
pub fn handle(v: &mut Vehicle, c: &Cmd) -> Reply {
    let answer = |result, text: Option<Notice>| Reply {
        result,
        follow: vec![],
        text,
    };
    let [p1, p2, p3, p4] = c.p.map(|p| if p.is_finite() { p as i32 } else { 0 });
    let [p5, p6, p7] = match c.pos {
        super::command::Pos::Long(p) => p.map(|p| if p.is_finite() { p as i32 } else { 0 }),
        super::command::Pos::Int(_, x, y, z) => [x, y, if z.is_finite() { z as i32 } else { 0 }],
    };
    if [p1, p2, p3, p4, p5, p6, p7].iter().all(|&p| p == 0) {
        // Cancel (PX4 answers the all-zero command ACCEPTED whether or not one was running).
        v.cancel_calibration();
        return answer(MavResult::MAV_RESULT_ACCEPTED, None);
    }
    let sensor = match (p1, p2, p5) {
        (1, _, _) => Sensor::Gyro,
        (_, 1, _) => Sensor::Mag,
        (_, _, 1) => Sensor::Accel,
        (_, _, 2) => Sensor::Level,
        _ => {
            return answer(
                MavResult::MAV_RESULT_UNSUPPORTED,
                Some(Notice::new(
                    Severity::Warning,
                    "calibration: only gyro, accel, mag and level exist in SITL",
                )),
            )
        }
    };
    match v.calibrate(sensor) {
        Ok(()) => answer(MavResult::MAV_RESULT_ACCEPTED, None),
        Err(e) => answer(
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            Some(Notice::new(Severity::Warning, e.to_string())),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::vehicle::{Note, Request};
    use crate::io::command::Pos;
    use crate::io::testing::vehicle;
    use mavlink::dialects::common::MavCmd;

    fn cmd(p: [f32; 7]) -> Cmd {
        Cmd {
            command: MavCmd::MAV_CMD_PREFLIGHT_CALIBRATION,
            p: [p[0], p[1], p[2], p[3]],
            pos: Pos::Long([p[4], p[5], p[6]]),
        }
    }

    fn cal_texts(v: &mut Vehicle) -> Vec<String> {
        v.take_notes()
            .into_iter()
            .filter_map(|n| match n {
                Note::Text(t) if t.text.starts_with("[cal]") => Some(t.text),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn px4s_answers_and_the_started_text_at_once() {
        use MavResult::*;
        let mut v = vehicle();
        let gyro = cmd([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(handle(&mut v, &gyro).result, MAV_RESULT_ACCEPTED);
        assert_eq!(
            cal_texts(&mut v).first().map(String::as_str),
            Some("[cal] calibration started: 2 gyro")
        );
        // Busy, and arming is refused while it runs.
        let accel = cmd([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(
            handle(&mut v, &accel).result,
            MAV_RESULT_TEMPORARILY_REJECTED
        );
        assert!(v.request(Request::Arm).is_err());
        // Cancel, then the sensors SITL lacks.
        let zero = cmd([0.0; 7]);
        assert_eq!(handle(&mut v, &zero).result, MAV_RESULT_ACCEPTED);
        assert_eq!(cal_texts(&mut v), ["[cal] calibration cancelled"]);
        let baro = cmd([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(handle(&mut v, &baro).result, MAV_RESULT_UNSUPPORTED);
        // Armed: TEMPORARILY_REJECTED, as PX4.
        v.request(Request::Arm).unwrap();
        let level = cmd([0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
        let r = handle(&mut v, &level);
        assert_eq!(r.result, MAV_RESULT_TEMPORARILY_REJECTED);
        assert!(r.text.unwrap().text.contains("armed"));
    }
}
