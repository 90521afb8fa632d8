//! Entering the mode the commander's new state needs, and what arming starts.

use super::config::VehicleConfig;
use super::{Home, MissionState, Note, Vehicle};
use crate::core::commander::{Event, State};
use crate::core::modes::{self, Activity};
use crate::core::nav::NavInput;
use crate::core::notice::Severity;
use crate::core::planner::{Planner, Target};
use nalgebra::Vector3;
use quad_model::{ix, State12};

impl Vehicle {
    /// The mode of the commander's state now.
    pub(super) fn enter_mode(
        &mut self,
        cfg: &VehicleConfig,
        inp: &NavInput,
        ev: Event,
        from_ground: bool,
    ) -> Activity {
        // Home as it is now (just moved if this event armed).
        let home = self.home.map(|h| h.enu_m).unwrap_or(inp.pos_enu_m);
        match self.state {
            State::Disarmed | State::ArmedOnGround => Activity::Idle,
            State::Landed => {
                self.touchdown_s = Some(self.now_s);
                match &self.activity {
                    Activity::Mission(_) | Activity::Rtl(..) | Activity::Land(_) => {
                        self.activity.clone()
                    }
                    _ => Activity::Land(modes::land::Land::enter(inp.pos_enu_m)),
                }
            }
            State::Takeoff => {
                let alt = match ev {
                    Event::Takeoff => self.pending_takeoff_alt.take(),
                    _ => None,
                }
                .unwrap_or(cfg.nav.takeoff_alt_m);
                let xy = if from_ground {
                    inp.pos_enu_m
                } else {
                    self.hold_here().pos_enu_m
                };
                Activity::Takeoff(modes::takeoff::Takeoff::enter(&cfg.nav, xy, home.z, alt))
            }
            State::Hold => {
                let target = match ev {
                    Event::Reposition => self
                        .pending_reposition
                        .take()
                        .unwrap_or_else(|| self.hold_here()),
                    Event::TakeoffDone => match &self.activity {
                        Activity::Takeoff(t) => t.target(),
                        _ => self.hold_here(),
                    },
                    _ => self.hold_here(),
                };
                Activity::Hold(modes::hold::Hold::enter(target))
            }
            State::Mission => {
                let start = if self.mission_state == MissionState::Complete {
                    0
                } else {
                    self.mission_current as usize
                };
                self.mission_state = MissionState::Active;
                self.notes.push(Note::CurrentChanged);
                Activity::Mission(modes::mission::Mission::enter(self.mission.len(), start))
            }
            State::Rtl => Activity::Rtl(self.enter_return(&cfg.nav, inp)),
            State::Land => Activity::Land(modes::land::Land::enter(inp.pos_enu_m)),
            State::Offboard => Activity::Offboard(modes::offboard::Offboard::enter(inp, home.z)),
            State::Posctl => Activity::Posctl(modes::posctl::Posctl::enter(inp, home.z)),
            State::Altctl => Activity::Altctl(modes::altctl::Altctl::enter(inp, home.z)),
            State::Orbit => {
                let req = self.pending_orbit.take().unwrap_or_default();
                let (here, yaw) = match self.planner {
                    Some(p) => (p.pos_enu_m, p.yaw_rad),
                    None => (inp.pos_enu_m, self.x.map(|x| x[ix::YAW]).unwrap_or(0.0)),
                };
                Activity::Orbit(modes::orbit::Orbit::enter(&req, here, yaw, cfg))
            }
            State::FollowTarget => {
                Activity::FollowTarget(modes::follow_target::FollowTarget::enter())
            }
        }
    }

    /// Arming: home is where we arm; the reference and the controller start from here.
    pub(super) fn on_armed(&mut self, inp: &NavInput) {
        let x = self.x.unwrap_or_else(State12::zeros);
        // Arming needs home (pre-arm), and home needs the anchored frame.
        if let Some(origin) = self.origin {
            self.home = Some(Home::at(&origin, inp.pos_enu_m, x[ix::YAW]));
        }
        self.planner = Some(Planner::at_rest(inp.pos_enu_m, x[ix::YAW]));
        self.rearm_controller(&x);
        self.touchdown_s = None;
        self.speed_override = None;
        self.note(Severity::Info, "armed".into());
    }

    /// Where a hold starts: the reference's braking point (the estimate before any reference).
    pub(super) fn hold_here(&self) -> Target {
        let p = self.planner.unwrap_or_else(|| {
            let x = self.x.unwrap_or_else(State12::zeros);
            Planner::at_rest(Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]), x[ix::YAW])
        });
        modes::hold::Hold::braking_point(&self.cfg().nav, &p)
    }
}
