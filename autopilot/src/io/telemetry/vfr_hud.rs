//! VFR_HUD: ground speed, altitude, climb rate, heading, throttle.

use super::Snapshot;
use crate::core::geo::heading_from_yaw_enu;
use mavlink::dialects::common::*;
use quad_model::ix;

/// Stream name.
pub const NAME: &str = "VFR_HUD";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    let gs = (x[ix::VX].powi(2) + x[ix::VY].powi(2)).sqrt();
    Some(MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: gs as f32,
        groundspeed: gs as f32,
        // Silent until the plant's position anchored the frame (the first state, in practice).
        alt: (s.origin?.0.alt_amsl_m + x[ix::Z]) as f32,
        climb: x[ix::VZ] as f32,
        heading: heading_from_yaw_enu(x[ix::YAW]).to_degrees().round() as i16 % 360,
        throttle: (s.rotor_sum / 6.0 * 100.0).round().clamp(0.0, 100.0) as u16, // of 4 x 1.5
    }))
}
