//! MAVLink 2 message signing on the ground-station links (mavlink.io "Message Signing"; what PX4
//! does, `mavlink_sign_control.cpp`): the secret key, the local timestamp, replay protection per
//! (link id, system, component) stream, the unsigned messages still accepted, SETUP_SIGNING, and
//! the counts and rate-limited reports of what was refused.
//!
//! Pure: the shell passes the clock in, as signing ticks (10 µs since 2015-01-01, see
//! [`ticks_from_unix_us`]) and wall seconds for the report rate; the SHA-256 check of a frame is
//! done at the wire ([`super::wire::parse_datagram_keyed`] fills [`FrameSignature`]). The key file is [`super::signing_key_file`].
//!
//! Policy (PX4 v1.18 and the spec):
//! - No key: everything is accepted, signed or not (a signature is not checked).
//! - Key set: unsigned frames are refused except HEARTBEAT and RADIO_STATUS (PX4's allow-list);
//!   an unsigned HEARTBEAT neither moves a link nor counts as the ground station being alive
//!   (that is the shell's business: it reads `signed` in [`Verdict::Accept`]). Badly signed frames,
//!   a timestamp not newer than its stream's last, and a new stream more than a minute older than
//!   the local timestamp are refused. Every refusal is counted.
//! - SETUP_SIGNING: accepted on any link while no key is set (trust on first use, as PX4); once a
//!   key is set only a frame signed with it gets here, so only a key holder can change or clear
//!   it. An all-zero key disables signing. Refused while armed (a key change in flight could lock
//!   the ground station out).

use crate::core::time::WallTime;
use mavlink::dialects::common::{HEARTBEAT_DATA, RADIO_STATUS_DATA};
use mavlink::MessageData;
use std::collections::HashMap;

/// Key length, bytes.
pub const KEY_LEN: usize = 32;
/// 2015-01-01T00:00:00Z, Unix seconds: the signing epoch.
pub const SIGNING_EPOCH_UNIX_S: u64 = 1_420_070_400;
/// Ticks (10 µs) in one minute: a new stream may be at most this much older than our clock.
pub const NEW_STREAM_WINDOW_TICKS: u64 = 60 * 100_000;
/// Messages accepted unsigned while signing is on (PX4: HEARTBEAT, RADIO_STATUS).
pub const UNSIGNED_ALLOWED: [u32; 2] = [
    <HEARTBEAT_DATA as MessageData>::ID,
    <RADIO_STATUS_DATA as MessageData>::ID,
];
/// At most one report per refusal kind in this many wall seconds.
pub const REPORT_EVERY_S: f64 = 5.0;
/// Streams remembered; beyond this the one with the oldest timestamp is forgotten.
pub const MAX_STREAMS: usize = 256;

/// Signing ticks (10 µs since 2015-01-01) for a Unix time in µs (0 before 2015).
pub fn ticks_from_unix_us(unix_us: u64) -> u64 {
    unix_us.saturating_sub(SIGNING_EPOCH_UNIX_S * 1_000_000) / 10
}

/// A secret key that is not all zero. Never printed.
#[derive(Clone, PartialEq, Eq)]
pub struct Key([u8; KEY_LEN]);

impl Key {
    /// `None` for the all-zero key (which means "signing off").
    pub fn new(bytes: [u8; KEY_LEN]) -> Option<Self> {
        (bytes != [0; KEY_LEN]).then_some(Self(bytes))
    }

    /// The key bytes (for the SHA-256 at the wire and the key file only).
    pub fn bytes(&self) -> &[u8; KEY_LEN] {
        &self.0
    }
}

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Key(<secret>)")
    }
}

/// What a signed frame carried, checked against our key at the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameSignature {
    /// The sender's link id.
    pub link_id: u8,
    /// The sender's timestamp, ticks.
    pub timestamp: u64,
    /// Whether the 48-bit signature matches our key (false when we have none).
    pub matches: bool,
}

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// No signature (or MAVLink 1) and not on the allow-list.
    Unsigned,
    /// The signature does not match our key.
    BadSignature,
    /// Timestamp not newer than the last one of its stream (a replay).
    Replayed,
    /// A new stream whose timestamp is more than a minute older than ours.
    StaleStream,
}

impl Refusal {
    const ALL: [Refusal; 4] = [
        Refusal::Unsigned,
        Refusal::BadSignature,
        Refusal::Replayed,
        Refusal::StaleStream,
    ];

    fn index(self) -> usize {
        self as usize
    }

    /// Words for the report.
    pub fn what(self) -> &'static str {
        match self {
            Refusal::Unsigned => "unsigned",
            Refusal::BadSignature => "bad signature",
            Refusal::Replayed => "replayed",
            Refusal::StaleStream => "stale stream",
        }
    }
}

/// The decision on one inbound frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Handle it. `signed`: it carried a valid signature from a key holder.
    Accept {
        /// Valid signature (false with signing off, or an allow-listed unsigned message).
        signed: bool,
    },
    /// Drop it (counted).
    Refuse(Refusal),
}

/// Why a SETUP_SIGNING was not applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SetupRefusal {
    /// The vehicle is armed.
    #[error("SETUP_SIGNING refused: disarm first")]
    Armed,
    /// Signing is on and the frame was not signed with the current key.
    #[error("SETUP_SIGNING refused: must be signed with the current key")]
    NotSigned,
}

/// What a SETUP_SIGNING asks for, once allowed; apply it with [`Signing::apply`] after storing it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Setup {
    /// The new key, `None` = signing off.
    pub key: Option<Key>,
    /// The initial timestamp, ticks.
    pub initial_timestamp: u64,
}

/// Signing state shared by the ground-station links.
#[derive(Debug, Default)]
pub struct Signing {
    key: Option<Key>,
    now_ticks: u64,
    streams: HashMap<(u8, u8, u8), u64>,
    refused: [u64; 4],
    reported: [u64; 4],
    next_report: [WallTime; 4],
}

impl Signing {
    /// With a key (from the key file) or without, and the stored timestamp.
    pub fn new(key: Option<Key>, timestamp: u64) -> Self {
        Self {
            key,
            now_ticks: timestamp,
            ..Self::default()
        }
    }

    /// The key, when signing is on.
    pub fn key(&self) -> Option<&Key> {
        self.key.as_ref()
    }

    /// Whether signing is on.
    pub fn on(&self) -> bool {
        self.key.is_some()
    }

    /// The local timestamp, ticks: the newest of our clock and every accepted signed frame.
    pub fn now_ticks(&self) -> u64 {
        self.now_ticks
    }

    /// Advance the local timestamp to the clock (it never goes back).
    pub fn set_clock(&mut self, ticks: u64) {
        self.now_ticks = self.now_ticks.max(ticks);
    }

    /// Frames refused so far, by kind.
    pub fn refused(&self, why: Refusal) -> u64 {
        self.refused[why.index()]
    }

    /// Decide on a frame from `sysid`/`compid` with message id `msg_id`.
    pub fn check(
        &mut self,
        sysid: u8,
        compid: u8,
        msg_id: u32,
        sig: Option<FrameSignature>,
    ) -> Verdict {
        if self.key.is_none() {
            return Verdict::Accept { signed: false };
        }
        let v = match sig {
            None if UNSIGNED_ALLOWED.contains(&msg_id) => Verdict::Accept { signed: false },
            None => Verdict::Refuse(Refusal::Unsigned),
            Some(s) if !s.matches => Verdict::Refuse(Refusal::BadSignature),
            Some(s) => self.check_stream((s.link_id, sysid, compid), s.timestamp),
        };
        if let Verdict::Refuse(r) = v {
            self.refused[r.index()] += 1;
        }
        v
    }

    fn check_stream(&mut self, stream: (u8, u8, u8), ts: u64) -> Verdict {
        match self.streams.get(&stream) {
            Some(&last) if ts <= last => return Verdict::Refuse(Refusal::Replayed),
            None if ts.saturating_add(NEW_STREAM_WINDOW_TICKS) < self.now_ticks => {
                return Verdict::Refuse(Refusal::StaleStream)
            }
            _ => {}
        }
        if !self.streams.contains_key(&stream) && self.streams.len() >= MAX_STREAMS {
            if let Some(oldest) = self.streams.iter().min_by_key(|(_, &t)| t).map(|(&k, _)| k) {
                self.streams.remove(&oldest);
            }
        }
        self.streams.insert(stream, ts);
        self.now_ticks = self.now_ticks.max(ts);
        Verdict::Accept { signed: true }
    }

    /// Whether a SETUP_SIGNING (`key`, `initial_timestamp`) may be applied: `signed` says whether
    /// its frame carried a valid signature, `armed` the vehicle's state.
    pub fn plan_setup(
        &self,
        key: [u8; KEY_LEN],
        initial_timestamp: u64,
        signed: bool,
        armed: bool,
    ) -> Result<Setup, SetupRefusal> {
        if self.key.is_some() && !signed {
            return Err(SetupRefusal::NotSigned);
        }
        if armed {
            return Err(SetupRefusal::Armed);
        }
        Ok(Setup {
            key: Key::new(key),
            initial_timestamp,
        })
    }

    /// Apply a setup (after it was stored): new key, streams forgotten, clock at least the
    /// initial timestamp.
    pub fn apply(&mut self, s: Setup) {
        self.key = s.key;
        self.streams.clear();
        self.set_clock(s.initial_timestamp);
    }

    /// Reports due at wall time `now`: per refusal kind, at most one per [`REPORT_EVERY_S`],
    /// the first at once.
    pub fn reports(&mut self, now: WallTime) -> Vec<String> {
        let mut out = vec![];
        for r in Refusal::ALL {
            let i = r.index();
            let new = self.refused[i] - self.reported[i];
            if new == 0 || now < self.next_report[i] {
                continue;
            }
            self.reported[i] = self.refused[i];
            self.next_report[i] = now.plus_s(REPORT_EVERY_S);
            // One STATUSTEXT (50 bytes) up to 10^5 refusals of a kind.
            out.push(format!(
                "signing refused {new} {} ({} total)",
                r.what(),
                self.refused[i]
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: [u8; KEY_LEN] = [7; KEY_LEN];
    const T0: u64 = 300_000_000_000; // ~2024 in ticks

    fn on() -> Signing {
        Signing::new(Key::new(K), T0)
    }

    fn sig(link_id: u8, timestamp: u64, matches: bool) -> Option<FrameSignature> {
        Some(FrameSignature {
            link_id,
            timestamp,
            matches,
        })
    }

    const ACCEPT_SIGNED: Verdict = Verdict::Accept { signed: true };
    const ACCEPT_UNSIGNED: Verdict = Verdict::Accept { signed: false };

    #[test]
    fn without_a_key_everything_is_accepted() {
        let mut s = Signing::new(None, 0);
        assert!(!s.on());
        assert_eq!(s.check(255, 190, 76, None), ACCEPT_UNSIGNED);
        assert_eq!(s.check(255, 190, 76, sig(0, 1, false)), ACCEPT_UNSIGNED);
        assert!(s.reports(WallTime::from_s(0.0)).is_empty());
    }

    #[test]
    fn the_all_zero_key_is_no_key_and_keys_are_never_printed() {
        assert!(Key::new([0; KEY_LEN]).is_none());
        let k = Key::new(K).unwrap();
        assert_eq!(format!("{k:?}"), "Key(<secret>)");
        assert!(!format!("{:?}", on()).contains("7, 7"));
    }

    #[test]
    fn unsigned_is_refused_except_heartbeat_and_radio_status() {
        let mut s = on();
        assert_eq!(
            s.check(255, 190, 76, None),
            Verdict::Refuse(Refusal::Unsigned)
        );
        assert_eq!(
            s.check(255, 190, 23, None),
            Verdict::Refuse(Refusal::Unsigned)
        );
        assert_eq!(s.check(255, 190, 0, None), ACCEPT_UNSIGNED);
        assert_eq!(s.check(255, 190, 109, None), ACCEPT_UNSIGNED);
        assert_eq!(s.refused(Refusal::Unsigned), 2);
    }

    #[test]
    fn bad_signatures_are_refused_and_do_not_poison_the_stream() {
        let mut s = on();
        // A junk frame with a far-future timestamp must not block the real sender afterwards.
        assert_eq!(
            s.check(255, 190, 76, sig(0, u64::MAX >> 16, false)),
            Verdict::Refuse(Refusal::BadSignature)
        );
        assert_eq!(s.check(255, 190, 76, sig(0, T0 + 1, true)), ACCEPT_SIGNED);
        assert_eq!(s.refused(Refusal::BadSignature), 1);
    }

    #[test]
    fn replays_are_refused_per_stream() {
        let mut s = on();
        assert_eq!(s.check(255, 190, 76, sig(1, T0 + 10, true)), ACCEPT_SIGNED);
        // The same frame again, and an older one.
        assert_eq!(
            s.check(255, 190, 76, sig(1, T0 + 10, true)),
            Verdict::Refuse(Refusal::Replayed)
        );
        assert_eq!(
            s.check(255, 190, 76, sig(1, T0 + 9, true)),
            Verdict::Refuse(Refusal::Replayed)
        );
        // Other streams (link id, system, component) have their own timestamps.
        assert_eq!(s.check(255, 190, 76, sig(2, T0 + 5, true)), ACCEPT_SIGNED);
        assert_eq!(s.check(254, 190, 76, sig(1, T0 + 5, true)), ACCEPT_SIGNED);
        assert_eq!(s.check(255, 191, 76, sig(1, T0 + 5, true)), ACCEPT_SIGNED);
        assert_eq!(s.check(255, 190, 76, sig(1, T0 + 11, true)), ACCEPT_SIGNED);
        assert_eq!(s.refused(Refusal::Replayed), 2);
    }

    #[test]
    fn a_new_stream_more_than_a_minute_old_is_refused() {
        let mut s = on();
        s.set_clock(T0 + 10 * NEW_STREAM_WINDOW_TICKS);
        let now = s.now_ticks();
        assert_eq!(
            s.check(1, 1, 76, sig(0, now - NEW_STREAM_WINDOW_TICKS - 1, true)),
            Verdict::Refuse(Refusal::StaleStream)
        );
        assert_eq!(
            s.check(1, 1, 76, sig(0, now - NEW_STREAM_WINDOW_TICKS, true)),
            ACCEPT_SIGNED
        );
    }

    #[test]
    fn the_clock_never_goes_back_and_follows_accepted_frames() {
        let mut s = on();
        s.set_clock(T0 - 100);
        assert_eq!(s.now_ticks(), T0);
        s.check(1, 1, 0, sig(0, T0 + 500, true));
        assert_eq!(s.now_ticks(), T0 + 500);
        s.check(1, 1, 0, sig(0, T0 + 900, false));
        assert_eq!(
            s.now_ticks(),
            T0 + 500,
            "a bad frame does not move the clock"
        );
    }

    #[test]
    fn streams_are_bounded() {
        let mut s = on();
        for i in 0..(2 * MAX_STREAMS) {
            let (sys, comp) = ((i % 256) as u8, (i / 256) as u8);
            assert_eq!(
                s.check(sys, comp, 0, sig(0, T0 + i as u64, true)),
                ACCEPT_SIGNED
            );
        }
        assert_eq!(s.streams.len(), MAX_STREAMS);
    }

    #[test]
    fn setup_is_trust_on_first_use_then_needs_the_key() {
        let mut s = Signing::new(None, 0);
        let new = s.plan_setup(K, T0, false, false).unwrap();
        assert!(new.key.is_some());
        s.apply(new);
        assert!(s.on());
        assert_eq!(s.now_ticks(), T0);
        // Now an unsigned SETUP_SIGNING cannot change or clear the key.
        assert_eq!(
            s.plan_setup([9; KEY_LEN], 0, false, false),
            Err(SetupRefusal::NotSigned)
        );
        assert_eq!(
            s.plan_setup([0; KEY_LEN], 0, false, false),
            Err(SetupRefusal::NotSigned)
        );
        // A signed all-zero key turns it off; armed, nothing changes.
        assert_eq!(
            s.plan_setup([0; KEY_LEN], 0, true, true),
            Err(SetupRefusal::Armed)
        );
        let off = s.plan_setup([0; KEY_LEN], 0, true, false).unwrap();
        assert_eq!(off.key, None);
        s.apply(off);
        assert!(!s.on());
        assert_eq!(s.now_ticks(), T0, "the clock keeps its value");
    }

    #[test]
    fn a_new_key_forgets_the_streams() {
        let mut s = on();
        s.check(1, 1, 76, sig(0, T0 + 10, true));
        let re = s.plan_setup([9; KEY_LEN], 0, true, false).unwrap();
        s.apply(re);
        assert_eq!(s.check(1, 1, 76, sig(0, T0 + 10, true)), ACCEPT_SIGNED);
    }

    #[test]
    fn reports_are_rate_limited_per_kind_and_count_everything() {
        let mut s = on();
        s.check(1, 1, 76, None);
        let r = s.reports(WallTime::from_s(100.0));
        assert_eq!(r, vec!["signing refused 1 unsigned (1 total)"]);
        s.check(1, 1, 76, None);
        s.check(1, 1, 76, None);
        // Another kind is reported at once; the first waits.
        s.check(1, 1, 76, sig(0, T0, false));
        assert_eq!(
            s.reports(WallTime::from_s(101.0)),
            vec!["signing refused 1 bad signature (1 total)"]
        );
        assert!(s.reports(WallTime::from_s(104.9)).is_empty());
        assert_eq!(
            s.reports(WallTime::from_s(105.0)),
            vec!["signing refused 2 unsigned (3 total)"]
        );
        assert!(s.reports(WallTime::from_s(200.0)).is_empty());
    }

    #[test]
    fn a_report_fits_one_statustext() {
        let mut s = on();
        for _ in 0..99_999 {
            s.check(1, 1, 76, sig(0, T0, false));
        }
        let r = s.reports(WallTime::from_s(0.0));
        assert!(r[0].len() <= 50, "{:?}", r[0]);
    }

    #[test]
    fn ticks_count_from_2015() {
        assert_eq!(ticks_from_unix_us(SIGNING_EPOCH_UNIX_S * 1_000_000), 0);
        assert_eq!(ticks_from_unix_us(0), 0);
        assert_eq!(
            ticks_from_unix_us((SIGNING_EPOCH_UNIX_S + 1) * 1_000_000 + 25),
            100_002
        );
    }
}
