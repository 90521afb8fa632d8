//! Missions: typed items, validation, the store, and the executor that turns them into the
//! tracked path.

pub mod exec;
pub mod item;

use crate::core::geo::{GeoPoint, LocalOrigin};
pub use item::{ItemError, MissionItem, RawItem};

/// Limits a mission is validated against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidationLimits {
    /// Maximum horizontal distance of any item from home, m.
    pub max_dist_m: f64,
    /// Maximum altitude above home, m.
    pub max_alt_m: f64,
}

/// Check every item (and the whole list) before anything is stored.
pub fn validate(
    raw: &[RawItem],
    home: Option<&GeoPoint>,
    lim: &ValidationLimits,
) -> Result<Vec<MissionItem>, ItemError> {
    let mut items = Vec::with_capacity(raw.len());
    for (i, r) in raw.iter().enumerate() {
        if r.seq as usize != i {
            return Err(ItemError::InvalidSequence {
                seq: r.seq,
                why: format!("expected seq {i}"),
            });
        }
        items.push(validate_one(r, home, lim)?);
    }
    for (i, it) in items.iter().enumerate() {
        if let MissionItem::Jump { target_seq, .. } = it {
            if *target_seq as usize >= items.len() || *target_seq as usize == i {
                return Err(ItemError::InvalidSequence {
                    seq: i as u16,
                    why: format!("jump target {target_seq} outside the mission"),
                });
            }
        }
    }
    Ok(items)
}

/// Check one item (as soon as it arrives during an upload).
pub fn validate_one(
    r: &RawItem,
    home: Option<&GeoPoint>,
    lim: &ValidationLimits,
) -> Result<MissionItem, ItemError> {
    let it = r.to_item()?;
    if let Some(pos) = it.position() {
        let rel_alt = match (pos.alt_ref, home) {
            (item::AltRef::RelHome, _) => Some(pos.alt_m),
            (item::AltRef::Amsl, Some(h)) => Some(pos.alt_m - h.alt_amsl_m),
            (item::AltRef::Amsl, None) => None,
        };
        if let Some(a) = rel_alt {
            if a > lim.max_alt_m || a < -lim.max_alt_m {
                return Err(ItemError::InvalidParam {
                    seq: r.seq,
                    index: 7,
                    why: format!("altitude {a:.1} m above home outside +-{} m", lim.max_alt_m),
                });
            }
        }
        if let Some(h) = home {
            let enu = LocalOrigin(*h).to_enu(&pos.to_geo(h));
            let d = (enu.x * enu.x + enu.y * enu.y).sqrt();
            if d > lim.max_dist_m {
                return Err(ItemError::InvalidParam {
                    seq: r.seq,
                    index: 5,
                    why: format!("{d:.0} m from home, more than {} m", lim.max_dist_m),
                });
            }
        }
    }
    Ok(it)
}

/// The stored mission: raw items for download, typed items for flying, and an id that changes
/// with every accepted upload or clear (MISSION_CURRENT.mission_id).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MissionStore {
    raw: Vec<RawItem>,
    items: Vec<MissionItem>,
    id: u32,
}

impl MissionStore {
    /// Replace the mission with a validated one.
    pub fn replace(&mut self, raw: Vec<RawItem>, items: Vec<MissionItem>) {
        debug_assert_eq!(raw.len(), items.len());
        self.raw = raw;
        self.items = items;
        self.id = self.id.wrapping_add(1).max(1);
    }

    /// Remove every item.
    pub fn clear(&mut self) {
        self.replace(vec![], vec![]);
    }

    /// Items as uploaded.
    pub fn raw(&self) -> &[RawItem] {
        &self.raw
    }

    /// Typed items.
    pub fn items(&self) -> &[MissionItem] {
        &self.items
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// No mission.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Changes with every upload / clear.
    pub fn id(&self) -> u32 {
        self.id
    }
}

#[cfg(test)]
mod tests {
    use super::item::{cmd, frame};
    use super::*;

    fn home() -> GeoPoint {
        GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_amsl_m: 488.0,
        }
    }

    fn wp(seq: u16, dlat: f64, alt: f32) -> RawItem {
        RawItem {
            seq,
            frame: frame::GLOBAL_RELATIVE_ALT_INT,
            command: cmd::WAYPOINT,
            current: (seq == 0) as u8,
            autocontinue: 1,
            params: [0.0, 1.0, 0.0, f32::NAN],
            x: ((47.397742 + dlat) * 1e7) as i32,
            y: (8.545594 * 1e7) as i32,
            z: alt,
        }
    }

    const LIM: ValidationLimits = ValidationLimits {
        max_dist_m: 2000.0,
        max_alt_m: 120.0,
    };

    #[test]
    fn accepts_a_plain_mission_in_frames_3_and_6() {
        let mut items = vec![wp(0, 0.0001, 10.0), wp(1, 0.0002, 10.0)];
        items[1].frame = frame::GLOBAL_RELATIVE_ALT;
        let typed = validate(&items, Some(&home()), &LIM).unwrap();
        assert_eq!(typed.len(), 2);
    }

    #[test]
    fn refusals_name_the_reason() {
        type Row = (&'static str, RawItem, fn(&ItemError) -> bool);
        let table: Vec<Row> = vec![
            (
                "latitude out of range",
                RawItem {
                    x: 910_000_000,
                    ..wp(0, 0.0, 10.0)
                },
                |e| matches!(e, ItemError::InvalidParam { index: 5, .. }),
            ),
            ("NaN altitude", wp(0, 0.0, f32::NAN), |e| {
                matches!(e, ItemError::InvalidParam { index: 7, .. })
            }),
            ("too high", wp(0, 0.0, 1000.0), |e| {
                matches!(e, ItemError::InvalidParam { index: 7, .. })
            }),
            ("too far", wp(0, 0.1, 10.0), |e| {
                matches!(e, ItemError::InvalidParam { index: 5, .. })
            }),
            (
                "local frame",
                RawItem {
                    frame: 1,
                    ..wp(0, 0.0, 10.0)
                },
                |e| matches!(e, ItemError::UnsupportedFrame { .. }),
            ),
            (
                "unknown command",
                RawItem {
                    command: 31000,
                    ..wp(0, 0.0, 10.0)
                },
                |e| matches!(e, ItemError::UnsupportedCommand { .. }),
            ),
            (
                "negative hold",
                RawItem {
                    params: [-1.0, 1.0, 0.0, 0.0],
                    ..wp(0, 0.0, 10.0)
                },
                |e| matches!(e, ItemError::InvalidParam { index: 1, .. }),
            ),
            ("bad seq", wp(3, 0.0, 10.0), |e| {
                matches!(e, ItemError::InvalidSequence { .. })
            }),
        ];
        for (what, item, check) in table {
            let err = validate(&[item], Some(&home()), &LIM).expect_err(what);
            assert!(check(&err), "{what}: got {err}");
        }
    }

    /// DO_JUMP targets: inside the mission and not itself, else refused before anything is stored.
    #[test]
    fn jump_targets_outside_the_mission_or_itself_are_refused() {
        let jump = |target: f32| RawItem {
            seq: 1,
            frame: frame::MISSION,
            command: cmd::JUMP,
            params: [target, 1.0, 0.0, 0.0],
            ..wp(1, 0.0, 0.0)
        };
        // (target seq, accepted)
        for (target, ok) in [
            (0.0, true),
            (2.0, true),
            (1.0, false),
            (3.0, false),
            (7.0, false),
        ] {
            let r = validate(
                &[wp(0, 0.0, 10.0), jump(target), wp(2, 0.0, 10.0)],
                Some(&home()),
                &LIM,
            );
            match r {
                Ok(_) => assert!(ok, "jump to {target} accepted"),
                Err(ItemError::InvalidSequence { seq: 1, .. }) => assert!(!ok, "jump to {target}"),
                Err(e) => panic!("jump to {target}: {e}"),
            }
        }
    }

    #[test]
    fn store_id_changes_on_replace_and_clear() {
        let mut s = MissionStore::default();
        let raw = vec![wp(0, 0.0, 10.0)];
        let typed = validate(&raw, None, &LIM).unwrap();
        s.replace(raw.clone(), typed);
        let id1 = s.id();
        assert_eq!(s.raw(), &raw[..]);
        s.clear();
        assert!(s.is_empty());
        assert_ne!(s.id(), id1);
    }
}
