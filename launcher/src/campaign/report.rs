//! The end of a campaign: per controller, the success rate and the quantiles of each metric over
//! the finished flights (printed, and written as `report.md` and `report.json`), and the figures
//! (`paths-<controller>.png`: every path over the reference; `cdf.png`: one CDF per metric;
//! `worst-<controller>.png`: the flight with the largest cross-track error).

use super::flight::{self, controller_name, flight_id, CampaignFlight, Dirs, Outcome};
use super::spec::Spec;
use crate::demo::{percentile, DemoSummary};
use crate::mission_file;
use quad_model::geo::GeoPoint;
use quad_plots::{render, Chart, Figure, Series, PALETTE};
use serde::Serialize;
use std::path::Path;

/// A metric of the table: name, unit, value from a summary.
type Metric = (
    &'static str,
    &'static str,
    fn(&CampaignFlight, &DemoSummary) -> f64,
);

/// The table's metrics.
pub const METRICS: [Metric; 7] = [
    ("cross-track RMS", "cm", |_, s| s.rms_cross_track_m * 100.0),
    ("cross-track max", "cm", |_, s| s.max_cross_track_m * 100.0),
    ("corner miss max", "cm", |_, s| s.max_corner_miss_m * 100.0),
    ("altitude error RMS", "cm", |_, s| s.rms_alt_err_m * 100.0),
    ("max tilt", "deg", |_, s| s.max_tilt_rad.to_degrees()),
    ("solve time p99", "us", |_, s| s.solve_us_p99),
    ("mass estimate error", "g", |f, s| {
        (s.mass_est_kg - f.inputs.mass_equivalent_kg()).abs() * 1000.0
    }),
];

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Metric and unit.
    pub metric: String,
    /// p50, p90, p99, max.
    pub quantiles: [f64; 4],
}

/// One controller's results.
#[derive(Clone, Debug, Serialize)]
pub struct ControllerReport {
    /// Which controller.
    pub controller: String,
    /// Flights with a JSON.
    pub flights: usize,
    /// Finished / flights.
    pub success_rate: f64,
    /// Count per outcome: finished, failsafe, crash, timeout.
    pub outcomes: [usize; 4],
    /// The metric rows (over the finished flights).
    pub rows: Vec<Row>,
    /// The flight with the largest cross-track error.
    pub worst: Option<String>,
}

/// Quantiles of each metric for one controller's flights.
pub fn controller_report(name: &str, flights: &[CampaignFlight]) -> ControllerReport {
    let ok: Vec<(&CampaignFlight, &DemoSummary)> = flights
        .iter()
        .filter(|f| f.outcome == Outcome::Finished)
        .filter_map(|f| f.summary.as_ref().map(|s| (f, s)))
        .collect();
    let rows = METRICS
        .iter()
        .map(|(m, unit, get)| {
            let v: Vec<f64> = ok.iter().map(|(f, s)| get(f, s)).collect();
            Row {
                metric: format!("{m} [{unit}]"),
                quantiles: [50.0, 90.0, 99.0, 100.0].map(|p| percentile(&v, p)),
            }
        })
        .collect();
    let count = |o| flights.iter().filter(|f| f.outcome == o).count();
    let outcomes = [
        Outcome::Finished,
        Outcome::Failsafe,
        Outcome::Crash,
        Outcome::Timeout,
    ]
    .map(count);
    let worst = flights
        .iter()
        .filter_map(|f| f.summary.as_ref().map(|s| (f, s.max_cross_track_m)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(f, _)| f.id.clone());
    ControllerReport {
        controller: name.into(),
        flights: flights.len(),
        success_rate: outcomes[0] as f64 / flights.len().max(1) as f64,
        outcomes,
        rows,
        worst,
    }
}

/// The table as Markdown.
pub fn markdown(reports: &[ControllerReport]) -> String {
    let mut s = String::new();
    for r in reports {
        s.push_str(&format!(
            "\n**{}**: {} flights, success {:.1} % (finished {}, failsafe {}, crash {}, timeout {}); worst: {}\n\n",
            r.controller,
            r.flights,
            r.success_rate * 100.0,
            r.outcomes[0],
            r.outcomes[1],
            r.outcomes[2],
            r.outcomes[3],
            r.worst.as_deref().unwrap_or("-")
        ));
        s.push_str("| metric | p50 | p90 | p99 | max |\n|---|---:|---:|---:|---:|\n");
        for row in &r.rows {
            let q = row.quantiles;
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {:.2} | {:.2} |\n",
                row.metric, q[0], q[1], q[2], q[3]
            ));
        }
    }
    s
}

fn read_path(p: &Path) -> Vec<[f64; 4]> {
    let Ok(text) = std::fs::read_to_string(p) else {
        return vec![];
    };
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
        })
        .collect()
}

fn reference(spec: &Spec) -> Result<Vec<[f64; 3]>, String> {
    let home = GeoPoint::EPFL;
    let items = match flight::mission_items(spec)? {
        Some(items) => items,
        None => {
            mission_file::letters_mission(&home, spec.mission.scale, spec.mission.takeoff_alt_m)
        }
    };
    Ok(mission_file::reference_polyline(&items, &home))
}

fn figures(spec: &Spec, dirs: &Dirs, all: &[(String, Vec<CampaignFlight>)]) -> Result<(), String> {
    let reference = reference(spec)?;
    let grey = quad_plots::PALETTE[7];
    let ref_series = || {
        Series::new(
            "reference",
            reference.iter().map(|p| (p[0], p[1])).collect(),
        )
        .color(grey)
        .width(4)
    };
    let err = |e: quad_plots::PlotError| e.to_string();
    for (name, flights) in all {
        let mut series = Vec::new();
        for f in flights {
            let path = read_path(&dirs.path_csv(&f.id));
            let color = if f.outcome == Outcome::Finished {
                PALETTE[0]
            } else {
                PALETTE[1]
            };
            series.push(
                Series::new("", path.iter().map(|p| (p[1], p[2])).collect())
                    .color(color)
                    .width(1),
            );
        }
        // The reference on top of the flights.
        series.push(ref_series());
        let chart = Chart {
            title: format!(
                "{name}: {} flights (truth), failures in orange",
                flights.len()
            ),
            x_label: "east [m]".into(),
            y_label: "north [m]".into(),
            series,
            equal_aspect: true,
            ..Chart::default()
        };
        let mut fig = Figure::new("", vec![chart], 1);
        fig.panel_px = (1000, 600);
        render(&dirs.root.join(format!("paths-{name}.png")), &fig).map_err(err)?;
        let report = controller_report(name, flights);
        if let Some(id) = report.worst {
            let path = read_path(&dirs.path_csv(&id));
            let top = Chart {
                title: format!("worst flight {id}: top view"),
                x_label: "east [m]".into(),
                y_label: "north [m]".into(),
                series: vec![
                    ref_series(),
                    Series::new("flown", path.iter().map(|p| (p[1], p[2])).collect()),
                ],
                equal_aspect: true,
                ..Chart::default()
            };
            let alt = Chart {
                title: "altitude".into(),
                x_label: "simulated time [s]".into(),
                y_label: "up [m]".into(),
                series: vec![Series::new(
                    "flown",
                    path.iter().map(|p| (p[0], p[3])).collect(),
                )],
                ..Chart::default()
            };
            render(
                &dirs.root.join(format!("worst-{name}.png")),
                &Figure::new("", vec![top, alt], 2),
            )
            .map_err(err)?;
        }
    }
    let charts: Vec<Chart> = METRICS
        .iter()
        .map(|(m, unit, get)| {
            let series = all
                .iter()
                .map(|(name, flights)| {
                    let mut v: Vec<f64> = flights
                        .iter()
                        .filter(|f| f.outcome == Outcome::Finished)
                        .filter_map(|f| f.summary.as_ref().map(|s| get(f, s)))
                        .collect();
                    v.sort_by(f64::total_cmp);
                    let n = v.len().max(1) as f64;
                    // A step from 0 at the smallest value to 1 at the largest.
                    let start = v.first().map(|x| (*x, 0.0));
                    let pts = start
                        .into_iter()
                        .chain(v.iter().enumerate().map(|(i, x)| (*x, (i + 1) as f64 / n)))
                        .collect();
                    Series::new(name.clone(), pts)
                })
                .collect();
            Chart {
                title: format!("CDF of {m}"),
                x_label: format!("{m} [{unit}]"),
                y_label: "fraction of finished flights".into(),
                series,
                ..Chart::default()
            }
        })
        .collect();
    render(&dirs.root.join("cdf.png"), &Figure::new("", charts, 3)).map_err(err)
}

/// Read every flight's JSON, print and write the table, draw the figures.
pub fn report(spec: &Spec, dirs: &Dirs) -> Result<Vec<ControllerReport>, String> {
    let all: Vec<(String, Vec<CampaignFlight>)> = spec
        .controllers
        .iter()
        .map(|&c| {
            let flights = (0..spec.flights)
                .filter_map(|k| flight::load(&dirs.json(&flight_id(c, k))))
                .collect();
            (controller_name(c).to_string(), flights)
        })
        .collect();
    let reports: Vec<ControllerReport> = all
        .iter()
        .map(|(name, f)| controller_report(name, f))
        .collect();
    let md = markdown(&reports);
    println!("{md}");
    flight::write_atomic(&dirs.root.join("report.md"), &md)?;
    let json = serde_json::to_string_pretty(&reports).map_err(|e| e.to_string())?;
    flight::write_atomic(&dirs.root.join("report.json"), &json)?;
    if all.iter().any(|(_, f)| !f.is_empty()) {
        figures(spec, dirs, &all)?;
        println!(
            "wrote {}/report.md, paths-*.png, cdf.png, worst-*.png",
            dirs.root.display()
        );
    }
    Ok(reports)
}
