// MISSION_SET_CURRENT and MISSION_ITEM are deprecated in the XML but are what older clients send.
#![allow(deprecated)]

//! One seeded generator of hostile datagrams for every attack test (unit, property and process
//! tests alike): random bytes, truncated and bit-flipped frames, CRC-valid MAVLink 2 frames with
//! random or extreme payloads for every message id of the common dialect, and typed messages
//! whose fields are hostile for the handlers that read them.
//!
//! Typed hostile messages never carry a value a handler would accept as a real change: parameter
//! values are NaN, infinite or far out of every range, and no command arms. So after a storm the
//! parameters are as before and the vehicle is where it was; a test can check exactly that.

use crate::client::name16;
use mavlink::dialects::common::*;
use mavlink::{MavHeader, Message};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

/// The kinds of datagram, in the order [`Garbage::next`] cycles through them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// 0..300 random bytes (every third one sprinkled with 0xFD / 0xFE frame starts).
    Random,
    /// A valid frame cut short.
    Truncated,
    /// A valid frame with one bit flipped (the CRC catches it, or a field changes).
    BitFlip,
    /// A CRC-valid MAVLink 2 frame for a message id of the dialect with a random payload
    /// (random length; all random bytes, or zeros with a few random bytes so enums stay valid).
    RandomPayload,
    /// A CRC-valid frame for a message id with an extreme payload: all 0xFF (max unsigned, -1,
    /// NaN), all zeros at full length, repeated NaN / ±inf / ±f32::MAX / i32::MIN patterns.
    ExtremePayload,
    /// A typed message the vehicle handles (commands, missions, parameters, setpoints,
    /// actuator controls) with NaN, infinite, huge or out-of-range fields.
    Hostile,
}

/// Every kind, in cycle order.
pub const KINDS: [Kind; 6] = [
    Kind::Random,
    Kind::Truncated,
    Kind::BitFlip,
    Kind::RandomPayload,
    Kind::ExtremePayload,
    Kind::Hostile,
];

/// Every message id of the common dialect (with its minimal and standard includes).
pub fn message_ids() -> &'static [u32] {
    static IDS: OnceLock<Vec<u32>> = OnceLock::new();
    IDS.get_or_init(|| {
        (0..=u16::MAX as u32)
            .filter(|&id| MavMessage::default_message_from_id(id).is_some())
            .collect()
    })
}

/// A MAVLink 2 frame of `msg`.
pub fn frame(sysid: u8, compid: u8, seq: u8, msg: &MavMessage) -> Vec<u8> {
    let mut b = vec![];
    let _ = mavlink::write_v2_msg(
        &mut b,
        MavHeader {
            system_id: sysid as u32,
            component_id: compid,
            sequence: seq,
        },
        msg,
    );
    b
}

/// A MAVLink 2 frame with message id `id` and this raw payload (at most 255 bytes), with the
/// CRC computed with the dialect's crc_extra for `id`: it passes every CRC check.
pub fn raw_frame(sysid: u8, compid: u8, seq: u8, id: u32, payload: &[u8]) -> Vec<u8> {
    let payload = &payload[..payload.len().min(255)];
    let mut f = vec![
        0xFD,
        payload.len() as u8,
        0,
        0,
        seq,
        sysid,
        compid,
        (id & 0xff) as u8,
        ((id >> 8) & 0xff) as u8,
        ((id >> 16) & 0xff) as u8,
    ];
    f.extend_from_slice(payload);
    let crc = mavlink::calculate_crc(&f[1..], MavMessage::extra_crc(id));
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// A float that no handler should take at face value, most of the time; sometimes ordinary.
pub fn wild_f32(r: &mut ChaCha8Rng) -> f32 {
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

/// A parameter value outside every parameter's range, read as a real or as a bytewise integer
/// (NaN, ±inf, ±f32::MAX, ±1e30, a huge whole number, a NaN with a payload).
pub fn invalid_param_value(r: &mut ChaCha8Rng) -> f32 {
    match r.gen_range(0..8) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => f32::NEG_INFINITY,
        3 => f32::MAX,
        4 => -f32::MAX,
        5 => 1e30,
        6 => -4e9,
        // A NaN with a payload: as a bytewise integer it is above 2^31 - 2^23, out of range too.
        // (Not a subnormal: that is a bytewise integer but also a valid tiny real.)
        _ => f32::from_bits(0x7f80_0001 + r.gen_range(0..0x003f_ffff)),
    }
}

/// Parameter names hostile PARAM_SETs aim at: real ones of both processes and junk.
const PARAM_NAMES: [&str; 10] = [
    "MPC_N",
    "MPC_TS",
    "MIS_TAKEOFF_ALT",
    "NAV_DLL_ACT",
    "MPC_ACC_HOR",
    "COM_DL_LOSS_T",
    "SIM_PAYLOAD_KG",
    "SIM_WIND_U_N",
    "\u{ff}\u{fe}garbage",
    "",
];

/// A typed message with hostile fields (never an ARM, never a valid parameter value).
pub fn hostile(r: &mut ChaCha8Rng) -> MavMessage {
    hostile_with(r, false)
}

/// [`hostile`]; `inert`: no command or SET_MODE that a vehicle may carry out (LAND, RTL, a mode
/// change...), so that a flying vehicle keeps doing what it does (for measurements under a storm).
pub fn hostile_with(r: &mut ChaCha8Rng, inert: bool) -> MavMessage {
    let inert_cmds = [
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL,
        MavCmd::MAV_CMD_DO_SET_SERVO,
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
    ];
    let cmds = [
        MavCmd::MAV_CMD_NAV_TAKEOFF,
        MavCmd::MAV_CMD_NAV_LAND,
        MavCmd::MAV_CMD_DO_SET_MODE,
        MavCmd::MAV_CMD_DO_CHANGE_SPEED,
        MavCmd::MAV_CMD_DO_REPOSITION,
        MavCmd::MAV_CMD_REQUEST_MESSAGE,
        MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        MavCmd::MAV_CMD_GET_MESSAGE_INTERVAL,
        MavCmd::MAV_CMD_MISSION_START,
        MavCmd::MAV_CMD_DO_SET_SERVO,
        MavCmd::MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
    ];
    let cmd = if inert {
        inert_cmds[r.gen_range(0..inert_cmds.len())]
    } else {
        cmds[r.gen_range(0..cmds.len())]
    };
    let mission_type = [
        MavMissionType::MAV_MISSION_TYPE_MISSION,
        MavMissionType::MAV_MISSION_TYPE_FENCE,
        MavMissionType::MAV_MISSION_TYPE_RALLY,
        MavMissionType::MAV_MISSION_TYPE_ALL,
    ][r.gen_range(0..4)];
    match r.gen_range(0..14) {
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
            mission_type,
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
            mission_type,
        }),
        4 => MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: invalid_param_value(r),
            target_system: 1,
            target_component: 1,
            param_id: name16(PARAM_NAMES[r.gen_range(0..PARAM_NAMES.len())]),
            param_type: [
                MavParamType::MAV_PARAM_TYPE_REAL32,
                MavParamType::MAV_PARAM_TYPE_INT32,
                MavParamType::MAV_PARAM_TYPE_UINT8,
            ][r.gen_range(0..3)],
        }),
        5 => MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: r.gen(),
            target_system: 1,
            target_component: 1,
            param_id: name16(PARAM_NAMES[r.gen_range(0..PARAM_NAMES.len())]),
        }),
        6 => MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: r.gen(),
            target_system: 1,
            target_component: 1,
            mission_type,
        }),
        7 => MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
            seq: r.gen(),
            target_system: 1,
            target_component: 1,
        }),
        8 => MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms: r.gen(),
            x: wild_f32(r),
            y: wild_f32(r),
            z: wild_f32(r),
            vx: wild_f32(r),
            vy: wild_f32(r),
            vz: wild_f32(r),
            afx: wild_f32(r),
            afy: wild_f32(r),
            afz: wild_f32(r),
            yaw: wild_f32(r),
            yaw_rate: wild_f32(r),
            type_mask: PositionTargetTypemask::from_bits_truncate(r.gen()),
            target_system: 1,
            target_component: 1,
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        }),
        9 => MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
            time_boot_ms: r.gen(),
            lat_int: r.gen(),
            lon_int: r.gen(),
            alt: wild_f32(r),
            vx: wild_f32(r),
            vy: wild_f32(r),
            vz: wild_f32(r),
            afx: wild_f32(r),
            afy: wild_f32(r),
            afz: wild_f32(r),
            yaw: wild_f32(r),
            yaw_rate: wild_f32(r),
            type_mask: PositionTargetTypemask::from_bits_truncate(r.gen()),
            target_system: 1,
            target_component: 1,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        }),
        10 => {
            let mut controls = [0.0f32; 16];
            controls.iter_mut().for_each(|c| *c = wild_f32(r));
            MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
                time_usec: r.gen(),
                flags: HilActuatorControlsFlags::from_bits_truncate(r.gen()),
                controls,
                mode: MavModeFlag::from_bits_truncate(r.gen()),
            })
        }
        11 if !inert => MavMessage::SET_MODE(SET_MODE_DATA {
            custom_mode: r.gen(),
            target_system: 1,
            base_mode: MavModeFlag::from_bits_truncate(r.gen()),
        }),
        12 => MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
            req_message_rate: r.gen(),
            target_system: 1,
            target_component: 1,
            req_stream_id: num_traits::FromPrimitive::from_u8(r.gen_range(0..13))
                .unwrap_or(MavDataStream::MAV_DATA_STREAM_ALL),
            start_stop: r.gen(),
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

/// A seeded stream of hostile datagrams from one system id.
pub struct Garbage {
    rng: ChaCha8Rng,
    sysid: u8,
    seq: u8,
    n: u64,
    counts: [u64; KINDS.len()],
    inert: bool,
}

impl Garbage {
    /// A generator with this seed, sending as `sysid` (component 190).
    pub fn new(seed: u64, sysid: u8) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            sysid,
            seq: 0,
            n: 0,
            counts: [0; KINDS.len()],
            inert: false,
        }
    }

    /// Typed hostile frames from now on carry no command a vehicle may carry out
    /// ([`hostile_with`]): for measuring a flying vehicle under a storm.
    pub fn inert(mut self) -> Self {
        self.inert = true;
        self
    }

    /// The random source (for tests that build their own messages from the same seed).
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// How many datagrams of each kind were made so far, in [`KINDS`] order.
    pub fn counts(&self) -> [u64; KINDS.len()] {
        self.counts
    }

    /// Datagrams made so far.
    pub fn total(&self) -> u64 {
        self.n
    }

    /// The next datagram; the kinds take turns.
    pub fn next_datagram(&mut self) -> Vec<u8> {
        let kind = KINDS[(self.n % KINDS.len() as u64) as usize];
        self.of_kind(kind)
    }

    fn next_seq(&mut self) -> u8 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    /// Random bytes without a frame start (no 0xFD / 0xFE): junk that cannot hide a frame, to
    /// put between valid ones.
    pub fn junk(&mut self) -> Vec<u8> {
        let len = self.rng.gen_range(0..100);
        (0..len)
            .map(|_| self.rng.gen::<u8>())
            .filter(|&b| b != 0xFD && b != 0xFE)
            .collect()
    }

    /// A typed hostile message as a frame.
    pub fn hostile_frame(&mut self) -> Vec<u8> {
        let m = hostile_with(&mut self.rng, self.inert);
        let seq = self.next_seq();
        frame(self.sysid, 190, seq, &m)
    }

    /// A datagram of this kind.
    pub fn of_kind(&mut self, kind: Kind) -> Vec<u8> {
        self.n += 1;
        if let Some(i) = KINDS.iter().position(|&k| k == kind) {
            self.counts[i] += 1;
        }
        match kind {
            Kind::Random => {
                let len = self.rng.gen_range(0..300);
                let mut b: Vec<u8> = (0..len).map(|_| self.rng.gen()).collect();
                if self.n.is_multiple_of(3) {
                    for i in (0..b.len()).step_by(37) {
                        b[i] = if i % 2 == 0 { 0xFD } else { 0xFE };
                    }
                }
                b
            }
            Kind::Truncated => {
                let f = self.any_valid_frame();
                let cut = self.rng.gen_range(0..f.len());
                f[..cut].to_vec()
            }
            Kind::BitFlip => {
                let mut f = self.any_valid_frame();
                let k = self.rng.gen_range(0..f.len());
                f[k] ^= 1 << self.rng.gen_range(0..8);
                f
            }
            Kind::RandomPayload => {
                let ids = message_ids();
                let id = ids[self.rng.gen_range(0..ids.len())];
                let payload = self.random_payload();
                let seq = self.next_seq();
                raw_frame(self.sysid, 190, seq, id, &payload)
            }
            Kind::ExtremePayload => {
                let ids = message_ids();
                let id = ids[self.rng.gen_range(0..ids.len())];
                let payload = self.extreme_payload();
                let seq = self.next_seq();
                raw_frame(self.sysid, 190, seq, id, &payload)
            }
            Kind::Hostile => self.hostile_frame(),
        }
    }

    /// A CRC-valid frame: typed hostile or random payload, for truncation and bit flips.
    fn any_valid_frame(&mut self) -> Vec<u8> {
        if self.rng.gen() {
            self.hostile_frame()
        } else {
            let ids = message_ids();
            let id = ids[self.rng.gen_range(0..ids.len())];
            let payload = self.random_payload();
            let seq = self.next_seq();
            raw_frame(self.sysid, 190, seq, id, &payload)
        }
    }

    fn random_payload(&mut self) -> Vec<u8> {
        let len = if self.rng.gen() {
            self.rng.gen_range(0..=255)
        } else {
            self.rng.gen_range(0..=64)
        };
        if self.rng.gen() {
            (0..len).map(|_| self.rng.gen()).collect()
        } else {
            let mut p = vec![0u8; len];
            for _ in 0..self.rng.gen_range(0..4) {
                if len > 0 {
                    let i = self.rng.gen_range(0..len);
                    p[i] = self.rng.gen();
                }
            }
            p
        }
    }

    fn extreme_payload(&mut self) -> Vec<u8> {
        let len = self.rng.gen_range(1..=255);
        let word: u32 = match self.rng.gen_range(0..9) {
            0 => 0xFFFF_FFFF, // u*::MAX, -1, NaN
            1 => 0,           // zero at full length
            2 => f32::NAN.to_bits(),
            3 => f32::INFINITY.to_bits(),
            4 => f32::NEG_INFINITY.to_bits(),
            5 => f32::MAX.to_bits(),
            6 => (-f32::MAX).to_bits(),
            7 => 0x8000_0000, // i32::MIN, -0.0
            _ => 0x7FFF_FFFF, // i32::MAX, NaN
        };
        word.to_le_bytes()
            .iter()
            .copied()
            .cycle()
            .take(len)
            .collect()
    }
}

/// Property-test cases: `PROP_CASES` (default `default`) seeded cases from `PROP_SEED` (default
/// 0) on, each with its own generator; a failing case names the seed that reproduces it alone
/// (`PROP_SEED=<seed> PROP_CASES=1`). Long runs print progress every tenth.
pub fn for_cases(name: &str, default: u64, mut case: impl FnMut(&mut ChaCha8Rng, u64)) {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    let n = env("PROP_CASES").unwrap_or(default);
    let base = env("PROP_SEED").unwrap_or(0);
    for i in 0..n {
        let seed = base.wrapping_add(i);
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| case(&mut r, seed)));
        if let Err(e) = run {
            let why = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            panic!("{name}: case with seed {seed} failed: {why} (PROP_SEED={seed} PROP_CASES=1 reruns it)");
        }
        if n >= 1000 && (i + 1) % (n / 10) == 0 {
            println!("{name}: {} / {n} cases", i + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_id_of_the_dialect_and_valid_crcs() {
        let ids = message_ids();
        assert!(ids.len() > 200, "{} ids", ids.len());
        assert!(ids.contains(&0) && ids.contains(&76) && ids.contains(&12920));
        // A random-payload frame for each id passes the CRC check with that id's crc_extra.
        let mut g = Garbage::new(1, 245);
        for &id in ids {
            let p = g.random_payload();
            let f = raw_frame(245, 190, 0, id, &p);
            let mut r = mavlink::MavlinkReader::new(&f[..]);
            let raw = r
                .read_any_raw_message::<MavMessage>()
                .unwrap_or_else(|e| panic!("id {id}: {e:?}"));
            assert_eq!(raw.message_id(), id);
        }
    }

    #[test]
    fn seeded_and_every_kind_made() {
        let a: Vec<Vec<u8>> = {
            let mut g = Garbage::new(9, 1);
            (0..600).map(|_| g.next_datagram()).collect()
        };
        let mut g = Garbage::new(9, 1);
        let b: Vec<Vec<u8>> = (0..600).map(|_| g.next_datagram()).collect();
        assert_eq!(a, b, "same seed, same datagrams");
        assert_eq!(g.counts(), [100; 6]);
    }
}
