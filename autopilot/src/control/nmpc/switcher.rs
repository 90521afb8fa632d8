//! Linear / nonlinear selection, fallback and bumpless transfer.
//!
//! Use: build one [`Switcher`] from a [`SwitcherConfig`], call [`Switcher::set_kind`] whenever the
//! `MPC_CONTROLLER` parameter changes (`params::Config`: 0 linear, 1 nonlinear),
//! and [`Switcher::step`] every period exactly like `Cascade::step`.
//!
//! Bumpless transfer: whenever the controller that commands the rotors changes (a parameter
//! switch, or a fallback step after a failed QP and the return from it), the output is
//! slew-limited to `transfer_rate_per_step` per rotor per period (growing 2 % per step, so the
//! transfer always ends) until it has caught up with the new controller's command. The NMPC
//! knows about the limit: it takes over with a converged plan (`warm_start_iterations` SQP
//! iterations at the takeover state), its input-rate cost starts from the last applied command
//! and the slew limit is a hard constraint on all its moves, so it plans with what it can do
//! (a second NMPC instance with slew rows flies during the transfer and hands its plan back).

use super::observer::DisturbanceObserver;
use super::{Disturbance, Nmpc, NmpcConfig, NmpcError, NmpcOutput, NmpcStatus};
use crate::control::{Cascade, CascadeConfig, ControlOutput, RefPoint};
use quad_model::{trim_input, Input4, Params, State12};

/// Which controller the parameter selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerKind {
    /// The linear MPC cascade (`MPC_CONTROLLER = 0`).
    Linear,
    /// The nonlinear MPC (`MPC_CONTROLLER = 1`).
    Nonlinear,
}

/// Which controller produced a step's command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// The linear cascade, selected.
    Linear,
    /// The NMPC.
    Nonlinear,
    /// The linear cascade, because the NMPC's QP failed this step.
    Fallback,
}

/// Both controllers' configurations and the switching behaviour.
#[derive(Clone, Debug, PartialEq)]
pub struct SwitcherConfig {
    /// The linear cascade.
    pub cascade: CascadeConfig,
    /// The NMPC (same `ts_s` as the cascade).
    pub nmpc: NmpcConfig,
    /// Gain of the NMPC's own disturbance observer (fraction of the error removed per period).
    pub observer_gain: f64,
    /// Largest change per rotor per period while a transfer offset decays.
    pub transfer_rate_per_step: f64,
    /// Controller at start.
    pub initial: ControllerKind,
    /// SQP iterations the NMPC runs at the state where it takes over, before its first command.
    pub warm_start_iterations: usize,
}

impl Default for SwitcherConfig {
    fn default() -> Self {
        Self {
            cascade: CascadeConfig::default(),
            nmpc: NmpcConfig::default(),
            observer_gain: 0.3,
            // One normal step: the cascade moves a rotor by up to about 0.25 per period in
            // ordinary flight (0.37 on the letters). A tighter transfer is not gentler: at 0.02
            // a switch that froze the cascade's large differential command took 15 periods to
            // unwind it and flipped the vehicle (fly_in_process switching tests).
            transfer_rate_per_step: 0.25,
            initial: ControllerKind::Linear,
            warm_start_iterations: 5,
        }
    }
}

/// What one step produced.
#[derive(Clone, Debug, PartialEq)]
pub struct SwitcherOutput {
    /// The rotor command to apply, within bounds.
    pub u: Input4,
    /// Which controller commanded.
    pub source: Source,
    /// The NMPC's result when it ran this step.
    pub nmpc: Option<NmpcOutput>,
    /// The cascade's result when it ran this step.
    pub cascade: Option<ControlOutput>,
    /// The disturbance estimate the NMPC predicted with.
    pub disturbance: Disturbance,
    /// True while the output is slew-limited after a change of controller.
    pub transferring: bool,
}

/// Counts for reporting.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SwitcherStats {
    /// Steps commanded by the cascade because it was selected.
    pub linear_steps: u64,
    /// Steps commanded by the NMPC.
    pub nonlinear_steps: u64,
    /// Steps where the NMPC's QP failed and the cascade commanded.
    pub fallbacks: u64,
    /// Changes of the commanding controller.
    pub transfers: u64,
    /// Status of the most recent failed QP.
    pub last_failure: Option<NmpcStatus>,
}

/// Owns the cascade and the NMPC; see the module documentation.
pub struct Switcher {
    cascade: Cascade,
    nmpc: Nmpc,
    /// The same NMPC with slew rows, flying while a takeover is slew-limited.
    takeover: Nmpc,
    plan_in_takeover: bool,
    observer: DisturbanceObserver,
    kind: ControllerKind,
    params: Params,
    rate: f64,
    warm_iterations: usize,
    last_u: Option<Input4>,
    last_source: Option<Source>,
    /// Steps since the commanding controller changed, while the output is still slew-limited.
    transfer: Option<usize>,
    stats: SwitcherStats,
}

impl Switcher {
    /// Build both controllers (all allocation happens here).
    pub fn new(config: &SwitcherConfig) -> Result<Self, NmpcError> {
        if (config.cascade.ts_s - config.nmpc.ts_s).abs() > 1e-12 {
            return Err(NmpcError::Config(
                "cascade and NMPC need the same period".into(),
            ));
        }
        if config.transfer_rate_per_step <= 0.0 {
            return Err(NmpcError::Config(
                "transfer_rate_per_step must be > 0".into(),
            ));
        }
        let cascade =
            Cascade::new(&config.cascade).map_err(|e| NmpcError::Config(e.to_string()))?;
        let nmpc = Nmpc::new(&config.nmpc)?;
        let takeover = Nmpc::new(&NmpcConfig {
            slew_constraints: true,
            ..config.nmpc.clone()
        })?;
        let observer = DisturbanceObserver::new(nmpc.model().clone(), config.observer_gain);
        Ok(Self {
            cascade,
            nmpc,
            takeover,
            plan_in_takeover: false,
            observer,
            kind: config.initial,
            params: Params::nominal(),
            rate: config.transfer_rate_per_step,
            warm_iterations: config.warm_start_iterations,
            last_u: None,
            last_source: None,
            transfer: None,
            stats: SwitcherStats::default(),
        })
    }

    /// A new flight from state `x` (arming): forget every estimate of the last one. The
    /// observers saw the ground hold the vehicle while it was landed (the z estimate winds up to
    /// the edge of the input box, -2.3 kg), and the NMPC's observer holds the last state before the
    /// disarm as its prediction base; carried into the next takeoff they make every flight after
    /// the first start differently. The selected kind and the counts stay.
    pub fn rearm(&mut self, x: &State12) {
        self.cascade.reset(x);
        self.observer.reset();
        self.last_u = None;
        self.last_source = None;
        self.transfer = None;
        self.plan_in_takeover = false;
    }

    /// Select the controller; takes effect at the next step, bumpless.
    pub fn set_kind(&mut self, kind: ControllerKind) {
        self.kind = kind;
    }

    /// The selected controller.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// Step counts, fallbacks and transfers so far.
    pub fn stats(&self) -> SwitcherStats {
        self.stats
    }

    /// The NMPC (for its plan, e.g. in figures).
    pub fn nmpc(&self) -> &Nmpc {
        if self.plan_in_takeover {
            &self.takeover
        } else {
            &self.nmpc
        }
    }

    /// One control period, same contract as `Cascade::step`.
    pub fn step(&mut self, now_s: f64, x_est: &State12, reference: &[RefPoint]) -> SwitcherOutput {
        let u_last = self.last_u.unwrap_or_else(|| trim_input(&self.params));
        let disturbance = self.observer.observe(x_est);
        // The slew allowance of the transfer in progress grows 2 % per step so it always ends.
        let slew = |k: usize| self.rate * 1.02f64.powi(k as i32);
        let mut nmpc_out = None;
        let mut cascade_out = None;
        let (raw, source) = match self.kind {
            ControllerKind::Linear => {
                if self.last_source.is_some_and(|s| s != Source::Linear) {
                    // Its observer has not seen the commands applied meanwhile: re-seed it.
                    self.cascade.reset(x_est);
                }
                let out = self.cascade.step(now_s, x_est, reference);
                let u = out.u;
                cascade_out = Some(out);
                (u, Source::Linear)
            }
            ControllerKind::Nonlinear => {
                let taking_over = self.last_source != Some(Source::Nonlinear);
                let k = if taking_over {
                    0
                } else {
                    self.transfer.unwrap_or(0) + 1
                };
                // While the output is slew-limited, the instance with slew rows flies.
                let use_takeover =
                    (taking_over || self.transfer.is_some()) && self.last_u.is_some();
                if use_takeover != self.plan_in_takeover && !taking_over {
                    if use_takeover {
                        self.takeover.adopt_plan(&self.nmpc);
                    } else {
                        self.nmpc.adopt_plan(&self.takeover);
                    }
                }
                self.plan_in_takeover = use_takeover;
                let nmpc = if use_takeover {
                    self.takeover.set_slew_limit(Some(slew(k)));
                    &mut self.takeover
                } else {
                    &mut self.nmpc
                };
                if taking_over {
                    nmpc.warm_start(
                        x_est,
                        &u_last,
                        reference,
                        &disturbance,
                        self.warm_iterations,
                    );
                } else {
                    nmpc.set_last_input(&u_last);
                }
                nmpc.prepare(reference, &disturbance);
                let out = nmpc.feedback(now_s, x_est);
                let usable = out.status.is_usable();
                let out_status = out.status;
                let u = out.u;
                nmpc_out = Some(out);
                if usable {
                    (u, Source::Nonlinear)
                } else {
                    self.stats.last_failure = Some(out_status);
                    if self.last_source != Some(Source::Fallback) {
                        self.cascade.reset(x_est);
                    }
                    let out = self.cascade.step(now_s, x_est, reference);
                    let u = out.u;
                    cascade_out = Some(out);
                    (u, Source::Fallback)
                }
            }
        };
        match source {
            Source::Linear => self.stats.linear_steps += 1,
            Source::Nonlinear => self.stats.nonlinear_steps += 1,
            Source::Fallback => self.stats.fallbacks += 1,
        }
        if self.last_source.is_some_and(|s| s != source) {
            self.transfer = Some(0);
            self.stats.transfers += 1;
        } else if let Some(k) = self.transfer {
            self.transfer = Some(k + 1);
        }
        let mut u = raw;
        if let (Some(k), Some(_)) = (self.transfer, self.last_u) {
            let d = slew(k);
            let gap = raw - u_last;
            u = u_last + gap.map(|g| g.clamp(-d, d));
            // Caught up: the new controller's own command is strictly inside the band (for the
            // NMPC, the slew bound on its first move is no longer active).
            if gap.amax() < d - 1e-4 {
                self.transfer = None;
            }
        }
        let u = u.map(|v| v.clamp(self.params.u_min, self.params.u_max));
        self.last_u = Some(u);
        self.last_source = Some(source);
        self.observer.record(x_est, &u);
        SwitcherOutput {
            u,
            source,
            nmpc: nmpc_out,
            cascade: cascade_out,
            disturbance,
            transferring: self.transfer.is_some(),
        }
    }
}
