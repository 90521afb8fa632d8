//! Flights in the px4 envelope: test references at PX4's default limits, a flight loop that
//! watches tilt and rotor commands at the plant's 1 kHz, and the metrics the envelope tests and
//! figures judge.
//!
//! The references here are *test references*, not the autopilot's planner: straight rest-to-rest
//! moves (and velocity steps) with a trapezoidal speed profile at `v_max` / `a_max`, made
//! jerk-limited by a moving average of length `a_max / jerk` (the average of a monotone profile
//! is monotone, so a rest-to-rest move never overshoots its end). PX4 defaults (v1.15,
//! `multicopter_autonomous_params.yaml`): `MPC_XY_CRUISE` 5 m/s, `MPC_ACC_HOR` 3 m/s²,
//! `MPC_JERK_AUTO` 4 m/s³.

use crate::Plant;
use autopilot::control::envelope::tilt_rad;
use autopilot::control::nmpc::{ControllerKind, NmpcConfig, SwitcherConfig};
use autopilot::control::{CascadeConfig, EnvelopeConfig, RefPoint};
use nalgebra::Vector3;
use quad_model::{ix, Input4, State12};

/// Both controllers in the px4 envelope (PX4's defaults) for offline flights: no solver time
/// limit, so a loaded machine cannot change the outcome; the NMPC selected, the cascade its
/// fallback.
pub fn px4_switcher_config() -> SwitcherConfig {
    let env = EnvelopeConfig::default();
    SwitcherConfig {
        cascade: CascadeConfig::px4(),
        nmpc: NmpcConfig {
            time_limit_s: None,
            ..NmpcConfig::px4(env.tilt_max_rad, env.vel_xy_max_m_s)
        },
        initial: ControllerKind::Nonlinear,
        ..SwitcherConfig::default()
    }
}

/// Speed, acceleration and jerk limits of a test reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Cruise speed, m/s.
    pub v_max: f64,
    /// Acceleration, m/s².
    pub a_max: f64,
    /// Jerk, m/s³.
    pub jerk: f64,
}

impl Limits {
    /// PX4's horizontal auto defaults: `MPC_XY_CRUISE` 5, `MPC_ACC_HOR` 3, `MPC_JERK_AUTO` 4.
    pub const PX4_XY: Limits = Limits {
        v_max: 5.0,
        a_max: 3.0,
        jerk: 4.0,
    };

    /// The same at another speed (offboard velocity setpoints).
    pub fn at_speed(self, v_max: f64) -> Limits {
        Limits { v_max, ..self }
    }
}

/// Distance along a trapezoidal rest-to-rest move of length `d` at time `t` (no jerk limit).
fn trapezoid(d: f64, lim: &Limits, t: f64) -> f64 {
    if t <= 0.0 {
        return 0.0;
    }
    let v = lim.v_max.min((d * lim.a_max).sqrt());
    let ta = v / lim.a_max;
    let tc = (d - v * ta) / v;
    if t < ta {
        0.5 * lim.a_max * t * t
    } else if t < ta + tc {
        0.5 * v * ta + v * (t - ta)
    } else if t < 2.0 * ta + tc {
        let r = 2.0 * ta + tc - t;
        d - 0.5 * lim.a_max * r * r
    } else {
        d
    }
}

/// Distance of a velocity step to `v_max` from rest at time `t` (no jerk limit).
fn ramp(lim: &Limits, t: f64) -> f64 {
    let t = t.max(0.0);
    let ta = lim.v_max / lim.a_max;
    if t < ta {
        0.5 * lim.a_max * t * t
    } else {
        0.5 * lim.v_max * ta + lim.v_max * (t - ta)
    }
}

/// The jerk limit: `f` averaged over the window `a_max / jerk` before `t` (16 samples).
fn smoothed(lim: &Limits, t: f64, f: impl Fn(f64) -> f64) -> f64 {
    const SAMPLES: usize = 16;
    let w = lim.a_max / lim.jerk;
    (0..SAMPLES)
        .map(|i| f(t - w * (i as f64 + 0.5) / SAMPLES as f64))
        .sum::<f64>()
        / SAMPLES as f64
}

/// A chain of straight rest-to-rest moves through `points` (a step, a square mission that stops
/// at every corner), starting at t = 0, with the yaw held at `yaw_rad`.
#[derive(Clone, Debug)]
pub struct Moves {
    points: Vec<Vector3<f64>>,
    starts: Vec<f64>,
    lim: Limits,
    yaw_rad: f64,
}

impl Moves {
    /// Moves from `points[0]` through the rest at `lim`.
    pub fn new(points: &[Vector3<f64>], lim: Limits, yaw_rad: f64) -> Self {
        let mut starts = vec![0.0];
        for w in points.windows(2) {
            let d = (w[1] - w[0]).norm();
            let v = lim.v_max.min((d * lim.a_max).sqrt());
            let duration = if d > 0.0 {
                2.0 * v / lim.a_max + (d - v * v / lim.a_max) / v
            } else {
                0.0
            };
            // the smoothing window delays each arrival; the next leg waits for it
            let last = *starts.last().unwrap_or(&0.0);
            starts.push(last + duration + lim.a_max / lim.jerk);
        }
        Self {
            points: points.to_vec(),
            starts,
            lim,
            yaw_rad,
        }
    }

    /// When the last move has come to rest, s.
    pub fn end_s(&self) -> f64 {
        *self.starts.last().unwrap_or(&0.0)
    }

    /// The corners, first to last.
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.points
    }

    /// The reference at `t`.
    pub fn at(&self, t: f64) -> RefPoint {
        let leg = self.starts[..self.starts.len() - 1]
            .iter()
            .rposition(|&s| t >= s)
            .unwrap_or(0);
        let (a, b) = match (self.points.get(leg), self.points.get(leg + 1)) {
            (Some(a), Some(b)) => (*a, *b),
            (Some(a), None) => (*a, *a),
            _ => (Vector3::zeros(), Vector3::zeros()),
        };
        let d = (b - a).norm();
        let s = smoothed(&self.lim, t - self.starts[leg], |tt| {
            trapezoid(d, &self.lim, tt)
        });
        let dir = (b - a).try_normalize(1e-12).unwrap_or_else(Vector3::zeros);
        RefPoint {
            pos_enu_m: a + dir * s,
            yaw_rad: self.yaw_rad,
        }
    }
}

/// An offboard-style velocity step: from rest at `from`, accelerate along `dir` to `lim.v_max`
/// and keep it (the reference position integrates the setpoint, as our offboard mode does).
pub fn velocity_step(from: Vector3<f64>, dir: Vector3<f64>, lim: Limits, t: f64) -> RefPoint {
    let s = smoothed(&lim, t, |tt| ramp(&lim, tt));
    RefPoint {
        pos_enu_m: from + dir.normalize() * s,
        yaw_rad: 0.0,
    }
}

/// One control period of an envelope flight.
#[derive(Clone, Debug)]
pub struct Row {
    /// Time at the start of the period, s.
    pub t_s: f64,
    /// True state then.
    pub x: State12,
    /// Command over the period.
    pub u: Input4,
    /// Reference then.
    pub reference: RefPoint,
    /// Largest tilt from vertical over the period's 1 kHz steps, rad.
    pub tilt_max_rad: f64,
}

/// Fly `periods` periods like [`crate::nmpc::fly`], stepping the plant at 1 kHz inside each to
/// record the largest tilt.
pub fn fly(
    plant: &mut Plant,
    ts_s: f64,
    horizon: usize,
    periods: usize,
    reference: impl Fn(f64) -> RefPoint,
    control: impl FnMut(f64, &State12, &[RefPoint]) -> Input4,
) -> Vec<Row> {
    let sub = (ts_s * crate::RATE_HZ).round().max(1.0) as usize;
    let hold = |p: &mut Plant, u: &Input4| {
        let s = p.state();
        let mut tilt = tilt_rad(s[ix::ROLL], s[ix::PITCH]);
        for _ in 0..sub {
            p.step(u, ts_s / sub as f64);
            let s = p.state();
            tilt = tilt.max(tilt_rad(s[ix::ROLL], s[ix::PITCH]));
        }
        tilt
    };
    crate::nmpc::fly_holding(plant, ts_s, horizon, periods, reference, control, hold)
        .into_iter()
        .map(|(r, tilt_max_rad)| Row {
            t_s: r.t_s,
            x: r.x,
            u: r.u,
            reference: r.reference,
            tilt_max_rad,
        })
        .collect()
}

/// What the envelope tests judge in a flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// Largest tilt from vertical, rad (1 kHz).
    pub tilt_max_rad: f64,
    /// Lowest and highest rotor command.
    pub u_range: (f64, f64),
    /// Largest distance from the reference's straight legs (horizontal and vertical), m.
    pub path_error_max_m: f64,
    /// Largest 3-D distance to the reference of the same time, m.
    pub lag_max_m: f64,
}

/// The summary of `log` with `legs` the corners of the intended path.
pub fn summary(log: &[Row], legs: &[Vector3<f64>]) -> Summary {
    let mut s = Summary {
        tilt_max_rad: 0.0,
        u_range: (f64::INFINITY, f64::NEG_INFINITY),
        path_error_max_m: 0.0,
        lag_max_m: 0.0,
    };
    for row in log {
        s.tilt_max_rad = s.tilt_max_rad.max(row.tilt_max_rad);
        for &v in row.u.iter() {
            s.u_range = (s.u_range.0.min(v), s.u_range.1.max(v));
        }
        let p: Vector3<f64> = row.x.fixed_rows::<3>(ix::X).into();
        s.path_error_max_m = s.path_error_max_m.max(distance_to_legs(&p, legs));
        s.lag_max_m = s.lag_max_m.max((p - row.reference.pos_enu_m).norm());
    }
    s
}

/// Distance from `p` to the polyline through `legs`, m.
pub fn distance_to_legs(p: &Vector3<f64>, legs: &[Vector3<f64>]) -> f64 {
    if legs.len() < 2 {
        return legs.first().map_or(0.0, |a| (p - a).norm());
    }
    legs.windows(2)
        .map(|w| {
            let ab = w[1] - w[0];
            let t = if ab.norm_squared() > 0.0 {
                ((p - w[0]).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (p - (w[0] + ab * t)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Hovering at `p` (level, at rest): where the envelope flights start.
pub fn hover_at(p: Vector3<f64>) -> State12 {
    let mut x = State12::zeros();
    x.fixed_rows_mut::<3>(ix::X).copy_from(&p);
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_ends_where_it_should_without_overshoot_at_the_limits() {
        let lim = Limits::PX4_XY;
        let m = Moves::new(&[Vector3::zeros(), Vector3::new(10.0, 0.0, 0.0)], lim, 0.0);
        let dt = 0.01;
        let mut prev = m.at(0.0).pos_enu_m[0];
        let mut v_prev = 0.0;
        for k in 1..=((m.end_s() + 1.0) / dt) as usize {
            let x = m.at(k as f64 * dt).pos_enu_m[0];
            let v = (x - prev) / dt;
            assert!(
                x <= 10.0 + 1e-9 && v >= -1e-9 && v <= lim.v_max + 1e-6,
                "t {k}: {x} {v}"
            );
            assert!(
                ((v - v_prev) / dt).abs() <= lim.a_max * 1.05,
                "acceleration at {k}"
            );
            prev = x;
            v_prev = v;
        }
        assert!((prev - 10.0).abs() < 1e-9);
    }
}
