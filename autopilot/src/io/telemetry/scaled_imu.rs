//! SCALED_IMU (MAVSDK `scaled_imu()` after `set_rate_scaled_imu`; off until requested): the
//! IMU sample in MAVLink's integer units (mG, mrad/s, mgauss, cdegC), body FRD.

use super::{imu, Snapshot};
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "SCALED_IMU";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let m = imu::sample(s)?;
    // `as` saturates: an absurd reading cannot wrap into a plausible one.
    let mg = |v: f64| (v / 9.80665 * 1000.0).round() as i16; // m/s^2 -> mG
    let milli = |v: f64| (v * 1000.0).round() as i16; // rad/s -> mrad/s, G -> mG
    let (a, g, b) = (m.accel_frd_m_s2, m.gyro_frd_rad_s, m.mag_frd_gauss);
    Some(MavMessage::SCALED_IMU(SCALED_IMU_DATA {
        time_boot_ms: s.time_boot_ms(),
        xacc: mg(a.x),
        yacc: mg(a.y),
        zacc: mg(a.z),
        xgyro: milli(g.x),
        ygyro: milli(g.y),
        zgyro: milli(g.z),
        xmag: milli(b.x),
        ymag: milli(b.y),
        zmag: milli(b.z),
        temperature: (m.temperature_c * 100.0).round() as i16, // degC -> cdegC
    }))
}
