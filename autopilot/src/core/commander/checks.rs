//! Pre-arm checks: one field per check, so a refusal names what failed.

/// The pre-arm checks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PreArm {
    /// State messages from the plant are arriving.
    pub plant_link_alive: bool,
    /// The state estimate is finite and recent.
    pub estimate_valid: bool,
    /// Home is set.
    pub home_set: bool,
    /// The controller was built.
    pub controller_ready: bool,
    /// Why the position breaks the geofence (PX4 refuses to arm outside it unless `GF_ACTION`
    /// is 0); None when inside or off.
    pub geofence_breach: Option<String>,
}

impl PreArm {
    /// Everything healthy (for tests).
    pub fn all_ok() -> Self {
        Self {
            plant_link_alive: true,
            estimate_valid: true,
            home_set: true,
            controller_ready: true,
            geofence_breach: None,
        }
    }

    /// Ok, or the first failing check.
    pub fn check(&self) -> Result<(), String> {
        if !self.plant_link_alive {
            return Err("no plant link".into());
        }
        if !self.estimate_valid {
            return Err("state estimate not valid".into());
        }
        if !self.home_set {
            return Err("home position not set".into());
        }
        if !self.controller_ready {
            return Err("controller not ready".into());
        }
        if let Some(b) = &self.geofence_breach {
            return Err(format!("vehicle {b} (geofence)"));
        }
        Ok(())
    }

    /// All pass (SYS_STATUS PREARM_CHECK health bit).
    pub fn armable(&self) -> bool {
        self.check().is_ok()
    }
}
