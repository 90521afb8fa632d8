//! HOME_POSITION: where we armed (or the first estimate before that).

use super::Snapshot;
use crate::core::geo::heading_from_yaw_enu;
use mavlink::dialects::common::*;
use nalgebra::{UnitQuaternion, Vector3};

/// Stream name.
pub const NAME: &str = "HOME_POSITION";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let h = s.home?;
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), heading_from_yaw_enu(h.yaw_rad));
    Some(MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: (h.geo.lat_deg * 1e7).round() as i32,
        longitude: (h.geo.lon_deg * 1e7).round() as i32,
        altitude: (h.geo.alt_amsl_m * 1000.0).round() as i32,
        // ENU -> NED
        x: h.enu_m.y as f32,
        y: h.enu_m.x as f32,
        z: -h.enu_m.z as f32,
        q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        time_usec: s.time_usec,
    }))
}
