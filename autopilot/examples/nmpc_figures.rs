//! Figures and numbers for docs/nmpc.md: the letters and the 2 m / 45 degree step flown by the
//! linear cascade and by the NMPC on the nonlinear plant, errors over time, and the NMPC's
//! preparation / feedback time per step at N = 20 and N = 50 (wall clock, this machine).
//!
//! `cargo run --release -p autopilot --example nmpc_figures [out_dir]` (default `docs/figures`).

// Wall-clock timing is what this file measures (it reports the NMPC's solve times); the flights themselves are
// clock-free. `clippy.toml` forbids clocks elsewhere in the crate.
#![allow(clippy::disallowed_methods, clippy::disallowed_types)]

use autopilot::control::nmpc::{ControllerKind, Disturbance, DisturbanceObserver, Nmpc, Switcher};
use autopilot::control::{Cascade, CascadeConfig, RefPoint};
use nalgebra::Vector2;
use plotters::prelude::*;
use quad_model::ix;
use quad_model::letters::CORNERS_M;
use quad_model::path::point_segment;
use sim_flights::nmpc::{errors, fly, letters_cross_track_m, offline_config, FlightErrors, LogRow};
use sim_flights::nominal_plant;
use sim_flights::reference::{letters_reference, step_reference};
use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::Instant;

const TS: f64 = 0.1;
type Res<T> = Result<T, Box<dyn Error>>;

fn fly_linear(periods: usize, reference: fn(f64) -> RefPoint) -> Vec<LogRow> {
    let mut cascade = Cascade::new(&CascadeConfig::offline()).expect("cascade");
    fly(
        &mut nominal_plant(),
        TS,
        50,
        periods,
        reference,
        |t, x, r| cascade.step(t, x, r).u,
    )
}

/// The NMPC alone (with its disturbance observer), both phases timed, in ms.
fn fly_nmpc(
    horizon: usize,
    periods: usize,
    reference: fn(f64) -> RefPoint,
) -> (Vec<LogRow>, Vec<f64>, Vec<f64>, usize) {
    let config = autopilot::control::nmpc::NmpcConfig {
        horizon,
        ..Default::default()
    };
    let mut nmpc = Nmpc::new(&config).expect("nmpc");
    let mut observer = DisturbanceObserver::new(nmpc.model().clone(), 0.3);
    let (mut prep, mut feed, mut failures) = (Vec::new(), Vec::new(), 0);
    let mut fallback = Cascade::new(&CascadeConfig::offline()).expect("cascade");
    let log = fly(
        &mut nominal_plant(),
        TS,
        horizon,
        periods,
        reference,
        |t, x, r| {
            let d: Disturbance = observer.observe(x);
            let a = Instant::now();
            nmpc.prepare(r, &d);
            let b = Instant::now();
            let out = nmpc.feedback(t, x);
            let c = Instant::now();
            prep.push((b - a).as_secs_f64() * 1e3);
            feed.push((c - b).as_secs_f64() * 1e3);
            let u = if out.status.is_usable() {
                out.u
            } else {
                failures += 1;
                fallback.step(t, x, r).u
            };
            observer.record(x, &u);
            u
        },
    );
    (log, prep, feed, failures)
}

fn quantiles(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| s[((s.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.99), q(1.0))
}

fn line(name: &str, e: &FlightErrors) {
    println!(
        "| {name} | {:.1} | {:.1} | {:.2} | {:.1} | {:.3}..{:.3} |",
        e.cross_track_rms_m * 100.0,
        e.cross_track_max_m * 100.0,
        e.altitude_rms_m * 100.0,
        e.position_rms_m * 100.0,
        e.u_range.0,
        e.u_range.1
    );
}

fn register_font() {
    let _ = plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
    );
}

fn paths_figure(
    path: &Path,
    title: &str,
    reference: &[(f64, f64)],
    lin: &[LogRow],
    nl: &[LogRow],
) -> Res<()> {
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let xs: Vec<f64> = reference
        .iter()
        .map(|p| p.0)
        .chain(lin.iter().chain(nl).map(|r| r.x[ix::X]))
        .collect();
    let ys: Vec<f64> = reference
        .iter()
        .map(|p| p.1)
        .chain(lin.iter().chain(nl).map(|r| r.x[ix::Y]))
        .collect();
    let span = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        (lo - 0.15, hi + 0.15)
    };
    let (x0, x1) = span(&xs);
    let (y0, y1) = span(&ys);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("east [m]")
        .y_desc("north [m]")
        .draw()?;
    let grey = RGBColor(160, 160, 160);
    chart
        .draw_series(LineSeries::new(
            reference.iter().copied(),
            grey.stroke_width(5),
        ))?
        .label("reference path")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(5)));
    chart
        .draw_series(LineSeries::new(
            lin.iter().map(|r| (r.x[ix::X], r.x[ix::Y])),
            BLUE.stroke_width(2),
        ))?
        .label("linear MPC cascade")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            nl.iter().map(|r| (r.x[ix::X], r.x[ix::Y])),
            RED.stroke_width(2),
        ))?
        .label("NMPC (N = 50)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn errors_figure(path: &Path, lin: &[LogRow], nl: &[LogRow]) -> Res<()> {
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(350);
    let ct = |r: &LogRow| letters_cross_track_m(Vector2::new(r.x[ix::X], r.x[ix::Y])) * 100.0;
    let alt = |r: &LogRow| (r.x[ix::Z] - r.reference.pos_enu_m[2]) * 100.0;
    type Metric = fn(&LogRow) -> f64;
    let panels: [(&DrawingArea<_, _>, &str, &str, Metric); 2] = [
        (&top, "letters: cross-track error", "cross-track [cm]", ct),
        (&bottom, "letters: altitude error", "z - z_ref [cm]", alt),
    ];
    for (area, caption, ylabel, metric) in panels {
        let vals: Vec<f64> = lin.iter().chain(nl).map(metric).collect();
        let lo = vals.iter().copied().fold(0.0, f64::min) * 1.1;
        let hi = vals.iter().copied().fold(0.0, f64::max) * 1.1 + 1e-3;
        let t1 = lin.last().map(|r| r.t_s).unwrap_or(1.0);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t1, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(ylabel)
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                lin.iter().map(|r| (r.t_s, metric(r))),
                BLUE.stroke_width(2),
            ))?
            .label("linear MPC cascade")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                nl.iter().map(|r| (r.t_s, metric(r))),
                RED.stroke_width(2),
            ))?
            .label("NMPC (N = 50)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

fn timing_figure(path: &Path, runs: &[(usize, Vec<f64>, Vec<f64>)]) -> Res<()> {
    let root = BitMapBackend::new(path, (1000, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let hi = runs
        .iter()
        .flat_map(|(_, p, f)| p.iter().zip(f).map(|(a, b)| a + b))
        .fold(0.0, f64::max)
        * 1.05;
    let steps = runs.iter().map(|r| r.1.len()).max().unwrap_or(1) as f64 * TS;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "NMPC time per control step (letters, wall clock, 2-core machine)",
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..steps, (0.01..hi.max(1.0)).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("flight time [s]")
        .y_desc("time [ms] (log)")
        .draw()?;
    let colours = [
        (RGBColor(255, 140, 0), RGBColor(150, 70, 0)),
        (RGBColor(0, 160, 255), RGBColor(0, 60, 160)),
    ];
    for ((n, prep, feed), (c_step, c_prep)) in runs.iter().zip(colours) {
        chart
            .draw_series(LineSeries::new(
                prep.iter()
                    .zip(feed)
                    .enumerate()
                    .map(|(k, (a, b))| (k as f64 * TS, (a + b).max(0.011))),
                c_step.stroke_width(1),
            ))?
            .label(format!("N = {n}: step (prepare + feedback)"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c_step.stroke_width(2))
            });
        chart
            .draw_series(LineSeries::new(
                prep.iter()
                    .enumerate()
                    .map(|(k, a)| (k as f64 * TS, a.max(0.011))),
                c_prep.stroke_width(1),
            ))?
            .label(format!("N = {n}: preparation only"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], c_prep.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn main() -> Res<()> {
    register_font();
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "docs/figures".into()),
    );
    std::fs::create_dir_all(&out)?;
    let letters_periods = 450;

    let lin = fly_linear(letters_periods, letters_reference);
    let mut sw = Switcher::new(&offline_config(ControllerKind::Nonlinear, 50))?;
    let nl = fly(
        &mut nominal_plant(),
        TS,
        50,
        letters_periods,
        letters_reference,
        |t, x, r| sw.step(t, x, r).u,
    );
    let mut sw20 = Switcher::new(&offline_config(ControllerKind::Nonlinear, 20))?;
    let nl20 = fly(
        &mut nominal_plant(),
        TS,
        20,
        letters_periods,
        letters_reference,
        |t, x, r| sw20.step(t, x, r).u,
    );
    let step_periods = 200;
    let step_lin = fly_linear(step_periods, step_reference);
    let mut sws = Switcher::new(&offline_config(ControllerKind::Nonlinear, 50))?;
    let step_nl = fly(
        &mut nominal_plant(),
        TS,
        50,
        step_periods,
        step_reference,
        |t, x, r| sws.step(t, x, r).u,
    );
    let line_err = |p: Vector2<f64>| point_segment(p, Vector2::zeros(), Vector2::new(2.0, 2.0)).0;

    println!("| flight | cross-track RMS [cm] | cross-track max [cm] | altitude RMS [cm] | 3-D RMS to the moving reference [cm] | rotor range |");
    println!("|---|---|---|---|---|---|");
    line(
        "letters, linear cascade",
        &errors(&lin, letters_cross_track_m),
    );
    line("letters, NMPC N = 50", &errors(&nl, letters_cross_track_m));
    line(
        "letters, NMPC N = 20",
        &errors(&nl20, letters_cross_track_m),
    );
    line("step, linear cascade", &errors(&step_lin, line_err));
    line("step, NMPC N = 50", &errors(&step_nl, line_err));

    let corners: Vec<(f64, f64)> = CORNERS_M.to_vec();
    paths_figure(
        &out.join("nmpc_letters_paths.png"),
        "letters at the course pace: top view",
        &corners,
        &lin,
        &nl,
    )?;
    paths_figure(
        &out.join("nmpc_step_paths.png"),
        "2 m / 45 deg step: top view",
        &[(0.0, 0.0), (2.0, 2.0)],
        &step_lin,
        &step_nl,
    )?;
    errors_figure(&out.join("nmpc_letters_errors.png"), &lin, &nl)?;

    let mut runs = Vec::new();
    println!();
    println!("| N | phase | median [ms] | p99 [ms] | max [ms] | QP failures |");
    println!("|---|---|---|---|---|---|");
    for n in [20usize, 50] {
        let (_, prep, feed, failures) = fly_nmpc(n, letters_periods, letters_reference);
        let step: Vec<f64> = prep.iter().zip(&feed).map(|(a, b)| a + b).collect();
        for (name, v) in [("preparation", &prep), ("feedback", &feed), ("step", &step)] {
            let (m, p, x) = quantiles(v);
            println!("| {n} | {name} | {m:.3} | {p:.3} | {x:.3} | {failures} |");
        }
        runs.push((n, prep, feed));
    }
    timing_figure(&out.join("nmpc_solve_time.png"), &runs)?;
    println!("\nfigures in {}", out.display());
    Ok(())
}
