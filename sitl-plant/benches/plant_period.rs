//! One 0.1 s control period of the plant: 100 RK4 sub-steps at 1 kHz, airborne near hover.

use criterion::{criterion_group, criterion_main, Criterion};
use quad_model::{ix, trim_input, Params, State12};
use sitl_plant::disturbance::Schedule;
use sitl_plant::Plant;
use std::hint::black_box;

fn plant_period(c: &mut Criterion) {
    let p = Params::nominal();
    let mut x = State12::zeros();
    x[ix::Z] = 1000.0;
    x[ix::ROLL] = 0.01;
    let mut plant = Plant::new(p.clone(), 1000.0, Schedule::default()).with_state(x);
    let u = trim_input(&p).add_scalar(1e-4);
    c.bench_function("plant_period_0.1s_rk4_1khz", |b| {
        b.iter(|| {
            plant.step(black_box(&u), black_box(0.1));
            black_box(plant.state());
        })
    });
}

criterion_group!(benches, plant_period);
criterion_main!(benches);
