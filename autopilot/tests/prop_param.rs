//! Property tests of the parameter protocol (`io/param_protocol.rs`): random sequences of
//! PARAM_SET / PARAM_REQUEST_READ / PARAM_REQUEST_LIST (valid, boundary, just outside, NaN, ±inf,
//! random bits, both integer encodings, armed or not, real and junk names) never panic, every
//! stored value stays finite, whole where it must be and inside its declared range, a set
//! parameter is always answered with the value in effect, setup-only parameters never change
//! while armed, and only a change is reported as one (to be persisted).
//!
//! Longer on demand: `PROP_CASES=100000 cargo test -p autopilot --test prop_param --release`.

use autopilot::io::param_protocol::{on_message, Out};
use autopilot::params::defs::DEFS;
use autopilot::params::{Mutability, ParamKind, ParamTable};
use mavlink::dialects::common::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use sitl_harness::garbage::{for_cases, invalid_param_value, wild_f32};

fn name16(s: &str) -> mavlink::types::CharArray<16> {
    let mut b = [0u8; 16];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    mavlink::types::CharArray::new(b)
}

fn text(a: &mavlink::types::CharArray<16>) -> String {
    let b: &[u8; 16] = a;
    let end = b.iter().position(|&c| c == 0).unwrap_or(16);
    String::from_utf8_lossy(&b[..end]).into_owned()
}

/// A value for parameter `i` on the wire: in range, on a bound, just outside, or hostile.
fn wire_value(r: &mut ChaCha8Rng, i: usize) -> f32 {
    let d = &DEFS[i];
    let v = match r.gen_range(0..7) {
        0 => d.min,
        1 => d.max,
        2 => d.min - 1.0,
        3 => d.max + 1.0,
        4 => return invalid_param_value(r),
        5 => return wild_f32(r),
        _ => r.gen_range(d.min..=d.max),
    };
    match d.kind {
        ParamKind::Real => v as f32,
        // Integers travel bytewise (MAVSDK) or C-cast (plain pymavlink).
        ParamKind::Int if r.gen() => f32::from_bits(v.round() as i32 as u32),
        ParamKind::Int => v.round() as f32,
    }
}

fn random_message(r: &mut ChaCha8Rng) -> MavMessage {
    let i = r.gen_range(0..DEFS.len());
    let name = match r.gen_range(0..10) {
        0 => "NOT_A_PARAM".to_string(),
        1 => String::new(),
        2 => format!("{}X", DEFS[i].name),
        _ => DEFS[i].name.to_string(),
    };
    match r.gen_range(0..10) {
        0 => MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA::default()),
        1 | 2 => MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: if r.gen() {
                -1
            } else {
                r.gen_range(-2..DEFS.len() as i16 + 3)
            },
            target_system: 1,
            target_component: 1,
            param_id: name16(&name),
        }),
        _ => MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: wire_value(r, i),
            target_system: 1,
            target_component: 1,
            param_id: name16(&name),
            param_type: [
                MavParamType::MAV_PARAM_TYPE_REAL32,
                MavParamType::MAV_PARAM_TYPE_INT32,
                MavParamType::MAV_PARAM_TYPE_UINT8,
            ][r.gen_range(0..3)],
        }),
    }
}

/// A PARAM_VALUE's float as the number it stands for (bytewise or C-cast integers).
fn echoes(kind: ParamKind, wire: f32, stored: f64) -> bool {
    match kind {
        ParamKind::Real => wire.to_bits() == (stored as f32).to_bits(),
        ParamKind::Int => wire.to_bits() as i32 as f64 == stored || wire as f64 == stored,
    }
}

fn values(t: &ParamTable) -> Vec<f64> {
    (0..t.len()).map(|i| t.at(i).unwrap().1).collect()
}

#[test]
fn random_parameter_traffic_keeps_every_value_valid_and_answers_with_the_value_in_effect() {
    for_cases("param protocol", 1000, |r, _| {
        let mut t = ParamTable::new();
        for _ in 0..40 {
            let armed = r.gen_bool(0.3);
            let msg = random_message(r);
            let before = values(&t);
            let out = on_message(&mut t, armed, &msg).expect("a parameter message");
            let after = values(&t);
            for (i, d) in DEFS.iter().enumerate() {
                let v = after[i];
                assert!(
                    v.is_finite() && v >= d.min && v <= d.max,
                    "{} = {v}",
                    d.name
                );
                assert!(
                    d.kind == ParamKind::Real || v.fract() == 0.0,
                    "{} = {v}",
                    d.name
                );
                if armed && d.mutability == Mutability::SetupOnly {
                    assert_eq!(v, before[i], "{} changed while armed", d.name);
                }
            }
            if after != before {
                assert!(out.contains(&Out::Changed), "a change is persisted");
            }
            // Every PARAM_VALUE carries the value in effect for its index and name.
            for o in &out {
                if let Out::Reply(MavMessage::PARAM_VALUE(p)) = o {
                    let i = p.param_index as usize;
                    assert_eq!(text(&p.param_id), DEFS[i].name);
                    assert_eq!(p.param_count as usize, DEFS.len());
                    assert!(
                        echoes(DEFS[i].kind, p.param_value, after[i]),
                        "{}: echo {} for {}",
                        DEFS[i].name,
                        p.param_value,
                        after[i]
                    );
                }
            }
            let replies = out.iter().filter(|o| matches!(o, Out::Reply(_))).count();
            match &msg {
                MavMessage::PARAM_SET(s) => {
                    let name = text(&s.param_id);
                    match ParamTable::index_of(&name) {
                        // A known parameter is always answered (PARAM_VALUE, or PARAM_ERROR).
                        Some(_) => assert!(replies >= 1, "PARAM_SET {name} unanswered"),
                        None => assert_eq!(after, before, "unknown {name:?} changed something"),
                    }
                }
                MavMessage::PARAM_REQUEST_LIST(_) => assert_eq!(replies, DEFS.len()),
                MavMessage::PARAM_REQUEST_READ(m)
                    if (0..DEFS.len() as i16).contains(&m.param_index) =>
                {
                    assert!(out.iter().any(|o| matches!(o,
                        Out::Reply(MavMessage::PARAM_VALUE(p)) if p.param_index == m.param_index as u16)));
                }
                _ => {}
            }
        }
    });
}
