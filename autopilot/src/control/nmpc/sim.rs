//! In-process flights for the evidence (tests, figures, benchmarks): the nonlinear plant with
//! 1 kHz RK4 and zero-order hold per control period, the time-parametrised letters and the step.
//!
//! Deterministic and clock-free like the rest of the core: time is the loop counter.

use super::{ControllerKind, NmpcConfig, SwitcherConfig};
use crate::control::{CascadeConfig, RefPoint};
use nalgebra::{Vector2, Vector3};
use quad_model::letters::{cumulative_length_m, CORNERS_M, COURSE_DURATION_S};
use quad_model::{ix, rk4_step, Input4, Params, State12};

/// The letters at the course's pace: the reference moves along the corners at constant speed
/// (11.91 m in 40 s) instead of jumping to the segment end, and climbs z = t / 40 to 1 m.
pub fn letters_reference(t_s: f64) -> RefPoint {
    let s = cumulative_length_m();
    let total = s[14];
    let t = t_s.clamp(0.0, COURSE_DURATION_S);
    let along = total * t / COURSE_DURATION_S;
    let i = (1..15).find(|&i| s[i] >= along).unwrap_or(14);
    let frac = if s[i] > s[i - 1] {
        (along - s[i - 1]) / (s[i] - s[i - 1])
    } else {
        1.0
    };
    let (a, b) = (CORNERS_M[i - 1], CORNERS_M[i]);
    RefPoint {
        pos_enu_m: Vector3::new(
            a.0 + frac * (b.0 - a.0),
            a.1 + frac * (b.1 - a.1),
            t / COURSE_DURATION_S,
        ),
        yaw_rad: 0.0,
    }
}

/// Distance from `p` to the letters' polyline, m.
pub fn letters_cross_track_m(p: Vector2<f64>) -> f64 {
    (1..15)
        .map(|i| {
            let a = Vector2::new(CORNERS_M[i - 1].0, CORNERS_M[i - 1].1);
            let b = Vector2::new(CORNERS_M[i].0, CORNERS_M[i].1);
            segment_distance(p, a, b)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Distance from `p` to the segment `a`-`b`.
pub fn segment_distance(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let ab = b - a;
    let t = if ab.norm_squared() > 0.0 {
        ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// The 2 m / 45 degree step: from rest at the origin to (2, 2, 2) m and 45 degrees of yaw at t = 0.
pub fn step_reference(_t_s: f64) -> RefPoint {
    RefPoint {
        pos_enu_m: Vector3::new(2.0, 2.0, 2.0),
        yaw_rad: std::f64::consts::FRAC_PI_4,
    }
}

/// The nonlinear plant: true parameters (possibly with payload) and a rotor bias added to
/// every command before the clip, as in the course's `sim`.
#[derive(Clone, Debug)]
pub struct Plant {
    /// True vehicle.
    pub params: Params,
    /// Added to every rotor command.
    pub rotor_bias: f64,
    /// True state.
    pub x: State12,
}

impl Plant {
    /// Nominal vehicle at rest at the origin.
    pub fn nominal() -> Self {
        Self {
            params: Params::nominal(),
            rotor_bias: 0.0,
            x: State12::zeros(),
        }
    }

    /// Hold `u` for `ts_s`, integrated with RK4 at 1 kHz.
    pub fn advance(&mut self, u: &Input4, ts_s: f64) {
        let steps = (ts_s * 1000.0).round().max(1.0) as usize;
        let h = ts_s / steps as f64;
        let ub = u.add_scalar(self.rotor_bias);
        for _ in 0..steps {
            self.x = rk4_step(&self.params, &self.x, &ub, &Vector3::zeros(), h);
        }
    }
}

/// A switcher configuration for offline flights: no solver time limit in either controller, so
/// the outcome is the same on a loaded machine (the limit stays in force on the vehicle).
pub fn offline_config(initial: ControllerKind, horizon: usize) -> SwitcherConfig {
    SwitcherConfig {
        cascade: CascadeConfig::offline(),
        nmpc: NmpcConfig {
            horizon,
            time_limit_s: None,
            ..NmpcConfig::default()
        },
        initial,
        ..SwitcherConfig::default()
    }
}

/// One logged period.
#[derive(Clone, Debug)]
pub struct LogRow {
    /// Time at the start of the period, s.
    pub t_s: f64,
    /// True state at that time.
    pub x: State12,
    /// Command applied over the period.
    pub u: Input4,
    /// Reference at that time.
    pub reference: RefPoint,
}

/// Fly `periods` control periods: `control(now, x, horizon)` returns the command.
pub fn fly(
    plant: &mut Plant,
    ts_s: f64,
    horizon: usize,
    periods: usize,
    reference: impl Fn(f64) -> RefPoint,
    mut control: impl FnMut(f64, &State12, &[RefPoint]) -> Input4,
) -> Vec<LogRow> {
    let mut refs = vec![reference(0.0); horizon + 1];
    let mut log = Vec::with_capacity(periods);
    for step in 0..periods {
        let now = step as f64 * ts_s;
        for (k, r) in refs.iter_mut().enumerate() {
            *r = reference(now + k as f64 * ts_s);
        }
        let x = plant.x;
        let u = control(now, &x, &refs);
        log.push(LogRow {
            t_s: now,
            x,
            u,
            reference: refs[0],
        });
        plant.advance(&u, ts_s);
    }
    log
}

/// Summary errors of a logged flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightErrors {
    /// RMS horizontal distance to the path, m.
    pub cross_track_rms_m: f64,
    /// Largest horizontal distance to the path, m.
    pub cross_track_max_m: f64,
    /// RMS altitude error against the reference, m.
    pub altitude_rms_m: f64,
    /// RMS 3-D distance to the reference point of the same time, m.
    pub position_rms_m: f64,
    /// Lowest and highest rotor command.
    pub u_range: (f64, f64),
}

/// Errors of `log`, with `cross_track(xy)` the distance to the intended path.
pub fn errors(log: &[LogRow], cross_track: impl Fn(Vector2<f64>) -> f64) -> FlightErrors {
    let n = log.len().max(1) as f64;
    let mut ct2 = 0.0;
    let mut ctmax: f64 = 0.0;
    let mut alt2 = 0.0;
    let mut pos2 = 0.0;
    let mut u_range = (f64::INFINITY, f64::NEG_INFINITY);
    for row in log {
        let ct = cross_track(Vector2::new(row.x[ix::X], row.x[ix::Y]));
        ct2 += ct * ct;
        ctmax = ctmax.max(ct);
        let dz = row.x[ix::Z] - row.reference.pos_enu_m[2];
        alt2 += dz * dz;
        let p: Vector3<f64> = row.x.fixed_rows::<3>(ix::X).into();
        pos2 += (p - row.reference.pos_enu_m).norm_squared();
        for &v in row.u.iter() {
            u_range = (u_range.0.min(v), u_range.1.max(v));
        }
    }
    FlightErrors {
        cross_track_rms_m: (ct2 / n).sqrt(),
        cross_track_max_m: ctmax,
        altitude_rms_m: (alt2 / n).sqrt(),
        position_rms_m: (pos2 / n).sqrt(),
        u_range,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_reference_follows_the_corners_at_the_course_pace() {
        let start = letters_reference(0.0);
        assert!(start.pos_enu_m.norm() < 1e-12);
        let end = letters_reference(40.0);
        assert!((end.pos_enu_m - Vector3::new(3.5, 1.0, 1.0)).norm() < 1e-9);
        // Every reference point lies on the path.
        for i in 0..400 {
            let r = letters_reference(i as f64 * 0.1);
            let d = letters_cross_track_m(Vector2::new(r.pos_enu_m[0], r.pos_enu_m[1]));
            assert!(d < 1e-9, "t = {}: {d}", i as f64 * 0.1);
        }
        // Constant speed: 11.9142 m / 40 s.
        let a = letters_reference(1.0).pos_enu_m;
        let b = letters_reference(2.0).pos_enu_m;
        let v = ((b - a).xy()).norm();
        assert!((v - 11.9142 / 40.0).abs() < 1e-3, "{v}");
    }
}
