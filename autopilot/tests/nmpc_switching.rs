//! Switching between the linear cascade and the NMPC is bumpless, on the ground and in flight.

use autopilot::control::nmpc::{ControllerKind, Source, Switcher, SwitcherConfig};
use autopilot::control::RefPoint;
use nalgebra::Vector3;
use quad_model::Input4;
use sim_flights::nmpc::{fly, offline_config};
use sim_flights::nominal_plant;
use sim_flights::reference::letters_reference;

const TS: f64 = 0.1;
/// The default transfer rate: one normal step of the cascade.
const RATE: f64 = 0.25;

/// Fly with the controller selected by `schedule(step)`; returns the commands and sources.
fn fly_schedule(
    config: &SwitcherConfig,
    periods: usize,
    reference: fn(f64) -> RefPoint,
    schedule: impl Fn(usize) -> ControllerKind,
) -> (Vec<Input4>, Vec<(Source, bool)>) {
    let mut sw = Switcher::new(config).unwrap();
    let mut sources = Vec::new();
    let mut step = 0;
    let log = fly(
        &mut nominal_plant(),
        TS,
        config.nmpc.horizon,
        periods,
        reference,
        |t, x, r| {
            sw.set_kind(schedule(step));
            step += 1;
            let out = sw.step(t, x, r);
            sources.push((out.source, out.transferring));
            out.u
        },
    );
    (log.iter().map(|row| row.u).collect(), sources)
}

fn jump(u: &[Input4], k: usize) -> f64 {
    (u[k] - u[k - 1]).amax()
}

/// Largest per-rotor jump in the `window` steps from `k`.
fn max_jump(u: &[Input4], k: usize, window: usize) -> f64 {
    (k..k + window).map(|i| jump(u, i)).fold(0.0, f64::max)
}

fn ground(_t: f64) -> RefPoint {
    RefPoint {
        pos_enu_m: Vector3::zeros(),
        yaw_rad: 0.0,
    }
}

fn config(rate: f64) -> SwitcherConfig {
    SwitcherConfig {
        transfer_rate_per_step: rate,
        ..offline_config(ControllerKind::Linear, 50)
    }
}

#[test]
fn switching_in_flight_is_bumpless() {
    // Linear, then nonlinear from 10 s, linear again from 20 s, nonlinear from 30 s.
    let switches = [100, 200, 300];
    let schedule = |k: usize| match k {
        k if k < 100 => ControllerKind::Linear,
        k if k < 200 => ControllerKind::Nonlinear,
        k if k < 300 => ControllerKind::Linear,
        _ => ControllerKind::Nonlinear,
    };
    let (u, sources) = fly_schedule(&config(RATE), 400, letters_reference, schedule);
    let (raw, _) = fly_schedule(&config(10.0), 400, letters_reference, schedule);
    // "One normal step": the largest jump either controller makes on its own over the same
    // stretch of the same flight.
    let (lin, _) = fly_schedule(&config(RATE), 400, letters_reference, |_| {
        ControllerKind::Linear
    });
    let (nl, _) = fly_schedule(&config(RATE), 400, letters_reference, |_| {
        ControllerKind::Nonlinear
    });
    let mut raw_breaks = 0;
    for &k in &switches {
        assert_ne!(sources[k - 1], sources[k + 1]);
        let len = (k..400).take_while(|&i| sources[i].1).count();
        let normal = max_jump(&lin, k - 10, 20 + len).max(max_jump(&nl, k - 10, 20 + len));
        let during = max_jump(&u, k, len + 1);
        let rawj = max_jump(&raw, k, len + 1);
        eprintln!("switch {k}: transfer {len} steps, max jump {during:.4}, raw {rawj:.4}, normal {normal:.4}");
        // One normal step, with 10 % for the 2 %-per-step growth of the slew allowance.
        let bound = normal.max(RATE) * 1.1;
        assert!(during <= bound, "switch at {k}: jump {during} vs {bound}");
        assert!(len <= 50, "switch at {k}: transfer took {len} steps");
        raw_breaks += usize::from(rawj > bound);
    }
    // The test can tell: switching without the transfer breaks the same bound (not at every
    // switch: where the two controllers agree, a raw switch is smooth too).
    assert!(raw_breaks >= 1);
}

#[test]
fn switching_on_the_ground_is_bumpless() {
    let schedule = |k: usize| match k {
        k if k < 20 => ControllerKind::Linear,
        k if k < 40 => ControllerKind::Nonlinear,
        _ => ControllerKind::Linear,
    };
    let (u, sources) = fly_schedule(&config(RATE), 60, ground, schedule);
    assert_eq!(sources[19].0, Source::Linear);
    assert_eq!(sources[20].0, Source::Nonlinear);
    assert_eq!(sources[40].0, Source::Linear);
    // At rest both controllers hold the hover trim, so nothing may move at the switches.
    assert!(max_jump(&u, 1, 59) < 1e-6, "{}", max_jump(&u, 1, 59));
}

fn takeoff(_t: f64) -> RefPoint {
    RefPoint {
        pos_enu_m: Vector3::new(0.0, 0.0, 1.0),
        yaw_rad: 0.0,
    }
}

#[test]
fn switching_at_takeoff_is_bumpless() {
    // On the ground with a 1 m climb commanded: the controllers disagree most here.
    for (first, second) in [
        (ControllerKind::Linear, ControllerKind::Nonlinear),
        (ControllerKind::Nonlinear, ControllerKind::Linear),
    ] {
        let schedule = |k: usize| if k < 1 { first } else { second };
        let (u, sources) = fly_schedule(&config(RATE), 40, takeoff, schedule);
        let (raw, _) = fly_schedule(&config(10.0), 40, takeoff, schedule);
        let len = (1..40).take_while(|&i| sources[i].1).count();
        let during = max_jump(&u, 1, len + 1);
        let rawj = max_jump(&raw, 1, len + 1);
        eprintln!(
            "takeoff {first:?} -> {second:?}: transfer {len}, jump {during:.4}, raw {rawj:.4}"
        );
        assert!(during <= RATE * 1.02f64.powi(len as i32) + 1e-9);
        assert!(rawj > 1.5 * RATE);
    }
}
