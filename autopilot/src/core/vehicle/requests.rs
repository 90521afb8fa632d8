//! Ground-station requests (commands and mode changes, already typed and in SI units): each one
//! becomes commander events, with the refusal reason the COMMAND_ACK and STATUSTEXT carry.

use super::{MissionState, Vehicle};
use crate::core::commander::{self, Denied, Event, NavMode, State};
use crate::core::geo::{yaw_enu_from_heading, GeoPoint};
use crate::core::nav::stop_at;

/// Requests from ground stations, already typed and in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// Arm.
    Arm,
    /// Disarm (force in the air).
    Disarm {
        /// Force.
        force: bool,
    },
    /// Take off to an altitude above home (None: MIS_TAKEOFF_ALT).
    Takeoff {
        /// Altitude above home, m.
        rel_alt_m: Option<f64>,
    },
    /// Change mode.
    SetMode(NavMode),
    /// Start the mission at an item (None: current).
    MissionStart {
        /// First item.
        first: Option<u16>,
    },
    /// Go to a point and hold (None lat/lon: keep; None alt: keep).
    Reposition {
        /// Latitude, deg.
        lat_deg: Option<f64>,
        /// Longitude, deg.
        lon_deg: Option<f64>,
        /// Altitude AMSL, m.
        alt_amsl_m: Option<f64>,
        /// Heading, rad (None: keep).
        heading_rad: Option<f64>,
    },
    /// New cruise speed (None: default).
    ChangeSpeed {
        /// m/s.
        speed_m_s: Option<f64>,
    },
    /// DO_ORBIT (None fields: unchanged, or PX4's defaults when not orbiting yet).
    Orbit(crate::core::modes::orbit::OrbitRequest),
}

impl Vehicle {
    /// A ground-station request. Idempotent where the state already matches.
    pub fn request(&mut self, r: Request) -> Result<(), Denied> {
        match r {
            Request::Arm => match self.failure_arm_check().filter(|_| !self.armed()) {
                Some(why) => Err(Denied::PreArm(why)),
                None => self.apply(Event::Arm),
            },
            Request::Disarm { force } => self.apply(Event::Disarm { force }),
            Request::Takeoff { rel_alt_m } => {
                if self.state == State::Takeoff && rel_alt_m.is_none() {
                    return Ok(()); // resend of the same takeoff
                }
                self.pending_takeoff_alt = rel_alt_m;
                self.apply(Event::Takeoff)
            }
            Request::SetMode(m) => {
                if m == self.mode && self.state.armed() {
                    return Ok(());
                }
                if m == NavMode::Takeoff {
                    self.pending_takeoff_alt = None;
                    return self.apply(Event::Takeoff).or_else(|e| match self.state {
                        State::Disarmed => self.apply(Event::SetMode(m)),
                        _ => Err(e),
                    });
                }
                self.apply(Event::SetMode(m))
            }
            Request::MissionStart { first } => {
                if let Some(f) = first {
                    if (f as usize) < self.mission.len() {
                        self.mission_current = f;
                        if self.mission_state != MissionState::Active {
                            self.mission_state = MissionState::NotStarted;
                        }
                    }
                }
                if self.state == State::Mission {
                    return Ok(());
                }
                if !self.armed() {
                    // MISSION_START while disarmed selects the mission; arming starts it.
                    return self.apply(Event::SetMode(NavMode::Mission));
                }
                self.apply(Event::SetMode(NavMode::Mission))
            }
            Request::Reposition {
                lat_deg,
                lon_deg,
                alt_amsl_m,
                heading_rad,
            } => self.reposition([lat_deg, lon_deg, alt_amsl_m], heading_rad),
            Request::ChangeSpeed { speed_m_s } => {
                self.speed_override = speed_m_s;
                Ok(())
            }
            Request::Orbit(req) => self.orbit(req),
        }
    }

    /// DO_REPOSITION to `[lat deg, lon deg, alt AMSL m]` (None: keep the hold point's). Refused
    /// for the commander's reason first (not flying), then beyond `MIS_DIST_MAX` from home.
    fn reposition(&mut self, at: [Option<f64>; 3], heading_rad: Option<f64>) -> Result<(), Denied> {
        // The commander's check is pure: ask it before anything else.
        commander::transition(self.state, self.mode, Event::Reposition, &self.ctx())?;
        let cfg = self.cfg();
        // Flying, so home and its frame exist.
        let Some(origin) = self.home.map(|h| h.origin) else {
            return Err(Denied::OutOfRange {
                what: "reposition",
                why: "no home yet".into(),
            });
        };
        let cur = origin.to_geo(&self.hold_here().pos_enu_m);
        let g = GeoPoint {
            lat_deg: at[0].unwrap_or(cur.lat_deg),
            lon_deg: at[1].unwrap_or(cur.lon_deg),
            alt_amsl_m: at[2].unwrap_or(cur.alt_amsl_m),
        };
        let mut to = origin.to_enu(&g);
        if let Some(h) = self.home {
            to.z = to.z.max(h.enu_m.z + 0.5);
            let d = to - h.enu_m;
            let dist_m = (d.x * d.x + d.y * d.y).sqrt();
            let max_m = cfg.mission_limits.max_dist_m;
            if dist_m > max_m {
                return Err(Denied::OutOfRange {
                    what: "reposition",
                    why: format!("{dist_m:.0} m from home, more than MIS_DIST_MAX ({max_m:.0} m)"),
                });
            }
        }
        self.pending_reposition =
            Some(stop_at(&cfg.nav, to, heading_rad.map(yaw_enu_from_heading)));
        let r = self.apply(Event::Reposition);
        self.pending_reposition = None;
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::modes::test_ctx::ORIGIN;
    use crate::params::ParamTable;
    use quad_model::State12;

    /// A vehicle that has seen the plant once (home set, armable), disarmed.
    fn vehicle() -> Vehicle {
        let mut p = ParamTable::new();
        p.set("MPC_SOLVE_FRAC", 0.0, false).unwrap();
        let mut v = Vehicle::new(p, ORIGIN);
        v.on_state(crate::core::time::VehicleTime::ZERO, State12::zeros());
        v
    }

    /// Metres north of home as a reposition.
    fn north(m: f64) -> Request {
        let g = crate::core::geo::LocalOrigin(ORIGIN).to_geo(&nalgebra::Vector3::new(0.0, m, 5.0));
        Request::Reposition {
            lat_deg: Some(g.lat_deg),
            lon_deg: Some(g.lon_deg),
            alt_amsl_m: Some(g.alt_amsl_m),
            heading_rad: None,
        }
    }

    /// Every refusal of a request names its own cause (the COMMAND_ACK's STATUSTEXT).
    #[test]
    fn refusals_name_their_cause() {
        let far = 3000.0; // MIS_DIST_MAX is less
        fn on_ground() -> Vehicle {
            let mut v = vehicle();
            v.request(Request::Arm).unwrap();
            v
        }
        fn in_air() -> Vehicle {
            let mut v = on_ground();
            v.request(Request::Takeoff { rel_alt_m: None }).unwrap();
            v
        }
        fn unseen() -> Vehicle {
            Vehicle::new(ParamTable::new(), ORIGIN)
        }
        let disarmed = vehicle;
        // (vehicle, request, refusal, message)
        type Row = (fn() -> Vehicle, Request, Denied, &'static str);
        let rows: Vec<Row> = vec![
            (
                unseen,
                Request::Arm,
                Denied::PreArm(String::new()),
                "arming refused",
            ),
            (
                disarmed,
                Request::Takeoff { rel_alt_m: None },
                Denied::NotArmed("takeoff"),
                "takeoff refused: not armed",
            ),
            (
                disarmed,
                Request::SetMode(NavMode::Rtl),
                Denied::NotArmed("mode change"),
                "not armed",
            ),
            (
                disarmed,
                Request::SetMode(NavMode::Mission),
                Denied::NoMission,
                "no mission uploaded",
            ),
            (
                disarmed,
                north(10.0),
                Denied::NotArmed("reposition"),
                "reposition refused: not armed",
            ),
            (
                disarmed,
                north(far),
                Denied::NotArmed("reposition"),
                "reposition refused: not armed",
            ),
            (
                on_ground,
                north(10.0),
                Denied::OnGround("reposition"),
                "reposition refused: vehicle on the ground",
            ),
            (
                on_ground,
                north(far),
                Denied::OnGround("reposition"),
                "reposition refused: vehicle on the ground",
            ),
            (
                on_ground,
                Request::SetMode(NavMode::Rtl),
                Denied::OnGround("return to launch"),
                "on the ground",
            ),
            (
                on_ground,
                Request::SetMode(NavMode::Offboard),
                Denied::NoOffboardSignal("offboard"),
                "no offboard setpoint stream",
            ),
            (
                in_air,
                north(far),
                Denied::OutOfRange {
                    what: "reposition",
                    why: String::new(),
                },
                "reposition refused: 3000 m from home, more than MIS_DIST_MAX",
            ),
            (
                in_air,
                Request::Disarm { force: false },
                Denied::InAir,
                "disarm refused: vehicle in the air",
            ),
        ];
        for (make, req, want, text) in rows {
            let mut v = make();
            let err = v.request(req).expect_err(text);
            assert_eq!(
                std::mem::discriminant(&err),
                std::mem::discriminant(&want),
                "{req:?}: {err}"
            );
            if !matches!(want, Denied::PreArm(_) | Denied::OutOfRange { .. }) {
                assert_eq!(err, want, "{req:?}");
            }
            assert!(err.to_string().contains(text), "{req:?}: {err}");
        }
    }

    /// A reposition within MIS_DIST_MAX in the air is a hold at the point.
    #[test]
    fn a_reposition_in_range_holds_at_the_point() {
        let mut v = vehicle();
        v.request(Request::Arm).unwrap();
        v.request(Request::Takeoff { rel_alt_m: None }).unwrap();
        v.request(north(100.0)).unwrap();
        assert_eq!((v.state(), v.mode()), (State::Hold, NavMode::Hold));
    }
}
