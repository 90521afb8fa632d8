//! The vehicle's geofence and rally points: storing them, the arming check, the breach check of
//! every step in the air with `GF_ACTION`, and where a return goes.

use super::Vehicle;
use crate::core::commander::{Event, NavMode, State};
use crate::core::geofence::{self, Action, Fence, Stored};
use crate::core::mission::item::ItemPos;
use crate::core::mission::ItemError;
use crate::core::modes::hold::Hold;
use crate::core::modes::rtl::Return;
use crate::core::modes::Activity;
use crate::core::nav::{NavConfig, NavInput};
use crate::core::notice::Severity;
use nalgebra::Vector3;
use quad_model::ix;

impl Vehicle {
    /// The stored geofence.
    pub fn fence(&self) -> &Stored<Fence> {
        &self.fence
    }

    /// The stored rally points.
    pub fn rally(&self) -> &Stored<Vec<ItemPos>> {
        &self.rally
    }

    /// Validate and store a geofence (nothing changes on refusal). Allowed in flight, as in
    /// PX4: the new fence is checked from the next step, and a breach of it fires `GF_ACTION`.
    pub fn store_fence(
        &mut self,
        raw: Vec<crate::core::mission::RawItem>,
    ) -> Result<(), ItemError> {
        let f = geofence::validate_fence(&raw)?;
        self.fence.replace(raw, f);
        self.fence_monitor = geofence::Monitor::default();
        Ok(())
    }

    /// Validate and store rally points (nothing changes on refusal).
    pub fn store_rally(
        &mut self,
        raw: Vec<crate::core::mission::RawItem>,
    ) -> Result<(), ItemError> {
        let r = geofence::validate_rally(&raw)?;
        self.rally.replace(raw, r);
        Ok(())
    }

    /// Remove the geofence.
    pub fn clear_fence(&mut self) {
        self.fence.clear();
        self.fence_monitor = geofence::Monitor::default();
    }

    /// Remove the rally points.
    pub fn clear_rally(&mut self) {
        self.rally.clear();
    }

    /// PX4 refuses to arm outside an inclusion fence (or inside an exclusion zone) unless
    /// `GF_ACTION` is 0: the breach, if so.
    pub(super) fn geofence_arm_check(&self) -> Option<String> {
        let action = self.cfg().geofence_action;
        let x = self.x.as_ref()?;
        if action == Action::None {
            return None;
        }
        let pos = Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]);
        geofence::zone_breach(self.fence.get(), &self.origin, &pos).map(|b| b.to_string())
    }

    /// The breach check of every navigation step in the air, and `GF_ACTION` when a breach
    /// starts (once per breach: flying back inside re-arms it).
    pub(super) fn check_geofence(&mut self, inp: &NavInput) {
        let in_air = matches!(
            self.state,
            State::Takeoff
                | State::Hold
                | State::Mission
                | State::Rtl
                | State::Land
                | State::Offboard
                | State::Posctl
                | State::Altctl
                | State::Orbit
                | State::FollowTarget
        );
        let cfg = self.cfg();
        let breach = if in_air {
            geofence::check(
                self.fence.get(),
                &cfg.geofence_limits,
                &self.origin,
                &inp.pos_enu_m,
                &inp.home_enu_m,
            )
        } else {
            None
        };
        let Some(b) = self.fence_monitor.update(self.now_s, breach) else {
            return;
        };
        let action = cfg.geofence_action;
        // Already on the way to safety (return or land): a hold or return would not be safer.
        let safe_already = matches!(self.state, State::Rtl | State::Land);
        let ev = match action {
            Action::None => return,
            Action::Warning => None,
            Action::Hold if self.state == State::Hold => {
                // A hold target beyond the fence (a reposition): stop where we are instead.
                self.activity = Activity::Hold(Hold::enter(self.hold_here()));
                None
            }
            Action::Hold if !safe_already => Some(Event::SetMode(NavMode::Hold)),
            Action::Return if !safe_already => Some(Event::SetMode(NavMode::Rtl)),
            Action::Land if self.state != State::Land => Some(Event::SetMode(NavMode::Land)),
            Action::Terminate => Some(Event::Disarm { force: true }),
            _ => None,
        };
        self.note(
            Severity::Critical,
            format!("geofence breached: {b}; GF_ACTION {action:?}"),
        );
        self.apply_all(ev.into_iter().collect());
    }

    /// Where RTL goes (PX4 `RTL_TYPE` 0): the closest of home and the rally points, at home's
    /// ground level; the rally index, None for home.
    fn rtl_destination(&self, inp: &NavInput) -> (Vector3<f64>, Option<usize>) {
        let home_geo = self.home.map(|h| h.geo).unwrap_or(self.origin.0);
        let pts: Vec<Vector3<f64>> = self
            .rally
            .get()
            .iter()
            .map(|p| self.origin.to_enu(&p.to_geo(&home_geo)))
            .collect();
        let (mut to, i) = geofence::rtl_destination(&inp.pos_enu_m, &inp.home_enu_m, &pts);
        to.z = inp.home_enu_m.z;
        (to, i)
    }

    /// Enter the return mode towards its destination (telling the ground stations a rally
    /// point was chosen).
    pub(super) fn enter_return(&mut self, cfg: &NavConfig, inp: &NavInput) -> Return {
        let (to, rally) = self.rtl_destination(inp);
        if let Some(i) = rally {
            let d = to - inp.pos_enu_m;
            self.note(
                Severity::Info,
                format!(
                    "returning to rally point {i} ({:.0} m), the closest safe point",
                    (d.x * d.x + d.y * d.y).sqrt()
                ),
            );
        }
        Return::enter(cfg, inp, to)
    }
}
