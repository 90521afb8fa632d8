use super::*;
use std::path::PathBuf;

const PEER: Peer = Peer {
    link: 1,
    sysid: 255,
    compid: 190,
};

/// A log folder with two logs: 200 bytes (0, 1, 2, ...) and 90 bytes.
fn folder(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mpc-sitl-logproto-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("2026-12-17")).unwrap();
    let a: Vec<u8> = (0..200u32).map(|i| i as u8).collect();
    std::fs::write(d.join("2026-12-17/08_00_00.ulg"), a).unwrap();
    std::fs::write(d.join("2026-12-17/09_00_00.ulg"), [9u8; 90]).unwrap();
    std::fs::write(d.join("2026-12-17/notes.txt"), b"not a log").unwrap();
    d
}

fn sent(out: &[Out]) -> Vec<MavMessage> {
    out.iter()
        .filter_map(|o| match o {
            Out::Send(p, m) => {
                assert_eq!(*p, PEER);
                Some(m.clone())
            }
            Out::Text(_) => None,
        })
        .collect()
}

fn list(start: u16, end: u16) -> MavMessage {
    MavMessage::LOG_REQUEST_LIST(LOG_REQUEST_LIST_DATA {
        start,
        end,
        ..Default::default()
    })
}

fn data(id: u16, ofs: u32, count: u32) -> MavMessage {
    MavMessage::LOG_REQUEST_DATA(LOG_REQUEST_DATA_DATA {
        ofs,
        count,
        id,
        ..Default::default()
    })
}

fn entries(m: &[MavMessage]) -> Vec<(u16, u16, u16, u32)> {
    m.iter()
        .map(|m| match m {
            MavMessage::LOG_ENTRY(e) => (e.id, e.num_logs, e.last_log_num, e.size),
            _ => panic!("not LOG_ENTRY: {m:?}"),
        })
        .collect()
}

fn chunks(m: &[MavMessage]) -> Vec<(u32, u8)> {
    m.iter()
        .map(|m| match m {
            MavMessage::LOG_DATA(d) => (d.ofs, d.count),
            _ => panic!("not LOG_DATA: {m:?}"),
        })
        .collect()
}

#[test]
fn list_all_a_range_past_the_end_and_no_logs_as_px4() {
    let d = folder("list");
    let mut p = LogProtocol::default();
    let out = p
        .on_message(PEER, &list(0, 0xffff), Some(&d), None)
        .unwrap();
    assert_eq!(entries(&sent(&out)), [(0, 2, 1, 200), (1, 2, 1, 90)]);
    // Start past the end: clamped to the last log.
    let out = p.on_message(PEER, &list(5, 9), Some(&d), None).unwrap();
    assert_eq!(entries(&sent(&out)), [(1, 2, 1, 90)]);
    let empty = d.join("none");
    let out = p
        .on_message(PEER, &list(0, 0xffff), Some(&empty), None)
        .unwrap();
    assert_eq!(entries(&sent(&out)), [(0, 0, 0, 0)]);
    assert!(p
        .on_message(PEER, &MavMessage::PING(Default::default()), Some(&d), None)
        .is_none());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn data_in_90_byte_pieces_to_the_end_and_one_empty_piece_past_it() {
    let d = folder("data");
    let mut p = LogProtocol::default();
    // Before any list: ignored, with a text.
    let out = p
        .on_message(PEER, &data(0, 0, 500), Some(&d), None)
        .unwrap();
    assert!(sent(&out).is_empty() && matches!(out[0], Out::Text(_)));
    p.on_message(PEER, &list(0, 0xffff), Some(&d), None);
    let out = p
        .on_message(PEER, &data(0, 0, 0xffff_ffff), Some(&d), None)
        .unwrap();
    let m = sent(&out);
    assert_eq!(chunks(&m), [(0, 90), (90, 90), (180, 20)]);
    let MavMessage::LOG_DATA(last) = &m[2] else {
        unreachable!()
    };
    assert_eq!(
        &last.data[..20],
        &(180..200u32).map(|i| i as u8).collect::<Vec<_>>()[..]
    );
    // A window inside the file, as MAVSDK asks for chunks.
    let out = p
        .on_message(PEER, &data(0, 45, 100), Some(&d), None)
        .unwrap();
    assert_eq!(chunks(&sent(&out)), [(45, 90), (135, 10)]);
    // Exactly 90 bytes: one full piece, then nothing more.
    let out = p
        .on_message(PEER, &data(1, 0, 1000), Some(&d), None)
        .unwrap();
    assert_eq!(chunks(&sent(&out)), [(0, 90)]);
    // Past the end, or count 0: one LOG_DATA with count 0.
    let out = p
        .on_message(PEER, &data(0, 5000, 90), Some(&d), None)
        .unwrap();
    assert_eq!(chunks(&sent(&out)), [(5000, 0)]);
    let out = p.on_message(PEER, &data(0, 0, 0), Some(&d), None).unwrap();
    assert_eq!(chunks(&sent(&out)), [(0, 0)]);
    // A wrong id: ignored, with a text.
    let out = p.on_message(PEER, &data(7, 0, 90), Some(&d), None).unwrap();
    assert!(sent(&out).is_empty() && matches!(out[0], Out::Text(_)));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn pump_paces_a_transfer_and_end_stops_it() {
    let d = folder("pump");
    let mut p = LogProtocol::default();
    p.on_message(PEER, &list(0, 0xffff), Some(&d), None);
    p.on_message(PEER, &data(0, 0, 200), Some(&d), None);
    // on_message sent it (small: within one burst); paced from here.
    p.sending = Some(Sending {
        peer: PEER,
        id: 0,
        ofs: 0,
        remaining: 200,
        sent_any: false,
    });
    assert_eq!(chunks(&sent(&p.pump(1))), [(0, 90)]);
    assert!(p.busy());
    let end = MavMessage::LOG_REQUEST_END(Default::default());
    p.on_message(PEER, &end, Some(&d), None);
    assert!(!p.busy());
    assert!(p.pump(10).is_empty());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn erase_deletes_the_logs_only_and_keeps_the_one_being_written() {
    let d = folder("erase");
    let mut p = LogProtocol::default();
    let current = d.join("2026-12-17/09_00_00.ulg");
    let erase = MavMessage::LOG_ERASE(Default::default());
    let out = p
        .on_message(PEER, &erase, Some(&d), Some(&current))
        .unwrap();
    assert!(matches!(&out[0], Out::Text(n) if n.text.contains("1 logs erased")));
    assert_eq!(file::scan(&d).len(), 1);
    assert!(current.exists());
    assert!(
        d.join("2026-12-17/notes.txt").exists(),
        "not a log: not ours to delete"
    );
    p.on_message(PEER, &erase, Some(&d), None);
    assert!(file::scan(&d).is_empty());
    std::fs::remove_dir_all(&d).unwrap();
}
