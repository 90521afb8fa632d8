//! The stored mission as the vehicle sees it: validation against home and `MIS_DIST_MAX` /
//! `MIS_ALT_MAX`, upload and clear in flight, MISSION_SET_CURRENT.

use super::{Note, Vehicle};
use crate::core::commander::{Event, State};
use crate::core::mission::{self, ItemError, RawItem, ValidationLimits};
use crate::core::modes::mission::Mission;
use crate::core::modes::Activity;
use crate::core::notice::Severity;

/// The mission's state as MISSION_CURRENT reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionState {
    /// No mission stored.
    NoMission,
    /// Stored, not started.
    NotStarted,
    /// Flying it.
    Active,
    /// Left mission mode before the end.
    Paused,
    /// Done.
    Complete,
}

impl Vehicle {
    /// Validate and store a mission (nothing changes on refusal). An empty one clears, exactly
    /// as [`Vehicle::clear_mission`] (MISSION_COUNT 0 and MISSION_CLEAR_ALL alike, as in PX4).
    pub fn store_mission(&mut self, raw: Vec<RawItem>) -> Result<(), ItemError> {
        if raw.is_empty() {
            self.clear_mission();
            return Ok(());
        }
        let items = mission::validate(
            &raw,
            self.home.as_ref().map(|h| &h.geo),
            &self.validation_limits(),
        )?;
        self.mission.replace(raw, items);
        self.mission_current = 0;
        self.mission_state = if self.mission.is_empty() {
            MissionState::NoMission
        } else {
            MissionState::NotStarted
        };
        if self.state == State::Mission {
            // A new mission in flight: restart it from the first item.
            self.activity = Activity::Mission(Mission::enter(self.mission.len(), 0));
            self.mission_state = MissionState::Active;
        }
        self.notes.push(Note::CurrentChanged);
        Ok(())
    }

    /// Validation limits from parameters.
    pub fn validation_limits(&self) -> ValidationLimits {
        self.cfg().mission_limits
    }

    /// Check one item on arrival.
    pub fn check_item(&self, raw: &RawItem) -> Result<(), ItemError> {
        mission::validate_one(
            raw,
            self.home.as_ref().map(|h| &h.geo),
            &self.validation_limits(),
        )
        .map(|_| ())
    }

    /// Remove the mission. In flight, as PX4 does (its mission manager accepts the clear at any
    /// time and the navigator, left without a mission, loiters): a vehicle flying the mission
    /// holds where it is.
    pub fn clear_mission(&mut self) {
        self.mission.clear();
        self.mission_current = 0;
        self.mission_state = MissionState::NoMission;
        self.notes.push(Note::CurrentChanged);
        if self.state == State::Mission {
            if let Err(e) = self.apply(Event::MissionDoneInAir) {
                self.note(Severity::Warning, e.to_string());
            }
            self.note(
                Severity::Warning,
                "mission cleared in flight: holding position".into(),
            );
        }
    }

    /// MISSION_SET_CURRENT.
    pub fn set_current(&mut self, seq: u16) -> bool {
        if (seq as usize) >= self.mission.len() {
            return false;
        }
        self.mission_current = seq;
        if let Activity::Mission(_) = self.activity {
            self.activity = Activity::Mission(Mission::enter(self.mission.len(), seq as usize));
        } else if self.mission_state == MissionState::Complete {
            self.mission_state = MissionState::NotStarted;
        }
        self.notes.push(Note::CurrentChanged);
        true
    }
}
