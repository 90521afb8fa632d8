//! The reference path: a point mass with speed and acceleration limits chasing the current
//! target(s), integrated at Ts. The same integrator, run ahead from a copy of its state, gives
//! the preview over the horizon that the cascade tracks (`now + k Ts`, k = 0..=N), so what the
//! controller sees ahead is exactly what the reference will do if nothing changes.

use crate::control::RefPoint;
use crate::core::geo::wrap_pi;
use nalgebra::Vector3;

/// Limits of the reference. The 2 degree angle limit caps the vehicle's acceleration near
/// 0.34 m/s^2, so `accel_m_s2` defaults below that.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Horizontal speed, m/s.
    pub speed_xy_m_s: f64,
    /// Climb speed, m/s.
    pub speed_up_m_s: f64,
    /// Descent speed, m/s.
    pub speed_down_m_s: f64,
    /// Acceleration (norm), m/s^2.
    pub accel_m_s2: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            speed_xy_m_s: 2.0,
            speed_up_m_s: 1.0,
            speed_down_m_s: 0.7,
            accel_m_s2: 0.3,
            yaw_rate_rad_s: 20f64.to_radians(),
        }
    }
}

/// One target of the reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Where to go, local ENU, m.
    pub pos_enu_m: Vector3<f64>,
    /// Yaw to turn to (None: keep the current one).
    pub yaw_rad: Option<f64>,
    /// `Some(r)`: fly through, switch to the next target once the reference is within r;
    /// `None`: stop at it.
    pub pass_radius_m: Option<f64>,
    /// Speed limits for the leg towards it.
    pub limits: Limits,
}

/// The reference's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Planner {
    /// Reference position, local ENU, m.
    pub pos_enu_m: Vector3<f64>,
    /// Reference velocity, m/s.
    pub vel_enu_m_s: Vector3<f64>,
    /// Reference yaw, rad.
    pub yaw_rad: f64,
}

impl Planner {
    /// At rest at a point.
    pub fn at_rest(pos_enu_m: Vector3<f64>, yaw_rad: f64) -> Self {
        Self {
            pos_enu_m,
            vel_enu_m_s: Vector3::zeros(),
            yaw_rad,
        }
    }

    /// The reference as the cascade wants it.
    pub fn ref_point(&self) -> RefPoint {
        RefPoint {
            pos_enu_m: self.pos_enu_m,
            yaw_rad: self.yaw_rad,
        }
    }

    /// Advance one step `dt_s` towards `targets[0]`, switching to the next fly-through target
    /// when within its radius. Returns how many targets were passed (0 or 1).
    pub fn advance(&mut self, targets: &[Target], dt_s: f64) -> usize {
        let Some(t) = targets.first() else {
            // Nothing to chase: brake to a stop.
            self.chase(
                &Target {
                    pos_enu_m: self.pos_enu_m + self.vel_enu_m_s * 0.0,
                    yaw_rad: None,
                    pass_radius_m: None,
                    limits: Limits::default(),
                },
                false,
                dt_s,
            );
            return 0;
        };
        let mut passed = 0;
        let mut tgt = *t;
        if let Some(r) = t.pass_radius_m {
            if (t.pos_enu_m - self.pos_enu_m).norm() <= r && targets.len() > 1 {
                passed = 1;
                tgt = targets[1];
            }
        }
        let fly_through = tgt.pass_radius_m.is_some() && targets.len() > passed + 1;
        self.chase(&tgt, fly_through, dt_s);
        passed
    }

    fn chase(&mut self, t: &Target, fly_through: bool, dt_s: f64) {
        let lim = &t.limits;
        let d = t.pos_enu_m - self.pos_enu_m;
        let dist = d.norm();
        let mut v_des = Vector3::zeros();
        if dist > 1e-9 {
            let dir = d / dist;
            // Brake so that we can stop at the target (sqrt(2 a d)), and never overshoot in one step.
            // Discrete-time braking speed: stopping in steps of a*dt covers v (v + a dt) / (2a) <= d.
            let adt = lim.accel_m_s2 * dt_s;
            let brake = if fly_through {
                f64::INFINITY
            } else {
                0.5 * (-adt + (adt * adt + 8.0 * lim.accel_m_s2 * dist).sqrt())
            };
            let mut v = dir * brake.min(dist / dt_s).min(1e3);
            let vxy = (v.x * v.x + v.y * v.y).sqrt();
            if vxy > lim.speed_xy_m_s {
                v *= lim.speed_xy_m_s / vxy;
            }
            let vz_max = if v.z > 0.0 {
                lim.speed_up_m_s
            } else {
                lim.speed_down_m_s
            };
            if v.z.abs() > vz_max {
                v *= vz_max / v.z.abs();
            }
            v_des = v;
        }
        let mut a = (v_des - self.vel_enu_m_s) / dt_s;
        let an = a.norm();
        if an > lim.accel_m_s2 {
            a *= lim.accel_m_s2 / an;
        }
        self.vel_enu_m_s += a * dt_s;
        self.pos_enu_m += self.vel_enu_m_s * dt_s;
        if !fly_through
            && (t.pos_enu_m - self.pos_enu_m).norm() < 1e-4
            && self.vel_enu_m_s.norm() < 1e-3
        {
            self.pos_enu_m = t.pos_enu_m;
            self.vel_enu_m_s = Vector3::zeros();
        }
        if let Some(y) = t.yaw_rad {
            let e = wrap_pi(y - self.yaw_rad);
            let step = lim.yaw_rate_rad_s * dt_s;
            self.yaw_rad = wrap_pi(self.yaw_rad + e.clamp(-step, step));
        }
    }

    /// The reference at now + k dt for k = 0..=n, written into `out` (cleared first).
    pub fn preview(&self, targets: &[Target], dt_s: f64, n: usize, out: &mut Vec<RefPoint>) {
        out.clear();
        out.push(self.ref_point());
        let mut p = *self;
        let mut from = 0;
        for _ in 0..n {
            from += p.advance(&targets[from.min(targets.len())..], dt_s);
            out.push(p.ref_point());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(x: f64, y: f64, z: f64, pass: Option<f64>) -> Target {
        Target {
            pos_enu_m: Vector3::new(x, y, z),
            yaw_rad: None,
            pass_radius_m: pass,
            limits: Limits::default(),
        }
    }

    #[test]
    fn reaches_a_stop_target_within_limits_and_stops() {
        let mut p = Planner::at_rest(Vector3::zeros(), 0.0);
        let t = [target(20.0, 0.0, 0.0, None)];
        let dt = 0.1;
        let mut prev_v = p.vel_enu_m_s;
        for _ in 0..600 {
            p.advance(&t, dt);
            let a = (p.vel_enu_m_s - prev_v).norm() / dt;
            assert!(a <= 0.3 + 1e-9, "accel {a}");
            assert!(p.vel_enu_m_s.norm() <= 2.0 + 1e-9);
            assert!(p.pos_enu_m.x <= 20.0 + 0.02, "overshoot {}", p.pos_enu_m.x);
            prev_v = p.vel_enu_m_s;
        }
        assert!((p.pos_enu_m.x - 20.0).abs() < 1e-3 && p.vel_enu_m_s.norm() < 1e-3);
    }

    #[test]
    fn climb_respects_vertical_speed() {
        let mut p = Planner::at_rest(Vector3::zeros(), 0.0);
        let t = [target(0.0, 0.0, 10.0, None)];
        for _ in 0..300 {
            p.advance(&t, 0.1);
            assert!(p.vel_enu_m_s.z <= 1.0 + 1e-9);
        }
        assert!((p.pos_enu_m.z - 10.0).abs() < 1e-3);
    }

    #[test]
    fn fly_through_switches_without_stopping() {
        let mut p = Planner::at_rest(Vector3::zeros(), 0.0);
        let ts = [
            target(10.0, 0.0, 0.0, Some(1.0)),
            target(10.0, 10.0, 0.0, None),
        ];
        let mut i = 0;
        let mut min_speed_after_start = f64::INFINITY;
        for k in 0..1000 {
            i += p.advance(&ts[i..], 0.1);
            if k > 50 && i == 0 {
                min_speed_after_start = min_speed_after_start.min(p.vel_enu_m_s.norm());
            }
        }
        assert_eq!(i, 1);
        assert!(
            min_speed_after_start > 0.5,
            "slowed to {min_speed_after_start}"
        );
        assert!((p.pos_enu_m - Vector3::new(10.0, 10.0, 0.0)).norm() < 1e-2);
    }

    #[test]
    fn preview_matches_what_advance_does() {
        let p0 = Planner::at_rest(Vector3::zeros(), 0.0);
        let ts = [
            target(3.0, 1.0, 2.0, Some(0.5)),
            target(0.0, 4.0, 2.0, None),
        ];
        let mut out = vec![];
        p0.preview(&ts, 0.1, 50, &mut out);
        assert_eq!(out.len(), 51);
        let mut p = p0;
        let mut i = 0;
        for point in out.iter().skip(1) {
            i += p.advance(&ts[i..], 0.1);
            assert!((point.pos_enu_m - p.pos_enu_m).norm() < 1e-12);
        }
    }
}
