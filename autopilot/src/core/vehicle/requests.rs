//! Ground-station requests (commands and mode changes, already typed and in SI units): each one
//! becomes commander events, with the refusal reason the COMMAND_ACK and STATUSTEXT carry.

use super::{MissionState, Vehicle};
use crate::core::commander::{Denied, Event, NavMode, State};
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
}

impl Vehicle {
    /// A ground-station request. Idempotent where the state already matches.
    pub fn request(&mut self, r: Request) -> Result<(), Denied> {
        match r {
            Request::Arm => self.apply(Event::Arm),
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
            } => {
                let cfg = self.cfg();
                let here = self.hold_here().pos_enu_m;
                let cur = self.origin.to_geo(&here);
                let g = GeoPoint {
                    lat_deg: lat_deg.unwrap_or(cur.lat_deg),
                    lon_deg: lon_deg.unwrap_or(cur.lon_deg),
                    alt_amsl_m: alt_amsl_m.unwrap_or(cur.alt_amsl_m),
                };
                let mut to = self.origin.to_enu(&g);
                if let Some(h) = self.home {
                    to.z = to.z.max(h.enu_m.z + 0.5);
                    let d = to - h.enu_m;
                    if (d.x * d.x + d.y * d.y).sqrt() > cfg.mission_limits.max_dist_m {
                        return Err(Denied::OnGround("reposition beyond MIS_DIST_MAX"));
                    }
                }
                self.pending_reposition =
                    Some(stop_at(&cfg.nav, to, heading_rad.map(yaw_enu_from_heading)));
                let r = self.apply(Event::Reposition);
                self.pending_reposition = None;
                r
            }
            Request::ChangeSpeed { speed_m_s } => {
                self.speed_override = speed_m_s;
                Ok(())
            }
        }
    }
}
