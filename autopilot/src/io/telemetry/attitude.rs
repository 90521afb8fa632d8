//! ATTITUDE: roll/pitch/yaw of body FRD in NED (ZYX Euler), FRD body rates.

use super::Snapshot;
use mavlink::dialects::common::*;
use quad_model::frames::{zyx_euler_ned_frd, NedFrdState};

/// Stream name.
pub const NAME: &str = "ATTITUDE";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    let n = NedFrdState::from_state(x);
    let e = zyx_euler_ned_frd(&n.q_ned_frd);
    Some(MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: s.time_boot_ms(),
        roll: e[0] as f32,
        pitch: e[1] as f32,
        yaw: e[2] as f32,
        rollspeed: n.rates_frd_rad_s[0] as f32,
        pitchspeed: n.rates_frd_rad_s[1] as f32,
        yawspeed: n.rates_frd_rad_s[2] as f32,
    }))
}
