//! Per-step solve time of each controller in the px4 envelope beside the course configuration,
//! measured in the same run (the machine is shared: compare the ratios, not the absolute times).
//!
//! - course: the seed cascade and the default NMPC (N = 20) replaying a letters flight;
//! - px4: the envelope cascade and the px4 NMPC replaying a 5 m/s square of 50 m legs.
//!
//! After criterion's report a per-call pass prints median / p99 / max and the px4 / course
//! ratios for `docs/performance.md`. Run: `cargo bench -p autopilot --bench envelope`

// Wall-clock timing is what this file measures; the flights are clock-free.
#![allow(clippy::disallowed_methods, clippy::disallowed_types)]

use autopilot::control::nmpc::{Disturbance, Nmpc, NmpcConfig};
use autopilot::control::{Cascade, CascadeConfig, RefPoint};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use quad_model::State12;
use sim_flights::envelope::{fly, hover_at, Limits, Moves};
use sim_flights::reference::letters_reference;
use sim_flights::Truth;
use std::hint::black_box;
use std::time::{Duration, Instant};

const TS: f64 = 0.1;

/// States and reference windows of one recorded flight, replayed in order.
struct Recording {
    states: Vec<State12>,
    windows: Vec<Vec<RefPoint>>,
}

fn record(
    start: State12,
    seconds: f64,
    n: usize,
    reference: impl Fn(f64) -> RefPoint,
    mut control: impl FnMut(f64, &State12, &[RefPoint]) -> quad_model::Input4,
) -> Recording {
    let mut windows = Vec::new();
    let mut plant = Truth::default().plant_at(start);
    let periods = (seconds / TS) as usize;
    let log = fly(&mut plant, TS, n, periods, reference, |t, x, r| {
        windows.push(r.to_vec());
        control(t, x, r)
    });
    Recording {
        states: log.iter().map(|r| r.x).collect(),
        windows,
    }
}

fn square() -> Moves {
    let z = 10.0;
    let c = [
        (0.0, 0.0),
        (50.0, 0.0),
        (50.0, 50.0),
        (0.0, 50.0),
        (0.0, 0.0),
    ]
    .map(|(x, y)| Vector3::new(x, y, z));
    Moves::new(&c, Limits::PX4_XY, 0.0)
}

fn px4_nmpc_config() -> NmpcConfig {
    sim_flights::envelope::px4_switcher_config().nmpc
}

/// Every controller with its recording: (name, step closure).
type Stepper = Box<dyn FnMut(usize)>;

fn steppers() -> Vec<(&'static str, Stepper)> {
    let sq = square();
    let sq_start = hover_at(sq.at(0.0).pos_enu_m);
    let letters_start = State12::zeros();
    let mut out: Vec<(&'static str, Stepper)> = Vec::new();
    for (name, config, px4) in [
        ("cascade course (letters)", CascadeConfig::offline(), false),
        ("cascade px4 (square)", CascadeConfig::px4(), true),
    ] {
        let n = config.horizon;
        let mut c = Cascade::new(&config).unwrap();
        let rec = if px4 {
            let sq = square();
            record(
                sq_start,
                sq.end_s(),
                n,
                |t| sq.at(t),
                |t, x, r| c.step(t, x, r).u,
            )
        } else {
            record(letters_start, 40.0, n, letters_reference, |t, x, r| {
                c.step(t, x, r).u
            })
        };
        let mut c = Cascade::new(&config).unwrap();
        out.push((
            name,
            Box::new(move |i| {
                let k = i % rec.states.len();
                black_box(c.step(k as f64 * TS, &rec.states[k], &rec.windows[k]));
            }),
        ));
    }
    for (name, config, px4) in [
        (
            "NMPC course N20 (letters)",
            NmpcConfig {
                time_limit_s: None,
                ..NmpcConfig::default()
            },
            false,
        ),
        ("NMPC px4 N20 (square)", px4_nmpc_config(), true),
    ] {
        let n = config.horizon;
        let d = Disturbance::default();
        let mut m = Nmpc::new(&config).unwrap();
        let rec = if px4 {
            let sq = square();
            record(
                sq_start,
                sq.end_s(),
                n,
                |t| sq.at(t),
                |t, x, r| m.step(t, x, r, &d).u,
            )
        } else {
            record(letters_start, 40.0, n, letters_reference, |t, x, r| {
                m.step(t, x, r, &d).u
            })
        };
        let mut m = Nmpc::new(&config).unwrap();
        out.push((
            name,
            Box::new(move |i| {
                let k = i % rec.states.len();
                m.prepare(&rec.windows[k], &d);
                black_box(m.feedback(k as f64 * TS, &rec.states[k]));
            }),
        ));
    }
    out
}

fn median_us(step: &mut Stepper, calls: usize) -> (f64, f64, f64) {
    let mut ns: Vec<f64> = (0..calls)
        .map(|i| {
            let t0 = Instant::now();
            step(i);
            t0.elapsed().as_nanos() as f64
        })
        .collect();
    ns.sort_by(|a, b| a.total_cmp(b));
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] / 1e3;
    (at(0.5), at(0.99), ns[ns.len() - 1] / 1e3)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("envelope");
    group.measurement_time(Duration::from_secs(4));
    for (name, mut step) in steppers() {
        let mut i = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                step(i);
                i += 1;
            })
        });
    }
    group.finish();
    // Per call, interleaved rounds so load changes hit every controller alike.
    let mut all = steppers();
    let mut med = vec![Vec::new(); all.len()];
    let mut tails = vec![(0.0f64, 0.0f64); all.len()];
    for _ in 0..3 {
        for (j, (_, step)) in all.iter_mut().enumerate() {
            let (m, p99, max) = median_us(step, 1000);
            med[j].push(m);
            tails[j] = (tails[j].0.max(p99), tails[j].1.max(max));
        }
    }
    let median = |v: &Vec<f64>| {
        let mut v = v.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    println!(
        "\n| controller | median µs | p99 µs | max µs | px4 / course |\n|---|---|---|---|---|"
    );
    for (j, (name, _)) in all.iter().enumerate() {
        let m = median(&med[j]);
        let base = median(&med[j - j % 2]);
        println!(
            "| {name} | {m:.1} | {:.1} | {:.1} | {:.2} |",
            tails[j].0,
            tails[j].1,
            m / base
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
