#![allow(deprecated)] // MISSION_SET_CURRENT and frame 6 are what older clients send

//! Frames the dialect half knows get an answer in protocol terms: a command id without an enum
//! gets COMMAND_ACK UNSUPPORTED with that id, SET_MODE is answered as command 11, MAVLink 1
//! frames are served. (Garbage on every socket, then a mission: `storm.rs`.)

use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};
use sitl_harness::garbage;
use sitl_harness::{Program, Sitl, SitlOptions};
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
    garbage::frame(sysid, 190, seq, msg)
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
