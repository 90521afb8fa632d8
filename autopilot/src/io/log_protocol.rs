//! The MAVLink log protocol (LOG_REQUEST_LIST / LOG_ENTRY / LOG_REQUEST_DATA / LOG_DATA /
//! LOG_REQUEST_END / LOG_ERASE) over the flight logs, answered as PX4's
//! `src/modules/mavlink/mavlink_log_handler.cpp` answers, so MAVSDK's log_files plugin and
//! QGroundControl download them:
//!
//! - ids 0..n-1, oldest first; `num_logs` = n, `last_log_num` = the last id of the range sent;
//!   a range past the end is clamped to the last log; no logs: one LOG_ENTRY with `num_logs` 0.
//! - LOG_REQUEST_DATA of a listed log: LOG_DATA of 90 bytes from `ofs`, `count` bytes or to the
//!   end of the size listed; an offset past the end (or `count` 0) gets one LOG_DATA with
//!   `count` 0. A wrong id, or data asked before any list, is ignored (PX4) with a STATUSTEXT.
//! - LOG_REQUEST_END stops a transfer; LOG_ERASE deletes every log. While armed, the log being
//!   written is kept (PX4 would unlink it under its logger and lose the flight).
//!
//! Sending is paced by [`LogProtocol::pump`] (the shell calls it on its 10 ms tick).

use super::flight_log::file::{self, Entry};
use super::mission_protocol::Peer;
use crate::core::notice::{Notice, Severity};
use mavlink::dialects::common::*;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// LOG_DATA payload, bytes.
const DATA_LEN: usize = 90;
/// Messages sent at once (then each wall tick): 64 LOG_DATA are 5.8 KB, ~0.6 MB/s at 100 Hz.
pub const BURST: usize = 64;

/// What the shell must do. (Messages are large; these are short-lived, so no boxing.)
#[derive(Debug)]
#[allow(clippy::large_enum_variant)]
pub enum Out {
    /// Send on the peer's link.
    Send(Peer, MavMessage),
    /// A STATUSTEXT (rate-limited by the shell).
    Text(Notice),
}

struct Listing {
    peer: Peer,
    next: u16,
    last: u16,
}

struct Sending {
    peer: Peer,
    id: u16,
    ofs: u32,
    remaining: u32,
    /// One LOG_DATA goes out even when nothing is left (PX4's end-of-data answer).
    sent_any: bool,
}

/// The protocol's state: the last listing and the transfer in progress.
#[derive(Default)]
pub struct LogProtocol {
    list: Option<Vec<Entry>>,
    listing: Option<Listing>,
    sending: Option<Sending>,
    /// The log the transfer reads: (id, file).
    open: Option<(u16, File)>,
}

/// A message of this protocol.
pub fn handles(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::LOG_REQUEST_LIST(_)
            | MavMessage::LOG_REQUEST_DATA(_)
            | MavMessage::LOG_REQUEST_END(_)
            | MavMessage::LOG_ERASE(_)
    )
}

fn text(s: String) -> Out {
    Out::Text(Notice::new(Severity::Warning, s))
}

impl LogProtocol {
    /// Handle a log-protocol message (`None`: not one). `dir` is the log folder, `current`
    /// the log being written (flushed by the shell before this).
    pub fn on_message(
        &mut self,
        peer: Peer,
        msg: &MavMessage,
        dir: Option<&Path>,
        current: Option<&Path>,
    ) -> Option<Vec<Out>> {
        let mut out = vec![];
        match msg {
            MavMessage::LOG_REQUEST_LIST(m) => {
                let list = dir.map(file::scan).unwrap_or_default();
                let n = list.len() as u16;
                let last_id = n.saturating_sub(1);
                let next = m.start.min(last_id);
                let last = m.end.min(last_id).max(next);
                self.list = Some(list);
                // A new listing: ids are read again from it (a stale handle could be another log).
                self.open = None;
                self.sending = None;
                self.listing = Some(Listing { peer, next, last });
            }
            MavMessage::LOG_REQUEST_DATA(m) => {
                let Some(list) = &self.list else {
                    out.push(text(format!(
                        "log: data of log {} asked before LOG_REQUEST_LIST",
                        m.id
                    )));
                    return Some(out);
                };
                let Some(e) = list.get(m.id as usize) else {
                    out.push(text(format!(
                        "log: no log {} (there are {})",
                        m.id,
                        list.len()
                    )));
                    return Some(out);
                };
                if self.open.as_ref().map(|o| o.0) != Some(m.id) {
                    match File::open(&e.path) {
                        Ok(f) => self.open = Some((m.id, f)),
                        Err(err) => {
                            self.open = None;
                            out.push(text(format!("log: cannot read log {}: {err}", m.id)));
                            return Some(out);
                        }
                    }
                }
                let remaining = e.size.saturating_sub(m.ofs).min(m.count);
                self.listing = None;
                self.sending = Some(Sending {
                    peer,
                    id: m.id,
                    ofs: m.ofs,
                    remaining,
                    sent_any: false,
                });
            }
            MavMessage::LOG_REQUEST_END(_) => self.end(),
            MavMessage::LOG_ERASE(_) => {
                self.end();
                let (erased, kept) = erase(dir, current);
                let s = match kept {
                    true => format!("log: {erased} logs erased, the log being written kept"),
                    false => format!("log: {erased} logs erased"),
                };
                out.push(Out::Text(Notice::new(Severity::Info, s)));
            }
            _ => return None,
        }
        out.extend(self.pump(BURST));
        Some(out)
    }

    fn end(&mut self) {
        self.list = None;
        self.listing = None;
        self.sending = None;
        self.open = None;
    }

    /// Up to `budget` LOG_ENTRY / LOG_DATA messages of the listing or transfer in progress.
    pub fn pump(&mut self, budget: usize) -> Vec<Out> {
        let mut out = vec![];
        if let (Some(l), Some(list)) = (self.listing.as_mut(), self.list.as_ref()) {
            let mut done = false;
            while out.len() < budget {
                let e = list.get(l.next as usize);
                out.push(Out::Send(
                    l.peer,
                    MavMessage::LOG_ENTRY(LOG_ENTRY_DATA {
                        time_utc: e.map_or(0, |e| e.time_utc),
                        size: e.map_or(0, |e| e.size),
                        id: l.next,
                        num_logs: list.len() as u16,
                        last_log_num: l.last,
                    }),
                ));
                if l.next >= l.last {
                    done = true;
                    break;
                }
                l.next += 1;
            }
            if done {
                self.listing = None;
            }
        }
        while out.len() < budget {
            let Some(s) = &mut self.sending else { break };
            if s.remaining == 0 && s.sent_any {
                self.sending = None;
                break;
            }
            let mut data = [0u8; DATA_LEN];
            let want = (s.remaining as usize).min(DATA_LEN);
            let n = match &mut self.open {
                Some((_, f)) => read_at(f, s.ofs, &mut data[..want]),
                None => 0,
            };
            out.push(Out::Send(
                s.peer,
                MavMessage::LOG_DATA(LOG_DATA_DATA {
                    ofs: s.ofs,
                    id: s.id,
                    count: n as u8,
                    data,
                }),
            ));
            s.sent_any = true;
            s.ofs += n as u32;
            s.remaining -= n as u32;
            if n < DATA_LEN || s.remaining == 0 {
                self.sending = None;
            }
        }
        out
    }

    /// A listing or transfer is in progress.
    pub fn busy(&self) -> bool {
        self.listing.is_some() || self.sending.is_some()
    }
}

fn read_at(f: &mut File, ofs: u32, buf: &mut [u8]) -> usize {
    if f.seek(SeekFrom::Start(ofs as u64)).is_err() {
        return 0;
    }
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..]) {
            Ok(0) | Err(_) => break,
            Ok(k) => n += k,
        }
    }
    n
}

/// Delete every listed log but `current`, and the date folders left empty; (erased, kept).
fn erase(dir: Option<&Path>, current: Option<&Path>) -> (usize, bool) {
    let Some(dir) = dir else { return (0, false) };
    let mut erased = 0;
    let mut kept = false;
    for e in file::scan(dir) {
        if current == Some(e.path.as_path()) {
            kept = true;
            continue;
        }
        if std::fs::remove_file(&e.path).is_ok() {
            erased += 1;
        }
        if let Some(day) = e.path.parent() {
            // Only succeeds when empty.
            let _ = std::fs::remove_dir(day);
        }
    }
    (erased, kept)
}

#[cfg(test)]
#[path = "log_protocol_tests.rs"]
mod tests;
