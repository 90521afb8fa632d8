//! The MPC of one subsystem: a condensed QP over the whole horizon, built once, re-solved with
//! new vectors each step, with the exact unconstrained shortcut in front of it.
//!
//! Delta formulation (seed section 3.2) around the reference trajectory `(xr_k, wr_k)` of
//! [`super::target`]: `Δx_k = x_k - xr_k`, `Δw_k = w_k - wr_k`, with the delta dynamics
//! `Δx_{k+1} = A Δx_k + B Δw_k + e_k`, `e_k = A xr_k + B (wr_k + d) - xr_{k+1}` (zero for a steady
//! reference). Cost `Σ_{k<N} |Δx_k|²_Q + R Δw_k² + |Δx_N|²_P + ρ Σ s + ε Σ s²` with P the DARE
//! solution. Constraints: the input box shifted by `wr_k` (hard: always satisfiable),
//! `|tilt_k| <= 0.035 + s_k` shifted by the reference tilt at nodes 1..=N (x and y only) and the
//! terminal set `H Δx_N <= h + s_T`. The L1 weight ρ exceeds the multipliers met in practice, so
//! the slacks stay zero whenever the hard problem is feasible (exact penalty); a nonzero slack is
//! counted as a softening. Working in deltas also keeps the objective at the size of the tracking
//! cost, so clarabel's relative gap tolerance means what it says.
//!
//! Condensed, around the unconstrained optimum: the states are eliminated with
//! `Δx_k = f_k + Γ_k Δw` (free response `f`, fixed `Γ_k` whose column j is `A^{k-1-j} B`, j < k),
//! and the moves are written `Δw = Δw* + v` with `Δw*` the unconstrained optimum that the
//! shortcut's Riccati sweep computes anyway (O(N n²)). Then the cost is `½ vᵀ H v + const` with
//! the fixed `H = 2 (R I + Σ_{k<N} Γ_kᵀ Q Γ_k + Γ_Nᵀ P Γ_N)` and q zero for the moves, and every
//! constraint is offset by the unconstrained trajectory `(Δw*, Δx*)`. Decision vector
//! `z = [v_0 .. v_{N-1}, s_1 .. s_N, s_T]` (N counts input moves): 101 variables for x and y
//! instead of the sparse form's 305 with 204 equality rows. Each step rewrites b only. Centring
//! on the unconstrained optimum matters for accuracy as much as for speed: clarabel has no
//! constant term, and the plain condensed objective `½ Δwᵀ H Δw + qᵀ Δw` is the cost less the
//! free response's (up to 1e6 from a tilted start), which makes the relative gap tolerance
//! loose; `½ vᵀ H v` is the constrained cost less the unconstrained one, never larger than the
//! tracking cost itself. The sparse formulation survives as the test reference
//! (`subsystem_sparse_ref.rs`).

use super::invariant::{lqr_constraint_set, maximal_invariant_set, InvariantSet};
use super::lqr::dare;
use super::polytope::{state_constraints, Polytope};
use super::qp::{loop_settings, Qp, QpError, QpOutcome, Triplets};
use super::target::TargetMap;
use super::ControlError;
use nalgebra::{DMatrix, DVector};
use quad_model::{Axis, Params, Subsystem};

/// Linear weight of the slacks (exact penalty), relative to the largest entry of the DARE P: the
/// multipliers of the tilt and terminal rows scale with the cost, so a fixed weight would stop
/// being exact for stiff tunings.
const SLACK_L1_REL: f64 = 100.0;
/// Quadratic weight of the slacks relative to the same scale (keeps the KKT system regular).
const SLACK_L2_REL: f64 = 1.0;
/// A slack above this counts as a softened constraint.
const SLACK_ACTIVE: f64 = 1e-6;

/// Setup of one subsystem MPC.
#[derive(Clone, Debug)]
pub struct SubsystemSetup {
    /// Which subsystem.
    pub axis: Axis,
    /// Control period, s.
    pub ts_s: f64,
    /// Input moves N.
    pub horizon: usize,
    /// Diagonal state weights.
    pub q_diag: Vec<f64>,
    /// Input weight.
    pub r: f64,
    /// Terminal-set input tightening (room for the disturbance target `u_s = -d`), rotor units.
    pub terminal_input_margin: f64,
    /// Clarabel time limit, s.
    pub time_limit_s: f64,
}

/// How the last step's input was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepPath {
    /// The unconstrained optimum met every constraint: no solver call.
    Shortcut,
    /// The QP was solved.
    Qp(QpOutcome),
    /// The QP failed: saturated LQR.
    Fallback(QpOutcome),
}

/// One step's result for one subsystem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubsystemStep {
    /// Virtual input to apply, rotor units.
    pub w: f64,
    /// How it was found.
    pub path: StepPath,
    /// Number of active slacks in the solution.
    pub softened: u32,
    /// Solver iterations (0 on the shortcut).
    pub iterations: u32,
}

/// One subsystem's controller.
#[derive(Debug)]
pub struct SubsystemMpc {
    setup: SubsystemSetup,
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    /// DARE P (row-major), LQR K (u = -Kx).
    p: Vec<f64>,
    k: Vec<f64>,
    /// Terminal set in delta coordinates and how it was found.
    terminal: InvariantSet,
    tilt: Option<(usize, f64, f64)>,
    targets: TargetMap,
    qp: Qp,
    layout: Layout,
    q_vec: Vec<f64>,
    b_vec: Vec<f64>,
    // trajectory and shortcut work buffers
    xr: Vec<f64>,
    ur: Vec<f64>,
    lin: Vec<f64>,
    resid: Vec<f64>,
    ff: Vec<f64>,
    xpred: Vec<f64>,
    tmp: Vec<f64>,
    /// Unconstrained optimal moves `Δw_k` (the QP's moves are relative to them).
    du: Vec<f64>,
    /// When false the QP is always solved (for tests and the benchmark of the QP alone).
    pub shortcut_enabled: bool,
}

#[derive(Clone, Copy, Debug)]
struct Layout {
    horizon: usize,
    s0: usize,
    st: usize,
    n_vars: usize,
    row_tilt: usize,
    row_term: usize,
}

impl SubsystemMpc {
    /// Build the terminal ingredients and the QP (all allocation happens here).
    pub fn new(setup: &SubsystemSetup) -> Result<Self, ControlError> {
        let axis = setup.axis;
        let sub = Subsystem::at_hover(&Params::nominal(), axis);
        let (ad, bd) = sub.discrete(setup.ts_s);
        let n = ad.nrows();
        if setup.q_diag.len() != n
            || setup.q_diag.iter().any(|&q| q.is_nan() || q < 0.0)
            || setup.r.is_nan()
            || setup.r <= 0.0
        {
            return Err(ControlError::Config(format!(
                "{axis:?}: {n} non-negative state weights and r > 0 required"
            )));
        }
        let qm = DMatrix::from_diagonal(&DVector::from_column_slice(&setup.q_diag));
        let rm = DMatrix::from_element(1, 1, setup.r);
        let sol = dare(&ad, &bd, &qm, &rm).ok_or(ControlError::Riccati(axis))?;
        if sol.residual > 1e-6 * sol.p.amax().max(1.0) {
            return Err(ControlError::Riccati(axis));
        }
        let (lo, hi) = axis.input_box();
        let m = setup.terminal_input_margin;
        let input = Polytope::from_bounds(1, &[(0, lo + m, hi - m)]);
        let cons = lqr_constraint_set(&state_constraints(axis), &input, &sol.k);
        let a_cl = &ad - &bd * &sol.k;
        let terminal = maximal_invariant_set(&a_cl, &cons, 500)
            .map_err(|e| ControlError::TerminalSet(axis, e))?;
        let targets = TargetMap::new(axis, &ad, &bd, &sub.a, setup.ts_s)
            .ok_or_else(|| ControlError::Config(format!("{axis:?}: no steady-state target")))?;
        let tilt = axis.state_bounds().first().copied();
        let layout = layout(setup.horizon, tilt.is_some());
        let gammas = input_responses(&ad, &bd, setup.horizon);
        let (p_upper, a_trip, q_vec, b_vec) = build_qp(
            &layout,
            &gammas,
            &setup.q_diag,
            setup.r,
            &sol.p,
            &terminal.set,
            tilt,
            axis.input_box(),
        );
        let qp = Qp::new(
            layout.n_vars,
            &p_upper,
            &q_vec,
            &a_trip,
            &b_vec,
            0,
            loop_settings(setup.time_limit_s),
        )
        .map_err(|e| ControlError::Qp(axis, e))?;
        // one solve at the origin now, so the solver's first-call allocations happen at build
        let mut qp = qp;
        qp.solve(&q_vec, &b_vec)
            .map_err(|e| ControlError::Qp(axis, e))?;
        let nodes = setup.horizon + 1;
        Ok(Self {
            setup: setup.clone(),
            n,
            a: row_major(&ad),
            b: bd.column(0).iter().copied().collect(),
            p: row_major(&sol.p),
            k: sol.k.row(0).iter().copied().collect(),
            terminal,
            tilt,
            targets,
            qp,
            layout,
            q_vec,
            b_vec,
            xr: vec![0.0; nodes * n],
            ur: vec![0.0; setup.horizon],
            lin: vec![0.0; nodes * n],
            resid: vec![0.0; setup.horizon * n],
            ff: vec![0.0; setup.horizon],
            xpred: vec![0.0; nodes * n],
            tmp: vec![0.0; n],
            du: vec![0.0; setup.horizon],
            shortcut_enabled: true,
        })
    }

    /// The terminal set (delta coordinates around the reference at node N).
    pub fn terminal_set(&self) -> &InvariantSet {
        &self.terminal
    }

    /// The setup it was built with.
    pub fn setup(&self) -> &SubsystemSetup {
        &self.setup
    }

    /// LQR gain row (u = -K x).
    pub fn lqr_gain(&self) -> &[f64] {
        &self.k
    }

    /// Predicted states of the last shortcut step (node-major), for tests.
    pub fn predicted_states(&self) -> &[f64] {
        &self.xpred
    }

    /// One step: `x0` the subsystem state, `r` the output reference at the N+1 nodes, `d` the
    /// disturbance estimate in rotor units. No allocation.
    pub fn step(&mut self, x0: &[f64], r: &[f64], d: f64) -> SubsystemStep {
        debug_assert_eq!(r.len(), self.setup.horizon + 1);
        self.targets.trajectory(r, d, &mut self.xr, &mut self.ur);
        self.reference_residuals(d);
        let n = self.n;
        let unconstrained_ok = self.unconstrained(x0);
        if self.shortcut_enabled && unconstrained_ok {
            return SubsystemStep {
                w: self.ur[0] + self.ff[0] - dot_diff(&self.k, x0, &self.xr[..n]),
                path: StepPath::Shortcut,
                softened: 0,
                iterations: 0,
            };
        }
        self.fill_b();
        let (lo, hi) = self.setup.axis.input_box();
        let outcome = match self.qp.solve(&self.q_vec, &self.b_vec) {
            Ok(o) => o,
            Err(QpError::Setup(_) | QpError::Update(_)) => QpOutcome::Failed,
        };
        let iterations = self.qp.last_iterations;
        if outcome.usable() {
            let z = self.qp.x();
            let softened = (self.layout.s0..self.layout.n_vars)
                .filter(|&i| z[i] > SLACK_ACTIVE)
                .count() as u32;
            SubsystemStep {
                w: (self.ur[0] + self.du[0] + z[0]).clamp(lo, hi),
                path: StepPath::Qp(outcome),
                softened,
                iterations,
            }
        } else {
            let w = (self.ur[0] - dot_diff(&self.k, x0, &self.xr[..n])).clamp(lo, hi);
            SubsystemStep {
                w,
                path: StepPath::Fallback(outcome),
                softened: 0,
                iterations,
            }
        }
    }

    /// `e_k = A xr_k + B (wr_k + d) - xr_{k+1}`: how far the reference trajectory is from being
    /// a solution of the model (zero for a steady reference), the offset of the delta dynamics.
    fn reference_residuals(&mut self, d: f64) {
        let n = self.n;
        for k in 0..self.setup.horizon {
            for i in 0..n {
                let ax: f64 = (0..n).map(|j| self.a[i * n + j] * self.xr[k * n + j]).sum();
                self.resid[k * n + i] =
                    ax + self.b[i] * (self.ur[k] + d) - self.xr[(k + 1) * n + i];
            }
        }
    }

    /// The finite-horizon LQR in delta coordinates (stationary Riccati because P_N = P): affine
    /// terms backwards, then the prediction forwards. True when it meets every constraint, in
    /// which case it is the QP's optimum (all slacks zero, every inequality inactive).
    fn unconstrained(&mut self, x0: &[f64]) -> bool {
        let (n, big_n) = (self.n, self.setup.horizon);
        let s = self.setup.r + quad(&self.p, &self.b, &self.b, n);
        self.lin[big_n * n..].iter_mut().for_each(|v| *v = 0.0);
        for k in (0..big_n).rev() {
            let next = (k + 1) * n;
            let e = &self.resid[k * n..(k + 1) * n];
            // g_k = -(B'P e_k + B' lin_{k+1}) / S
            let bpe = quad(&self.p, &self.b, e, n);
            let g = -(bpe + dot(&self.b, &self.lin[next..next + n])) / s;
            self.ff[k] = g;
            // lin_k = Acl' (P (B g + e) + lin_{k+1}) - K' R g
            for i in 0..n {
                let pc: f64 = (0..n)
                    .map(|j| self.p[i * n + j] * (self.b[j] * g + e[j]))
                    .sum();
                self.tmp[i] = pc + self.lin[next + i];
            }
            let btv = dot(&self.b, &self.tmp);
            for i in 0..n {
                // Acl' v = A' v - K' (B' v)
                let atv: f64 = (0..n).map(|j| self.a[j * n + i] * self.tmp[j]).sum();
                self.lin[k * n + i] = atv - self.k[i] * btv - self.k[i] * self.setup.r * g;
            }
        }
        // forward prediction of the deltas and the constraint check in absolute terms
        let (lo, hi) = self.setup.axis.input_box();
        for ((p, x), r) in self.xpred[..n].iter_mut().zip(x0).zip(&self.xr[..n]) {
            *p = x - r;
        }
        // the whole horizon even after a violation: the QP is posed around this trajectory
        let mut ok = true;
        for k in 0..big_n {
            let du = self.ff[k] - dot(&self.k, &self.xpred[k * n..(k + 1) * n]);
            self.du[k] = du;
            let w = du + self.ur[k];
            ok &= (lo..=hi).contains(&w);
            for i in 0..n {
                let ax: f64 = (0..n)
                    .map(|j| self.a[i * n + j] * self.xpred[k * n + j])
                    .sum();
                self.xpred[(k + 1) * n + i] = ax + self.b[i] * du + self.resid[k * n + i];
            }
            if let Some((ti, tlo, thi)) = self.tilt {
                let t = self.xpred[(k + 1) * n + ti] + self.xr[(k + 1) * n + ti];
                ok &= (tlo..=thi).contains(&t);
            }
        }
        let set = &self.terminal.set;
        ok && (0..set.n_rows()).all(|r| {
            let v: f64 = (0..n)
                .map(|j| set.h[(r, j)] * self.xpred[big_n * n + j])
                .sum();
            v <= set.k[r]
        })
    }

    /// The per-step part of b, around the unconstrained trajectory `(du, xpred)` that
    /// `unconstrained` left behind: the input box, tilt and terminal offsets less that trajectory
    /// (q never changes: it is zero for the moves).
    fn fill_b(&mut self) {
        let l = self.layout;
        let (n, big_n) = (self.n, l.horizon);
        let (lo, hi) = self.setup.axis.input_box();
        for k in 0..big_n {
            let w = self.ur[k] + self.du[k];
            self.b_vec[2 * k] = hi - w;
            self.b_vec[2 * k + 1] = w - lo;
        }
        if let Some((ti, tlo, thi)) = self.tilt {
            for k in 0..big_n {
                let t = self.xr[(k + 1) * n + ti] + self.xpred[(k + 1) * n + ti];
                self.b_vec[l.row_tilt + 3 * k] = thi - t;
                self.b_vec[l.row_tilt + 3 * k + 1] = t - tlo;
            }
        }
        let set = &self.terminal.set;
        let x_n = &self.xpred[big_n * n..];
        for r in 0..set.n_rows() {
            let hx: f64 = (0..n).map(|j| set.h[(r, j)] * x_n[j]).sum();
            self.b_vec[l.row_term + r] = set.k[r] - hx;
        }
    }
}

fn layout(horizon: usize, has_tilt: bool) -> Layout {
    let s0 = horizon;
    let st = s0 + if has_tilt { horizon } else { 0 };
    let row_tilt = 2 * horizon;
    Layout {
        horizon,
        s0,
        st,
        n_vars: st + 1,
        row_tilt,
        row_term: row_tilt + if has_tilt { 3 * horizon } else { 0 },
    }
}

/// `Γ_0 .. Γ_N` (each n × N): `Γ_{k+1} = A Γ_k + B e_kᵀ`, so column j of `Γ_k` is `A^{k-1-j} B`
/// for j < k and zero otherwise.
fn input_responses(a: &DMatrix<f64>, b: &DMatrix<f64>, horizon: usize) -> Vec<DMatrix<f64>> {
    let n = a.nrows();
    let mut out = vec![DMatrix::zeros(n, horizon)];
    for k in 0..horizon {
        let mut g = a * &out[k];
        g.column_mut(k).copy_from(&b.column(0));
        out.push(g);
    }
    out
}

/// The fixed QP data: P (upper), A, and the initial q and b (the per-step parts are overwritten
/// by `fill_b`). Only structurally nonzero entries of Γ are stored (`Γ_k` column j for
/// j < k), but every one of those is kept even when it is zero: the pattern is fixed.
#[allow(clippy::too_many_arguments)]
fn build_qp(
    l: &Layout,
    gammas: &[DMatrix<f64>],
    q: &[f64],
    r: f64,
    p: &DMatrix<f64>,
    term: &Polytope,
    tilt: Option<(usize, f64, f64)>,
    input_box: (f64, f64),
) -> (Triplets, Triplets, Vec<f64>, Vec<f64>) {
    let big_n = l.horizon;
    // H = 2 (R I + Σ_{k=1}^{N-1} Γ_kᵀ Q Γ_k + Γ_Nᵀ P Γ_N)
    let qm = DMatrix::from_diagonal(&DVector::from_column_slice(q));
    let mut h = DMatrix::from_diagonal_element(big_n, big_n, r);
    for g in &gammas[1..big_n] {
        h += g.transpose() * &qm * g;
    }
    let g_n = &gammas[big_n];
    h += g_n.transpose() * p * g_n;
    let mut pu = Triplets::new();
    for j in 0..big_n {
        for i in 0..=j {
            pu.push((i, j, (h[(i, j)] + h[(j, i)])));
        }
    }
    let mut qv = vec![0.0; l.n_vars];
    let scale = p.amax().max(1.0);
    for (s, qs) in qv.iter_mut().enumerate().skip(l.s0) {
        pu.push((s, s, SLACK_L2_REL * scale));
        *qs = SLACK_L1_REL * scale;
    }
    let mut at = Triplets::new();
    let n_rows = l.row_term + term.n_rows() + 1;
    let mut bv = vec![0.0; n_rows];
    // input box (hard)
    let (lo, hi) = input_box;
    for k in 0..big_n {
        at.push((2 * k, k, 1.0));
        bv[2 * k] = hi;
        at.push((2 * k + 1, k, -1.0));
        bv[2 * k + 1] = -lo;
    }
    // tilt at nodes 1..=N, softened by s_k >= 0
    if let Some((ti, tlo, thi)) = tilt {
        for k in 0..big_n {
            let row = l.row_tilt + 3 * k;
            let g = &gammas[k + 1];
            for j in 0..=k {
                at.push((row, j, g[(ti, j)]));
                at.push((row + 1, j, -g[(ti, j)]));
            }
            let s = l.s0 + k;
            at.push((row, s, -1.0));
            bv[row] = thi;
            at.push((row + 1, s, -1.0));
            bv[row + 1] = -tlo;
            at.push((row + 2, s, -1.0));
        }
    }
    // terminal set around the reference at node N, softened by s_T >= 0
    let hg = &term.h * g_n;
    for rr in 0..term.n_rows() {
        for j in 0..big_n {
            at.push((l.row_term + rr, j, hg[(rr, j)]));
        }
        at.push((l.row_term + rr, l.st, -1.0));
        bv[l.row_term + rr] = term.k[rr];
    }
    at.push((l.row_term + term.n_rows(), l.st, -1.0));
    (pu, at, qv, bv)
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn dot_diff(k: &[f64], x: &[f64], xr: &[f64]) -> f64 {
    k.iter()
        .zip(x.iter().zip(xr))
        .map(|(k, (x, r))| k * (x - r))
        .sum()
}

/// `uᵀ M v` for row-major `M`.
fn quad(m: &[f64], u: &[f64], v: &[f64], n: usize) -> f64 {
    (0..n)
        .map(|i| u[i] * (0..n).map(|j| m[i * n + j] * v[j]).sum::<f64>())
        .sum()
}

#[cfg(test)]
#[path = "subsystem_sparse_ref.rs"]
mod sparse_ref;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::CascadeConfig;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn mat(v: &[f64], rows: usize) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, v.len() / rows, v)
    }

    /// The condensed QP must have the optimum of the sparse one (states as variables) it
    /// replaced: the applied input, on random states that do and do not activate the
    /// tilt, input and terminal constraints, with moving references and disturbances.
    #[test]
    fn condensed_qp_equals_the_sparse_formulation() {
        let c = CascadeConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for axis in Axis::ALL {
            let i = axis.index();
            let setup = SubsystemSetup {
                axis,
                ts_s: c.ts_s,
                horizon: c.horizon,
                q_diag: c.q_diag[i].clone(),
                r: c.r[i],
                terminal_input_margin: c.terminal_input_margin[i],
                time_limit_s: 100.0,
            };
            let mut mpc = SubsystemMpc::new(&setup).unwrap();
            mpc.shortcut_enabled = false;
            let n = mpc.n;
            let mut reference = sparse_ref::SparseReference::new(
                &mat(&mpc.a, n),
                &DMatrix::from_column_slice(n, 1, &mpc.b),
                &setup.q_diag,
                setup.r,
                &mat(&mpc.p, n),
                &mpc.terminal.set,
                mpc.tilt,
                axis.input_box(),
                setup.horizon,
            );
            let (mut compared, mut constrained, mut softened) = (0, 0, 0);
            for _ in 0..40 {
                let x0: Vec<f64> = match n {
                    4 => vec![
                        rng.gen_range(-0.1..0.1),
                        rng.gen_range(-0.03..0.03),
                        rng.gen_range(-0.5..0.5),
                        rng.gen_range(-3.0..3.0),
                    ],
                    _ => vec![rng.gen_range(-0.6..0.6), rng.gen_range(-3.0..3.0)],
                };
                let r0: f64 = rng.gen_range(-0.5..0.5);
                let v: f64 = rng.gen_range(-0.2..0.2);
                let refs: Vec<f64> = (0..=setup.horizon)
                    .map(|k| r0 + v * setup.ts_s * k as f64)
                    .collect();
                let d = rng.gen_range(-0.02..0.02);
                let out = mpc.step(&x0, &refs, d);
                // hard-feasible problems only: with a slack active the L1 weight dominates the
                // objective and the gap tolerance no longer pins the input down to 1e-5
                let StepPath::Qp(QpOutcome::Optimal) = out.path else {
                    continue;
                };
                if out.softened > 0 {
                    softened += 1;
                    continue;
                }
                let dx0: Vec<f64> = x0.iter().zip(&mpc.xr[..n]).map(|(x, r)| x - r).collect();
                let Some(sparse) = reference.solve(&dx0, &mpc.xr, &mpc.ur, &mpc.resid) else {
                    continue;
                };
                compared += 1;
                let dense: Vec<f64> = (0..setup.horizon)
                    .map(|k| mpc.du[k] + mpc.qp.x()[k])
                    .collect();
                // the applied move to the shortcut test's tolerance; the later moves are
                // determined only as well as the gap tolerance allows, so a sanity bound
                assert!(
                    (dense[0] - sparse[0]).abs() < 1e-5,
                    "{axis:?}: condensed {} vs sparse {}",
                    dense[0],
                    sparse[0]
                );
                for (k, (a, b)) in dense.iter().zip(&sparse).enumerate() {
                    assert!((a - b).abs() < 0.1, "{axis:?} move {k}: {a} vs {b}");
                }
                // the sample exercised a constraint when the unconstrained optimum differs
                if !mpc.unconstrained(&x0) {
                    constrained += 1;
                }
            }
            assert!(
                compared >= 20,
                "{axis:?}: only {compared} comparisons ({softened} softened)"
            );
            assert!(constrained >= 5, "{axis:?}: only {constrained} constrained");
        }
    }
}
