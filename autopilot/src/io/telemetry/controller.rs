//! Controller internals as NAMED_VALUE_FLOAT: one message per value, sent together.
//!
//! | name | meaning |
//! |---|---|
//! | `MPC_MASS` | estimated extra mass, kg (NaN until the observer has data) |
//! | `MPC_DZ` | the same as a vertical disturbance force, N (negative: pulls down) |
//! | `MPC_SOLVUS` | duration of the last cascade step, µs (measured around the call) |
//! | `MPC_CTRL` | active controller: 0 linear cascade, 1 nonlinear MPC |
//! | `MPC_SOFT` | softened constraints in the last step |
//! | `MPC_FALLBK` | control steps that used the fallback since start |

use super::Snapshot;
use crate::io::wire::char_array;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "NAMED_VALUE_FLOAT";

/// The values, in order.
pub fn values(s: &Snapshot) -> [(&'static str, f32); 6] {
    let c = &s.control;
    let mass = c.extra_mass_kg.map(|m| m as f32).unwrap_or(f32::NAN);
    [
        ("MPC_MASS", mass),
        ("MPC_DZ", -mass * 9.81),
        ("MPC_SOLVUS", c.solve_us as f32),
        ("MPC_CTRL", c.active as f32),
        ("MPC_SOFT", c.softened as f32),
        ("MPC_FALLBK", c.fallbacks as f32),
    ]
}

/// All of them, in order (the stream table's `Encode::Many`).
pub fn encode_all(s: &Snapshot) -> Vec<MavMessage> {
    values(s)
        .iter()
        .map(|(n, v)| {
            MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
                time_boot_ms: s.time_boot_ms(),
                value: *v,
                name: char_array(n),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn names_fit_named_value_float() {
        // NAMED_VALUE_FLOAT.name holds 10 characters; a longer name would arrive truncated.
        let s = super::super::Snapshot::example(None);
        for (n, _) in super::values(&s) {
            assert!(n.len() <= 10, "{n}");
        }
    }
}
