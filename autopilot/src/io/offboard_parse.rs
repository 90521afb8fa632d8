//! The wire side of offboard setpoints: SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT read as PX4
//! reads them (MAV_FRAME, POSITION_TARGET_TYPEMASK), into the core's [`Command`] (SI, NED or body
//! FRD), or a [`Refusal`] in the message's own terms for the STATUSTEXT.
//!
//! PX4's rules (mavlink_receiver.cpp), which we follow:
//! - LOCAL_NED: each of x/y/z, vx/vy/vz, yaw, yaw_rate is used unless its type_mask bit is set.
//! - BODY_NED: only the velocity (all three axes; one ignored axis drops the velocity), rotated
//!   from body FRD to NED with the vehicle's attitude at arrival; positions are ignored.
//! - Any other local frame (LOCAL_OFFSET_NED, BODY_OFFSET_NED, ...) is refused.
//! - GLOBAL_INT / GLOBAL_RELATIVE_ALT_INT: the position needs all three of lat/lon/alt; the
//!   velocity is NED.
//! - FORCE set with an acceleration, or nothing usable, is refused.
//!
//! Where we differ, because the MPC tracks positions: acceleration-only setpoints are refused
//! (accelerations alongside a position or velocity are ignored), NaN in a selected field refuses
//! the message instead of silently dropping the axis.

use crate::core::geo::{GeoPoint, LocalOrigin};
use crate::core::offboard::{Command, VelFrame};

/// POSITION_TARGET_TYPEMASK bits (set = ignore that field), from the dialect.
pub mod mask {
    use mavlink::dialects::common::PositionTargetTypemask as M;
    /// x / lat ignored.
    pub const X: u16 = M::POSITION_TARGET_TYPEMASK_X_IGNORE.bits();
    /// y / lon ignored.
    pub const Y: u16 = M::POSITION_TARGET_TYPEMASK_Y_IGNORE.bits();
    /// z / alt ignored.
    pub const Z: u16 = M::POSITION_TARGET_TYPEMASK_Z_IGNORE.bits();
    /// vx ignored.
    pub const VX: u16 = M::POSITION_TARGET_TYPEMASK_VX_IGNORE.bits();
    /// vy ignored.
    pub const VY: u16 = M::POSITION_TARGET_TYPEMASK_VY_IGNORE.bits();
    /// vz ignored.
    pub const VZ: u16 = M::POSITION_TARGET_TYPEMASK_VZ_IGNORE.bits();
    /// afx ignored.
    pub const AX: u16 = M::POSITION_TARGET_TYPEMASK_AX_IGNORE.bits();
    /// afy ignored.
    pub const AY: u16 = M::POSITION_TARGET_TYPEMASK_AY_IGNORE.bits();
    /// afz ignored.
    pub const AZ: u16 = M::POSITION_TARGET_TYPEMASK_AZ_IGNORE.bits();
    /// af is a force.
    pub const FORCE: u16 = M::POSITION_TARGET_TYPEMASK_FORCE_SET.bits();
    /// yaw ignored.
    pub const YAW: u16 = M::POSITION_TARGET_TYPEMASK_YAW_IGNORE.bits();
    /// yaw rate ignored.
    pub const YAW_RATE: u16 = M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE.bits();
}

/// MAV_FRAME values the setpoint messages use, from the dialect.
pub mod frame {
    use mavlink::dialects::common::MavFrame as F;
    /// MAV_FRAME_LOCAL_NED.
    pub const LOCAL_NED: u8 = F::MAV_FRAME_LOCAL_NED as u8;
    /// MAV_FRAME_GLOBAL_INT.
    pub const GLOBAL_INT: u8 = F::MAV_FRAME_GLOBAL_INT as u8;
    /// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT.
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = F::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT as u8;
    /// MAV_FRAME_BODY_NED.
    pub const BODY_NED: u8 = F::MAV_FRAME_BODY_NED as u8;
    /// MAV_FRAME_GLOBAL_TERRAIN_ALT_INT.
    pub const GLOBAL_TERRAIN_ALT_INT: u8 = F::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT as u8;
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
    /// The local frame is not anchored at a geodetic point yet (no plant position so far).
    #[error("{msg}: no global position yet")]
    NoOrigin {
        /// Message name.
        msg: &'static str,
    },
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
    origin: Option<&LocalOrigin>,
    home_amsl_m: Option<f64>,
) -> Result<Command, Refusal> {
    let origin = origin.ok_or(Refusal::NoOrigin { msg: GLOBAL })?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::offboard::resolve;
    use nalgebra::Vector3;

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
        let c = parse_global(&f, Some(&o), Some(ORIGIN.alt_amsl_m + 1.0)).unwrap();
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
            Some(&o),
            None,
        )
        .unwrap();
        assert!(
            (resolve(&c, &Vector3::zeros()).full_position().unwrap() - target_enu).norm() < 1e-6
        );
        // Relative altitude without home; terrain frame; bad latitude.
        assert!(matches!(
            parse_global(&f, Some(&o), None),
            Err(Refusal::NoHome { .. })
        ));
        let terrain = GlobalFields {
            frame: frame::GLOBAL_TERRAIN_ALT_INT,
            ..f
        };
        assert!(matches!(
            parse_global(&terrain, Some(&o), None),
            Err(Refusal::Frame { frame: 11, .. })
        ));
        let bad = GlobalFields { lat_deg: 91.0, ..f };
        assert!(matches!(
            parse_global(&bad, Some(&o), Some(488.0)),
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
}
