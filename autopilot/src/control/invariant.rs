//! The maximal positively invariant (MPI) set of the LQR closed loop `x+ = (A - BK) x` under the
//! state constraints and the input constraints on `u = -Kx`: the terminal set of each MPC.
//!
//! Pre-set iteration: `O_0 = X ∩ {x | -Kx ∈ U}`, `O_{t+1} = O_t ∩ Pre(O_0)^{t+1}` (the constraints
//! pulled back through `t+1` closed-loop steps). Once every row of step `t+1` is implied by `O_t`
//! (an LP per row), `O_t` is invariant and maximal. The loop is capped and reports failure.

use super::polytope::Polytope;
use nalgebra::DMatrix;

/// Why the terminal set could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvariantError {
    /// The pre-set iteration did not terminate within the cap.
    #[error("terminal set did not converge in {0} iterations")]
    NotConverged(usize),
    /// The constraint set is empty or unbounded in a direction the closed loop never sees.
    #[error("terminal set is empty")]
    Empty,
    /// The closed loop is not asymptotically stable (e.g. all-zero state weights give the LQR
    /// nothing to stabilise): the pre-set iteration would run to its cap without converging.
    #[error("the LQR closed loop is not stable (spectral radius {0:.6}): no terminal set")]
    NotStable(f64),
}

/// The MPI set and how it was found.
#[derive(Clone, Debug)]
pub struct InvariantSet {
    /// The set, without redundant rows.
    pub set: Polytope,
    /// Number of closed-loop steps `t*` whose constraints define the set.
    pub steps: usize,
}

/// Tolerance for "implied by the current set" in the LPs.
const REDUNDANCY_TOL: f64 = 1e-9;

/// How far inside the unit circle the closed loop's eigenvalues must be (the tuned subsystems'
/// spectral radii are about 0.9 to 0.99 at Ts = 0.1 s).
const STABILITY_MARGIN: f64 = 1e-9;

/// Compute the MPI set of `x+ = a_cl x` inside `constraints` (already in x coordinates).
pub fn maximal_invariant_set(
    a_cl: &DMatrix<f64>,
    constraints: &Polytope,
    max_iterations: usize,
) -> Result<InvariantSet, InvariantError> {
    // A closed loop with an eigenvalue on or outside the unit circle has no bounded MPI set the
    // iteration can find: refuse it at once instead of spending the whole cap (minutes for the
    // x / y subsystems) on it.
    let rho = a_cl
        .complex_eigenvalues()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    if rho.is_nan() || rho >= 1.0 - STABILITY_MARGIN {
        return Err(InvariantError::NotStable(rho));
    }
    let base = constraints.remove_redundant(REDUNDANCY_TOL);
    if base.n_rows() == 0 {
        return Err(InvariantError::Empty);
    }
    let mut set = base.clone();
    let mut power = a_cl.clone();
    for t in 0..max_iterations {
        let next = base.preimage(&power);
        let mut added = false;
        for r in 0..next.n_rows() {
            let c = next.h.row(r).transpose();
            let implied = match set.support(&c) {
                Some((v, _)) => v <= next.k[r] + REDUNDANCY_TOL,
                None => false,
            };
            if !implied {
                let row = Polytope::new(next.h.rows(r, 1).into_owned(), next.k.rows(r, 1).into());
                set = set.intersect(&row);
                added = true;
            }
        }
        if !added {
            // every constraint of step t+1 already holds on O_t: invariant
            return Ok(InvariantSet {
                set: set.remove_redundant(REDUNDANCY_TOL),
                steps: t,
            });
        }
        set = set.remove_redundant(REDUNDANCY_TOL);
        power = &power * a_cl;
    }
    Err(InvariantError::NotConverged(max_iterations))
}

/// The LQR terminal constraint set `X ∩ {x | -Kx ∈ U}` in x coordinates.
pub fn lqr_constraint_set(state: &Polytope, input: &Polytope, k: &DMatrix<f64>) -> Polytope {
    state.intersect(&input.preimage(&(-k)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::lqr::dare;
    use crate::control::polytope::{input_constraints, state_constraints};
    use nalgebra::DVector;
    use quad_model::{Axis, Params, Subsystem};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn terminal(axis: Axis) -> (DMatrix<f64>, InvariantSet, Polytope) {
        let (a, b) = Subsystem::at_hover(&Params::nominal(), axis).discrete(0.1);
        let n = a.nrows();
        let sol = dare(
            &a,
            &b,
            &DMatrix::identity(n, n),
            &DMatrix::from_element(1, 1, 10.0),
        )
        .unwrap();
        let a_cl = &a - &b * &sol.k;
        let cons = lqr_constraint_set(&state_constraints(axis), &input_constraints(axis), &sol.k);
        let inv = maximal_invariant_set(&a_cl, &cons, 200).unwrap();
        (a_cl, inv, cons)
    }

    /// Points of the set: a dense random sample by rejection inside its bounding box.
    fn sample(set: &Polytope, count: usize, rng: &mut ChaCha8Rng) -> Vec<DVector<f64>> {
        let n = set.dim();
        let bounds: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let e = DVector::from_fn(n, |j, _| if i == j { 1.0 } else { 0.0 });
                let hi = set.support(&e).unwrap().0;
                let lo = -set.support(&(-e)).unwrap().0;
                (lo, hi)
            })
            .collect();
        let mut out = Vec::new();
        while out.len() < count {
            let x = DVector::from_fn(n, |i, _| rng.gen_range(bounds[i].0..=bounds[i].1));
            if set.contains(&x, 0.0) {
                out.push(x);
            }
        }
        out
    }

    #[test]
    fn terminal_sets_are_invariant_and_satisfy_the_constraints() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for axis in Axis::ALL {
            let (a_cl, inv, cons) = terminal(axis);
            for x in sample(&inv.set, 400, &mut rng) {
                assert!(
                    cons.contains(&x, 1e-9),
                    "{axis:?}: inside the set, constraints hold"
                );
                let next = &a_cl * &x;
                assert!(
                    inv.set.contains(&next, 1e-7),
                    "{axis:?}: {x} leaves the set"
                );
            }
        }
    }

    #[test]
    fn a_point_just_outside_a_facet_breaks_the_constraints_within_t_star_steps() {
        for axis in Axis::ALL {
            let (a_cl, inv, cons) = terminal(axis);
            for r in 0..inv.set.n_rows() {
                let normal = inv.set.h.row(r).transpose();
                // a maximiser of the facet normal lies on the facet
                let (_, on_facet) = inv.set.support(&normal).unwrap();
                let mut x = on_facet + &normal * 1e-4;
                let mut violated = false;
                for _ in 0..=inv.steps {
                    if !cons.contains(&x, 1e-9) {
                        violated = true;
                        break;
                    }
                    x = &a_cl * &x;
                }
                assert!(
                    violated,
                    "{axis:?} facet {r}: outside point kept the constraints"
                );
            }
        }
    }

    #[test]
    fn iteration_cap_reports_failure_instead_of_looping() {
        // a marginally stable rotation never settles into finitely many constraints quickly
        let th: f64 = 0.01;
        let a = DMatrix::from_row_slice(2, 2, &[th.cos(), -th.sin(), th.sin(), th.cos()]) * 0.9999;
        let cons = Polytope::from_bounds(2, &[(0, -1.0, 1.0), (1, -1.0, 2.0)]);
        let err = maximal_invariant_set(&a, &cons, 3).unwrap_err();
        assert_eq!(err, InvariantError::NotConverged(3));
    }

    #[test]
    fn an_unstable_or_marginal_closed_loop_is_refused_at_once() {
        let cons = Polytope::from_bounds(2, &[(0, -1.0, 1.0), (1, -1.0, 2.0)]);
        // A double integrator without feedback (what all-zero LQR weights leave): eigenvalues 1.
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
        let err = maximal_invariant_set(&a, &cons, 10_000).unwrap_err();
        assert_eq!(err, InvariantError::NotStable(1.0));
        let unstable = DMatrix::from_row_slice(2, 2, &[1.2, 0.0, 0.0, 0.5]);
        assert!(matches!(
            maximal_invariant_set(&unstable, &cons, 10_000),
            Err(InvariantError::NotStable(r)) if (r - 1.2).abs() < 1e-12
        ));
    }
}
