//! MISSION_CURRENT with the real mission_state (2 not started, 3 active, 5 complete), so MAVSDK's
//! `is_mission_finished` works whatever the last item is.

use super::Snapshot;
use crate::core::vehicle::MissionState as Ms;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "MISSION_CURRENT";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let (state, mode) = match s.mission_state {
        Ms::NoMission => (MissionState::MISSION_STATE_NO_MISSION, 0),
        Ms::NotStarted => (MissionState::MISSION_STATE_NOT_STARTED, 0),
        Ms::Active => (MissionState::MISSION_STATE_ACTIVE, 1),
        Ms::Paused => (MissionState::MISSION_STATE_PAUSED, 2),
        Ms::Complete => (MissionState::MISSION_STATE_COMPLETE, 0),
    };
    Some(MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: s.mission_seq,
        total: if s.mission_total == 0 {
            u16::MAX
        } else {
            s.mission_total
        },
        mission_state: state,
        mission_mode: mode,
        mission_id: s.mission_id,
        fence_id: 0,
        rally_points_id: 0,
    }))
}
