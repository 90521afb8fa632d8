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

/// The names, in order. NAMED_VALUE_FLOAT names are at most 10 characters on the wire.
pub const NAMES: [&str; 6] = [
    "MPC_MASS",
    "MPC_DZ",
    "MPC_SOLVUS",
    "MPC_CTRL",
    "MPC_SOFT",
    "MPC_FALLBK",
];

/// The values, in the order of [`NAMES`].
pub fn values(s: &Snapshot) -> [(&'static str, f32); 6] {
    let c = &s.control;
    let mass = c.extra_mass_kg.map(|m| m as f32).unwrap_or(f32::NAN);
    let v = [
        mass,
        -mass * 9.81,
        c.solve_us as f32,
        c.active as f32,
        c.softened as f32,
        c.fallbacks as f32,
    ];
    std::array::from_fn(|i| (NAMES[i], v[i]))
}

#[cfg(test)]
mod tests {
    #[test]
    fn names_fit_the_10_character_field() {
        for name in super::NAMES {
            assert!(name.len() <= 10, "{name} would be cut on the wire");
        }
    }
}

/// All of them.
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

/// The first (the shell sends the rest with it; the rate table holds one entry for the group).
pub fn encode_first(s: &Snapshot) -> Option<MavMessage> {
    encode_all(s).into_iter().next()
}
