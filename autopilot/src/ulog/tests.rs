use super::*;

const POS: Format = Format {
    name: "vehicle_local_position",
    fields: &[
        scalar(Ty::U64, "timestamp"),
        array(Ty::F32, 3, "xyz"),
        scalar(Ty::Bool, "xy_valid"),
    ],
};

/// (type, payload) of each message after the 16-byte header.
fn messages(b: &[u8]) -> Vec<(u8, Vec<u8>)> {
    let mut out = vec![];
    let mut i = 16;
    while i < b.len() {
        let n = u16::from_le_bytes([b[i], b[i + 1]]) as usize;
        out.push((b[i + 2], b[i + 3..i + 3 + n].to_vec()));
        i += 3 + n;
    }
    assert_eq!(i, b.len(), "a message runs past the end");
    out
}

#[test]
fn header_then_flag_bits_then_definitions() {
    let mut e = Encoder::new(1_234_567);
    e.info_str("sys_name", "mpc-sitl");
    e.info_u32("ver_sw_release", 0x010f_00ff);
    e.param_f32("MPC_TS", 0.1);
    e.param_i32("SDLOG_MODE", 0);
    e.format(&POS);
    let b = e.take();
    assert_eq!(&b[..7], b"ULog\x01\x12\x35");
    assert_eq!(b[7], 1, "format version 1");
    assert_eq!(u64::from_le_bytes(b[8..16].try_into().unwrap()), 1_234_567);
    let m = messages(&b);
    let types: Vec<u8> = m.iter().map(|(t, _)| *t).collect();
    assert_eq!(types, b"BIIPPF");
    assert_eq!(
        m[0].1,
        vec![0u8; 40],
        "flag bits: no flags, no appended data"
    );
    let info = &m[1].1;
    assert_eq!(info[0] as usize, "char[8] sys_name".len());
    assert_eq!(&info[1..17], b"char[8] sys_name");
    assert_eq!(&info[17..], b"mpc-sitl");
    assert_eq!(&m[2].1[1..], b"uint32_t ver_sw_release\xff\x00\x0f\x01");
    let p = &m[3].1;
    assert_eq!(&p[1..1 + p[0] as usize], b"float MPC_TS");
    assert_eq!(&p[1 + p[0] as usize..], 0.1f32.to_le_bytes());
    assert_eq!(&m[4].1[1..], b"int32_t SDLOG_MODE\0\0\0\0");
    assert_eq!(
        m[5].1,
        b"vehicle_local_position:uint64_t timestamp;float[3] xyz;bool xy_valid;"
    );
    assert_eq!(POS.size(), 8 + 12 + 1);
}

#[test]
fn samples_are_packed_after_their_subscription_and_checked_against_the_format() {
    let mut e = Encoder::new(0);
    e.format(&POS);
    let id = e.subscribe(&POS);
    let r = Record::new(20_000).f32s(&[1.0, 2.0, -3.0]).bool(true);
    e.data(id, &r).unwrap();
    assert_eq!(
        e.data(id, &Record::new(1).f32(1.0)),
        Err(UlogError::SampleSize {
            topic: "vehicle_local_position",
            got: 12,
            want: 21
        })
    );
    assert_eq!(e.data(7, &r), Err(UlogError::UnknownId(7)));
    let m = messages(&e.take());
    assert_eq!(
        m.len(),
        4,
        "B, F, A, one D: the refused samples wrote nothing"
    );
    assert_eq!(m[2].0, b'A');
    assert_eq!(m[2].1, b"\0\0\0vehicle_local_position");
    let (t, d) = &m[3];
    assert_eq!(*t, b'D');
    assert_eq!(&d[..2], &[0, 0], "message id 0");
    assert_eq!(u64::from_le_bytes(d[2..10].try_into().unwrap()), 20_000);
    assert_eq!(f32::from_le_bytes(d[18..22].try_into().unwrap()), -3.0);
    assert_eq!(d[22], 1);
}

#[test]
fn logged_texts_carry_an_ascii_level_and_vehicle_time_and_sync_its_magic() {
    let mut e = Encoder::new(0);
    let _ = e.take();
    e.logging(Level(4), 5_000_000, "geofence breached");
    e.logging(Level(9), 1, "clamped to debug");
    e.sync();
    let b = e.take();
    // No header in a later chunk: messages only.
    let mut with_header = vec![0u8; 16];
    with_header.extend_from_slice(&b);
    let m = messages(&with_header);
    assert_eq!(m[0].0, b'L');
    assert_eq!(m[0].1[0], b'4');
    assert_eq!(
        u64::from_le_bytes(m[0].1[1..9].try_into().unwrap()),
        5_000_000
    );
    assert_eq!(&m[0].1[9..], b"geofence breached");
    assert_eq!(m[1].1[0], b'7');
    assert_eq!(m[2], (b'S', SYNC_MAGIC.to_vec()));
    assert_eq!(e.pending(), 0);
}
