//! The second exact shortcut: the subsystem QP solved on a guessed active set and accepted only
//! with a KKT certificate, so clarabel runs only where the guess fails.
//!
//! Why: along the letters the tilt limit binds on most x/y steps, so the unconstrained shortcut
//! misses them and each miss cost a 16-iteration interior-point solve (≈1.5 ms on an idle core;
//! clarabel spends ≈140 ns per KKT row per iteration here, so the sparse QP cannot get much
//! cheaper). But the active set barely changes between steps: the previous step's set shifted by
//! one stage is nearly always this step's, and checking a guess is cheap.
//!
//! In the moves `Δw` (states eliminated) the QP is `min ½ΔwᵀHΔw + cᵀΔw  s.t.  G Δw <= g` with
//! the constant Hessian `H = 2(ΓᵀQ̄Γ + R I)` of the sparse QP's objective. Its unconstrained
//! minimiser `Δw*` is the Riccati shortcut's, so with `r = g - G Δw*` (the rows' margins along the
//! unconstrained prediction, negative where violated) and an active set `A`:
//! `λ_A = -S_AA⁻¹ r_A`, `S = G H⁻¹ Gᵀ`, and the margins at the candidate are `r + S_{:,A} λ_A`.
//! The candidate is the QP's optimum when every margin is `>= 0`, every `λ >= 0` and the soft rows'
//! multipliers stay within the exact-penalty weight (then all slacks are zero in the soft QP, too);
//! that is the certificate. Only the first move is applied: `Δw_0 = Δw*_0 - (H⁻¹Gᵀ)_{0,A} λ_A`.
//! The guess is refined by a few primal-dual active-set passes (drop negative multipliers, add
//! violated rows); anything not certified within them goes to clarabel. `S` and the first row of
//! `H⁻¹Gᵀ` are built once; a step costs O(|A|³ + m|A|) flops and allocates nothing.
//!
//! Rows (m of them), all in delta coordinates: `0..N` input upper, `N..2N` input lower, then (x and
//! y only) `2N..3N` tilt upper at nodes 1..=N, `3N..4N` tilt lower, then the terminal facets.

use nalgebra::DMatrix;

/// Active-set passes before handing over to clarabel.
const MAX_PASSES: usize = 12;
/// Passes that exchange every offending row at once; later passes change one row at a time.
const FULL_EXCHANGE_PASSES: usize = 6;
/// A margin above `-FEAS_TOL` counts as met (rad, rotor units, unit-normal facets).
const FEAS_TOL: f64 = 1e-9;
/// A multiplier above `-MULT_TOL · max(1, max λ)` counts as non-negative.
const MULT_TOL: f64 = 1e-9;
/// A Cholesky pivot below this fraction of its diagonal entry marks a dependent row.
const PIVOT_REL: f64 = 1e-10;

/// Which soft slack a row's multiplier is charged to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Soft {
    /// Input box: hard.
    Hard,
    /// Tilt at one node (upper and lower share its slack).
    Tilt(usize),
    /// The terminal set (one slack for all facets).
    Terminal,
}

/// Precomputed condensed data and the warm active set of one subsystem.
#[derive(Debug)]
pub struct ActiveSetSolver {
    horizon: usize,
    m: usize,
    /// `S = G H⁻¹ Gᵀ`, row-major m × m.
    s: Vec<f64>,
    /// First row of `H⁻¹ Gᵀ` (the first move's response to each row's multiplier).
    m0: Vec<f64>,
    soft: Vec<Soft>,
    /// Exact-penalty weight: the bound on a soft slack's multiplier sum.
    rho: f64,
    has_tilt: bool,
    // the warm set (rows), the working set and the dense factor buffers
    warm: Vec<usize>,
    active: Vec<usize>,
    in_set: Vec<bool>,
    chol: Vec<f64>,
    lambda: Vec<f64>,
    margin: Vec<f64>,
    group: Vec<f64>,
    /// Passes of the last call (0 when it was not called).
    pub last_passes: u32,
}

impl ActiveSetSolver {
    /// Build from the discrete model `(a, b)`, the weights of the sparse QP's objective, the
    /// terminal set rows `term_h` (delta coordinates), the tilt state index and the penalty
    /// weight. `None` when the condensed Hessian is not positive definite (cannot happen for
    /// `r > 0`; then the caller simply never uses this path).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q_diag: &[f64],
        r: f64,
        p: &DMatrix<f64>,
        term_h: &DMatrix<f64>,
        tilt: Option<usize>,
        horizon: usize,
        rho: f64,
    ) -> Option<Self> {
        let n = a.nrows();
        let big_n = horizon;
        // Γ: Δx_k = Σ_j Γ[k n .. (k+1) n, j] Δw_j (node 0 does not depend on the moves)
        let mut gamma = DMatrix::zeros((big_n + 1) * n, big_n);
        for j in 0..big_n {
            let mut col = b.column(0).into_owned();
            for k in (j + 1)..=big_n {
                gamma.view_mut((k * n, j), (n, 1)).copy_from(&col);
                col = a * col;
            }
        }
        // H = 2 (Γᵀ Q̄ Γ + R I), Q̄ = diag(Q, .., Q, P)
        let mut h = DMatrix::from_diagonal_element(big_n, big_n, 2.0 * r);
        for k in 1..=big_n {
            let g = gamma.rows(k * n, n);
            let w = if k == big_n {
                p.clone()
            } else {
                DMatrix::from_fn(n, n, |i, j| if i == j { q_diag[i] } else { 0.0 })
            };
            h += 2.0 * g.transpose() * w * g;
        }
        let chol = h.cholesky()?;
        // G (m × N)
        let n_tilt = if tilt.is_some() { 2 * big_n } else { 0 };
        let m = 2 * big_n + n_tilt + term_h.nrows();
        let mut g = DMatrix::zeros(m, big_n);
        let mut soft = Vec::with_capacity(m);
        for k in 0..big_n {
            g[(k, k)] = 1.0;
            g[(big_n + k, k)] = -1.0;
        }
        soft.extend(std::iter::repeat_n(Soft::Hard, 2 * big_n));
        if let Some(ti) = tilt {
            for k in 0..big_n {
                let row = gamma.row((k + 1) * n + ti);
                g.row_mut(2 * big_n + k).copy_from(&row);
                g.row_mut(3 * big_n + k).copy_from(&(-row));
            }
            soft.extend((0..big_n).map(Soft::Tilt));
            soft.extend((0..big_n).map(Soft::Tilt));
        }
        let term_g = term_h * gamma.rows(big_n * n, n);
        g.rows_mut(2 * big_n + n_tilt, term_h.nrows())
            .copy_from(&term_g);
        soft.extend(std::iter::repeat_n(Soft::Terminal, term_h.nrows()));
        let hinv_gt = chol.solve(&g.transpose());
        let s = &g * &hinv_gt;
        Some(Self {
            horizon: big_n,
            m,
            s: s.transpose().as_slice().to_vec(),
            m0: hinv_gt.row(0).iter().copied().collect(),
            soft,
            rho,
            has_tilt: tilt.is_some(),
            warm: Vec::with_capacity(m),
            active: Vec::with_capacity(m),
            in_set: vec![false; m],
            chol: vec![0.0; big_n * big_n],
            lambda: vec![0.0; big_n],
            margin: vec![0.0; m],
            group: vec![0.0; big_n + 1],
            last_passes: 0,
        })
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.m
    }

    /// Forget the warm set (a new flight, or the QP softened a row).
    pub fn clear_warm(&mut self) {
        self.warm.clear();
    }

    /// Replace the warm set by the rows active in a clarabel solution (`active(row)`), for the
    /// next step.
    pub fn set_warm(&mut self, active: impl Fn(usize) -> bool) {
        self.warm.clear();
        self.warm.extend((0..self.m).filter(|&i| active(i)));
    }

    /// The row's stage (input move or tilt node - 1) and whether it has one.
    fn stage(&self, i: usize) -> Option<usize> {
        let n = self.horizon;
        let staged = if self.has_tilt { 4 * n } else { 2 * n };
        (i < staged).then_some(i % n)
    }

    /// Try the certificate for the margins `r` (length m): the correction of the first move
    /// when the warm guess, refined, is certified optimal; `None` hands over to clarabel.
    pub fn solve(&mut self, r: &[f64]) -> Option<f64> {
        debug_assert_eq!(r.len(), self.m);
        self.last_passes = 0;
        // the warm guess first; where it cycles, a cold start from the violated rows often
        // does not (a corner of the letters changes the set more than one stage's shift)
        self.attempt(r, true).or_else(|| {
            if self.warm.is_empty() {
                None
            } else {
                self.attempt(r, false)
            }
        })
    }

    fn attempt(&mut self, r: &[f64], use_warm: bool) -> Option<f64> {
        // guess: the last step's set one stage on, or (without one) what the unconstrained
        // optimum violates
        self.in_set.iter_mut().for_each(|v| *v = false);
        self.active.clear();
        for idx in 0..if use_warm { self.warm.len() } else { 0 } {
            let i = self.warm[idx];
            let shifted = match self.stage(i) {
                Some(0) => None,
                Some(_) => Some(i - 1),
                None => Some(i),
            };
            if let Some(j) = shifted {
                self.include(j);
            }
        }
        if self.active.is_empty() {
            for (i, &ri) in r.iter().enumerate() {
                if ri < -FEAS_TOL {
                    self.include(i);
                }
            }
        }
        for pass in 1..=MAX_PASSES {
            self.last_passes += 1;
            self.factor_and_solve(r);
            let k = self.active.len();
            // margins at the candidate: r + S_{:,A} λ_A
            for ((margin, row), &ri) in self
                .margin
                .iter_mut()
                .zip(self.s.chunks_exact(self.m))
                .zip(r)
            {
                let mut v = ri;
                for (a, &l) in self.active.iter().zip(&self.lambda[..k]) {
                    v += row[*a] * l;
                }
                *margin = v;
            }
            let lam_max = self.lambda[..k].iter().fold(1.0f64, |m, l| m.max(l.abs()));
            let lam_tol = -MULT_TOL * lam_max;
            let (most_negative, _) =
                self.lambda[..k]
                    .iter()
                    .enumerate()
                    .fold((None, lam_tol), |(at, min), (j, &l)| {
                        if l < min {
                            (Some(j), l)
                        } else {
                            (at, min)
                        }
                    });
            let (most_violated, _) =
                (0..self.m)
                    .filter(|&i| !self.in_set[i])
                    .fold((None, -FEAS_TOL), |(at, min), i| {
                        if self.margin[i] < min {
                            (Some(i), self.margin[i])
                        } else {
                            (at, min)
                        }
                    });
            if most_negative.is_none() && most_violated.is_none() {
                if !self.within_penalty() {
                    return None;
                }
                self.warm.clear();
                self.warm.extend_from_slice(&self.active);
                let d0: f64 = self
                    .active
                    .iter()
                    .zip(&self.lambda[..k])
                    .map(|(&a, &l)| self.m0[a] * l)
                    .sum();
                return Some(-d0);
            }
            if pass <= FULL_EXCHANGE_PASSES {
                // primal-dual active-set update: drop every negative multiplier, add every
                // violated row (fast when it converges, but it can cycle)
                let mut kept = 0;
                for j in 0..k {
                    let a = self.active[j];
                    if self.lambda[j] < lam_tol {
                        self.in_set[a] = false;
                    } else {
                        self.active[kept] = a;
                        kept += 1;
                    }
                }
                self.active.truncate(kept);
                for i in 0..self.m {
                    if !self.in_set[i] && self.margin[i] < -FEAS_TOL {
                        self.include(i);
                    }
                }
            } else if let Some(j) = most_negative {
                // then one change at a time: the most negative multiplier leaves ...
                let a = self.active.remove(j);
                self.in_set[a] = false;
            } else if let Some(i) = most_violated {
                // ... or else the most violated row enters
                self.include(i);
            }
        }
        None
    }

    fn include(&mut self, i: usize) {
        if !self.in_set[i] {
            self.in_set[i] = true;
            self.active.push(i);
        }
    }

    /// Soft rows: each slack's multipliers must sum to at most ρ, or the soft QP would rather
    /// use the slack than this solution.
    fn within_penalty(&mut self) -> bool {
        self.group.iter_mut().for_each(|g| *g = 0.0);
        let k = self.active.len();
        for (&a, &l) in self.active.iter().zip(&self.lambda[..k]) {
            match self.soft[a] {
                Soft::Hard => {}
                Soft::Tilt(node) => self.group[node] += l,
                Soft::Terminal => self.group[self.horizon] += l,
            }
        }
        self.group.iter().all(|&g| g <= self.rho)
    }

    /// Dense up-looking Cholesky of `S_AA`, row by row in the set's order, then
    /// `λ_A = -S_AA⁻¹ r_A` into `lambda`. A row that depends on the rows before it (its pivot
    /// vanishes: state rows of relative degree two meet input rows, or a facet repeats a tilt
    /// row) is taken out of the set; if it is met anyway, a zero multiplier is exact for it.
    fn factor_and_solve(&mut self, r: &[f64]) {
        let cap = self.horizon;
        let c = &mut self.chol;
        let mut k = 0;
        let mut idx = 0;
        while idx < self.active.len() {
            let i = self.active[idx];
            idx += 1;
            if k == cap {
                // N independent rows already fix all N moves
                self.in_set[i] = false;
                continue;
            }
            let s_row = &self.s[i * self.m..(i + 1) * self.m];
            // L[k, p] for p < k: forward substitution against the accepted rows
            for p in 0..k {
                let mut v = s_row[self.active[p]];
                for q in 0..p {
                    v -= c[k * cap + q] * c[p * cap + q];
                }
                c[k * cap + p] = v / c[p * cap + p];
            }
            let d = s_row[i] - (0..k).map(|p| c[k * cap + p].powi(2)).sum::<f64>();
            if d > PIVOT_REL * s_row[i] {
                c[k * cap + k] = d.sqrt();
                self.active[k] = i;
                k += 1;
            } else {
                self.in_set[i] = false;
            }
        }
        self.active.truncate(k);
        // L y = -r_A, then Lᵀ λ = y
        let lam = &mut self.lambda[..k];
        for i in 0..k {
            let mut v = -r[self.active[i]];
            for p in 0..i {
                v -= c[i * cap + p] * lam[p];
            }
            lam[i] = v / c[i * cap + i];
        }
        for i in (0..k).rev() {
            let mut v = lam[i];
            for p in (i + 1)..k {
                v -= c[p * cap + i] * lam[p];
            }
            lam[i] = v / c[i * cap + i];
        }
    }
}
