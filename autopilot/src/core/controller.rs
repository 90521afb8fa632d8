//! The position controller the vehicle flies: the linear cascade or the nonlinear MPC, through
//! the NMPC engineer's [`Switcher`] (bumpless transfer, fallback to the cascade). `MPC_CONTROLLER`
//! selects the kind at every step; everything else in the configuration rebuilds it.
//!
//! [`Lifecycle`] owns the controller from the parameters to the flying instance: the first
//! build (falling back to the defaults of the parameters that break it), rebuilds off the loop
//! (at most one in flight, the latest configuration wins), and the revert of parameters whose
//! rebuild failed.

use crate::control::nmpc::switcher::{ControllerKind, Source, Switcher, SwitcherConfig};
use crate::control::{CascadeConfig, ControlOutput, RefPoint};
use crate::params::ParamTable;
use quad_model::State12;

/// The controller and the configuration it was built with.
pub struct Controller {
    sw: Switcher,
    cfg: SwitcherConfig,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("kind", &self.sw.kind())
            .field("ts_s", &self.cfg.cascade.ts_s)
            .finish()
    }
}

impl Controller {
    /// Build both controllers (seconds: terminal sets and the NMPC's QP).
    pub fn new(cfg: &SwitcherConfig) -> Result<Self, String> {
        Switcher::new(cfg)
            .map(|sw| Self {
                sw,
                cfg: cfg.clone(),
            })
            .map_err(|e| e.to_string())
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &SwitcherConfig {
        &self.cfg
    }

    /// Control period, s.
    pub fn ts_s(&self) -> f64 {
        self.cfg.cascade.ts_s
    }

    /// Horizon of the cascade (reference points needed: N + 1).
    pub fn horizon(&self) -> usize {
        self.cfg.cascade.horizon.max(self.cfg.nmpc.horizon)
    }

    /// A new flight from state `x` (arming): no estimate of the last flight carries over.
    pub fn rearm(&mut self, x: &State12) {
        self.sw.rearm(x);
    }

    /// One step with the kind `MPC_CONTROLLER` asks for; returns the output and the active
    /// controller (0 linear, 1 nonlinear).
    pub fn step(
        &mut self,
        nonlinear: bool,
        now_s: f64,
        x: &State12,
        refs: &[RefPoint],
    ) -> (ControlOutput, u8) {
        self.sw.set_kind(if nonlinear {
            ControllerKind::Nonlinear
        } else {
            ControllerKind::Linear
        });
        let out = self.sw.step(now_s, x, refs);
        let (softened, mass) = match &out.cascade {
            Some(c) => (c.softened, c.extra_mass_kg),
            None => (0, out.disturbance.extra_mass_kg),
        };
        let active = match out.source {
            Source::Nonlinear => 1,
            Source::Linear | Source::Fallback => 0,
        };
        (
            ControlOutput {
                u: out.u,
                extra_mass_kg: mass,
                softened,
                fallback: out.source == Source::Fallback,
            },
            active,
        )
    }
}

/// The controller configuration the parameters describe (the kind, `MPC_CONTROLLER`, is applied
/// per step and is not part of it): the table's typed configuration.
pub fn config_from(p: &ParamTable) -> SwitcherConfig {
    p.config().controller.switcher.clone()
}

/// The cascade configuration the parameters describe.
pub fn cascade_config_from(p: &ParamTable) -> CascadeConfig {
    p.config().controller.switcher.cascade.clone()
}

/// The cheap checks of a configuration (no terminal sets, no QPs): what PARAM_SET can refuse at
/// once. A configuration that passes may still fail to build; that failure is reverted later.
pub fn precheck(p: &ParamTable) -> Result<(), String> {
    let cfg = &p.config().controller.switcher;
    cfg.cascade.validate().map_err(|e| e.to_string())
}

/// The parameters in which `p` differs from `base` that change the controller configuration
/// (indices in `params::defs::DEFS` order).
pub fn controller_differences(p: &ParamTable, base: &ParamTable) -> Vec<usize> {
    let cfg = &p.config().controller.switcher;
    (0..p.len())
        .filter(|&i| {
            let (b, v) = (base.value(i), p.value(i));
            if b == v {
                return false;
            }
            let mut q = p.clone();
            q.restore(i, b);
            q.config().controller.switcher != *cfg
        })
        .collect()
}

/// What finishing a build did, for the vehicle to announce.
#[derive(Clone, Debug, PartialEq)]
pub enum Installed {
    /// A build for a configuration that has changed since: dropped (the latest is built next).
    Stale,
    /// The new controller flies.
    Rebuilt {
        /// Its running number (builds started so far).
        build: u64,
        /// The parameters it changed (indices).
        changed: Vec<usize>,
    },
    /// The build failed: the previous controller keeps flying and these parameters were set
    /// back to the values it was built from.
    Failed {
        /// Why.
        error: String,
        /// Parameters set back (indices).
        reverted: Vec<usize>,
    },
}

/// The controller from parameters to the flying instance.
pub struct Lifecycle {
    flying: Option<Controller>,
    /// The parameter values the flying controller was built from.
    built_from: ParamTable,
    /// What the parameters ask for, when it differs from the flying one.
    wanted: Option<SwitcherConfig>,
    /// The build in flight (at most one).
    building: Option<SwitcherConfig>,
    started: u64,
    /// The flying controller panicked: rebuild it even if the configuration is unchanged.
    poisoned: bool,
}

impl std::fmt::Debug for Lifecycle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lifecycle")
            .field("flying", &self.flying)
            .field("wanted", &self.wanted.is_some())
            .field("building", &self.building.is_some())
            .field("started", &self.started)
            .finish()
    }
}

impl Lifecycle {
    /// Build synchronously from `p` (before the shell reports "listening"). When the set cannot
    /// be built, the controller parameters that differ from their defaults are set back to the
    /// defaults and the build is retried: a saved set can never make a crash loop. Returns the
    /// warnings and the indices of the parameters set back.
    pub fn start(p: &mut ParamTable) -> (Self, Vec<String>, Vec<usize>) {
        Self::start_with(p, Controller::new)
    }

    /// [`Lifecycle::start`] with another builder (tests: one that fails on purpose).
    pub fn start_with(
        p: &mut ParamTable,
        build: impl Fn(&SwitcherConfig) -> Result<Controller, String>,
    ) -> (Self, Vec<String>, Vec<usize>) {
        let mut warnings = vec![];
        let mut reverted = vec![];
        let first = build(&config_from(p));
        let flying = match first {
            Ok(c) => Some(c),
            Err(e) => {
                // The defaults of the table's own profile (the profile itself is kept).
                let defaults = p.profile_defaults();
                reverted = controller_differences(p, &defaults);
                let names: Vec<&str> = reverted.iter().map(|&i| p.name(i)).collect();
                for &i in &reverted {
                    p.restore(i, defaults.value(i));
                }
                warnings.push(format!(
                    "saved controller parameters cannot be built ({e}); {} set back to defaults",
                    names.join(", ")
                ));
                match build(&config_from(p)) {
                    Ok(c) => Some(c),
                    Err(e) => {
                        warnings.push(format!("controller cannot be built: {e}"));
                        None
                    }
                }
            }
        };
        let s = Self {
            flying,
            built_from: p.clone(),
            wanted: None,
            building: None,
            started: 0,
            poisoned: false,
        };
        (s, warnings, reverted)
    }

    /// The flying controller.
    pub fn flying(&self) -> Option<&Controller> {
        self.flying.as_ref()
    }

    /// The flying controller, to step it.
    pub fn flying_mut(&mut self) -> Option<&mut Controller> {
        self.flying.as_mut()
    }

    /// Builds started off the loop so far.
    pub fn rebuilds_started(&self) -> u64 {
        self.started
    }

    /// The parameters changed: remember the configuration they ask for.
    pub fn on_params(&mut self, p: &ParamTable) {
        let cfg = config_from(p);
        let same = self.flying.as_ref().is_some_and(|c| c.config() == &cfg);
        self.wanted = (!same || self.poisoned).then_some(cfg);
    }

    /// The configuration to build off the loop now, if one is wanted and none is in flight.
    /// Coalesces: while a build runs, any number of changes cost one more build, of the latest.
    pub fn take_request(&mut self) -> Option<SwitcherConfig> {
        if self.building.is_some() {
            return None;
        }
        let cfg = self.wanted.clone()?;
        self.building = Some(cfg.clone());
        self.started += 1;
        Some(cfg)
    }

    /// A build finished. Installed when it is still the wanted configuration; on failure the
    /// parameters that made it are set back in `p` to the flying controller's values.
    pub fn install(
        &mut self,
        cfg: SwitcherConfig,
        built: Result<Controller, String>,
        p: &mut ParamTable,
    ) -> Installed {
        if self.building.as_ref() == Some(&cfg) {
            self.building = None;
        }
        if self.wanted.as_ref() != Some(&cfg) {
            return Installed::Stale;
        }
        self.wanted = None;
        match built {
            Ok(c) => {
                self.flying = Some(c);
                self.poisoned = false;
                let changed = controller_differences(p, &self.built_from);
                self.built_from = p.clone();
                Installed::Rebuilt {
                    build: self.started,
                    changed,
                }
            }
            Err(error) => {
                let reverted = controller_differences(p, &self.built_from);
                for &i in &reverted {
                    p.restore(i, self.built_from.value(i));
                }
                Installed::Failed { error, reverted }
            }
        }
    }

    /// The flying controller panicked: its state is suspect, so build a fresh one of the same
    /// configuration (unless another is already wanted).
    pub fn rebuild_fresh(&mut self) {
        self.poisoned = true;
        if self.wanted.is_none() {
            self.wanted = self.flying.as_ref().map(|c| c.config().clone());
        }
    }

    /// Build the wanted configuration now, on this thread (in-process use without a shell).
    pub fn build_now(&mut self, p: &mut ParamTable) -> Option<Installed> {
        let cfg = self.wanted.clone()?;
        self.building = Some(cfg.clone());
        self.started += 1;
        let r = Controller::new(&cfg);
        Some(self.install(cfg, r, p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(qx_vel: f64) -> ParamTable {
        let mut p = ParamTable::new();
        p.set("MPC_QX_VEL", qx_vel, false).unwrap();
        p
    }

    /// 1 000 weight changes while builds take "seconds" (here: builds finish only at three
    /// points of the flood) cost one build per finish plus the latest, never one per change.
    #[test]
    fn a_flood_of_changes_costs_a_few_builds_and_the_latest_wins() {
        let mut p = ParamTable::new();
        let (mut l, w, r) = Lifecycle::start(&mut p);
        assert!(w.is_empty() && r.is_empty());
        let mut in_flight: Option<SwitcherConfig> = None;
        let mut finished = 0;
        for k in 0..1000 {
            if k == 400 || k == 800 {
                // A stale build finishes: dropped whatever its result.
                let cfg = in_flight.take().expect("a build in flight");
                assert_eq!(
                    l.install(cfg, Err("not built in this test".into()), &mut p),
                    Installed::Stale
                );
                finished += 1;
            }
            p.set("MPC_QX_VEL", 100.0 + k as f64, true).unwrap();
            l.on_params(&p);
            if let Some(cfg) = l.take_request() {
                assert!(in_flight.is_none(), "two builds in flight");
                in_flight = Some(cfg);
            }
        }
        assert_eq!(p.get("MPC_QX_VEL"), 1099.0, "nothing was reverted");
        // The one in flight is stale too; then the latest is built.
        let cfg = in_flight.take().expect("a build in flight");
        assert_eq!(
            l.install(cfg, Err("stale".into()), &mut p),
            Installed::Stale
        );
        let cfg = l.take_request().expect("the latest configuration");
        assert_eq!(cfg.cascade.q_diag[0][2], 1099.0, "the latest wins");
        let built = Controller::new(&cfg);
        assert!(matches!(
            l.install(cfg, built, &mut p),
            Installed::Rebuilt { .. }
        ));
        assert!(l.take_request().is_none(), "nothing left to build");
        assert_eq!(l.rebuilds_started(), finished + 2);
        assert!(l.rebuilds_started() <= 5, "{} builds", l.rebuilds_started());
    }

    #[test]
    fn a_failed_build_sets_its_parameters_back_and_keeps_the_flying_controller() {
        let mut p = table(500.0);
        let (mut l, _, _) = Lifecycle::start(&mut p);
        p.set("MPC_QX_VEL", 7.0, true).unwrap();
        p.set("MIS_TAKEOFF_ALT", 9.0, true).unwrap();
        l.on_params(&p);
        let cfg = l.take_request().unwrap();
        let r = l.install(cfg, Err("terminal set diverged".into()), &mut p);
        let i = ParamTable::index_of("MPC_QX_VEL").unwrap();
        assert_eq!(
            r,
            Installed::Failed {
                error: "terminal set diverged".into(),
                reverted: vec![i]
            }
        );
        assert_eq!(p.get("MPC_QX_VEL"), 500.0, "set back");
        assert_eq!(p.get("MIS_TAKEOFF_ALT"), 9.0, "not a controller parameter");
        assert_eq!(
            l.flying().unwrap().config().cascade.q_diag[0][2],
            500.0,
            "the previous controller flies"
        );
        l.on_params(&p);
        assert!(
            l.take_request().is_none(),
            "nothing wanted after the revert"
        );
    }

    #[test]
    fn an_unbuildable_saved_set_falls_back_to_the_defaults_of_its_controller_parameters() {
        let mut p = table(3.0);
        p.set("MPC_N", 20.0, false).unwrap();
        p.set("MIS_TAKEOFF_ALT", 9.0, false).unwrap();
        // A builder that refuses anything but the defaults' configuration.
        let defaults = config_from(&ParamTable::new());
        let (l, warnings, reverted) = Lifecycle::start_with(&mut p, |c| {
            if *c == defaults {
                Controller::new(c)
            } else {
                Err("refused in this test".into())
            }
        });
        assert!(l.flying().is_some(), "flies with the defaults");
        let idx = |n| ParamTable::index_of(n).unwrap();
        assert_eq!(reverted, vec![idx("MPC_N"), idx("MPC_QX_VEL")]);
        assert_eq!((p.get("MPC_N"), p.get("MPC_QX_VEL")), (50.0, 500.0));
        assert_eq!(p.get("MIS_TAKEOFF_ALT"), 9.0, "not a controller parameter");
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("MPC_N, MPC_QX_VEL"), "{}", warnings[0]);
    }

    #[test]
    fn a_panic_asks_for_a_fresh_build_of_the_same_configuration() {
        let mut p = ParamTable::new();
        let (mut l, _, _) = Lifecycle::start(&mut p);
        l.rebuild_fresh();
        l.on_params(&p); // an unrelated change must not cancel it
        let cfg = l.take_request().expect("a fresh build");
        assert_eq!(&cfg, l.flying().unwrap().config());
        let built = Controller::new(&cfg);
        assert!(matches!(
            l.install(cfg, built, &mut p),
            Installed::Rebuilt { .. }
        ));
        l.on_params(&p);
        assert!(l.take_request().is_none());
    }
}
