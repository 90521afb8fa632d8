//! In-process closed-loop flights of the cascade on the nonlinear model (RK4 at 1 kHz, the input
//! held over each control period), and the letters metrics. Used by the tests, the figures and
//! the benches; no MAVLink, no clocks.

use super::trajectory::{distance_to_polyline, PolylineTrajectory};
use super::{Cascade, RefPoint};
use nalgebra::Vector3;
use quad_model::state::StateExt;
use quad_model::{rk4_step, Input4, Params, State12};

/// The letters reference the cascade's flights use: `path` in the plane (its corner-speed
/// profile), climbing 1 m over the first 40 s.
pub fn letters_climbing(path: &PolylineTrajectory, t_s: f64) -> RefPoint {
    let (x, y) = path.position(t_s);
    RefPoint {
        pos_enu_m: Vector3::new(x, y, (t_s / 40.0).min(1.0)),
        yaw_rad: 0.0,
    }
}

/// The simulated vehicle: its true parameters and a rotor bias added to every command.
#[derive(Clone, Debug)]
pub struct Plant {
    /// True parameters (nominal, or with a payload).
    pub params: Params,
    /// Added to all four rotor commands before the model's clip (the course's `BIAS`).
    pub rotor_bias: f64,
    /// Per-rotor offsets added as well (an imbalance: a constant moment on x, y or yaw).
    pub rotor_offsets: Input4,
}

impl Default for Plant {
    fn default() -> Self {
        Self {
            params: Params::nominal(),
            rotor_bias: 0.0,
            rotor_offsets: Input4::zeros(),
        }
    }
}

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

/// Fly `duration_s` from `x0`; `reference(t)` is the reference at time t (the cascade sees the
/// samples at t + k Ts for k = 0..=N when `preview`, otherwise only the current one).
pub fn fly(
    cascade: &mut Cascade,
    plant: &Plant,
    x0: State12,
    duration_s: f64,
    preview: bool,
    reference: &dyn Fn(f64) -> RefPoint,
) -> FlightLog {
    let ts = cascade.config().ts_s;
    let n = cascade.config().horizon;
    let sub = (ts / 1e-3).round().max(1.0) as usize;
    let dt = ts / sub as f64;
    let steps = (duration_s / ts).round() as usize;
    let mut log = FlightLog::default();
    let mut refs = vec![reference(0.0); n + 1];
    let mut x = x0;
    cascade.reset(&x);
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
        let out = cascade.step(t, &x, &refs);
        log.t_s.push(t);
        log.x.push(x);
        log.u.push(out.u);
        log.w.push(cascade.diagnostics().w);
        log.reference.push(refs[0]);
        log.extra_mass_kg.push(out.extra_mass_kg);
        log.softened += u64::from(out.softened);
        log.fallbacks += u64::from(out.fallback);
        let u = out.u.add_scalar(plant.rotor_bias) + plant.rotor_offsets;
        for j in 0..sub {
            x = rk4_step(&plant.params, &x, &u, &Vector3::zeros(), dt);
            log.fine.push((t + (j + 1) as f64 * dt, x.pos_enu_m()));
            log.max_tilt_rad = log.max_tilt_rad.max(x.tilt_rad());
            let rp = x[quad_model::ix::ROLL]
                .abs()
                .max(x[quad_model::ix::PITCH].abs());
            log.max_roll_pitch_rad = log.max_roll_pitch_rad.max(rp);
        }
    }
    log
}

/// The letters flight measured against the polyline and the altitude ramp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathMetrics {
    /// RMS distance of the flown path to the polyline (1 kHz samples), m.
    pub cross_rms_m: f64,
    /// Largest distance to the polyline, m.
    pub cross_max_m: f64,
    /// Worst over corners of the distance from the corner to the nearest flown point, m.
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

/// Metrics of a flight along `corners` with altitude reference `z_ref(t)`.
pub fn path_metrics(
    log: &FlightLog,
    corners: &[(f64, f64)],
    z_ref: &dyn Fn(f64) -> f64,
) -> PathMetrics {
    let mut sum2 = 0.0;
    let mut max: f64 = 0.0;
    let mut alt2 = 0.0;
    let mut nearest = vec![f64::INFINITY; corners.len()];
    for (t, p) in &log.fine {
        let d = distance_to_polyline((p[0], p[1]), corners);
        sum2 += d * d;
        max = max.max(d);
        let e = p[2] - z_ref(*t);
        alt2 += e * e;
        for (c, best) in corners.iter().zip(nearest.iter_mut()) {
            let dc = ((p[0] - c.0).powi(2) + (p[1] - c.1).powi(2)).sqrt();
            *best = best.min(dc);
        }
    }
    let count = log.fine.len().max(1) as f64;
    PathMetrics {
        cross_rms_m: (sum2 / count).sqrt(),
        cross_max_m: max,
        corner_miss_m: nearest.iter().copied().fold(0.0, f64::max),
        alt_rms_m: (alt2 / count).sqrt(),
        max_tilt_rad: log.max_tilt_rad,
    }
}

/// One subsystem MPC closing the loop on its own discrete linear model from `x0` towards the
/// constant output reference `r`: the outputs and the inputs of each step.
pub fn linear_response(
    mpc: &mut super::subsystem::SubsystemMpc,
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
