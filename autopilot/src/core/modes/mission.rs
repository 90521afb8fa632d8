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

#[cfg(test)]
mod tests {
    //! Missions flown with perfect tracking: each step the vehicle is where the first target
    //! is (on the ground below it if the target is below ground).
    use super::*;
    use crate::core::geo::GeoPoint;
    use crate::core::mission::item::{AltRef, ItemPos};
    use crate::core::mission::MissionItem;
    use crate::core::modes::test_ctx::{cfg, ctx, inp, ORIGIN};
    use crate::core::planner::Target;
    use nalgebra::Vector3;

    const DT_S: f64 = 0.25;

    /// `e`, `n` m from home, `up` m above it.
    fn at(e: f64, n: f64, up: f64) -> ItemPos {
        let g = GeoPoint::from_local_enu(&ORIGIN, &Vector3::new(e, n, 0.0));
        ItemPos {
            lat_deg: g.lat_deg,
            lon_deg: g.lon_deg,
            alt_m: up,
            alt_ref: AltRef::RelHome,
        }
    }

    fn wp(e: f64, n: f64, up: f64) -> MissionItem {
        MissionItem::Waypoint {
            pos: at(e, n, up),
            hold_s: 0.0,
            accept_radius_m: None,
            heading_rad: None,
        }
    }

    fn takeoff(e: f64, n: f64, up: f64) -> MissionItem {
        MissionItem::Takeoff {
            pos: at(e, n, up),
            has_latlon: true,
            heading_rad: None,
        }
    }

    /// One step of a run.
    #[derive(Debug)]
    struct Step {
        t_s: f64,
        target: Target,
        out: ModeOut,
    }

    impl Step {
        fn reached(&self) -> impl Iterator<Item = u16> + '_ {
            self.out.notes.iter().filter_map(|n| match n {
                Note::ItemReached(s) => Some(*s),
                _ => None,
            })
        }
    }

    /// Fly `items` from the ground at home until the mission completes (at most `max_s`).
    fn fly(items: &[MissionItem], max_s: f64) -> Vec<Step> {
        let c = cfg();
        let mut m = Mission::enter(items.len(), 0);
        let (mut pos, mut landed) = (Vector3::zeros(), true);
        let mut steps = vec![];
        for i in 0..(max_s / DT_S) as usize {
            let t_s = i as f64 * DT_S;
            let out = m.step(&ctx(&c, inp(t_s, pos, landed), State::Mission, items));
            let target = out.targets[0];
            if target.pass_radius_m.is_some() {
                m.on_ref_passed();
            }
            pos = target.pos_enu_m;
            landed = pos.z <= 0.0;
            pos.z = pos.z.max(0.0);
            let done = out.mission_complete;
            steps.push(Step { t_s, target, out });
            if done {
                break;
            }
        }
        steps
    }

    fn reached(run: &[Step]) -> Vec<u16> {
        run.iter().flat_map(|s| s.reached()).collect()
    }

    /// The first time item `seq` is reached, s.
    fn reached_at(run: &[Step], seq: u16) -> f64 {
        run.iter()
            .find(|s| s.reached().any(|r| r == seq))
            .unwrap_or_else(|| panic!("item {seq} never reached"))
            .t_s
    }

    fn completed(run: &[Step]) -> &ModeOut {
        let last = &run.last().expect("a step").out;
        assert!(last.mission_complete, "mission did not complete");
        last
    }

    /// DO_JUMP: the items between target and jump fly `repeat` more times, then the mission
    /// goes on; each pass over the jump is reported reached.
    #[test]
    fn do_jump_repeats_its_count_then_continues() {
        // (repeat, reached items in order)
        let rows: [(u32, &[u16]); 3] = [
            (0, &[0, 1, 2, 3, 4]),
            (1, &[0, 1, 2, 3, 1, 2, 3, 4]),
            (3, &[0, 1, 2, 3, 1, 2, 3, 1, 2, 3, 1, 2, 3, 4]),
        ];
        for (repeat, want) in rows {
            let items = [
                takeoff(0.0, 0.0, 5.0),
                wp(10.0, 0.0, 5.0),
                wp(10.0, 10.0, 5.0),
                MissionItem::Jump {
                    target_seq: 1,
                    repeat,
                },
                wp(0.0, 0.0, 5.0),
            ];
            let run = fly(&items, 200.0);
            assert_eq!(reached(&run), want, "repeat {repeat}");
            assert_eq!(completed(&run).events, vec![Event::MissionDoneInAir]);
        }
    }

    /// A jump outside the mission (validation refuses it; see `mission::tests`) does not take
    /// the executor out of bounds: it is passed over.
    #[test]
    fn do_jump_outside_the_mission_is_passed_over() {
        let items = [
            takeoff(0.0, 0.0, 5.0),
            MissionItem::Jump {
                target_seq: 9,
                repeat: 2,
            },
            wp(5.0, 0.0, 5.0),
        ];
        assert_eq!(reached(&fly(&items, 60.0)), [0, 1, 2]);
    }

    /// NAV_DELAY: hold where the last item left the vehicle for the time, then go on.
    #[test]
    fn nav_delay_holds_in_place_for_its_time() {
        let items = [
            takeoff(0.0, 0.0, 5.0),
            MissionItem::Delay { time_s: 3.0 },
            wp(10.0, 0.0, 5.0),
        ];
        let run = fly(&items, 60.0);
        let (t0, t1) = (reached_at(&run, 0), reached_at(&run, 1));
        assert!(
            (3.0..3.0 + DT_S + 1e-9).contains(&(t1 - t0)),
            "delay {} s",
            t1 - t0
        );
        for s in run.iter().filter(|s| s.t_s > t0 && s.t_s < t1) {
            assert_eq!(
                s.target.pos_enu_m,
                Vector3::new(0.0, 0.0, 5.0),
                "at {} s",
                s.t_s
            );
        }
        assert_eq!(reached(&run), [0, 1, 2]);
    }

    /// LOITER_TIME: fly to the point, hold there for the time, then continue.
    #[test]
    fn loiter_time_holds_at_its_point_then_continues() {
        let items = [
            takeoff(0.0, 0.0, 5.0),
            MissionItem::LoiterTime {
                pos: at(10.0, 0.0, 5.0),
                time_s: 4.0,
            },
            wp(0.0, 10.0, 5.0),
        ];
        let run = fly(&items, 60.0);
        let point = |s: &Step| (s.target.pos_enu_m - Vector3::new(10.0, 0.0, 5.0)).norm() < 1e-6;
        let arrived = run
            .iter()
            .find(|s| point(s))
            .expect("flies to the point")
            .t_s;
        let left = reached_at(&run, 1);
        assert!(left - arrived >= 4.0, "held {} s", left - arrived);
        assert!(
            left - arrived <= 4.0 + 2.0 * DT_S,
            "held {} s",
            left - arrived
        );
        assert!(run
            .iter()
            .filter(|s| s.t_s >= arrived && s.t_s < left)
            .all(point));
        assert_eq!(reached(&run), [0, 1, 2]);
    }

    /// NAV_TAKEOFF: straight up above where the vehicle is, then (as PX4) on to the item's
    /// lat/lon at the altitude if it is further than NAV_ACC_RAD; MAVSDK's own-position
    /// takeoff, or none given, goes straight on to the next item.
    #[test]
    fn takeoff_climbs_vertically_then_flies_to_its_lat_lon() {
        let no_latlon = MissionItem::Takeoff {
            pos: ItemPos {
                lat_deg: f64::NAN,
                lon_deg: f64::NAN,
                alt_m: 5.0,
                alt_ref: AltRef::RelHome,
            },
            has_latlon: false,
            heading_rad: None,
        };
        // (takeoff item, the point it flies to after the climb, if any)
        let rows = [
            (takeoff(0.0, 0.0, 5.0), None),
            (takeoff(0.3, -0.2, 5.0), None),
            (no_latlon, None),
            (takeoff(20.0, 0.0, 5.0), Some(Vector3::new(20.0, 0.0, 5.0))),
        ];
        for (item, flies_to) in rows {
            let items = [item, MissionItem::Delay { time_s: 1.0 }];
            let run = fly(&items, 60.0);
            let t0 = reached_at(&run, 0);
            let before: Vec<Vector3<f64>> = run
                .iter()
                .filter(|s| s.t_s <= t0)
                .map(|s| s.target.pos_enu_m)
                .collect();
            assert_eq!(
                before[0],
                Vector3::new(0.0, 0.0, 5.0),
                "{item:?}: climb first"
            );
            let away: Vec<_> = before.iter().filter(|p| p.x != 0.0 || p.y != 0.0).collect();
            match flies_to {
                None => assert!(away.is_empty(), "{item:?}: {away:?}"),
                Some(p) => assert!(
                    !away.is_empty() && away.iter().all(|a| (*a - p).norm() < 1e-6),
                    "{away:?}"
                ),
            }
            // The hold after the takeoff item is where it ended.
            let hold = run
                .iter()
                .find(|s| s.t_s > t0)
                .expect("delay")
                .target
                .pos_enu_m;
            let want = flies_to.unwrap_or(Vector3::new(0.0, 0.0, 5.0));
            assert!((hold - want).norm() < 1e-6, "{item:?}: holds at {hold:?}");
        }
    }

    /// The end: in the air a hold, after LAND / RETURN_TO_LAUNCH a touchdown; the event only
    /// while the commander is in MISSION.
    #[test]
    fn the_end_of_the_mission_tells_the_commander() {
        let land = MissionItem::Land {
            pos: None,
            heading_rad: None,
        };
        // (last item, event)
        let rows = [
            (wp(5.0, 0.0, 5.0), Event::MissionDoneInAir),
            (land, Event::TouchedDown),
            (MissionItem::ReturnToLaunch, Event::TouchedDown),
        ];
        for (last, ev) in rows {
            let items = [takeoff(0.0, 0.0, 5.0), wp(5.0, 5.0, 5.0), last];
            let run = fly(&items, 120.0);
            let end = completed(&run);
            assert_eq!(end.events, vec![ev], "{last:?}");
            assert_eq!(reached(&run), [0, 1, 2], "{last:?}");
        }
        // Not in MISSION (e.g. the commander already left it): no event, no completion.
        let c = cfg();
        let items = [wp(0.0, 0.0, 5.0)];
        let mut m = Mission::enter(1, 0);
        let here = inp(0.0, Vector3::new(0.0, 0.0, 5.0), false);
        let out = m.step(&ctx(&c, here, State::Hold, &items));
        assert!(out.events.is_empty() && !out.mission_complete, "{out:?}");
    }
}
