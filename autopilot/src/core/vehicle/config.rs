//! Everything the vehicle and its modes read from the parameter table, read in one place.
//!
//! [`VehicleConfig::from_params`] takes the vehicle's part of the table's typed configuration
//! (`params::Config`, where every name, sentinel and unit is resolved); the modes get the struct
//! in their context. No parameter is named here.

use crate::control::nmpc::ControllerKind;
use crate::core::commander::{GcsLossAction, ManualLossAction, OffboardLossAction};
use crate::core::geofence;
use crate::core::mission::ValidationLimits;
use crate::core::modes::follow_target::FollowConfig;
use crate::core::nav::NavConfig;
use crate::core::sticks::StickConfig;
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
    /// Stick shaping and loss (`MAN_DEADZONE`, expos, `MPC_VEL_MANUAL`, `COM_RC_LOSS_T`...).
    pub sticks: StickConfig,
    /// `NAV_RCL_ACT`.
    pub manual_loss_action: ManualLossAction,
    /// `MC_ORBIT_RAD_MAX`, m.
    pub orbit_radius_max_m: f64,
    /// `FLW_TGT_*`.
    pub follow: FollowConfig,
}

impl VehicleConfig {
    /// The vehicle's view of the table's typed configuration ([`ParamTable::config`], built
    /// once per accepted change); `speed_override_m_s` (DO_CHANGE_SPEED) replaces `MPC_XY_CRUISE`.
    pub fn from_params(p: &ParamTable, speed_override_m_s: Option<f64>) -> Self {
        let c = p.config();
        let mut nav = c.nav;
        if let Some(v) = speed_override_m_s {
            // Within MPC_XY_VEL_MAX, as PX4 (the navigator's cruise speed is constrained by it).
            nav.limits.speed_xy_m_s = v.min(nav.offboard_limits.speed_xy_m_s);
        }
        Self {
            nav,
            offboard_loss_t_s: c.failsafe.offboard_loss_timeout_s,
            offboard_loss_action: c.failsafe.offboard_loss_action,
            gcs_loss_action: c.failsafe.gcs_loss_action,
            disarm_land_delay_s: c.commander.disarm_after_land_s,
            mission_limits: c.mission,
            geofence_limits: c.geofence.limits,
            geofence_action: c.geofence.action,
            nonlinear: c.controller.kind == ControllerKind::Nonlinear,
            sticks: c.modes.sticks,
            manual_loss_action: c.modes.manual_loss_action,
            orbit_radius_max_m: c.modes.orbit_radius_max_m,
            follow: c.modes.follow,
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
        assert_eq!(c.nav, p.config().nav);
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
