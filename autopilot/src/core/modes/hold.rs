//! Hold (PX4 AUTO_LOITER): stay at a point, the braking point of the reference unless a
//! reposition or a finished takeoff gave one.

use super::{Ctx, ModeOut};
use crate::core::nav::{stop_at, NavConfig};
use crate::core::planner::{Planner, Target};

/// Holding a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold {
    target: Target,
}

impl Hold {
    /// Hold at `target`.
    pub fn enter(target: Target) -> Self {
        Self { target }
    }

    /// Where the reference comes to rest braking at the configured acceleration from its
    /// velocity now.
    pub fn braking_point(cfg: &NavConfig, reference: &Planner) -> Target {
        let v = reference.vel_enu_m_s;
        let dir = v
            .try_normalize(1e-12)
            .unwrap_or_else(nalgebra::Vector3::zeros);
        let stop = reference.pos_enu_m + v * v.norm() / (2.0 * cfg.limits.accel_along(&dir));
        stop_at(cfg, stop, None)
    }

    /// The point held.
    pub fn target(&self) -> Target {
        self.target
    }

    /// One step: chase the point; nothing ends a hold but the commander.
    pub fn step(&self, _ctx: &Ctx) -> ModeOut {
        ModeOut::to(self.target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::State;
    use crate::core::modes::test_ctx::{cfg, ctx, inp};
    use nalgebra::Vector3;

    #[test]
    fn braking_point_is_ahead_by_v_squared_over_2a() {
        let c = cfg();
        let a = c.nav.limits.accel_xy_m_s2;
        // (velocity m/s, expected x of the stop point)
        for (v, x) in [
            (0.0, 1.0),
            (2.0, 1.0 + 4.0 / (2.0 * a)),
            (-1.0, 1.0 - 1.0 / (2.0 * a)),
        ] {
            let mut p = Planner::at_rest(Vector3::new(1.0, 2.0, 3.0), 0.0);
            p.vel_enu_m_s = Vector3::new(v, 0.0, 0.0);
            let t = Hold::braking_point(&c.nav, &p);
            assert!(
                (t.pos_enu_m - Vector3::new(x, 2.0, 3.0)).norm() < 1e-12,
                "v {v}"
            );
            assert_eq!((t.yaw_rad, t.pass_radius_m), (None, None));
        }
    }

    #[test]
    fn a_hold_chases_its_point_and_never_ends_itself() {
        let c = cfg();
        let t = stop_at(&c.nav, Vector3::new(5.0, 0.0, 3.0), Some(1.0));
        let h = Hold::enter(t);
        // Far away, on the point, landed: always the point, never an event.
        for pos in [Vector3::new(0.0, 0.0, 3.0), Vector3::new(5.0, 0.0, 3.0)] {
            for landed in [false, true] {
                let out = h.step(&ctx(&c, inp(1.0, pos, landed), State::Hold, &[]));
                assert_eq!(out, ModeOut::to(t));
            }
        }
    }
}
