//! OFFBOARD over real processes, driven the way MAVSDK's offboard plugin drives PX4: setpoints
//! streamed at 20 Hz (wall clock) as SET_POSITION_TARGET_LOCAL_NED with MAVSDK's type masks,
//! against a plant paced by the wall clock (PX4's freshness rule is on vehicle time, so the
//! stream stays fresh only while the simulation runs at most `COM_OF_LOSS_T` / 0.05 s = 20 times
//! real time; `PACED` keeps it well inside that),
//! DO_SET_MODE 6 to start, then PX4's `test_multicopter_offboard.cpp` checks: goto within
//! 0.3 m (judged on the plant's truth log), a velocity setpoint, and the loss failsafe. Bad
//! input (foreign target system, unsupported frames, attitude targets, NaN) never starts it.

use mavlink::dialects::common::*;
use sitl_harness::{Client, Program, Sitl, SitlOptions};
use sitl_plant::truth_log;
use std::time::Duration;

fn programs() -> (Program, Program) {
    let exe = env!("CARGO_BIN_EXE_sitl-proc");
    (
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    )
}

/// Lockstep paced at this many times real time.
const PACED: &[&str] = &["--realtime", "--speed", "4"];

/// MAVSDK's masks (offboard_impl.cpp): position (+yaw), velocity (+yaw).
const POSITION_NED: u16 = 0x0df8;
const VELOCITY_NED: u16 = 0x0dc7;

fn setpoint(target: u8, frame: MavFrame, mask: u16, p: [f32; 3], v: [f32; 3]) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: 0,
        target_system: target,
        target_component: 1,
        coordinate_frame: frame,
        type_mask: PositionTargetTypemask::from_bits_truncate(mask),
        x: p[0],
        y: p[1],
        z: p[2],
        vx: v[0],
        vy: v[1],
        vz: v[2],
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw: 0.0,
        yaw_rate: 0.0,
    })
}

fn local_ned(c: &Client) -> Option<[f32; 3]> {
    match c.latest(32) {
        Some(MavMessage::LOCAL_POSITION_NED(p)) => Some([p.x, p.y, p.z]),
        _ => None,
    }
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Send `msg` every 50 ms of wall time (MAVSDK's rate) until `pred` holds; fail after
/// `vehicle_s` of vehicle time (or a wall-clock safety net).
async fn stream_until(
    c: &Client,
    msg: &MavMessage,
    vehicle_s: f64,
    what: &str,
    pred: impl Fn(&Client) -> bool,
) {
    let t0 = c.vehicle_time_s().unwrap_or(0.0);
    let wall = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        c.send(msg).await.unwrap();
        if pred(c) {
            return;
        }
        let t = c.vehicle_time_s().unwrap_or(0.0);
        assert!(
            t - t0 < vehicle_s,
            "{what}: not within {vehicle_s} s of vehicle time"
        );
        assert!(
            tokio::time::Instant::now() < wall,
            "{what}: wall-clock safety net"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

async fn set_mode(c: &Client, main: f32) -> MavResult {
    let base = 1.0 + if c.armed() { 128.0 } else { 0.0 };
    c.command_long(
        MavCmd::MAV_CMD_DO_SET_MODE,
        [base, main, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN],
    )
    .await
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn offboard_goto_velocity_loss_failsafe_against_truth() {
    let (p, a) = programs();
    let mut o = SitlOptions::new(p, a);
    o.plant_args = PACED.iter().map(|s| s.to_string()).collect();
    let mut sitl = Sitl::start(o).await.expect("start");
    let c = sitl.mavsdk_client().unwrap();
    c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    c.wait_armable(60.0, Duration::from_secs(20)).await.unwrap();

    // AUTOPILOT_VERSION advertises SET_POSITION_TARGET_LOCAL_NED (128) and GLOBAL_INT (256).
    let mut rx = c.subscribe();
    c.command_long(
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    )
    .await
    .unwrap();
    let caps = Client::wait_on(
        &mut rx,
        Duration::from_secs(3),
        "AUTOPILOT_VERSION",
        |r| match &r.msg {
            MavMessage::AUTOPILOT_VERSION(v) => Some(v.capabilities.bits()),
            _ => None,
        },
    )
    .await
    .unwrap();
    assert_eq!(
        caps & (4 | 128 | 256),
        4 | 128 | 256,
        "capabilities {caps:#x}"
    );

    c.arm().await.expect("arm");

    // Without a stream: TEMPORARILY_REJECTED, as PX4, with a reason.
    assert_eq!(
        set_mode(&c, 6.0).await,
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    // Setpoints for another system, in frames PX4 refuses, with NaN, or attitude targets are
    // not a stream either.
    let target = c.target;
    let bad = [
        setpoint(
            target.wrapping_add(41),
            MavFrame::MAV_FRAME_LOCAL_NED,
            POSITION_NED,
            [0.0, 0.0, -2.0],
            [0.0; 3],
        ),
        setpoint(
            target,
            MavFrame::MAV_FRAME_LOCAL_OFFSET_NED,
            POSITION_NED,
            [0.0, 0.0, -2.0],
            [0.0; 3],
        ),
        setpoint(
            target,
            #[allow(deprecated)]
            MavFrame::MAV_FRAME_BODY_OFFSET_NED,
            VELOCITY_NED,
            [0.0; 3],
            [1.0, 0.0, 0.0],
        ),
        setpoint(
            target,
            MavFrame::MAV_FRAME_LOCAL_NED,
            POSITION_NED,
            [f32::NAN, 0.0, -2.0],
            [0.0; 3],
        ),
        MavMessage::SET_ATTITUDE_TARGET(SET_ATTITUDE_TARGET_DATA {
            target_system: target,
            target_component: 1,
            q: [1.0, 0.0, 0.0, 0.0],
            thrust: 0.7,
            ..Default::default()
        }),
    ];
    for _ in 0..20 {
        for m in &bad {
            c.send(m).await.unwrap();
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert_eq!(
        set_mode(&c, 6.0).await,
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert_eq!(c.px4_mode(), Some((4, 3)), "still holding on the ground");
    // STATUSTEXT splits long texts into 50-byte chunks: read them joined.
    let texts = c.texts().concat();
    let about = |s: &str| texts.matches(s).count();
    assert!(about("offboard setpoint stream") >= 1, "{texts}");
    assert!(about("coordinate frame 7 unsupported") == 1, "{texts}");
    assert!(
        about("SET_ATTITUDE_TARGET") == 1 && about("not a finite") == 1,
        "{texts}"
    );
    // 20 rounds of refusals in about 0.4 s: one text per kind of refusal (frames 7 and 9 are one
    // kind), not one per message.
    assert!(about("unsupported") <= 2, "{texts}"); // 40 frame refusals, 1 text (2 if the run stalled 5 s)

    // MAVSDK's sequence: stream first, then start. Goto (0, 0, -2) from the ground.
    let up = setpoint(
        target,
        MavFrame::MAV_FRAME_LOCAL_NED,
        POSITION_NED,
        [0.0, 0.0, -2.0],
        [0.0; 3],
    );
    for _ in 0..3 {
        c.send(&up).await.unwrap();
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert_eq!(set_mode(&c, 6.0).await, MavResult::MAV_RESULT_ACCEPTED);
    stream_until(&c, &up, 60.0, "takeoff goto", |c| {
        local_ned(c)
            .map(|p| dist(p, [0.0, 0.0, -2.0]) < 0.3)
            .unwrap_or(false)
    })
    .await;
    match c.latest(0) {
        Some(MavMessage::HEARTBEAT(h)) => {
            assert_eq!(h.custom_mode, 393216, "OFFBOARD in the heartbeat")
        }
        other => panic!("{other:?}"),
    }

    // Goto (3 N, 2 E, -3) and settle there.
    let goal = [3.0f32, 2.0, -3.0];
    let go = setpoint(
        target,
        MavFrame::MAV_FRAME_LOCAL_NED,
        POSITION_NED,
        goal,
        [0.0; 3],
    );
    let t0 = c.vehicle_time_s().unwrap();
    stream_until(&c, &go, 60.0, "goto", |c| {
        local_ned(c).map(|p| dist(p, goal) < 0.3).unwrap_or(false)
    })
    .await;
    let t_reach = c.vehicle_time_s().unwrap() - t0;
    let t1 = c.vehicle_time_s().unwrap();
    stream_until(&c, &go, 30.0, "settle", |c| {
        c.vehicle_time_s().unwrap_or(0.0) - t1 > 5.0
    })
    .await;
    let settled = dist(local_ned(&c).unwrap(), goal);
    assert!(settled < 0.3, "settled {settled:.3} m from the goal");

    // Velocity 1 m/s east: the vehicle moves east.
    let east = setpoint(
        target,
        MavFrame::MAV_FRAME_LOCAL_NED,
        VELOCITY_NED,
        [0.0; 3],
        [0.0, 1.0, 0.0],
    );
    let e0 = local_ned(&c).unwrap()[1];
    stream_until(&c, &east, 30.0, "moving east", |c| {
        local_ned(c).map(|p| p[1] > e0 + 3.0).unwrap_or(false)
    })
    .await;

    // Stop there (a position setpoint), then the stream stops: after COM_OF_LOSS_T the failsafe
    // holds (PX4's default COM_OBL_RC_ACT 0; without sticks that is a position hold), with a
    // critical STATUSTEXT, COM_OF_LOSS_T of vehicle time after the last setpoint.
    let stop_at = [3.0f32, e0 + 5.0, -3.0];
    let stop = setpoint(
        target,
        MavFrame::MAV_FRAME_LOCAL_NED,
        POSITION_NED,
        stop_at,
        [0.0; 3],
    );
    stream_until(&c, &stop, 60.0, "stop east", |c| {
        local_ned(c)
            .map(|p| dist(p, stop_at) < 0.3)
            .unwrap_or(false)
    })
    .await;
    let (v0, w0) = (c.vehicle_time_s().unwrap(), std::time::Instant::now());
    c.wait_until(
        600.0,
        Duration::from_secs(20),
        "offboard loss -> hold, with its STATUSTEXT",
        // The HEARTBEAT with the new mode goes out before the texts: wait for both.
        |c| c.px4_mode() == Some((4, 3)) && c.texts().concat().contains("offboard setpoints lost"),
    )
    .await
    .unwrap();
    let lost_after_s = c.vehicle_time_s().unwrap() - v0;
    let speed = lost_after_s / w0.elapsed().as_secs_f64();
    // PX4's rule, on vehicle time: the loss shows COM_OF_LOSS_T (1 s) after the last setpoint.
    assert!(
        (0.8..3.0).contains(&lost_after_s),
        "the loss showed {lost_after_s:.2} s of vehicle time after the stream stopped"
    );
    assert!(
        c.texts().concat().contains("offboard setpoints lost"),
        "{:?}",
        c.texts()
    );
    let held = local_ned(&c).unwrap();
    assert!(
        dist(held, stop_at) < 0.5,
        "the failsafe holds where it was: {held:?}"
    );

    // Land from there.
    c.command_ok(MavCmd::MAV_CMD_NAV_LAND, [f32::NAN; 7])
        .await
        .unwrap();
    c.wait_until(120.0, Duration::from_secs(60), "landed and disarmed", |c| {
        !c.armed()
    })
    .await
    .unwrap();

    // Truth (ENU): the goto point (3 N, 2 E, 3 up) is (2, 3, 3) in the plant's frame.
    let path = sitl.stop().await;
    let t = truth_log::read(&path).expect("truth log");
    let closest = t
        .iter()
        .map(|s| {
            let [x, y, z] = s.pos_enu_m;
            ((x - 2.0).powi(2) + (y - 3.0).powi(2) + (z - 3.0).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min);
    assert!(
        closest < 0.3,
        "truth came within {closest:.3} m of the goto point"
    );
    let xmax = t
        .iter()
        .map(|s| s.pos_enu_m[0])
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        xmax > 5.0,
        "the velocity setpoint moved it east: max x {xmax:.2}"
    );
    eprintln!(
        "offboard: goto reached in {t_reach:.1} s vehicle time, settled {settled:.3} m, truth closest {closest:.3} m; loss after {lost_after_s:.2} s vehicle time, paced at {speed:.1}x real time"
    );
}
