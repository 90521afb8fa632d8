//! The fixed sparsity structure of the multiple-shooting QP.
//!
//! Variables are stage-interleaved, `[x_0 u_0 x_1 u_1 ... x_{N-1} u_{N-1} x_N (s_1 .. s_N)]`, so
//! the KKT matrix is banded and clarabel's sparse LDL factorises it in O(N). Every entry that can
//! ever be nonzero is in the pattern from the start; the per-period updates only overwrite values
//! through the slot indices recorded here, never the structure.
//!
//! Constraint rows (clarabel form `A z + s = b`):
//! - zero cone: `x_0 = x(t)` (12 rows), then per stage `x_{k+1} - J_x x_k - J_u u_k = c_k`;
//! - nonnegative cone: per stage `u_k <= u_max`, `-u_k <= -u_min`; per pair of moves the slew
//!   limit `±(u_k - u_{k-1}) <= d` (only in the takeover instance); with the soft tilt limit,
//!   per node k = 1..N `±roll_k - s_k <= lim`, `±pitch_k - s_k <= lim`, `-s_k <= 0`.

use clarabel::algebra::CscMatrix;
use nalgebra::SMatrix;
use quad_model::ix;

/// State and input sizes.
pub const NX: usize = 12;
/// Rotor inputs.
pub const NU: usize = 4;
const STAGE: usize = NX + NU;

/// Where every variable and constraint row lives.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Horizon N (input moves).
    pub n: usize,
    /// Whether the soft tilt slack variables and rows exist.
    pub tilt: bool,
    /// Whether the slew rows between consecutive moves exist.
    pub slew: bool,
}

impl Layout {
    /// First variable of state node k (0..=N).
    pub fn x(&self, k: usize) -> usize {
        STAGE * k
    }
    /// First variable of input k (0..N).
    pub fn u(&self, k: usize) -> usize {
        STAGE * k + NX
    }
    /// Slack of node k (1..=N), only with `tilt`.
    pub fn s(&self, k: usize) -> usize {
        STAGE * self.n + NX + (k - 1)
    }
    /// Number of variables.
    pub fn n_var(&self) -> usize {
        STAGE * self.n + NX + if self.tilt { self.n } else { 0 }
    }
    /// First row of the dynamics of stage k (0..N); rows 0..12 are the initial state.
    pub fn dyn_row(&self, k: usize) -> usize {
        NX * (k + 1)
    }
    /// Rows in the zero cone.
    pub fn n_eq(&self) -> usize {
        NX * (self.n + 1)
    }
    /// First input-bound row of stage k: 4 upper then 4 lower.
    pub fn ubound_row(&self, k: usize) -> usize {
        self.n_eq() + 2 * NU * k
    }
    /// First slew row between moves k-1 and k (k = 1..N): 4 rows `u_k - u_{k-1} <= d`, then 4
    /// rows `u_{k-1} - u_k <= d` (the first move's slew limit is folded into its bounds).
    pub fn slew_row(&self, k: usize) -> usize {
        self.n_eq() + 2 * NU * self.n + 2 * NU * (k - 1)
    }
    fn n_slew(&self) -> usize {
        if self.slew {
            2 * NU * (self.n - 1)
        } else {
            0
        }
    }
    /// First tilt row of node k (1..=N): +roll, -roll, +pitch, -pitch, slack sign.
    pub fn tilt_row(&self, k: usize) -> usize {
        self.n_eq() + 2 * NU * self.n + self.n_slew() + 5 * (k - 1)
    }
    /// Rows in the nonnegative cone.
    pub fn n_ineq(&self) -> usize {
        2 * NU * self.n + self.n_slew() + if self.tilt { 5 * self.n } else { 0 }
    }
}

/// Structural nonzero pattern of the discrete Jacobians, as `(row, col)` lists.
#[derive(Clone, Debug)]
pub struct JacobianPattern {
    /// Entries of d x+/dx that can be nonzero.
    pub x: Vec<(usize, usize)>,
    /// Entries of d x+/du that can be nonzero.
    pub u: Vec<(usize, usize)>,
}

impl JacobianPattern {
    /// The union of the nonzeros of Jacobians evaluated at generic points. Structural zeros of
    /// this model are exact zeros everywhere, so generic points reveal the whole pattern.
    pub fn from_samples(samples: &[(SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>)]) -> Self {
        let mut x = Vec::new();
        for c in 0..NX {
            for r in 0..NX {
                if samples.iter().any(|(jx, _)| jx[(r, c)] != 0.0) {
                    x.push((r, c));
                }
            }
        }
        let mut u = Vec::new();
        for c in 0..NU {
            for r in 0..NX {
                if samples.iter().any(|(_, ju)| ju[(r, c)] != 0.0) {
                    u.push((r, c));
                }
            }
        }
        Self { x, u }
    }
}

/// Collects `(row, col, value)` entries and turns them into CSC, remembering where each went.
#[derive(Default)]
pub struct CscBuilder {
    entries: Vec<(usize, usize, f64)>,
}

impl CscBuilder {
    /// Add one structural entry; returns its handle for [`CscBuilder::build`]'s slot map.
    pub fn push(&mut self, row: usize, col: usize, value: f64) -> usize {
        self.entries.push((row, col, value));
        self.entries.len() - 1
    }

    /// The matrix and, for every pushed handle, its index into `nzval`.
    /// Panics on duplicate entries (a layout bug, caught by the unit tests).
    pub fn build(self, m: usize, n: usize) -> (CscMatrix<f64>, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.entries.len()).collect();
        order.sort_by_key(|&i| (self.entries[i].1, self.entries[i].0));
        let mut colptr = vec![0usize; n + 1];
        let mut rowval = Vec::with_capacity(order.len());
        let mut nzval = Vec::with_capacity(order.len());
        let mut slot = vec![0usize; order.len()];
        for (pos, &i) in order.iter().enumerate() {
            let (r, c, v) = self.entries[i];
            if pos > 0 {
                let (pr, pc, _) = self.entries[order[pos - 1]];
                assert!((pr, pc) != (r, c), "duplicate QP entry ({r}, {c})");
            }
            colptr[c + 1] += 1;
            rowval.push(r);
            nzval.push(v);
            slot[i] = pos;
        }
        for c in 0..n {
            colptr[c + 1] += colptr[c];
        }
        (CscMatrix::new(m, n, colptr, rowval, nzval), slot)
    }
}

/// Indices of the tilted angles the soft limit applies to.
pub const TILT_STATES: [usize; 2] = [ix::ROLL, ix::PITCH];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_has_no_overlaps() {
        for (tilt, slew) in [(false, false), (true, true), (true, false)] {
            let l = Layout { n: 5, tilt, slew };
            let mut seen = vec![false; l.n_var()];
            let mut mark = |i: usize| {
                assert!(!seen[i], "variable {i} used twice");
                seen[i] = true;
            };
            for k in 0..=l.n {
                (0..NX).for_each(|i| mark(l.x(k) + i));
            }
            for k in 0..l.n {
                (0..NU).for_each(|i| mark(l.u(k) + i));
            }
            if tilt {
                (1..=l.n).for_each(|k| mark(l.s(k)));
            }
            assert!(seen.iter().all(|&s| s));
            let last = if tilt {
                l.tilt_row(l.n) + 5
            } else if slew {
                l.slew_row(l.n - 1) + 2 * NU
            } else {
                l.ubound_row(l.n - 1) + 2 * NU
            };
            if slew {
                assert_eq!(l.slew_row(1), l.ubound_row(l.n - 1) + 2 * NU);
            }
            assert_eq!(last, l.n_eq() + l.n_ineq());
        }
    }

    #[test]
    fn csc_builder_sorts_and_maps_slots() {
        let mut b = CscBuilder::default();
        let h0 = b.push(1, 1, 4.0);
        let h1 = b.push(0, 0, 1.0);
        let h2 = b.push(0, 1, 3.0);
        let (m, slots) = b.build(2, 2);
        assert_eq!(m.colptr, vec![0, 1, 3]);
        assert_eq!(m.nzval[slots[h0]], 4.0);
        assert_eq!(m.nzval[slots[h1]], 1.0);
        assert_eq!(m.nzval[slots[h2]], 3.0);
    }
}
