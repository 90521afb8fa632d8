//! Parameter table and persistence.
//!
//! Every parameter is declared once in [`defs::DEFS`]. Values are stored as `f64` and checked
//! against the declared range; integer parameters must hold whole numbers. Setup-only parameters
//! (those that rebuild the controller) are refused while armed. The persisted file is a TOML map
//! `NAME = value`, written atomically (temporary file, fsync, rename) so a crash never leaves a
//! half-written file.
//!
//! Profiles: the table keeps the values the user set (PARAM_SET, `--param`, the file); every
//! other parameter takes the active profile's default ([`Profile`], chosen by `SYS_PROFILE`), so
//! changing the profile moves every parameter the user did not set and none that they did.
//! PARAM_VALUE and the lists report the effective values; the file stores only the user's.

pub mod config;
pub mod defs;

pub use config::Config;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Whether a parameter may change in flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mutability {
    /// Only while disarmed (rebuilds solvers).
    SetupOnly,
    /// Any time; applied at the next control step.
    Runtime,
}

/// The value type on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamKind {
    /// MAV_PARAM_TYPE_REAL32.
    Real,
    /// MAV_PARAM_TYPE_INT32.
    Int,
}

/// One parameter's declaration.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    /// MAVLink `param_id`, at most 16 characters.
    pub name: &'static str,
    /// Wire type.
    pub kind: ParamKind,
    /// Default value.
    pub default: f64,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit, for the docs.
    pub unit: &'static str,
    /// Setup-only or runtime.
    pub mutability: Mutability,
    /// One-line description.
    pub doc: &'static str,
}

/// Why a parameter change was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter of that name.
    #[error("unknown parameter {0}")]
    Unknown(String),
    /// NaN or infinite.
    #[error("{0}: value is not a finite number")]
    NotFinite(&'static str),
    /// Outside [min, max].
    #[error("{name}: {value} outside [{min}, {max}]")]
    OutOfRange {
        /// Parameter.
        name: &'static str,
        /// Requested value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// An integer parameter got a fraction.
    #[error("{0}: integer parameter needs a whole number")]
    NotInteger(&'static str),
    /// Setup-only while armed.
    #[error("{0}: setup-only, refused while armed")]
    SetupOnlyWhileArmed(&'static str),
}

/// Errors reading or writing the parameter file.
#[derive(Debug, thiserror::Error)]
pub enum PersistError {
    /// File system error.
    #[error("parameter file {path}: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Not a TOML map of numbers.
    #[error("parameter file {path}: {msg}")]
    Parse {
        /// File.
        path: PathBuf,
        /// Cause.
        msg: String,
    },
}

/// A vehicle profile: the set of defaults the parameters the user did not set take.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// `SYS_PROFILE` 0: the seed's constraints and tuning (the demo, the figures, the golden
    /// flights): the `default` column of [`defs::DEFS`].
    Course,
    /// `SYS_PROFILE` 1: PX4's default envelope ([`defs::PX4`] over the course column).
    Px4,
}

impl Profile {
    /// From the `SYS_PROFILE` value.
    pub fn from_code(code: f64) -> Self {
        if code == 1.0 {
            Profile::Px4
        } else {
            Profile::Course
        }
    }

    /// The `SYS_PROFILE` value.
    pub fn code(self) -> f64 {
        match self {
            Profile::Course => 0.0,
            Profile::Px4 => 1.0,
        }
    }

    /// The default of a declared parameter in this profile.
    pub fn default_of(self, def: &ParamDef) -> f64 {
        match self {
            Profile::Course => def.default,
            Profile::Px4 => defs::PX4
                .iter()
                .find(|(n, _)| *n == def.name)
                .map_or(def.default, |(_, v)| *v),
        }
    }
}

/// Index of `SYS_PROFILE` in [`defs::DEFS`].
const PROFILE: usize = config::declared("SYS_PROFILE");

/// The live parameter values, in declaration order.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamTable {
    /// What the user set (None: the profile's default).
    user: Vec<Option<f64>>,
    /// The effective values: the user's, else the active profile's defaults.
    values: Vec<f64>,
    /// Bumped on every accepted change so consumers can rebuild lazily.
    generation: u64,
    /// What the values mean, rebuilt on every accepted change.
    config: Config,
}

impl Default for ParamTable {
    fn default() -> Self {
        Self::new()
    }
}

impl ParamTable {
    /// All defaults (of the default profile, course).
    pub fn new() -> Self {
        let values: Vec<f64> = defs::DEFS.iter().map(|d| d.default).collect();
        Self {
            user: vec![None; values.len()],
            config: Config::from_values(&values),
            values,
            generation: 0,
        }
    }

    /// All defaults of a profile (only `SYS_PROFILE` set by the user, unless it is the default).
    pub fn with_profile(profile: Profile) -> Self {
        let mut t = Self::new();
        t.restore(PROFILE, profile.code());
        t
    }

    /// The active profile.
    pub fn profile(&self) -> Profile {
        Profile::from_code(self.values[PROFILE])
    }

    /// The same table with nothing set but its profile: every parameter at its default.
    pub fn profile_defaults(&self) -> Self {
        Self::with_profile(self.profile())
    }

    /// Whether the user set the parameter at `index` (else it follows the profile).
    pub fn user_set(&self, index: usize) -> bool {
        self.user[index].is_some()
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Never empty; provided for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Changes so far (for lazy rebuilds).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The typed configuration of the current values (rebuilt once per accepted change): how
    /// production code reads parameters.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Set (Some) or unset (None) the user's value and recompute the effective values.
    fn store(&mut self, index: usize, value: Option<f64>) {
        self.user[index] = value;
        let profile = Profile::from_code(self.user[PROFILE].unwrap_or(defs::DEFS[PROFILE].default));
        let values: Vec<f64> = defs::DEFS
            .iter()
            .zip(&self.user)
            .map(|(d, u)| u.unwrap_or_else(|| profile.default_of(d)))
            .collect();
        if values != self.values {
            self.values = values;
            self.generation += 1;
            self.config = Config::from_values(&self.values);
        }
    }

    /// Index of a parameter by name.
    pub fn index_of(name: &str) -> Option<usize> {
        defs::DEFS.iter().position(|d| d.name == name)
    }

    /// Declaration and value at an index.
    pub fn at(&self, index: usize) -> Option<(&'static ParamDef, f64)> {
        defs::DEFS.get(index).map(|d| (d, self.values[index]))
    }

    /// Value at an index (`index < len()`).
    pub fn value(&self, index: usize) -> f64 {
        self.values[index]
    }

    /// Name at an index (`index < len()`).
    pub fn name(&self, index: usize) -> &'static str {
        defs::DEFS[index].name
    }

    /// Set a value the vehicle itself chose back (a default, or the value a controller was built
    /// from), bypassing the armed check; the value must come from a valid table. The profile's
    /// default is restored as "not set by the user".
    pub fn restore(&mut self, index: usize, value: f64) {
        debug_assert!(Self::check(&defs::DEFS[index], value, false).is_ok());
        let default = if index == PROFILE {
            defs::DEFS[PROFILE].default
        } else {
            self.profile().default_of(&defs::DEFS[index])
        };
        self.store(index, (value != default).then_some(value));
    }

    /// Forget the user's value: the parameter follows the profile again.
    pub fn unset(&mut self, index: usize) {
        self.store(index, None);
    }

    /// Value by name, for unit tests only; panics on a name that is not declared. Production
    /// code reads [`ParamTable::config`] (names resolved at compile time), so this is compiled
    /// out of the library: no parameter can be read by a misspelt string at run time.
    #[cfg(test)]
    pub fn get(&self, name: &str) -> f64 {
        match Self::index_of(name) {
            Some(i) => self.values[i],
            None => panic!("parameter {name} is not declared in defs.rs"),
        }
    }

    /// Check a value against a declaration.
    pub fn check(def: &'static ParamDef, value: f64, armed: bool) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NotFinite(def.name));
        }
        if def.kind == ParamKind::Int && value.fract() != 0.0 {
            return Err(ParamError::NotInteger(def.name));
        }
        if value < def.min || value > def.max {
            return Err(ParamError::OutOfRange {
                name: def.name,
                value,
                min: def.min,
                max: def.max,
            });
        }
        if armed && def.mutability == Mutability::SetupOnly {
            return Err(ParamError::SetupOnlyWhileArmed(def.name));
        }
        Ok(())
    }

    /// Set by name; on refusal the stored value is unchanged.
    pub fn set(&mut self, name: &str, value: f64, armed: bool) -> Result<usize, ParamError> {
        let i = Self::index_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        Self::check(&defs::DEFS[i], value, armed)?;
        self.store(i, Some(value));
        Ok(i)
    }

    /// Name -> value map of every parameter the user set (what the file keeps).
    pub fn user_values(&self) -> BTreeMap<String, f64> {
        defs::DEFS
            .iter()
            .zip(&self.user)
            .filter_map(|(d, u)| u.map(|v| (d.name.to_string(), v)))
            .collect()
    }

    /// Load a file written by [`ParamTable::save`]. Unknown or invalid entries are reported
    /// in the returned warnings and skipped; a missing file is not an error.
    pub fn load(&mut self, path: &Path) -> Result<Vec<String>, PersistError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(vec![]),
            Err(source) => {
                return Err(PersistError::Io {
                    path: path.into(),
                    source,
                })
            }
        };
        let map: BTreeMap<String, f64> =
            toml::from_str(&text).map_err(|e| PersistError::Parse {
                path: path.into(),
                msg: e.to_string(),
            })?;
        let mut warnings = vec![];
        for (name, value) in map {
            if let Err(e) = self.set(&name, value, false) {
                warnings.push(e.to_string());
            }
        }
        Ok(warnings)
    }

    /// Write every value the user set atomically: temp file in the same directory, fsync, rename.
    pub fn save(&self, path: &Path) -> Result<(), PersistError> {
        let io = |source| PersistError::Io {
            path: path.into(),
            source,
        };
        if let Some(dir) = path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(io)?;
            }
        }
        let mut text =
            String::from("# autopilot parameters (the values the user set), written atomically\n");
        for (name, value) in self.user_values() {
            text.push_str(&format!("{name} = {value:?}\n"));
        }
        let tmp = path.with_extension("tmp");
        {
            let mut f = std::fs::File::create(&tmp).map_err(io)?;
            f.write_all(text.as_bytes()).map_err(io)?;
            f.sync_all().map_err(io)?;
        }
        std::fs::rename(&tmp, path).map_err(io)?;
        if let Some(dir) = path.parent() {
            if let Ok(d) = std::fs::File::open(if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            }) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_short_and_defaults_in_range() {
        let mut seen = std::collections::HashSet::new();
        for d in defs::DEFS {
            assert!(d.name.len() <= 16, "{} too long", d.name);
            assert!(seen.insert(d.name), "{} declared twice", d.name);
            assert!(
                d.min <= d.default && d.default <= d.max,
                "{} default out of range",
                d.name
            );
            assert!(!d.doc.is_empty());
            ParamTable::check(d, d.default, false).unwrap();
        }
    }

    #[test]
    fn refusals_keep_the_old_value() {
        let mut t = ParamTable::new();
        let old = t.get("MIS_TAKEOFF_ALT");
        assert!(matches!(
            t.set("MIS_TAKEOFF_ALT", f64::NAN, false),
            Err(ParamError::NotFinite(_))
        ));
        assert!(matches!(
            t.set("MIS_TAKEOFF_ALT", 1e9, false),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            t.set("NOPE", 1.0, false),
            Err(ParamError::Unknown(_))
        ));
        assert_eq!(t.get("MIS_TAKEOFF_ALT"), old);
        assert!(matches!(
            t.set("MPC_N", 10.5, false),
            Err(ParamError::NotInteger(_))
        ));
        assert!(matches!(
            t.set("MPC_N", 20.0, true),
            Err(ParamError::SetupOnlyWhileArmed(_))
        ));
        assert_eq!(t.get("MPC_N"), 50.0);
        t.set("MPC_N", 20.0, false).unwrap();
        assert_eq!(t.get("MPC_N"), 20.0);
        // Runtime parameters may change while armed.
        t.set("MIS_TAKEOFF_ALT", 7.5, true).unwrap();
        assert_eq!(t.get("MIS_TAKEOFF_ALT"), 7.5);
    }

    #[test]
    fn persistence_round_trips_and_leaves_no_temp_file() {
        let dir = std::env::temp_dir().join(format!("ap-params-{}", std::process::id()));
        let path = dir.join("params.toml");
        let mut t = ParamTable::new();
        t.set("MIS_TAKEOFF_ALT", 7.5, false).unwrap();
        t.set("MPC_CONTROLLER", 1.0, false).unwrap();
        t.save(&path).unwrap();
        assert!(!path.with_extension("tmp").exists());
        let mut back = ParamTable::new();
        assert!(back.load(&path).unwrap().is_empty());
        assert_eq!(back.get("MIS_TAKEOFF_ALT"), 7.5);
        assert_eq!(back.get("MPC_CONTROLLER"), 1.0);
        std::fs::write(&path, "MIS_TAKEOFF_ALT = 1e9\nBOGUS = 1.0\n").unwrap();
        let mut bad = ParamTable::new();
        assert_eq!(bad.load(&path).unwrap().len(), 2);
        assert_eq!(bad.get("MIS_TAKEOFF_ALT"), 2.5);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[cfg(test)]
mod profile_tests {
    use super::*;

    /// Every px4 override names a declared parameter and lies in its range.
    #[test]
    fn the_px4_column_names_declared_parameters_in_range() {
        for (name, v) in defs::PX4 {
            let i = ParamTable::index_of(name).unwrap_or_else(|| panic!("{name} not declared"));
            ParamTable::check(&defs::DEFS[i], *v, false).unwrap();
            assert_ne!(
                defs::DEFS[i].default,
                *v,
                "{name}: the same as the course default"
            );
        }
    }

    /// Switching the profile moves every parameter the user did not set, and none that they did.
    #[test]
    fn switching_moves_what_the_user_did_not_set() {
        let mut t = ParamTable::new();
        assert_eq!(t.profile(), Profile::Course);
        t.set("MPC_XY_CRUISE", 3.0, false).unwrap();
        assert_eq!(t.get("MPC_ACC_HOR"), 0.3);
        t.set("SYS_PROFILE", 1.0, false).unwrap();
        assert_eq!(t.profile(), Profile::Px4);
        assert_eq!(t.get("MPC_ACC_HOR"), 3.0, "not set: follows the profile");
        assert_eq!(t.get("NAV_ACC_RAD"), 10.0);
        assert_eq!(t.get("MPC_XY_CRUISE"), 3.0, "set by the user: stays");
        assert_eq!(
            t.config().nav.limits.accel_xy_m_s2,
            3.0,
            "the typed view follows"
        );
        // Unset: back to the profile's default.
        t.unset(ParamTable::index_of("MPC_XY_CRUISE").unwrap());
        assert_eq!(t.get("MPC_XY_CRUISE"), 5.0);
        // Setup-only: not while armed.
        assert!(matches!(
            t.set("SYS_PROFILE", 0.0, true),
            Err(ParamError::SetupOnlyWhileArmed(_))
        ));
        t.set("SYS_PROFILE", 0.0, false).unwrap();
        assert_eq!(t.config(), ParamTable::new().config());
        assert_eq!(t.get("MPC_ACC_HOR"), 0.3);
    }

    /// The file keeps only what the user set: a table loaded from it switched to another
    /// profile takes that profile's defaults for everything else.
    #[test]
    fn the_file_keeps_only_user_values() {
        let dir = std::env::temp_dir().join(format!("ap-profile-{}", std::process::id()));
        let path = dir.join("params.toml");
        let mut t = ParamTable::with_profile(Profile::Px4);
        t.set("MPC_XY_CRUISE", 7.0, false).unwrap();
        t.set("NAV_ACC_RAD", 10.0, false).unwrap(); // = the px4 default, but set: kept
        t.save(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let names: Vec<&str> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .filter_map(|l| l.split(' ').next())
            .collect();
        assert_eq!(names, ["MPC_XY_CRUISE", "NAV_ACC_RAD", "SYS_PROFILE"]);
        let mut back = ParamTable::new();
        assert!(back.load(&path).unwrap().is_empty());
        assert_eq!(back.config(), t.config());
        back.set("SYS_PROFILE", 0.0, false).unwrap();
        assert_eq!(back.get("NAV_ACC_RAD"), 10.0, "the user's");
        assert_eq!(back.get("MPC_ACC_HOR"), 0.3, "the course default");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The profile's own defaults, for a table that differs from them only in what it reverted.
    #[test]
    fn profile_defaults_keep_the_profile_only() {
        let mut t = ParamTable::with_profile(Profile::Px4);
        t.set("MPC_QX_VEL", 7.0, false).unwrap();
        let d = t.profile_defaults();
        assert_eq!(d.profile(), Profile::Px4);
        assert_eq!(d.get("MPC_QX_VEL"), 500.0);
        assert_eq!(d.get("MPC_ACC_HOR"), 3.0);
    }
}

/// The parameter table of `docs/mavlink.md`, generated from [`defs::DEFS`] (one row each).
pub fn docs_table() -> String {
    let num = |d: &ParamDef, v: f64| match d.kind {
        ParamKind::Int => format!("{}", v as i64),
        ParamKind::Real if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-3) => format!("{v:e}"),
        ParamKind::Real => format!("{v:?}"),
    };
    let mut t = String::from(
        "| name | type | default | range | unit | mutability | meaning |\n|---|---|---|---|---|---|---|\n",
    );
    for d in defs::DEFS {
        t.push_str(&format!(
            "| `{}` | {} | {} | [{}, {}] | {} | {} | {} |\n",
            d.name,
            match d.kind {
                ParamKind::Real => "REAL32",
                ParamKind::Int => "INT32",
            },
            num(d, d.default),
            num(d, d.min),
            num(d, d.max),
            d.unit,
            match d.mutability {
                Mutability::SetupOnly => "setup-only",
                Mutability::Runtime => "runtime",
            },
            d.doc
        ));
    }
    t
}

#[cfg(test)]
mod doc_tests {
    const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/mavlink.md");

    /// The table in the docs is the one `docs_table` generates from `defs.rs`, row for row.
    /// `UPDATE_DOCS=1 cargo test -p autopilot --lib params::doc_tests` rewrites it.
    #[test]
    fn the_docs_table_is_generated_from_defs() {
        let doc = std::fs::read_to_string(DOC).unwrap();
        let want = super::docs_table();
        let start = doc
            .find("| name | type | default |")
            .expect("parameter table in docs/mavlink.md");
        let end = start
            + doc[start..]
                .find("\n\n")
                .map(|i| i + 1)
                .unwrap_or(doc.len() - start);
        if std::env::var_os("UPDATE_DOCS").is_some() {
            let new = format!("{}{}{}", &doc[..start], want, &doc[end..]);
            std::fs::write(DOC, new).unwrap();
            return;
        }
        let have: Vec<&str> = doc[start..end].lines().collect();
        for (i, w) in want.lines().enumerate() {
            assert_eq!(
                have.get(i).copied(),
                Some(w),
                "docs/mavlink.md parameter row {i} differs from defs.rs \
                 (UPDATE_DOCS=1 cargo test -p autopilot --lib params::doc_tests)"
            );
        }
        assert_eq!(
            have.len(),
            want.lines().count(),
            "extra rows in the docs table"
        );
    }
}
