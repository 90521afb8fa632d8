//! Mission files (QGroundControl `.plan` JSON and WPL 110 `.waypoints`) and the built-in letters
//! mission, as raw MAVLink mission items ready for MISSION_ITEM_INT.

use nalgebra::Vector3;
use quad_model::geo::GeoPoint;
use quad_model::letters;
use serde_json::Value;

/// MAV_FRAME_MISSION: items without a position (DO_*, RTL).
pub const FRAME_MISSION: u8 = 2;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT: latitude, longitude, altitude above home (what MAVSDK 4 sends).
pub const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;
/// MAV_CMD_NAV_WAYPOINT.
pub const CMD_WAYPOINT: u16 = 16;
/// MAV_CMD_NAV_RETURN_TO_LAUNCH.
pub const CMD_RTL: u16 = 20;
/// MAV_CMD_NAV_LAND.
pub const CMD_LAND: u16 = 21;
/// MAV_CMD_NAV_TAKEOFF.
pub const CMD_TAKEOFF: u16 = 22;
/// MAV_CMD_DO_CHANGE_SPEED.
pub const CMD_CHANGE_SPEED: u16 = 178;

/// One mission item in MISSION_ITEM_INT terms (x, y: degrees * 1e7 for global frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MissionItem {
    /// MAV_FRAME.
    pub frame: u8,
    /// MAV_CMD.
    pub command: u16,
    /// Continue to the next item automatically.
    pub autocontinue: bool,
    /// param1..param4 (NaN where the file says "unset").
    pub params: [f32; 4],
    /// Latitude * 1e7 (global frames) or local x.
    pub x: i32,
    /// Longitude * 1e7 (global frames) or local y.
    pub y: i32,
    /// Altitude, m (relative to home for frame 3).
    pub z: f32,
}

impl MissionItem {
    /// Is this item located by x/y/z (a NAV item with a position)?
    pub fn has_position(&self) -> bool {
        self.frame != FRAME_MISSION
    }

    /// Where the item is, in local ENU around `home` (for items in a relative-altitude global frame).
    pub fn local_enu(&self, home: &GeoPoint) -> Vector3<f64> {
        let g = GeoPoint {
            lat_deg: self.x as f64 * 1e-7,
            lon_deg: self.y as f64 * 1e-7,
            alt_amsl_m: home.alt_amsl_m + self.z as f64,
        };
        g.to_local_enu(home)
    }
}

/// Why a mission file was refused.
#[derive(Debug, thiserror::Error)]
pub enum MissionFileError {
    /// Not readable.
    #[error("reading {0}: {1}")]
    Io(String, std::io::Error),
    /// Not a format we read.
    #[error("{0}")]
    Format(String),
}

fn fmt_err(s: impl Into<String>) -> MissionFileError {
    MissionFileError::Format(s.into())
}

fn deg_to_e7(deg: f64) -> Result<i32, MissionFileError> {
    let v = (deg * 1e7).round();
    if v.is_finite() && v.abs() <= 1.8e9 {
        Ok(v as i32)
    } else {
        Err(fmt_err(format!("coordinate {deg} out of range")))
    }
}

/// Read a `.plan` or `.waypoints` file (by content, not by extension).
pub fn read(path: &std::path::Path) -> Result<Vec<MissionItem>, MissionFileError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| MissionFileError::Io(path.display().to_string(), e))?;
    parse(&text)
}

/// Parse a `.plan` (JSON) or WPL 110 text.
pub fn parse(text: &str) -> Result<Vec<MissionItem>, MissionFileError> {
    if text.trim_start().starts_with('{') {
        parse_plan(text)
    } else {
        parse_wpl(text)
    }
}

/// QGroundControl `.plan`: `mission.items[]` of `SimpleItem`s; `null` params are NaN.
pub fn parse_plan(text: &str) -> Result<Vec<MissionItem>, MissionFileError> {
    let v: Value = serde_json::from_str(text).map_err(|e| fmt_err(format!("not JSON: {e}")))?;
    let items = v["mission"]["items"]
        .as_array()
        .ok_or_else(|| fmt_err("no mission.items array"))?;
    items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            if it["type"] != "SimpleItem" {
                return Err(fmt_err(format!(
                    "item {i}: only SimpleItem is supported, got {}",
                    it["type"]
                )));
            }
            let p = it["params"]
                .as_array()
                .filter(|p| p.len() == 7)
                .ok_or_else(|| fmt_err(format!("item {i}: params must have 7 entries")))?;
            let num = |k: usize| p[k].as_f64().unwrap_or(f64::NAN);
            let frame = it["frame"]
                .as_u64()
                .ok_or_else(|| fmt_err(format!("item {i}: no frame")))?;
            let command = it["command"]
                .as_u64()
                .ok_or_else(|| fmt_err(format!("item {i}: no command")))?;
            let global = frame != FRAME_MISSION as u64;
            Ok(MissionItem {
                frame: u8::try_from(frame).map_err(|_| fmt_err(format!("item {i}: bad frame")))?,
                command: u16::try_from(command)
                    .map_err(|_| fmt_err(format!("item {i}: bad command")))?,
                autocontinue: it["autoContinue"].as_bool().unwrap_or(true),
                params: [num(0) as f32, num(1) as f32, num(2) as f32, num(3) as f32],
                x: if global { deg_to_e7(num(4))? } else { 0 },
                y: if global { deg_to_e7(num(5))? } else { 0 },
                z: num(6) as f32,
            })
        })
        .collect()
}

/// QGC WPL 110: a header line, then `index current frame command p1 p2 p3 p4 x y z autocontinue`.
/// Line index 0 is the home position (QGC's convention) and is not a mission item.
pub fn parse_wpl(text: &str) -> Result<Vec<MissionItem>, MissionFileError> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().ok_or_else(|| fmt_err("empty file"))?;
    if !header.starts_with("QGC WPL 110") {
        return Err(fmt_err("first line must be 'QGC WPL 110'"));
    }
    let mut out = Vec::new();
    for (n, line) in lines.enumerate() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 12 {
            return Err(fmt_err(format!(
                "line {}: expected 12 fields, got {}",
                n + 2,
                f.len()
            )));
        }
        let num = |k: usize| -> Result<f64, MissionFileError> {
            f[k].parse::<f64>()
                .map_err(|_| fmt_err(format!("line {}: bad number {:?}", n + 2, f[k])))
        };
        if num(0)? == 0.0 {
            continue; // home
        }
        // Frame and command are whole numbers in their wire range (as the .plan reader checks),
        // never a saturating cast of whatever was written.
        let whole = |k: usize, max: f64, what: &str| -> Result<f64, MissionFileError> {
            let v = num(k)?;
            if v.fract() == 0.0 && (0.0..=max).contains(&v) {
                Ok(v)
            } else {
                Err(fmt_err(format!("line {}: bad {what} {:?}", n + 2, f[k])))
            }
        };
        let frame = whole(2, u8::MAX as f64, "frame")? as u8;
        let global = frame != FRAME_MISSION;
        out.push(MissionItem {
            frame,
            command: whole(3, u16::MAX as f64, "command")? as u16,
            autocontinue: num(11)? != 0.0,
            params: [
                num(4)? as f32,
                num(5)? as f32,
                num(6)? as f32,
                num(7)? as f32,
            ],
            x: if global { deg_to_e7(num(8)?)? } else { 0 },
            y: if global { deg_to_e7(num(9)?)? } else { 0 },
            z: num(10)? as f32,
        });
    }
    Ok(out)
}

/// The "MPC" letters as a mission: takeoff to `takeoff_alt_m`, a speed for the course's 40 s pace,
/// the 15 corners (scaled by `scale`) climbing `scale` metres along the path, then return to launch.
pub fn letters_mission(home: &GeoPoint, scale: f64, takeoff_alt_m: f64) -> Vec<MissionItem> {
    let s = letters::cumulative_length_m();
    let total = s[14];
    let nan = f32::NAN;
    let at = |e: f64, n: f64| GeoPoint::from_local_enu(home, &Vector3::new(e, n, 0.0));
    let mut items = vec![MissionItem {
        frame: FRAME_GLOBAL_RELATIVE_ALT,
        command: CMD_TAKEOFF,
        autocontinue: true,
        params: [0.0, 0.0, 0.0, nan],
        x: deg_to_e7(home.lat_deg).unwrap_or(0),
        y: deg_to_e7(home.lon_deg).unwrap_or(0),
        z: takeoff_alt_m as f32,
    }];
    items.push(MissionItem {
        frame: FRAME_MISSION,
        command: CMD_CHANGE_SPEED,
        autocontinue: true,
        params: [
            1.0,
            (scale * total / letters::COURSE_DURATION_S) as f32,
            -1.0,
            0.0,
        ],
        x: 0,
        y: 0,
        z: nan,
    });
    for (c, si) in letters::CORNERS_M.iter().zip(s) {
        let g = at(c.0 * scale, c.1 * scale);
        items.push(MissionItem {
            frame: FRAME_GLOBAL_RELATIVE_ALT,
            command: CMD_WAYPOINT,
            autocontinue: true,
            params: [0.0, 0.05 * scale as f32, 0.0, nan],
            x: deg_to_e7(g.lat_deg).unwrap_or(0),
            y: deg_to_e7(g.lon_deg).unwrap_or(0),
            z: (takeoff_alt_m + scale * si / total) as f32,
        });
    }
    items.push(MissionItem {
        frame: FRAME_MISSION,
        command: CMD_RTL,
        autocontinue: true,
        params: [nan; 4],
        x: 0,
        y: 0,
        z: 0.0,
    });
    items
}

/// The reference polyline of a mission (its NAV items with a position, local ENU around `home`).
pub fn reference_polyline(items: &[MissionItem], home: &GeoPoint) -> Vec<[f64; 3]> {
    items
        .iter()
        .filter(|it| it.command == CMD_WAYPOINT && it.has_position())
        .map(|it| {
            let p = it.local_enu(home);
            [p[0], p[1], p[2]]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn letters_mission_has_takeoff_speed_15_corners_and_rtl() {
        let home = GeoPoint::EPFL;
        let m = letters_mission(&home, 1.0, 2.0);
        assert_eq!(m.len(), 18);
        assert_eq!(
            (m[0].command, m[1].command, m[17].command),
            (CMD_TAKEOFF, CMD_CHANGE_SPEED, CMD_RTL)
        );
        let poly = reference_polyline(&m, &home);
        assert_eq!(poly.len(), 15);
        // the 1e-7 degree quantisation costs at most about half a centimetre
        for (p, c) in poly.iter().zip(letters::CORNERS_M) {
            assert!(
                (p[0] - c.0).abs() < 0.006 && (p[1] - c.1).abs() < 0.006,
                "{p:?} vs {c:?}"
            );
        }
        assert!((poly[14][2] - 3.0).abs() < 1e-6);
        assert!((m[1].params[1] - 0.2979).abs() < 1e-3);
    }

    #[test]
    fn plan_and_wpl_parse_to_the_same_items() {
        let plan = r#"{"fileType":"Plan","mission":{"items":[
          {"type":"SimpleItem","autoContinue":true,"command":22,"frame":3,"params":[0,0,0,null,46.5191,6.5668,2]},
          {"type":"SimpleItem","autoContinue":true,"command":16,"frame":3,"params":[0,0.5,0,null,46.5192,6.5669,3]},
          {"type":"SimpleItem","autoContinue":true,"command":20,"frame":2,"params":[0,0,0,0,0,0,0]}]}}"#;
        let wpl = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t46.5191\t6.5668\t400\t1\n\
                   1\t0\t3\t22\t0\t0\t0\tnan\t46.5191\t6.5668\t2\t1\n\
                   2\t0\t3\t16\t0\t0.5\t0\tnan\t46.5192\t6.5669\t3\t1\n\
                   3\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1\n";
        let a = parse(plan).unwrap();
        let b = parse(wpl).unwrap();
        assert_eq!(a.len(), 3);
        assert_eq!(b.len(), 3);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (x.frame, x.command, x.x, x.y, x.z),
                (y.frame, y.command, y.x, y.y, y.z)
            );
        }
        assert!(a[0].params[3].is_nan());
        assert_eq!(a[1].x, 465_192_000);
    }

    #[test]
    fn refuses_what_it_cannot_fly() {
        assert!(parse(r#"{"mission":{"items":[{"type":"ComplexItem"}]}}"#).is_err());
        assert!(parse("QGC WPL 120\n").is_err());
        assert!(parse("QGC WPL 110\n1\t0\t3\t16\t0\n").is_err());
        assert!(parse("QGC WPL 110\n1\t0\t3\t16\t0\t0\t0\t0\t1e30\t0\t0\t1\n").is_err());
    }
}
