//! The clarabel path of `Cascade::step` must not allocate either: with the shortcuts off (no
//! unconstrained shortcut, no active-set certificate) every subsystem QP goes to clarabel, which
//! `lmpc_alloc.rs` now rarely sees along the letters. (Its own test binary, so no other test's
//! allocations are counted.)
//!
//! One exception we cannot remove from outside: clarabel 0.11's `solve` resets its internal
//! timer tree and re-inserts one `HashMap` entry (`Timers::start_as_current`), one small
//! allocation per solver call. So: zero allocations on steps where every axis took the
//! shortcut, and at most one per QP actually solved otherwise.

use autopilot::control::{Cascade, CascadeConfig, StepPath};
use quad_model::trajectory::PolylineTrajectory;
use sim_flights::nmpc::fly;
use sim_flights::nominal_plant;
use sim_flights::reference::letters_climbing;
mod alloc_counter;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn cascade_step_with_every_qp_on_clarabel_does_not_allocate() {
    let config = CascadeConfig::offline();
    let mut cascade = Cascade::new(&config).unwrap();
    cascade.set_shortcut(false);
    let path = PolylineTrajectory::letters(40.0);
    let mut plant = nominal_plant();
    cascade.reset(plant.state());
    let mut solves = 0;
    let mut allocating_steps = Vec::new();
    let reference = |t: f64| letters_climbing(&path, t);
    let (ts, n) = (config.ts_s, config.horizon);
    let mut k = 0;
    fly(&mut plant, ts, n, 100, reference, |t, x, refs| {
        let (out, count) = alloc_counter::count(|| cascade.step(t, x, refs));
        let diag = cascade.diagnostics();
        let step_solves = diag
            .path
            .iter()
            .flatten()
            .filter(|p| matches!(p, StepPath::Qp(_) | StepPath::Fallback(_)))
            .count() as u64;
        solves += step_solves;
        // clarabel's one timer entry per solve, nothing else
        if count > step_solves {
            allocating_steps.push((k, count, step_solves));
        }
        k += 1;
        out.u
    });
    assert_eq!(solves, 400, "every axis solved its QP on every step");
    assert_eq!(cascade.diagnostics().active_set_count, 0);
    assert!(
        allocating_steps.is_empty(),
        "{} of 100 steps allocated beyond the solver's timer entry, first (step, allocations, solves): {:?}",
        allocating_steps.len(),
        allocating_steps.first()
    );
}
