//! GLOBAL_POSITION_INT: the estimate in WGS-84 integer units.

use super::Snapshot;
use crate::core::geo::heading_from_yaw_enu;
use mavlink::dialects::common::*;
use nalgebra::Vector3;
use quad_model::ix;

/// Stream name.
pub const NAME: &str = "GLOBAL_POSITION_INT";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    // No global position before the plant's anchored the frame.
    let origin = s.origin.as_ref()?;
    let pos = Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]);
    let g = origin.to_geo(&pos);
    let home_alt = s
        .home
        .map(|h| h.geo.alt_amsl_m)
        .unwrap_or(origin.0.alt_amsl_m);
    Some(MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: s.time_boot_ms(),
        lat: (g.lat_deg * 1e7).round() as i32, // deg -> 1e-7 deg
        lon: (g.lon_deg * 1e7).round() as i32,
        alt: (g.alt_amsl_m * 1000.0).round() as i32, // m -> mm
        relative_alt: ((g.alt_amsl_m - home_alt) * 1000.0).round() as i32,
        // ENU -> NED, m/s -> cm/s
        vx: (x[ix::VY] * 100.0).round() as i16,
        vy: (x[ix::VX] * 100.0).round() as i16,
        vz: (-x[ix::VZ] * 100.0).round() as i16,
        hdg: (heading_from_yaw_enu(x[ix::YAW]).to_degrees() * 100.0).round() as u16 % 36000, // rad -> cdeg
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::State12;

    /// No global position before the plant's position anchored the frame (issue 12: a default
    /// origin gave a position 180 km away at -88 m).
    #[test]
    fn silent_until_the_frame_is_anchored() {
        let mut s = Snapshot::example(Some(State12::zeros()));
        assert!(encode(&s).is_some());
        s.origin = None;
        assert!(encode(&s).is_none());
        assert!(super::super::gps_raw_int::encode(&s).is_none());
    }
}
