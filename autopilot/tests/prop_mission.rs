// MISSION_SET_CURRENT is deprecated in the XML but is what older clients send.
#![allow(deprecated)]

//! Property tests of the mission protocol state machine (`io/mission_protocol.rs`): two ground
//! stations interleave MISSION_* messages at random (uploads of their own tagged missions,
//! duplicates, out-of-order and hostile items, cancels, clears, downloads, set-current, upload
//! counts of 0 and beyond the limit) with time passing. It never panics; the stored mission only
//! changes with a MISSION_ACK ACCEPTED, and is then always one whole upload of one peer (never
//! mixed, never partial); requests are always answered, to the peer that asked; a download returns
//! the stored items; and every transfer ends (answered or timed out) once the peers go quiet.
//!
//! Longer on demand: `PROP_CASES=20000 cargo test -p autopilot --test prop_mission --release`.

use autopilot::core::geo::GeoPoint;
use autopilot::core::mission::RawItem;
use autopilot::core::time::{VehicleTime, WallTime};
use autopilot::core::vehicle::Vehicle;
use autopilot::io::mission_protocol::{MissionProtocol, Out, Peer, MAX_RETRIES, RETRY_S};
use autopilot::params::ParamTable;
use mavlink::dialects::common::*;
use mavlink::Message;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use sitl_harness::garbage::{for_cases, hostile};
use std::collections::HashMap;

const HOME: GeoPoint = GeoPoint {
    lat_deg: 46.5191,
    lon_deg: 6.5668,
    alt_amsl_m: 400.0,
};

const PEERS: [Peer; 2] = [
    Peer {
        link: 0,
        sysid: 245,
        compid: 190,
    },
    Peer {
        link: 1,
        sysid: 255,
        compid: 190,
    },
];

/// Item `seq` of upload `upload` of peer `p`: a waypoint whose longitude carries the tag.
fn tagged(p: usize, upload: u16, seq: u16, mt: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: 0.0,
        param2: 1.0,
        param3: 0.0,
        param4: f32::NAN,
        x: (HOME.lat_deg * 1e7) as i32 + 100 * seq as i32,
        y: (HOME.lon_deg * 1e7) as i32 + tag(p, upload),
        z: 3.0,
        seq,
        command: MavCmd::MAV_CMD_NAV_WAYPOINT,
        target_system: 1,
        target_component: 1,
        frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        current: (seq == 0) as u8,
        autocontinue: 1,
        mission_type: mt,
    })
}

fn tag(p: usize, upload: u16) -> i32 {
    1 + p as i32 * 1000 + (upload % 1000) as i32
}

/// What one simulated ground station is doing.
#[derive(Default, Clone, Copy)]
struct Gcs {
    upload: u16,
    next_seq: u16,
}

fn mission_type(r: &mut ChaCha8Rng) -> MavMissionType {
    match r.gen_range(0..10) {
        0 => MavMissionType::MAV_MISSION_TYPE_FENCE,
        1 => MavMissionType::MAV_MISSION_TYPE_RALLY,
        2 => MavMissionType::MAV_MISSION_TYPE_ALL,
        _ => MavMissionType::MAV_MISSION_TYPE_MISSION,
    }
}

fn target(msg: &MavMessage) -> Option<u8> {
    msg.target_system_id()
}

#[test]
fn two_peers_interleaving_never_mix_or_lose_the_stored_mission() {
    let mut v = Vehicle::new(ParamTable::new(), HOME);
    v.on_state(VehicleTime::ZERO, quad_model::State12::zeros());
    for_cases("mission protocol", 500, |r, _| {
        v.clear_mission();
        v.clear_fence();
        v.clear_rally();
        let mut p = MissionProtocol::default();
        let mut gcs = [Gcs::default(); 2];
        // (peer, upload) -> the count that upload announced.
        let mut counts: HashMap<(usize, u16), u16> = HashMap::new();
        let mut now = 0.0;
        for _ in 0..60 {
            let who = r.gen_range(0..2);
            let peer = PEERS[who];
            let before: Vec<RawItem> = v.mission().raw().to_vec();
            let mt = mission_type(r);
            let msg = match r.gen_range(0..20) {
                0..=2 => {
                    let count = match r.gen_range(0..10) {
                        0 => 0,
                        1 => r.gen(),
                        _ => r.gen_range(1..5),
                    };
                    // The peer's items carry the new tag once the vehicle starts the transfer.
                    counts.insert((who, gcs[who].upload.wrapping_add(1)), count);
                    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count,
                        target_system: 1,
                        target_component: 1,
                        mission_type: mt,
                        opaque_id: 0,
                    })
                }
                3..=9 => {
                    // Mostly the next item in order; sometimes a repeat or a skip.
                    let seq = match r.gen_range(0..6) {
                        0 => gcs[who].next_seq.saturating_sub(1),
                        1 => gcs[who].next_seq + 1,
                        _ => gcs[who].next_seq,
                    };
                    gcs[who].next_seq = seq + 1;
                    tagged(who, gcs[who].upload, seq, mt)
                }
                10 => match hostile(r) {
                    // A hostile item out of every upload's range: it can only be refused.
                    MavMessage::MISSION_ITEM_INT(mut m) => {
                        m.seq = 100 + r.gen_range(0..100);
                        MavMessage::MISSION_ITEM_INT(m)
                    }
                    other => other,
                },
                11 | 12 => MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                    target_system: 1,
                    target_component: 1,
                    mission_type: mt,
                }),
                13 | 14 => MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq: r.gen_range(0..6),
                    target_system: 1,
                    target_component: 1,
                    mission_type: mt,
                }),
                15 => MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                    target_system: 1,
                    target_component: 1,
                    mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                    mission_type: mt,
                    opaque_id: 0,
                }),
                16 => MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                    target_system: 1,
                    target_component: 1,
                    mission_type: mt,
                }),
                17 => MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                    seq: r.gen_range(0..6),
                    target_system: 1,
                    target_component: 1,
                }),
                _ => {
                    now += r.gen_range(0.0..1.2);
                    let out = p.on_tick(WallTime::from_s(now));
                    check_outputs(&out);
                    assert_eq!(v.mission().raw(), &before[..], "a tick changed the mission");
                    continue;
                }
            };
            now += r.gen_range(0.0..0.05);
            let out = p
                .on_message(WallTime::from_s(now), peer, &msg, &mut v)
                .unwrap_or_default();
            if std::env::var_os("PROP_TRACE").is_some() {
                eprintln!("{now:.2} peer {who}: {msg:?}\n    -> {out:?}");
            }
            check_outputs(&out);
            // A COUNT answered with a request for item 0 starts (or restarts) the peer's upload;
            // a refused one leaves the transfer in progress as it was.
            if matches!(msg, MavMessage::MISSION_COUNT(_))
                && out.iter().any(|o| {
                    matches!(o, Out::Send(q, MavMessage::MISSION_REQUEST_INT(m)) if *q == peer && m.seq == 0)
                })
            {
                gcs[who].upload = gcs[who].upload.wrapping_add(1);
                gcs[who].next_seq = 0;
            }
            let to_sender = out
                .iter()
                .filter(|o| matches!(o, Out::Send(q, _) if *q == peer))
                .count();
            match &msg {
                MavMessage::MISSION_COUNT(_)
                | MavMessage::MISSION_REQUEST_LIST(_)
                | MavMessage::MISSION_REQUEST_INT(_)
                | MavMessage::MISSION_CLEAR_ALL(_) => {
                    assert!(to_sender >= 1, "{} unanswered", msg.message_name())
                }
                _ => {}
            }
            // A download returns exactly the stored item.
            if let MavMessage::MISSION_REQUEST_INT(q) = &msg {
                if q.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION {
                    if let Some(s) = v.mission().raw().get(q.seq as usize) {
                        let sent = out.iter().find_map(|o| match o {
                            Out::Send(_, MavMessage::MISSION_ITEM_INT(m)) => Some(m),
                            _ => None,
                        });
                        let m = sent.expect("stored item sent");
                        assert_eq!((m.seq, m.x, m.y), (s.seq, s.x, s.y));
                        assert_eq!(m.z.to_bits(), s.z.to_bits());
                    }
                }
            }
            let after = v.mission().raw();
            if after != &before[..] {
                let accepted = out.iter().any(|o| {
                    matches!(o, Out::Send(_, MavMessage::MISSION_ACK(a))
                        if a.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
                });
                assert!(accepted, "the mission changed without an ACCEPTED ack");
            }
            check_whole_upload(after, &counts);
            let n = v.mission().len();
            assert!(n == 0 || (v.mission_current() as usize) < n);
        }
        // The peers go quiet: every transfer ends within the retries, with a final answer.
        for _ in 0..(MAX_RETRIES + 4) * 3 {
            now += RETRY_S;
            check_outputs(&p.on_tick(WallTime::from_s(now)));
        }
        now += 10.0;
        check_outputs(&p.on_tick(WallTime::from_s(now)));
        assert!(!p.busy(), "a transfer never ended");
    });
}

/// Every message goes to the peer it names.
fn check_outputs(out: &[Out]) {
    for o in out {
        if let Out::Send(peer, m) = o {
            if let Some(t) = target(m) {
                assert_eq!(t, peer.sysid, "{} to the wrong system", m.message_name());
            }
        }
    }
}

/// A stored mission is one whole upload: one tag, seq 0..n in order, n as announced.
fn check_whole_upload(items: &[RawItem], counts: &HashMap<(usize, u16), u16>) {
    let Some(first) = items.first() else { return };
    let t = first.y - (HOME.lon_deg * 1e7) as i32;
    let (p, upload) = ((t - 1) / 1000, ((t - 1) % 1000) as u16);
    for (i, it) in items.iter().enumerate() {
        assert_eq!(it.seq as usize, i, "items in order");
        assert_eq!(it.y, first.y, "items of one upload only (mixed: {items:?})");
        assert_eq!(it.x, (HOME.lat_deg * 1e7) as i32 + 100 * i as i32);
    }
    let announced = counts
        .iter()
        .filter(|((q, u), _)| *q as i32 == p && *u % 1000 == upload)
        .map(|(_, c)| *c as usize)
        .collect::<Vec<_>>();
    assert!(
        announced.contains(&items.len()),
        "stored {} items of an upload that announced {announced:?}",
        items.len()
    );
}
