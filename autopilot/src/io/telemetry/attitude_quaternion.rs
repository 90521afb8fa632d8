//! ATTITUDE_QUATERNION: body FRD -> NED, w first. PX4's test harness uses its time_boot_ms as
//! its clock, so it advances with vehicle time.

use super::Snapshot;
use mavlink::dialects::common::*;
use quad_model::frames::NedFrdState;

/// Stream name.
pub const NAME: &str = "ATTITUDE_QUATERNION";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    let n = NedFrdState::from_state(x);
    let q = n.q_ned_frd;
    Some(MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: s.time_boot_ms(),
        q1: q.w as f32,
        q2: q.i as f32,
        q3: q.j as f32,
        q4: q.k as f32,
        rollspeed: n.rates_frd_rad_s[0] as f32,
        pitchspeed: n.rates_frd_rad_s[1] as f32,
        yawspeed: n.rates_frd_rad_s[2] as f32,
        repr_offset_q: [0.0; 4],
    }))
}
