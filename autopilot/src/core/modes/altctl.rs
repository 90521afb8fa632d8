//! Altitude mode (PX4 ALTCTL, FlightTaskManualAltitude): the throttle asks for a climb or
//! descent rate and centred throttle holds the altitude, the yaw stick asks for a yaw rate, as
//! in POSCTL. Horizontally PX4 flies an attitude: pitch and roll stick tilt the vehicle (full
//! stick `MPC_MAN_TILT_MAX`) and nothing holds the position, so a level vehicle coasts until
//! the air's drag stops it. Mapped onto this model, which flies a position reference and has no
//! drag, honestly: a stick tilt is the horizontal acceleration `g tan(tilt)` of the reference
//! (within its acceleration limit), and a drag with the time constant that makes full stick
//! level off at `MPC_VEL_MANUAL` slows it; centred sticks coast, slowing on that drag alone.

use super::posctl::Airborne;
use super::{Ctx, ModeOut};
use crate::core::nav::NavInput;
use crate::core::sticks::heading_to_enu;

/// Gravity, m/s^2 (the tilt -> acceleration of a vehicle holding its altitude).
const G_M_S2: f64 = 9.81;

/// Flying on the sticks without a position hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Altctl {
    airborne: Airborne,
}

impl Altctl {
    /// Entered at the estimate, over the ground level `ground_z`.
    pub fn enter(inp: &NavInput, ground_z: f64) -> Self {
        Self {
            airborne: Airborne::at(inp, ground_z),
        }
    }

    /// Has left the ground.
    pub fn airborne(&self) -> bool {
        self.airborne.get()
    }

    /// One step (of the control period): the sticks as an acceleration with drag horizontally
    /// and a climb rate vertically, or the failsafe.
    pub fn step(&mut self, ctx: &Ctx) -> ModeOut {
        let c = ctx.cfg.sticks;
        let (yaw, v_now) = ctx
            .planner
            .map(|p| (p.yaw_rad, (p.vel_enu_m_s.x, p.vel_enu_m_s.y)))
            .unwrap_or((0.0, (0.0, 0.0)));
        let ts_s = ctx.ts_s;
        self.airborne.stick_step(ctx, |d, lim| {
            let a_full = (G_M_S2 * c.tilt_max_rad.tan()).min(lim.accel_xy_m_s2);
            let (ae, an) = heading_to_enu(d.forward * a_full, d.right * a_full, yaw);
            // Drag that levels full stick off at MPC_VEL_MANUAL.
            let tau_s = c.vel_manual_m_s / a_full.max(1e-6);
            let next = |v: f64, a: f64| v + (a - v / tau_s) * ts_s;
            (next(v_now.0, ae), next(v_now.1, an))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::{Event, State};
    use crate::core::modes::test_ctx::{cfg, ctx, inp};
    use crate::core::modes::Steer;
    use crate::core::planner::Planner;
    use crate::core::sticks::Sticks;
    use nalgebra::Vector3;

    fn vel_after(c: &crate::core::vehicle::config::VehicleConfig, pitch: f64, v0: f64) -> f64 {
        let at = inp(1.0, Vector3::new(0.0, 0.0, 5.0), false);
        let mut x = ctx(c, at, State::Altctl, &[]);
        x.sticks = Some(Sticks {
            pitch,
            ..Sticks::centred()
        });
        let mut p = Planner::at_rest(at.pos_enu_m, 0.0);
        p.vel_enu_m_s.x = v0;
        x.planner = Some(p);
        let Steer::Sticks(sp, _) = Altctl::enter(&at, 0.0).step(&x).steer else {
            panic!()
        };
        assert_eq!(
            sp.vel_enu_m_s[2],
            Some(0.0),
            "centred throttle holds altitude"
        );
        sp.vel_enu_m_s[0].unwrap()
    }

    /// Full stick accelerates at the limit, centred sticks coast (slowed by the drag only),
    /// and full stick levels off at MPC_VEL_MANUAL.
    #[test]
    fn a_tilt_is_an_acceleration_and_centred_sticks_coast() {
        let c = cfg();
        let a = c.nav.limits.accel_xy_m_s2;
        let vm = c.sticks.vel_manual_m_s;
        assert!((vel_after(&c, 1.0, 0.0) - a * 0.1).abs() < 1e-12);
        let coast = vel_after(&c, 0.0, 1.0);
        assert!(coast < 1.0 && coast > 0.99, "coasts: {coast}");
        assert!((vel_after(&c, 1.0, vm) - vm).abs() < 1e-12, "levels off");
        assert!(vel_after(&c, -1.0, 0.0) < 0.0);
    }

    #[test]
    fn lost_sticks_are_the_failsafe() {
        let c = cfg();
        let air = inp(1.0, Vector3::new(0.0, 0.0, 5.0), false);
        let out = Altctl::enter(&air, 0.0).step(&ctx(&c, air, State::Altctl, &[]));
        assert_eq!(
            out.events,
            vec![Event::ManualControlLost(c.manual_loss_action)]
        );
    }
}
