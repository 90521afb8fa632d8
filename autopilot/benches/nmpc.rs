//! One NMPC step (preparation + feedback) at N = 20 and N = 50, each phase alone, and the
//! linear cascade's step on the same flight for scale.
//!
//! The states and reference horizons are those of a recorded NMPC flight of the letters, replayed
//! in order, so every real-time iteration continues from the previous one as it does in flight.

// Wall-clock timing is what this file measures (it times the solves); the flights themselves are
// clock-free. `clippy.toml` forbids clocks elsewhere in the crate.
#![allow(clippy::disallowed_methods, clippy::disallowed_types)]

use autopilot::control::nmpc::{Disturbance, Nmpc, NmpcConfig};
use autopilot::control::{Cascade, CascadeConfig, RefPoint};
use criterion::{criterion_group, criterion_main, Criterion};
use quad_model::State12;
use sim_flights::nmpc::fly;
use sim_flights::nominal_plant;
use sim_flights::reference::letters_reference;
use std::hint::black_box;
use std::time::{Duration, Instant};

const TS: f64 = 0.1;

struct Recording {
    states: Vec<State12>,
    horizons: Vec<Vec<RefPoint>>,
}

fn record(horizon: usize) -> Recording {
    let config = NmpcConfig {
        horizon,
        time_limit_s: None,
        ..NmpcConfig::default()
    };
    let mut nmpc = Nmpc::new(&config).unwrap();
    let mut horizons = Vec::new();
    let log = fly(
        &mut nominal_plant(),
        TS,
        horizon,
        400,
        letters_reference,
        |t, x, r| {
            horizons.push(r.to_vec());
            nmpc.step(t, x, r, &Disturbance::default()).u
        },
    );
    Recording {
        states: log.iter().map(|row| row.x).collect(),
        horizons,
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("nmpc");
    group.measurement_time(Duration::from_secs(4));
    for horizon in [20usize, 50] {
        let rec = record(horizon);
        let config = NmpcConfig {
            horizon,
            ..NmpcConfig::default()
        };
        let d = Disturbance::default();
        let mut nmpc = Nmpc::new(&config).unwrap();
        let mut i = 0;
        group.bench_function(format!("step_N{horizon}"), |b| {
            b.iter(|| {
                let k = i % rec.states.len();
                i += 1;
                nmpc.prepare(&rec.horizons[k], &d);
                black_box(nmpc.feedback(k as f64 * TS, &rec.states[k]))
            })
        });
        let mut nmpc = Nmpc::new(&config).unwrap();
        let mut i = 0;
        group.bench_function(format!("prepare_N{horizon}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let k = i % rec.states.len();
                    i += 1;
                    let start = Instant::now();
                    nmpc.prepare(&rec.horizons[k], &d);
                    total += start.elapsed();
                    black_box(nmpc.feedback(k as f64 * TS, &rec.states[k]));
                }
                total
            })
        });
        let mut nmpc = Nmpc::new(&config).unwrap();
        let mut i = 0;
        group.bench_function(format!("feedback_N{horizon}"), |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                for _ in 0..iters {
                    let k = i % rec.states.len();
                    i += 1;
                    nmpc.prepare(&rec.horizons[k], &d);
                    let start = Instant::now();
                    black_box(nmpc.feedback(k as f64 * TS, &rec.states[k]));
                    total += start.elapsed();
                }
                total
            })
        });
        let mut cascade = Cascade::new(&CascadeConfig {
            horizon,
            ..CascadeConfig::default()
        })
        .unwrap();
        let mut i = 0;
        group.bench_function(format!("cascade_step_N{horizon}"), |b| {
            b.iter(|| {
                let k = i % rec.states.len();
                i += 1;
                black_box(cascade.step(k as f64 * TS, &rec.states[k], &rec.horizons[k]))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
