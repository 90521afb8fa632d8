//! ALTITUDE: the estimate's height in every reference MAVSDK's `telemetry.altitude()` reports.
//! The world is flat at the local origin, so above terrain and bottom clearance are the local
//! height too.

use super::Snapshot;
use mavlink::dialects::common::*;
use quad_model::ix;

/// Stream name.
pub const NAME: &str = "ALTITUDE";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    let up_m = x[ix::Z];
    let home_up_m = s.home.map(|h| h.enu_m[2]).unwrap_or(0.0);
    Some(MavMessage::ALTITUDE(ALTITUDE_DATA {
        time_usec: s.time_usec,
        altitude_monotonic: up_m as f32,
        // Silent until the plant's position anchored the frame (the first state, in practice).
        altitude_amsl: (s.origin?.0.alt_amsl_m + up_m) as f32,
        altitude_local: up_m as f32,
        altitude_relative: (up_m - home_up_m) as f32,
        altitude_terrain: up_m as f32,
        bottom_clearance: up_m as f32,
    }))
}
