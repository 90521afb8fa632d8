//! Takeoff (PX4 AUTO_TAKEOFF): climb straight up to an altitude above home, then the commander
//! holds there.

use super::{Ctx, ModeOut};
use crate::core::commander::Event;
use crate::core::nav::{climb_to, NavConfig};
use crate::core::planner::Target;
use nalgebra::Vector3;

/// Within this of the takeoff altitude the climb is done, m.
const DONE_M: f64 = 0.3;

/// Climbing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Takeoff {
    target: Target,
}

impl Takeoff {
    /// Climb above `xy` to `alt_m` over the ground level `ground_z`.
    pub fn enter(cfg: &NavConfig, xy: Vector3<f64>, ground_z: f64, alt_m: f64) -> Self {
        Self {
            target: climb_to(cfg, Vector3::new(xy.x, xy.y, ground_z + alt_m), None),
        }
    }

    /// The point climbed to (held once there).
    pub fn target(&self) -> Target {
        self.target
    }

    /// One step: chase the point; done at its altitude.
    pub fn step(&self, ctx: &Ctx) -> ModeOut {
        let out = ModeOut::to(self.target);
        if (ctx.inp.pos_enu_m.z - self.target.pos_enu_m.z).abs() < DONE_M {
            return out.with_event(Event::TakeoffDone);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::State;
    use crate::core::modes::test_ctx::{cfg, ctx, inp};

    #[test]
    fn climbs_above_the_start_and_is_done_at_the_altitude() {
        let c = cfg();
        let t = Takeoff::enter(&c.nav, Vector3::new(1.0, -2.0, 0.1), 0.5, 2.5);
        assert_eq!(t.target().pos_enu_m, Vector3::new(1.0, -2.0, 3.0));
        // (height m, done)
        for (z, done) in [
            (0.5, false),
            (2.6, false),
            (2.75, true),
            (3.0, true),
            (3.25, true),
        ] {
            let out = t.step(&ctx(
                &c,
                inp(1.0, Vector3::new(1.0, -2.0, z), false),
                State::Takeoff,
                &[],
            ));
            assert_eq!(out.targets, vec![t.target()], "z {z}");
            assert_eq!(out.events == vec![Event::TakeoffDone], done, "z {z}");
        }
    }
}
