//! The mission microservice (MISSION_INT variants) as a pure state machine: `(now, peer,
//! message) -> replies`, plus `on_tick(now)` for the 0.5 s re-requests. Time is the shell's wall
//! clock ([`WallTime`]) passed in (MAVSDK's timeouts are wall clock).
//!
//! Uploads are validated item by item as they arrive and again as a whole before anything is
//! stored; a refusal leaves the stored mission unchanged and says why (MISSION_ACK + STATUSTEXT).
//!
//! One state machine serves the three item lists PX4 keeps apart: MISSION, FENCE and RALLY. The
//! transfer carries its `mission_type`; [`Kind`] maps a type to the vehicle's validation and
//! store for it, and everything else (re-requests, duplicates, byte-exact download) is shared.

use crate::core::geofence;
use crate::core::mission::item::ItemError;
use crate::core::mission::RawItem;
use crate::core::notice::{Notice, Severity};
use crate::core::time::WallTime;
use crate::core::vehicle::Vehicle;
use crate::io::wire::Unparsed;
use mavlink::dialects::common::*;
use num_traits::FromPrimitive;

/// Re-request interval, s.
pub const RETRY_S: f64 = 0.5;
/// Re-requests before giving up.
pub const MAX_RETRIES: u32 = 5;
/// Most items we accept.
pub const MAX_ITEMS: u16 = 1000;
/// A download with no traffic for this long is forgotten, s.
pub const DOWNLOAD_IDLE_S: f64 = 5.0;

/// The item lists we store, one per MAV_MISSION_TYPE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// MAV_MISSION_TYPE_MISSION.
    Mission,
    /// MAV_MISSION_TYPE_FENCE.
    Fence,
    /// MAV_MISSION_TYPE_RALLY.
    Rally,
}

impl Kind {
    /// The kind of a wire type (None: ALL or unknown).
    pub fn of(t: MavMissionType) -> Option<Self> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(Kind::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(Kind::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(Kind::Rally),
            _ => None,
        }
    }

    /// The wire type.
    pub fn wire(self) -> MavMissionType {
        match self {
            Kind::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            Kind::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            Kind::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }

    /// For STATUSTEXT.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Mission => "mission",
            Kind::Fence => "geofence",
            Kind::Rally => "rally points",
        }
    }

    /// The stored items and their id.
    fn stored(self, v: &Vehicle) -> (&[RawItem], u32) {
        match self {
            Kind::Mission => (v.mission().raw(), v.mission().id()),
            Kind::Fence => (v.fence().raw(), v.fence().id()),
            Kind::Rally => (v.rally().raw(), v.rally().id()),
        }
    }

    /// Check one item as it arrives.
    fn check(self, v: &Vehicle, raw: &RawItem) -> Result<(), ItemError> {
        match self {
            Kind::Mission => v.check_item(raw),
            Kind::Fence => geofence::check_fence_item(raw),
            Kind::Rally => geofence::check_rally_item(raw).map(|_| ()),
        }
    }

    /// Validate the whole list and store it (nothing changes on refusal).
    fn store(self, v: &mut Vehicle, items: Vec<RawItem>) -> Result<(), ItemError> {
        match self {
            Kind::Mission => v.store_mission(items),
            Kind::Fence => v.store_fence(items),
            Kind::Rally => v.store_rally(items),
        }
    }

    /// Clear (in flight too: a vehicle flying the mission holds, as in PX4).
    fn clear(self, v: &mut Vehicle) {
        match self {
            Kind::Mission => v.clear_mission(),
            Kind::Fence => v.clear_fence(),
            Kind::Rally => v.clear_rally(),
        }
    }
}

/// Who we talk to: link index and the sender's ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Peer {
    /// Index of the link the request came on.
    pub link: usize,
    /// Sender system id.
    pub sysid: u8,
    /// Sender component id.
    pub compid: u8,
}

/// What the shell must do. (Messages are large; these are short-lived, so no boxing.)
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Out {
    /// Send to a peer.
    Send(Peer, MavMessage),
    /// MISSION_ACK to a peer echoing a mission type our dialect has no enum for (encoded raw).
    AckRaw {
        /// To.
        peer: Peer,
        /// Result.
        result: MavMissionResult,
        /// The raw MAV_MISSION_TYPE.
        mission_type: u8,
    },
    /// STATUSTEXT to everyone.
    Text(Notice),
}

#[derive(Clone, Debug, PartialEq)]
enum Xfer {
    Idle,
    Upload {
        peer: Peer,
        kind: Kind,
        count: u16,
        items: Vec<RawItem>,
        last_tx: WallTime,
        retries: u32,
    },
    Download {
        peer: Peer,
        last_rx: WallTime,
    },
}

/// The protocol state.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionProtocol {
    xfer: Xfer,
    /// The last finished upload (peer, count, result) to re-ACK a resent last item.
    last_upload: Option<(Peer, Kind, u16, MavMissionResult)>,
}

impl Default for MissionProtocol {
    fn default() -> Self {
        Self {
            xfer: Xfer::Idle,
            last_upload: None,
        }
    }
}

fn result_of(e: &ItemError) -> MavMissionResult {
    use MavMissionResult::*;
    match e {
        ItemError::UnsupportedCommand { .. } => MAV_MISSION_UNSUPPORTED,
        ItemError::UnsupportedFrame { .. } => MAV_MISSION_UNSUPPORTED_FRAME,
        ItemError::InvalidSequence { .. } => MAV_MISSION_INVALID_SEQUENCE,
        ItemError::InvalidParam { index, .. } => {
            MavMissionResult::from_u8(5 + *index).unwrap_or(MAV_MISSION_INVALID)
        }
    }
}

fn ack(peer: Peer, t: MavMissionResult, mission_type: MavMissionType) -> Out {
    Out::Send(
        peer,
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: peer.sysid,
            target_component: peer.compid,
            mavtype: t,
            mission_type,
            opaque_id: 0,
        }),
    )
}

fn request(peer: Peer, seq: u16, kind: Kind) -> Out {
    Out::Send(
        peer,
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: peer.sysid,
            target_component: peer.compid,
            mission_type: kind.wire(),
        }),
    )
}

/// A MISSION_ITEM_INT as stored.
pub fn raw_from_int(m: &MISSION_ITEM_INT_DATA) -> RawItem {
    RawItem {
        seq: m.seq,
        frame: m.frame as u8,
        command: m.command as u16,
        current: m.current,
        autocontinue: m.autocontinue,
        params: [m.param1, m.param2, m.param3, m.param4],
        x: m.x,
        y: m.y,
        z: m.z,
    }
}

/// A legacy float MISSION_ITEM converted (lat/lon deg -> 1e-7 deg for global frames).
pub fn raw_from_float(m: &MISSION_ITEM_DATA) -> RawItem {
    let global = matches!(m.frame as u8, 0 | 3 | 5 | 6 | 10 | 11);
    let conv = |v: f32| {
        if global {
            (v as f64 * 1e7)
                .round()
                .clamp(i32::MIN as f64, i32::MAX as f64) as i32
        } else {
            v as i32
        }
    };
    RawItem {
        seq: m.seq,
        frame: m.frame as u8,
        command: m.command as u16,
        current: m.current,
        autocontinue: m.autocontinue,
        params: [m.param1, m.param2, m.param3, m.param4],
        x: conv(m.x),
        y: conv(m.y),
        z: m.z,
    }
}

/// A stored item as MISSION_ITEM_INT (fields exactly as uploaded).
pub fn item_int(peer: Peer, r: &RawItem, kind: Kind) -> MavMessage {
    MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: r.params[0],
        param2: r.params[1],
        param3: r.params[2],
        param4: r.params[3],
        x: r.x,
        y: r.y,
        z: r.z,
        seq: r.seq,
        command: MavCmd::from_u16(r.command).unwrap_or_default(),
        target_system: peer.sysid,
        target_component: peer.compid,
        frame: MavFrame::from_u8(r.frame).unwrap_or_default(),
        current: r.current,
        autocontinue: r.autocontinue,
        mission_type: kind.wire(),
    })
}

impl MissionProtocol {
    /// True while an upload or download is in progress.
    pub fn busy(&self) -> bool {
        self.xfer != Xfer::Idle
    }

    /// Handle one mission message at wall time `now`. Returns None if it isn't a mission message.
    pub fn on_message(
        &mut self,
        now: WallTime,
        peer: Peer,
        msg: &MavMessage,
        v: &mut Vehicle,
    ) -> Option<Vec<Out>> {
        let mut out = vec![];
        match msg {
            MavMessage::MISSION_COUNT(m) => self.on_count(now, peer, m, v, &mut out),
            MavMessage::MISSION_ITEM_INT(m) => {
                self.on_item(now, peer, raw_from_int(m), m.mission_type, v, &mut out)
            }
            MavMessage::MISSION_ITEM(m) => {
                self.on_item(now, peer, raw_from_float(m), m.mission_type, v, &mut out)
            }
            MavMessage::MISSION_REQUEST_LIST(m) => self.on_request_list(now, peer, m, v, &mut out),
            MavMessage::MISSION_REQUEST_INT(m) => {
                self.on_request(now, peer, m.seq, m.mission_type, false, v, &mut out)
            }
            MavMessage::MISSION_REQUEST(m) => {
                self.on_request(now, peer, m.seq, m.mission_type, true, v, &mut out)
            }
            MavMessage::MISSION_ACK(m) => self.on_ack(peer, m, &mut out),
            MavMessage::MISSION_CLEAR_ALL(m) => on_clear_all(peer, m, v, &mut out),
            MavMessage::MISSION_SET_CURRENT(m) => on_set_current(m, v, &mut out),
            _ => return None,
        }
        Some(out)
    }

    /// MISSION_COUNT: an upload starts (or a resent COUNT is answered again).
    fn on_count(
        &mut self,
        now: WallTime,
        peer: Peer,
        m: &MISSION_COUNT_DATA,
        v: &mut Vehicle,
        out: &mut Vec<Out>,
    ) {
        let Some(kind) = Kind::of(m.mission_type) else {
            out.push(Out::Text(Notice::new(
                Severity::Warning,
                format!("upload of mission type {:?} not supported", m.mission_type),
            )));
            out.push(ack(
                peer,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                m.mission_type,
            ));
            return;
        };
        if let Xfer::Upload {
            peer: p,
            kind: k,
            count,
            items,
            ..
        } = &self.xfer
        {
            if *p == peer && *k == kind && *count == m.count && items.is_empty() {
                // Resent COUNT: our first request was lost.
                out.push(request(peer, 0, kind));
                return;
            }
        }
        if m.count == 0 {
            match kind.store(v, vec![]) {
                Ok(()) => out.push(ack(
                    peer,
                    MavMissionResult::MAV_MISSION_ACCEPTED,
                    m.mission_type,
                )),
                Err(e) => out.push(ack(peer, result_of(&e), m.mission_type)),
            }
            self.xfer = Xfer::Idle;
            return;
        }
        if m.count > MAX_ITEMS {
            out.push(Out::Text(Notice::new(
                Severity::Error,
                format!(
                    "{} refused: {} items, at most {MAX_ITEMS}",
                    kind.name(),
                    m.count
                ),
            )));
            out.push(ack(
                peer,
                MavMissionResult::MAV_MISSION_NO_SPACE,
                m.mission_type,
            ));
            return;
        }
        self.xfer = Xfer::Upload {
            peer,
            kind,
            count: m.count,
            items: Vec::with_capacity(m.count as usize),
            last_tx: now,
            retries: 0,
        };
        self.last_upload = None;
        out.push(request(peer, 0, kind));
    }

    /// MISSION_REQUEST_LIST: the count of a list, and a download starts.
    fn on_request_list(
        &mut self,
        now: WallTime,
        peer: Peer,
        m: &MISSION_REQUEST_LIST_DATA,
        v: &Vehicle,
        out: &mut Vec<Out>,
    ) {
        let (n, id) = match Kind::of(m.mission_type) {
            Some(k) => {
                let (items, id) = k.stored(v);
                (items.len() as u16, id)
            }
            None => (0, 0),
        };
        out.push(Out::Send(
            peer,
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: n,
                target_system: peer.sysid,
                target_component: peer.compid,
                mission_type: m.mission_type,
                opaque_id: id,
            }),
        ));
        if n > 0 && !matches!(self.xfer, Xfer::Upload { .. }) {
            self.xfer = Xfer::Download { peer, last_rx: now };
        }
    }

    /// MISSION_ACK from the ground station: a download is done, or an upload cancelled.
    fn on_ack(&mut self, peer: Peer, m: &MISSION_ACK_DATA, out: &mut Vec<Out>) {
        match &self.xfer {
            Xfer::Download { peer: p, .. } if *p == peer => self.xfer = Xfer::Idle,
            Xfer::Upload { peer: p, .. } if *p == peer => {
                out.push(Out::Text(Notice::new(
                    Severity::Warning,
                    format!(
                        "mission upload cancelled by the ground station ({:?})",
                        m.mavtype
                    ),
                )));
                self.xfer = Xfer::Idle;
            }
            _ => {}
        }
    }

    /// A mission message our dialect could not parse: an item whose frame, command or mission
    /// type it has no enum for, or another mission message with an unknown mission type. Refused
    /// in the protocol's terms (MISSION_ACK UNSUPPORTED_FRAME / UNSUPPORTED, the type echoed);
    /// an upload from the same peer is aborted and nothing stored changes. None if `u` is not a
    /// mission message.
    pub fn on_unparsed(&mut self, peer: Peer, u: &Unparsed) -> Option<Vec<Out>> {
        let (mission_type, result, why) = match *u {
            Unparsed::MissionItem {
                seq,
                command,
                frame,
                mission_type,
                ..
            } => {
                let (result, what) = if MavMissionType::from_u8(mission_type).is_none() {
                    (
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        format!("mission type {mission_type}"),
                    )
                } else if MavFrame::from_u8(frame).is_none() {
                    (
                        MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                        format!("frame {frame}"),
                    )
                } else {
                    (
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        format!("command {command}"),
                    )
                };
                (mission_type, result, format!("item {seq}: {what}"))
            }
            Unparsed::Mission {
                msg_id,
                mission_type,
                ..
            } => (
                mission_type,
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                format!("message {msg_id}: mission type {mission_type}"),
            ),
            _ => return None,
        };
        let mut out = vec![];
        let aborted = matches!(&self.xfer, Xfer::Upload { peer: p, .. } if *p == peer);
        if aborted {
            self.xfer = Xfer::Idle;
        }
        out.push(Out::Text(Notice::new(
            Severity::Warning,
            format!(
                "mission refused: {why} not supported{}",
                if aborted {
                    "; upload aborted, stored items unchanged"
                } else {
                    ""
                }
            ),
        )));
        out.push(match MavMissionType::from_u8(mission_type) {
            Some(mt) => ack(peer, result, mt),
            None => Out::AckRaw {
                peer,
                result,
                mission_type,
            },
        });
        Some(out)
    }

    fn on_item(
        &mut self,
        now: WallTime,
        peer: Peer,
        raw: RawItem,
        mt: MavMissionType,
        v: &mut Vehicle,
        out: &mut Vec<Out>,
    ) {
        let Xfer::Upload {
            peer: p,
            kind,
            count,
            items,
            last_tx,
            retries,
        } = &mut self.xfer
        else {
            // A resent last item after our final ACK was lost: ACK again.
            if let Some((lp, lk, n, r)) = self.last_upload {
                if lp == peer && lk.wire() == mt && raw.seq + 1 == n {
                    out.push(ack(peer, r, mt));
                }
            }
            return;
        };
        if *p != peer {
            out.push(Out::Text(Notice::new(
                Severity::Warning,
                "mission upload in progress with another ground station",
            )));
            out.push(ack(peer, MavMissionResult::MAV_MISSION_DENIED, mt));
            return;
        }
        let kind = *kind;
        let expected = items.len() as u16;
        if raw.seq != expected || mt != kind.wire() {
            // Duplicate, out of order or of another list: ask again for the one we need.
            out.push(request(peer, expected, kind));
            *last_tx = now;
            return;
        }
        if let Err(e) = kind.check(v, &raw) {
            let r = result_of(&e);
            out.push(Out::Text(Notice::new(
                Severity::Error,
                format!("{} refused: {e}", kind.name()),
            )));
            out.push(ack(peer, r, mt));
            self.last_upload = Some((peer, kind, *count, r));
            self.xfer = Xfer::Idle;
            return;
        }
        items.push(raw);
        *retries = 0;
        *last_tx = now;
        if items.len() < *count as usize {
            out.push(request(peer, items.len() as u16, kind));
            return;
        }
        let n = *count;
        let items = std::mem::take(items);
        self.finish_upload(peer, kind, n, items, v, out);
    }

    /// The last item is in: validate the whole list and store it, or refuse it (nothing stored
    /// changes); ACK either way and remember the result for a resent last item.
    fn finish_upload(
        &mut self,
        peer: Peer,
        kind: Kind,
        n: u16,
        items: Vec<RawItem>,
        v: &mut Vehicle,
        out: &mut Vec<Out>,
    ) {
        let r = match kind.store(v, items) {
            Ok(()) => {
                out.push(Out::Text(Notice::new(
                    Severity::Info,
                    format!("{} accepted: {n} items", kind.name()),
                )));
                MavMissionResult::MAV_MISSION_ACCEPTED
            }
            Err(e) => {
                out.push(Out::Text(Notice::new(
                    Severity::Error,
                    format!("{} refused: {e}", kind.name()),
                )));
                result_of(&e)
            }
        };
        out.push(ack(peer, r, kind.wire()));
        self.last_upload = Some((peer, kind, n, r));
        self.xfer = Xfer::Idle;
    }

    #[allow(clippy::too_many_arguments)]
    fn on_request(
        &mut self,
        now: WallTime,
        peer: Peer,
        seq: u16,
        mt: MavMissionType,
        legacy: bool,
        v: &Vehicle,
        out: &mut Vec<Out>,
    ) {
        if let Xfer::Download { last_rx, .. } = &mut self.xfer {
            *last_rx = now;
        }
        let Some(kind) = Kind::of(mt) else {
            out.push(ack(peer, MavMissionResult::MAV_MISSION_UNSUPPORTED, mt));
            return;
        };
        let (items, _) = kind.stored(v);
        let Some(r) = items.get(seq as usize) else {
            out.push(ack(
                peer,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                mt,
            ));
            return;
        };
        if legacy {
            let global = matches!(r.frame, 0 | 3 | 5 | 6);
            let f = |i: i32| {
                if global {
                    (i as f64 * 1e-7) as f32
                } else {
                    i as f32
                }
            };
            let MavMessage::MISSION_ITEM_INT(m) = item_int(peer, r, kind) else {
                return;
            };
            out.push(Out::Send(
                peer,
                MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                    param1: m.param1,
                    param2: m.param2,
                    param3: m.param3,
                    param4: m.param4,
                    x: f(m.x),
                    y: f(m.y),
                    z: m.z,
                    seq: m.seq,
                    command: m.command,
                    target_system: m.target_system,
                    target_component: m.target_component,
                    frame: m.frame,
                    current: m.current,
                    autocontinue: m.autocontinue,
                    mission_type: m.mission_type,
                }),
            ));
        } else {
            out.push(Out::Send(peer, item_int(peer, r, kind)));
        }
    }

    /// Timeouts and re-requests.
    pub fn on_tick(&mut self, now: WallTime) -> Vec<Out> {
        let mut out = vec![];
        match &mut self.xfer {
            Xfer::Idle => {}
            Xfer::Upload {
                peer,
                kind,
                items,
                last_tx,
                retries,
                ..
            } => {
                if now.since(*last_tx) >= RETRY_S {
                    if *retries >= MAX_RETRIES {
                        out.push(Out::Text(Notice::new(
                            Severity::Warning,
                            format!(
                                "{} upload timed out; stored {} unchanged",
                                kind.name(),
                                kind.name()
                            ),
                        )));
                        out.push(ack(
                            *peer,
                            MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                            kind.wire(),
                        ));
                        self.xfer = Xfer::Idle;
                    } else {
                        *retries += 1;
                        *last_tx = now;
                        out.push(request(*peer, items.len() as u16, *kind));
                    }
                }
            }
            Xfer::Download { last_rx, .. } => {
                if now.since(*last_rx) > DOWNLOAD_IDLE_S {
                    self.xfer = Xfer::Idle;
                }
            }
        }
        out
    }
}

/// MISSION_CLEAR_ALL: the list of its type (ALL: the three) is cleared.
fn on_clear_all(peer: Peer, m: &MISSION_CLEAR_ALL_DATA, v: &mut Vehicle, out: &mut Vec<Out>) {
    let kinds: &[Kind] = match Kind::of(m.mission_type) {
        Some(Kind::Mission) => &[Kind::Mission],
        Some(Kind::Fence) => &[Kind::Fence],
        Some(Kind::Rally) => &[Kind::Rally],
        // ALL clears the three.
        None => &[Kind::Mission, Kind::Fence, Kind::Rally],
    };
    for k in kinds {
        k.clear(v);
    }
    out.push(ack(
        peer,
        MavMissionResult::MAV_MISSION_ACCEPTED,
        m.mission_type,
    ));
}

/// MISSION_SET_CURRENT: refused with a text if out of range (the shell sends MISSION_CURRENT).
fn on_set_current(m: &MISSION_SET_CURRENT_DATA, v: &mut Vehicle, out: &mut Vec<Out>) {
    if !v.set_current(m.seq) {
        out.push(Out::Text(Notice::new(
            Severity::Warning,
            format!(
                "set current {} refused: mission has {} items",
                m.seq,
                v.mission().len()
            ),
        )));
    }
    // The shell sends MISSION_CURRENT on the vehicle's CurrentChanged note (or now).
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(s: f64) -> WallTime {
        WallTime::from_s(s)
    }

    const GCS: Peer = Peer {
        link: 0,
        sysid: 245,
        compid: 190,
    };
    use crate::io::testing::{vehicle, HOME};

    fn count(n: u16, t: MavMissionType) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: t,
            opaque_id: 0,
        })
    }

    fn item(seq: u16, lat_off: f64, alt: f32) -> MavMessage {
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: 0.0,
            param2: 1.0,
            param3: 0.0,
            param4: f32::NAN,
            x: ((HOME.lat_deg + lat_off) * 1e7) as i32,
            y: (HOME.lon_deg * 1e7) as i32,
            z: alt,
            seq,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            current: (seq == 0) as u8,
            autocontinue: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
    }

    fn acks(out: &[Out]) -> Vec<MavMissionResult> {
        out.iter()
            .filter_map(|o| match o {
                Out::Send(_, MavMessage::MISSION_ACK(a)) => Some(a.mavtype),
                _ => None,
            })
            .collect()
    }

    fn requests(out: &[Out]) -> Vec<u16> {
        out.iter()
            .filter_map(|o| match o {
                Out::Send(_, MavMessage::MISSION_REQUEST_INT(r)) => Some(r.seq),
                _ => None,
            })
            .collect()
    }

    fn upload(p: &mut MissionProtocol, v: &mut Vehicle, items: &[MavMessage]) -> Vec<Out> {
        let mut all = p
            .on_message(
                at(0.0),
                GCS,
                &count(items.len() as u16, MavMissionType::MAV_MISSION_TYPE_MISSION),
                v,
            )
            .unwrap();
        for it in items {
            all.extend(p.on_message(at(0.1), GCS, it, v).unwrap());
        }
        all
    }

    #[test]
    fn upload_then_download_is_byte_exact() {
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        let items = [item(0, 0.0001, 5.0), item(1, 0.0002, 6.0)];
        let out = upload(&mut p, &mut v, &items);
        assert_eq!(requests(&out), vec![0, 1]);
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(v.mission().len(), 2);
        // Download.
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        let out = p.on_message(at(1.0), GCS, &list, &mut v).unwrap();
        assert!(matches!(&out[0], Out::Send(_, MavMessage::MISSION_COUNT(c)) if c.count == 2));
        for (seq, sent) in items.iter().enumerate() {
            let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq: seq as u16,
                target_system: 1,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            });
            let out = p.on_message(at(1.1), GCS, &req, &mut v).unwrap();
            let (
                Out::Send(_, MavMessage::MISSION_ITEM_INT(got)),
                MavMessage::MISSION_ITEM_INT(want),
            ) = (&out[0], sent)
            else {
                panic!("{out:?}")
            };
            assert_eq!(raw_from_int(got), raw_from_int(want), "item {seq}");
        }
    }

    #[test]
    fn refused_item_leaves_the_stored_mission_unchanged() {
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        upload(&mut p, &mut v, &[item(0, 0.0001, 5.0)]);
        let id = v.mission().id();
        let table: Vec<(&str, MavMessage, MavMissionResult)> = vec![
            (
                "NaN altitude",
                item(1, 0.0, f32::NAN),
                MavMissionResult::MAV_MISSION_INVALID_PARAM7,
            ),
            (
                "latitude 91",
                {
                    let MavMessage::MISSION_ITEM_INT(mut m) = item(1, 0.0, 5.0) else {
                        unreachable!()
                    };
                    m.x = 910_000_000;
                    MavMessage::MISSION_ITEM_INT(m)
                },
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ),
            (
                "too far",
                item(1, 0.5, 5.0),
                MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ),
            (
                "local frame",
                {
                    let MavMessage::MISSION_ITEM_INT(mut m) = item(1, 0.0, 5.0) else {
                        unreachable!()
                    };
                    m.frame = MavFrame::MAV_FRAME_LOCAL_NED;
                    MavMessage::MISSION_ITEM_INT(m)
                },
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            ),
            (
                "unsupported command",
                {
                    let MavMessage::MISSION_ITEM_INT(mut m) = item(1, 0.0, 5.0) else {
                        unreachable!()
                    };
                    m.command = MavCmd::MAV_CMD_DO_SET_SERVO;
                    MavMessage::MISSION_ITEM_INT(m)
                },
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ),
        ];
        for (what, bad, want) in table {
            let out = upload(&mut p, &mut v, &[item(0, 0.0002, 5.0), bad]);
            assert_eq!(acks(&out), vec![want], "{what}");
            assert!(
                out.iter()
                    .any(|o| matches!(o, Out::Text(n) if n.text.contains("refused"))),
                "{what}: STATUSTEXT says why"
            );
            assert_eq!(v.mission().id(), id, "{what}: stored mission unchanged");
            assert_eq!(v.mission().len(), 1);
            assert!(!p.busy());
        }
    }

    #[test]
    fn timeouts_re_request_then_give_up() {
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        p.on_message(
            at(0.0),
            GCS,
            &count(2, MavMissionType::MAV_MISSION_TYPE_MISSION),
            &mut v,
        )
        .unwrap();
        p.on_message(at(0.1), GCS, &item(0, 0.0001, 5.0), &mut v)
            .unwrap();
        let mut re = vec![];
        let mut t = 0.1;
        while p.busy() && t < 10.0 {
            t += 0.05;
            re.extend(p.on_tick(at(t)));
        }
        assert_eq!(
            requests(&re),
            vec![1; MAX_RETRIES as usize],
            "re-requests the missing item"
        );
        assert_eq!(
            acks(&re),
            vec![MavMissionResult::MAV_MISSION_OPERATION_CANCELLED]
        );
        assert!(v.mission().is_empty(), "nothing stored");
    }

    #[test]
    fn duplicates_and_resent_count_are_tolerated() {
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        let c = count(2, MavMissionType::MAV_MISSION_TYPE_MISSION);
        assert_eq!(
            requests(&p.on_message(at(0.0), GCS, &c, &mut v).unwrap()),
            vec![0]
        );
        assert_eq!(
            requests(&p.on_message(at(0.5), GCS, &c, &mut v).unwrap()),
            vec![0],
            "resent COUNT: request 0 again"
        );
        assert_eq!(
            requests(
                &p.on_message(at(0.6), GCS, &item(0, 0.0001, 5.0), &mut v)
                    .unwrap()
            ),
            vec![1]
        );
        assert_eq!(
            requests(
                &p.on_message(at(0.7), GCS, &item(0, 0.0001, 5.0), &mut v)
                    .unwrap()
            ),
            vec![1],
            "duplicate item"
        );
        let out = p
            .on_message(at(0.8), GCS, &item(1, 0.0002, 5.0), &mut v)
            .unwrap();
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        // Our ACK got lost: the last item is resent, we ACK again.
        let out = p
            .on_message(at(1.3), GCS, &item(1, 0.0002, 5.0), &mut v)
            .unwrap();
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
    }

    #[test]
    fn fence_rally_clear_and_set_current() {
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        for t in [
            MavMissionType::MAV_MISSION_TYPE_FENCE,
            MavMissionType::MAV_MISSION_TYPE_RALLY,
        ] {
            let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: t,
            });
            let out = p.on_message(at(0.0), GCS, &list, &mut v).unwrap();
            assert!(
                matches!(&out[0], Out::Send(_, MavMessage::MISSION_COUNT(c)) if c.count == 0 && c.mission_type == t)
            );
            assert_eq!(
                acks(&p.on_message(at(0.0), GCS, &count(0, t), &mut v).unwrap()),
                vec![MavMissionResult::MAV_MISSION_ACCEPTED]
            );
        }
        upload(
            &mut p,
            &mut v,
            &[item(0, 0.0001, 5.0), item(1, 0.0002, 5.0)],
        );
        let sc = |seq| {
            MavMessage::MISSION_SET_CURRENT(MISSION_SET_CURRENT_DATA {
                seq,
                target_system: 1,
                target_component: 1,
            })
        };
        p.on_message(at(0.0), GCS, &sc(1), &mut v).unwrap();
        assert_eq!(v.mission_current(), 1);
        let out = p.on_message(at(0.0), GCS, &sc(9), &mut v).unwrap();
        assert!(matches!(&out[0], Out::Text(..)));
        assert_eq!(v.mission_current(), 1);
        let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        assert_eq!(
            acks(&p.on_message(at(0.0), GCS, &clear, &mut v).unwrap()),
            vec![MavMissionResult::MAV_MISSION_ACCEPTED]
        );
        assert!(v.mission().is_empty());
    }

    /// A fence or rally item at (north, east) metres from HOME, as MAVSDK / QGC send them.
    fn geo_item(
        seq: u16,
        t: MavMissionType,
        command: MavCmd,
        p1: f32,
        n_m: f64,
        e_m: f64,
    ) -> MavMessage {
        let g = crate::core::geo::LocalOrigin(HOME).to_geo(&nalgebra::Vector3::new(e_m, n_m, 0.0));
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: p1,
            param2: 0.0,
            param3: 0.0,
            param4: 0.0,
            x: (g.lat_deg * 1e7).round() as i32,
            y: (g.lon_deg * 1e7).round() as i32,
            z: 0.0,
            seq,
            command,
            target_system: 1,
            target_component: 1,
            frame: MavFrame::MAV_FRAME_GLOBAL_INT,
            current: 0,
            autocontinue: 0,
            mission_type: t,
        })
    }

    fn fence_items() -> Vec<MavMessage> {
        use MavCmd::*;
        let f = MavMissionType::MAV_MISSION_TYPE_FENCE;
        let v = MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
        vec![
            geo_item(0, f, v, 4.0, -30.0, -30.0),
            geo_item(1, f, v, 4.0, -30.0, 30.0),
            geo_item(2, f, v, 4.0, 30.0, 30.0),
            geo_item(3, f, v, 4.0, 30.0, -30.0),
            geo_item(4, f, MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 5.0, 10.0, 10.0),
        ]
    }

    fn upload_typed(
        p: &mut MissionProtocol,
        v: &mut Vehicle,
        t: MavMissionType,
        items: &[MavMessage],
    ) -> Vec<Out> {
        let mut all = p
            .on_message(at(0.0), GCS, &count(items.len() as u16, t), v)
            .unwrap();
        for it in items {
            if !acks(&all).is_empty() {
                break; // a client stops at the first ACK
            }
            all.extend(p.on_message(at(0.1), GCS, it, v).unwrap());
        }
        all
    }

    fn download(
        p: &mut MissionProtocol,
        v: &mut Vehicle,
        t: MavMissionType,
    ) -> Vec<MISSION_ITEM_INT_DATA> {
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: t,
        });
        let out = p.on_message(at(1.0), GCS, &list, v).unwrap();
        let Out::Send(_, MavMessage::MISSION_COUNT(c)) = &out[0] else {
            panic!("{out:?}")
        };
        assert_eq!(c.mission_type, t);
        (0..c.count)
            .map(|seq| {
                let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                    seq,
                    target_system: 1,
                    target_component: 1,
                    mission_type: t,
                });
                let out = p.on_message(at(1.1), GCS, &req, v).unwrap();
                let Out::Send(_, MavMessage::MISSION_ITEM_INT(got)) = &out[0] else {
                    panic!("{out:?}")
                };
                got.clone()
            })
            .collect()
    }

    #[test]
    fn fence_and_rally_round_trip_separately_from_the_mission() {
        use MavMissionType::*;
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        upload(&mut p, &mut v, &[item(0, 0.0001, 5.0)]);
        let fence = fence_items();
        let out = upload_typed(&mut p, &mut v, MAV_MISSION_TYPE_FENCE, &fence);
        assert_eq!(requests(&out), vec![0, 1, 2, 3, 4]);
        assert!(out.iter().all(|o| !matches!(o,
            Out::Send(_, MavMessage::MISSION_REQUEST_INT(r)) if r.mission_type != MAV_MISSION_TYPE_FENCE)));
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(v.fence().get().zones.len(), 2);
        let rally = [
            geo_item(
                0,
                MAV_MISSION_TYPE_RALLY,
                MavCmd::MAV_CMD_NAV_RALLY_POINT,
                0.0,
                40.0,
                0.0,
            ),
            geo_item(
                1,
                MAV_MISSION_TYPE_RALLY,
                MavCmd::MAV_CMD_NAV_RALLY_POINT,
                0.0,
                0.0,
                -40.0,
            ),
        ];
        let out = upload_typed(&mut p, &mut v, MAV_MISSION_TYPE_RALLY, &rally);
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert_eq!(v.rally().get().len(), 2);
        assert_eq!(v.mission().len(), 1, "the mission is untouched");
        for (t, sent) in [
            (MAV_MISSION_TYPE_FENCE, &fence[..]),
            (MAV_MISSION_TYPE_RALLY, &rally[..]),
        ] {
            let got = download(&mut p, &mut v, t);
            assert_eq!(got.len(), sent.len());
            for (g, s) in got.iter().zip(sent) {
                let MavMessage::MISSION_ITEM_INT(s) = s else {
                    unreachable!()
                };
                assert_eq!(raw_from_int(g), raw_from_int(s));
                assert_eq!(g.mission_type, t);
            }
        }
        assert_eq!(download(&mut p, &mut v, MAV_MISSION_TYPE_MISSION).len(), 1);
        // Clearing one list leaves the others; ALL clears everything.
        let clear = |t| {
            MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: t,
            })
        };
        let out = p
            .on_message(at(2.0), GCS, &clear(MAV_MISSION_TYPE_FENCE), &mut v)
            .unwrap();
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert!(v.fence().get().is_empty() && v.fence().raw().is_empty());
        assert_eq!((v.rally().get().len(), v.mission().len()), (2, 1));
        upload_typed(&mut p, &mut v, MAV_MISSION_TYPE_FENCE, &fence);
        let out = p
            .on_message(at(2.0), GCS, &clear(MAV_MISSION_TYPE_ALL), &mut v)
            .unwrap();
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_ACCEPTED]);
        assert!(v.fence().raw().is_empty() && v.rally().raw().is_empty() && v.mission().is_empty());
    }

    #[test]
    fn refused_fence_upload_keeps_the_stored_fence() {
        use MavCmd::*;
        use MavMissionType::*;
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        upload_typed(&mut p, &mut v, MAV_MISSION_TYPE_FENCE, &fence_items());
        let id = v.fence().id();
        let f = MAV_MISSION_TYPE_FENCE;
        let v4 = MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
        let table: Vec<(&str, Vec<MavMessage>, MavMissionResult)> = vec![
            (
                "polygon announces 4 vertices, 3 sent",
                vec![
                    geo_item(0, f, v4, 4.0, 0.0, 0.0),
                    geo_item(1, f, v4, 4.0, 0.0, 9.0),
                    geo_item(2, f, v4, 4.0, 9.0, 9.0),
                ],
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            ),
            (
                "two-vertex polygon",
                vec![
                    geo_item(0, f, v4, 2.0, 0.0, 0.0),
                    geo_item(1, f, v4, 2.0, 0.0, 9.0),
                ],
                MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            ),
            (
                "negative radius",
                vec![geo_item(
                    0,
                    f,
                    MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                    -5.0,
                    0.0,
                    0.0,
                )],
                MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            ),
            (
                "local frame",
                vec![{
                    let MavMessage::MISSION_ITEM_INT(mut m) =
                        geo_item(0, f, MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, 5.0, 0.0, 0.0)
                    else {
                        unreachable!()
                    };
                    m.frame = MavFrame::MAV_FRAME_LOCAL_NED;
                    MavMessage::MISSION_ITEM_INT(m)
                }],
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            ),
            (
                "a waypoint in a fence",
                vec![geo_item(0, f, MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, 0.0)],
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ),
        ];
        for (what, items, want) in table {
            let out = upload_typed(&mut p, &mut v, f, &items);
            assert_eq!(acks(&out), vec![want], "{what}");
            assert!(
                out.iter()
                    .any(|o| matches!(o, Out::Text(n) if n.text.starts_with("geofence refused"))),
                "{what}: STATUSTEXT says why: {out:?}"
            );
            assert_eq!(v.fence().id(), id, "{what}: stored fence unchanged");
            assert_eq!(v.fence().raw().len(), 5);
            assert!(!p.busy());
        }
        // A fence item is not a rally point.
        let out = upload_typed(
            &mut p,
            &mut v,
            MAV_MISSION_TYPE_RALLY,
            &[geo_item(
                0,
                MAV_MISSION_TYPE_RALLY,
                MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                5.0,
                0.0,
                0.0,
            )],
        );
        assert_eq!(acks(&out), vec![MavMissionResult::MAV_MISSION_UNSUPPORTED]);
        assert!(v.rally().raw().is_empty());
    }

    /// MISSION_COUNT 0 and MISSION_CLEAR_ALL behave alike in flight, as in PX4: accepted, the
    /// mission is gone and the vehicle holds.
    #[test]
    fn count_zero_and_clear_all_both_clear_in_flight_and_hold() {
        use crate::core::commander::State;
        use crate::core::vehicle::Request;
        let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        let zero = count(0, MavMissionType::MAV_MISSION_TYPE_MISSION);
        let mut outcomes = vec![];
        for msg in [zero, clear] {
            let (mut p, mut v) = (MissionProtocol::default(), vehicle());
            upload(&mut p, &mut v, &[item(0, 0.0001, 5.0)]);
            v.request(Request::Arm).unwrap();
            v.request(Request::MissionStart { first: None }).unwrap();
            assert_eq!(v.state(), State::Mission);
            let out = p.on_message(at(1.0), GCS, &msg, &mut v).unwrap();
            outcomes.push((acks(&out), v.state(), v.mission().len(), v.armed()));
        }
        assert_eq!(
            outcomes[0],
            (
                vec![MavMissionResult::MAV_MISSION_ACCEPTED],
                State::Hold,
                0,
                true
            )
        );
        assert_eq!(outcomes[0], outcomes[1], "COUNT 0 and CLEAR_ALL alike");
    }

    /// Values the dialect has no enum for are refused in mission terms; the upload in progress
    /// is aborted and the stored mission is unchanged.
    #[test]
    fn unknown_frame_command_and_mission_type_are_refused() {
        let (mut p, mut v) = (MissionProtocol::default(), vehicle());
        upload(&mut p, &mut v, &[item(0, 0.0001, 5.0)]);
        let id = v.mission().id();
        let it = |frame: u8, command: u16, mission_type: u8| Unparsed::MissionItem {
            seq: 0,
            command,
            frame,
            mission_type,
            target_system: 1,
            target_component: 1,
        };
        let cases = [
            (
                it(200, 16, 0),
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                0,
            ),
            (it(3, 0, 0), MavMissionResult::MAV_MISSION_UNSUPPORTED, 0),
            (it(3, 16, 3), MavMissionResult::MAV_MISSION_UNSUPPORTED, 3),
        ];
        for (u, want, mt) in cases {
            let out = p
                .on_message(
                    at(0.0),
                    GCS,
                    &count(2, MavMissionType::MAV_MISSION_TYPE_MISSION),
                    &mut v,
                )
                .unwrap();
            assert_eq!(requests(&out), vec![0]);
            let out = p.on_unparsed(GCS, &u).unwrap();
            let got = out.iter().find_map(|o| match o {
                Out::Send(_, MavMessage::MISSION_ACK(a)) => Some((a.mavtype, a.mission_type as u8)),
                Out::AckRaw {
                    result,
                    mission_type,
                    ..
                } => Some((*result, *mission_type)),
                _ => None,
            });
            assert_eq!(got, Some((want, mt)), "{u:?}");
            assert!(out.iter().any(|o| matches!(o, Out::Text(..))));
            assert!(!p.busy(), "upload aborted");
            assert_eq!(v.mission().id(), id, "stored mission unchanged");
        }
        for msg_id in [37, 38, 40, 43, 44, 45, 51] {
            let u = Unparsed::Mission {
                msg_id,
                mission_type: 3,
                target_system: 1,
                target_component: 1,
            };
            let out = p.on_unparsed(GCS, &u).unwrap();
            assert!(
                out.iter().any(|o| matches!(
                    o,
                    Out::AckRaw {
                        result: MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        mission_type: 3,
                        ..
                    }
                )),
                "message {msg_id}: {out:?}"
            );
        }
        assert_eq!(v.mission().len(), 1);
    }
}
