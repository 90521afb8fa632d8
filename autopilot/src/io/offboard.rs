//! The offboard microservice: SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT
//! in, read by [`offboard_parse`] into core setpoints (unit conversions here only: 1e-7 deg
//! integers); SET_ATTITUDE_TARGET refused. Refusals go out as STATUSTEXT at
//! most once per [`TEXT_INTERVAL_S`] per kind of refusal (clients stream at 20 Hz), and a refused
//! message never refreshes the stream. Messages for another system never reach this file (the
//! shell drops them, as PX4 does).

use crate::core::notice::{Notice, Severity};
use crate::core::time::WallTime;
use crate::core::vehicle::Vehicle;
use crate::io::offboard_parse::{self, GlobalFields, LocalFields, Refusal};
use mavlink::dialects::common::*;

/// Minimum wall time between two STATUSTEXTs about the same kind of refusal, s.
pub const TEXT_INTERVAL_S: f64 = 5.0;

/// Rate limit for refusal texts, keyed by the refusal's kind.
#[derive(Debug, Default)]
pub struct Offboard {
    last_text: Vec<(std::mem::Discriminant<Refusal>, WallTime)>,
    /// Refused messages so far (for logs and tests).
    pub refused: u64,
}

impl Offboard {
    /// Handle a setpoint message at wall time `now`. Returns a STATUSTEXT when one is due;
    /// None for messages that are not ours.
    pub fn on_message(
        &mut self,
        v: &mut Vehicle,
        msg: &MavMessage,
        now: WallTime,
    ) -> Option<Notice> {
        let r = match msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => {
                offboard_parse::parse_local(&local_fields(m))
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => {
                let home = v.home().map(|h| h.geo.alt_amsl_m);
                offboard_parse::parse_global(&global_fields(m), v.origin(), home)
            }
            MavMessage::SET_ATTITUDE_TARGET(_) => Err(Refusal::Attitude),
            _ => return None,
        };
        match r {
            Ok(c) => {
                v.offboard_setpoint(&c);
                None
            }
            Err(e) => {
                self.refused += 1;
                self.text_due(&e, now)
                    .then(|| Notice::new(Severity::Warning, e.to_string()))
            }
        }
    }

    fn text_due(&mut self, e: &Refusal, now: WallTime) -> bool {
        let kind = std::mem::discriminant(e);
        match self.last_text.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, t)) if now.since(*t) < TEXT_INTERVAL_S => false,
            Some((_, t)) => {
                *t = now;
                true
            }
            None => {
                self.last_text.push((kind, now));
                true
            }
        }
    }
}

/// Whether a message is one of the setpoint messages this file handles.
pub fn is_setpoint(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(_)
            | MavMessage::SET_POSITION_TARGET_GLOBAL_INT(_)
            | MavMessage::SET_ATTITUDE_TARGET(_)
    )
}

fn local_fields(m: &SET_POSITION_TARGET_LOCAL_NED_DATA) -> LocalFields {
    LocalFields {
        frame: m.coordinate_frame as u8,
        type_mask: m.type_mask.bits(),
        pos: [m.x as f64, m.y as f64, m.z as f64],
        vel: [m.vx as f64, m.vy as f64, m.vz as f64],
        acc: [m.afx as f64, m.afy as f64, m.afz as f64],
        yaw: m.yaw as f64,
        yaw_rate: m.yaw_rate as f64,
    }
}

fn global_fields(m: &SET_POSITION_TARGET_GLOBAL_INT_DATA) -> GlobalFields {
    GlobalFields {
        frame: m.coordinate_frame as u8,
        type_mask: m.type_mask.bits(),
        lat_deg: m.lat_int as f64 * 1e-7,
        lon_deg: m.lon_int as f64 * 1e-7,
        alt_m: m.alt as f64,
        vel: [m.vx as f64, m.vy as f64, m.vz as f64],
        acc: [m.afx as f64, m.afy as f64, m.afz as f64],
        yaw: m.yaw as f64,
        yaw_rate: m.yaw_rate as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::testing::vehicle;

    fn local(frame: MavFrame, mask: u16) -> MavMessage {
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms: 0,
            target_system: 1,
            target_component: 1,
            coordinate_frame: frame,
            type_mask: PositionTargetTypemask::from_bits_truncate(mask),
            x: 1.0,
            y: 2.0,
            z: -3.0,
            vx: 0.0,
            vy: 0.0,
            vz: 0.0,
            afx: 0.0,
            afy: 0.0,
            afz: 0.0,
            yaw: 0.0,
            yaw_rate: 0.0,
        })
    }

    #[test]
    fn valid_setpoints_feed_the_stream_and_refusals_do_not() {
        let mut v = vehicle();
        let mut o = Offboard::default();
        // Refused kinds: none makes the stream fresh, texts are rate limited.
        let bad = [
            local(MavFrame::MAV_FRAME_LOCAL_OFFSET_NED, 0x0df8),
            local(MavFrame::MAV_FRAME_LOCAL_NED, 0x0fff & !0x200),
            MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA::default()),
        ];
        let mut texts = 0;
        for t in 0..40 {
            for m in &bad {
                if o.on_message(&mut v, m, WallTime::from_s(t as f64 * 0.05))
                    .is_some()
                {
                    texts += 1;
                }
            }
        }
        assert_eq!(o.refused, 120);
        assert_eq!(
            texts, 3,
            "one STATUSTEXT per kind within {TEXT_INTERVAL_S} s"
        );
        assert!(!v.offboard_signal(), "refused setpoints are not a stream");
        // Later, the same refusal is reported again.
        assert!(o
            .on_message(&mut v, &bad[0], WallTime::from_s(10.0))
            .is_some());
        // A MAVSDK position setpoint is.
        assert!(o
            .on_message(
                &mut v,
                &local(MavFrame::MAV_FRAME_LOCAL_NED, 0x0df8),
                WallTime::from_s(10.0)
            )
            .is_none());
        assert!(v.offboard_signal());
        let sp = v.offboard_latest().unwrap();
        assert_eq!(sp.pos_enu_m, [Some(2.0), Some(1.0), Some(3.0)]);
        assert!(o
            .on_message(
                &mut v,
                &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
                WallTime::ZERO
            )
            .is_none());
    }

    #[test]
    fn global_setpoints_convert_1e7_degrees() {
        let mut v = vehicle();
        let mut o = Offboard::default();
        let here = v.origin().unwrap().0;
        let m = MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::from_bits_truncate(0x0df8),
            lat_int: ((here.lat_deg + 1e-4) * 1e7).round() as i32,
            lon_int: (here.lon_deg * 1e7).round() as i32,
            alt: 4.0,
            ..Default::default()
        });
        assert!(o.on_message(&mut v, &m, WallTime::ZERO).is_none());
        let p = v.offboard_latest().unwrap().full_position().unwrap();
        assert!(
            (p.y - 11.13).abs() < 0.05 && p.x.abs() < 0.05 && (p.z - 4.0).abs() < 1e-3,
            "{p}"
        );
    }
}
