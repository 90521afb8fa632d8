//! `--profile` and `--home` of `sim` and `demo`: which vehicle profile the autopilot flies
//! (its `SYS_PROFILE` parameter) and where the plant puts home (the one home: the autopilot
//! anchors its local frame on the plant's position, so it takes no home of its own).

use quad_model::geo::GeoPoint;

/// The vehicle profile (`SYS_PROFILE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Profile {
    /// The seed's constraints and tuning (`SYS_PROFILE` 0), at the course's home (EPFL)
    /// unless `--home` says otherwise.
    Course,
    /// PX4's default envelope (`SYS_PROFILE` 1), at PX4 SITL's home (`PX4_HOME_*` honoured).
    Px4,
}

impl Profile {
    /// The autopilot arguments that select it.
    pub fn autopilot_args(self) -> Vec<String> {
        let code = match self {
            Profile::Course => 0,
            Profile::Px4 => 1,
        };
        vec!["--param".into(), format!("SYS_PROFILE={code}")]
    }

    /// The plant's `--home` for this profile: the one given, else the course's EPFL for the
    /// course profile, else none (the plant's own default: PX4 SITL's home, moved by the
    /// `PX4_HOME_*` variables).
    pub fn plant_args(self, home: Option<GeoPoint>) -> Vec<String> {
        let home = home.or((self == Profile::Course).then_some(GeoPoint::EPFL));
        match home {
            Some(h) => vec![
                "--home".into(),
                format!("{},{},{}", h.lat_deg, h.lon_deg, h.alt_amsl_m),
            ],
            None => vec![],
        }
    }
}

/// `--home LAT,LON,ALT`, as the plant reads it.
pub fn parse_home(s: &str) -> Result<GeoPoint, String> {
    sitl_plant::args::parse_home(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_course_keeps_epfl_and_px4_leaves_home_to_the_plant() {
        assert_eq!(
            Profile::Course.plant_args(None),
            ["--home", "46.5191,6.5668,400"]
        );
        assert!(Profile::Px4.plant_args(None).is_empty());
        let h = parse_home("47.5,8.6,500").unwrap();
        assert_eq!(
            Profile::Course.plant_args(Some(h)),
            ["--home", "47.5,8.6,500"]
        );
        assert_eq!(Profile::Px4.autopilot_args(), ["--param", "SYS_PROFILE=1"]);
        assert!(parse_home("95,0,0").is_err());
    }
}
