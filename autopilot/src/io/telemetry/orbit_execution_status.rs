//! ORBIT_EXECUTION_STATUS while orbiting (PX4 publishes `orbit_status` from FlightTaskOrbit and
//! streams it; nothing is sent in other modes): the signed radius (positive clockwise), the
//! centre in MAV_FRAME_GLOBAL (lat / lon 1e-7 deg) and the orbit's altitude AMSL.

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "ORBIT_EXECUTION_STATUS";

/// Encode (None when not orbiting).
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let o = s.orbit?;
    Some(MavMessage::ORBIT_EXECUTION_STATUS(
        ORBIT_EXECUTION_STATUS_DATA {
            time_usec: s.time_usec,
            radius: o.radius_m as f32,
            frame: MavFrame::MAV_FRAME_GLOBAL,
            x: (o.centre.lat_deg * 1e7).round() as i32,
            y: (o.centre.lon_deg * 1e7).round() as i32,
            z: o.centre.alt_amsl_m as f32,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::geo::GeoPoint;
    use crate::core::modes::orbit::YawBehaviour;
    use crate::core::vehicle::OrbitStatus;

    #[test]
    fn only_while_orbiting_with_px4s_fields() {
        let mut s = Snapshot::example(None);
        assert!(encode(&s).is_none());
        s.orbit = Some(OrbitStatus {
            radius_m: -5.0,
            centre: GeoPoint {
                lat_deg: 47.3977,
                lon_deg: 8.5456,
                alt_amsl_m: 498.5,
            },
            yaw: YawBehaviour::FrontToCentre,
        });
        let Some(MavMessage::ORBIT_EXECUTION_STATUS(m)) = encode(&s) else {
            panic!()
        };
        assert_eq!(
            (m.radius, m.x, m.y, m.z),
            (-5.0, 473977000, 85456000, 498.5)
        );
        assert_eq!(m.frame, MavFrame::MAV_FRAME_GLOBAL);
        assert_eq!(m.time_usec, s.time_usec);
    }
}
