//! MAVLink FTP (FILE_TRANSFER_PROTOCOL), read-only, as PX4's
//! `src/modules/mavlink/mavlink_ftp.cpp` serves it (MAVLink devguide "File Transfer Protocol"):
//!
//! - ListDirectory, OpenFileRO, ReadFile, BurstReadFile, TerminateSession, ResetSessions,
//!   CalcFileCRC32 and None (always ACKed). One session (id 0), as PX4: a second OpenFileRO
//!   while one is open is NAKed NoSessionsAvailable until TerminateSession or ResetSessions.
//! - Every reply has the request's `seq_number + 1`; a request repeated with the same sequence
//!   number (its reply was lost) gets the same reply again, without being run twice.
//! - The write operations (CreateFile, WriteFile, RemoveFile, CreateDirectory,
//!   RemoveDirectory, OpenFileWO, TruncateFile, Rename) and unknown opcodes: NAK
//!   UnknownCommand, PX4's answer to an opcode it does not implement.
//! - The tree: the log folder ([`fs`]); anything else is FileNotFound.
//!
//! Requests must be addressed to our system id (PX4 ignores the others, broadcasts too).

pub mod fs;
pub mod payload;

use super::mission_protocol::Peer;
use fs::{FsError, Node};
use mavlink::dialects::common::*;
pub use payload::Payload;
use payload::MAX_DATA;
use std::io::{Read, Seek, SeekFrom};
use std::path::PathBuf;

/// Bytes of one burst before `burst_complete` (the client asks for the next): PX4's ~35 KB.
const BURST_BYTES: u32 = 35_000;
/// Burst packets sent at once (then each wall tick).
pub const BURST_PACKETS: usize = 32;

/// Opcodes.
mod op {
    pub const NONE: u8 = 0;
    pub const TERMINATE: u8 = 1;
    pub const RESET: u8 = 2;
    pub const LIST: u8 = 3;
    pub const OPEN_RO: u8 = 4;
    pub const READ: u8 = 5;
    pub const CRC32: u8 = 14;
    pub const BURST: u8 = 15;
    pub const ACK: u8 = 128;
    pub const NAK: u8 = 129;
}

/// NAK error codes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Error {
    /// Unknown failure.
    Fail = 1,
    /// An OS error, its errno in `data[1]`.
    FailErrno = 2,
    /// The payload's `size` is invalid.
    InvalidDataSize = 3,
    /// No such session open.
    InvalidSession = 4,
    /// The one session is taken.
    NoSessionsAvailable = 5,
    /// Offset past the end.
    Eof = 6,
    /// Opcode not implemented.
    UnknownCommand = 7,
    /// Exists already.
    FileExists = 8,
    /// Write protected.
    FileProtected = 9,
    /// No such file or folder.
    FileNotFound = 10,
}

fn nak(req: &Payload, e: Error, errno: Option<u8>) -> Payload {
    let mut data = vec![e as u8];
    if e == Error::FailErrno {
        data.push(errno.unwrap_or(fs::EIO));
    }
    Payload {
        seq: req.seq.wrapping_add(1),
        session: req.session,
        opcode: op::NAK,
        req_opcode: req.opcode,
        burst_complete: false,
        offset: req.offset,
        data,
    }
}

fn ack(req: &Payload, data: Vec<u8>) -> Payload {
    Payload {
        seq: req.seq.wrapping_add(1),
        session: req.session,
        opcode: op::ACK,
        req_opcode: req.opcode,
        burst_complete: false,
        offset: req.offset,
        data,
    }
}

fn fs_nak(req: &Payload, e: FsError) -> Payload {
    match e {
        FsError::NotFound => nak(req, Error::FileNotFound, None),
        FsError::Errno(n) => nak(req, Error::FailErrno, Some(n)),
    }
}

struct Session {
    file: std::fs::File,
    size: u32,
}

struct Burst {
    peer: Peer,
    seq: u16,
    offset: u32,
    sent: u32,
}

/// The server: the one session, a burst in progress, the last reply (for repeated requests).
#[derive(Default)]
pub struct FtpServer {
    session: Option<Session>,
    burst: Option<Burst>,
    last: Option<(Peer, u16, u8, Payload)>,
}

/// A FILE_TRANSFER_PROTOCOL message to `peer`.
pub fn message(peer: Peer, p: &Payload) -> MavMessage {
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: peer.sysid,
        target_component: peer.compid,
        payload: p.encode(),
    })
}

impl FtpServer {
    /// Answer a request from `peer` addressed to `sysid` (ours), over the tree at `log_dir`.
    pub fn on_request(
        &mut self,
        peer: Peer,
        m: &FILE_TRANSFER_PROTOCOL_DATA,
        sysid: u8,
        log_dir: Option<&std::path::Path>,
    ) -> Vec<(Peer, MavMessage)> {
        if m.target_system != sysid {
            return vec![];
        }
        let req = match Payload::parse(&m.payload) {
            Ok(r) => r,
            Err(head) => {
                return vec![(
                    peer,
                    message(peer, &nak(&head, Error::InvalidDataSize, None)),
                )]
            }
        };
        if let Some((p, seq, opcode, reply)) = &self.last {
            if *p == peer && *seq == req.seq && *opcode == req.opcode {
                return vec![(peer, message(peer, reply))];
            }
        }
        if req.opcode == op::BURST {
            return match self.start_burst(peer, &req) {
                Ok(()) => self.pump(BURST_PACKETS),
                Err(n) => vec![(peer, message(peer, &n))],
            };
        }
        let reply = self.run(&req, log_dir);
        self.last = Some((peer, req.seq, req.opcode, reply.clone()));
        vec![(peer, message(peer, &reply))]
    }

    fn run(&mut self, req: &Payload, log_dir: Option<&std::path::Path>) -> Payload {
        match req.opcode {
            op::NONE => ack(req, vec![]),
            op::TERMINATE => {
                if req.session != 0 || self.session.is_none() {
                    return nak(req, Error::InvalidSession, None);
                }
                self.session = None;
                self.burst = None;
                ack(req, vec![])
            }
            op::RESET => {
                self.session = None;
                self.burst = None;
                ack(req, vec![])
            }
            op::LIST => match fs::resolve(log_dir, &req.path()).and_then(|n| fs::entries(&n)) {
                Err(e) => fs_nak(req, e),
                Ok(entries) => list(req, &entries),
            },
            op::OPEN_RO => {
                if self.session.is_some() {
                    return nak(req, Error::NoSessionsAvailable, None);
                }
                match open(log_dir, &req.path()) {
                    Err(e) => fs_nak(req, e),
                    Ok(s) => {
                        let mut r = ack(req, s.size.to_le_bytes().to_vec());
                        r.session = 0;
                        self.session = Some(s);
                        r
                    }
                }
            }
            op::READ => {
                let Some(s) = self.session.as_mut().filter(|_| req.session == 0) else {
                    return nak(req, Error::InvalidSession, None);
                };
                if req.offset >= s.size {
                    return nak(req, Error::Eof, None);
                }
                // ReadFile's `size` is the byte count asked for (so `data` is that long).
                let want = match req.data.len() {
                    0 => MAX_DATA,
                    n => n,
                };
                let want = want.min((s.size - req.offset) as usize);
                match read_at(&mut s.file, req.offset, want) {
                    Ok(b) => ack(req, b),
                    Err(e) => fs_nak(req, e),
                }
            }
            op::CRC32 => match fs::resolve(log_dir, &req.path()) {
                Ok(Node::File(p)) => match fs::file_crc32(&p) {
                    Ok(c) => ack(req, c.to_le_bytes().to_vec()),
                    Err(e) => fs_nak(req, e),
                },
                Ok(_) => nak(req, Error::FailErrno, Some(fs::EISDIR)),
                Err(e) => fs_nak(req, e),
            },
            _ => nak(req, Error::UnknownCommand, None),
        }
    }

    fn start_burst(&mut self, peer: Peer, req: &Payload) -> Result<(), Payload> {
        let Some(s) = self.session.as_ref().filter(|_| req.session == 0) else {
            return Err(nak(req, Error::InvalidSession, None));
        };
        if req.offset >= s.size {
            return Err(nak(req, Error::Eof, None));
        }
        self.burst = Some(Burst {
            peer,
            seq: req.seq.wrapping_add(1),
            offset: req.offset,
            sent: 0,
        });
        Ok(())
    }

    /// Up to `budget` packets of the burst in progress.
    pub fn pump(&mut self, budget: usize) -> Vec<(Peer, MavMessage)> {
        let mut out = vec![];
        while out.len() < budget {
            let (Some(b), Some(s)) = (self.burst.as_mut(), self.session.as_mut()) else {
                self.burst = None;
                break;
            };
            let want = (MAX_DATA as u32).min(s.size.saturating_sub(b.offset)) as usize;
            let mut p = Payload {
                seq: b.seq,
                session: 0,
                opcode: op::ACK,
                req_opcode: op::BURST,
                burst_complete: false,
                offset: b.offset,
                data: vec![],
            };
            match read_at(&mut s.file, b.offset, want) {
                Ok(data) if !data.is_empty() => {
                    b.offset += data.len() as u32;
                    b.sent += data.len() as u32;
                    p.data = data;
                    p.burst_complete = b.offset >= s.size || b.sent >= BURST_BYTES;
                }
                Ok(_) => p = eof_in_burst(p),
                Err(e) => {
                    let req = Payload {
                        opcode: op::BURST,
                        seq: b.seq.wrapping_sub(1),
                        ..p
                    };
                    p = fs_nak(&req, e);
                    p.burst_complete = true;
                }
            }
            b.seq = b.seq.wrapping_add(1);
            let (peer, done) = (b.peer, p.burst_complete);
            out.push((peer, message(peer, &p)));
            if done {
                self.burst = None;
            }
        }
        out
    }

    /// A session is open (a client has not closed it yet).
    pub fn session_open(&self) -> bool {
        self.session.is_some()
    }
}

fn eof_in_burst(mut p: Payload) -> Payload {
    p.opcode = op::NAK;
    p.data = vec![Error::Eof as u8];
    p.burst_complete = true;
    p
}

fn open(log_dir: Option<&std::path::Path>, path: &str) -> Result<Session, FsError> {
    match fs::resolve(log_dir, path)? {
        Node::File(p) => open_file(p),
        _ => Err(FsError::Errno(fs::EISDIR)),
    }
}

fn open_file(p: PathBuf) -> Result<Session, FsError> {
    let file = std::fs::File::open(p)?;
    let size = file.metadata()?.len().min(u32::MAX as u64) as u32;
    Ok(Session { file, size })
}

fn read_at(f: &mut std::fs::File, ofs: u32, n: usize) -> Result<Vec<u8>, FsError> {
    f.seek(SeekFrom::Start(ofs as u64))?;
    let mut buf = vec![0u8; n];
    let mut got = 0;
    while got < n {
        match f.read(&mut buf[got..])? {
            0 => break,
            k => got += k,
        }
    }
    buf.truncate(got);
    Ok(buf)
}

/// The entries from index `offset` that fit, NUL-separated; EOF when `offset` is past them.
fn list(req: &Payload, entries: &[String]) -> Payload {
    let start = req.offset as usize;
    if start > 0 && start >= entries.len() {
        return nak(req, Error::Eof, None);
    }
    let mut data = vec![];
    for e in entries.iter().skip(start) {
        if data.len() + e.len() + 1 > MAX_DATA {
            break;
        }
        data.extend_from_slice(e.as_bytes());
        data.push(0);
    }
    ack(req, data)
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
