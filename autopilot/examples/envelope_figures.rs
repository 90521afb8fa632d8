//! Figures and numbers for docs/control.md, "The px4 envelope": a 20 m step, a 5 m/s square of
//! 50 m legs and offboard velocity steps of 2 and 5 m/s, flown on the nonlinear plant by
//! - the seed cascade (course configuration: small-angle subsystems, 2 degrees of tilt),
//! - the px4 envelope cascade (translational MPCs, thrust vectoring, attitude loop),
//! - the NMPC in the px4 envelope,
//!
//! all on sim-flights' test references at PX4's default limits. Prints a markdown table.
//!
//! `cargo run -p autopilot --example envelope_figures [out_dir]` (default `docs/figures`; the dev
//! profile is optimised).

use autopilot::control::nmpc::Switcher;
use autopilot::control::{Cascade, CascadeConfig, RefPoint};
use nalgebra::Vector3;
use plotters::prelude::RGBColor;
use quad_model::ix;
use quad_plots::{render, Chart, Figure, Series};
use sim_flights::envelope::{
    fly, hover_at, px4_switcher_config, summary, velocity_step, Limits, Moves, Row,
};
use sim_flights::Truth;
use std::error::Error;
use std::path::{Path, PathBuf};

const TS: f64 = 0.1;
const ALT_M: f64 = 10.0;

#[derive(Clone, Copy, Debug)]
enum Ctl {
    Seed,
    Px4Linear,
    Px4Nmpc,
}

impl Ctl {
    const ALL: [Ctl; 3] = [Ctl::Seed, Ctl::Px4Linear, Ctl::Px4Nmpc];

    fn label(self) -> &'static str {
        match self {
            Ctl::Seed => "seed cascade (course)",
            Ctl::Px4Linear => "px4 cascade (translational MPC)",
            Ctl::Px4Nmpc => "px4 NMPC",
        }
    }

    fn color(self) -> RGBColor {
        match self {
            Ctl::Seed => RGBColor(150, 150, 150),
            Ctl::Px4Linear => RGBColor(31, 119, 180),
            Ctl::Px4Nmpc => RGBColor(214, 39, 40),
        }
    }
}

fn fly_with(ctl: Ctl, seconds: f64, reference: &dyn Fn(f64) -> RefPoint) -> Vec<Row> {
    let start = hover_at(reference(0.0).pos_enu_m);
    let mut plant = Truth::default().plant_at(start);
    let periods = (seconds / TS).round() as usize;
    match ctl {
        Ctl::Seed | Ctl::Px4Linear => {
            let config = match ctl {
                Ctl::Seed => CascadeConfig::offline(),
                _ => CascadeConfig::px4(),
            };
            let mut c = Cascade::new(&config).expect("cascade");
            c.reset(&start);
            fly(
                &mut plant,
                TS,
                config.horizon,
                periods,
                reference,
                |t, x, r| c.step(t, x, r).u,
            )
        }
        Ctl::Px4Nmpc => {
            let config = px4_switcher_config();
            let mut sw = Switcher::new(&config).expect("switcher");
            sw.rearm(&start);
            fly(
                &mut plant,
                TS,
                config.nmpc.horizon,
                periods,
                reference,
                |t, x, r| sw.step(t, x, r).u,
            )
        }
    }
}

fn series(ctl: Ctl, log: &[Row], f: impl Fn(&Row) -> f64) -> Series {
    Series::new(ctl.label(), log.iter().map(|r| (r.t_s, f(r))).collect()).color(ctl.color())
}

fn reference_series(log: &[Row], f: impl Fn(&RefPoint) -> f64) -> Series {
    Series::new(
        "reference",
        log.iter().map(|r| (r.t_s, f(&r.reference))).collect(),
    )
    .color(RGBColor(0, 0, 0))
    .width(1)
}

fn chart(title: &str, y: &str, series: Vec<Series>) -> Chart {
    Chart {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        series,
        ..Chart::default()
    }
}

struct Case {
    name: &'static str,
    seconds: f64,
    reference: Box<dyn Fn(f64) -> RefPoint>,
    legs: Vec<Vector3<f64>>,
}

fn cases() -> Vec<Case> {
    let start = Vector3::new(0.0, 0.0, ALT_M);
    let step = Moves::new(
        &[start, start + Vector3::new(20.0, 0.0, 0.0)],
        Limits::PX4_XY,
        0.0,
    );
    let corners: Vec<_> = [
        (0.0, 0.0),
        (50.0, 0.0),
        (50.0, 50.0),
        (0.0, 50.0),
        (0.0, 0.0),
    ]
    .iter()
    .map(|&(x, y)| Vector3::new(x, y, ALT_M))
    .collect();
    let square = Moves::new(&corners, Limits::PX4_XY, 0.0);
    let mut out = vec![
        Case {
            name: "step_20m",
            seconds: step.end_s() + 8.0,
            legs: step.points().to_vec(),
            reference: Box::new(move |t| step.at(t)),
        },
        Case {
            name: "square_5ms",
            seconds: square.end_s() + 3.0,
            legs: corners,
            reference: Box::new(move |t| square.at(t)),
        },
    ];
    let wild = Limits {
        v_max: 12.0,
        a_max: 15.0,
        jerk: 30.0,
    };
    let diagonal = Moves::new(&[start, start + Vector3::new(30.0, 30.0, 0.0)], wild, 0.0);
    out.push(Case {
        name: "aggressive_diagonal",
        seconds: diagonal.end_s() + 10.0,
        legs: diagonal.points().to_vec(),
        reference: Box::new(move |t| diagonal.at(t)),
    });
    for (name, v) in [("velocity_2ms", 2.0), ("velocity_5ms", 5.0)] {
        let lim = Limits::PX4_XY.at_speed(v);
        out.push(Case {
            name,
            seconds: 12.0,
            legs: vec![],
            reference: Box::new(move |t| velocity_step(start, Vector3::x(), lim, t)),
        });
    }
    out
}

fn main() -> Result<(), Box<dyn Error>> {
    let out: PathBuf = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("docs/figures"), PathBuf::from);
    std::fs::create_dir_all(&out)?;
    println!(
        "| flight | controller | max tilt deg | rotor range | max off legs m | max lag m | \
         max alt err m | end error m | speed at end m/s | 95 % of speed at s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for case in cases() {
        let logs: Vec<_> = Ctl::ALL
            .iter()
            .map(|&c| (c, fly_with(c, case.seconds, &*case.reference)))
            .collect();
        for (c, log) in &logs {
            let s = summary(log, &case.legs);
            let last = log.last().expect("flown");
            let p: Vector3<f64> = last.x.fixed_rows::<3>(ix::X).into();
            let v: Vector3<f64> = last.x.fixed_rows::<3>(ix::VX).into();
            let alt = log
                .iter()
                .map(|r| (r.x[ix::Z] - r.reference.pos_enu_m[2]).abs())
                .fold(0.0, f64::max);
            let t95 = if case.legs.is_empty() {
                log.iter()
                    .find(|r| r.x[ix::VX] >= 0.95 * v.norm())
                    .map_or("-".into(), |r| format!("{:.1}", r.t_s))
            } else {
                "-".to_string()
            };
            let off = if case.legs.is_empty() {
                "-".to_string()
            } else {
                format!("{:.2}", s.path_error_max_m)
            };
            println!(
                "| {} | {} | {:.1} | {:.2} .. {:.2} | {off} | {:.2} | {alt:.3} | {:.2} | {:.2} | {t95} |",
                case.name,
                c.label(),
                s.tilt_max_rad.to_degrees(),
                s.u_range.0,
                s.u_range.1,
                s.lag_max_m,
                (p - last.reference.pos_enu_m).norm(),
                v.norm()
            );
        }
        write_figure(&out, case.name, &logs)?;
    }
    Ok(())
}

fn write_figure(out: &Path, name: &str, logs: &[(Ctl, Vec<Row>)]) -> Result<(), Box<dyn Error>> {
    let first = &logs[0].1;
    let mut x = vec![reference_series(first, |r| r.pos_enu_m[0])];
    let mut vx = Vec::new();
    let mut tilt = Vec::new();
    let mut dz = Vec::new();
    for (c, log) in logs {
        x.push(series(*c, log, |r| r.x[ix::X]));
        vx.push(series(*c, log, |r| r.x[ix::VX].hypot(r.x[ix::VY])));
        tilt.push(series(*c, log, |r| r.tilt_max_rad.to_degrees()));
        dz.push(series(*c, log, |r| r.x[ix::Z] - r.reference.pos_enu_m[2]));
    }
    let mut charts = vec![
        chart("east position", "x [m]", x),
        chart("horizontal speed", "|v_xy| [m/s]", vx),
        chart("tilt from vertical (1 kHz max)", "tilt [deg]", tilt),
        chart("altitude error", "z - z_ref [m]", dz),
    ];
    if name.starts_with("square") {
        let mut paths = vec![Series::new(
            "reference",
            first
                .iter()
                .map(|r| (r.reference.pos_enu_m[0], r.reference.pos_enu_m[1]))
                .collect(),
        )
        .color(RGBColor(0, 0, 0))
        .width(1)];
        for (c, log) in logs {
            paths.push(
                Series::new(
                    c.label(),
                    log.iter().map(|r| (r.x[ix::X], r.x[ix::Y])).collect(),
                )
                .color(c.color()),
            );
        }
        charts[0] = Chart {
            title: "path (east, north)".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: paths,
            equal_aspect: true,
            ..Chart::default()
        };
    }
    let fig = Figure::new(format!("px4 envelope: {name}"), charts, 2);
    render(&out.join(format!("envelope_{name}.png")), &fig)?;
    Ok(())
}
