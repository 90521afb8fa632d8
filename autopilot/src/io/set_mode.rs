//! SET_MODE (the legacy mode message QGC, MAVProxy and pymavlink still send): PX4 custom modes
//! only, answered with a COMMAND_ACK whose command is SET_MODE's message id (as MAVSDK's
//! ActionServer does: no MAV_CMD exists for it). Pure: message in, reply out.

use crate::core::notice::{Notice, Severity};
use crate::core::vehicle::Vehicle;
use crate::io::command::{self, Reply};
use mavlink::dialects::common::*;
use mavlink::MessageData;

/// The "command" of the COMMAND_ACK that answers SET_MODE: its message id.
pub const ACK_COMMAND: u16 = SET_MODE_DATA::ID as u16;

/// Handle SET_MODE: the COMMAND_ACK result and the refusal text, if any.
pub fn handle(v: &mut Vehicle, m: &SET_MODE_DATA) -> Reply {
    if !m
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
    {
        return Reply {
            result: MavResult::MAV_RESULT_DENIED,
            follow: vec![],
            text: Some(Notice::new(
                Severity::Warning,
                "SET_MODE: only PX4 custom modes",
            )),
        };
    }
    // PX4's custom_mode: main mode in bits 16..24, sub mode in bits 24..32.
    let main = ((m.custom_mode >> 16) & 0xff) as u8;
    let sub = (m.custom_mode >> 24) as u8;
    command::set_px4_mode(v, main, sub)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::NavMode;
    use crate::io::testing::vehicle;

    fn set_mode(base: u8, main: u32, sub: u32) -> SET_MODE_DATA {
        SET_MODE_DATA {
            custom_mode: (sub << 24) | (main << 16),
            target_system: 1,
            base_mode: MavModeFlag::from_bits_truncate(base),
        }
    }

    #[test]
    fn px4_custom_modes_and_refusals() {
        // (base mode, main, sub) -> result, mode afterwards.
        let cases = [
            (1, 4, 3, MavResult::MAV_RESULT_ACCEPTED, NavMode::Hold), // AUTO.LOITER
            (0, 4, 3, MavResult::MAV_RESULT_DENIED, NavMode::Hold),   // no custom mode
            (1, 42, 0, MavResult::MAV_RESULT_DENIED, NavMode::Hold),  // unknown main mode
        ];
        for (base, main, sub, want, mode) in cases {
            let mut v = vehicle();
            let r = handle(&mut v, &set_mode(base, main, sub));
            assert_eq!(r.result, want, "{base} {main}/{sub}: {:?}", r.text);
            assert_eq!(r.text.is_some(), want != MavResult::MAV_RESULT_ACCEPTED);
            assert_eq!(v.mode(), mode);
        }
        assert_eq!(ACK_COMMAND, 11);
    }
}
