//! MAVLink framing at the socket boundary: datagrams to messages (v1 and v2 accepted, CRC
//! checked), messages to v2 frames. Frames that decode as MAVLink but carry a value our
//! dialect has no enum for (a command id, a `param_type`, a mission frame, command or type we
//! don't know) are read from the raw payload into [`Unparsed`] so the microservice can still
//! refuse them in its own terms (COMMAND_ACK, PARAM_ERROR, MISSION_ACK). MAVLink 2 signatures
//! are checked here against the key (the decision is [`super::signing`]'s) and our frames signed
//! once a [`Signer`] is set.

use super::signing::{FrameSignature, Key};
use mavlink::consts::v2::{IFLAG_SIGNED, SIGNATURE_VALUE_SIZE};
use mavlink::dialects::common::{MavMessage, MavMissionResult, COMMAND_ACK_DATA, MISSION_ACK_DATA};
use mavlink::{MAVLinkMessageRaw, MAVLinkV2MessageRaw, MavHeader, MavlinkReader, Message};

/// Our identity on every link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// System id (1 + instance).
    pub sysid: u8,
    /// Component id (1, MAV_COMP_ID_AUTOPILOT1).
    pub compid: u8,
}

/// A frame that passed the CRC but not our dialect's enums.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unparsed {
    /// COMMAND_LONG / COMMAND_INT with a command id or frame we have no enum for.
    Command {
        /// The raw MAV_CMD.
        command: u16,
        /// Target system.
        target_system: u8,
        /// Target component.
        target_component: u8,
    },
    /// PARAM_SET with a `param_type` we have no enum for.
    ParamSet {
        /// The raw 16-byte name.
        param_id: [u8; 16],
        /// The raw MAV_PARAM_TYPE.
        param_type: u8,
        /// Target system.
        target_system: u8,
        /// Target component.
        target_component: u8,
    },
    /// MISSION_ITEM / MISSION_ITEM_INT with a command, frame or mission type we have no enum for.
    MissionItem {
        /// Sequence number.
        seq: u16,
        /// The raw MAV_CMD.
        command: u16,
        /// The raw MAV_FRAME.
        frame: u8,
        /// The raw MAV_MISSION_TYPE.
        mission_type: u8,
        /// Target system.
        target_system: u8,
        /// Target component.
        target_component: u8,
    },
    /// Another mission-protocol message (COUNT, REQUEST_LIST, REQUEST(_INT), CLEAR_ALL, partial
    /// lists) with a mission type we have no enum for.
    Mission {
        /// Message id.
        msg_id: u32,
        /// The raw MAV_MISSION_TYPE.
        mission_type: u8,
        /// Target system.
        target_system: u8,
        /// Target component.
        target_component: u8,
    },
    /// Anything else.
    Other {
        /// Message id.
        msg_id: u32,
    },
}

impl Unparsed {
    /// The (target system, target component) the frame names, if it names one.
    pub fn targets(&self) -> Option<(u8, u8)> {
        match *self {
            Unparsed::Command {
                target_system,
                target_component,
                ..
            }
            | Unparsed::ParamSet {
                target_system,
                target_component,
                ..
            }
            | Unparsed::MissionItem {
                target_system,
                target_component,
                ..
            }
            | Unparsed::Mission {
                target_system,
                target_component,
                ..
            } => Some((target_system, target_component)),
            Unparsed::Other { .. } => None,
        }
    }
}

/// One received frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Inbound {
    /// Sender.
    pub sysid: u8,
    /// Sender component.
    pub compid: u8,
    /// Message id.
    pub msg_id: u32,
    /// The MAVLink 2 signature, if the frame carried one (checked against the key given to
    /// [`parse_datagram_keyed`]).
    pub signature: Option<FrameSignature>,
    /// The message, or what we could read of it.
    pub msg: Result<MavMessage, Unparsed>,
}

/// Every CRC-valid frame in a datagram, in order. Never panics on any input.
pub fn parse_datagram(buf: &[u8]) -> Vec<Inbound> {
    parse_datagram_keyed(buf, None)
}

/// [`parse_datagram`], checking each signature against `key` (without one, `matches` is false).
pub fn parse_datagram_keyed(buf: &[u8], key: Option<&Key>) -> Vec<Inbound> {
    let mut out = vec![];
    let mut reader = MavlinkReader::new(buf);
    // A datagram holds at most a few frames; the bound protects against pathological input.
    for _ in 0..64 {
        let raw = match reader.read_any_raw_message::<MavMessage>() {
            Ok(r) => r,
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(_) => continue,
        };
        let sysid = raw.system_id().min(255) as u8;
        let compid = raw.component_id();
        let id = raw.message_id();
        let payload = raw.payload();
        let msg = MavMessage::parse(raw.version(), id, payload).map_err(|_| unparsed(id, payload));
        let signature = match &raw {
            MAVLinkMessageRaw::V2(r) if r.incompatibility_flags() & IFLAG_SIGNED != 0 => {
                Some(FrameSignature {
                    link_id: r.signature_link_id(),
                    timestamp: r.signature_timestamp(),
                    matches: key.is_some_and(|k| {
                        constant_time_eq(&frame_signature(r, k), r.signature_value())
                    }),
                })
            }
            _ => None,
        };
        out.push(Inbound {
            sysid,
            compid,
            msg_id: id,
            signature,
            msg,
        });
    }
    out
}

/// The 48-bit signature of a signed frame (its link id and timestamp filled in) under `key`:
/// SHA-256 of key, header, payload, CRC, link id and timestamp (the spec's `sha256_48`). One
/// function for the check of inbound frames and the signing of ours.
fn frame_signature(frame: &MAVLinkV2MessageRaw, key: &Key) -> [u8; SIGNATURE_VALUE_SIZE] {
    let mut sig = [0u8; SIGNATURE_VALUE_SIZE];
    frame.calculate_signature(key.bytes(), &mut sig);
    sig
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Signs a link's outgoing frames: the key, our link id and the timestamp of the last frame.
#[derive(Clone, Debug)]
pub struct Signer {
    key: Key,
    link_id: u8,
    last_ticks: u64,
}

impl Signer {
    /// For `key` on link `link_id`, starting after `now_ticks`.
    pub fn new(key: Key, link_id: u8, now_ticks: u64) -> Self {
        Self {
            key,
            link_id,
            last_ticks: now_ticks,
        }
    }

    /// Turn an unsigned MAVLink 2 frame (8-bit system id) into a signed one: set the flag,
    /// redo the CRC, append link id, timestamp and signature. Each frame gets a timestamp one
    /// tick after the previous one at least, as the spec requires.
    fn sign(&mut self, frame: &mut Vec<u8>, now_ticks: u64) {
        let len = frame.get(1).copied().unwrap_or(0) as usize;
        if frame.len() != 10 + len + 2 || frame[0] != mavlink::MAV_STX_V2 {
            return; // not a frame we made; leave it unsigned
        }
        let msg_id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
        frame[2] |= IFLAG_SIGNED;
        let crc = mavlink::calculate_crc(&frame[1..10 + len], MavMessage::extra_crc(msg_id));
        frame[10 + len..].copy_from_slice(&crc.to_le_bytes());
        self.last_ticks = (self.last_ticks + 1).max(now_ticks);
        frame.push(self.link_id);
        frame.extend_from_slice(&self.last_ticks.to_le_bytes()[..6]);
        frame.extend_from_slice(&[0; SIGNATURE_VALUE_SIZE]);
        let mut raw = [0u8; mavlink::consts::MAX_FRAME_SIZE];
        raw[..frame.len()].copy_from_slice(frame);
        let sig = frame_signature(&MAVLinkV2MessageRaw::from_bytes_unparsed(raw), &self.key);
        let n = frame.len();
        frame[n - SIGNATURE_VALUE_SIZE..].copy_from_slice(&sig);
    }
}

fn unparsed(msg_id: u32, payload: &[u8]) -> Unparsed {
    // Offsets are the wire order (fields sorted by size, extensions last); MAVLink 2 truncates
    // trailing zeros, so read with zero fill.
    let b = |i: usize| payload.get(i).copied().unwrap_or(0);
    let u16_at = |i: usize| u16::from_le_bytes([b(i), b(i + 1)]);
    let mission = |targets: usize, mission_type: usize| Unparsed::Mission {
        msg_id,
        mission_type: b(mission_type),
        target_system: b(targets),
        target_component: b(targets + 1),
    };
    use mavlink::dialects::common::*;
    use mavlink::MessageData;
    const COMMAND_INT: u32 = COMMAND_INT_DATA::ID;
    const COMMAND_LONG: u32 = COMMAND_LONG_DATA::ID;
    const PARAM_SET: u32 = PARAM_SET_DATA::ID;
    const MISSION_ITEM: u32 = MISSION_ITEM_DATA::ID;
    const MISSION_ITEM_INT: u32 = MISSION_ITEM_INT_DATA::ID;
    const MISSION_REQUEST_PARTIAL_LIST: u32 = MISSION_REQUEST_PARTIAL_LIST_DATA::ID;
    const MISSION_WRITE_PARTIAL_LIST: u32 = MISSION_WRITE_PARTIAL_LIST_DATA::ID;
    const MISSION_REQUEST: u32 = MISSION_REQUEST_DATA::ID;
    const MISSION_COUNT: u32 = MISSION_COUNT_DATA::ID;
    const MISSION_REQUEST_INT: u32 = MISSION_REQUEST_INT_DATA::ID;
    const MISSION_REQUEST_LIST: u32 = MISSION_REQUEST_LIST_DATA::ID;
    const MISSION_CLEAR_ALL: u32 = MISSION_CLEAR_ALL_DATA::ID;
    match msg_id {
        // Command at 28, targets at 30 and 31.
        COMMAND_INT | COMMAND_LONG => Unparsed::Command {
            command: u16_at(28),
            target_system: b(30),
            target_component: b(31),
        },
        // Value f32, targets at 4 and 5, param_id at 6..22, param_type at 22.
        PARAM_SET => Unparsed::ParamSet {
            param_id: std::array::from_fn(|i| b(6 + i)),
            param_type: b(22),
            target_system: b(4),
            target_component: b(5),
        },
        // 7 x 4 bytes, seq 28, command 30, targets 32/33, frame 34, current 35, autocontinue
        // 36, mission_type 37.
        MISSION_ITEM | MISSION_ITEM_INT => Unparsed::MissionItem {
            seq: u16_at(28),
            command: u16_at(30),
            frame: b(34),
            mission_type: b(37),
            target_system: b(32),
            target_component: b(33),
        },
        // Two i16, targets, type.
        MISSION_REQUEST_PARTIAL_LIST | MISSION_WRITE_PARTIAL_LIST => mission(4, 6),
        // A u16, targets, type.
        MISSION_REQUEST | MISSION_COUNT | MISSION_REQUEST_INT => mission(2, 4),
        // Targets, type.
        MISSION_REQUEST_LIST | MISSION_CLEAR_ALL => mission(0, 2),
        _ => Unparsed::Other { msg_id },
    }
}

/// Encodes frames with one sequence counter per link.
#[derive(Clone, Debug)]
pub struct Encoder {
    id: Identity,
    seq: u8,
    signer: Option<Signer>,
    now_ticks: u64,
}

impl Encoder {
    /// For an identity.
    pub fn new(id: Identity) -> Self {
        Self {
            id,
            seq: 0,
            signer: None,
            now_ticks: 0,
        }
    }

    /// Sign every frame from now on (`Some`) or none (`None`).
    pub fn set_signer(&mut self, signer: Option<Signer>) {
        self.signer = signer;
    }

    /// Whether frames are signed.
    pub fn signing(&self) -> bool {
        self.signer.is_some()
    }

    /// The signing clock, ticks (the shell's; it only moves forward).
    pub fn set_clock(&mut self, now_ticks: u64) {
        self.now_ticks = self.now_ticks.max(now_ticks);
    }

    fn finish(&mut self, mut frame: Vec<u8>) -> Vec<u8> {
        if let Some(s) = &mut self.signer {
            s.sign(&mut frame, self.now_ticks);
        }
        frame
    }

    fn header(&mut self) -> MavHeader {
        let h = MavHeader {
            system_id: self.id.sysid as u32,
            component_id: self.id.compid,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        h
    }

    /// A MAVLink 2 frame (signed when a signer is set).
    pub fn encode(&mut self, msg: &MavMessage) -> Vec<u8> {
        let f = self.encode_unsigned(msg);
        self.finish(f)
    }

    fn encode_unsigned(&mut self, msg: &MavMessage) -> Vec<u8> {
        let mut buf = Vec::with_capacity(64);
        let h = self.header();
        // Writing into a Vec cannot fail.
        let _ = mavlink::write_v2_msg(&mut buf, h, msg);
        buf
    }

    /// A COMMAND_ACK for a command id our dialect has no enum for (so the typed struct can't
    /// carry it). Payload: command u16 at 0, result at 2.
    pub fn encode_raw_command_ack(
        &mut self,
        command: u16,
        result: u8,
        target: (u8, u8),
    ) -> Vec<u8> {
        let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            result: mavlink::dialects::common::MavResult::DEFAULT,
            target_system: target.0,
            target_component: target.1,
            ..Default::default()
        });
        let [lo, hi] = command.to_le_bytes();
        self.encode_patched(&ack, &[(0, lo), (1, hi), (2, result)])
    }

    /// A MISSION_ACK echoing a mission type our dialect has no enum for. Payload: targets at 0
    /// and 1, result at 2, mission_type at 3.
    pub fn encode_raw_mission_ack(
        &mut self,
        result: MavMissionResult,
        mission_type: u8,
        target: (u8, u8),
    ) -> Vec<u8> {
        let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: target.0,
            target_component: target.1,
            mavtype: result,
            ..Default::default()
        });
        self.encode_patched(&ack, &[(3, mission_type)])
    }

    /// Encode `msg`, overwrite payload bytes (`(offset, value)`) the typed struct cannot carry,
    /// re-truncate and recompute the CRC.
    pub fn encode_patched(&mut self, msg: &MavMessage, patches: &[(usize, u8)]) -> Vec<u8> {
        let f = self.encode_unsigned(msg);
        let len = f[1] as usize;
        if f.len() < 10 + len + 2 {
            return self.finish(f);
        }
        // The length may grow if the placeholder's zeros were truncated.
        let mut payload = f[10..10 + len].to_vec();
        for &(at, v) in patches {
            payload.resize(payload.len().max(at + 1), 0);
            payload[at] = v;
        }
        while payload.len() > 1 && payload.last() == Some(&0) {
            payload.pop();
        }
        let mut frame = f[..10].to_vec();
        frame[1] = payload.len() as u8;
        frame.extend_from_slice(&payload);
        let crc = mavlink::calculate_crc(&frame[1..], MavMessage::extra_crc(msg.message_id()));
        frame.extend_from_slice(&crc.to_le_bytes());
        self.finish(frame)
    }
}

/// NUL-padded fixed-size text.
pub fn char_array<const N: usize>(s: &str) -> mavlink::types::CharArray<N> {
    let mut b = [0u8; N];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    mavlink::types::CharArray::new(b)
}

/// The text of a fixed-size field, up to the first NUL (invalid UTF-8: lossy).
pub fn char_str<const N: usize>(a: &mavlink::types::CharArray<N>) -> String {
    let bytes: &[u8; N] = a;
    let end = bytes.iter().position(|&c| c == 0).unwrap_or(N);
    String::from_utf8_lossy(&bytes[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::*;

    #[test]
    fn round_trip_and_garbage() {
        let mut e = Encoder::new(Identity {
            sysid: 1,
            compid: 1,
        });
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let mut dgram = e.encode(&hb);
        dgram.extend_from_slice(&[0xfd, 3, 0, 0]); // truncated frame after a good one
        let got = parse_datagram(&dgram);
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].msg, Ok(hb));
        for n in 0..dgram.len() {
            let _ = parse_datagram(&dgram[..n]);
        }
        let noise: Vec<u8> = (0..2000u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        let _ = parse_datagram(&noise);
    }

    #[test]
    fn unknown_command_id_is_kept_and_refused_in_a_valid_ack() {
        // Build a COMMAND_LONG with a known id, then patch in an unknown one (31999).
        let mut e = Encoder::new(Identity {
            sysid: 255,
            compid: 190,
        });
        let f = e.encode_raw_command_ack(31999, 3, (255, 190));
        let got = parse_datagram(&f);
        assert_eq!(got.len(), 1, "ack with an unknown id still passes the CRC");
        assert_eq!(got[0].msg, Err(Unparsed::Other { msg_id: 77 }));
        // A known id through the same path decodes fully.
        let f = e.encode_raw_command_ack(400, 3, (255, 190));
        match &parse_datagram(&f)[0].msg {
            Ok(MavMessage::COMMAND_ACK(a)) => {
                assert_eq!(a.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
                assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
            }
            other => panic!("{other:?}"),
        }
    }

    fn signed_encoder(key: [u8; 32], link_id: u8) -> Encoder {
        let mut e = Encoder::new(Identity {
            sysid: 1,
            compid: 1,
        });
        e.set_signer(Some(Signer::new(Key::new(key).unwrap(), link_id, 1000)));
        e.set_clock(5000);
        e
    }

    #[test]
    fn signed_frames_verify_under_their_key_only() {
        let key = [42u8; 32];
        let mut e = signed_encoder(key, 3);
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let f1 = e.encode(&hb);
        let f2 = e.encode_raw_command_ack(31999, 3, (255, 190));
        for (f, id) in [(&f1, 0), (&f2, 77)] {
            let got = parse_datagram_keyed(f, Key::new(key).as_ref());
            assert_eq!(got.len(), 1);
            assert_eq!(got[0].msg_id, id);
            let s = got[0].signature.unwrap();
            assert!(s.matches, "our own signature verifies");
            assert_eq!(s.link_id, 3);
            let other = parse_datagram_keyed(f, Key::new([1; 32]).as_ref());
            assert!(!other[0].signature.unwrap().matches);
            assert!(
                !parse_datagram(f)[0].signature.unwrap().matches,
                "no key: no match"
            );
        }
        // Timestamps: the clock, then one tick more per frame.
        let ts = |f: &[u8]| parse_datagram(f)[0].signature.unwrap().timestamp;
        assert_eq!(ts(&f1), 5000);
        assert_eq!(ts(&f2), 5001);
        // A flipped signature byte no longer verifies (the CRC does not cover it).
        let mut bad = f1.clone();
        *bad.last_mut().unwrap() ^= 1;
        let got = parse_datagram_keyed(&bad, Key::new(key).as_ref());
        assert!(!got[0].signature.unwrap().matches);
        // Unsigned frames carry no signature.
        let mut plain = Encoder::new(Identity {
            sysid: 1,
            compid: 1,
        });
        assert!(parse_datagram(&plain.encode(&hb))[0].signature.is_none());
    }

    /// PARAM_SET with param_type 0 / 255, items with frame 200 or command 0 and mission type 3
    /// fail the typed parse; what the reply needs is read from the raw payload.
    #[test]
    fn unknown_enum_values_are_read_from_the_raw_payload() {
        let mut e = Encoder::new(Identity {
            sysid: 245,
            compid: 190,
        });
        let set = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: 3.0,
            target_system: 1,
            target_component: 1,
            param_id: char_array("MPC_N"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        for ty in [0u8, 255] {
            let f = e.encode_patched(&set, &[(22, ty)]);
            match parse_datagram(&f)[0].msg {
                Err(Unparsed::ParamSet {
                    param_id,
                    param_type,
                    target_system: 1,
                    target_component: 1,
                }) => {
                    assert_eq!(&param_id[..6], b"MPC_N\0");
                    assert_eq!(param_type, ty);
                }
                ref other => panic!("{other:?}"),
            }
        }
        let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq: 4,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            ..Default::default()
        });
        let f = e.encode_patched(&item, &[(34, 200)]);
        assert!(matches!(
            parse_datagram(&f)[0].msg,
            Err(Unparsed::MissionItem {
                seq: 4,
                frame: 200,
                command: 16,
                mission_type: 0,
                ..
            })
        ));
        let f = e.encode_patched(&item, &[(30, 0), (31, 0)]);
        assert!(matches!(
            parse_datagram(&f)[0].msg,
            Err(Unparsed::MissionItem {
                command: 0,
                frame: 3,
                ..
            })
        ));
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 2,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        let f = e.encode_patched(&count, &[(4, 3)]);
        assert_eq!(
            parse_datagram(&f)[0].msg,
            Err(Unparsed::Mission {
                msg_id: 44,
                mission_type: 3,
                target_system: 1,
                target_component: 1
            })
        );
        // The raw MISSION_ACK carries the unknown type back (and passes the CRC).
        let f = e.encode_raw_mission_ack(MavMissionResult::MAV_MISSION_UNSUPPORTED, 3, (245, 190));
        let mut r = MavlinkReader::new(&f[..]);
        let raw = r.read_any_raw_message::<MavMessage>().unwrap();
        assert_eq!(raw.message_id(), 47);
        assert_eq!(&raw.payload()[..4], &[245, 190, 3, 3]);
    }
}
