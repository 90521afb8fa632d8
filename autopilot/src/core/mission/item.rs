//! Mission items: the wire fields kept byte-exact for download, and the typed item we fly.

use crate::core::geo::GeoPoint;

/// MAV_CMD values the mission understands.
pub mod cmd {
    /// NAV_WAYPOINT.
    pub const WAYPOINT: u16 = 16;
    /// NAV_LOITER_UNLIM.
    pub const LOITER_UNLIM: u16 = 17;
    /// NAV_LOITER_TIME.
    pub const LOITER_TIME: u16 = 19;
    /// NAV_RETURN_TO_LAUNCH.
    pub const RTL: u16 = 20;
    /// NAV_LAND.
    pub const LAND: u16 = 21;
    /// NAV_TAKEOFF.
    pub const TAKEOFF: u16 = 22;
    /// NAV_DELAY.
    pub const DELAY: u16 = 93;
    /// DO_JUMP.
    pub const JUMP: u16 = 177;
    /// DO_CHANGE_SPEED.
    pub const CHANGE_SPEED: u16 = 178;
    /// Camera, gimbal and ROI commands: accepted and skipped (nothing to actuate in SITL).
    pub const IGNORED: &[u16] = &[
        195, 197, 201, 203, 205, 206, 214, 1000, 1001, 2000, 2001, 2500, 2501, 530, 531,
    ];
}

/// MAV_FRAME values the mission understands.
pub mod frame {
    /// GLOBAL (AMSL altitude).
    pub const GLOBAL: u8 = 0;
    /// MISSION (no position).
    pub const MISSION: u8 = 2;
    /// GLOBAL_RELATIVE_ALT (altitude above home).
    pub const GLOBAL_RELATIVE_ALT: u8 = 3;
    /// GLOBAL_INT (AMSL).
    pub const GLOBAL_INT: u8 = 5;
    /// GLOBAL_RELATIVE_ALT_INT (above home).
    pub const GLOBAL_RELATIVE_ALT_INT: u8 = 6;
}

/// A MISSION_ITEM_INT as received: stored unchanged so a download returns it byte for byte.
/// Equality is bitwise on the floats (NaN equals NaN), as "byte-exact" means.
#[derive(Clone, Copy, Debug)]
pub struct RawItem {
    /// Sequence number.
    pub seq: u16,
    /// MAV_FRAME.
    pub frame: u8,
    /// MAV_CMD.
    pub command: u16,
    /// `current` flag.
    pub current: u8,
    /// `autocontinue` flag.
    pub autocontinue: u8,
    /// param1..4 (NaN allowed: "unset").
    pub params: [f32; 4],
    /// Latitude deg 1e7 (global frames) or local x.
    pub x: i32,
    /// Longitude deg 1e7 or local y.
    pub y: i32,
    /// Altitude, m.
    pub z: f32,
}

impl PartialEq for RawItem {
    fn eq(&self, o: &Self) -> bool {
        self.seq == o.seq
            && self.frame == o.frame
            && self.command == o.command
            && self.current == o.current
            && self.autocontinue == o.autocontinue
            && self
                .params
                .iter()
                .zip(&o.params)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            && self.x == o.x
            && self.y == o.y
            && self.z.to_bits() == o.z.to_bits()
    }
}

/// Which altitude a global position refers to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AltRef {
    /// Above mean sea level.
    Amsl,
    /// Above home.
    RelHome,
}

/// A position in a mission item.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ItemPos {
    /// Latitude, deg.
    pub lat_deg: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Altitude, m, referred to `alt_ref`.
    pub alt_m: f64,
    /// Altitude reference.
    pub alt_ref: AltRef,
}

impl ItemPos {
    /// As a geodetic point, given home.
    pub fn to_geo(&self, home: &GeoPoint) -> GeoPoint {
        GeoPoint {
            lat_deg: self.lat_deg,
            lon_deg: self.lon_deg,
            alt_amsl_m: match self.alt_ref {
                AltRef::Amsl => self.alt_m,
                AltRef::RelHome => home.alt_amsl_m + self.alt_m,
            },
        }
    }
}

/// A mission item we fly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionItem {
    /// Go to a point; stop there for `hold_s` unless flying through.
    Waypoint {
        /// Where.
        pos: ItemPos,
        /// Hold time at the point, s (0: none).
        hold_s: f64,
        /// Acceptance radius, m (None: NAV_ACC_RAD).
        accept_radius_m: Option<f64>,
        /// Heading at the point, rad clockwise from north (None: keep).
        heading_rad: Option<f64>,
    },
    /// Climb to an altitude (position: where, if given).
    Takeoff {
        /// Target (lat/lon None: straight up).
        pos: ItemPos,
        /// Whether lat/lon were given.
        has_latlon: bool,
        /// Heading, rad (None: keep).
        heading_rad: Option<f64>,
    },
    /// Go to a point and stay for ever.
    LoiterUnlimited {
        /// Where.
        pos: ItemPos,
    },
    /// Go to a point and stay `time_s`.
    LoiterTime {
        /// Where.
        pos: ItemPos,
        /// How long, s.
        time_s: f64,
    },
    /// Land (at a point, or straight down).
    Land {
        /// Lat/lon to land at, if given.
        pos: Option<ItemPos>,
        /// Heading, rad (None: keep).
        heading_rad: Option<f64>,
    },
    /// Return to launch and land.
    ReturnToLaunch,
    /// Wait in place.
    Delay {
        /// How long, s.
        time_s: f64,
    },
    /// New cruise speed (None: back to the default).
    ChangeSpeed {
        /// Horizontal speed, m/s.
        speed_m_s: Option<f64>,
    },
    /// Jump to an item `repeat` times.
    Jump {
        /// Target seq.
        target_seq: u16,
        /// Repetitions (after the first pass).
        repeat: u32,
    },
    /// Accepted and skipped (camera, gimbal, ROI).
    Ignored {
        /// The MAV_CMD.
        command: u16,
    },
}

/// Why an item was refused (maps to a MAV_MISSION_RESULT at the boundary).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ItemError {
    /// Command we don't fly.
    #[error("item {seq}: command {command} not supported")]
    UnsupportedCommand {
        /// Seq.
        seq: u16,
        /// MAV_CMD.
        command: u16,
    },
    /// Frame we don't fly.
    #[error("item {seq}: frame {frame} not supported for command {command}")]
    UnsupportedFrame {
        /// Seq.
        seq: u16,
        /// MAV_FRAME.
        frame: u8,
        /// MAV_CMD.
        command: u16,
    },
    /// A bad parameter (1..4 = param1..4, 5 = x/lat, 6 = y/lon, 7 = z/alt).
    #[error("item {seq}: param{index} invalid: {why}")]
    InvalidParam {
        /// Seq.
        seq: u16,
        /// 1..=7.
        index: u8,
        /// Explanation.
        why: String,
    },
    /// Sequence numbers out of order, or a jump outside the mission.
    #[error("item {seq}: {why}")]
    InvalidSequence {
        /// Seq.
        seq: u16,
        /// Explanation.
        why: String,
    },
}

fn opt(v: f32) -> Option<f64> {
    if v.is_finite() {
        Some(v as f64)
    } else {
        None
    }
}

fn bad(seq: u16, index: u8, why: impl Into<String>) -> ItemError {
    ItemError::InvalidParam {
        seq,
        index,
        why: why.into(),
    }
}

impl RawItem {
    /// The global position of a positional item (frame, lat/lon range, finite altitude checked).
    pub fn pos(&self) -> Result<ItemPos, ItemError> {
        let alt_ref = match self.frame {
            frame::GLOBAL | frame::GLOBAL_INT => AltRef::Amsl,
            frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT => AltRef::RelHome,
            f => {
                return Err(ItemError::UnsupportedFrame {
                    seq: self.seq,
                    frame: f,
                    command: self.command,
                })
            }
        };
        let lat = self.x as f64 * 1e-7;
        let lon = self.y as f64 * 1e-7;
        if !(-90.0..=90.0).contains(&lat) {
            return Err(bad(
                self.seq,
                5,
                format!("latitude {lat} outside [-90, 90]"),
            ));
        }
        if !(-180.0..=180.0).contains(&lon) {
            return Err(bad(
                self.seq,
                6,
                format!("longitude {lon} outside [-180, 180]"),
            ));
        }
        if !self.z.is_finite() {
            return Err(bad(self.seq, 7, "altitude is not a finite number"));
        }
        Ok(ItemPos {
            lat_deg: lat,
            lon_deg: lon,
            alt_m: self.z as f64,
            alt_ref,
        })
    }

    fn heading(&self, v: f32, index: u8) -> Result<Option<f64>, ItemError> {
        match opt(v) {
            None => Ok(None),
            Some(d) if (-360.0..=360.0).contains(&d) => Ok(Some(d.to_radians())),
            Some(d) => Err(bad(
                self.seq,
                index,
                format!("yaw {d} deg outside [-360, 360]"),
            )),
        }
    }

    /// NAV_WAYPOINT's acceptance radius (param 2; 0 or none: NAV_ACC_RAD).
    fn accept_radius(&self) -> Result<Option<f64>, ItemError> {
        match opt(self.params[1]) {
            None => Ok(None),
            Some(r) if r > 0.0 && r < 1e4 => Ok(Some(r)),
            Some(0.0) => Ok(None),
            Some(r) => Err(bad(
                self.seq,
                2,
                format!("acceptance radius {r} must be in [0, 1e4)"),
            )),
        }
    }

    /// DO_JUMP: a whole target item number and a repeat count (-1: "forever", capped).
    fn jump(&self) -> Result<MissionItem, ItemError> {
        let (seq, p) = (self.seq, self.params);
        let target = match opt(p[0]) {
            Some(t) if (0.0..65535.0).contains(&t) && t.fract() == 0.0 => t as u16,
            _ => return Err(bad(seq, 1, "jump target must be a whole item number")),
        };
        let repeat = match opt(p[1]) {
            Some(r) if (0.0..=1000.0).contains(&r) => r as u32,
            Some(r) if r < 0.0 => 1000, // -1: "forever", capped
            _ => return Err(bad(seq, 2, "jump repeat count must be in [-1, 1000]")),
        };
        Ok(MissionItem::Jump {
            target_seq: target,
            repeat,
        })
    }

    /// The typed item, or why it can't be flown. Checks everything that does not need home.
    pub fn to_item(&self) -> Result<MissionItem, ItemError> {
        let seq = self.seq;
        let p = self.params;
        let nonneg = |v: f32, index: u8, what: &str| -> Result<f64, ItemError> {
            match opt(v) {
                None => Ok(0.0),
                Some(x) if (0.0..1e6).contains(&x) => Ok(x),
                Some(x) => Err(bad(seq, index, format!("{what} {x} must be in [0, 1e6)"))),
            }
        };
        Ok(match self.command {
            cmd::WAYPOINT => MissionItem::Waypoint {
                pos: self.pos()?,
                hold_s: nonneg(p[0], 1, "hold time")?,
                accept_radius_m: self.accept_radius()?,
                heading_rad: self.heading(p[3], 4)?,
            },
            cmd::TAKEOFF => {
                let mut pos = self.pos()?;
                let has_latlon = self.x != 0 || self.y != 0;
                if !has_latlon {
                    pos.lat_deg = f64::NAN;
                    pos.lon_deg = f64::NAN;
                }
                MissionItem::Takeoff {
                    pos,
                    has_latlon,
                    heading_rad: self.heading(p[3], 4)?,
                }
            }
            cmd::LOITER_UNLIM => MissionItem::LoiterUnlimited { pos: self.pos()? },
            cmd::LOITER_TIME => MissionItem::LoiterTime {
                pos: self.pos()?,
                time_s: nonneg(p[0], 1, "loiter time")?,
            },
            cmd::LAND => {
                let pos = if self.x == 0 && self.y == 0 {
                    None
                } else {
                    Some(self.pos()?)
                };
                MissionItem::Land {
                    pos,
                    heading_rad: self.heading(p[3], 4)?,
                }
            }
            cmd::RTL => MissionItem::ReturnToLaunch,
            cmd::DELAY => MissionItem::Delay {
                time_s: nonneg(p[0], 1, "delay")?,
            },
            cmd::CHANGE_SPEED => MissionItem::ChangeSpeed {
                speed_m_s: match opt(p[1]) {
                    None => None,
                    Some(v) if v < 0.0 => None, // -1: "no change"
                    Some(v) if v > 0.0 && v <= 20.0 => Some(v),
                    Some(0.0) => None,
                    Some(v) => return Err(bad(seq, 2, format!("speed {v} m/s outside (0, 20]"))),
                },
            },
            cmd::JUMP => self.jump()?,
            c if cmd::IGNORED.contains(&c) => MissionItem::Ignored { command: c },
            c => return Err(ItemError::UnsupportedCommand { seq, command: c }),
        })
    }
}

impl MissionItem {
    /// The position this item flies to, if any.
    pub fn position(&self) -> Option<&ItemPos> {
        match self {
            MissionItem::Waypoint { pos, .. }
            | MissionItem::LoiterUnlimited { pos }
            | MissionItem::LoiterTime { pos, .. } => Some(pos),
            MissionItem::Takeoff {
                pos,
                has_latlon: true,
                ..
            } => Some(pos),
            MissionItem::Land { pos: Some(p), .. } => Some(p),
            _ => None,
        }
    }
}
