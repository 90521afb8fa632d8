//! What every flight mode (`core/modes/`) needs to know each step, and the small shared pieces:
//! a stop target and the landing target.

use crate::core::planner::{Limits, Target};
use crate::core::time::VehicleTime;
use nalgebra::Vector3;

/// Navigation settings from parameters (built by `params::Config`: the table's defaults are the
/// only defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavConfig {
    /// Reference limits of the autonomous modes (cruise speeds, `MPC_ACC_HOR`).
    pub limits: Limits,
    /// Reference limits of the velocity-controlled modes (offboard: `MPC_XY_VEL_MAX`,
    /// `MPC_Z_VEL_MAX_UP/DN`, `MPC_ACC_HOR_MAX`).
    pub offboard_limits: Limits,
    /// Default acceptance radius, m.
    pub accept_radius_m: f64,
    /// Takeoff altitude above home, m.
    pub takeoff_alt_m: f64,
    /// Takeoff climb speed (`MPC_TKO_SPEED`, at most the auto climb speed), m/s.
    pub takeoff_speed_m_s: f64,
    /// Minimum return altitude above home, m.
    pub rtl_alt_m: f64,
    /// Descent speed when landing, m/s.
    pub land_speed_m_s: f64,
}

/// The estimated state and the frame, as the navigation sees them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavInput {
    /// Vehicle time.
    pub now: VehicleTime,
    /// Estimated position, local ENU, m.
    pub pos_enu_m: Vector3<f64>,
    /// Estimated velocity, m/s.
    pub vel_enu_m_s: Vector3<f64>,
    /// Home, local ENU, m (its z is the ground level).
    pub home_enu_m: Vector3<f64>,
    /// The land detector's verdict.
    pub landed: bool,
}

/// How far below ground the landing reference aims, so that the vehicle really settles.
pub const LAND_BELOW_GROUND_M: f64 = 0.3;

/// A stop target with the configured limits.
pub fn stop_at(cfg: &NavConfig, pos: Vector3<f64>, yaw: Option<f64>) -> Target {
    Target {
        pos_enu_m: pos,
        yaw_rad: yaw,
        pass_radius_m: None,
        limits: cfg.limits,
        follow_leg: false,
    }
}

/// A takeoff's climb to `pos`: a stop target climbing at `MPC_TKO_SPEED` (at most the auto
/// climb speed), as PX4's takeoff does.
pub fn climb_to(cfg: &NavConfig, pos: Vector3<f64>, yaw: Option<f64>) -> Target {
    let mut t = stop_at(cfg, pos, yaw);
    t.limits.speed_up_m_s = t.limits.speed_up_m_s.min(cfg.takeoff_speed_m_s);
    t
}

/// The landing target below a horizontal position.
pub fn land_target(cfg: &NavConfig, xy: Vector3<f64>, ground_z: f64, yaw: Option<f64>) -> Target {
    let mut limits = cfg.limits;
    limits.speed_down_m_s = limits.speed_down_m_s.min(cfg.land_speed_m_s);
    Target {
        pos_enu_m: Vector3::new(xy.x, xy.y, ground_z - LAND_BELOW_GROUND_M),
        yaw_rad: yaw,
        pass_radius_m: None,
        limits,
        follow_leg: false,
    }
}
