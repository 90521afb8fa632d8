//! Everything the vehicle and its modes read from the parameter table, read in one place.
//!
//! [`VehicleConfig::from_params`] is the only function of the vehicle that names a parameter; the
//! modes get the struct in their context. (When `params/` builds typed configuration itself, this
//! function is where it plugs in.)

use crate::core::commander::{GcsLossAction, OffboardLossAction};
use crate::core::geofence;
use crate::core::mission::ValidationLimits;
use crate::core::nav::NavConfig;
use crate::core::planner::Limits;
use crate::params::ParamTable;

/// The vehicle's settings, from parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleConfig {
    /// Navigation: reference limits, acceptance radius, takeoff / return altitudes, land speed.
    pub nav: NavConfig,
    /// `COM_OF_LOSS_T`: an offboard setpoint older than this is lost, s.
    pub offboard_loss_t_s: f64,
    /// `COM_OBL_RC_ACT`: what to do when the offboard stream is lost.
    pub offboard_loss_action: OffboardLossAction,
    /// `NAV_DLL_ACT`: what to do when the ground station is lost during a mission.
    pub gcs_loss_action: GcsLossAction,
    /// `COM_DISARM_LAND`: disarm this long after touchdown, s.
    pub disarm_land_delay_s: f64,
    /// `MIS_DIST_MAX` / `MIS_ALT_MAX`: how far from home missions and repositions may go.
    pub mission_limits: ValidationLimits,
    /// `GF_MAX_HOR_DIST` / `GF_MAX_VER_DIST`.
    pub geofence_limits: geofence::SimpleLimits,
    /// `GF_ACTION`.
    pub geofence_action: geofence::Action,
    /// `MPC_CONTROLLER` 1: the nonlinear MPC flies (else the linear one).
    pub nonlinear: bool,
}

impl VehicleConfig {
    /// From the table; `speed_override_m_s` (DO_CHANGE_SPEED) replaces `MPC_XY_CRUISE`.
    pub fn from_params(p: &ParamTable, speed_override_m_s: Option<f64>) -> Self {
        Self {
            nav: NavConfig {
                limits: Limits {
                    speed_xy_m_s: speed_override_m_s.unwrap_or(p.get("MPC_XY_CRUISE")),
                    speed_up_m_s: p.get("MPC_Z_VEL_UP"),
                    speed_down_m_s: p.get("MPC_Z_VEL_DN"),
                    accel_m_s2: p.get("MPC_ACC_MAX"),
                    yaw_rate_rad_s: p.get("MPC_YAW_RATE").to_radians(),
                },
                accept_radius_m: p.get("NAV_ACC_RAD"),
                takeoff_alt_m: p.get("MIS_TAKEOFF_ALT"),
                rtl_alt_m: p.get("RTL_RETURN_ALT"),
                land_speed_m_s: p.get("MPC_LAND_SPEED"),
            },
            offboard_loss_t_s: p.get("COM_OF_LOSS_T"),
            offboard_loss_action: OffboardLossAction::from_param(p.get("COM_OBL_RC_ACT")),
            gcs_loss_action: GcsLossAction::from_param(p.get("NAV_DLL_ACT")),
            disarm_land_delay_s: p.get("COM_DISARM_LAND"),
            mission_limits: ValidationLimits {
                max_dist_m: p.get("MIS_DIST_MAX"),
                max_alt_m: p.get("MIS_ALT_MAX"),
            },
            geofence_limits: geofence::SimpleLimits::from_params(
                p.get("GF_MAX_HOR_DIST"),
                p.get("GF_MAX_VER_DIST"),
            ),
            geofence_action: geofence::Action::from_param(p.get("GF_ACTION")),
            nonlinear: p.get("MPC_CONTROLLER") as i64 == 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every name above exists in the table (a typo would panic here, not in flight), and the
    /// speed override replaces the cruise speed only.
    #[test]
    fn defaults_read_and_override_cruise_speed() {
        let p = ParamTable::new();
        let c = VehicleConfig::from_params(&p, None);
        assert_eq!(c.nav.limits.speed_xy_m_s, p.get("MPC_XY_CRUISE"));
        let o = VehicleConfig::from_params(&p, Some(1.25));
        assert_eq!(o.nav.limits.speed_xy_m_s, 1.25);
        assert_eq!(o.nav.limits.speed_up_m_s, c.nav.limits.speed_up_m_s);
    }

    /// Sentinel and enum parameters become typed values here.
    #[test]
    fn enums_and_sentinels_are_typed() {
        let mut p = ParamTable::new();
        p.set("COM_OBL_RC_ACT", 4.0, false).unwrap();
        p.set("NAV_DLL_ACT", 0.0, false).unwrap();
        p.set("GF_MAX_HOR_DIST", 0.0, false).unwrap();
        p.set("GF_ACTION", 5.0, false).unwrap();
        p.set("MPC_CONTROLLER", 1.0, false).unwrap();
        let c = VehicleConfig::from_params(&p, None);
        assert_eq!(c.offboard_loss_action, OffboardLossAction::Land);
        assert_eq!(c.gcs_loss_action, GcsLossAction::Continue);
        assert_eq!(c.geofence_limits.max_hor_m, None);
        assert_eq!(c.geofence_action, geofence::Action::Land);
        assert!(c.nonlinear);
    }
}
