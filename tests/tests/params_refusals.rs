//! Over real processes and UDP: frames carrying enum values our dialect does not know are
//! answered in the protocol's terms (PARAM_ERROR + PARAM_VALUE, MISSION_ACK UNSUPPORTED_FRAME /
//! UNSUPPORTED with the mission type echoed) and nothing stored changes; a flood of 1 000
//! controller-weight changes costs a few rebuilds and no pile of threads.

use autopilot::io::wire::{Encoder, Identity};
use mavlink::dialects::common::*;
use mavlink::MavlinkReader;
use sitl_harness::client::name16;
use sitl_harness::{Program, Sitl, SitlOptions};
use std::net::SocketAddr;
use std::time::Duration;
use tokio::net::UdpSocket;

fn options() -> SitlOptions {
    let exe = env!("CARGO_BIN_EXE_sitl-proc");
    SitlOptions::new(
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    )
}

/// A ground station speaking raw frames (so it can send values the typed structs cannot hold
/// and read replies the typed parser would drop).
struct RawGcs {
    sock: UdpSocket,
    to: SocketAddr,
    enc: Encoder,
}

/// One received frame: message id and payload, zero-filled to 255 bytes (MAVLink 2 truncation).
type Frame = (u32, Vec<u8>);

impl RawGcs {
    async fn send(&mut self, m: &MavMessage, patches: &[(usize, u8)]) {
        let f = self.enc.encode_patched(m, patches);
        self.sock.send_to(&f, self.to).await.unwrap();
    }

    /// Frames until one satisfies `done` (returned last). The timeout is a safety net only.
    async fn until(&self, what: &str, mut done: impl FnMut(&Frame) -> bool) -> Vec<Frame> {
        let mut seen: Vec<Frame> = vec![];
        let mut buf = vec![0u8; 4096];
        let r = tokio::time::timeout(Duration::from_secs(60), async {
            loop {
                let Ok((n, _)) = self.sock.recv_from(&mut buf).await else {
                    continue;
                };
                let mut r = MavlinkReader::new(&buf[..n]);
                while let Ok(raw) = r.read_any_raw_message::<MavMessage>() {
                    let mut p = raw.payload().to_vec();
                    p.resize(255, 0);
                    seen.push((raw.message_id(), p));
                    if done(seen.last().unwrap()) {
                        return;
                    }
                }
            }
        })
        .await;
        assert!(r.is_ok(), "no {what}");
        seen
    }
}

fn texts(seen: &[Frame]) -> Vec<String> {
    seen.iter()
        .filter(|(id, _)| *id == 253)
        .map(|(_, p)| {
            let t = &p[1..51];
            let end = t.iter().position(|&c| c == 0).unwrap_or(50);
            String::from_utf8_lossy(&t[..end]).into_owned()
        })
        .collect()
}

fn param_value_of<'a>(seen: &'a [Frame], name: &str) -> Option<&'a [u8]> {
    seen.iter()
        .rev()
        .find(|(id, p)| {
            *id == 22 && p[8..24].starts_with(name.as_bytes()) && p[8 + name.len()] == 0
        })
        .map(|(_, p)| &p[..])
}

fn item(seq: u16, command: u16, frame: u8, lat: i32, lon: i32) -> (MavMessage, Vec<(usize, u8)>) {
    let m = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param2: 1.0,
        x: lat,
        y: lon,
        z: 5.0,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
        current: (seq == 0) as u8,
        autocontinue: 1,
        ..Default::default()
    });
    let [lo, hi] = command.to_le_bytes();
    (m, vec![(30, lo), (31, hi), (34, frame)])
}

fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        ..Default::default()
    })
}

fn is_ack(f: &Frame) -> bool {
    f.0 == 47
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_enum_values_are_refused_in_the_protocols_terms() {
    let mut s = Sitl::start(options()).await.unwrap();
    let mut g = RawGcs {
        sock: s.gcs_sock.take().unwrap(),
        to: s.autopilot_gcs,
        enc: Encoder::new(Identity {
            sysid: 245,
            compid: 190,
        }),
    };
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        ..Default::default()
    });
    g.send(&hb, &[]).await;
    // Where the vehicle is (GLOBAL_POSITION_INT: lat at 4, lon at 8), for a valid mission.
    let seen = g.until("GLOBAL_POSITION_INT", |f| f.0 == 33).await;
    let p = &seen.last().unwrap().1;
    let lat = i32::from_le_bytes(p[4..8].try_into().unwrap());
    let lon = i32::from_le_bytes(p[8..12].try_into().unwrap());

    // A valid one-item mission, stored.
    g.send(&count(1), &[]).await;
    g.until("MISSION_REQUEST_INT 0", |f| f.0 == 51).await;
    let (m, patch) = item(0, 16, 6, lat + 100, lon);
    g.send(&m, &patch).await;
    let seen = g.until("MISSION_ACK", is_ack).await;
    assert_eq!(seen.last().unwrap().1[2], 0, "valid mission accepted");

    // PARAM_SET with param_type 0 and 255: PARAM_ERROR (TYPE_UNSUPPORTED), the unchanged
    // PARAM_VALUE, a STATUSTEXT.
    let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: f32::from_bits(1),
        target_system: 1,
        target_component: 1,
        param_id: name16("MPC_N"),
        param_type: MavParamType::MAV_PARAM_TYPE_INT32,
    });
    for ty in [0u8, 255] {
        g.send(&set, &[(22, ty)]).await;
        let seen = g
            .until("PARAM_VALUE after PARAM_ERROR", |f| {
                f.0 == 22 && f.1[8..14] == *b"MPC_N\0"
            })
            .await;
        // PARAM_ERROR: param_index i16 at 0, targets 2/3, param_id 4..20, error 20.
        let err = seen.iter().find(|(id, _)| *id == 345).expect("PARAM_ERROR");
        assert_eq!(&err.1[4..10], b"MPC_N\0");
        assert_eq!(err.1[20], 6, "MAV_PARAM_ERROR_TYPE_UNSUPPORTED");
        let v = param_value_of(&seen, "MPC_N").unwrap();
        assert_eq!(
            u32::from_le_bytes(v[0..4].try_into().unwrap()),
            50,
            "MPC_N unchanged (bytewise INT32)"
        );
        assert!(
            texts(&seen).iter().any(|t| t.contains("param_type")),
            "{:?}",
            texts(&seen)
        );
    }

    // Items with frame 200 and command 0 inside an upload: UNSUPPORTED_FRAME / UNSUPPORTED.
    for (command, frame, want) in [(16u16, 200u8, 2u8), (0, 6, 3)] {
        g.send(&count(2), &[]).await;
        g.until("MISSION_REQUEST_INT 0", |f| f.0 == 51).await;
        let (m, patch) = item(0, command, frame, lat, lon);
        g.send(&m, &patch).await;
        let seen = g.until("MISSION_ACK", is_ack).await;
        let ack = &seen.last().unwrap().1;
        assert_eq!(
            (ack[2], ack[3]),
            (want, 0),
            "command {command} frame {frame}"
        );
    }

    // Mission type 3 on COUNT, REQUEST_LIST and CLEAR_ALL: UNSUPPORTED, type 3 echoed.
    let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        ..Default::default()
    });
    for (m, at) in [(count(2), 4), (list.clone(), 2), (clear, 2)] {
        g.send(&m, &[(at, 3)]).await;
        let seen = g.until("MISSION_ACK", is_ack).await;
        let ack = &seen.last().unwrap().1;
        assert_eq!((ack[2], ack[3]), (3, 3), "MAV_MISSION_UNSUPPORTED, type 3");
    }

    // The stored mission is the valid one.
    g.send(&list, &[]).await;
    let seen = g.until("MISSION_COUNT", |f| f.0 == 44).await;
    assert_eq!(seen.last().unwrap().1[0], 1, "one item stored");
    s.stop().await;
}

fn threads_of(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("Threads:"))
        .and_then(|v| v.trim().parse().ok())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_flood_of_weight_changes_costs_a_few_rebuilds() {
    let mut s = Sitl::start(options()).await.unwrap();
    let pid = s.autopilot.id().unwrap();
    let c = s.mavsdk_client().unwrap();
    c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    let before = threads_of(pid);
    let n = 1000;
    // The flood itself, fire and forget: a few of these may be dropped by a full receive buffer,
    // which changes nothing (each is superseded by the next); the last one goes with an answer.
    for k in 0..n - 1 {
        let m = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 100.0 + k as f32,
            target_system: 1,
            target_component: 1,
            param_id: name16("MPC_QX_VEL"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        c.send(&m).await.unwrap();
        if k % 100 == 0 {
            tokio::task::yield_now().await;
        }
    }
    let last = 100.0 + (n - 1) as f32;
    // The vehicle works through the flood (each accepted change is persisted), so the answer we
    // get may be the echo of an earlier flood value, and our datagram may meet a full receive
    // buffer: set it until the vehicle echoes the last value itself (wall-clock safety net).
    let mut echoed = None;
    let give_up = std::time::Instant::now() + Duration::from_secs(120);
    while std::time::Instant::now() < give_up {
        let (v, _) = c
            .param_set("MPC_QX_VEL", last, MavParamType::MAV_PARAM_TYPE_REAL32)
            .await
            .unwrap();
        echoed = Some(v);
        if v == last {
            break;
        }
    }
    assert_eq!(echoed, Some(last), "the last value of the flood was taken");
    let mut most_threads = 0;
    // Wait for the rebuild of the last value (each build reports its running number).
    let built = c
        // Builds run on the wall clock while lockstep races ahead: wait for the message itself
        // (no vehicle-time limit), with a wall-clock safety net.
        .wait_until(
            f64::INFINITY,
            Duration::from_secs(300),
            "the last rebuild",
            |c| {
                most_threads = most_threads.max(threads_of(pid).unwrap_or(0));
                c.texts()
                    .iter()
                    .any(|t| t.contains("controller rebuilt") && t.ends_with(&format!("={last}")))
            },
        )
        .await;
    let texts = c.texts();
    built.unwrap_or_else(|e| panic!("{e}: {texts:?}"));
    let builds: Vec<u64> = texts
        .iter()
        .filter_map(|t| t.strip_prefix("controller rebuilt #"))
        .filter_map(|t| t.split(|ch: char| !ch.is_ascii_digit()).next())
        .filter_map(|t| t.parse().ok())
        .collect();
    let started = builds.iter().copied().max().unwrap_or(0);
    println!(
        "{n} changes: {started} builds started, threads {before:?} before, at most {most_threads}"
    );
    // Changes that arrive while a build runs are coalesced into the next one, so the count is
    // about the flood's wall duration over one build's: 3 on an idle machine, 9 with four other
    // builds on the same two cores, 22 at load average 13 beside another test process (each
    // accepted change is persisted before its echo, and that slows the flood more than the build).
    // One build per 20 changes at most: far fewer than the changes, never one each; that at
    // most one build is ever in flight is the thread bound below.
    assert!(
        (1..=n / 20).contains(&started),
        "{started} builds for {n} changes: {texts:?}"
    );
    if let Some(b) = before {
        assert!(
            most_threads <= b + 2,
            "threads {b} before the flood, {most_threads} during it"
        );
    }
    assert_eq!(c.param_get("MPC_QX_VEL").await.unwrap().0, last);
    s.stop().await;
}
