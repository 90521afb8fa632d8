//! Mission (PX4 AUTO_MISSION): the executor (`core/mission/exec.rs`) flies the items; this mode
//! turns its progress into notes (MISSION_ITEM_REACHED, MISSION_CURRENT) and, at the end, the
//! commander's event.

use super::{Ctx, ModeOut};
use crate::core::commander::{Event, State};
use crate::core::mission::exec::{Finish, MissionExec};
use crate::core::notice::{Notice, Severity};
use crate::core::vehicle::Note;

/// Flying the stored mission.
#[derive(Clone, Debug, PartialEq)]
pub struct Mission {
    exec: MissionExec,
}

impl Mission {
    /// Start a mission of `n_items` at item `start`.
    pub fn enter(n_items: usize, start: usize) -> Self {
        Self {
            exec: MissionExec::new(n_items, start),
        }
    }

    /// The current item's seq.
    pub fn current(&self) -> usize {
        self.exec.current()
    }

    /// Landing (a LAND item, or the RETURN_TO_LAUNCH item's descent).
    pub fn is_landing(&self) -> bool {
        self.exec.is_landing()
    }

    /// The reference passed the first target (a fly-through point).
    pub fn on_ref_passed(&mut self) {
        self.exec.on_ref_passed();
    }

    /// One step of the executor; the items reached, the current item and the end as notes and
    /// events (the end only while the commander is in MISSION).
    pub fn step(&mut self, ctx: &Ctx) -> ModeOut {
        let mut out = ModeOut::default();
        let before = self.exec.current();
        self.exec.step(
            &ctx.cfg.nav,
            &ctx.frame,
            ctx.mission,
            &ctx.inp,
            &mut out.targets,
        );
        out.notes
            .extend(self.exec.take_reached().into_iter().map(Note::ItemReached));
        if self.exec.current() != before {
            out.notes.push(Note::CurrentChanged);
        }
        let (text, ev) = match self.exec.finished() {
            _ if ctx.state != State::Mission => return out,
            Some(Finish::Hold) => ("mission complete", Event::MissionDoneInAir),
            Some(Finish::Landed) => ("mission complete, landed", Event::TouchedDown),
            None => return out,
        };
        out.mission_complete = true;
        out.notes
            .push(Note::Text(Notice::new(Severity::Info, text)));
        out.with_event(ev)
    }
}
