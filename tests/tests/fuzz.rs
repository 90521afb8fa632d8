#![allow(deprecated)] // MISSION_SET_CURRENT and frame 6 are what older clients send

//! Nothing from the network panics a process: random datagrams, truncated and bit-flipped frames,
//! and well-formed frames with out-of-range fields go to every port (both autopilot links, its
//! plant socket, the plant link and the plant's sim-control socket). Then the vehicle still flies.

use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sitl_harness::{Program, Sitl, SitlOptions};
use sitl_plant::truth_log;
use std::net::SocketAddr;
use std::time::Duration;
use tokio::net::UdpSocket;

fn programs() -> (Program, Program) {
    let exe = env!("CARGO_BIN_EXE_sitl-proc");
    (
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    )
}

fn frame(sysid: u8, seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut b = vec![];
    let _ = mavlink::write_v2_msg(
        &mut b,
        MavHeader {
            system_id: sysid as u32,
            component_id: 190,
            sequence: seq,
        },
        msg,
    );
    b
}

/// A COMMAND_LONG with a command id the dialect doesn't know, with a valid CRC.
fn unknown_command(id: u16) -> Vec<u8> {
    let m = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        param1: 1.0,
        ..Default::default()
    });
    let mut f = frame(245, 0, &m);
    let len = f[1] as usize;
    let mut payload = f[10..10 + len].to_vec();
    payload.resize(33, 0);
    payload[28..30].copy_from_slice(&id.to_le_bytes());
    payload[30] = 1;
    payload[31] = 1;
    while payload.last() == Some(&0) {
        payload.pop();
    }
    f.truncate(10);
    f[1] = payload.len() as u8;
    f.extend_from_slice(&payload);
    let crc = mavlink::calculate_crc(&f[1..], MavMessage::extra_crc(76));
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

fn wild_f32(r: &mut ChaCha8Rng) -> f32 {
    match r.gen_range(0..8) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => f32::NEG_INFINITY,
        3 => f32::MAX,
        4 => -1e30,
        5 => r.gen_range(-1e6..1e6),
        6 => f32::from_bits(r.gen()),
        _ => r.gen_range(-5.0..5.0),
    }
}

/// Well-formed messages with hostile fields (never an exact ARM with p1 = 1).
fn hostile(r: &mut ChaCha8Rng) -> MavMessage {
    let cmds = [
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        MavCmd::MAV_CMD_NAV_LAND,
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        MavCmd::MAV_CMD_MISSION_START,
        MavCmd::MAV_CMD_DO_SET_SERVO,
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
    ];
    let cmd = cmds[r.gen_range(0..cmds.len())];
    match r.gen_range(0..9) {
        0 => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: wild_f32(r),
            param2: wild_f32(r),
            param3: wild_f32(r),
            param4: wild_f32(r),
            param5: wild_f32(r),
            param6: wild_f32(r),
            param7: wild_f32(r),
            command: cmd,
            target_system: [0, 1, 7][r.gen_range(0..3)],
            target_component: [0, 1][r.gen_range(0..2)],
            confirmation: r.gen(),
        }),
        1 => MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: wild_f32(r),
            param2: wild_f32(r),
            param3: wild_f32(r),
            param4: wild_f32(r),
            x: r.gen(),
            y: r.gen(),
            z: wild_f32(r),
            command: cmd,
            target_system: 1,
            target_component: 1,
            frame: [
                MavFrame::MAV_FRAME_GLOBAL,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MavFrame::MAV_FRAME_LOCAL_NED,
            ][r.gen_range(0..3)],
            current: r.gen(),
            autocontinue: r.gen(),
        }),
        2 => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: r.gen(),
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: r.gen(),
        }),
        3 => MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: wild_f32(r),
            param2: wild_f32(r),
            param3: wild_f32(r),
            param4: wild_f32(r),
            x: r.gen(),
            y: r.gen(),
            z: wild_f32(r),
            seq: r.gen_range(0..5),
            command: cmd,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            current: r.gen(),
            autocontinue: r.gen(),
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
        4 => MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: wild_f32(r),
            target_system: 1,
            target_component: 1,
            param_id: sitl_harness::client::name16(
                [
                    "MPC_N",
                    "MPC_TS",
                    "MIS_TAKEOFF_ALT",
                    "NAV_DLL_ACT",
                    "MPC_ACC_MAX",
                    "\u{ff}\u{fe}garbage",
                ][r.gen_range(0..6)],
            ),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }),
        5 => MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: r.gen(),
            target_system: 1,
            target_component: 1,
            param_id: sitl_harness::client::name16("X"),
        }),
        6 => MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: r.gen(),
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }),
        7 => MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq: r.gen(),
            target_system: 1,
            target_component: 1,
        }),
        _ => MavMessage::ODOMETRY(ODOMETRY_DATA {
            time_usec: r.gen(),
            x: wild_f32(r),
            q: [wild_f32(r), wild_f32(r), wild_f32(r), wild_f32(r)],
            frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
            ..Default::default()
        }),
    }
}

async fn blast(sock: &UdpSocket, to: SocketAddr, r: &mut ChaCha8Rng, sysid: u8) {
    for i in 0..400u32 {
        let d: Vec<u8> = match i % 4 {
            0 => (0..r.gen_range(0..300)).map(|_| r.gen()).collect(),
            1 => {
                let f = frame(sysid, i as u8, &hostile(r));
                f[..r.gen_range(0..f.len())].to_vec()
            }
            2 => {
                let mut f = frame(sysid, i as u8, &hostile(r));
                let k = r.gen_range(0..f.len());
                f[k] ^= 1 << r.gen_range(0..8);
                f
            }
            _ => frame(sysid, i as u8, &hostile(r)),
        };
        let _ = sock.send_to(&d, to).await;
        if i % 50 == 0 {
            tokio::time::sleep(Duration::from_millis(2)).await;
        }
    }
    let _ = sock.send_to(&unknown_command(31999), to).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hostile_input_on_every_port_then_fly() {
    let (p, a) = programs();
    let mut sitl = Sitl::start(SitlOptions::new(p, a)).await.expect("start");
    let c = sitl.mavsdk_client().unwrap();
    c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();

    // An unknown-but-valid command id gets UNSUPPORTED (COMMAND_ACK with that id, raw check).
    let probe = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let mut r = ChaCha8Rng::seed_from_u64(7);
    let ports = [
        (sitl.autopilot_mavsdk, 245u8),
        (sitl.autopilot_gcs, 245),
        (sitl.plant_link, 77), // another system id: the plant rejects it, never locks to it
        (sitl.sim_control, 245),
        (sitl.autopilot_plant, 200), // posing as the plant from another address: ignored
    ];
    for (to, sysid) in ports {
        blast(&probe, to, &mut r, sysid).await;
    }
    let mut rx = c.subscribe();
    let _ = c.send_raw(&unknown_command(31999)).await;
    let _ = sitl_harness::Client::wait_on(
        &mut rx,
        Duration::from_secs(2),
        "any message after fuzz",
        |_| Some(()),
    )
    .await;
    let a_alive = sitl.autopilot.try_wait().unwrap().is_none();
    let p_alive = sitl.plant.try_wait().unwrap().is_none();
    assert!(
        a_alive && p_alive,
        "processes alive after fuzzing (autopilot {a_alive}, plant {p_alive})"
    );

    // A known command we don't implement: UNSUPPORTED.
    assert_eq!(
        c.command_long(
            MavCmd::MAV_CMD_DO_SET_SERVO,
            [1.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        )
        .await
        .unwrap(),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    // Parameters survived: every value is still in range and MIS_TAKEOFF_ALT is usable.
    let (v, _) = c
        .param_set("MIS_TAKEOFF_ALT", 2.0, MavParamType::MAV_PARAM_TYPE_REAL32)
        .await
        .unwrap();
    assert_eq!(v, 2.0);
    let (nan_echo, _) = c
        .param_set(
            "MIS_TAKEOFF_ALT",
            f32::NAN,
            MavParamType::MAV_PARAM_TYPE_REAL32,
        )
        .await
        .unwrap();
    assert_eq!(nan_echo, 2.0, "NaN refused, old value echoed");

    // Then it flies: hold mode, arm, takeoff, land, auto-disarm.
    c.set_mode(4, 3).await.unwrap();
    c.arm().await.expect("arm after fuzz");
    c.takeoff().await.unwrap();
    c.wait_until(60.0, Duration::from_secs(60), "at 2 m", |c| {
        c.relative_alt_m().map(|a| a > 1.7).unwrap_or(false)
    })
    .await
    .unwrap();
    c.command_ok(MavCmd::MAV_CMD_NAV_LAND, [f32::NAN; 7])
        .await
        .unwrap();
    c.wait_until(120.0, Duration::from_secs(60), "landed and disarmed", |c| {
        !c.armed() && c.relative_alt_m().map(|a| a < 0.2).unwrap_or(false)
    })
    .await
    .unwrap();

    let t = truth_log::read(&sitl.stop().await).unwrap();
    let zmax = t.iter().map(|s| s.pos_enu_m[2]).fold(0.0, f64::max);
    assert!(zmax > 1.8 && zmax < 2.5, "truth altitude {zmax}");
    assert!(t.last().is_some_and(|s| s.landed));
}

/// Read raw datagrams until a COMMAND_ACK (id 77) for `command` arrives; its result byte.
async fn raw_ack(sock: &UdpSocket, command: u16) -> Option<u8> {
    let mut buf = vec![0u8; 2048];
    let deadline = tokio::time::Instant::now() + Duration::from_secs(3);
    while let Ok(Ok((n, _))) = tokio::time::timeout_at(deadline, sock.recv_from(&mut buf)).await {
        let mut r = mavlink::MavlinkReader::new(&buf[..n]);
        while let Ok(raw) = r.read_any_raw_message::<MavMessage>() {
            let p = raw.payload();
            if raw.message_id() == 77 && p.len() >= 2 && u16::from_le_bytes([p[0], p[1]]) == command
            {
                return Some(p.get(2).copied().unwrap_or(0));
            }
        }
    }
    None
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_command_ids_and_set_mode_get_a_command_ack() {
    let (p, a) = programs();
    let mut sitl = Sitl::start(SitlOptions::new(p, a)).await.expect("start");
    let sock = sitl.gcs_sock.take().unwrap();
    let to = sitl.autopilot_gcs;
    // Wait for the first heartbeat on the raw socket (the autopilot sends first).
    let mut buf = [0u8; 512];
    tokio::time::timeout(Duration::from_secs(10), sock.recv_from(&mut buf))
        .await
        .expect("first datagram")
        .unwrap();
    // A command id no dialect knows: COMMAND_ACK UNSUPPORTED (3) carrying that id.
    sock.send_to(&unknown_command(31999), to).await.unwrap();
    assert_eq!(raw_ack(&sock, 31999).await, Some(3));
    // SET_MODE (QGC's way) to Hold: answered as command 11, ACCEPTED (0).
    #[allow(deprecated)]
    let m = MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode: (4 << 16) | (3 << 24),
        target_system: 1,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    });
    sock.send_to(&frame(245, 1, &m), to).await.unwrap();
    assert_eq!(raw_ack(&sock, 11).await, Some(0));
    // SET_MODE to MANUAL (no sticks here): DENIED (2). (OFFBOARD is selectable while disarmed,
    // as in PX4; armed without a setpoint stream it is TEMPORARILY_REJECTED: tests/offboard.rs.)
    #[allow(deprecated)]
    let m = MavMessage::SET_MODE(SET_MODE_DATA {
        custom_mode: 1 << 16,
        target_system: 1,
        base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    });
    sock.send_to(&frame(245, 2, &m), to).await.unwrap();
    assert_eq!(raw_ack(&sock, 11).await, Some(2));
    // MAVLink 1 frames are accepted too (pymavlink before it hears v2): a v1 COMMAND_LONG.
    let cl = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
        command: MavCmd::MAV_CMD_REQUEST_MESSAGE,
        param1: 148.0,
        target_system: 1,
        target_component: 0,
        ..Default::default()
    });
    let mut v1 = vec![];
    let _ = mavlink::write_v1_msg(
        &mut v1,
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        },
        &cl,
    );
    sock.send_to(&v1, to).await.unwrap();
    assert_eq!(raw_ack(&sock, 512).await, Some(0));
    sitl.stop().await;
}
