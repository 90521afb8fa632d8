//! EXTENDED_SYS_STATE: landed state 1..4 (never "undefined": MAVSDK would keep a stale in_air).

use super::Snapshot;
use crate::core::commander::LandedState;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "EXTENDED_SYS_STATE";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    Some(MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: match s.landed {
            LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
            LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
        },
    }))
}
