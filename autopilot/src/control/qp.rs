//! The clarabel wrapper: a QP built once with a fixed sparsity pattern, then re-solved with new
//! `q` and `b` every step; and the small LPs of the terminal-set computation.
//!
//! clarabel's problem is `min ½ zᵀPz + qᵀz  s.t.  Az + s = b, s ∈ K`; here K is always a zero cone
//! (equalities) followed by a nonnegative cone (inequalities `Az <= b`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Sparse entries `(row, col, value)`.
pub type Triplets = Vec<(usize, usize, f64)>;

/// What one solve produced, in our terms: every `SolverStatus` maps to exactly one of these.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpOutcome {
    /// Solved to full accuracy.
    Optimal,
    /// Solved to reduced accuracy; the solution is still used.
    Degraded,
    /// The constraints cannot be met (with soft constraints this means bad data).
    Infeasible,
    /// Iteration or time limit, numerical trouble: the solution must not be used.
    Failed,
}

impl QpOutcome {
    /// The policy table for clarabel's status.
    pub fn from_status(status: SolverStatus) -> Self {
        match status {
            SolverStatus::Solved => QpOutcome::Optimal,
            SolverStatus::AlmostSolved => QpOutcome::Degraded,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => QpOutcome::Infeasible,
            SolverStatus::Unsolved
            | SolverStatus::MaxIterations
            | SolverStatus::MaxTime
            | SolverStatus::NumericalError
            | SolverStatus::InsufficientProgress
            | SolverStatus::CallbackTerminated => QpOutcome::Failed,
        }
    }

    /// True when the primal solution may be applied.
    pub fn usable(self) -> bool {
        matches!(self, QpOutcome::Optimal | QpOutcome::Degraded)
    }
}

/// Errors setting up a QP (only at build time).
#[derive(Debug, thiserror::Error)]
pub enum QpError {
    /// clarabel refused the problem data or settings.
    #[error("clarabel setup failed: {0}")]
    Setup(String),
    /// clarabel refused a vector update (sparsity or presolve problem: a programming error).
    #[error("clarabel data update refused: {0}")]
    Update(String),
}

/// clarabel 0.11 checks `time_limit` against the sum of all of its timers, and only the "solve"
/// timer is reset per solve: "setup" (the build) always counts, and "post-process" adds up over
/// every solve the solver object has ever done (Clarabel.rs issue #233). A solver re-solved every
/// control period thus sees its limit shrink solve by solve until every solve ends `MaxTime` on its
/// first iteration (about 64 square missions at `MPC_SOLVE_FRAC` 0.5 on a loaded machine): call
/// this before each solve so the limit counts that solve alone. In place, no allocation.
pub fn restart_clock(solver: &mut DefaultSolver<f64>) {
    if let Some(t) = solver.timers.as_mut() {
        for key in CLARABEL_TOP_TIMERS {
            t.reset_timer(key);
        }
    }
}

/// clarabel's top-level timers ("solve" is also reset by clarabel itself; resetting it here
/// leaves the clock at zero, which the tests check, so a new top-level timer in a later clarabel
/// cannot slip in unnoticed).
const CLARABEL_TOP_TIMERS: [&str; 3] = ["setup", "solve", "post-process"];

/// Settings for a solver that is updated in place every control period.
pub fn loop_settings(time_limit_s: f64) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .time_limit(time_limit_s)
        .max_iter(60)
        // measured: about 40 % faster per solve on these QPs, and the shortcut still agrees
        // with the QP to 1e-5 (tests/lmpc_linear.rs)
        .iterative_refinement_enable(false)
        .build()
        .expect("static clarabel settings are valid")
}

fn csc(rows: usize, cols: usize, t: &[(usize, usize, f64)]) -> CscMatrix<f64> {
    let (i, j, v) = t.iter().fold(
        (Vec::new(), Vec::new(), Vec::new()),
        |(mut i, mut j, mut v), &(r, c, x)| {
            i.push(r);
            j.push(c);
            v.push(x);
            (i, j, v)
        },
    );
    CscMatrix::new_from_triplets(rows, cols, i, j, v)
}

/// One QP with fixed P and A; only `q` and `b` change between solves.
pub struct Qp {
    solver: DefaultSolver<f64>,
    n_vars: usize,
    n_rows: usize,
    // owned copies: clarabel's update takes a sized container
    q: Vec<f64>,
    b: Vec<f64>,
    /// Iterations of the last solve.
    pub last_iterations: u32,
}

impl std::fmt::Debug for Qp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Qp")
            .field("n_vars", &self.n_vars)
            .field("n_rows", &self.n_rows)
            .finish()
    }
}

impl Qp {
    /// Build the solver once. `p_upper` holds the upper triangle of P; the first `n_eq` rows of
    /// `a` are equalities, the rest `<=` inequalities.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n_vars: usize,
        p_upper: &[(usize, usize, f64)],
        q: &[f64],
        a: &[(usize, usize, f64)],
        b: &[f64],
        n_eq: usize,
        settings: DefaultSettings<f64>,
    ) -> Result<Self, QpError> {
        let n_rows = b.len();
        debug_assert!(p_upper.iter().all(|&(r, c, _)| r <= c));
        let p = csc(n_vars, n_vars, p_upper);
        let a = csc(n_rows, n_vars, a);
        let cones = [
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_rows - n_eq),
        ];
        let solver = DefaultSolver::new(&p, q, &a, b, &cones, settings)
            .map_err(|e| QpError::Setup(e.to_string()))?;
        if !solver.is_data_update_allowed() {
            return Err(QpError::Setup("data updates not allowed".into()));
        }
        Ok(Self {
            solver,
            n_vars,
            n_rows,
            q: q.to_vec(),
            b: b.to_vec(),
            last_iterations: 0,
        })
    }

    /// Number of decision variables.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Replace q and b (same lengths as at build time) and solve.
    pub fn solve(&mut self, q: &[f64], b: &[f64]) -> Result<QpOutcome, QpError> {
        debug_assert_eq!(q.len(), self.n_vars);
        debug_assert_eq!(b.len(), self.n_rows);
        self.q.copy_from_slice(q);
        self.b.copy_from_slice(b);
        self.solver
            .update_q(&self.q)
            .map_err(|e| QpError::Update(e.to_string()))?;
        self.solver
            .update_b(&self.b)
            .map_err(|e| QpError::Update(e.to_string()))?;
        restart_clock(&mut self.solver);
        self.solver.solve();
        self.last_iterations = self.solver.solution.iterations;
        Ok(QpOutcome::from_status(self.solver.solution.status))
    }

    /// Primal solution of the last solve.
    pub fn x(&self) -> &[f64] {
        &self.solver.solution.x
    }

    /// Row multipliers of the last solve (`>= 0` on the inequality rows).
    pub fn z(&self) -> &[f64] {
        &self.solver.solution.z
    }

    /// Row slacks `b - Az` of the last solve (`>= 0` on the inequality rows).
    pub fn s(&self) -> &[f64] {
        &self.solver.solution.s
    }
}

/// `max cᵀz s.t. Hz <= h` for the terminal-set computation (built fresh; setup-time only):
/// the optimal value and a maximiser; `None` when the LP is unbounded, infeasible or failed.
pub fn lp_max(c: &[f64], h_rows: &[Vec<f64>], h: &[f64]) -> Option<(f64, Vec<f64>)> {
    let n = c.len();
    let mut a = Triplets::new();
    for (r, row) in h_rows.iter().enumerate() {
        for (col, &v) in row.iter().enumerate() {
            if v != 0.0 {
                a.push((r, col, v));
            }
        }
    }
    let q: Vec<f64> = c.iter().map(|v| -v).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .expect("static clarabel settings are valid");
    let p = csc(n, n, &[]);
    let a = csc(h.len(), n, &a);
    let cones = [SupportedConeT::NonnegativeConeT(h.len())];
    let mut solver = DefaultSolver::new(&p, &q, &a, h, &cones, settings).ok()?;
    solver.solve();
    match QpOutcome::from_status(solver.solution.status) {
        QpOutcome::Optimal | QpOutcome::Degraded => {
            Some((-solver.solution.obj_val, solver.solution.x.clone()))
        }
        QpOutcome::Infeasible | QpOutcome::Failed => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min (z0-1)² + (z1-2)² s.t. z0 + z1 = 1, z0 >= 0.2: optimum (0.2, 0.8) (free: (0, 1)).
    fn small_qp() -> (Triplets, Triplets) {
        let p = vec![(0, 0, 2.0), (1, 1, 2.0)];
        let a = vec![(0, 0, 1.0), (0, 1, 1.0), (1, 0, -1.0)];
        (p, a)
    }

    #[test]
    fn updated_solver_matches_a_fresh_one() {
        let (p, a) = small_qp();
        let mut qp = Qp::new(
            2,
            &p,
            &[-2.0, -4.0],
            &a,
            &[1.0, -0.2],
            1,
            loop_settings(1.0),
        )
        .unwrap();
        assert_eq!(
            qp.solve(&[-2.0, -4.0], &[1.0, -0.2]).unwrap(),
            QpOutcome::Optimal
        );
        assert!((qp.x()[0] - 0.2).abs() < 1e-6 && (qp.x()[1] - 0.8).abs() < 1e-6);
        // new data: target (3, 0), sum 2, z0 >= -5 -> optimum (2.5, -0.5)
        let (q2, b2) = ([-6.0, 0.0], [2.0, 5.0]);
        qp.solve(&q2, &b2).unwrap();
        let mut fresh = Qp::new(2, &p, &q2, &a, &b2, 1, loop_settings(1.0)).unwrap();
        fresh.solve(&q2, &b2).unwrap();
        for i in 0..2 {
            assert!((qp.x()[i] - fresh.x()[i]).abs() < 1e-7);
        }
        assert!((qp.x()[0] - 2.5).abs() < 1e-6);
    }

    /// The root cause of the vehicle that degraded after about 64 missions: clarabel's clock keeps
    /// the work of earlier solves, so a long-lived solver's time limit runs out before it starts.
    /// Here the clock is given 0.6 s of earlier work (what some 10^5 solves leave behind) and the
    /// next solve, a few microseconds of work, must still get its whole 0.5 s.
    #[test]
    fn the_time_limit_counts_this_solve_only() {
        let (p, a) = small_qp();
        let (q, b) = ([-2.0, -4.0], [1.0, -0.2]);
        let mut qp = Qp::new(2, &p, &q, &a, &b, 1, loop_settings(0.5)).unwrap();
        assert_eq!(qp.solve(&q, &b).unwrap(), QpOutcome::Optimal);
        let t = qp
            .solver
            .timers
            .as_mut()
            .expect("clarabel keeps its timers");
        t.start_as_current("post-process");
        std::thread::sleep(std::time::Duration::from_millis(600));
        t.stop_current();
        assert_eq!(qp.solve(&q, &b).unwrap(), QpOutcome::Optimal);
    }

    /// Whatever clarabel times, nothing of it is left when a solve starts (a new top-level timer
    /// in a later clarabel would show up here).
    #[test]
    fn the_clock_reads_zero_before_every_solve() {
        let (p, a) = small_qp();
        let (q, b) = ([-2.0, -4.0], [1.0, -0.2]);
        let mut qp = Qp::new(2, &p, &q, &a, &b, 1, loop_settings(0.5)).unwrap();
        for _ in 0..200 {
            qp.solve(&q, &b).unwrap();
        }
        restart_clock(&mut qp.solver);
        let left = qp.solver.timers.as_ref().map(|t| t.total_time());
        assert_eq!(left, Some(std::time::Duration::ZERO));
    }

    #[test]
    fn infeasible_problem_is_reported_not_panicked() {
        let p = vec![(0, 0, 1.0)];
        // z <= -1 and -z <= -1 (z >= 1)
        let a = vec![(0, 0, 1.0), (1, 0, -1.0)];
        let mut qp = Qp::new(1, &p, &[0.0], &a, &[-1.0, -1.0], 0, loop_settings(1.0)).unwrap();
        let out = qp.solve(&[0.0], &[-1.0, -1.0]).unwrap();
        assert_eq!(out, QpOutcome::Infeasible);
        assert!(!out.usable());
    }

    #[test]
    fn lp_max_over_a_box() {
        let rows = vec![
            vec![1.0, 0.0],
            vec![-1.0, 0.0],
            vec![0.0, 1.0],
            vec![0.0, -1.0],
        ];
        let (v, z) = lp_max(&[1.0, 2.0], &rows, &[1.0, 1.0, 3.0, 3.0]).unwrap();
        assert!((v - 7.0).abs() < 1e-7, "{v}");
        assert!((z[0] - 1.0).abs() < 1e-6 && (z[1] - 3.0).abs() < 1e-6);
        assert!(
            lp_max(&[1.0, 0.0], &rows[2..], &[3.0, 3.0]).is_none(),
            "unbounded"
        );
    }
}
