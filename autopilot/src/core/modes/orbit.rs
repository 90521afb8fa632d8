//! Orbit (PX4's ORBIT nav state, FlightTaskOrbit; started by MAV_CMD_DO_ORBIT): circle a centre
//! at a radius and a tangential speed, the radius's sign the direction (positive clockwise seen
//! from above), the yaw as ORBIT_YAW_BEHAVIOUR says. As PX4 does: the vehicle first flies to the
//! closest point of the circle (at the orbit's altitude), then circles; the radius is clipped
//! to [1 m, `MC_ORBIT_RAD_MAX`], the speed to the horizontal speed limit, and a speed whose
//! centripetal acceleration v^2 / r exceeds the acceleration limit is lowered to sqrt(a r)
//! (PX4's `_sanitizeParams`: a small radius matters more than speed).
//!
//! Circling, the reference moves along the circle itself ([`step_circle`]) and its preview is
//! that same step run ahead, so the MPC sees the curve over its whole horizon.

use super::{Ctx, ModeOut, Steer};
use crate::core::geo::wrap_pi;
use crate::core::nav::stop_at;
use crate::core::planner::{Limits, Planner};
use crate::core::vehicle::config::VehicleConfig;
use nalgebra::{Vector2, Vector3};

/// PX4's smallest orbit radius, m.
pub const RADIUS_MIN_M: f64 = 1.0;
/// The approach ends when the reference is this close to the circle point, at rest, m.
const ON_CIRCLE_M: f64 = 0.05;
/// A new centre or radius keeps circling when the reference is this close to the new circle.
const KEEP_CIRCLING_M: f64 = 0.5;
/// Time constant of the radial correction while circling, s.
const RADIAL_TAU_S: f64 = 1.0;

/// ORBIT_YAW_BEHAVIOUR.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum YawBehaviour {
    /// 0: the front points at the centre (PX4's default).
    FrontToCentre,
    /// 1: keep the heading the orbit started with.
    InitialHeading,
    /// 2: yaw is not controlled.
    Uncontrolled,
    /// 3: the front points along the circle.
    FrontTangent,
    /// 4: the yaw stick turns it (uncontrolled without sticks).
    RcControlled,
}

impl YawBehaviour {
    /// From the command's param3 (None: not one of the values).
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => Self::FrontToCentre,
            1 => Self::InitialHeading,
            2 => Self::Uncontrolled,
            3 => Self::FrontTangent,
            4 => Self::RcControlled,
            _ => return None,
        })
    }

    /// The MAVLink value.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// A DO_ORBIT as the core sees it: each field None where the command had NaN ("unchanged" while
/// orbiting, the default otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OrbitRequest {
    /// Radius, m, positive clockwise.
    pub radius_m: Option<f64>,
    /// Tangential speed, m/s (its magnitude; the radius gives the direction).
    pub speed_m_s: Option<f64>,
    /// Yaw behaviour.
    pub yaw: Option<YawBehaviour>,
    /// Centre, local ENU x / y, m.
    pub centre_xy_m: Option<(f64, f64)>,
    /// Orbit altitude, local ENU z, m.
    pub z_m: Option<f64>,
}

/// The circle the reference flies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre, local ENU; its z is the orbit altitude.
    pub centre_enu_m: Vector3<f64>,
    /// Radius, m (> 0).
    pub radius_m: f64,
    /// Tangential speed, m/s, positive clockwise seen from above (MAVLink's sign).
    pub speed_cw_m_s: f64,
    /// Yaw behaviour.
    pub yaw: YawBehaviour,
    /// The heading when the orbit was commanded (model yaw, rad).
    pub initial_yaw_rad: f64,
}

/// Orbiting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    circle: Circle,
    circling: bool,
}

/// PX4's `_sanitizeParams`.
fn sanitize(radius_m: f64, speed_cw: f64, lim: &Limits, radius_max_m: f64) -> (f64, f64) {
    let r = radius_m.clamp(RADIUS_MIN_M, radius_max_m.max(RADIUS_MIN_M));
    let vmax = lim.speed_xy_m_s;
    let mut v = speed_cw.clamp(-vmax, vmax);
    if v * v >= lim.accel_xy_m_s2 * r {
        v = v.signum() * (lim.accel_xy_m_s2 * r).sqrt();
    }
    (r, v)
}

impl Orbit {
    /// Entered from another mode at `here` (the reference) heading `yaw_rad`: PX4's defaults
    /// (1 m, 1 m/s clockwise, front to centre, centred here at this altitude) under the request.
    pub fn enter(
        req: &OrbitRequest,
        here: Vector3<f64>,
        yaw_rad: f64,
        cfg: &VehicleConfig,
    ) -> Self {
        let circle = Circle {
            centre_enu_m: here,
            radius_m: RADIUS_MIN_M,
            speed_cw_m_s: 1.0,
            yaw: YawBehaviour::FrontToCentre,
            initial_yaw_rad: yaw_rad,
        };
        let mut o = Self {
            circle,
            circling: false,
        };
        o.apply(req, yaw_rad, cfg, None);
        o
    }

    /// A DO_ORBIT while orbiting: what it gives changes, the rest stays (PX4's
    /// `applyCommandParameters`); the approach starts again unless the reference is on the new
    /// circle already.
    pub fn apply(
        &mut self,
        req: &OrbitRequest,
        yaw_rad: f64,
        cfg: &VehicleConfig,
        reference: Option<&Planner>,
    ) {
        let c = &mut self.circle;
        let mut clockwise = c.speed_cw_m_s >= 0.0;
        let mut r = c.radius_m;
        if let Some(rr) = req.radius_m {
            clockwise = rr > 0.0;
            r = rr.abs();
        }
        let speed = req.speed_m_s.unwrap_or(c.speed_cw_m_s.abs());
        let signed = if clockwise { speed } else { -speed };
        (c.radius_m, c.speed_cw_m_s) = sanitize(r, signed, &cfg.nav.limits, cfg.orbit_radius_max_m);
        if let Some(y) = req.yaw {
            c.yaw = y;
        }
        c.initial_yaw_rad = yaw_rad;
        if let Some((x, y)) = req.centre_xy_m {
            c.centre_enu_m.x = x;
            c.centre_enu_m.y = y;
        }
        if let Some(z) = req.z_m {
            c.centre_enu_m.z = z;
        }
        let on_circle =
            reference.is_some_and(|p| self.distance_to_circle(&p.pos_enu_m) < KEEP_CIRCLING_M);
        self.circling &= on_circle;
    }

    /// The circle.
    pub fn circle(&self) -> &Circle {
        &self.circle
    }

    /// On the circle (approach done).
    pub fn circling(&self) -> bool {
        self.circling
    }

    fn closest_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let c = &self.circle;
        let d = Vector2::new(p.x - c.centre_enu_m.x, p.y - c.centre_enu_m.y);
        let u = d
            .try_normalize(1e-9)
            .unwrap_or_else(|| Vector2::new(1.0, 0.0));
        let q = Vector2::new(c.centre_enu_m.x, c.centre_enu_m.y) + u * c.radius_m;
        Vector3::new(q.x, q.y, c.centre_enu_m.z)
    }

    fn distance_to_circle(&self, p: &Vector3<f64>) -> f64 {
        (self.closest_point(p) - p).norm()
    }

    /// One step: fly to the circle (facing the centre, as PX4), then around it.
    pub fn step(&mut self, ctx: &Ctx) -> ModeOut {
        let Some(p) = ctx.planner else {
            return ModeOut::default();
        };
        if !self.circling {
            let to = self.closest_point(&p.pos_enu_m);
            let arrived =
                (to - p.pos_enu_m).norm() < ON_CIRCLE_M && p.vel_enu_m_s.norm() < ON_CIRCLE_M;
            if !arrived {
                let c = self.circle.centre_enu_m;
                let face = (c.y - p.pos_enu_m.y).atan2(c.x - p.pos_enu_m.x);
                let yaw = ((c.xy() - p.pos_enu_m.xy()).norm() > 0.1).then_some(face);
                return ModeOut::to(stop_at(&ctx.cfg.nav, to, yaw));
            }
            self.circling = true;
        }
        ModeOut {
            steer: Steer::Circle(self.circle),
            ..ModeOut::default()
        }
    }
}

/// One step `dt` of the reference along the circle: the tangential speed ramps to the orbit's
/// at half the acceleration limit (the rest is the centripetal part), a radial error decays,
/// the altitude is chased within the vertical limits, the yaw follows the behaviour within the
/// yaw rate limit.
pub fn step_circle(p: &mut Planner, c: &Circle, lim: &Limits, dt: f64) {
    let centre = Vector2::new(c.centre_enu_m.x, c.centre_enu_m.y);
    let d = Vector2::new(p.pos_enu_m.x, p.pos_enu_m.y) - centre;
    let rho = d.norm();
    let u = d
        .try_normalize(1e-9)
        .unwrap_or_else(|| Vector2::new(1.0, 0.0));
    let t_ccw = Vector2::new(-u.y, u.x);
    let v_t = Vector2::new(p.vel_enu_m_s.x, p.vel_enu_m_s.y).dot(&t_ccw);
    // Clockwise seen from above is the negative (clockwise) sense of ENU's angles.
    let want = -c.speed_cw_m_s;
    let adt = 0.5 * lim.accel_xy_m_s2 * dt;
    let v_new = v_t + (want - v_t).clamp(-adt, adt);
    let theta = u.y.atan2(u.x) + v_new / c.radius_m * dt;
    let rho_new = c.radius_m + (rho - c.radius_m) * (1.0 - (dt / RADIAL_TAU_S).min(1.0));
    let xy = centre + Vector2::new(theta.cos(), theta.sin()) * rho_new;
    let ez = c.centre_enu_m.z - p.pos_enu_m.z;
    let vz_want = ez.clamp(-lim.speed_down_m_s, lim.speed_up_m_s);
    let adt_z = lim.accel_up_m_s2.min(lim.accel_down_m_s2) * dt;
    let vz = p.vel_enu_m_s.z + (vz_want - p.vel_enu_m_s.z).clamp(-adt_z, adt_z);
    let vxy = (xy - Vector2::new(p.pos_enu_m.x, p.pos_enu_m.y)) / dt;
    p.vel_enu_m_s = Vector3::new(vxy.x, vxy.y, vz);
    p.pos_enu_m = Vector3::new(xy.x, xy.y, p.pos_enu_m.z + vz * dt);
    let yaw = match c.yaw {
        YawBehaviour::FrontToCentre => Some((-xy.y + centre.y).atan2(-xy.x + centre.x)),
        YawBehaviour::InitialHeading => Some(c.initial_yaw_rad),
        YawBehaviour::FrontTangent if vxy.norm() > 1e-3 => Some(vxy.y.atan2(vxy.x)),
        _ => None,
    };
    if let Some(y) = yaw {
        let step = lim.yaw_rate_rad_s * dt;
        p.yaw_rad = wrap_pi(p.yaw_rad + wrap_pi(y - p.yaw_rad).clamp(-step, step));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::State;
    use crate::core::modes::test_ctx::{cfg, ctx, inp};

    fn circle(speed_cw: f64, yaw: YawBehaviour) -> Circle {
        Circle {
            centre_enu_m: Vector3::new(0.0, 0.0, 5.0),
            radius_m: 5.0,
            speed_cw_m_s: speed_cw,
            yaw,
            initial_yaw_rad: 0.3,
        }
    }

    /// PX4's clipping: (radius, speed) asked -> flown.
    #[test]
    fn radius_and_speed_are_sanitised_as_px4() {
        let c = cfg();
        let lim = c.nav.limits;
        let a = lim.accel_xy_m_s2;
        for ((r, v), (rw, vw)) in [
            ((5.0, 1.0), (5.0, 1.0)),
            ((0.2, 0.1), (1.0, 0.1)),
            ((5000.0, 1.0), (1000.0, 1.0)),
            ((5.0, -1.0), (5.0, -1.0)),
            ((5.0, 3.0), (5.0, (a * 5.0).sqrt())),
            ((2000.0, 50.0), (1000.0, lim.speed_xy_m_s)),
        ] {
            let (rg, vg) = sanitize(r, v, &lim, c.orbit_radius_max_m);
            assert!(
                (rg - rw).abs() < 1e-12 && (vg - vw).abs() < 1e-12,
                "{r} {v}: {rg} {vg}"
            );
        }
    }

    /// NaN fields keep the orbit's values; a negative radius turns it counter-clockwise.
    #[test]
    fn a_command_changes_only_what_it_gives() {
        let c = cfg();
        let at = inp(1.0, Vector3::new(3.0, 4.0, 5.0), false);
        let req = OrbitRequest {
            radius_m: Some(5.0),
            speed_m_s: Some(1.0),
            yaw: Some(YawBehaviour::FrontTangent),
            centre_xy_m: Some((10.0, 0.0)),
            z_m: Some(8.0),
        };
        let mut o = Orbit::enter(&req, at.pos_enu_m, 0.0, &c);
        assert_eq!(o.circle().centre_enu_m, Vector3::new(10.0, 0.0, 8.0));
        o.apply(
            &OrbitRequest {
                radius_m: Some(-4.0),
                ..OrbitRequest::default()
            },
            0.0,
            &c,
            None,
        );
        let k = o.circle();
        assert_eq!(
            (k.radius_m, k.speed_cw_m_s, k.yaw),
            (4.0, -1.0, YawBehaviour::FrontTangent)
        );
        assert_eq!(k.centre_enu_m, Vector3::new(10.0, 0.0, 8.0));
        // Entered with nothing: PX4's defaults around here.
        let d = Orbit::enter(&OrbitRequest::default(), at.pos_enu_m, 0.0, &c);
        let k = d.circle();
        // 1 m/s on 1 m is more than the acceleration limit: PX4 lowers it to sqrt(a r).
        let v = c.nav.limits.accel_xy_m_s2.sqrt();
        assert_eq!(
            (k.radius_m, k.speed_cw_m_s, k.centre_enu_m),
            (1.0, v, at.pos_enu_m)
        );
    }

    /// The approach flies to the closest circle point; at rest there it circles.
    #[test]
    fn approach_then_circle() {
        let c = cfg();
        let at = inp(1.0, Vector3::new(0.0, 0.0, 5.0), false);
        let mut x = ctx(&c, at, State::Orbit, &[]);
        let req = OrbitRequest {
            radius_m: Some(5.0),
            centre_xy_m: Some((10.0, 0.0)),
            ..OrbitRequest::default()
        };
        x.planner = Some(Planner::at_rest(at.pos_enu_m, 0.0));
        let mut o = Orbit::enter(&req, at.pos_enu_m, 0.0, &c);
        let out = o.step(&x);
        assert_eq!(out.targets[0].pos_enu_m, Vector3::new(5.0, 0.0, 5.0));
        assert_eq!(out.targets[0].yaw_rad, Some(0.0), "faces the centre");
        assert!(!o.circling());
        x.planner = Some(Planner::at_rest(Vector3::new(5.0, 0.0, 5.0), 0.0));
        let out = o.step(&x);
        assert!(o.circling());
        assert_eq!(out.steer, Steer::Circle(*o.circle()));
    }

    /// Around the circle: on the radius, at the speed, in the commanded direction, facing the
    /// centre; the preview is the same step.
    #[test]
    fn the_reference_circles_at_radius_and_speed() {
        let lim = cfg().nav.limits;
        for (speed, sense) in [(1.0, -1.0), (-1.0, 1.0)] {
            let k = circle(speed, YawBehaviour::FrontToCentre);
            let mut p = Planner::at_rest(Vector3::new(5.0, 0.0, 5.0), std::f64::consts::PI);
            let mut swept = 0.0;
            let mut last = 0.0f64;
            for i in 0..600 {
                step_circle(&mut p, &k, &lim, 0.1);
                let a = p.pos_enu_m.y.atan2(p.pos_enu_m.x);
                swept += wrap_pi(a - last);
                last = a;
                let r = p.pos_enu_m.xy().norm();
                assert!((r - 5.0).abs() < 1e-9, "radius {r}");
                if i > 100 {
                    assert!((p.vel_enu_m_s.norm() - 1.0).abs() < 1e-3, "speed");
                    let face = (-p.pos_enu_m.y).atan2(-p.pos_enu_m.x);
                    assert!(wrap_pi(p.yaw_rad - face).abs() < 0.05, "yaw");
                }
            }
            assert!(swept * sense > 0.0, "direction {speed}: {swept}");
        }
        let k = circle(1.0, YawBehaviour::InitialHeading);
        let mut p = Planner::at_rest(Vector3::new(5.0, 0.0, 4.0), 0.0);
        for _ in 0..100 {
            step_circle(&mut p, &k, &lim, 0.1);
        }
        assert!((p.yaw_rad - 0.3).abs() < 1e-9 && (p.pos_enu_m.z - 5.0).abs() < 0.05);
    }
}
