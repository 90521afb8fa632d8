//! LOCAL_POSITION_NED: the estimate in the local NED frame (origin = plant origin).

use super::Snapshot;
use mavlink::dialects::common::*;
use quad_model::ix;

/// Stream name.
pub const NAME: &str = "LOCAL_POSITION_NED";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    // ENU -> NED: (north, east, down).
    Some(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: s.time_boot_ms(),
        x: x[ix::Y] as f32,
        y: x[ix::X] as f32,
        z: -x[ix::Z] as f32,
        vx: x[ix::VY] as f32,
        vy: x[ix::VX] as f32,
        vz: -x[ix::VZ] as f32,
    }))
}
