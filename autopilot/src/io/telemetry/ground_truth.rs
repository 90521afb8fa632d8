//! HIL_STATE_QUATERNION forwarded from the plant (MAVSDK `ground_truth()`; off until requested).

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "HIL_STATE_QUATERNION";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    s.ground_truth.clone().map(MavMessage::HIL_STATE_QUATERNION)
}
