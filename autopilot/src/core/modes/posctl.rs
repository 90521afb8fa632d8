//! Position mode (PX4 POSCTL, FlightTaskManualPosition / ManualAcceleration): the pitch and roll
//! sticks ask for a horizontal velocity in the heading frame (full stick `MPC_VEL_MANUAL`), the
//! throttle for a climb or descent rate (`MPC_Z_VEL_UP` / `_DN` at full stick), the yaw stick
//! for a yaw rate (`MPC_MAN_Y_MAX`), each through PX4's expo and deadzone. The reference
//! accelerates to that velocity within its acceleration limit, so centred sticks brake it to
//! rest, and at rest it holds that position. Stale sticks (`COM_RC_LOSS_T`) are PX4's
//! manual-control-loss failsafe, `NAV_RCL_ACT`.

use super::{Ctx, ModeOut, Steer};
use crate::core::commander::{Event, ManualLossAction};
use crate::core::land_detector::LAND_ALT_M;
use crate::core::nav::NavInput;
use crate::core::notice::{Notice, Severity};
use crate::core::offboard::Setpoint;
use crate::core::planner::Limits;
use crate::core::sticks::{demand, heading_to_enu, StickDemand};
use crate::core::vehicle::Note;

/// Flying on the sticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Posctl {
    airborne: Airborne,
}

/// Whether a stick mode has left the ground (so that throttle down onto the ground touches
/// down, and the sticks do not slide the vehicle over the ground before lift-off).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airborne(bool);

impl Airborne {
    /// Entered at the estimate, over the ground level `ground_z`.
    pub fn at(inp: &NavInput, ground_z: f64) -> Self {
        Self(inp.pos_enu_m.z - ground_z > LAND_ALT_M)
    }

    /// Has left the ground.
    pub fn get(&self) -> bool {
        self.0
    }

    /// Update from the estimate; a touchdown event when the vehicle came down onto the ground
    /// with the reference there too.
    pub fn update(&mut self, ctx: &Ctx) -> Option<Event> {
        let inp = &ctx.inp;
        if inp.pos_enu_m.z - inp.home_enu_m.z > LAND_ALT_M {
            self.0 = true;
        }
        let ref_low = ctx
            .planner
            .is_some_and(|p| p.pos_enu_m.z <= inp.home_enu_m.z + LAND_ALT_M);
        (self.0 && inp.landed && ref_low).then_some(Event::TouchedDown)
    }

    /// One step of a stick mode: the failsafe without sticks, else the sticks' velocity
    /// setpoint, its horizontal part `(east, north)` from `horizontal` (given the shaped sticks
    /// and the mode's limits).
    pub fn stick_step(
        &mut self,
        ctx: &Ctx,
        horizontal: impl FnOnce(&StickDemand, &Limits) -> (f64, f64),
    ) -> ModeOut {
        let touchdown = self.update(ctx);
        let Some(s) = ctx.sticks else {
            return sticks_lost(ctx, self.get());
        };
        let c = &ctx.cfg.sticks;
        let lim = stick_limits(ctx, c.vel_manual_m_s);
        let d = demand(&s, c, lim.speed_up_m_s, lim.speed_down_m_s);
        let sp = velocity_setpoint(&d, horizontal(&d, &lim), self.get());
        let mut out = ModeOut {
            steer: Steer::Sticks(sp, lim),
            ..ModeOut::default()
        };
        out.events.extend(touchdown);
        out
    }
}

/// The failsafe when the sticks are stale: `NAV_RCL_ACT` in the air, a landing (then the
/// auto-disarm) on the ground.
pub fn sticks_lost(ctx: &Ctx, airborne: bool) -> ModeOut {
    let action = if airborne {
        ctx.cfg.manual_loss_action
    } else {
        ManualLossAction::Land
    };
    let text = format!(
        "manual control lost for {:.1} s (COM_RC_LOSS_T): failsafe {action:?}",
        ctx.cfg.sticks.loss_t_s
    );
    ModeOut {
        notes: vec![Note::Text(Notice::new(Severity::Critical, text))],
        ..ModeOut::default()
    }
    .with_event(Event::ManualControlLost(action))
}

/// The reference limits in a stick mode: horizontal speed `speed_xy_m_s`, the yaw rate of the
/// sticks within the reference's own limit.
pub fn stick_limits(ctx: &Ctx, speed_xy_m_s: f64) -> Limits {
    let mut lim = ctx.cfg.nav.limits;
    lim.speed_xy_m_s = speed_xy_m_s;
    lim.yaw_rate_rad_s = lim.yaw_rate_rad_s.min(ctx.cfg.sticks.yaw_rate_max_rad_s);
    lim
}

/// A velocity setpoint: horizontal `(east, north)`, the throttle's climb rate and the yaw
/// stick's rate (nothing horizontal or yaw on the ground).
pub fn velocity_setpoint(d: &StickDemand, v_en: (f64, f64), airborne: bool) -> Setpoint {
    let (e, n, r) = if airborne {
        (v_en.0, v_en.1, d.yaw_rate_rad_s)
    } else {
        (0.0, 0.0, 0.0)
    };
    Setpoint {
        pos_enu_m: [None; 3],
        vel_enu_m_s: [Some(e), Some(n), Some(d.up_m_s)],
        yaw_rad: None,
        yaw_rate_rad_s: Some(r),
    }
}

impl Posctl {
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

    /// One step: the sticks as a velocity setpoint, or the failsafe.
    pub fn step(&mut self, ctx: &Ctx) -> ModeOut {
        let yaw = ctx.planner.map(|p| p.yaw_rad).unwrap_or(0.0);
        let v = ctx.cfg.sticks.vel_manual_m_s;
        self.airborne
            .stick_step(ctx, |d, _| heading_to_enu(d.forward * v, d.right * v, yaw))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::State;
    use crate::core::modes::test_ctx::{cfg, ctx, inp};
    use crate::core::planner::Planner;
    use crate::core::sticks::Sticks;
    use nalgebra::Vector3;

    fn sticks(pitch: f64, roll: f64, throttle: f64, yaw: f64) -> Sticks {
        Sticks {
            pitch,
            roll,
            throttle,
            yaw,
        }
    }

    /// (sticks, heading, expected east / north / up velocity and yaw-rate sign)
    #[test]
    fn sticks_become_velocities_in_the_heading_frame() {
        let c = cfg();
        let v = c.sticks.vel_manual_m_s;
        let up = c.nav.limits.speed_up_m_s;
        let half = crate::core::sticks::expo_deadzone(0.5, c.sticks.expo_xy, c.sticks.deadzone);
        let north = std::f64::consts::FRAC_PI_2;
        type Row = (Sticks, f64, [f64; 3], f64);
        let rows: Vec<Row> = vec![
            (sticks(0.0, 0.0, 0.0, 0.0), 0.0, [0.0, 0.0, 0.0], 0.0),
            // Facing east: forward is east, right is south.
            (sticks(1.0, 0.0, 0.0, 0.0), 0.0, [v, 0.0, 0.0], 0.0),
            (sticks(0.0, 0.5, 0.0, 0.0), 0.0, [0.0, -half * v, 0.0], 0.0),
            // Facing north: forward is north; full throttle climbs at MPC_Z_VEL_UP.
            (sticks(1.0, 0.0, 1.0, 0.0), north, [0.0, v, up], 0.0),
            // Yaw stick right turns clockwise: negative model rate.
            (sticks(0.0, 0.0, 0.0, 1.0), 0.0, [0.0, 0.0, 0.0], -1.0),
            // Inside the deadzone: nothing.
            (sticks(0.05, -0.05, 0.05, 0.05), 0.0, [0.0, 0.0, 0.0], 0.0),
        ];
        for (s, yaw, want, rate_sign) in rows {
            let at = inp(1.0, Vector3::new(0.0, 0.0, 5.0), false);
            let mut x = ctx(&c, at, State::Posctl, &[]);
            x.sticks = Some(s);
            x.planner = Some(Planner::at_rest(at.pos_enu_m, yaw));
            let out = Posctl::enter(&at, 0.0).step(&x);
            let Steer::Sticks(sp, lim) = out.steer else {
                panic!("{:?}", out.steer)
            };
            for (i, (got, want)) in sp.vel_enu_m_s.iter().zip(want).enumerate() {
                let got = got.unwrap();
                assert!((got - want).abs() < 1e-9, "{s:?} axis {i}: {got}");
            }
            let r = sp.yaw_rate_rad_s.unwrap();
            assert_eq!(
                r.signum() * (r.abs() > 1e-9) as i32 as f64,
                rate_sign,
                "{s:?}"
            );
            assert_eq!(lim.speed_xy_m_s, v);
            assert!(out.events.is_empty());
        }
    }

    /// On the ground the sticks only climb; stale sticks are NAV_RCL_ACT in the air and a
    /// landing on the ground.
    #[test]
    fn ground_and_lost_sticks() {
        let c = cfg();
        let ground = inp(1.0, Vector3::zeros(), true);
        let mut x = ctx(&c, ground, State::Posctl, &[]);
        x.sticks = Some(sticks(1.0, 1.0, 1.0, 1.0));
        let mut m = Posctl::enter(&ground, 0.0);
        assert!(!m.airborne());
        let Steer::Sticks(sp, _) = m.step(&x).steer else {
            panic!()
        };
        assert_eq!(sp.vel_enu_m_s[..2], [Some(0.0), Some(0.0)]);
        assert!(sp.vel_enu_m_s[2].unwrap() > 0.0);
        assert_eq!(sp.yaw_rate_rad_s, Some(0.0));
        x.sticks = None;
        assert_eq!(
            m.step(&x).events,
            vec![Event::ManualControlLost(ManualLossAction::Land)]
        );
        let air = inp(1.0, Vector3::new(0.0, 0.0, 5.0), false);
        let out = Posctl::enter(&air, 0.0).step(&ctx(&c, air, State::Posctl, &[]));
        assert_eq!(
            out.events,
            vec![Event::ManualControlLost(c.manual_loss_action)]
        );
        assert!(
            matches!(&out.notes[..], [Note::Text(n)] if n.text.contains("COM_RC_LOSS_T")),
            "{:?}",
            out.notes
        );
    }

    /// Throttle down onto the ground after flying: a touchdown.
    #[test]
    fn throttle_down_onto_the_ground_touches_down() {
        let c = cfg();
        let ground = inp(1.0, Vector3::zeros(), true);
        // (airborne before, reference height, touchdown)
        for (was_up, ref_z, touched) in [(false, 0.0, false), (true, 0.0, true), (true, 2.0, false)]
        {
            let mut m = Posctl {
                airborne: Airborne(was_up),
            };
            let mut x = ctx(&c, ground, State::Posctl, &[]);
            x.sticks = Some(sticks(0.0, 0.0, -1.0, 0.0));
            x.planner = Some(Planner::at_rest(Vector3::new(0.0, 0.0, ref_z), 0.0));
            let out = m.step(&x);
            assert_eq!(
                out.events == vec![Event::TouchedDown],
                touched,
                "{was_up} {ref_z}"
            );
        }
    }
}
