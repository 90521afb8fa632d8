//! OFFBOARD flown in process against the model, as PX4's `test_multicopter_offboard.cpp` does
//! with MAVSDK: arm, refused without a stream, offboard position goto (within 0.3 m), a
//! velocity setpoint, stop -> hold, offboard land (1 m/s down) and auto-disarm, home within
//! 2 m; plus the stream-loss failsafe. Setpoints are fed at MAVSDK's 20 Hz of vehicle time.

use autopilot::core::commander::{Denied, NavMode, State};
use autopilot::core::notice::Severity;
use autopilot::core::offboard::Command;
use autopilot::core::vehicle::{Note, Request, Vehicle};
use autopilot::io::offboard_parse::{frame, mask, parse_local, LocalFields};
use nalgebra::Vector3;
use quad_model::ix;

mod common;
use common::{run_with, Sim};

/// Run, sending `sp` (when Some) every 50 ms of vehicle time, until `done` or `max_s`.
fn run_until(
    v: &mut Vehicle,
    sim: &mut Sim,
    sp: Option<Command>,
    max_s: f64,
    notes: &mut Vec<Note>,
    done: impl FnMut(&Vehicle, &Sim) -> bool,
) -> bool {
    let feed = |v: &mut Vehicle, k: u64| {
        if let (Some(c), true) = (sp, k.is_multiple_of(5)) {
            v.offboard_setpoint(&c);
        }
    };
    run_with(v, sim, max_s, notes, feed, done)
}

const IGNORE_ACC: u16 = mask::AX | mask::AY | mask::AZ;

/// MAVSDK `set_position_ned` (yaw in degrees, as MAVSDK takes it).
fn position_ned(n: f64, e: f64, d: f64, yaw_deg: f64) -> Command {
    parse_local(&LocalFields {
        frame: frame::LOCAL_NED,
        type_mask: mask::VX | mask::VY | mask::VZ | IGNORE_ACC | mask::YAW_RATE,
        pos: [n, e, d],
        vel: [0.0; 3],
        acc: [0.0; 3],
        yaw: yaw_deg.to_radians(),
        yaw_rate: 0.0,
    })
    .unwrap()
}

/// MAVSDK `set_velocity_ned`.
fn velocity_ned(n: f64, e: f64, d: f64, yaw_deg: f64) -> Command {
    parse_local(&LocalFields {
        frame: frame::LOCAL_NED,
        type_mask: mask::X | mask::Y | mask::Z | IGNORE_ACC | mask::YAW_RATE,
        pos: [0.0; 3],
        vel: [n, e, d],
        acc: [0.0; 3],
        yaw: yaw_deg.to_radians(),
        yaw_rate: 0.0,
    })
    .unwrap()
}

fn new_vehicle() -> (Vehicle, Sim, Vec<Note>) {
    let mut v = common::vehicle();
    let mut sim = Sim::new();
    let mut notes = vec![];
    run_until(&mut v, &mut sim, None, 0.5, &mut notes, |_, _| false);
    assert!(v.prearm().armable(), "{:?}", v.prearm().check());
    (v, sim, notes)
}

#[test]
fn offboard_goto_velocity_stop_and_offboard_land() {
    let (mut v, mut sim, mut notes) = new_vehicle();
    v.request(Request::Arm).unwrap();
    // No stream yet: PX4 refuses (TEMPORARILY_REJECTED at the boundary).
    assert_eq!(
        v.request(Request::SetMode(NavMode::Offboard)),
        Err(Denied::NoOffboardSignal("offboard"))
    );
    assert_eq!(v.state(), State::ArmedOnGround);

    // PX4's "Offboard takeoff and land": goto (0, 0, -2) from the ground within 0.3 m.
    let takeoff = position_ned(0.0, 0.0, -2.0, 0.0);
    v.offboard_setpoint(&takeoff);
    v.request(Request::SetMode(NavMode::Offboard)).unwrap();
    assert_eq!(v.mode().custom_mode(), 393216);
    let t0 = sim.t_s;
    assert!(
        run_until(&mut v, &mut sim, Some(takeoff), 60.0, &mut notes, |_, s| {
            (s.pos_ned() - Vector3::new(0.0, 0.0, -2.0)).norm() < 0.3
        }),
        "takeoff goto not reached: {}",
        sim.pos_ned()
    );
    eprintln!("offboard takeoff to 2 m: {:.1} s", sim.t_s - t0);

    // "Offboard position control": (0, 5, -2) yaw 180, then (5, 5, -4).
    for (sp, (n, e, d)) in [
        (position_ned(0.0, 5.0, -2.0, 180.0), (0.0, 5.0, -2.0)),
        (position_ned(5.0, 5.0, -4.0, 180.0), (5.0, 5.0, -4.0)),
    ] {
        let t0 = sim.t_s;
        let goal = Vector3::new(n, e, d);
        assert!(
            run_until(&mut v, &mut sim, Some(sp), 60.0, &mut notes, |_, s| (s
                .pos_ned()
                - goal)
                .norm()
                < 0.3),
            "goto {goal} not reached: {}",
            sim.pos_ned()
        );
        // Settle and measure the steady error.
        run_until(&mut v, &mut sim, Some(sp), 10.0, &mut notes, |_, _| false);
        let err = (sim.pos_ned() - goal).norm();
        eprintln!(
            "goto {goal:?}: reached in {:.1} s, error after 10 s more {err:.3} m",
            sim.t_s - t0 - 10.0
        );
        assert!(err < 0.3, "settled {err:.3} m from {goal}");
    }
    // Yaw 180 deg (south): model yaw -pi/2.
    let yaw = sim.x[ix::YAW];
    assert!(
        (yaw.abs() - std::f64::consts::FRAC_PI_2).abs() < 0.1 && yaw < 0.0,
        "yaw {yaw}"
    );

    // Velocity setpoint: 1 m/s north for 5 s moves the vehicle north, altitude kept.
    let start = sim.pos_ned();
    let north = velocity_ned(1.0, 0.0, 0.0, 180.0);
    run_until(&mut v, &mut sim, Some(north), 8.0, &mut notes, |_, _| false);
    let moved = sim.pos_ned() - start;
    eprintln!(
        "velocity 1 m/s north for 8 s: moved {moved:?}, speed {:.2}",
        sim.x[ix::VY]
    );
    assert!(
        moved.x > 4.0 && moved.y.abs() < 0.3 && moved.z.abs() < 0.3,
        "{moved}"
    );
    assert!(
        (sim.x[ix::VY] - 1.0).abs() < 0.15,
        "north speed {}",
        sim.x[ix::VY]
    );

    // offboard.stop(): Hold, the vehicle brakes and stays.
    v.request(Request::SetMode(NavMode::Hold)).unwrap();
    run_until(&mut v, &mut sim, None, 15.0, &mut notes, |_, _| false);
    let held = sim.pos_ned();
    run_until(&mut v, &mut sim, None, 5.0, &mut notes, |_, _| false);
    assert_eq!(v.state(), State::Hold);
    assert!((sim.pos_ned() - held).norm() < 0.1, "drifted in hold");

    // Back to offboard, over home, then PX4's offboard_land: 1 m/s down until disarmed.
    let home = position_ned(0.0, 0.0, -2.0, 0.0);
    v.offboard_setpoint(&home);
    v.request(Request::SetMode(NavMode::Offboard)).unwrap();
    assert!(run_until(
        &mut v,
        &mut sim,
        Some(home),
        60.0,
        &mut notes,
        |_, s| (s.pos_ned() - Vector3::new(0.0, 0.0, -2.0)).norm() < 0.3
    ));
    let down = velocity_ned(0.0, 0.0, 1.0, 0.0);
    assert!(
        run_until(&mut v, &mut sim, Some(down), 60.0, &mut notes, |v, _| !v
            .armed()),
        "not disarmed after the offboard landing: {:?} z {}",
        v.state(),
        sim.x[ix::Z]
    );
    let home_err = (sim.pos_ned().xy()).norm();
    eprintln!("landed {home_err:.2} m from home");
    assert!(home_err < 2.0 && sim.x[ix::Z].abs() < 0.05);
}

#[test]
fn offboard_loss_fails_safe_to_hold_or_land() {
    for (act, want) in [(0.0, State::Hold), (4.0, State::Land)] {
        let (mut v, mut sim, mut notes) = new_vehicle();
        v.params.set("COM_OBL_RC_ACT", act, false).unwrap();
        v.request(Request::Arm).unwrap();
        let sp = position_ned(0.0, 0.0, -2.0, 0.0);
        v.offboard_setpoint(&sp);
        v.request(Request::SetMode(NavMode::Offboard)).unwrap();
        assert!(run_until(
            &mut v,
            &mut sim,
            Some(sp),
            60.0,
            &mut notes,
            |_, s| (s.pos_ned() - Vector3::new(0.0, 0.0, -2.0)).norm() < 0.3
        ));
        // Stop streaming: still offboard up to COM_OF_LOSS_T, then the failsafe.
        notes.clear();
        let t_last = sim.t_s;
        assert!(run_until(
            &mut v,
            &mut sim,
            None,
            5.0,
            &mut notes,
            |v, _| v.state() != State::Offboard
        ));
        let after = sim.t_s - t_last;
        assert!(
            after >= 1.0,
            "failsafe after {after:.2} s, before COM_OF_LOSS_T"
        );
        assert_eq!(v.state(), want);
        assert!(
            notes.iter().any(
                |n| matches!(n, Note::Text(t) if t.severity == Severity::Critical && t.text.contains("offboard"))
            ),
            "{notes:?}"
        );
        if want == State::Land {
            assert!(run_until(
                &mut v,
                &mut sim,
                None,
                60.0,
                &mut notes,
                |v, _| !v.armed()
            ));
        }
    }
}

#[test]
fn arming_in_offboard_needs_the_stream() {
    let (mut v, mut sim, mut notes) = new_vehicle();
    v.request(Request::SetMode(NavMode::Offboard)).unwrap(); // selectable while disarmed
    assert_eq!(
        v.request(Request::Arm),
        Err(Denied::NoOffboardSignal("arming in offboard"))
    );
    let sp = position_ned(1.0, 0.0, -1.5, 0.0);
    v.offboard_setpoint(&sp);
    v.request(Request::Arm).unwrap();
    assert_eq!(v.state(), State::Offboard);
    assert!(run_until(
        &mut v,
        &mut sim,
        Some(sp),
        60.0,
        &mut notes,
        |_, s| (s.pos_ned() - Vector3::new(1.0, 0.0, -1.5)).norm() < 0.3
    ));
}

#[test]
fn offboard_under_the_nonlinear_mpc() {
    let (mut v, mut sim, mut notes) = new_vehicle();
    v.params.set("MPC_CONTROLLER", 1.0, false).unwrap();
    v.request(Request::Arm).unwrap();
    let sp = position_ned(0.0, 0.0, -2.0, 0.0);
    v.offboard_setpoint(&sp);
    v.request(Request::SetMode(NavMode::Offboard)).unwrap();
    let goal = Vector3::new(0.0, 0.0, -2.0);
    assert!(run_until(
        &mut v,
        &mut sim,
        Some(sp),
        60.0,
        &mut notes,
        |_, s| (s.pos_ned() - goal).norm() < 0.3
    ));
    let sp = position_ned(4.0, 0.0, -2.0, 0.0);
    let goal = Vector3::new(4.0, 0.0, -2.0);
    assert!(
        run_until(&mut v, &mut sim, Some(sp), 60.0, &mut notes, |_, s| (s
            .pos_ned()
            - goal)
            .norm()
            < 0.3),
        "{}",
        sim.pos_ned()
    );
    // It arrives moving: settle first (the reference brakes within MPC_ACC_HOR).
    run_until(&mut v, &mut sim, Some(sp), 10.0, &mut notes, |_, _| false);
    let err = (sim.pos_ned() - goal).norm();
    eprintln!("NMPC: goto error after 10 s more {err:.3} m");
    assert!(err < 0.3);
    let start = sim.pos_ned();
    run_until(
        &mut v,
        &mut sim,
        Some(velocity_ned(0.0, 1.0, 0.0, 0.0)),
        8.0,
        &mut notes,
        |_, _| false,
    );
    let moved = sim.pos_ned() - start;
    eprintln!("NMPC: velocity 1 m/s east for 8 s moved {moved:?}");
    assert!(
        moved.y > 4.0 && moved.x.abs() < 0.3 && moved.z.abs() < 0.3,
        "{moved}"
    );
    let tilt = sim.x[ix::ROLL].abs().max(sim.x[ix::PITCH].abs());
    assert!(tilt < 0.2, "tilt {tilt}");
    assert_eq!(v.control_stats().active, 1, "the nonlinear MPC flew it");
}
