//! ODOMETRY (MAVSDK `odometry()` after `set_rate_odometry`; off until requested): the
//! autopilot's estimate as PX4 streams its own (`mavlink/streams/ODOMETRY.hpp`): position in
//! local NED, attitude body FRD -> NED, velocity and rates in body FRD, covariances unknown
//! (NaN in the first element, as MAVLink defines).

use super::Snapshot;
use mavlink::dialects::common::*;
use quad_model::frames::NedFrdState;

/// Stream name.
pub const NAME: &str = "ODOMETRY";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let n = NedFrdState::from_state(s.x.as_ref()?);
    let q = n.q_ned_frd;
    let mut unknown = [0.0f32; 21];
    unknown[0] = f32::NAN;
    Some(MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec: s.time_usec,
        x: n.pos_ned_m.x as f32,
        y: n.pos_ned_m.y as f32,
        z: n.pos_ned_m.z as f32,
        q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        vx: n.vel_frd_m_s.x as f32,
        vy: n.vel_frd_m_s.y as f32,
        vz: n.vel_frd_m_s.z as f32,
        rollspeed: n.rates_frd_rad_s.x as f32,
        pitchspeed: n.rates_frd_rad_s.y as f32,
        yawspeed: n.rates_frd_rad_s.z as f32,
        pose_covariance: unknown,
        velocity_covariance: unknown,
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
        reset_counter: 0,
        estimator_type: MavEstimatorType::MAV_ESTIMATOR_TYPE_NAIVE,
        quality: 100,
    }))
}
