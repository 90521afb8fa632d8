//! Follow target (PX4 AUTO_FOLLOW_TARGET: FlightTaskAutoFollowTarget with its TargetEstimator):
//! FOLLOW_TARGET fixes from the ground station (MAVSDK's follow_me) are filtered into a target
//! position and velocity; the vehicle keeps `FLW_TGT_DST` from the target at `FLW_TGT_FA`
//! from its course (0 in front, clockwise, 180 behind), `FLW_TGT_HT` above home (or above the
//! target, `FLW_TGT_ALT_M` 2), facing it. As PX4: the follow angle turns at most at
//! `FLW_TGT_MAX_VEL` / `FLW_TGT_DST`, the course is only updated while the target moves
//! (0.1 m/s), the vehicle climbs to its height first (more than 3 m off: no horizontal
//! following), the target's velocity is fed forward, and a target silent for 3 s
//! (`GNSS_MESSAGE_STALE_TIMEOUT_MS`) is lost: the vehicle stops and holds where it is.
//!
//! The filter: each new fix blends into the prediction with the gain `1 - FLW_TGT_RS` (PX4:
//! lower responsiveness follows faster and filters less); a fix without velocity gives the
//! velocity from the position change.

use super::{Ctx, ModeOut, Steer};
use crate::core::geo::wrap_pi;
use crate::core::notice::{Notice, Severity};
use crate::core::offboard::Setpoint;
use crate::core::vehicle::Note;
use nalgebra::Vector3;

/// A target unheard for this long is lost, s (PX4 TargetEstimator).
pub const TARGET_TIMEOUT_S: f64 = 3.0;
/// Below this speed the target's course is kept, m/s.
const MIN_SPEED_FOR_COURSE_M_S: f64 = 0.1;
/// Farther than this from the follow height: climb first, m (PX4 ALT_ACCEPTANCE_THRESHOLD).
const ALT_ACCEPTANCE_M: f64 = 3.0;
/// Closer than this to the target the yaw is kept, m.
const MIN_DIST_FOR_YAW_M: f64 = 1.0;
/// Position error -> velocity gain of the follow point, 1/s.
const POS_GAIN_1_S: f64 = 0.5;

/// `FLW_TGT_ALT_M`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AltitudeMode {
    /// 0 (and 1, terrain: the ground is flat here): `FLW_TGT_HT` above home.
    AboveHome,
    /// 2: `FLW_TGT_HT` above the target.
    TrackTarget,
}

/// The `FLW_TGT_*` parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowConfig {
    /// `FLW_TGT_HT`, m.
    pub height_m: f64,
    /// `FLW_TGT_DST`, m.
    pub distance_m: f64,
    /// `FLW_TGT_FA`, rad, clockwise from the target's course.
    pub angle_rad: f64,
    /// `FLW_TGT_RS`, 0..1.
    pub responsiveness: f64,
    /// `FLW_TGT_ALT_M`.
    pub altitude_mode: AltitudeMode,
    /// `FLW_TGT_MAX_VEL`, m/s.
    pub max_tangential_m_s: f64,
}

/// One FOLLOW_TARGET fix in the local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetFix {
    /// Position, local ENU, m.
    pub pos_enu_m: Vector3<f64>,
    /// Velocity, local ENU, m/s, if the message had it.
    pub vel_enu_m_s: Option<Vector3<f64>>,
    /// Arrival, vehicle time, s.
    pub at_s: f64,
}

/// The filtered target.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Estimate {
    pos: Vector3<f64>,
    vel: Vector3<f64>,
    at_s: f64,
}

/// Following.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowTarget {
    est: Option<Estimate>,
    course_rad: f64,
    orbit_angle_rad: Option<f64>,
    lost_reported: bool,
}

impl FollowTarget {
    /// Entered with no target yet (the mode holds until one comes).
    pub fn enter() -> Self {
        Self {
            est: None,
            course_rad: 0.0,
            orbit_angle_rad: None,
            lost_reported: false,
        }
    }

    /// The target estimate (position, velocity) now, if the target is not lost.
    pub fn target(&self, now_s: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let e = self.est?;
        (now_s - e.at_s < TARGET_TIMEOUT_S).then(|| (e.pos + e.vel * (now_s - e.at_s), e.vel))
    }

    fn fuse(&mut self, fix: &TargetFix, rs: f64) {
        let k = (1.0 - rs).clamp(0.05, 1.0);
        self.est = Some(match self.est {
            Some(e) if fix.at_s > e.at_s && fix.at_s - e.at_s < TARGET_TIMEOUT_S => {
                let dt = fix.at_s - e.at_s;
                let pred = e.pos + e.vel * dt;
                let innov = fix.pos_enu_m - pred;
                let vel = match fix.vel_enu_m_s {
                    Some(v) => e.vel + (v - e.vel) * k,
                    None => e.vel + innov * (k / dt.max(1e-3)),
                };
                Estimate {
                    pos: pred + innov * k,
                    vel,
                    at_s: fix.at_s,
                }
            }
            Some(e) if fix.at_s <= e.at_s => e,
            _ => Estimate {
                pos: fix.pos_enu_m,
                vel: fix.vel_enu_m_s.unwrap_or_else(Vector3::zeros),
                at_s: fix.at_s,
            },
        });
    }

    /// One step: fuse the newest fix, then chase the follow point.
    pub fn step(&mut self, ctx: &Ctx) -> ModeOut {
        let cfg = &ctx.cfg.follow;
        let now = ctx.inp.now.as_s();
        if let Some(fix) = ctx.follow_target {
            self.fuse(&fix, cfg.responsiveness);
        }
        let Some(p) = ctx.planner else {
            return ModeOut::default();
        };
        let mut hold = Setpoint {
            pos_enu_m: [None; 3],
            vel_enu_m_s: [Some(0.0); 3],
            yaw_rad: None,
            yaw_rate_rad_s: None,
        };
        let Some((tpos, tvel)) = self.target(now) else {
            // No target (yet, or lost): stop and hold where the reference comes to rest.
            let mut out = ModeOut {
                steer: Steer::Offboard(hold),
                ..ModeOut::default()
            };
            if self.est.is_some() && !self.lost_reported {
                self.lost_reported = true;
                out.notes.push(Note::Text(Notice::new(
                    Severity::Warning,
                    format!("follow target lost (no FOLLOW_TARGET for {TARGET_TIMEOUT_S:.0} s): holding"),
                )));
            }
            return out;
        };
        self.lost_reported = false;
        if tvel.xy().norm() >= MIN_SPEED_FOR_COURSE_M_S {
            self.course_rad = tvel.y.atan2(tvel.x);
        }
        // FLW_TGT_FA is clockwise; ENU angles are counter-clockwise.
        let want = wrap_pi(self.course_rad - cfg.angle_rad);
        let max_step = cfg.max_tangential_m_s / cfg.distance_m.max(1e-3) * ctx.ts_s;
        let angle = match self.orbit_angle_rad {
            None => want,
            Some(a) => wrap_pi(a + wrap_pi(want - a).clamp(-max_step, max_step)),
        };
        self.orbit_angle_rad = Some(angle);
        let offset = Vector3::new(angle.cos(), angle.sin(), 0.0) * cfg.distance_m;
        let z = match cfg.altitude_mode {
            AltitudeMode::AboveHome => ctx.inp.home_enu_m.z + cfg.height_m,
            AltitudeMode::TrackTarget => tpos.z + cfg.height_m,
        };
        let goal = tpos + offset;
        hold.pos_enu_m[2] = Some(z);
        hold.vel_enu_m_s[2] = None;
        if (z - ctx.inp.pos_enu_m.z).abs() < ALT_ACCEPTANCE_M {
            let v = tvel.xy() + (goal.xy() - p.pos_enu_m.xy()) * POS_GAIN_1_S;
            hold.vel_enu_m_s[0] = Some(v.x);
            hold.vel_enu_m_s[1] = Some(v.y);
        }
        let to_target = tpos.xy() - ctx.inp.pos_enu_m.xy();
        if to_target.norm() > MIN_DIST_FOR_YAW_M {
            hold.yaw_rad = Some(to_target.y.atan2(to_target.x));
        }
        ModeOut {
            steer: Steer::Offboard(hold),
            ..ModeOut::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::State;
    use crate::core::modes::test_ctx::{cfg, ctx, inp};
    use crate::core::planner::Planner;

    fn fix(x: f64, y: f64, v: Option<(f64, f64)>, at_s: f64) -> TargetFix {
        TargetFix {
            pos_enu_m: Vector3::new(x, y, 0.0),
            vel_enu_m_s: v.map(|(a, b)| Vector3::new(a, b, 0.0)),
            at_s,
        }
    }

    fn run(m: &mut FollowTarget, now: f64, pos: Vector3<f64>, f: Option<TargetFix>) -> ModeOut {
        let c = cfg();
        let mut x = ctx(&c, inp(now, pos, false), State::FollowTarget, &[]);
        x.planner = Some(Planner::at_rest(pos, 0.0));
        x.follow_target = f;
        m.step(&x)
    }

    /// A target going north at 1 m/s: the vehicle goes FLW_TGT_DST behind it (south), at
    /// FLW_TGT_HT, facing it, fed its velocity.
    #[test]
    fn behind_a_moving_target_at_distance_and_height() {
        let c = cfg().follow;
        let mut m = FollowTarget::enter();
        let at = Vector3::new(0.0, -c.distance_m, c.height_m);
        let out = run(&mut m, 1.0, at, Some(fix(0.0, 0.0, Some((0.0, 1.0)), 1.0)));
        let Steer::Offboard(sp) = out.steer else {
            panic!()
        };
        assert_eq!(sp.pos_enu_m[2], Some(c.height_m));
        // On the follow point: only the target's velocity.
        assert!(sp.vel_enu_m_s[0].unwrap().abs() < 1e-9);
        assert!((sp.vel_enu_m_s[1].unwrap() - 1.0).abs() < 1e-9);
        assert!((sp.yaw_rad.unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        // 5 m too far east: corrected westwards.
        let out = run(&mut m, 1.1, at + Vector3::new(5.0, 0.1, 0.0), None);
        let Steer::Offboard(sp) = out.steer else {
            panic!()
        };
        assert!(sp.vel_enu_m_s[0].unwrap() < -2.0);
    }

    /// Too low: climb first, no horizontal following.
    #[test]
    fn climbs_before_following() {
        let mut m = FollowTarget::enter();
        let out = run(
            &mut m,
            1.0,
            Vector3::new(20.0, 0.0, 2.0),
            Some(fix(0.0, 0.0, None, 1.0)),
        );
        let Steer::Offboard(sp) = out.steer else {
            panic!()
        };
        assert_eq!(sp.vel_enu_m_s[..2], [Some(0.0), Some(0.0)]);
        assert_eq!(sp.pos_enu_m[2], Some(cfg().follow.height_m));
    }

    /// The filter: RS 0.1 takes 90 % of a jump; fixes without velocity give one.
    #[test]
    fn the_estimate_blends_fixes_by_responsiveness() {
        let mut m = FollowTarget::enter();
        m.fuse(&fix(0.0, 0.0, None, 0.0), 0.1);
        m.fuse(&fix(1.0, 0.0, None, 1.0), 0.1);
        let (p, v) = m.target(1.0).unwrap();
        assert!(
            (p.x - 0.9).abs() < 1e-12 && (v.x - 0.9).abs() < 1e-12,
            "{p} {v}"
        );
        // An old fix again changes nothing.
        m.fuse(&fix(5.0, 0.0, None, 1.0), 0.1);
        assert_eq!(m.target(1.0).unwrap().0.x, p.x);
    }

    /// Silent for TARGET_TIMEOUT_S: lost, a warning once, and the reference stops.
    #[test]
    fn a_silent_target_is_lost_and_the_vehicle_holds() {
        let mut m = FollowTarget::enter();
        let at = Vector3::new(0.0, -8.0, 8.0);
        run(&mut m, 1.0, at, Some(fix(0.0, 0.0, Some((0.0, 1.0)), 1.0)));
        let out = run(&mut m, 1.0 + TARGET_TIMEOUT_S, at, None);
        let Steer::Offboard(sp) = out.steer else {
            panic!()
        };
        assert_eq!(sp.vel_enu_m_s, [Some(0.0); 3]);
        assert_eq!(out.notes.len(), 1);
        assert!(run(&mut m, 5.0, at, None).notes.is_empty(), "reported once");
    }

    /// The follow angle turns at FLW_TGT_MAX_VEL / FLW_TGT_DST.
    #[test]
    fn the_follow_angle_turns_at_a_limited_rate() {
        let c = cfg().follow;
        let mut m = FollowTarget::enter();
        let at = Vector3::new(0.0, -8.0, 8.0);
        run(&mut m, 1.0, at, Some(fix(0.0, 0.0, Some((0.0, 1.0)), 1.0)));
        let a0 = m.orbit_angle_rad.unwrap();
        // The target turns east: the wanted angle jumps by 90 degrees.
        run(&mut m, 1.1, at, Some(fix(0.0, 0.1, Some((1.0, 0.0)), 1.1)));
        let step = wrap_pi(m.orbit_angle_rad.unwrap() - a0).abs();
        let max = c.max_tangential_m_s / c.distance_m * 0.1;
        assert!((step - max).abs() < 1e-9, "{step} {max}");
    }
}
