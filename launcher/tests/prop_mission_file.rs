//! Property tests of the mission-file parser (`mission_file.rs`: QGC `.plan` JSON and WPL 110):
//! random items written in either format read back as the same items; random edits of valid
//! files and random bytes never panic the parser, and whatever it accepts has coordinates in
//! range and a frame and command that were written as whole numbers in range.
//!
//! Longer on demand: `PROP_CASES=100000 cargo test -p mpc-sitl --test prop_mission_file --release`.

use mpc_sitl::mission_file::{parse, MissionItem, FRAME_MISSION};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use sitl_harness::garbage::for_cases;

fn random_item(r: &mut ChaCha8Rng) -> MissionItem {
    let frame = [FRAME_MISSION, 0, 3, 6, 10, 11][r.gen_range(0..6)];
    let global = frame != FRAME_MISSION;
    let p = |r: &mut ChaCha8Rng| match r.gen_range(0..4) {
        0 => f32::NAN,
        1 => 0.0,
        _ => r.gen_range(-1e4..1e4),
    };
    MissionItem {
        frame,
        command: [16, 20, 21, 22, 178, 0, 65535][r.gen_range(0..7)],
        autocontinue: r.gen(),
        params: [p(r), p(r), p(r), p(r)],
        x: if global {
            r.gen_range(-900_000_000..=900_000_000)
        } else {
            0
        },
        y: if global {
            r.gen_range(-1_800_000_000..=1_800_000_000)
        } else {
            0
        },
        z: r.gen_range(-100.0..1e4),
    }
}

fn wpl(items: &[MissionItem]) -> String {
    let mut s = String::from("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t46.5\t6.5\t400\t1\n");
    for (i, it) in items.iter().enumerate() {
        let f = |v: f32| {
            if v.is_nan() {
                "nan".to_string()
            } else {
                format!("{}", v as f64)
            }
        };
        s += &format!(
            "{}\t0\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\n",
            i + 1,
            it.frame,
            it.command,
            f(it.params[0]),
            f(it.params[1]),
            f(it.params[2]),
            f(it.params[3]),
            it.x as f64 * 1e-7,
            it.y as f64 * 1e-7,
            it.z as f64,
            it.autocontinue as u8
        );
    }
    s
}

fn plan(items: &[MissionItem]) -> String {
    let num = |v: f32| {
        if v.is_nan() {
            json!(null)
        } else {
            json!(v as f64)
        }
    };
    let list: Vec<_> = items
        .iter()
        .map(|it| {
            json!({
                "type": "SimpleItem",
                "frame": it.frame,
                "command": it.command,
                "autoContinue": it.autocontinue,
                "params": [num(it.params[0]), num(it.params[1]), num(it.params[2]),
                    num(it.params[3]), it.x as f64 * 1e-7, it.y as f64 * 1e-7, it.z as f64],
            })
        })
        .collect();
    json!({"fileType": "Plan", "version": 1, "mission": {"items": list}}).to_string()
}

fn same(a: &MissionItem, b: &MissionItem) -> bool {
    let bits = |p: &[f32; 4]| p.map(|v| if v.is_nan() { u32::MAX } else { v.to_bits() });
    a.frame == b.frame
        && a.command == b.command
        && a.autocontinue == b.autocontinue
        && bits(&a.params) == bits(&b.params)
        && a.x == b.x
        && a.y == b.y
        && a.z.to_bits() == b.z.to_bits()
}

#[test]
fn items_written_in_either_format_read_back_the_same() {
    for_cases("mission file round trip", 300, |r, _| {
        let items: Vec<MissionItem> = (0..r.gen_range(0..8)).map(|_| random_item(r)).collect();
        for text in [wpl(&items), plan(&items)] {
            let back = parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
            assert_eq!(back.len(), items.len());
            for (a, b) in items.iter().zip(&back) {
                assert!(same(a, b), "{a:?}\n{b:?}\n{text}");
            }
        }
    });
}

/// One random edit: delete, insert, duplicate a line, or replace a number by a hostile one.
fn mutate(r: &mut ChaCha8Rng, text: &str) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    if chars.is_empty() {
        return String::new();
    }
    let at = r.gen_range(0..chars.len());
    match r.gen_range(0..5) {
        0 => {
            chars.remove(at);
        }
        1 => {
            let pool: Vec<char> = " \t\n-+.0123456789eEnaNif{}[]\",:\u{0}\u{fffd}"
                .chars()
                .collect();
            chars.insert(at, pool[r.gen_range(0..pool.len())]);
        }
        2 => {
            let lines: Vec<&str> = text.lines().collect();
            let k = r.gen_range(0..lines.len().max(1));
            let mut out: Vec<&str> = lines.clone();
            if let Some(l) = lines.get(k) {
                out.insert(k, l);
            }
            return out.join("\n");
        }
        _ => {
            // Replace the number under `at` (if any) with a hostile one.
            let is_num = |c: char| c.is_ascii_digit() || c == '.' || c == '-' || c == 'e';
            let (mut s, mut e) = (at, at);
            while s > 0 && is_num(chars[s - 1]) {
                s -= 1;
            }
            while e < chars.len() && is_num(chars[e]) {
                e += 1;
            }
            let hostile = [
                "NaN",
                "inf",
                "-inf",
                "1e999",
                "-0",
                "300",
                "-1",
                "3.7",
                "70000",
                "1e10",
                "4294967296",
                "null",
                "\"16\"",
                "true",
            ];
            let h: Vec<char> = hostile[r.gen_range(0..hostile.len())].chars().collect();
            chars.splice(s..e, h);
        }
    }
    chars.into_iter().collect()
}

#[test]
fn edited_and_random_files_never_panic_and_accepted_items_are_in_range() {
    for_cases("mission file mutations", 500, |r, _| {
        let items: Vec<MissionItem> = (0..r.gen_range(1..5)).map(|_| random_item(r)).collect();
        let mut text = if r.gen() { wpl(&items) } else { plan(&items) };
        for _ in 0..r.gen_range(1..6) {
            text = mutate(r, &text);
        }
        if r.gen_bool(0.1) {
            let bytes: Vec<u8> = (0..r.gen_range(0..200)).map(|_| r.gen()).collect();
            text = String::from_utf8_lossy(&bytes).into_owned();
        }
        if let Ok(items) = parse(&text) {
            for it in &items {
                if it.frame != FRAME_MISSION {
                    assert!(
                        it.x.unsigned_abs() <= 1_800_000_000
                            && it.y.unsigned_abs() <= 1_800_000_000
                    );
                }
            }
        }
    });
}

#[test]
fn a_frame_or_command_that_is_not_a_whole_number_in_range_is_refused() {
    let line = |frame: &str, command: &str| {
        format!("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t46.5\t6.5\t400\t1\n1\t0\t{frame}\t{command}\t0\t0\t0\t0\t46.5\t6.5\t10\t1\n")
    };
    for (frame, command) in [
        ("300", "16"),
        ("-1", "16"),
        ("3.7", "16"),
        ("nan", "16"),
        ("3", "70000"),
        ("3", "-16"),
        ("3", "16.5"),
        ("3", "inf"),
    ] {
        assert!(
            parse(&line(frame, command)).is_err(),
            "frame {frame} command {command} accepted"
        );
    }
    assert!(parse(&line("3", "16")).is_ok());
}
