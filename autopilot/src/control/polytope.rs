//! H-polytopes `{x | H x <= k}`: the state and input constraint sets of each subsystem
//! (`model.md` section 7) and the terminal sets built from them.

use super::qp::lp_max;
use nalgebra::{DMatrix, DVector};
use quad_model::Axis;

/// `{x | H x <= k}`, rows normalised to unit length.
#[derive(Clone, Debug, PartialEq)]
pub struct Polytope {
    /// Facet normals, one per row.
    pub h: DMatrix<f64>,
    /// Offsets.
    pub k: DVector<f64>,
}

impl Polytope {
    /// Build from rows; zero rows are dropped (they constrain nothing when `k >= 0`).
    pub fn new(h: DMatrix<f64>, k: DVector<f64>) -> Self {
        assert_eq!(h.nrows(), k.len());
        let dim = h.ncols();
        let mut rows = Vec::new();
        let mut offs = Vec::new();
        for r in 0..h.nrows() {
            let norm = h.row(r).norm();
            if norm < 1e-12 {
                continue;
            }
            rows.push(h.row(r) / norm);
            offs.push(k[r] / norm);
        }
        let h = if rows.is_empty() {
            DMatrix::zeros(0, dim)
        } else {
            DMatrix::from_rows(&rows)
        };
        Self {
            h,
            k: DVector::from_vec(offs),
        }
    }

    /// The box `lo <= x[i] <= hi` for each `(i, lo, hi)` in a space of `dim` dimensions.
    pub fn from_bounds(dim: usize, bounds: &[(usize, f64, f64)]) -> Self {
        let mut h = DMatrix::zeros(2 * bounds.len(), dim);
        let mut k = DVector::zeros(2 * bounds.len());
        for (j, &(i, lo, hi)) in bounds.iter().enumerate() {
            h[(2 * j, i)] = 1.0;
            k[2 * j] = hi;
            h[(2 * j + 1, i)] = -1.0;
            k[2 * j + 1] = -lo;
        }
        Self::new(h, k)
    }

    /// Dimension of the space.
    pub fn dim(&self) -> usize {
        self.h.ncols()
    }

    /// Number of inequalities.
    pub fn n_rows(&self) -> usize {
        self.h.nrows()
    }

    /// Largest constraint violation `max_r (H x - k)_r` (negative inside).
    pub fn violation(&self, x: &DVector<f64>) -> f64 {
        (&self.h * x - &self.k).max()
    }

    /// True when `x` satisfies every row to within `tol`.
    pub fn contains(&self, x: &DVector<f64>, tol: f64) -> bool {
        self.n_rows() == 0 || self.violation(x) <= tol
    }

    /// Intersection (rows stacked, not reduced).
    pub fn intersect(&self, other: &Polytope) -> Polytope {
        assert_eq!(self.dim(), other.dim());
        let n = self.n_rows() + other.n_rows();
        let mut h = DMatrix::zeros(n, self.dim());
        h.rows_mut(0, self.n_rows()).copy_from(&self.h);
        h.rows_mut(self.n_rows(), other.n_rows())
            .copy_from(&other.h);
        let k = DVector::from_iterator(n, self.k.iter().chain(other.k.iter()).copied());
        Polytope { h, k }
    }

    /// `{x | H M x <= k}`: the preimage under the linear map `M`.
    pub fn preimage(&self, m: &DMatrix<f64>) -> Polytope {
        Polytope::new(&self.h * m, self.k.clone())
    }

    /// Is row `i` implied by the other rows? (`max h_i x` over the rest, row `i` relaxed by 1, stays `<= k_i`.)
    pub fn is_row_redundant(&self, i: usize, tol: f64) -> bool {
        let (rows, offs) = self.rows_as_vecs(Some(i), 1.0);
        let c: Vec<f64> = self.h.row(i).iter().copied().collect();
        match lp_max(&c, &rows, &offs) {
            Some((v, _)) => v <= self.k[i] + tol,
            None => false,
        }
    }

    /// The same set with every redundant row removed (one LP per row).
    pub fn remove_redundant(&self, tol: f64) -> Polytope {
        let mut p = self.clone();
        let mut i = 0;
        while i < p.n_rows() {
            if p.n_rows() > 1 && p.is_row_redundant(i, tol) {
                p = p.without_row(i);
            } else {
                i += 1;
            }
        }
        p
    }

    /// `max cᵀx` over the set with a maximiser, `None` if unbounded or empty.
    pub fn support(&self, c: &DVector<f64>) -> Option<(f64, DVector<f64>)> {
        let (rows, offs) = self.rows_as_vecs(None, 0.0);
        let cv: Vec<f64> = c.iter().copied().collect();
        lp_max(&cv, &rows, &offs).map(|(v, x)| (v, DVector::from_vec(x)))
    }

    fn without_row(&self, i: usize) -> Polytope {
        Polytope {
            h: self.h.clone().remove_row(i),
            k: self.k.clone().remove_row(i),
        }
    }

    /// Rows for the LP; row `relax` (if any) gets `k + relax_by` so the LP stays bounded.
    fn rows_as_vecs(&self, relax: Option<usize>, relax_by: f64) -> (Vec<Vec<f64>>, Vec<f64>) {
        let rows = (0..self.n_rows())
            .map(|r| self.h.row(r).iter().copied().collect())
            .collect();
        let offs = (0..self.n_rows())
            .map(|r| self.k[r] + if Some(r) == relax { relax_by } else { 0.0 })
            .collect();
        (rows, offs)
    }
}

/// The project's state constraints of one subsystem (|α|, |β| <= 0.035 rad for x and y; none for z, yaw).
pub fn state_constraints(axis: Axis) -> Polytope {
    Polytope::from_bounds(axis.states().len(), axis.state_bounds())
}

/// The virtual-input box of one subsystem as a 1-D polytope.
pub fn input_constraints(axis: Axis) -> Polytope {
    let (lo, hi) = axis.input_box();
    Polytope::from_bounds(1, &[(0, lo, hi)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraint_sets_hold_the_project_limits() {
        let x = state_constraints(Axis::X);
        assert_eq!(x.n_rows(), 2);
        assert!(x.contains(&DVector::from_vec(vec![5.0, 0.034, 3.0, -9.0]), 0.0));
        assert!(!x.contains(&DVector::from_vec(vec![0.0, -0.036, 0.0, 0.0]), 0.0));
        assert_eq!(state_constraints(Axis::Z).n_rows(), 0);
        let uz = input_constraints(Axis::Z);
        assert!(uz.contains(&DVector::from_element(1, 0.3), 1e-12));
        assert!(!uz.contains(&DVector::from_element(1, -0.21), 0.0));
    }

    #[test]
    fn redundant_rows_are_removed_and_the_set_is_unchanged() {
        // unit box plus x0 + x1 <= 5 (redundant) and x0 <= 2 (redundant)
        let mut bx = Polytope::from_bounds(2, &[(0, -1.0, 1.0), (1, -1.0, 1.0)]);
        let extra = Polytope::new(
            DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 0.0]),
            DVector::from_vec(vec![5.0, 2.0]),
        );
        bx = bx.intersect(&extra);
        let r = bx.remove_redundant(1e-9);
        assert_eq!(r.n_rows(), 4);
        // x0 + x1 <= 1.5 cuts a corner: kept
        let cut = Polytope::new(
            DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
            DVector::from_vec(vec![1.5]),
        );
        assert_eq!(r.intersect(&cut).remove_redundant(1e-9).n_rows(), 5);
    }
}
