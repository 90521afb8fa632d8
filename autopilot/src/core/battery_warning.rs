//! PX4's battery warning levels and the low-battery failsafe (`COM_LOW_BAT_ACT`): the level from
//! the remaining charge against `BAT_LOW_THR` / `BAT_CRIT_THR` / `BAT_EMERGEN_THR`, raised only
//! (PX4 `lib/battery/battery.cpp` determineWarning: a level never drops while powered), and what
//! each new level does (PX4 `commander/failsafe/failsafe.cpp` fromBatteryWarningActParam, the
//! texts of PX4's commander). Pure.

use crate::core::notice::{Notice, Severity};

/// BATTERY_STATUS charge states PX4 reports (MAV_BATTERY_CHARGE_STATE 1..4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// OK.
    #[default]
    None,
    /// Below `BAT_LOW_THR`.
    Low,
    /// Below `BAT_CRIT_THR`.
    Critical,
    /// Below `BAT_EMERGEN_THR`.
    Emergency,
}

/// `COM_LOW_BAT_ACT` (PX4's values).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LowBatteryAction {
    /// 0: warnings only.
    Warning,
    /// 1: return at critical, land at emergency (PX4's deprecated "Return").
    Return,
    /// 2: land at critical.
    Land,
    /// 3: return at critical, land at emergency.
    ReturnOrLand,
}

/// The thresholds and the action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryFailsafeConfig {
    /// `BAT_LOW_THR`, fraction.
    pub low: f64,
    /// `BAT_CRIT_THR`, fraction.
    pub critical: f64,
    /// `BAT_EMERGEN_THR`, fraction.
    pub emergency: f64,
    /// `COM_LOW_BAT_ACT`.
    pub action: LowBatteryAction,
}

/// What the vehicle should do at a new level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Response {
    /// Warn only.
    Warn,
    /// Return to launch.
    Return,
    /// Land where it is.
    Land,
}

/// The latched warning level.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryWarning {
    level: Level,
}

impl BatteryWarning {
    /// The level now.
    pub fn level(&self) -> Level {
        self.level
    }

    /// A new reading of the remaining charge (0..1): a higher level than before gives its
    /// STATUSTEXT and response.
    pub fn update(
        &mut self,
        remaining: f64,
        cfg: &BatteryFailsafeConfig,
    ) -> Option<(Notice, Response)> {
        let level = if remaining < cfg.emergency {
            Level::Emergency
        } else if remaining < cfg.critical {
            Level::Critical
        } else if remaining < cfg.low {
            Level::Low
        } else {
            Level::None
        };
        if level <= self.level {
            return None;
        }
        self.level = level;
        use LowBatteryAction as A;
        let (text, response) = match level {
            Level::None => return None,
            Level::Low => (
                "Low battery level! Return advised".to_string(),
                Response::Warn,
            ),
            Level::Critical => match cfg.action {
                A::Warning => (
                    "Critical battery level!, landing advised".into(),
                    Response::Warn,
                ),
                A::Return | A::ReturnOrLand => (
                    "Critical battery level!, executing RTL".into(),
                    Response::Return,
                ),
                A::Land => ("Critical battery level!, landing".into(), Response::Land),
            },
            Level::Emergency => match cfg.action {
                A::Warning => (
                    "Dangerous battery level!, landing advised".into(),
                    Response::Warn,
                ),
                _ => ("Dangerous battery level!, landing".into(), Response::Land),
            },
        };
        Some((Notice::new(Severity::Critical, text), response))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(action: LowBatteryAction) -> BatteryFailsafeConfig {
        BatteryFailsafeConfig {
            low: 0.15,
            critical: 0.07,
            emergency: 0.05,
            action,
        }
    }

    #[test]
    fn levels_rise_once_each_with_the_configured_response() {
        use LowBatteryAction as A;
        let mut w = BatteryWarning::default();
        let c = cfg(A::ReturnOrLand);
        assert_eq!(w.update(0.5, &c), None);
        assert_eq!(w.update(0.1, &c).map(|r| r.1), Some(Response::Warn));
        assert_eq!(w.update(0.1, &c), None);
        assert_eq!(w.update(0.06, &c).map(|r| r.1), Some(Response::Return));
        // A recovering reading (less load) does not lower the level or repeat it.
        assert_eq!(w.update(0.2, &c), None);
        assert_eq!(w.level(), Level::Critical);
        assert_eq!(w.update(0.0, &c).map(|r| r.1), Some(Response::Land));
        // Straight to empty: the emergency response at once.
        for (action, want) in [(A::Warning, Response::Warn), (A::Land, Response::Land)] {
            let mut w = BatteryWarning::default();
            let (n, r) = w.update(0.0, &cfg(action)).unwrap();
            assert_eq!(r, want);
            assert_eq!(n.severity, Severity::Critical);
            assert_eq!(w.level(), Level::Emergency);
        }
    }
}
