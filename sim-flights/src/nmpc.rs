//! Flights of any controller logged once per control period (the NMPC's evidence: tests,
//! figures, benchmarks), and their summary errors.

use crate::Plant;
use autopilot::control::nmpc::{ControllerKind, NmpcConfig, SwitcherConfig};
use autopilot::control::{CascadeConfig, RefPoint};
use nalgebra::{Vector2, Vector3};
use quad_model::{ix, Input4, State12};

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

/// Fly `periods` control periods of `ts_s`: `control(now, x, horizon)` returns the command,
/// which the plant holds for the period.
pub fn fly(
    plant: &mut Plant,
    ts_s: f64,
    horizon: usize,
    periods: usize,
    reference: impl Fn(f64) -> RefPoint,
    control: impl FnMut(f64, &State12, &[RefPoint]) -> Input4,
) -> Vec<LogRow> {
    fly_holding(plant, ts_s, horizon, periods, reference, control, |p, u| {
        p.step(u, ts_s)
    })
    .into_iter()
    .map(|(row, ())| row)
    .collect()
}

/// [`fly`] with the period's hold given: `hold(plant, u)` advances the plant over one period
/// with the command `u` and returns what it observed (e.g. the largest tilt inside the period).
pub fn fly_holding<T>(
    plant: &mut Plant,
    ts_s: f64,
    horizon: usize,
    periods: usize,
    reference: impl Fn(f64) -> RefPoint,
    mut control: impl FnMut(f64, &State12, &[RefPoint]) -> Input4,
    mut hold: impl FnMut(&mut Plant, &Input4) -> T,
) -> Vec<(LogRow, T)> {
    let mut refs = vec![reference(0.0); horizon + 1];
    let mut log = Vec::with_capacity(periods);
    for step in 0..periods {
        let now = step as f64 * ts_s;
        for (k, r) in refs.iter_mut().enumerate() {
            *r = reference(now + k as f64 * ts_s);
        }
        let x = *plant.state();
        let u = control(now, &x, &refs);
        let seen = hold(plant, &u);
        let row = LogRow {
            t_s: now,
            x,
            u,
            reference: refs[0],
        };
        log.push((row, seen));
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

/// Errors of `log`, with `cross_track(xy)` the distance to the intended path (for the letters:
/// `|p| quad_model::path::distance_to_polyline(p, &CORNERS_M)`).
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

/// Horizontal distance from `p` to the letters' polyline, m.
pub fn letters_cross_track_m(p: Vector2<f64>) -> f64 {
    quad_model::path::distance_to_polyline(p, &quad_model::letters::CORNERS_M)
}
