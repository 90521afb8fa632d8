//! GPS_RAW_INT: a simulated 3D fix at the estimated position (no fix under an injected GPS
//! failure).

use super::Snapshot;
use crate::core::geo::heading_from_yaw_enu;
use mavlink::dialects::common::*;
use nalgebra::Vector3;
use quad_model::ix;

/// Stream name.
pub const NAME: &str = "GPS_RAW_INT";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let x = s.x.as_ref()?;
    // No fix before the plant's position anchored the frame.
    let origin = s.origin.as_ref()?;
    if !s.gps_ok {
        // An injected GPS failure: the receiver reports no fix.
        return Some(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec: s.time_usec,
            eph: u16::MAX,
            epv: u16::MAX,
            vel: u16::MAX,
            cog: u16::MAX,
            fix_type: GpsFixType::GPS_FIX_TYPE_NO_FIX,
            ..Default::default()
        }));
    }
    let g = origin.to_geo(&Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]));
    let v = (x[ix::VX].powi(2) + x[ix::VY].powi(2)).sqrt();
    let cog = if v > 0.1 {
        heading_from_yaw_enu(x[ix::VY].atan2(x[ix::VX])).to_degrees() * 100.0
    } else {
        65535.0
    };
    Some(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
        time_usec: s.time_usec,
        lat: (g.lat_deg * 1e7).round() as i32,
        lon: (g.lon_deg * 1e7).round() as i32,
        alt: (g.alt_amsl_m * 1000.0).round() as i32,
        eph: 70, // HDOP 0.7
        epv: 100,
        vel: (v * 100.0).round() as u16, // m/s -> cm/s
        cog: cog as u16,
        fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
        satellites_visible: 12,
        alt_ellipsoid: (g.alt_amsl_m * 1000.0).round() as i32,
        h_acc: 300, // mm
        v_acc: 500,
        vel_acc: 100,
        hdg_acc: 0,
        yaw: 0,
    }))
}
