//! The px4 envelope's `Cascade::step` must not allocate either, as `lmpc_alloc.rs` checks for
//! the seed's: a counting global allocator watches a 5 m/s square of 50 m legs (the snap box and
//! the acceleration bound active, so the QP path runs). (Its own test binary, so no other test's
//! allocations are counted.)
//!
//! The same one exception: clarabel 0.11's `solve` re-inserts one timer `HashMap` entry per
//! call, so at most one allocation per QP actually solved.

use autopilot::control::{Cascade, CascadeConfig, StepPath};
use nalgebra::Vector3;
use sim_flights::envelope::{fly, hover_at, Limits, Moves};
use sim_flights::Truth;
mod alloc_counter;

#[global_allocator]
static GLOBAL: alloc_counter::Counting = alloc_counter::Counting;

#[test]
fn px4_envelope_cascade_step_does_not_allocate() {
    let config = CascadeConfig::px4();
    let corners = [(0.0, 0.0), (50.0, 0.0), (50.0, 50.0)].map(|(x, y)| Vector3::new(x, y, 10.0));
    let moves = Moves::new(&corners, Limits::PX4_XY, 0.0);
    let start = hover_at(corners[0]);
    let mut plant = Truth::default().plant_at(start);
    let mut cascade = Cascade::new(&config).unwrap();
    cascade.reset(&start);
    let (mut solves, mut shortcuts) = (0, 0);
    let mut allocating_steps = Vec::new();
    let periods = (moves.end_s() / config.ts_s) as usize;
    let mut k = 0;
    fly(
        &mut plant,
        config.ts_s,
        config.horizon,
        periods,
        |t| moves.at(t),
        |t, x, r| {
            let (out, count) = alloc_counter::count(|| cascade.step(t, x, r));
            let diag = cascade.diagnostics();
            let qp = diag
                .path
                .iter()
                .flatten()
                .filter(|p| !matches!(p, StepPath::Shortcut))
                .count() as u64;
            solves += qp;
            shortcuts += 4 - qp;
            if count > qp {
                allocating_steps.push((k, count, qp));
            }
            k += 1;
            out.u
        },
    );
    assert!(
        solves > 50 && shortcuts > 50,
        "both paths exercised: {solves} QP, {shortcuts} shortcut"
    );
    assert!(
        allocating_steps.is_empty(),
        "{} of {periods} steps allocated beyond the solver's timer entry, first (step, allocations, solves): {:?}",
        allocating_steps.len(),
        allocating_steps.first()
    );
}
