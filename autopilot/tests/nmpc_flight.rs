//! The NMPC against the linear cascade on the nonlinear plant (1 kHz RK4, ZOH per period).

use autopilot::control::nmpc::{ControllerKind, Switcher};
use autopilot::control::{Cascade, CascadeConfig};
use nalgebra::Vector2;
use quad_model::path::point_segment;
use quad_model::{ix, State12};
use sim_flights::nmpc::{errors, fly, letters_cross_track_m, offline_config, FlightErrors, LogRow};
use sim_flights::reference::{letters_reference, step_reference};
use sim_flights::{nominal_plant, Plant, Truth};

const TS: f64 = 0.1;

fn fly_linear(
    plant: &mut Plant,
    periods: usize,
    reference: fn(f64) -> autopilot::control::RefPoint,
) -> Vec<LogRow> {
    let config = CascadeConfig::offline();
    let mut cascade = Cascade::new(&config).unwrap();
    fly(plant, TS, config.horizon, periods, reference, |t, x, r| {
        cascade.step(t, x, r).u
    })
}

fn fly_nonlinear(
    plant: &mut Plant,
    horizon: usize,
    periods: usize,
    reference: fn(f64) -> autopilot::control::RefPoint,
) -> (Vec<LogRow>, Switcher) {
    let mut sw = Switcher::new(&offline_config(ControllerKind::Nonlinear, horizon)).unwrap();
    let log = fly(plant, TS, horizon, periods, reference, |t, x, r| {
        sw.step(t, x, r).u
    });
    (log, sw)
}

fn letters_errors(log: &[LogRow]) -> FlightErrors {
    errors(log, letters_cross_track_m)
}

fn step_errors(log: &[LogRow]) -> FlightErrors {
    let target = step_reference(0.0).pos_enu_m;
    errors(log, |p| {
        point_segment(p, Vector2::zeros(), Vector2::new(target[0], target[1])).0
    })
}

#[test]
fn nmpc_flies_the_letters_better_than_the_linear_cascade() {
    let periods = 450;
    let lin = letters_errors(&fly_linear(
        &mut nominal_plant(),
        periods,
        letters_reference,
    ));
    for horizon in [20, 50] {
        let (log, sw) = fly_nonlinear(&mut nominal_plant(), horizon, periods, letters_reference);
        let nl = letters_errors(&log);
        eprintln!(
            "letters N={horizon}: nmpc {nl:?} linear {lin:?} stats {:?}",
            sw.stats()
        );
        assert!(nl.cross_track_rms_m < lin.cross_track_rms_m);
        assert!(nl.cross_track_max_m < lin.cross_track_max_m);
        assert!(nl.altitude_rms_m < lin.altitude_rms_m);
        assert!(nl.u_range.0 >= 0.0 && nl.u_range.1 <= 1.5);
        assert_eq!(sw.stats().fallbacks, 0);
    }
}

#[test]
fn nmpc_takes_the_2m_45deg_step_better_than_the_linear_cascade() {
    let periods = 200;
    let lin_log = fly_linear(&mut nominal_plant(), periods, step_reference);
    let lin = step_errors(&lin_log);
    let (log, sw) = fly_nonlinear(&mut nominal_plant(), 50, periods, step_reference);
    let nl = step_errors(&log);
    eprintln!("step: nmpc {nl:?} linear {lin:?} stats {:?}", sw.stats());
    let last = log.last().unwrap();
    assert!(nl.altitude_rms_m < lin.altitude_rms_m);
    assert!(nl.cross_track_rms_m < lin.cross_track_rms_m);
    assert!(nl.cross_track_max_m < lin.cross_track_max_m);
    assert!(nl.u_range.0 >= 0.0 && nl.u_range.1 <= 1.5);
    // Settled on the target after 20 s.
    assert!((last.x[ix::YAW] - std::f64::consts::FRAC_PI_4).abs() < 0.005);
    let target = step_reference(0.0).pos_enu_m;
    assert!((last.x.fixed_rows::<3>(ix::X) - target).norm() < 0.005);
}

#[test]
fn soft_tilt_limit_reduces_the_tilt() {
    let max_tilt = |tilt: Option<f64>| {
        let mut config = offline_config(ControllerKind::Nonlinear, 30);
        config.nmpc.tilt_limit_rad = tilt;
        let mut sw = Switcher::new(&config).unwrap();
        let mut softened = 0;
        let log = fly(
            &mut nominal_plant(),
            TS,
            30,
            100,
            step_reference,
            |t, x, r| {
                let out = sw.step(t, x, r);
                softened += out.nmpc.map(|n| n.softened).unwrap_or(0);
                out.u
            },
        );
        assert_eq!(sw.stats().fallbacks, 0);
        // The limit is on roll and pitch separately.
        let tilt = log
            .iter()
            .map(|r| r.x[ix::ROLL].abs().max(r.x[ix::PITCH].abs()))
            .fold(0.0, f64::max);
        (tilt, softened)
    };
    let (free, free_soft) = max_tilt(None);
    let (limited, soft) = max_tilt(Some(0.05));
    eprintln!("max tilt free {free:.4} rad, limited {limited:.4} rad ({soft} softened nodes)");
    assert_eq!(free_soft, 0);
    assert!(
        free > 0.06,
        "the step must tilt beyond the limit unconstrained: {free}"
    );
    assert!(limited < free * 0.8, "{limited} vs {free}");
    assert!(limited < 0.05 * 1.05, "soft limit overshoot: {limited}");
}

/// A heading reference that crosses ±pi (3.0 -> 3.3 rad, i.e. to -2.98), with the estimate's
/// yaw wrapped to (-pi, pi] as it arrives over MAVLink: the NMPC turns the short way, 0.3 rad,
/// instead of the 6 rad the raw numbers suggest.
#[test]
fn nmpc_turns_the_short_way_across_the_wrap() {
    use autopilot::control::RefPoint;
    use nalgebra::Vector3;
    use quad_model::angle::wrap_pi;
    fn reference(t: f64) -> RefPoint {
        RefPoint {
            pos_enu_m: Vector3::new(0.0, 0.0, 1.0),
            yaw_rad: wrap_pi(3.0 + 0.1 * t.min(3.0)),
        }
    }
    let mut x0 = State12::zeros();
    x0[ix::Z] = 1.0;
    x0[ix::YAW] = 3.0;
    let mut plant = Truth::default().plant_at(x0);
    let mut sw = Switcher::new(&offline_config(ControllerKind::Nonlinear, 20)).unwrap();
    let log = fly(&mut plant, TS, 20, 150, reference, |t, x, r| {
        let mut wrapped = *x;
        wrapped[ix::YAW] = wrap_pi(x[ix::YAW]);
        sw.step(t, &wrapped, r).u
    });
    let max_rate = log
        .iter()
        .map(|row| row.x[ix::WZ].abs())
        .fold(0.0, f64::max);
    let last = log.last().unwrap();
    assert!(max_rate < 0.3, "yaw rate {max_rate} rad/s");
    assert!(
        wrap_pi(last.x[ix::YAW] - 3.3).abs() < 0.01,
        "heading {}",
        last.x[ix::YAW]
    );
    assert_eq!(sw.stats().fallbacks, 0);
}
