//! The plant link: ODOMETRY (float precision; HIL_STATE_QUATERNION as a fallback) in, exactly one
//! HIL_ACTUATOR_CONTROLS per state time out, echoing its `time_usec`.

use crate::core::geo::GeoPoint;
use mavlink::dialects::common::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use quad_model::frames::NedFrdState;
use quad_model::{Input4, State12};

/// A state sample from the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Simulated time, µs.
    pub time_usec: u64,
    /// The model state (ENU / FLU).
    pub x: State12,
}

fn quat(q: [f32; 4]) -> Option<UnitQuaternion<f64>> {
    let q = Quaternion::new(q[0] as f64, q[1] as f64, q[2] as f64, q[3] as f64);
    let n = q.norm();
    if !n.is_finite() || !(0.5..=1.5).contains(&n) {
        return None;
    }
    Some(UnitQuaternion::from_quaternion(q))
}

/// ODOMETRY (LOCAL_NED / BODY_FRD) -> state; None if the frames are not the agreed ones or the
/// numbers are not finite.
pub fn from_odometry(m: &ODOMETRY_DATA) -> Option<PlantState> {
    if m.frame_id != MavFrame::MAV_FRAME_LOCAL_NED
        || m.child_frame_id != MavFrame::MAV_FRAME_BODY_FRD
    {
        return None;
    }
    let s = NedFrdState {
        pos_ned_m: Vector3::new(m.x as f64, m.y as f64, m.z as f64),
        q_ned_frd: quat(m.q)?,
        vel_frd_m_s: Vector3::new(m.vx as f64, m.vy as f64, m.vz as f64),
        rates_frd_rad_s: Vector3::new(m.rollspeed as f64, m.pitchspeed as f64, m.yawspeed as f64),
    };
    let x = s.to_state();
    x.iter().all(|v| v.is_finite()).then_some(PlantState {
        time_usec: m.time_usec,
        x,
    })
}

/// HIL_STATE_QUATERNION -> state, with the position from lat/lon/alt around `origin`
/// (integer units: cm/s velocities, mm altitude, 1e-7 deg).
pub fn from_hil_state(m: &HIL_STATE_QUATERNION_DATA, origin: &GeoPoint) -> Option<PlantState> {
    let q = quat(m.attitude_quaternion)?;
    let g = GeoPoint {
        lat_deg: m.lat as f64 * 1e-7,
        lon_deg: m.lon as f64 * 1e-7,
        alt_amsl_m: m.alt as f64 * 1e-3,
    };
    let enu = crate::core::geo::LocalOrigin(*origin).to_enu(&g);
    let vel_ned = Vector3::new(m.vx as f64, m.vy as f64, m.vz as f64) * 0.01; // cm/s -> m/s
    let s = NedFrdState {
        pos_ned_m: Vector3::new(enu.y, enu.x, -enu.z),
        q_ned_frd: q,
        vel_frd_m_s: q.inverse_transform_vector(&vel_ned),
        rates_frd_rad_s: Vector3::new(m.rollspeed as f64, m.pitchspeed as f64, m.yawspeed as f64),
    };
    let x = s.to_state();
    x.iter().all(|v| v.is_finite()).then_some(PlantState {
        time_usec: m.time_usec,
        x,
    })
}

/// The geodetic point of HIL_STATE_QUATERNION.
pub fn hil_geo(m: &HIL_STATE_QUATERNION_DATA) -> GeoPoint {
    GeoPoint {
        lat_deg: m.lat as f64 * 1e-7,
        lon_deg: m.lon as f64 * 1e-7,
        alt_amsl_m: m.alt as f64 * 1e-3,
    }
}

/// The answer to one state message.
pub fn actuator_controls(time_usec: u64, u: &Input4, armed: bool) -> MavMessage {
    let mut controls = [0f32; 16];
    if armed {
        for (c, v) in controls.iter_mut().zip(u.iter()) {
            *c = *v as f32;
        }
    }
    let mut mode = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
        time_usec,
        flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP,
        controls,
        mode,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odometry_round_trip() {
        let mut x = State12::zeros();
        x[9] = 1.0;
        x[10] = -2.0;
        x[11] = 3.0;
        x[5] = 0.4;
        x[6] = 0.5;
        let n = NedFrdState::from_state(&x);
        let q = n.q_ned_frd;
        let m = ODOMETRY_DATA {
            time_usec: 1234,
            x: n.pos_ned_m.x as f32,
            y: n.pos_ned_m.y as f32,
            z: n.pos_ned_m.z as f32,
            q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
            vx: n.vel_frd_m_s.x as f32,
            vy: n.vel_frd_m_s.y as f32,
            vz: n.vel_frd_m_s.z as f32,
            frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
            ..Default::default()
        };
        let s = from_odometry(&m).unwrap();
        assert_eq!(s.time_usec, 1234);
        assert!((s.x - x).amax() < 1e-5);
        let bad = ODOMETRY_DATA {
            q: [f32::NAN, 0.0, 0.0, 0.0],
            ..m.clone()
        };
        assert!(from_odometry(&bad).is_none());
        let wrong_frame = ODOMETRY_DATA {
            frame_id: MavFrame::MAV_FRAME_GLOBAL,
            ..m
        };
        assert!(from_odometry(&wrong_frame).is_none());
    }

    #[test]
    fn disarmed_controls_are_zero() {
        let MavMessage::HIL_ACTUATOR_CONTROLS(m) =
            actuator_controls(7, &Input4::repeat(0.7), false)
        else {
            panic!()
        };
        assert_eq!(m.time_usec, 7);
        assert!(m.controls.iter().all(|&c| c == 0.0));
    }
}
