use super::*;
use std::path::PathBuf;

const PEER: Peer = Peer {
    link: 0,
    sysid: 245,
    compid: 190,
};
const SYSID: u8 = 1;

fn folder(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mpc-sitl-ftp-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("log/2026-12-17")).unwrap();
    let a: Vec<u8> = (0..1000u32).map(|i| (i % 251) as u8).collect();
    std::fs::write(d.join("log/2026-12-17/08_00_00.ulg"), a).unwrap();
    d
}

fn req(seq: u16, opcode: u8, session: u8, offset: u32, data: &[u8]) -> FILE_TRANSFER_PROTOCOL_DATA {
    let p = Payload {
        seq,
        session,
        opcode,
        offset,
        data: data.to_vec(),
        ..Default::default()
    };
    FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: SYSID,
        target_component: 1,
        payload: p.encode(),
    }
}

struct Client {
    srv: FtpServer,
    log: PathBuf,
    seq: u16,
}

impl Client {
    fn new(top: &std::path::Path) -> Self {
        Client {
            srv: FtpServer::default(),
            log: top.join("log"),
            seq: 0,
        }
    }

    /// Send a request with the next sequence number; the replies.
    fn send(&mut self, opcode: u8, session: u8, offset: u32, data: &[u8]) -> Vec<Payload> {
        self.seq += 1;
        self.resend(opcode, session, offset, data)
    }

    /// Send with the last sequence number again.
    fn resend(&mut self, opcode: u8, session: u8, offset: u32, data: &[u8]) -> Vec<Payload> {
        let m = req(self.seq, opcode, session, offset, data);
        let out = self.srv.on_request(PEER, &m, SYSID, Some(&self.log));
        out.into_iter()
            .map(|(p, m)| {
                assert_eq!(p, PEER);
                let MavMessage::FILE_TRANSFER_PROTOCOL(f) = m else {
                    panic!()
                };
                assert_eq!((f.target_system, f.target_component), (245, 190));
                Payload::parse(&f.payload).unwrap()
            })
            .collect()
    }

    fn one(&mut self, opcode: u8, session: u8, offset: u32, data: &[u8]) -> Payload {
        let mut r = self.send(opcode, session, offset, data);
        assert_eq!(r.len(), 1, "{r:?}");
        let r = r.remove(0);
        assert_eq!(r.seq, self.seq + 1, "a reply has the request's seq + 1");
        assert_eq!(r.req_opcode, opcode);
        r
    }
}

fn is_nak(p: &Payload, e: Error) -> bool {
    p.opcode == op::NAK && p.data[0] == e as u8
}

#[test]
fn list_pages_by_entry_index_until_eof_and_unknown_paths_are_not_found() {
    let top = folder("list");
    let mut c = Client::new(&top);
    let r = c.one(op::LIST, 0, 0, b"/\0");
    assert_eq!(
        (r.opcode, r.data.as_slice()),
        (op::ACK, &b"Dfs\0Dlog\0"[..])
    );
    let r = c.one(op::LIST, 0, 0, b"/fs/microsd/log/2026-12-17\0");
    assert_eq!(r.data, b"F08_00_00.ulg\t1000\0");
    assert!(is_nak(
        &c.one(op::LIST, 0, 1, b"/log/2026-12-17\0"),
        Error::Eof
    ));
    for bad in [&b"/log/../..\0"[..], b"/etc\0", b"/log/nope\0"] {
        assert!(is_nak(&c.one(op::LIST, 0, 0, bad), Error::FileNotFound));
    }
    std::fs::remove_dir_all(&top).unwrap();
}

#[test]
fn one_session_read_to_eof_terminate_and_reset() {
    let top = folder("read");
    let mut c = Client::new(&top);
    let path = b"/log/2026-12-17/08_00_00.ulg\0";
    assert!(is_nak(
        &c.one(op::READ, 0, 0, &[0; 239]),
        Error::InvalidSession
    ));
    let r = c.one(op::OPEN_RO, 0, 0, path);
    assert_eq!(
        (r.opcode, r.session, r.data.as_slice()),
        (op::ACK, 0, &1000u32.to_le_bytes()[..])
    );
    // The one session is taken; a missing file is not found.
    assert!(is_nak(
        &c.one(op::OPEN_RO, 0, 0, path),
        Error::NoSessionsAvailable
    ));
    let r = c.one(op::READ, 0, 990, &[0; 239]);
    assert_eq!(
        r.data,
        (990..1000u32).map(|i| (i % 251) as u8).collect::<Vec<_>>()
    );
    let r = c.one(op::READ, 0, 0, &[0; 100]);
    assert_eq!(r.data.len(), 100, "as many bytes as asked");
    assert!(is_nak(&c.one(op::READ, 0, 1000, &[0; 239]), Error::Eof));
    assert!(is_nak(
        &c.one(op::READ, 3, 0, &[0; 239]),
        Error::InvalidSession
    ));
    assert_eq!(c.one(op::TERMINATE, 0, 0, &[]).opcode, op::ACK);
    assert!(is_nak(
        &c.one(op::TERMINATE, 0, 0, &[]),
        Error::InvalidSession
    ));
    assert!(is_nak(
        &c.one(op::OPEN_RO, 0, 0, b"/log/x.ulg\0"),
        Error::FileNotFound
    ));
    // A session never closed is freed by ResetSessions.
    c.one(op::OPEN_RO, 0, 0, path);
    assert!(c.srv.session_open());
    assert_eq!(c.one(op::RESET, 0, 0, &[]).opcode, op::ACK);
    assert!(!c.srv.session_open());
    assert_eq!(c.one(op::OPEN_RO, 0, 0, path).opcode, op::ACK);
    std::fs::remove_dir_all(&top).unwrap();
}

#[test]
fn a_repeated_request_gets_the_same_reply_without_running_twice() {
    let top = folder("dup");
    let mut c = Client::new(&top);
    let path = b"/log/2026-12-17/08_00_00.ulg\0";
    let first = c.one(op::OPEN_RO, 0, 0, path);
    // The ACK was lost: the client sends the same request again; a second open would be
    // NoSessionsAvailable.
    let again = c.resend(op::OPEN_RO, 0, 0, path);
    assert_eq!(again, vec![first]);
    std::fs::remove_dir_all(&top).unwrap();
}

#[test]
fn burst_reads_the_file_in_numbered_packets_to_burst_complete() {
    let top = folder("burst");
    let mut c = Client::new(&top);
    c.one(op::OPEN_RO, 0, 0, b"/log/2026-12-17/08_00_00.ulg\0");
    let r = c.send(op::BURST, 0, 0, &[0; 239]);
    let seq0 = c.seq + 1;
    let mut bytes = vec![];
    for (k, p) in r.iter().enumerate() {
        assert_eq!((p.opcode, p.req_opcode), (op::ACK, op::BURST));
        assert_eq!(p.seq, seq0 + k as u16);
        assert_eq!(p.offset as usize, bytes.len());
        assert_eq!(p.burst_complete, k == r.len() - 1);
        bytes.extend_from_slice(&p.data);
    }
    assert_eq!(
        bytes,
        std::fs::read(top.join("log/2026-12-17/08_00_00.ulg")).unwrap()
    );
    assert!(c.srv.pump(10).is_empty(), "the burst is over");
    assert!(is_nak(
        &c.send(op::BURST, 0, 1000, &[0; 239])[0],
        Error::Eof
    ));
    std::fs::remove_dir_all(&top).unwrap();
}

#[test]
fn crc_writes_unknown_opcodes_bad_sizes_and_other_targets() {
    let top = folder("misc");
    let mut c = Client::new(&top);
    let r = c.one(op::CRC32, 0, 0, b"/log/2026-12-17/08_00_00.ulg\0");
    let want = fs::crc32(
        &std::fs::read(top.join("log/2026-12-17/08_00_00.ulg")).unwrap(),
        0,
    );
    assert_eq!(r.data, want.to_le_bytes());
    assert!(is_nak(
        &c.one(op::CRC32, 0, 0, b"/log/../x\0"),
        Error::FileNotFound
    ));
    assert_eq!(c.one(op::NONE, 0, 0, &[]).opcode, op::ACK);
    for write in 6..=13 {
        assert!(is_nak(
            &c.one(write, 0, 0, b"/log/new.ulg\0"),
            Error::UnknownCommand
        ));
    }
    assert!(is_nak(&c.one(77, 0, 0, &[]), Error::UnknownCommand));
    let mut m = req(50, op::LIST, 0, 0, b"/\0");
    m.payload[4] = 240;
    let out = c.srv.on_request(PEER, &m, SYSID, None);
    let MavMessage::FILE_TRANSFER_PROTOCOL(f) = &out[0].1 else {
        panic!()
    };
    assert_eq!(f.payload[12], Error::InvalidDataSize as u8);
    m.target_system = 0;
    assert!(
        c.srv.on_request(PEER, &m, SYSID, None).is_empty(),
        "only to our system id"
    );
    std::fs::remove_dir_all(&top).unwrap();
}

#[test]
fn random_requests_are_answered_in_protocol_terms_and_never_panic() {
    use rand::{Rng, SeedableRng};
    let top = folder("fuzz");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
    let mut srv = FtpServer::default();
    let log = top.join("log");
    let paths: [&[u8]; 5] = [
        b"/",
        b"/log/2026-12-17/08_00_00.ulg",
        b"/log/..",
        b"",
        b"\xff\xfe/x",
    ];
    for _ in 0..20_000 {
        let mut m = req(rng.gen(), rng.gen_range(0..20), rng.gen_range(0..3), 0, &[]);
        m.payload[8..12].copy_from_slice(&rng.gen_range(0u32..2000).to_le_bytes());
        if rng.gen_bool(0.5) {
            let p = paths[rng.gen_range(0..paths.len())];
            m.payload[12..12 + p.len()].copy_from_slice(p);
            m.payload[4] = p.len() as u8 + rng.gen_range(0..2);
        } else {
            m.payload[4] = rng.gen();
            rng.fill(&mut m.payload[12..]);
        }
        let seq = u16::from_le_bytes([m.payload[0], m.payload[1]]);
        let out = srv.on_request(PEER, &m, SYSID, Some(&log));
        assert!(!out.is_empty(), "every request is answered");
        let MavMessage::FILE_TRANSFER_PROTOCOL(f) = &out[0].1 else {
            panic!()
        };
        assert_eq!(
            u16::from_le_bytes([f.payload[0], f.payload[1]]),
            seq.wrapping_add(1)
        );
        assert!(matches!(f.payload[3], op::ACK | op::NAK));
        srv.pump(4);
    }
    std::fs::remove_dir_all(&top).unwrap();
}
