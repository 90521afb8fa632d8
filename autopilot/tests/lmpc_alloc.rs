//! `Cascade::step` must not allocate: a counting global allocator watches a letters flight.
//! (Its own test binary, so no other test's allocations are counted.)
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
fn cascade_step_does_not_allocate_on_the_shortcut_or_the_qp_path() {
    let config = CascadeConfig::offline();
    let mut cascade = Cascade::new(&config).unwrap();
    let path = PolylineTrajectory::letters(40.0);
    let mut plant = nominal_plant();
    cascade.reset(plant.state());
    let (mut qp_steps, mut shortcut_steps, mut shortcut_only_steps) = (0, 0, 0);
    let mut allocating_steps = Vec::new();
    let reference = |t: f64| letters_climbing(&path, t);
    let (ts, n) = (config.ts_s, config.horizon);
    let mut k = 0;
    fly(&mut plant, ts, n, 400, reference, |t, x, refs| {
        let (out, count) = alloc_counter::count(|| cascade.step(t, x, refs));
        let diag = cascade.diagnostics();
        for path in diag.path.iter().flatten() {
            match path {
                StepPath::Shortcut => shortcut_steps += 1,
                StepPath::Qp(_) | StepPath::Fallback(_) => qp_steps += 1,
            }
        }
        let solves = diag
            .path
            .iter()
            .flatten()
            .filter(|p| !matches!(p, StepPath::Shortcut))
            .count() as u64;
        // beyond clarabel's one timer entry per solve, nothing may allocate
        if count > solves {
            allocating_steps.push((k, count, solves));
        }
        if solves == 0 {
            shortcut_only_steps += 1;
        }
        k += 1;
        out.u
    });
    assert!(
        qp_steps > 50 && shortcut_steps > 50 && shortcut_only_steps > 20,
        "both paths exercised: {qp_steps} QP, {shortcut_steps} shortcut, {shortcut_only_steps} steps without a solve"
    );
    assert!(
        allocating_steps.is_empty(),
        "{} of 400 steps allocated beyond the solver's timer entry, first (step, allocations, solves): {:?}",
        allocating_steps.len(),
        allocating_steps.first()
    );
}
