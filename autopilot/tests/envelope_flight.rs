//! Both controllers in the px4 envelope on the nonlinear plant (1 kHz RK4, ZOH per period),
//! issue 12's acceptance flights: velocity steps of 2 and 5 m/s, a 10 m position step, a 5 m/s
//! square of 50 m legs; tilt within MPC_TILTMAX_AIR and rotor commands in [0, 1.5] throughout.
//!
//! The references are sim-flights' test references at PX4's default limits (trapezoids made
//! jerk-limited, the square stopping at each corner), not the autopilot's planner: these tests
//! judge the controllers alone.

use autopilot::control::nmpc::Switcher;
use autopilot::control::{Cascade, EnvelopeConfig, RefPoint};
use nalgebra::Vector3;
use quad_model::{ix, State12};
use sim_flights::envelope::{
    fly, hover_at, px4_switcher_config, summary, velocity_step, Limits, Moves, Row, Summary,
};
use sim_flights::Truth;

const TS: f64 = 0.1;
const ALT_M: f64 = 10.0;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Linear,
    Nonlinear,
}

/// Fly `reference` from hover at its start; returns the log and the NMPC's fallback count.
fn flight(kind: Kind, seconds: f64, reference: impl Fn(f64) -> RefPoint) -> (Vec<Row>, u64) {
    let start = hover_at(reference(0.0).pos_enu_m);
    let mut plant = Truth::default().plant_at(start);
    let periods = (seconds / TS).round() as usize;
    let c = px4_switcher_config();
    match kind {
        Kind::Linear => {
            let mut cascade = Cascade::new(&c.cascade).unwrap();
            cascade.reset(&start);
            let n = c.cascade.horizon;
            let log = fly(&mut plant, TS, n, periods, reference, |t, x, r| {
                cascade.step(t, x, r).u
            });
            (log, 0)
        }
        Kind::Nonlinear => {
            let mut sw = Switcher::new(&c).unwrap();
            sw.rearm(&start);
            let n = c.nmpc.horizon;
            let log = fly(&mut plant, TS, n, periods, reference, |t, x, r| {
                sw.step(t, x, r).u
            });
            (log, sw.stats().fallbacks)
        }
    }
}

/// Tilt within MPC_TILTMAX_AIR and rotor commands in [0, 1.5].
fn assert_envelope(kind: Kind, what: &str, s: &Summary) {
    let tilt_max = EnvelopeConfig::default().tilt_max_rad;
    assert!(
        s.tilt_max_rad <= tilt_max,
        "{kind:?} {what}: tilt {:.1} deg over {:.0}",
        s.tilt_max_rad.to_degrees(),
        tilt_max.to_degrees()
    );
    assert!(
        s.u_range.0 >= 0.0 && s.u_range.1 <= 1.5,
        "{kind:?} {what}: rotor commands {:?}",
        s.u_range
    );
}

fn velocity(x: &State12) -> Vector3<f64> {
    x.fixed_rows::<3>(ix::VX).into()
}

fn check_velocity_steps(kind: Kind) {
    let start = Vector3::new(0.0, 0.0, ALT_M);
    for (v, dir) in [
        (2.0, Vector3::new(1.0, 0.0, 0.0)),
        (5.0, Vector3::new(1.0, 0.0, 0.0)),
        (5.0, Vector3::new(-0.6, 0.8, 0.0)),
    ] {
        let lim = Limits::PX4_XY.at_speed(v);
        let seconds = v / lim.a_max + 10.0;
        let (log, fallbacks) = flight(kind, seconds, |t| velocity_step(start, dir, lim, t));
        let what = format!("{v} m/s along {dir:?}");
        assert_envelope(kind, &what, &summary(&log, &[]));
        // the last 3 s: the speed along the setpoint within 5 %, the altitude held
        let tail = &log[log.len() - 30..];
        for row in tail {
            let along = velocity(&row.x).dot(&dir.normalize());
            assert!(
                (along - v).abs() <= 0.05 * v,
                "{kind:?} {what}: {along:.3} m/s at {:.1} s",
                row.t_s
            );
        }
        let alt_err = log
            .iter()
            .map(|r| (r.x[ix::Z] - ALT_M).abs())
            .fold(0.0, f64::max);
        assert!(
            alt_err < 0.5,
            "{kind:?} {what}: altitude off by {alt_err:.2} m"
        );
        assert_eq!(fallbacks, 0, "{kind:?} {what}: NMPC fallbacks");
    }
}

fn check_position_steps(kind: Kind) {
    let start = Vector3::new(0.0, 0.0, ALT_M);
    let vertical = Limits {
        v_max: 3.0,
        a_max: 4.0,
        jerk: 4.0,
    };
    for (dir, lim) in [
        (Vector3::new(10.0, 0.0, 0.0), Limits::PX4_XY),
        (Vector3::new(0.0, 0.0, 10.0), vertical),
    ] {
        let moves = Moves::new(&[start, start + dir], lim, 0.0);
        let seconds = moves.end_s() + 8.0;
        let (log, fallbacks) = flight(kind, seconds, |t| moves.at(t));
        let what = format!("10 m step {dir:?}");
        assert_envelope(kind, &what, &summary(&log, moves.points()));
        let unit = dir.normalize();
        let travel = |r: &Row| (r.x.fixed_rows::<3>(ix::X) - start).dot(&unit);
        let overshoot = log.iter().map(travel).fold(f64::MIN, f64::max) - 10.0;
        println!("{kind:?} {what}: overshoot {overshoot:.3} m");
        assert!(
            overshoot < 0.2,
            "{kind:?} {what}: overshoot {overshoot:.3} m"
        );
        let last = travel(log.last().unwrap());
        assert!(
            (last - 10.0).abs() < 0.05,
            "{kind:?} {what}: ends at {last:.3} m"
        );
        assert_eq!(fallbacks, 0, "{kind:?} {what}: NMPC fallbacks");
    }
}

fn check_square(kind: Kind) {
    let z = ALT_M;
    let corners = [
        Vector3::new(0.0, 0.0, z),
        Vector3::new(50.0, 0.0, z),
        Vector3::new(50.0, 50.0, z),
        Vector3::new(0.0, 50.0, z),
        Vector3::new(0.0, 0.0, z),
    ];
    let moves = Moves::new(&corners, Limits::PX4_XY, 0.0);
    let (log, fallbacks) = flight(kind, moves.end_s() + 3.0, |t| moves.at(t));
    let s = summary(&log, &corners);
    assert_envelope(kind, "square", &s);
    println!("{kind:?} square: {:.3} m off the legs", s.path_error_max_m);
    assert!(
        s.path_error_max_m < 0.5,
        "{kind:?} square: {:.3} m off the legs",
        s.path_error_max_m
    );
    let top = log
        .iter()
        .map(|r| velocity(&r.x).xy().norm())
        .fold(0.0, f64::max);
    assert!(top > 4.75, "{kind:?} square: top speed {top:.2} m/s");
    assert_eq!(fallbacks, 0, "{kind:?} square: NMPC fallbacks");
}

/// A reference far beyond the envelope (12 m/s, 15 m/s², 30 m/s³ along a diagonal): the tilt
/// limit and the rotor range must hold when they bind.
fn check_aggressive(kind: Kind) {
    let start = Vector3::new(0.0, 0.0, ALT_M);
    let lim = Limits {
        v_max: 12.0,
        a_max: 15.0,
        jerk: 30.0,
    };
    let moves = Moves::new(&[start, start + Vector3::new(30.0, 30.0, 0.0)], lim, 0.0);
    let (log, _) = flight(kind, moves.end_s() + 10.0, |t| moves.at(t));
    let s = summary(&log, moves.points());
    assert_envelope(kind, "aggressive diagonal", &s);
    assert!(
        s.tilt_max_rad > 25f64.to_radians(),
        "{kind:?}: the limits were not approached ({:.1} deg)",
        s.tilt_max_rad.to_degrees()
    );
    let end: Vector3<f64> = log.last().unwrap().x.fixed_rows::<3>(ix::X).into();
    assert!(
        (end - moves.points()[1]).norm() < 0.1,
        "{kind:?}: ends at {end}"
    );
}

#[test]
fn px4_envelope_linear_holds_the_tilt_limit_when_it_binds() {
    check_aggressive(Kind::Linear);
}

#[test]
fn px4_envelope_nonlinear_holds_the_tilt_limit_when_it_binds() {
    check_aggressive(Kind::Nonlinear);
}

#[test]
fn px4_envelope_linear_velocity_steps_reach_the_setpoint() {
    check_velocity_steps(Kind::Linear);
}

#[test]
fn px4_envelope_nonlinear_velocity_steps_reach_the_setpoint() {
    check_velocity_steps(Kind::Nonlinear);
}

#[test]
fn px4_envelope_linear_position_steps_do_not_overshoot() {
    check_position_steps(Kind::Linear);
}

#[test]
fn px4_envelope_nonlinear_position_steps_do_not_overshoot() {
    check_position_steps(Kind::Nonlinear);
}

#[test]
fn px4_envelope_linear_square_stays_on_the_legs() {
    check_square(Kind::Linear);
}

#[test]
fn px4_envelope_nonlinear_square_stays_on_the_legs() {
    check_square(Kind::Nonlinear);
}

/// Offset-free z in the px4 envelope: 1.5 kg of payload the controller does not know about is
/// estimated (the z observer's acceleration disturbance as extra mass) and the altitude held
/// through a 5 m/s move.
#[test]
fn px4_envelope_linear_estimates_a_payload_and_holds_the_altitude() {
    let start = Vector3::new(0.0, 0.0, ALT_M);
    let moves = Moves::new(
        &[start, start + Vector3::new(20.0, 0.0, 0.0)],
        Limits::PX4_XY,
        0.0,
    );
    let truth = Truth {
        params: quad_model::Params::nominal().with_payload(1.5),
        ..Truth::default()
    };
    let x0 = hover_at(start);
    let mut plant = truth.plant_at(x0);
    let config = px4_switcher_config().cascade;
    let mut cascade = Cascade::new(&config).unwrap();
    cascade.reset(&x0);
    let periods = ((moves.end_s() + 10.0) / TS) as usize;
    let log = fly(
        &mut plant,
        TS,
        config.horizon,
        periods,
        |t| moves.at(t),
        |t, x, r| cascade.step(t, x, r).u,
    );
    let s = summary(&log, moves.points());
    assert_envelope(Kind::Linear, "payload", &s);
    let mass = cascade.diagnostics().extra_mass_kg.unwrap();
    assert!(
        (mass - 1.5).abs() < 0.05,
        "extra mass estimate {mass:.3} kg"
    );
    let tail = &log[log.len() - 30..];
    let alt = tail
        .iter()
        .map(|r| (r.x[ix::Z] - ALT_M).abs())
        .fold(0.0, f64::max);
    assert!(alt < 0.01, "altitude off by {alt:.3} m at the end");
    println!(
        "payload: {mass:.3} kg estimated, {:.3} m off the legs",
        s.path_error_max_m
    );
}
