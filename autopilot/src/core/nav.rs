//! What every navigation activity (hold, takeoff, mission, return, land) needs to know each step,
//! and the small shared pieces: return-to-launch and landing.

use crate::core::planner::{Limits, Target};
use nalgebra::Vector3;

/// Navigation settings from parameters (built by `params::Config`: the table's defaults are the
/// only defaults).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavConfig {
    /// Reference limits (cruise speed etc.).
    pub limits: Limits,
    /// Default acceptance radius, m.
    pub accept_radius_m: f64,
    /// Takeoff altitude above home, m.
    pub takeoff_alt_m: f64,
    /// Minimum return altitude above home, m.
    pub rtl_alt_m: f64,
    /// Descent speed when landing, m/s.
    pub land_speed_m_s: f64,
}

/// The estimated state and the frame, as the navigation sees them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavInput {
    /// Vehicle time, s.
    pub now_s: f64,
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

/// Phases of return to launch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RtlPhase {
    /// Climbing to the return altitude over the current position.
    Climb {
        /// Where to climb to.
        to: Vector3<f64>,
    },
    /// Flying home at the return altitude.
    Return {
        /// Point above home.
        to: Vector3<f64>,
    },
    /// Descending on home.
    Land,
    /// On the ground.
    Landed,
}

/// Return to launch: climb to max(current, RTL_RETURN_ALT), fly home, land.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rtl {
    /// Current phase.
    pub phase: RtlPhase,
}

impl Rtl {
    /// Start from the current state.
    pub fn start(cfg: &NavConfig, inp: &NavInput) -> Self {
        let alt = inp.pos_enu_m.z.max(inp.home_enu_m.z + cfg.rtl_alt_m);
        Self {
            phase: RtlPhase::Climb {
                to: Vector3::new(inp.pos_enu_m.x, inp.pos_enu_m.y, alt),
            },
        }
    }

    /// One step: update the phase from the estimate and give the target.
    pub fn step(&mut self, cfg: &NavConfig, inp: &NavInput) -> Target {
        let home = inp.home_enu_m;
        loop {
            match self.phase {
                RtlPhase::Climb { to } => {
                    if (inp.pos_enu_m.z - to.z).abs() < cfg.accept_radius_m.min(0.5)
                        || inp.pos_enu_m.z > to.z
                    {
                        self.phase = RtlPhase::Return {
                            to: Vector3::new(home.x, home.y, to.z),
                        };
                        continue;
                    }
                    return stop_at(cfg, to, None);
                }
                RtlPhase::Return { to } => {
                    let d = inp.pos_enu_m - to;
                    if (d.x * d.x + d.y * d.y).sqrt() < cfg.accept_radius_m
                        && inp.vel_enu_m_s.norm() < 0.5
                    {
                        self.phase = RtlPhase::Land;
                        continue;
                    }
                    // The way home is a straight leg at the return altitude.
                    let mut t = stop_at(cfg, to, None);
                    t.follow_leg = true;
                    return t;
                }
                RtlPhase::Land => {
                    if inp.landed {
                        self.phase = RtlPhase::Landed;
                        continue;
                    }
                    return land_target(cfg, home, home.z, None);
                }
                RtlPhase::Landed => return land_target(cfg, home, home.z, None),
            }
        }
    }

    /// Landed at home.
    pub fn done(&self) -> bool {
        self.phase == RtlPhase::Landed
    }
}
