//! Flight control: the linear MPC cascade of the seed report and the nonlinear MPC.
//!
//! The public surface the rest of the autopilot uses is [`Cascade`] (built once from a
//! [`CascadeConfig`], then `step`ped every control period with the state estimate and the
//! reference over the horizon) and its [`ControlOutput`].

pub mod lqr;
pub mod nmpc;

use nalgebra::{DMatrix, DVector, Vector3};
use quad_model::{recombine, trim_input, Axis, Input4, Params, State12, Subsystem};

/// One point of the reference trajectory: where the vehicle should be at one sample time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefPoint {
    /// Position in the local ENU frame around home, m.
    pub pos_enu_m: Vector3<f64>,
    /// Yaw (model convention: counter-clockwise from east), rad.
    pub yaw_rad: f64,
}

/// Tuning and structure of the cascade. Setup-only fields (`ts_s`, `horizon`) rebuild the QPs.
#[derive(Clone, Debug, PartialEq)]
pub struct CascadeConfig {
    /// Control period, s.
    pub ts_s: f64,
    /// Horizon N, counted as input moves (N+1 state nodes including the current state).
    pub horizon: usize,
    /// Diagonal state weights per axis in [x, y, z, yaw] order (subsystem state order).
    pub q_diag: [Vec<f64>; 4],
    /// Input weight per axis.
    pub r: [f64; 4],
    /// Poles of the z disturbance observer (discrete, inside the unit circle).
    pub observer_poles: [f64; 3],
}

impl Default for CascadeConfig {
    fn default() -> Self {
        Self {
            ts_s: 0.1,
            horizon: 50,
            q_diag: [vec![1.0; 4], vec![1.0; 4], vec![1.0; 2], vec![1.0; 2]],
            r: [10.0; 4],
            observer_poles: [0.5, 0.6, 0.7],
        }
    }
}

/// What one control step produced.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlOutput {
    /// Rotor commands, clipped to the model's bounds.
    pub u: Input4,
    /// Estimated extra mass from the z disturbance observer, kg (`None` before it has data).
    pub extra_mass_kg: Option<f64>,
    /// Soft-constraint activations in this step (0 when every constraint held).
    pub softened: u32,
    /// True when a solver failed and the documented fallback commanded this step.
    pub fallback: bool,
}

/// The four decoupled controllers and their recombination.
///
/// This first version is the unconstrained LQR of each subsystem around the reference's first
/// point; the constrained MPC with terminal sets replaces it behind the same interface.
#[derive(Clone, Debug)]
pub struct Cascade {
    config: CascadeConfig,
    params: Params,
    gains: [DMatrix<f64>; 4],
}

/// Errors building the controller.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// The Riccati iteration did not converge.
    #[error("Riccati equation for {0:?} did not converge")]
    Riccati(Axis),
    /// A configuration value is out of range.
    #[error("invalid configuration: {0}")]
    Config(String),
}

impl Cascade {
    /// Build every controller once (allocation happens here, not in `step`).
    pub fn new(config: &CascadeConfig) -> Result<Self, ControlError> {
        if !(config.ts_s > 0.0 && config.horizon >= 1) {
            return Err(ControlError::Config(
                "ts_s > 0 and horizon >= 1 required".into(),
            ));
        }
        let params = Params::nominal();
        let mut gains: [DMatrix<f64>; 4] = Default::default();
        for axis in Axis::ALL {
            let (ad, bd) = Subsystem::at_hover(&params, axis).discrete(config.ts_s);
            let q =
                DMatrix::from_diagonal(&DVector::from_column_slice(&config.q_diag[axis.index()]));
            let r = DMatrix::from_element(1, 1, config.r[axis.index()]);
            let sol = lqr::dare(&ad, &bd, &q, &r).ok_or(ControlError::Riccati(axis))?;
            gains[axis.index()] = sol.k;
        }
        Ok(Self {
            config: config.clone(),
            params,
            gains,
        })
    }

    /// The configuration this cascade was built with.
    pub fn config(&self) -> &CascadeConfig {
        &self.config
    }

    /// One control step: `x_est` is the 12-state estimate, `reference` holds the reference at
    /// `now + k Ts` for k = 0..=N (shorter slices repeat their last point).
    pub fn step(&mut self, _now_s: f64, x_est: &State12, reference: &[RefPoint]) -> ControlOutput {
        let r0 = reference.first().copied().unwrap_or(RefPoint {
            pos_enu_m: Vector3::zeros(),
            yaw_rad: 0.0,
        });
        let target = [
            r0.pos_enu_m[0],
            r0.pos_enu_m[1],
            r0.pos_enu_m[2],
            r0.yaw_rad,
        ];
        let mut w = [0.0; 4];
        for axis in Axis::ALL {
            let i = axis.index();
            let s = axis.states();
            let mut dx = DVector::from_iterator(s.len(), s.iter().map(|&k| x_est[k]));
            dx[axis.output_index()] -= target[i];
            let (lo, hi) = axis.input_box();
            w[i] = (-(&self.gains[i] * dx)[0]).clamp(lo, hi);
        }
        let u = recombine(&trim_input(&self.params), &w)
            .map(|v| v.clamp(self.params.u_min, self.params.u_max));
        ControlOutput {
            u,
            extra_mass_kg: None,
            softened: 0,
            fallback: false,
        }
    }
}
