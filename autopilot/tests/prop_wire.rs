//! Property tests of the autopilot's datagram parser (`io/wire.rs`) on the shared hostile
//! generator: it never panics; every frame with a valid CRC comes out once, in order, even among
//! garbage; typed frames decode to the message that was sent; a command id the dialect has no
//! enum for is kept with its id and targets; a raw COMMAND_ACK carries any id and result.
//!
//! Brief by default; longer on demand: `PROP_CASES=100000 cargo test -p autopilot --test
//! prop_wire --release -- --nocapture`.

use autopilot::io::wire::{parse_datagram, Encoder, Identity, Unparsed};
use mavlink::dialects::common::*;
use mavlink::Message;
use num_traits::FromPrimitive;
use rand::Rng;
use sitl_harness::garbage::{self, for_cases, Garbage, Kind};

/// The frame `msg` re-encoded with the header `parse_datagram` reported (sequence 0).
fn reencode(sysid: u8, compid: u8, msg: &MavMessage) -> Vec<u8> {
    garbage::frame(sysid, compid, 0, msg)
}

#[test]
fn any_datagram_parses_without_panic_and_valid_frames_come_out_in_order() {
    for_cases("wire datagrams", 300, |r, seed| {
        let mut g = Garbage::new(seed, r.gen());
        // A datagram of up to 4 typed frames (sequence 0, so they re-encode byte for byte),
        // optionally with garbage before, between and after.
        let n = r.gen_range(0..5);
        let mut sent = vec![];
        let mut dgram = vec![];
        let junk = r.gen_bool(0.5);
        for _ in 0..n {
            if junk {
                // Bytes without a frame start cannot hide a frame (0xFD / 0xFE removed).
                let j = g.junk();
                dgram.extend_from_slice(&j);
            }
            let m = garbage::hostile(g.rng());
            let f = reencode(7, 190, &m);
            dgram.extend_from_slice(&f);
            sent.push(f);
        }
        let got = parse_datagram(&dgram);
        assert_eq!(got.len(), sent.len(), "every frame once");
        for (inb, f) in got.iter().zip(&sent) {
            assert_eq!((inb.sysid, inb.compid), (7, 190));
            let m = inb.msg.as_ref().expect("typed frames decode");
            assert_eq!(&reencode(7, 190, m), f, "decodes to what was sent");
        }
        // Any other datagram of the generator: no panic, and at most one frame per 8 bytes (a MAVLink 1 frame without payload).
        for _ in 0..20 {
            let d = g.next_datagram();
            assert!(parse_datagram(&d).len() <= d.len() / 8 + 1);
        }
    });
}

#[test]
fn a_crc_valid_frame_of_any_id_comes_out_once() {
    for_cases("wire every id", 20, |r, seed| {
        let mut g = Garbage::new(seed, 9);
        for &id in garbage::message_ids() {
            let len = r.gen_range(0..=255usize);
            let payload: Vec<u8> = (0..len).map(|_| r.gen()).collect();
            let f = garbage::raw_frame(9, 1, 0, id, &payload);
            let got = parse_datagram(&f);
            assert_eq!(got.len(), 1, "id {id}, {len} bytes");
            match &got[0].msg {
                Ok(m) => assert_eq!(m.message_id(), id),
                Err(Unparsed::Other { msg_id }) => assert_eq!(*msg_id, id),
                Err(Unparsed::Command { .. }) => assert!(id == 75 || id == 76),
                // PARAM_SET (23) with an unknown param_type.
                Err(Unparsed::ParamSet { .. }) => assert_eq!(id, 23),
                // MISSION_ITEM / MISSION_ITEM_INT with an unknown frame, command or type.
                Err(Unparsed::MissionItem { .. }) => assert!(id == 39 || id == 73),
                Err(Unparsed::Mission { msg_id, .. }) => assert_eq!(*msg_id, id),
            }
            let e = g.of_kind(Kind::ExtremePayload);
            assert!(parse_datagram(&e).len() <= 1);
        }
    });
}

#[test]
fn unknown_command_ids_keep_their_id_and_targets() {
    for_cases("wire command ids", 2000, |r, _| {
        let command: u16 = r.gen();
        let (ts, tc): (u8, u8) = (r.gen(), r.gen());
        // COMMAND_LONG payload: 7 floats, command u16 at 28, targets at 30 and 31, confirmation.
        let mut p = vec![0u8; 33];
        for b in p[..28].iter_mut() {
            *b = r.gen();
        }
        p[28..30].copy_from_slice(&command.to_le_bytes());
        p[30] = ts;
        p[31] = tc;
        while p.last() == Some(&0) {
            p.pop();
        }
        let got = parse_datagram(&garbage::raw_frame(245, 190, 0, 76, &p));
        assert_eq!(got.len(), 1);
        match &got[0].msg {
            Ok(MavMessage::COMMAND_LONG(m)) => {
                assert_eq!(m.command as u16, command);
                assert_eq!((m.target_system, m.target_component), (ts, tc));
            }
            Err(Unparsed::Command {
                command: c,
                target_system,
                target_component,
            }) => {
                assert!(MavCmd::from_u16(command).is_none(), "{command} has an enum");
                assert_eq!((*c, *target_system, *target_component), (command, ts, tc));
            }
            other => panic!("{other:?}"),
        }
    });
}

#[test]
fn a_raw_command_ack_carries_any_id_and_result() {
    for_cases("wire raw ack", 2000, |r, _| {
        let mut e = Encoder::new(Identity {
            sysid: r.gen(),
            compid: r.gen(),
        });
        let (command, result): (u16, u8) = (r.gen(), r.gen());
        let f = e.encode_raw_command_ack(command, result, (r.gen(), r.gen()));
        let mut reader = mavlink::MavlinkReader::new(&f[..]);
        let raw = reader
            .read_any_raw_message::<MavMessage>()
            .expect("a CRC-valid frame");
        assert_eq!(raw.message_id(), 77);
        let p = raw.payload();
        let b = |i: usize| p.get(i).copied().unwrap_or(0);
        assert_eq!(u16::from_le_bytes([b(0), b(1)]), command);
        assert_eq!(b(2), result);
        assert_eq!(parse_datagram(&f).len(), 1);
    });
}
