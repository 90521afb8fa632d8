//! The active-set certificate of `control/active_set.rs` along a letters flight: its moves are
//! clarabel's, and it leaves clarabel few steps.

use autopilot::control::subsystem::{StepPath, SubsystemMpc};
use autopilot::control::CascadeConfig;
use quad_model::trajectory::PolylineTrajectory;
use quad_model::Axis;
use sim_flights::cascade::fly_letters;
use sim_flights::nominal_plant;
use sim_flights::reference::letters_climbing;

fn mpc(c: &CascadeConfig, axis: Axis, shortcuts: bool) -> SubsystemMpc {
    let mut m = SubsystemMpc::new(&c.subsystem_setup(axis)).unwrap();
    m.shortcut_enabled = shortcuts;
    m
}

/// Along the letters (tilt limit binding on most x/y steps) the certified moves are
/// clarabel's, and clarabel is left with few steps: the count guards the speed-up
/// (measured 2 of 400 x and 13 of 400 y steps when it was introduced).
#[test]
fn certified_moves_equal_clarabel_along_the_letters() {
    let config = CascadeConfig::offline();
    let (ts, n) = (config.ts_s, config.horizon);
    let path = PolylineTrajectory::letters(40.0);
    let log = fly_letters(&config, &mut nominal_plant(), 40.0);
    for axis in [Axis::X, Axis::Y] {
        let (mut fast, mut qp) = (mpc(&config, axis, true), mpc(&config, axis, false));
        let (mut certified, mut clarabel) = (0, 0);
        for (x, &t) in log.x.iter().zip(&log.t_s) {
            let x0: Vec<f64> = axis.states().iter().map(|&s| x[s]).collect();
            let r: Vec<f64> = (0..=n)
                .map(|k| letters_climbing(&path, t + k as f64 * ts).pos_enu_m[axis.index()])
                .collect();
            let a = fast.step(&x0, &r, 0.0);
            let b = qp.step(&x0, &r, 0.0);
            assert!(matches!(b.path, StepPath::Qp(_)), "{axis:?} at {t}: {b:?}");
            if a.active_set {
                certified += 1;
                assert!(
                    (a.w - b.w).abs() < 1e-5,
                    "{axis:?} at {t} s: certified {} vs clarabel {}",
                    a.w,
                    b.w
                );
            } else if a.path != StepPath::Shortcut {
                clarabel += 1;
            }
        }
        assert!(
            certified >= 150,
            "{axis:?}: only {certified} certified steps"
        );
        assert!(
            clarabel <= log.x.len() / 10,
            "{axis:?}: clarabel ran on {clarabel} of {} steps",
            log.x.len()
        );
    }
}
