//! The pilot's and the ground station's live inputs besides offboard: the sticks
//! (MANUAL_CONTROL), the follow-me target (FOLLOW_TARGET) and orbit commands (DO_ORBIT), and
//! what telemetry reports of the orbit (ORBIT_EXECUTION_STATUS).

use super::Vehicle;
use crate::core::commander::{self, Denied, Event, NavMode, State};
use crate::core::geo::GeoPoint;
use crate::core::modes::follow_target::TargetFix;
use crate::core::modes::orbit::{OrbitRequest, YawBehaviour};
use crate::core::modes::Activity;
use crate::core::sticks::Sticks;

/// What ORBIT_EXECUTION_STATUS reports while orbiting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitStatus {
    /// Radius, m, positive clockwise (MAVLink's sign).
    pub radius_m: f64,
    /// Centre, with the orbit's altitude (AMSL).
    pub centre: GeoPoint,
    /// Yaw behaviour.
    pub yaw: YawBehaviour,
}

impl Vehicle {
    /// MANUAL_CONTROL's sticks (already normalised at the boundary). False when `COM_RC_IN_MODE`
    /// does not take joystick input (0 RC only, 4 disabled).
    pub fn manual_control(&mut self, s: Sticks) -> bool {
        if !self.cfg().sticks.accept_mavlink {
            return false;
        }
        self.sticks.accept(s, self.now_s);
        true
    }

    /// The sticks if fresh (`COM_RC_LOSS_T`) and taken (`COM_RC_IN_MODE`).
    pub(super) fn fresh_sticks(&self) -> Option<Sticks> {
        let c = self.cfg().sticks;
        if !c.accept_mavlink {
            return None;
        }
        self.sticks.fresh(self.now_s, c.loss_t_s)
    }

    /// A FOLLOW_TARGET position (local ENU, already converted at the boundary) and velocity.
    pub fn follow_target(
        &mut self,
        pos_enu_m: nalgebra::Vector3<f64>,
        vel_enu_m_s: Option<nalgebra::Vector3<f64>>,
    ) {
        self.follow_fix = Some(TargetFix {
            pos_enu_m,
            vel_enu_m_s,
            at_s: self.now_s,
        });
    }

    /// DO_ORBIT: enter the orbit (refused as a mode change would be) or, orbiting, change it.
    pub(super) fn orbit(&mut self, req: OrbitRequest) -> Result<(), Denied> {
        let ev = Event::SetMode(NavMode::Orbit);
        commander::transition(self.state, self.mode, ev, &self.ctx())?;
        if self.state == State::Orbit {
            let cfg = self.cfg();
            let yaw = self.planner.map(|p| p.yaw_rad).unwrap_or(0.0);
            let reference = self.planner;
            if let Activity::Orbit(o) = &mut self.activity {
                o.apply(&req, yaw, &cfg, reference.as_ref());
                return Ok(());
            }
        }
        self.pending_orbit = Some(req);
        let r = self.apply(ev);
        self.pending_orbit = None;
        r
    }

    /// The orbit now, for ORBIT_EXECUTION_STATUS (None when not orbiting).
    pub fn orbit_status(&self) -> Option<OrbitStatus> {
        let Activity::Orbit(o) = &self.activity else {
            return None;
        };
        let c = o.circle();
        Some(OrbitStatus {
            radius_m: c.radius_m * if c.speed_cw_m_s < 0.0 { -1.0 } else { 1.0 },
            centre: self.origin.as_ref()?.to_geo(&c.centre_enu_m),
            yaw: c.yaw,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::modes::test_ctx::ORIGIN;
    use crate::core::time::VehicleTime;
    use crate::core::vehicle::Request;
    use crate::params::ParamTable;
    use nalgebra::Vector3;
    use quad_model::State12;

    fn flying() -> Vehicle {
        let mut p = ParamTable::new();
        p.set("MPC_SOLVE_FRAC", 0.0, false).unwrap();
        let mut v = Vehicle::new(p, ORIGIN);
        v.on_state(VehicleTime::ZERO, State12::zeros());
        v.request(Request::Arm).unwrap();
        v.request(Request::Takeoff { rel_alt_m: None }).unwrap();
        v
    }

    /// No sticks: POSCTL refused as PX4 (no manual control); with sticks accepted; COM_RC_IN_MODE
    /// 4 ignores them.
    #[test]
    fn stick_modes_need_sticks() {
        let mut v = flying();
        assert_eq!(
            v.request(Request::SetMode(NavMode::Posctl)),
            Err(Denied::NoManualControl("position mode"))
        );
        assert!(v.manual_control(Sticks::centred()));
        v.request(Request::SetMode(NavMode::Posctl)).unwrap();
        assert_eq!((v.state(), v.mode()), (State::Posctl, NavMode::Posctl));
        v.params.set("COM_RC_IN_MODE", 4.0, false).unwrap();
        assert!(!v.manual_control(Sticks::centred()));
        assert_eq!(v.fresh_sticks(), None);
    }

    /// DO_ORBIT enters the orbit, a second one changes it, the status reports it.
    #[test]
    fn do_orbit_enters_then_changes_the_orbit() {
        let mut v = flying();
        assert!(v.orbit_status().is_none());
        let req = OrbitRequest {
            radius_m: Some(5.0),
            speed_m_s: Some(1.0),
            centre_xy_m: Some((10.0, 0.0)),
            ..OrbitRequest::default()
        };
        v.request(Request::Orbit(req)).unwrap();
        assert_eq!((v.state(), v.mode()), (State::Orbit, NavMode::Orbit));
        let s = v.orbit_status().unwrap();
        assert_eq!(s.radius_m, 5.0);
        let c = v.origin().expect("anchored").to_enu(&s.centre);
        assert!((c - Vector3::new(10.0, 0.0, c.z)).norm() < 1e-6);
        v.request(Request::Orbit(OrbitRequest {
            radius_m: Some(-3.0),
            ..OrbitRequest::default()
        }))
        .unwrap();
        assert_eq!(v.orbit_status().unwrap().radius_m, -3.0);
        let mut ground = Vehicle::new(ParamTable::new(), ORIGIN);
        ground.on_state(VehicleTime::ZERO, State12::zeros());
        assert_eq!(
            ground.request(Request::Orbit(req)),
            Err(Denied::NotArmed("orbit"))
        );
    }
}
