//! Offboard setpoints: what SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT ask for, as PX4 reads
//! them, turned into a reference the position MPC can follow, and the freshness rule that
//! gates (and keeps) OFFBOARD mode.
//!
//! PX4's rules (mavlink_receiver.cpp, offboardCheck.cpp), which we follow:
//! - LOCAL_NED: each of x/y/z, vx/vy/vz, yaw, yaw_rate is used unless its type_mask bit is set.
//! - BODY_NED: only the velocity (all three axes; one ignored axis drops the velocity), rotated
//!   from body FRD to NED with the vehicle's attitude at arrival; positions are ignored.
//! - Any other local frame (LOCAL_OFFSET_NED, BODY_OFFSET_NED, ...) is refused.
//! - GLOBAL_INT / GLOBAL_RELATIVE_ALT_INT: the position needs all three of lat/lon/alt; the
//!   velocity is NED.
//! - FORCE set with an acceleration, or nothing usable, is refused.
//! - The stream is fresh while the newest valid setpoint is younger than `COM_OF_LOSS_T`.
//!
//! Where we differ, because the MPC tracks positions: acceleration-only setpoints are refused
//! (accelerations alongside a position or velocity are ignored), NaN in a selected field refuses
//! the message instead of silently dropping the axis. Freshness is PX4's rule on vehicle time
//! (see [`Stream::fresh`]).

use crate::control::RefPoint;
use crate::core::geo::wrap_pi;
use crate::core::geo::{yaw_enu_from_heading, GeoPoint, LocalOrigin};
use crate::core::planner::{Limits, Planner};
use nalgebra::Vector3;
use quad_model::frames::{frd_to_flu, rotation_enu_flu};

/// POSITION_TARGET_TYPEMASK bits (set = ignore that field).
pub mod mask {
    /// x / lat ignored.
    pub const X: u16 = 1;
    /// y / lon ignored.
    pub const Y: u16 = 2;
    /// z / alt ignored.
    pub const Z: u16 = 4;
    /// vx ignored.
    pub const VX: u16 = 8;
    /// vy ignored.
    pub const VY: u16 = 16;
    /// vz ignored.
    pub const VZ: u16 = 32;
    /// afx ignored.
    pub const AX: u16 = 64;
    /// afy ignored.
    pub const AY: u16 = 128;
    /// afz ignored.
    pub const AZ: u16 = 256;
    /// af is a force.
    pub const FORCE: u16 = 512;
    /// yaw ignored.
    pub const YAW: u16 = 1024;
    /// yaw rate ignored.
    pub const YAW_RATE: u16 = 2048;
}

/// MAV_FRAME values the setpoint messages use.
pub mod frame {
    /// MAV_FRAME_LOCAL_NED.
    pub const LOCAL_NED: u8 = 1;
    /// MAV_FRAME_GLOBAL_INT.
    pub const GLOBAL_INT: u8 = 5;
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT.
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
    /// MAV_FRAME_BODY_NED.
    pub const BODY_NED: u8 = 8;
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT_INT.
    pub const GLOBAL_TERRAIN_ALT_INT: u8 = 11;
}

/// Why a setpoint was not taken (the STATUSTEXT says this).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// A frame PX4 does not accept for this message.
    #[error("{msg}: coordinate frame {frame} unsupported")]
    Frame {
        /// Message name.
        msg: &'static str,
        /// MAV_FRAME.
        frame: u8,
    },
    /// A selected field is NaN or infinite.
    #[error("{msg}: {field} is not a finite number")]
    NonFinite {
        /// Message name.
        msg: &'static str,
        /// Field.
        field: &'static str,
    },
    /// A value outside what makes sense.
    #[error("{msg}: {what}")]
    OutOfRange {
        /// Message name.
        msg: &'static str,
        /// What is wrong.
        what: &'static str,
    },
    /// FORCE bit with an acceleration.
    #[error("{msg}: force setpoints not supported")]
    Force {
        /// Message name.
        msg: &'static str,
    },
    /// Only accelerations: the position MPC cannot follow them.
    #[error("{msg}: acceleration-only setpoints not supported (send a position or velocity)")]
    AccelerationOnly {
        /// Message name.
        msg: &'static str,
    },
    /// Nothing usable selected.
    #[error("{msg}: no position or velocity selected (type_mask {type_mask:#06x})")]
    Empty {
        /// Message name.
        msg: &'static str,
        /// The mask.
        type_mask: u16,
    },
    /// Attitude, rate or thrust setpoints.
    #[error("SET_ATTITUDE_TARGET not supported: the position MPC follows position/velocity setpoints only")]
    Attitude,
    /// Home (for relative altitudes) not known yet.
    #[error("{msg}: home not set, relative altitude unknown")]
    NoHome {
        /// Message name.
        msg: &'static str,
    },
}

/// How the velocity of a local setpoint is expressed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VelFrame {
    /// World NED.
    Ned,
    /// Body FRD (MAV_FRAME_BODY_NED), rotated with the attitude at arrival.
    BodyFrd,
}

/// What a client asked for, in its own frame (NED / body FRD), SI, selected fields only.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Position, local NED, m (per axis).
    pub pos_ned_m: [Option<f64>; 3],
    /// Velocity, m/s, in `vel_frame` (per axis; body velocities come as all three).
    pub vel_m_s: [Option<f64>; 3],
    /// Frame of `vel_m_s`.
    pub vel_frame: VelFrame,
    /// Heading, rad (NED yaw: clockwise from north).
    pub yaw_ned_rad: Option<f64>,
    /// Yaw rate, rad/s, NED (positive clockwise seen from above).
    pub yaw_rate_ned_rad_s: Option<f64>,
}

/// The fields of SET_POSITION_TARGET_LOCAL_NED, as numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalFields {
    /// coordinate_frame.
    pub frame: u8,
    /// type_mask.
    pub type_mask: u16,
    /// x, y, z, m.
    pub pos: [f64; 3],
    /// vx, vy, vz, m/s.
    pub vel: [f64; 3],
    /// afx, afy, afz.
    pub acc: [f64; 3],
    /// yaw, rad.
    pub yaw: f64,
    /// yaw_rate, rad/s.
    pub yaw_rate: f64,
}

/// Largest local coordinate / speed accepted (beyond it, a setpoint is a mistake).
const MAX_POS_M: f64 = 1.0e5;
const MAX_VEL_M_S: f64 = 100.0;
const MAX_YAW_RATE_RAD_S: f64 = 20.0;

fn pick(
    msg: &'static str,
    names: [&'static str; 3],
    bits: [u16; 3],
    mask: u16,
    v: [f64; 3],
    max: f64,
) -> Result<[Option<f64>; 3], Refusal> {
    let mut out = [None; 3];
    for i in 0..3 {
        if mask & bits[i] == 0 {
            if !v[i].is_finite() {
                return Err(Refusal::NonFinite {
                    msg,
                    field: names[i],
                });
            }
            if v[i].abs() > max {
                return Err(Refusal::OutOfRange {
                    msg,
                    what: "position or velocity beyond the sane range",
                });
            }
            out[i] = Some(v[i]);
        }
    }
    Ok(out)
}

fn yaw_fields(
    msg: &'static str,
    type_mask: u16,
    yaw: f64,
    yaw_rate: f64,
) -> Result<(Option<f64>, Option<f64>), Refusal> {
    let yaw = if type_mask & mask::YAW == 0 {
        if !yaw.is_finite() {
            return Err(Refusal::NonFinite { msg, field: "yaw" });
        }
        Some(yaw)
    } else {
        None
    };
    let rate = if type_mask & mask::YAW_RATE == 0 {
        if !yaw_rate.is_finite() {
            return Err(Refusal::NonFinite {
                msg,
                field: "yaw_rate",
            });
        }
        if yaw_rate.abs() > MAX_YAW_RATE_RAD_S {
            return Err(Refusal::OutOfRange {
                msg,
                what: "yaw_rate beyond 20 rad/s",
            });
        }
        Some(yaw_rate)
    } else {
        None
    };
    Ok((yaw, rate))
}

/// Accelerations: refused alone or as forces, otherwise ignored (the planner shapes the path).
fn check_accel(
    msg: &'static str,
    type_mask: u16,
    acc: [f64; 3],
    usable: bool,
) -> Result<(), Refusal> {
    let any_acc = type_mask & (mask::AX | mask::AY | mask::AZ) != mask::AX | mask::AY | mask::AZ;
    if !any_acc {
        return Ok(());
    }
    if type_mask & mask::FORCE != 0 {
        return Err(Refusal::Force { msg });
    }
    pick(
        msg,
        ["afx", "afy", "afz"],
        [mask::AX, mask::AY, mask::AZ],
        type_mask,
        acc,
        MAX_VEL_M_S,
    )?;
    if !usable {
        return Err(Refusal::AccelerationOnly { msg });
    }
    Ok(())
}

const LOCAL: &str = "SET_POSITION_TARGET_LOCAL_NED";
const GLOBAL: &str = "SET_POSITION_TARGET_GLOBAL_INT";

/// SET_POSITION_TARGET_LOCAL_NED as PX4 reads it.
pub fn parse_local(f: &LocalFields) -> Result<Command, Refusal> {
    let m = f.type_mask;
    let (pos, vel, vel_frame) = match f.frame {
        frame::LOCAL_NED => (
            pick(
                LOCAL,
                ["x", "y", "z"],
                [mask::X, mask::Y, mask::Z],
                m,
                f.pos,
                MAX_POS_M,
            )?,
            pick(
                LOCAL,
                ["vx", "vy", "vz"],
                [mask::VX, mask::VY, mask::VZ],
                m,
                f.vel,
                MAX_VEL_M_S,
            )?,
            VelFrame::Ned,
        ),
        frame::BODY_NED => {
            // PX4: any ignored velocity axis drops the body velocity; positions are not used.
            let vel = if m & (mask::VX | mask::VY | mask::VZ) == 0 {
                pick(LOCAL, ["vx", "vy", "vz"], [0; 3], 0, f.vel, MAX_VEL_M_S)?
            } else {
                [None; 3]
            };
            ([None; 3], vel, VelFrame::BodyFrd)
        }
        other => {
            return Err(Refusal::Frame {
                msg: LOCAL,
                frame: other,
            })
        }
    };
    let usable = pos.iter().chain(vel.iter()).any(Option::is_some);
    check_accel(LOCAL, m, f.acc, usable)?;
    if !usable {
        return Err(Refusal::Empty {
            msg: LOCAL,
            type_mask: m,
        });
    }
    let (yaw, rate) = yaw_fields(LOCAL, m, f.yaw, f.yaw_rate)?;
    Ok(Command {
        pos_ned_m: pos,
        vel_m_s: vel,
        vel_frame,
        yaw_ned_rad: yaw,
        yaw_rate_ned_rad_s: rate,
    })
}

/// The fields of SET_POSITION_TARGET_GLOBAL_INT, lat/lon already in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlobalFields {
    /// coordinate_frame.
    pub frame: u8,
    /// type_mask.
    pub type_mask: u16,
    /// Latitude, deg.
    pub lat_deg: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Altitude, m (AMSL or above home, per frame).
    pub alt_m: f64,
    /// vx, vy, vz (NED), m/s.
    pub vel: [f64; 3],
    /// afx, afy, afz.
    pub acc: [f64; 3],
    /// yaw, rad.
    pub yaw: f64,
    /// yaw_rate, rad/s.
    pub yaw_rate: f64,
}

/// SET_POSITION_TARGET_GLOBAL_INT as PX4 reads it, projected into the local frame with the
/// shared projection (`origin`); `home_amsl_m` for GLOBAL_RELATIVE_ALT_INT.
pub fn parse_global(
    f: &GlobalFields,
    origin: &LocalOrigin,
    home_amsl_m: Option<f64>,
) -> Result<Command, Refusal> {
    let m = f.type_mask;
    let pos = if m & (mask::X | mask::Y | mask::Z) == 0 {
        for (v, n) in [
            (f.lat_deg, "lat_int"),
            (f.lon_deg, "lon_int"),
            (f.alt_m, "alt"),
        ] {
            if !v.is_finite() {
                return Err(Refusal::NonFinite {
                    msg: GLOBAL,
                    field: n,
                });
            }
        }
        if !(-90.0..=90.0).contains(&f.lat_deg) || !(-180.0..=180.0).contains(&f.lon_deg) {
            return Err(Refusal::OutOfRange {
                msg: GLOBAL,
                what: "latitude/longitude out of range",
            });
        }
        let amsl = match f.frame {
            frame::GLOBAL_INT => f.alt_m,
            frame::GLOBAL_RELATIVE_ALT_INT => match home_amsl_m {
                Some(h) => h + f.alt_m,
                None => return Err(Refusal::NoHome { msg: GLOBAL }),
            },
            other => {
                return Err(Refusal::Frame {
                    msg: GLOBAL,
                    frame: other,
                })
            }
        };
        let enu = origin.to_enu(&GeoPoint {
            lat_deg: f.lat_deg,
            lon_deg: f.lon_deg,
            alt_amsl_m: amsl,
        });
        if enu.norm() > MAX_POS_M {
            return Err(Refusal::OutOfRange {
                msg: GLOBAL,
                what: "position farther than 100 km",
            });
        }
        let ned = quad_model::frames::enu_to_ned(&enu);
        [Some(ned.x), Some(ned.y), Some(ned.z)]
    } else {
        [None; 3]
    };
    let vel = pick(
        GLOBAL,
        ["vx", "vy", "vz"],
        [mask::VX, mask::VY, mask::VZ],
        m,
        f.vel,
        MAX_VEL_M_S,
    )?;
    let usable = pos.iter().chain(vel.iter()).any(Option::is_some);
    check_accel(GLOBAL, m, f.acc, usable)?;
    if !usable {
        return Err(Refusal::Empty {
            msg: GLOBAL,
            type_mask: m,
        });
    }
    let (yaw, rate) = yaw_fields(GLOBAL, m, f.yaw, f.yaw_rate)?;
    Ok(Command {
        pos_ned_m: pos,
        vel_m_s: vel,
        vel_frame: VelFrame::Ned,
        yaw_ned_rad: yaw,
        yaw_rate_ned_rad_s: rate,
    })
}

/// A setpoint in the vehicle's own frame (local ENU, model yaw), SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Position, local ENU, m (per axis).
    pub pos_enu_m: [Option<f64>; 3],
    /// Velocity, local ENU, m/s (per axis).
    pub vel_enu_m_s: [Option<f64>; 3],
    /// Model yaw (counter-clockwise from east), rad.
    pub yaw_rad: Option<f64>,
    /// Model yaw rate (counter-clockwise positive), rad/s.
    pub yaw_rate_rad_s: Option<f64>,
}

impl Setpoint {
    /// All three position axes given: the planner flies to the point.
    pub fn full_position(&self) -> Option<Vector3<f64>> {
        match self.pos_enu_m {
            [Some(x), Some(y), Some(z)] => Some(Vector3::new(x, y, z)),
            _ => None,
        }
    }
}

/// Into the vehicle frame; `euler_rad` is the attitude (model roll, pitch, yaw) for body
/// velocities.
pub fn resolve(c: &Command, euler_rad: &Vector3<f64>) -> Setpoint {
    // NED (north, east, down) -> ENU (east, north, up) swaps the first two axes.
    let p = c.pos_ned_m;
    let pos_enu_m = [p[1], p[0], p[2].map(|z| -z)];
    let vel_enu_m_s = match c.vel_frame {
        VelFrame::Ned => [c.vel_m_s[1], c.vel_m_s[0], c.vel_m_s[2].map(|z| -z)],
        VelFrame::BodyFrd => match c.vel_m_s {
            [Some(f), Some(r), Some(d)] => {
                let flu = frd_to_flu(&Vector3::new(f, r, d));
                let w = rotation_enu_flu(euler_rad.x, euler_rad.y, euler_rad.z) * flu;
                [Some(w.x), Some(w.y), Some(w.z)]
            }
            _ => [None; 3],
        },
    };
    Setpoint {
        pos_enu_m,
        vel_enu_m_s,
        yaw_rad: c.yaw_ned_rad.map(yaw_enu_from_heading),
        yaw_rate_rad_s: c.yaw_rate_ned_rad_s.map(|r| -r),
    }
}

/// The newest valid setpoint and when it came.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stream {
    /// The setpoint and its arrival, vehicle time, s.
    last: Option<(Setpoint, f64)>,
}

impl Stream {
    /// Take a valid setpoint.
    pub fn accept(&mut self, sp: Setpoint, at_s: f64) {
        self.last = Some((sp, at_s));
    }

    /// The newest setpoint.
    pub fn latest(&self) -> Option<&Setpoint> {
        self.last.as_ref().map(|(s, _)| s)
    }

    /// PX4: fresh while `now < stamp + COM_OF_LOSS_T`, on the vehicle clock (PX4's clock, which
    /// in lockstep SITL is simulated time). A client streaming on its wall clock (MAVSDK: 20 Hz)
    /// keeps the stream fresh while the simulation runs at most `COM_OF_LOSS_T` / 0.05 s times
    /// real time: `mpc-sitl sim` runs in real time, and paced lockstep (`--realtime --speed F`)
    /// never runs ahead of the autopilot.
    pub fn fresh(&self, now_s: f64, loss_t_s: f64) -> bool {
        self.last.is_some_and(|(_, at_s)| now_s < at_s + loss_t_s)
    }

    /// Forget the stream (disarm).
    pub fn clear(&mut self) {
        self.last = None;
    }
}

/// How far below the ground the reference may go (as a landing's), so a descent settles.
pub const BELOW_GROUND_M: f64 = crate::core::nav::LAND_BELOW_GROUND_M;

/// One step of the reference for a setpoint that is not a full position (velocity axes move
/// it at their velocity, position axes brake onto their value, unselected axes hold), within
/// the speed and acceleration limits, never below `ground_z - BELOW_GROUND_M`.
pub fn step_reference(p: &mut Planner, sp: &Setpoint, lim: &Limits, ground_z: f64, dt: f64) {
    // Horizontal and vertical accelerations are limited separately (the vertical one is not
    // tilt-limited); a horizontal position axis brakes at a / sqrt(2) so that two of them fit in
    // the horizontal limit together.
    let a = lim.accel_m_s2;
    let adt = a * dt;
    let mut v = Vector3::zeros();
    for i in 0..3 {
        v[i] = match (sp.pos_enu_m[i], sp.vel_enu_m_s[i]) {
            (Some(target), _) => {
                let ab = if i < 2 {
                    a / std::f64::consts::SQRT_2
                } else {
                    a
                };
                let e = target - p.pos_enu_m[i];
                let abdt = ab * dt;
                let brake = 0.5 * (-abdt + (abdt * abdt + 8.0 * ab * e.abs()).sqrt());
                e.signum() * brake.min(e.abs() / dt)
            }
            (None, Some(vi)) => vi,
            (None, None) => 0.0,
        };
    }
    let vxy = (v.x * v.x + v.y * v.y).sqrt();
    if vxy > lim.speed_xy_m_s {
        v.x *= lim.speed_xy_m_s / vxy;
        v.y *= lim.speed_xy_m_s / vxy;
    }
    v.z = v.z.clamp(-lim.speed_down_m_s, lim.speed_up_m_s);
    let floor = ground_z - BELOW_GROUND_M;
    if p.pos_enu_m.z <= floor + 1e-9 {
        v.z = v.z.max(0.0);
    }
    let mut dv = v - p.vel_enu_m_s;
    let dxy = (dv.x * dv.x + dv.y * dv.y).sqrt();
    if dxy > adt {
        dv.x *= adt / dxy;
        dv.y *= adt / dxy;
    }
    dv.z = dv.z.clamp(-adt, adt);
    p.vel_enu_m_s += dv;
    p.pos_enu_m += p.vel_enu_m_s * dt;
    if p.pos_enu_m.z < floor {
        p.pos_enu_m.z = floor;
        p.vel_enu_m_s.z = p.vel_enu_m_s.z.max(0.0);
    }
    step_yaw(p, sp, lim, dt);
}

/// Yaw towards the setpoint's yaw, or at its yaw rate, within the yaw rate limit.
pub fn step_yaw(p: &mut Planner, sp: &Setpoint, lim: &Limits, dt: f64) {
    let max = lim.yaw_rate_rad_s * dt;
    if let Some(y) = sp.yaw_rad {
        p.yaw_rad = wrap_pi(p.yaw_rad + wrap_pi(y - p.yaw_rad).clamp(-max, max));
    } else if let Some(r) = sp.yaw_rate_rad_s {
        p.yaw_rad = wrap_pi(p.yaw_rad + (r * dt).clamp(-max, max));
    }
}

/// The reference at now + k dt, k = 0..=n, if the setpoint stays (what [`step_reference`] does).
pub fn preview_reference(
    p: &Planner,
    sp: &Setpoint,
    lim: &Limits,
    ground_z: f64,
    dt: f64,
    n: usize,
    out: &mut Vec<RefPoint>,
) {
    p.preview_by(n, out, |q| step_reference(q, sp, lim, ground_z, dt));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn local(frame: u8, type_mask: u16) -> LocalFields {
        LocalFields {
            frame,
            type_mask,
            pos: [1.0, 2.0, -3.0],
            vel: [0.5, -0.25, 0.1],
            acc: [0.0; 3],
            yaw: 0.3,
            yaw_rate: 0.0,
        }
    }

    /// MAVSDK's masks (offboard_impl.cpp).
    const POSITION_NED: u16 =
        mask::VX | mask::VY | mask::VZ | mask::AX | mask::AY | mask::AZ | mask::YAW_RATE;
    const VELOCITY_NED: u16 =
        mask::X | mask::Y | mask::Z | mask::AX | mask::AY | mask::AZ | mask::YAW_RATE;
    const POS_VEL_NED: u16 = mask::AX | mask::AY | mask::AZ | mask::YAW_RATE;
    const VELOCITY_BODY: u16 =
        mask::X | mask::Y | mask::Z | mask::AX | mask::AY | mask::AZ | mask::YAW;
    const ACCEL_NED: u16 =
        mask::X | mask::Y | mask::Z | mask::VX | mask::VY | mask::VZ | mask::YAW | mask::YAW_RATE;

    #[test]
    fn mavsdk_masks_select_what_mavsdk_means() {
        let c = parse_local(&local(frame::LOCAL_NED, POSITION_NED)).unwrap();
        assert_eq!(c.pos_ned_m, [Some(1.0), Some(2.0), Some(-3.0)]);
        assert_eq!(c.vel_m_s, [None; 3]);
        assert_eq!((c.yaw_ned_rad, c.yaw_rate_ned_rad_s), (Some(0.3), None));

        let c = parse_local(&local(frame::LOCAL_NED, VELOCITY_NED)).unwrap();
        assert_eq!(c.pos_ned_m, [None; 3]);
        assert_eq!(c.vel_m_s, [Some(0.5), Some(-0.25), Some(0.1)]);

        let c = parse_local(&local(frame::LOCAL_NED, POS_VEL_NED)).unwrap();
        assert!(c.pos_ned_m.iter().all(Option::is_some) && c.vel_m_s.iter().all(Option::is_some));

        let c = parse_local(&local(frame::BODY_NED, VELOCITY_BODY)).unwrap();
        assert_eq!(c.vel_frame, VelFrame::BodyFrd);
        assert_eq!(c.pos_ned_m, [None; 3]);
        assert_eq!((c.yaw_ned_rad, c.yaw_rate_ned_rad_s), (None, Some(0.0)));
    }

    #[test]
    fn per_axis_selection_in_local_ned() {
        // x, y position with a climb rate: what pymavlink users send.
        let c = parse_local(&local(
            frame::LOCAL_NED,
            mask::Z | mask::VX | mask::VY | 0x1c0 | mask::YAW | mask::YAW_RATE,
        ))
        .unwrap();
        assert_eq!(c.pos_ned_m, [Some(1.0), Some(2.0), None]);
        assert_eq!(c.vel_m_s, [None, None, Some(0.1)]);
        assert_eq!(c.yaw_ned_rad, None);
    }

    #[test]
    fn refusals_follow_px4() {
        use Refusal::*;
        type Case = (LocalFields, fn(&Refusal) -> bool);
        let cases: Vec<Case> = vec![
            (local(7, POSITION_NED), |r| {
                matches!(r, Frame { frame: 7, .. })
            }), // LOCAL_OFFSET_NED
            (local(9, VELOCITY_BODY), |r| {
                matches!(r, Frame { frame: 9, .. })
            }), // BODY_OFFSET_NED
            (local(12, POSITION_NED), |r| matches!(r, Frame { .. })), // BODY_FRD
            (local(frame::LOCAL_NED, ACCEL_NED), |r| {
                matches!(r, AccelerationOnly { .. })
            }),
            (
                local(frame::LOCAL_NED, POSITION_NED & !0x1c0 | mask::FORCE),
                |r| matches!(r, Force { .. }),
            ),
            (local(frame::LOCAL_NED, 0x0fff & !mask::FORCE), |r| {
                matches!(r, Empty { .. })
            }),
            // Body frame with a position only: PX4 ignores body positions.
            (local(frame::BODY_NED, POSITION_NED), |r| {
                matches!(r, Empty { .. })
            }),
            // One ignored body velocity axis drops the body velocity (PX4).
            (local(frame::BODY_NED, VELOCITY_BODY | mask::VZ), |r| {
                matches!(r, Empty { .. })
            }),
        ];
        for (f, want) in cases {
            let r = parse_local(&f).unwrap_err();
            assert!(want(&r), "{f:?} -> {r}");
            assert!(!r.to_string().is_empty());
        }
        let mut f = local(frame::LOCAL_NED, POSITION_NED);
        f.pos[1] = f64::NAN;
        assert!(matches!(parse_local(&f), Err(NonFinite { field: "y", .. })));
        // NaN in an ignored field is fine (clients fill ignored fields with anything).
        f = local(frame::LOCAL_NED, POSITION_NED);
        f.vel = [f64::NAN; 3];
        assert!(parse_local(&f).is_ok());
        f = local(frame::LOCAL_NED, POSITION_NED);
        f.yaw = f64::INFINITY;
        assert!(matches!(
            parse_local(&f),
            Err(NonFinite { field: "yaw", .. })
        ));
        f = local(frame::LOCAL_NED, POSITION_NED);
        f.pos[0] = 1e9;
        assert!(matches!(parse_local(&f), Err(OutOfRange { .. })));
    }

    const ORIGIN: GeoPoint = GeoPoint {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_amsl_m: 488.0,
    };

    #[test]
    fn global_setpoints_use_the_shared_projection() {
        let o = LocalOrigin(ORIGIN);
        let target_enu = Vector3::new(3.0, -4.0, 5.0);
        let g = o.to_geo(&target_enu);
        let f = GlobalFields {
            frame: frame::GLOBAL_RELATIVE_ALT_INT,
            type_mask: POSITION_NED,
            lat_deg: g.lat_deg,
            lon_deg: g.lon_deg,
            alt_m: 5.0 - 1.0, // home 1 m above the origin
            vel: [0.0; 3],
            acc: [0.0; 3],
            yaw: 0.0,
            yaw_rate: 0.0,
        };
        let c = parse_global(&f, &o, Some(ORIGIN.alt_amsl_m + 1.0)).unwrap();
        let sp = resolve(&c, &Vector3::zeros());
        let p = sp.full_position().unwrap();
        assert!((p - target_enu).norm() < 1e-6, "{p}");
        // AMSL frame.
        let c = parse_global(
            &GlobalFields {
                frame: frame::GLOBAL_INT,
                alt_m: ORIGIN.alt_amsl_m + 5.0,
                ..f
            },
            &o,
            None,
        )
        .unwrap();
        assert!(
            (resolve(&c, &Vector3::zeros()).full_position().unwrap() - target_enu).norm() < 1e-6
        );
        // Relative altitude without home; terrain frame; bad latitude.
        assert!(matches!(
            parse_global(&f, &o, None),
            Err(Refusal::NoHome { .. })
        ));
        let terrain = GlobalFields {
            frame: frame::GLOBAL_TERRAIN_ALT_INT,
            ..f
        };
        assert!(matches!(
            parse_global(&terrain, &o, None),
            Err(Refusal::Frame { frame: 11, .. })
        ));
        let bad = GlobalFields { lat_deg: 91.0, ..f };
        assert!(matches!(
            parse_global(&bad, &o, Some(488.0)),
            Err(Refusal::OutOfRange { .. })
        ));
    }

    #[test]
    fn frames_ned_to_enu_and_body_to_world() {
        let c = parse_local(&local(frame::LOCAL_NED, POS_VEL_NED)).unwrap();
        let sp = resolve(&c, &Vector3::zeros());
        // NED (1 north, 2 east, -3 down) -> ENU (2 east, 1 north, 3 up).
        assert_eq!(sp.pos_enu_m, [Some(2.0), Some(1.0), Some(3.0)]);
        assert_eq!(sp.vel_enu_m_s, [Some(-0.25), Some(0.5), Some(-0.1)]);
        // Heading 0.3 rad east of north is model yaw pi/2 - 0.3.
        assert!((sp.yaw_rad.unwrap() - (std::f64::consts::FRAC_PI_2 - 0.3)).abs() < 1e-12);
        // Forward 1 m/s in the body frame of a vehicle facing north (model yaw pi/2) is north.
        let mut f = local(frame::BODY_NED, VELOCITY_BODY);
        f.vel = [1.0, 0.0, 0.0];
        f.yaw_rate = 0.2; // clockwise in NED
        let c = parse_local(&f).unwrap();
        let sp = resolve(&c, &Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        let v = Vector3::new(
            sp.vel_enu_m_s[0].unwrap(),
            sp.vel_enu_m_s[1].unwrap(),
            sp.vel_enu_m_s[2].unwrap(),
        );
        assert!((v - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12, "{v}");
        // Right 1 m/s facing east (model yaw 0) is south; down is down.
        f.vel = [0.0, 1.0, 0.5];
        let sp = resolve(&parse_local(&f).unwrap(), &Vector3::zeros());
        assert!(
            (sp.vel_enu_m_s[1].unwrap() + 1.0).abs() < 1e-12
                && (sp.vel_enu_m_s[2].unwrap() + 0.5).abs() < 1e-12
        );
        assert_eq!(sp.yaw_rate_rad_s, Some(-0.2));
    }

    #[test]
    fn freshness_is_px4s_rule_on_vehicle_time() {
        let sp = resolve(
            &parse_local(&local(frame::LOCAL_NED, POSITION_NED)).unwrap(),
            &Vector3::zeros(),
        );
        let mut s = Stream::default();
        assert!(!s.fresh(0.0, 1.0), "no setpoint yet");
        s.accept(sp, 10.0);
        assert!(s.fresh(10.0, 1.0));
        assert!(s.fresh(10.99, 1.0));
        assert!(!s.fresh(11.0, 1.0), "PX4: stale at stamp + COM_OF_LOSS_T");
        assert!(!s.fresh(10.5, 0.5));
        s.clear();
        assert!(!s.fresh(10.0, 1.0));
    }

    fn lim() -> Limits {
        crate::params::ParamTable::new().config().nav.limits
    }

    #[test]
    fn velocity_setpoints_move_the_reference_at_that_velocity() {
        let sp = Setpoint {
            pos_enu_m: [None; 3],
            vel_enu_m_s: [Some(1.0), Some(0.0), Some(0.0)],
            yaw_rad: None,
            yaw_rate_rad_s: Some(0.1),
        };
        let mut p = Planner::at_rest(Vector3::new(0.0, 0.0, 2.0), 0.0);
        let mut prev = p.vel_enu_m_s;
        for _ in 0..200 {
            step_reference(&mut p, &sp, &lim(), 0.0, 0.1);
            let dv = p.vel_enu_m_s - prev;
            assert!(
                dv.xy().norm() <= 0.3 * 0.1 + 1e-12 && dv.z.abs() <= 0.03 + 1e-12,
                "acceleration limit"
            );
            prev = p.vel_enu_m_s;
        }
        assert!((p.vel_enu_m_s - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-9);
        assert!(
            (p.pos_enu_m.z - 2.0).abs() < 1e-12,
            "an unselected axis holds"
        );
        assert!(
            (p.yaw_rad - 2.0).abs() < 1e-9,
            "yaw rate integrated: {}",
            p.yaw_rad
        );
        // Beyond the limits: capped.
        let fast = Setpoint {
            vel_enu_m_s: [Some(10.0), Some(0.0), Some(-5.0)],
            ..sp
        };
        for _ in 0..200 {
            step_reference(&mut p, &fast, &lim(), 0.0, 0.1);
        }
        assert!((p.vel_enu_m_s.x - 2.0).abs() < 1e-9);
        assert!(
            p.pos_enu_m.z >= -BELOW_GROUND_M - 1e-12,
            "never below the ground margin"
        );
        assert!(p.vel_enu_m_s.z.abs() < 1e-12, "stopped at the floor");
    }

    #[test]
    fn a_position_axis_brakes_onto_its_value_and_preview_matches() {
        let sp = Setpoint {
            pos_enu_m: [None, None, Some(3.0)],
            vel_enu_m_s: [Some(0.5), None, None],
            yaw_rad: Some(1.0),
            yaw_rate_rad_s: None,
        };
        let p0 = Planner::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        let mut out = vec![];
        preview_reference(&p0, &sp, &lim(), 0.0, 0.1, 300, &mut out);
        let mut p = p0;
        for point in out.iter().skip(1) {
            step_reference(&mut p, &sp, &lim(), 0.0, 0.1);
            assert!((point.pos_enu_m - p.pos_enu_m).norm() < 1e-12);
        }
        assert!((p.pos_enu_m.z - 3.0).abs() < 1e-3 && p.vel_enu_m_s.z.abs() < 1e-3);
        assert!(
            out.iter().all(|r| r.pos_enu_m.z <= 3.0 + 0.02),
            "no overshoot"
        );
        assert!((p.yaw_rad - 1.0).abs() < 1e-9);
    }
}
