// REQUEST_AUTOPILOT_CAPABILITIES and GET_MESSAGE_INTERVAL are deprecated but still sent by clients.
#![allow(deprecated)]

//! Property tests of the command handler (`io/command.rs`) and the offboard setpoint service
//! (`io/offboard.rs`) on a vehicle that flies against the in-process plant: random COMMAND_LONG /
//! COMMAND_INT (every command id of the dialect, hostile and ordinary parameters, both frames)
//! and random setpoint messages, with the vehicle stepping between them. Nothing panics; every
//! command gets one result, and a refusal says why; only an accepted ARM_DISARM changes the
//! armed state, and never a disarm in the air without force; a refused command leaves the mode
//! alone; rotor commands stay finite and inside [0, 1.5]; a refused setpoint never feeds the
//! offboard stream, an accepted one holds only finite values.
//!
//! Longer on demand: `PROP_CASES=200 cargo test -p autopilot --test prop_command --release`.

mod common;

use autopilot::core::commander::LandedState;
use autopilot::core::time::WallTime;
use autopilot::io::command::{handle, Cmd, Pos};
use autopilot::io::offboard::Offboard;
use autopilot::io::telemetry::RateTable;
use common::Sim;
use mavlink::dialects::common::*;
use num_traits::FromPrimitive;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use sitl_harness::garbage::{for_cases, hostile, wild_f32};

const HANDLED: [MavCmd; 14] = [
    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
    MavCmd::MAV_CMD_NAV_TAKEOFF,
    MavCmd::MAV_CMD_NAV_LAND,
    MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MavCmd::MAV_CMD_NAV_LOITER_UNLIM,
    MavCmd::MAV_CMD_DO_SET_MODE,
    MavCmd::MAV_CMD_MISSION_START,
    MavCmd::MAV_CMD_DO_CHANGE_SPEED,
    MavCmd::MAV_CMD_DO_REPOSITION,
    MavCmd::MAV_CMD_REQUEST_MESSAGE,
    MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
    MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL,
    MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
];

/// A parameter: mostly plausible small numbers and the magic values handlers look for.
fn param(r: &mut ChaCha8Rng) -> f32 {
    match r.gen_range(0..6) {
        0 => wild_f32(r),
        1 => 21196.0,
        2 => r.gen_range(0..8) as f32,
        _ => r.gen_range(-3.0..12.0),
    }
}

fn random_cmd(r: &mut ChaCha8Rng) -> Cmd {
    let command = if r.gen_bool(0.8) {
        HANDLED[r.gen_range(0..HANDLED.len())]
    } else {
        loop {
            if let Some(c) = MavCmd::from_u16(r.gen()) {
                break c;
            }
        }
    };
    let mut p = [0.0f32; 4];
    p.iter_mut().for_each(|v| *v = param(r));
    // Arming only as the real clients do it (p1 = 1), so that flights happen.
    if command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM && r.gen_bool(0.7) {
        p[0] = r.gen_range(0..2) as f32;
    }
    let pos = if r.gen() {
        Pos::Long([param(r), param(r), param(r)])
    } else {
        let frame = MavFrame::from_u8(r.gen_range(0..12)).unwrap_or_default();
        let near = |r: &mut ChaCha8Rng, deg: f64| (deg * 1e7) as i32 + r.gen_range(-2000..2000);
        let (x, y) = if r.gen() {
            (near(r, 47.397742), near(r, 8.545594))
        } else {
            (r.gen(), r.gen())
        };
        Pos::Int(frame, x, y, param(r))
    };
    Cmd { command, p, pos }
}

fn setpoint(r: &mut ChaCha8Rng) -> MavMessage {
    loop {
        let m = hostile(r);
        if autopilot::io::offboard::is_setpoint(&m) {
            return m;
        }
    }
}

#[test]
fn random_commands_and_setpoints_in_flight_never_break_the_rules() {
    for_cases("commands and setpoints", 3, |r, _| {
        let mut v = common::vehicle();
        let mut sim = Sim::new();
        let mut rates = RateTable::new();
        let mut off = Offboard::default();
        let mut notes = vec![];
        for _ in 0..150 {
            let wall = sim.t_s;
            if r.gen_bool(0.2) {
                let m = setpoint(r);
                let refused = off.refused;
                let before = v.offboard_latest().copied();
                let _ = off.on_message(&mut v, &m, WallTime::from_s(wall));
                if off.refused > refused {
                    assert_eq!(
                        v.offboard_latest().copied(),
                        before,
                        "a refusal fed the stream"
                    );
                } else if let Some(s) = v.offboard_latest() {
                    let finite = |o: &Option<f64>| o.is_none_or(|x| x.is_finite());
                    assert!(s.pos_enu_m.iter().all(finite) && s.vel_enu_m_s.iter().all(finite));
                    assert!(finite(&s.yaw_rad) && finite(&s.yaw_rate_rad_s));
                }
            } else {
                let c = random_cmd(r);
                let (armed, mode, landed) = (v.armed(), v.mode(), v.landed_state());
                let reply = handle(&mut v, &mut rates, &c);
                let accepted = reply.result == MavResult::MAV_RESULT_ACCEPTED;
                if !accepted {
                    assert!(
                        reply.text.is_some(),
                        "{:?} refused without a reason",
                        c.command
                    );
                    assert_eq!(v.mode(), mode, "refused {:?} changed the mode", c.command);
                }
                if v.armed() != armed {
                    assert!(
                        accepted && c.command == MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                        "{:?} changed the armed state",
                        c.command
                    );
                }
                if armed && !v.armed() && landed == LandedState::InAir {
                    assert_eq!(c.p[1], 21196.0, "disarmed in the air without force");
                }
            }
            // The vehicle flies on for up to 0.3 s.
            let steps = r.gen_range(0..30);
            common::run_until(&mut v, &mut sim, steps as f64 * 0.01, &mut notes, |v, _| {
                let u = v.actuators();
                assert!(
                    u.iter().all(|x| x.is_finite() && (0.0..=1.5).contains(x)),
                    "rotor command {u}"
                );
                false
            });
        }
    });
}
