//! HEARTBEAT: a PX4-style quadrotor with PX4 custom modes (sent at 1 Hz wall clock, always).

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "HEARTBEAT";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if s.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    let status = if s.critical {
        MavState::MAV_STATE_CRITICAL
    } else if s.armed {
        MavState::MAV_STATE_ACTIVE
    } else {
        MavState::MAV_STATE_STANDBY
    };
    Some(MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: s.mode.custom_mode(),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: status,
        mavlink_version: 3,
    }))
}
