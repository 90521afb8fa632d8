//! Closed-loop flights of the linear MPC cascade on the plant, logged at every 1 kHz sub-step,
//! their path metrics, and one subsystem MPC on its own discrete linear model.

use crate::reference::letters_climbing;
use crate::{Plant, RATE_HZ};
use autopilot::control::subsystem::SubsystemMpc;
use autopilot::control::{Cascade, CascadeConfig, RefPoint};
use nalgebra::Vector3;
use quad_model::letters::COURSE_DURATION_S;
use quad_model::path::{distance_to_polyline, miss_distance_m};
use quad_model::state::StateExt;
use quad_model::trajectory::PolylineTrajectory;
use quad_model::{ix, Input4, Params, State12};

/// Everything a flight recorded.
#[derive(Clone, Debug, Default)]
pub struct FlightLog {
    /// Control times, s.
    pub t_s: Vec<f64>,
    /// State at each control time.
    pub x: Vec<State12>,
    /// Command of each control step.
    pub u: Vec<Input4>,
    /// Virtual inputs [w_x, w_y, w_z, w_yaw] of each step.
    pub w: Vec<[f64; 4]>,
    /// Reference at each control time.
    pub reference: Vec<RefPoint>,
    /// Extra-mass estimate at each control time.
    pub extra_mass_kg: Vec<Option<f64>>,
    /// Positions at every integration step (1 kHz) with their times.
    pub fine: Vec<(f64, Vector3<f64>)>,
    /// Largest tilt seen at any integration step, rad.
    pub max_tilt_rad: f64,
    /// Largest |roll| or |pitch| at any integration step (the per-axis limit is 0.035 rad).
    pub max_roll_pitch_rad: f64,
    /// Soft-constraint activations summed over the flight.
    pub softened: u64,
    /// Steps on the saturated-LQR fallback.
    pub fallbacks: u64,
}

/// Fly `duration_s` from the plant's state; `reference(t)` is the reference at time t (the
/// cascade sees the samples at t + k Ts for k = 0..=N when `preview`, otherwise only the
/// current one). The plant sees the command of each step for one control period.
pub fn fly(
    cascade: &mut Cascade,
    plant: &mut Plant,
    duration_s: f64,
    preview: bool,
    reference: &dyn Fn(f64) -> RefPoint,
) -> FlightLog {
    let ts = cascade.config().ts_s;
    let n = cascade.config().horizon;
    let sub = (ts * RATE_HZ).round().max(1.0) as usize;
    let dt = ts / sub as f64;
    let steps = (duration_s / ts).round() as usize;
    let mut log = FlightLog::default();
    let mut refs = vec![reference(0.0); n + 1];
    cascade.reset(plant.state());
    for k in 0..steps {
        let t = k as f64 * ts;
        if preview {
            for (j, r) in refs.iter_mut().enumerate() {
                *r = reference(t + j as f64 * ts);
            }
        } else {
            refs.truncate(1);
            refs[0] = reference(t);
        }
        let x = *plant.state();
        let out = cascade.step(t, &x, &refs);
        log.t_s.push(t);
        log.x.push(x);
        log.u.push(out.u);
        log.w.push(cascade.diagnostics().w);
        log.reference.push(refs[0]);
        log.extra_mass_kg.push(out.extra_mass_kg);
        log.softened += u64::from(out.softened);
        log.fallbacks += u64::from(out.fallback);
        // One plant step per integration step: the same input over the period, every sub-step
        // logged.
        for j in 0..sub {
            plant.step(&out.u, dt);
            let x = plant.state();
            log.fine.push((t + (j + 1) as f64 * dt, x.pos_enu_m()));
            log.max_tilt_rad = log.max_tilt_rad.max(x.tilt_rad());
            let rp = x[ix::ROLL].abs().max(x[ix::PITCH].abs());
            log.max_roll_pitch_rad = log.max_roll_pitch_rad.max(rp);
        }
    }
    log
}

/// The cascade's letters flight: a cascade built from `config` follows the letters' corner-speed
/// path in the course's 40 s, climbing ([`letters_climbing`]), with preview, for `duration_s`.
pub fn fly_letters(config: &CascadeConfig, plant: &mut Plant, duration_s: f64) -> FlightLog {
    let mut cascade = Cascade::new(config).expect("a valid configuration");
    let path = PolylineTrajectory::letters(COURSE_DURATION_S);
    fly(&mut cascade, plant, duration_s, true, &|t| {
        letters_climbing(&path, t)
    })
}

/// The letters flight measured against the polyline and the altitude ramp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathMetrics {
    /// RMS distance of the flown path to the polyline (1 kHz samples), m.
    pub cross_rms_m: f64,
    /// Largest distance to the polyline, m.
    pub cross_max_m: f64,
    /// Worst over corners of the distance from the corner to the flown path, m.
    pub corner_miss_m: f64,
    /// RMS of z minus the altitude reference, m.
    pub alt_rms_m: f64,
    /// Largest tilt, rad.
    pub max_tilt_rad: f64,
}

/// Offset-free figures of merit: the worst altitude drop below the reference and the last time the
/// altitude error was above `band_m`.
pub fn altitude_recovery(log: &FlightLog, z_ref: &dyn Fn(f64) -> f64, band_m: f64) -> (f64, f64) {
    let mut drop: f64 = 0.0;
    let mut last_out = 0.0;
    for (t, p) in &log.fine {
        let e = p[2] - z_ref(*t);
        drop = drop.max(-e);
        if e.abs() > band_m {
            last_out = *t;
        }
    }
    (drop, last_out)
}

/// Metrics of a flight along `corners` with altitude reference `z_ref(t)`: cross-track and
/// corner miss as the launcher's summary measures them ([`quad_model::path`]), at 1 kHz.
pub fn path_metrics(
    log: &FlightLog,
    corners: &[(f64, f64)],
    z_ref: &dyn Fn(f64) -> f64,
) -> PathMetrics {
    let mut sum2 = 0.0;
    let mut max: f64 = 0.0;
    let mut alt2 = 0.0;
    for (t, p) in &log.fine {
        let d = distance_to_polyline(*p, corners);
        sum2 += d * d;
        max = max.max(d);
        let e = p[2] - z_ref(*t);
        alt2 += e * e;
    }
    let flown: Vec<Vector3<f64>> = log.fine.iter().map(|(_, p)| *p).collect();
    let count = log.fine.len().max(1) as f64;
    PathMetrics {
        cross_rms_m: (sum2 / count).sqrt(),
        cross_max_m: max,
        corner_miss_m: corners
            .iter()
            .map(|c| miss_distance_m(*c, &flown))
            .fold(0.0, f64::max),
        alt_rms_m: (alt2 / count).sqrt(),
        max_tilt_rad: log.max_tilt_rad,
    }
}

/// One subsystem MPC closing the loop on its own discrete linear model from `x0` towards the
/// constant output reference `r`: the outputs and the inputs of each step.
pub fn linear_response(
    mpc: &mut SubsystemMpc,
    x0: &[f64],
    r: f64,
    steps: usize,
) -> (Vec<f64>, Vec<f64>) {
    let axis = mpc.setup().axis;
    let (a, b) =
        quad_model::Subsystem::at_hover(&Params::nominal(), axis).discrete(mpc.setup().ts_s);
    let mut x = nalgebra::DVector::from_column_slice(x0);
    let refs = vec![r; mpc.setup().horizon + 1];
    let (mut y, mut w) = (vec![x[axis.output_index()]], Vec::new());
    for _ in 0..steps {
        let out = mpc.step(x.as_slice(), &refs, 0.0);
        x = &a * &x + &b * out.w;
        y.push(x[axis.output_index()]);
        w.push(out.w);
    }
    (y, w)
}

/// Time (s) after which `y` (sampled every `ts_s` from t = 0) stays within `tol` of `r`.
pub fn settling_time(y: &[f64], r: f64, tol: f64, ts_s: f64) -> f64 {
    y.iter()
        .rposition(|v| (v - r).abs() > tol)
        .map_or(0.0, |i| (i + 1) as f64 * ts_s)
}
