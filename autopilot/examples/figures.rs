//! The linear-MPC figures of `docs/control.md`, written into `docs/figures/`, and the table of
//! measured numbers printed on stdout.
//!
//! Run from the workspace root: `cargo run -p autopilot --release --example figures`

use autopilot::control::subsystem::SubsystemMpc;
use autopilot::control::{Cascade, CascadeConfig, RefPoint};
use nalgebra::{DVector, Vector3};
use quad_model::letters::{course_reference, CORNERS_M, COURSE_DURATION_S};
use quad_model::{ix, Axis, Params, State12};
use quad_plots::{render, Chart, Figure, Polygon, Series, PALETTE};
use sim_flights::cascade::{
    altitude_recovery, fly, fly_letters, linear_response, path_metrics, settling_time, FlightLog,
    PathMetrics,
};
use sim_flights::Truth;
use std::path::{Path, PathBuf};

const T: f64 = COURSE_DURATION_S;

/// The seed report's design: Q = I, R = 10, N = 50, stepping the reference corner to corner.
fn seed_config(ts_s: f64) -> CascadeConfig {
    CascadeConfig {
        ts_s,
        q_diag: [vec![1.0; 4], vec![1.0; 4], vec![1.0; 2], vec![1.0; 2]],
        r: [10.0; 4],
        ..CascadeConfig::offline()
    }
}

fn tuned_config(ts_s: f64) -> CascadeConfig {
    CascadeConfig {
        ts_s,
        ..CascadeConfig::offline()
    }
}

fn z_ref(t: f64) -> f64 {
    (t / T).min(1.0)
}

/// Letters flight: the tuned design follows the time-parametrised path with preview; the seed
/// design steps the course's reference.
fn letters(config: &CascadeConfig, seed_style: bool, truth: &Truth) -> FlightLog {
    if !seed_style {
        return fly_letters(config, &mut truth.plant(), T + 3.0);
    }
    let mut cascade = Cascade::new(config).expect("valid configuration");
    let reference = |t: f64| {
        let r = course_reference(t, T);
        RefPoint {
            pos_enu_m: Vector3::new(r[0], r[1], r[2].min(1.0)),
            yaw_rad: 0.0,
        }
    };
    fly(&mut cascade, &mut truth.plant(), T + 3.0, false, &reference)
}

fn xy(log: &FlightLog) -> Vec<(f64, f64)> {
    log.fine
        .iter()
        .step_by(20)
        .map(|(_, p)| (p[0], p[1]))
        .collect()
}

fn polyline() -> Series {
    Series::new("reference path", CORNERS_M.to_vec())
        .color(PALETTE[7])
        .width(4)
}

fn out(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

/// 2-D projection of a polytope onto states (i, j): support points in 180 directions.
fn projection(set: &autopilot::control::polytope::Polytope, i: usize, j: usize) -> Vec<(f64, f64)> {
    let n = set.dim();
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for k in 0..180 {
        let th = k as f64 * std::f64::consts::TAU / 180.0;
        let mut c = DVector::zeros(n);
        c[i] = th.cos();
        c[j] = th.sin();
        if let Some((_, x)) = set.support(&c) {
            pts.push((x[i], x[j]));
        }
    }
    pts
}

const NAMES: [[&str; 4]; 4] = [
    ["ωy [rad/s]", "β [rad]", "vx [m/s]", "x [m]"],
    ["ωx [rad/s]", "α [rad]", "vy [m/s]", "y [m]"],
    ["vz [m/s]", "z [m]", "", ""],
    ["ωz [rad/s]", "γ [rad]", "", ""],
];

fn terminal_sets(dir: &Path) {
    let tuned = tuned_config(0.1);
    let seed = seed_config(0.1);
    let mut charts = Vec::new();
    for (axis, i, j) in [
        (Axis::X, 0, 1),
        (Axis::X, 1, 2),
        (Axis::X, 2, 3),
        (Axis::Y, 1, 2),
        (Axis::Z, 0, 1),
        (Axis::Yaw, 0, 1),
    ] {
        let mut polygons = Vec::new();
        for (label, c, color) in [
            ("seed Q = I, R = 10", &seed, PALETTE[1]),
            ("tuned", &tuned, PALETTE[0]),
        ] {
            let m = SubsystemMpc::new(&c.subsystem_setup(axis)).expect("terminal set");
            let ts = m.terminal_set();
            polygons.push(Polygon {
                label: format!("{label} ({} facets, t* = {})", ts.set.n_rows(), ts.steps),
                vertices: projection(&ts.set, i, j),
                color: Some(color),
            });
        }
        let names = NAMES[axis.index()];
        charts.push(Chart {
            title: format!("{axis:?}: projection on ({}, {})", names[i], names[j]),
            x_label: names[i].into(),
            y_label: names[j].into(),
            polygons,
            ..Chart::default()
        });
    }
    let fig = Figure::new(
        "Terminal sets (maximal invariant sets of the LQR loop), Ts = 0.1 s",
        charts,
        3,
    );
    render(&out(dir, "terminal_sets.png"), &fig).expect("figure");
}

/// Regulation (from 2 m / 45°) or tracking (to -2 m / 45°) on the linear models; returns the
/// settling times [tuned, seed] per axis.
fn responses(dir: &Path, tracking: bool) -> [[f64; 2]; 4] {
    let mut settle = [[0.0; 2]; 4];
    let mut charts = Vec::new();
    let mut inputs = Vec::new();
    for axis in Axis::ALL {
        let big = if axis == Axis::Yaw {
            45f64.to_radians()
        } else {
            2.0
        };
        let tol = if axis == Axis::Yaw {
            1f64.to_radians()
        } else {
            0.02
        };
        let (start, r) = if tracking {
            (0.0, if axis == Axis::Yaw { big } else { -big })
        } else {
            (big, 0.0)
        };
        let mut ys = Vec::new();
        let mut ws = Vec::new();
        for (k, (label, c)) in [
            ("tuned", tuned_config(0.1)),
            ("seed Q = I, R = 10", seed_config(0.1)),
        ]
        .into_iter()
        .enumerate()
        {
            let mut m = SubsystemMpc::new(&c.subsystem_setup(axis)).expect("mpc");
            let mut x0 = vec![0.0; axis.states().len()];
            x0[axis.output_index()] = start;
            let (y, w) = linear_response(&mut m, &x0, r, 120);
            settle[axis.index()][k] = settling_time(&y, r, tol, 0.1);
            let scale = if axis == Axis::Yaw {
                180.0 / std::f64::consts::PI
            } else {
                1.0
            };
            ys.push(Series::new(
                format!("{label}: settles {:.1} s", settle[axis.index()][k]),
                y.iter()
                    .enumerate()
                    .map(|(i, v)| (i as f64 * 0.1, v * scale))
                    .collect(),
            ));
            ws.push(Series::new(
                label,
                w.iter()
                    .enumerate()
                    .map(|(i, v)| (i as f64 * 0.1, *v))
                    .collect(),
            ));
        }
        let unit = if axis == Axis::Yaw {
            "yaw [deg]"
        } else {
            "position [m]"
        };
        charts.push(Chart {
            title: format!("{axis:?}"),
            x_label: "t [s]".into(),
            y_label: unit.into(),
            series: ys,
            ..Chart::default()
        });
        let (lo, hi) = axis.input_box();
        ws.push(
            Series::new("input box", vec![(0.0, hi), (12.0, hi)])
                .color(PALETTE[7])
                .width(1),
        );
        ws.push(
            Series::new("", vec![(0.0, lo), (12.0, lo)])
                .color(PALETTE[7])
                .width(1),
        );
        inputs.push(Chart {
            title: format!("{axis:?} virtual input"),
            x_label: "t [s]".into(),
            y_label: "w [rotor units]".into(),
            series: ws,
            ..Chart::default()
        });
    }
    charts.extend(inputs);
    let (name, title) = if tracking {
        (
            "tracking.png",
            "Tracking from the origin to -2 m / 45° (linear models, Ts = 0.1 s, N = 50)",
        )
    } else {
        (
            "regulation.png",
            "Regulation from 2 m / 45° to the origin (linear models, Ts = 0.1 s, N = 50)",
        )
    };
    render(&out(dir, name), &Figure::new(title, charts, 4)).expect("figure");
    settle
}

fn letters_figure(dir: &Path) -> (PathMetrics, PathMetrics, PathMetrics) {
    let tuned = letters(&tuned_config(0.1), false, &Truth::default());
    let tuned2 = letters(&tuned_config(0.2), false, &Truth::default());
    let seed = letters(&seed_config(0.1), true, &Truth::default());
    let m = |l: &FlightLog| path_metrics(l, &CORNERS_M, &z_ref);
    let (mt, mt2, ms) = (m(&tuned), m(&tuned2), m(&seed));
    let label = |name: &str, m: &PathMetrics| {
        format!(
            "{name}: RMS {:.1} cm, max {:.1} cm, corner {:.1} cm",
            100.0 * m.cross_rms_m,
            100.0 * m.cross_max_m,
            100.0 * m.corner_miss_m
        )
    };
    let path = Chart {
        title: "Letters on the nonlinear model, 40 s".into(),
        x_label: "x east [m]".into(),
        y_label: "y north [m]".into(),
        series: vec![
            polyline(),
            Series::new(label("seed-style, stepped reference", &ms), xy(&seed)).color(PALETTE[1]),
            Series::new(label("tuned + preview, Ts 0.1", &mt), xy(&tuned)).color(PALETTE[0]),
            Series::new(label("tuned + preview, Ts 0.2", &mt2), xy(&tuned2))
                .color(PALETTE[2])
                .width(1),
        ],
        equal_aspect: true,
        ..Chart::default()
    };
    let series_t = |log: &FlightLog, f: &dyn Fn(&State12) -> f64| -> Vec<(f64, f64)> {
        log.t_s
            .iter()
            .zip(&log.x)
            .map(|(t, x)| (*t, f(x)))
            .collect()
    };
    let alt = Chart {
        title: "Altitude".into(),
        x_label: "t [s]".into(),
        y_label: "z [m]".into(),
        series: vec![
            Series::new(
                "ramp reference",
                (0..=43).map(|t| (t as f64, z_ref(t as f64))).collect(),
            )
            .color(PALETTE[7])
            .width(4),
            Series::new(
                format!("seed-style: RMS error {:.1} cm", 100.0 * ms.alt_rms_m),
                series_t(&seed, &|x| x[ix::Z]),
            )
            .color(PALETTE[1]),
            Series::new(
                format!("tuned: RMS error {:.2} cm", 100.0 * mt.alt_rms_m),
                series_t(&tuned, &|x| x[ix::Z]),
            )
            .color(PALETTE[0]),
        ],
        ..Chart::default()
    };
    let tilt = Chart {
        title: "Roll and pitch (limit ±0.035 rad)".into(),
        x_label: "t [s]".into(),
        y_label: "[rad]".into(),
        series: vec![
            Series::new("pitch β", series_t(&tuned, &|x| x[ix::PITCH])),
            Series::new("roll α", series_t(&tuned, &|x| x[ix::ROLL])),
            Series::new("limit", vec![(0.0, 0.035), (43.0, 0.035)])
                .color(PALETTE[7])
                .width(1),
            Series::new("", vec![(0.0, -0.035), (43.0, -0.035)])
                .color(PALETTE[7])
                .width(1),
        ],
        ..Chart::default()
    };
    let mut fig = Figure::new("", vec![path, alt, tilt], 1);
    fig.panel_px = (1000, 480);
    render(&out(dir, "letters.png"), &fig).expect("figure");
    (mt, mt2, ms)
}

/// Offset-free flights: returns (drop, time back within 1 cm, final mass) for each case.
fn offset_free(dir: &Path) -> Vec<(String, f64, f64, f64)> {
    let mut rows = Vec::new();
    let p = Params::nominal();
    let cases: Vec<(String, CascadeConfig, bool, Truth)> = vec![
        (
            "tuned, bias -0.1, Ts 0.1".into(),
            tuned_config(0.1),
            false,
            Truth {
                rotor_bias: -0.1,
                ..Truth::default()
            },
        ),
        (
            "tuned, payload 1.14 kg, Ts 0.1".into(),
            tuned_config(0.1),
            false,
            Truth {
                params: p.with_payload(1.14),
                ..Truth::default()
            },
        ),
        (
            "tuned, bias -0.1, Ts 0.2".into(),
            tuned_config(0.2),
            false,
            Truth {
                rotor_bias: -0.1,
                ..Truth::default()
            },
        ),
        (
            "seed-style, bias -0.1, Ts 0.1".into(),
            seed_config(0.1),
            true,
            Truth {
                rotor_bias: -0.1,
                ..Truth::default()
            },
        ),
        (
            "seed-style, bias -0.1, Ts 0.2".into(),
            seed_config(0.2),
            true,
            Truth {
                rotor_bias: -0.1,
                ..Truth::default()
            },
        ),
    ];
    let mut logs = Vec::new();
    for (name, c, seed, truth) in &cases {
        let log = letters(c, *seed, truth);
        let zr: &dyn Fn(f64) -> f64 = if *seed {
            &|t| course_reference(t, T)[2].min(1.0)
        } else {
            &z_ref
        };
        let (drop, back) = altitude_recovery(&log, zr, 0.01);
        let mass = log
            .extra_mass_kg
            .last()
            .copied()
            .flatten()
            .unwrap_or(f64::NAN);
        rows.push((name.clone(), drop, back, mass));
        logs.push((name.clone(), log));
    }
    let z_err = |log: &FlightLog| -> Vec<(f64, f64)> {
        log.t_s
            .iter()
            .zip(&log.x)
            .map(|(t, x)| (*t, 100.0 * (x[ix::Z] - z_ref(*t))))
            .collect()
    };
    let mass = |log: &FlightLog| -> Vec<(f64, f64)> {
        log.t_s
            .iter()
            .zip(&log.extra_mass_kg)
            .map(|(t, m)| (*t, m.unwrap_or(0.0)))
            .collect()
    };
    let mk = |idx: &[usize],
              title: &str,
              y: &str,
              f: &dyn Fn(&FlightLog) -> Vec<(f64, f64)>,
              truth: Option<f64>| {
        let mut series: Vec<Series> = idx
            .iter()
            .map(|&i| {
                Series::new(logs[i].0.clone(), f(&logs[i].1)).color(PALETTE[i % PALETTE.len()])
            })
            .collect();
        if let Some(m) = truth {
            series.push(
                Series::new("truth 1.14 kg", vec![(0.0, m), (43.0, m)])
                    .color(PALETTE[7])
                    .width(1),
            );
        }
        Chart {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: y.into(),
            series,
            ..Chart::default()
        }
    };
    let truth = 0.1 * 4.0 * p.k_f_n / p.g_m_s2;
    let fig = Figure::new(
        "Offset-free z on the letters flight (nonlinear model)",
        vec![
            mk(
                &[0, 1],
                "Altitude error, Ts 0.1",
                "z - z_ref [cm]",
                &z_err,
                None,
            ),
            mk(
                &[0, 1],
                "Extra-mass estimate, Ts 0.1",
                "[kg]",
                &mass,
                Some(truth),
            ),
        ],
        2,
    );
    render(&out(dir, "offset_free.png"), &fig).expect("figure");
    let fig = Figure::new(
        "Offset-free with the -0.1 rotor bias: Ts 0.2 against 0.1 (seed figures 8-11)",
        vec![
            mk(
                &[0, 2],
                "Altitude error, tuned",
                "z - z_ref [cm]",
                &z_err,
                None,
            ),
            mk(
                &[0, 2],
                "Extra-mass estimate, tuned",
                "[kg]",
                &mass,
                Some(truth),
            ),
            mk(
                &[3, 4],
                "Altitude error, seed-style (stepped ref)",
                "z - z_ref [cm]",
                &z_err,
                None,
            ),
            mk(
                &[3, 4],
                "Extra-mass estimate, seed-style",
                "[kg]",
                &mass,
                Some(truth),
            ),
        ],
        2,
    );
    render(&out(dir, "offset_free_ts.png"), &fig).expect("figure");
    rows
}

/// Influence of N, Q and R on the letters flight (seed figure 6), tuned design with preview.
fn study(dir: &Path) -> Vec<(String, PathMetrics)> {
    let mut rows = Vec::new();
    let mut charts = Vec::new();
    let base = tuned_config(0.1);
    let variants: Vec<(&str, Vec<(String, CascadeConfig)>)> = vec![
        (
            "Horizon N",
            [5usize, 15, 50, 100]
                .iter()
                .map(|&n| {
                    (
                        format!("N = {n}"),
                        CascadeConfig {
                            horizon: n,
                            ..base.clone()
                        },
                    )
                })
                .collect(),
        ),
        (
            "Position weight (x, y)",
            [10.0, 100.0, 1000.0]
                .iter()
                .map(|&q| {
                    let mut c = base.clone();
                    c.q_diag[0][3] = q;
                    c.q_diag[1][3] = q;
                    (format!("q_pos = {q}"), c)
                })
                .collect(),
        ),
        (
            "Input weight R (x, y)",
            [0.1, 1.0, 10.0, 100.0]
                .iter()
                .map(|&r| {
                    let mut c = base.clone();
                    c.r[0] = r;
                    c.r[1] = r;
                    (format!("R = {r}"), c)
                })
                .collect(),
        ),
    ];
    for (title, configs) in variants {
        let mut series = vec![polyline()];
        for (i, (label, c)) in configs.into_iter().enumerate() {
            let log = letters(&c, false, &Truth::default());
            let m = path_metrics(&log, &CORNERS_M, &z_ref);
            series.push(
                Series::new(
                    format!(
                        "{label}: RMS {:.1} cm, corner {:.1} cm",
                        100.0 * m.cross_rms_m,
                        100.0 * m.corner_miss_m
                    ),
                    xy(&log),
                )
                .color(PALETTE[i % 7]),
            );
            rows.push((format!("{title}: {label}"), m));
        }
        charts.push(Chart {
            title: title.into(),
            x_label: "x east [m]".into(),
            y_label: "y north [m]".into(),
            series,
            equal_aspect: true,
            ..Chart::default()
        });
    }
    let mut fig = Figure::new(
        "Influence of N, Q and R on the letters flight (tuned design, preview, Ts 0.1)",
        charts,
        1,
    );
    fig.panel_px = (1000, 460);
    render(&out(dir, "study_nqr.png"), &fig).expect("figure");
    rows
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/figures");
    std::fs::create_dir_all(&dir).expect("docs/figures");
    terminal_sets(&dir);
    let reg = responses(&dir, false);
    let trk = responses(&dir, true);
    let (mt, mt2, ms) = letters_figure(&dir);
    let of = offset_free(&dir);
    let st = study(&dir);

    println!("| test | seed-style design | tuned design |\n|---|---|---|");
    for axis in Axis::ALL {
        let i = axis.index();
        println!(
            "| regulation settle {axis:?} | {:.1} s | {:.1} s |",
            reg[i][1], reg[i][0]
        );
    }
    for axis in Axis::ALL {
        let i = axis.index();
        println!(
            "| tracking settle {axis:?} | {:.1} s | {:.1} s |",
            trk[i][1], trk[i][0]
        );
    }
    let cm = |v: f64| 100.0 * v;
    println!("| letters cross-track RMS / max | {:.2} / {:.1} cm | {:.2} / {:.1} cm (Ts 0.2: {:.2} / {:.1}) |", cm(ms.cross_rms_m), cm(ms.cross_max_m), cm(mt.cross_rms_m), cm(mt.cross_max_m), cm(mt2.cross_rms_m), cm(mt2.cross_max_m));
    println!(
        "| letters worst corner miss | {:.1} cm | {:.1} cm (Ts 0.2: {:.1}) |",
        cm(ms.corner_miss_m),
        cm(mt.corner_miss_m),
        cm(mt2.corner_miss_m)
    );
    println!(
        "| letters altitude RMS | {:.2} cm | {:.3} cm (Ts 0.2: {:.3}) |",
        cm(ms.alt_rms_m),
        cm(mt.alt_rms_m),
        cm(mt2.alt_rms_m)
    );
    println!(
        "| letters max tilt | {:.4} rad | {:.4} rad |",
        ms.max_tilt_rad, mt.max_tilt_rad
    );
    println!("\n| offset-free case | worst drop | last time error > 1 cm | final mass estimate |\n|---|---|---|---|");
    for (name, drop, back, mass) in &of {
        println!(
            "| {name} | {:.3} m | {:.2} s | {:.3} kg |",
            drop, back, mass
        );
    }
    println!("\n| study | cross RMS | cross max | corner miss | alt RMS |\n|---|---|---|---|---|");
    for (name, m) in &st {
        println!(
            "| {name} | {:.2} cm | {:.1} cm | {:.1} cm | {:.3} cm |",
            cm(m.cross_rms_m),
            cm(m.cross_max_m),
            cm(m.corner_miss_m),
            cm(m.alt_rms_m)
        );
    }
    println!("\nfigures written to {}", dir.display());
}
