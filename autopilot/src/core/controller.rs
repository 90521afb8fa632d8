//! The position controller the vehicle flies: the linear cascade or the nonlinear MPC, through
//! the NMPC engineer's [`Switcher`] (bumpless transfer, fallback to the cascade). `MPC_CONTROLLER`
//! selects the kind at every step; everything else in the configuration rebuilds it.

use crate::control::nmpc::switcher::{ControllerKind, Source, Switcher, SwitcherConfig};
use crate::control::{ControlOutput, RefPoint};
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
