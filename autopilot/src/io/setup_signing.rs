//! SETUP_SIGNING's decision. MAVLink has no ACK for it, so a STATUSTEXT says what happened
//! (never the key). Pure: the shell stores the key file and applies the setup in between.
//!
//! A key is set for one named vehicle, never by broadcast (target system 0); while signing is on,
//! only a frame signed with the current key may change it; never while armed.

use crate::core::notice::{Notice, Severity};
use crate::io::signing::{Setup, Signing};
use mavlink::dialects::common::SETUP_SIGNING_DATA;

/// Whether `m` (its frame `signed` with the current key or not) may be applied to vehicle `sysid`;
/// the refusal as a notice for the ground station.
pub fn plan(
    m: &SETUP_SIGNING_DATA,
    sysid: u8,
    signing: &Signing,
    signed: bool,
    armed: bool,
) -> Result<Setup, Notice> {
    if m.target_system != sysid {
        return Err(Notice::new(
            Severity::Warning,
            "SETUP_SIGNING refused: target_system must be this vehicle",
        ));
    }
    signing
        .plan_setup(m.secret_key, m.initial_timestamp, signed, armed)
        .map_err(|e| Notice::new(Severity::Warning, e.to_string()))
}

/// The key file could not be written: nothing was applied.
pub fn not_stored(e: &dyn std::fmt::Display) -> Notice {
    Notice::new(Severity::Error, format!("SETUP_SIGNING not applied: {e}"))
}

/// After a setup was applied: signing `on` or off, the key `persisted` in a file or not.
pub fn applied(on: bool, persisted: bool) -> Notice {
    let note = if persisted {
        ""
    } else {
        " (not persisted: no parameter file)"
    };
    if on {
        Notice::new(
            Severity::Notice,
            format!("signing on: unsigned messages are refused{note}"),
        )
    } else {
        Notice::new(Severity::Notice, "signing off: every message is accepted")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::signing::Key;

    fn setup(target_system: u8, key: u8) -> SETUP_SIGNING_DATA {
        SETUP_SIGNING_DATA {
            initial_timestamp: 1000,
            target_system,
            target_component: 1,
            secret_key: [key; 32],
        }
    }

    #[test]
    fn who_may_set_the_key() {
        let off = Signing::new(None, 0);
        let on = Signing::new(Key::new([7; 32]), 0);
        // (signing, target, signed, armed) -> applied or the refusal's words.
        type Case<'a> = (&'a Signing, u8, bool, bool, Result<(), &'a str>);
        let cases: [Case; 5] = [
            (&off, 1, false, false, Ok(())),
            (&off, 0, false, false, Err("target_system")),
            (&off, 1, false, true, Err("disarm")),
            (&on, 1, false, false, Err("signed with the current key")),
            (&on, 1, true, false, Ok(())),
        ];
        for (s, target, signed, armed, want) in cases {
            let r = plan(&setup(target, 9), 1, s, signed, armed);
            match (r, want) {
                (Ok(p), Ok(())) => assert_eq!(p.key, Key::new([9; 32])),
                (Err(n), Err(words)) => {
                    assert!(n.text.contains(words), "{}", n.text);
                    assert_eq!(n.severity, Severity::Warning);
                }
                (r, want) => panic!("{target} {signed} {armed}: {r:?}, want {want:?}"),
            }
        }
        // An all-zero key turns signing off.
        assert_eq!(plan(&setup(1, 0), 1, &on, true, false).unwrap().key, None);
    }

    #[test]
    fn texts_say_what_happened() {
        assert!(applied(true, true).text.ends_with("refused"));
        assert!(applied(true, false).text.contains("not persisted"));
        assert!(applied(false, true).text.starts_with("signing off"));
        assert_eq!(not_stored(&"disk full").severity, Severity::Error);
    }
}
