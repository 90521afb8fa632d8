//! Offset-free NMPC: with the rotor bias of the course (-0.1 on every rotor) or a 1.14 kg
//! payload the vehicle returns to the reference, because the disturbance estimate enters the
//! prediction model. Without the estimate the same flight keeps an offset (the test can fail).

use autopilot::control::nmpc::{ControllerKind, Switcher, SwitcherConfig};
use autopilot::control::RefPoint;
use nalgebra::Vector3;
use quad_model::{ix, Params, State12};
use sim_flights::nmpc::{fly, offline_config};
use sim_flights::reference::letters_reference;
use sim_flights::{Plant, Truth};

const TS: f64 = 0.1;

fn hold(_t: f64) -> RefPoint {
    RefPoint {
        pos_enu_m: Vector3::new(1.0, -1.0, 2.0),
        yaw_rad: 0.3,
    }
}

fn plant(rotor_bias: f64, payload_kg: f64) -> Plant {
    let mut x = State12::zeros();
    x[ix::X] = 1.0;
    x[ix::Y] = -1.0;
    x[ix::Z] = 2.0;
    x[ix::YAW] = 0.3;
    Truth {
        params: Params::nominal().with_payload(payload_kg),
        rotor_bias,
        ..Truth::default()
    }
    .plant_at(x)
}

/// Final position error and the worst altitude drop of a 20 s hold.
fn hold_flight(mut plant: Plant, observer_gain: f64) -> (f64, f64, Option<f64>) {
    let mut sw = Switcher::new(&SwitcherConfig {
        observer_gain,
        ..offline_config(ControllerKind::Nonlinear, 50)
    })
    .unwrap();
    let mut estimate = None;
    let log = fly(&mut plant, TS, 50, 200, hold, |t, x, r| {
        let out = sw.step(t, x, r);
        estimate = out.disturbance.extra_mass_kg;
        out.u
    });
    assert_eq!(sw.stats().fallbacks, 0, "{:?}", sw.stats());
    let last = log.last().unwrap();
    let err = (last.x.fixed_rows::<3>(ix::X) - hold(0.0).pos_enu_m).norm();
    let drop = log.iter().map(|r| 2.0 - r.x[ix::Z]).fold(0.0, f64::max);
    (err, drop, estimate)
}

#[test]
fn rotor_bias_is_rejected_and_estimated() {
    let (err, drop, est) = hold_flight(plant(-0.1, 0.0), 0.3);
    let (err_blind, _, _) = hold_flight(plant(-0.1, 0.0), 0.0);
    eprintln!("bias: error {err:.4} m, drop {drop:.3} m, estimate {est:?}; without estimate {err_blind:.4} m");
    assert!(err < 0.005, "final error {err}");
    assert!(
        err_blind > 10.0 * err.max(1e-4),
        "no offset without the estimate: {err_blind}"
    );
    let est = est.unwrap();
    assert!((est - 11.2 / 9.81).abs() < 0.01, "estimate {est} kg");
    assert!(drop < 0.1, "altitude drop {drop}");
}

#[test]
fn payload_is_rejected() {
    let (err, drop, est) = hold_flight(plant(0.0, 1.14), 0.3);
    let (err_blind, _, _) = hold_flight(plant(0.0, 1.14), 0.0);
    eprintln!(
        "payload: error {err:.4} m, drop {drop:.3} m, estimate {est:?}; without {err_blind:.4} m"
    );
    assert!(err < 0.005, "final error {err}");
    assert!(err_blind > 10.0 * err.max(1e-4));
    assert!((est.unwrap() - 1.14).abs() < 0.02);
}

#[test]
fn letters_with_bias_end_on_the_last_corner() {
    let mut sw = Switcher::new(&offline_config(ControllerKind::Nonlinear, 50)).unwrap();
    let mut p = Truth {
        rotor_bias: -0.1,
        ..Truth::default()
    }
    .plant();
    let log = fly(&mut p, TS, 50, 500, letters_reference, |t, x, r| {
        sw.step(t, x, r).u
    });
    let last = log.last().unwrap();
    let err = (last.x.fixed_rows::<3>(ix::X) - Vector3::new(3.5, 1.0, 1.0)).norm();
    eprintln!("letters with bias: final error {err:.4} m");
    assert!(err < 0.01, "{err}");
    assert!(log
        .iter()
        .all(|r| r.u.iter().all(|&v| (0.0..=1.5).contains(&v))));
}
