//! `mpc-sitl campaign SPEC.toml`: Monte Carlo flights of one or more controllers under sampled
//! disturbances and model mismatch, in lockstep, `--jobs` at a time; one JSON per flight
//! (resumable: flights whose JSON exists are skipped), then a table and figures per controller.
//!
//! - [`spec`]: the campaign file and its checks; [`dist`]: a distribution and its draws;
//!   [`sample`]: flight k's inputs;
//! - [`flight`]: one flight, its outcome and JSON; [`report`]: the table and the figures.
//!
//! The guide is docs/campaigns.md; `gcs-scripts/campaign_ray.py` runs the same flights on Ray
//! through `--only K`.

pub mod dist;
pub mod flight;
pub mod report;
pub mod sample;
pub mod spec;

use crate::demo::Controller;
use flight::{controller_name, flight_id, run_flight, Dirs};
use spec::Spec;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use tokio::task::JoinSet;

/// Options of `mpc-sitl campaign`.
#[derive(Clone, Debug, clap::Args)]
pub struct CampaignArgs {
    /// The campaign file (TOML; see docs/campaigns.md).
    pub spec: PathBuf,
    /// Output folder [default: out/campaign/<campaign name>].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Flights in parallel [default: the number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Fly only flight K (for every controller, or `--controller`), write its JSON, no report
    /// (the Ray driver's task).
    #[arg(long)]
    pub only: Option<usize>,
    /// Fly only this controller of the campaign's.
    #[arg(long, value_enum)]
    pub controller: Option<Controller>,
    /// Stop after this many new flights (the rest on the next run).
    #[arg(long)]
    pub max_flights: Option<usize>,
    /// Only make the table and figures from the JSONs already there.
    #[arg(long)]
    pub report_only: bool,
    /// Keep each flight's full truth log in `truth/` (10 ms rows; large).
    #[arg(long)]
    pub keep_truth: bool,
}

fn fmt_s(s: f64) -> String {
    if s >= 90.0 {
        let whole = s.round() as u64;
        format!("{} min {:02} s", whole / 60, whole % 60)
    } else {
        format!("{s:.0} s")
    }
}

/// Run a campaign (or one flight of it with `--only`).
pub async fn run(program: PathBuf, a: CampaignArgs) -> Result<(), String> {
    let spec = Spec::read(&a.spec).map_err(|e| e.to_string())?;
    if std::env::var_os("RUST_LOG").is_none() {
        // The plants' and autopilots' per-flight INFO lines would bury the progress lines.
        std::env::set_var("RUST_LOG", "warn");
    }
    let name = spec.name.clone().unwrap_or_else(|| "campaign".into());
    let dirs = Dirs {
        root: a
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out/campaign").join(&name)),
    };
    dirs.create()?;
    let controllers: Vec<Controller> = match a.controller {
        Some(c) if spec.controllers.contains(&c) => vec![c],
        Some(c) => {
            return Err(format!(
                "--controller {}: not one of the campaign's controllers",
                controller_name(c)
            ))
        }
        None => spec.controllers.clone(),
    };
    let flights: Vec<usize> = match a.only {
        Some(k) if k < spec.flights => vec![k],
        Some(k) => {
            return Err(format!(
                "--only {k}: the campaign has flights 0..{}",
                spec.flights
            ))
        }
        None => (0..spec.flights).collect(),
    };
    if !a.report_only {
        let jobs: Vec<(Controller, usize)> = flights
            .iter()
            .flat_map(|&k| controllers.iter().map(move |&c| (c, k)))
            .collect();
        fly_all(&program, &spec, &dirs, &a, jobs).await?;
    }
    if a.only.is_none() {
        report::report(&spec, &dirs)?;
    }
    Ok(())
}

async fn fly_all(
    program: &Path,
    spec: &Spec,
    dirs: &Dirs,
    a: &CampaignArgs,
    jobs: Vec<(Controller, usize)>,
) -> Result<(), String> {
    let total = jobs.len();
    let mut todo: Vec<(Controller, usize)> = jobs
        .into_iter()
        .filter(|&(c, k)| flight::load(&dirs.json(&flight_id(c, k))).is_none())
        .collect();
    let done_before = total - todo.len();
    if let Some(m) = a.max_flights {
        todo.truncate(m);
    }
    let parallel = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    println!(
        "campaign {}: {total} flights ({} controller(s) x {}), {done_before} already done, {} to fly, {parallel} at a time; writing {}",
        spec.name.as_deref().unwrap_or(""),
        spec.controllers.len(),
        spec.flights,
        todo.len(),
        dirs.root.display()
    );
    let mission = Arc::new(flight::mission_items(spec)?);
    let spec = Arc::new(spec.clone());
    let (program, dirs_a) = (Arc::new(program.to_path_buf()), Arc::new(dirs.clone()));
    let t0 = Instant::now();
    let n = todo.len();
    let mut queue = todo.into_iter();
    let mut set: JoinSet<Result<flight::CampaignFlight, String>> = JoinSet::new();
    let mut spawn_next = |set: &mut JoinSet<Result<flight::CampaignFlight, String>>| {
        if let Some((c, k)) = queue.next() {
            let (p, s, m, d) = (
                program.clone(),
                spec.clone(),
                mission.clone(),
                dirs_a.clone(),
            );
            let keep = a.keep_truth;
            set.spawn(async move { run_flight(&p, &s, &m, c, k, &d, keep).await });
        }
    };
    for _ in 0..parallel {
        spawn_next(&mut set);
    }
    let (mut finished, mut failed) = (0usize, Vec::new());
    while let Some(joined) = set.join_next().await {
        spawn_next(&mut set);
        finished += 1;
        let elapsed = t0.elapsed().as_secs_f64();
        let eta = elapsed / finished as f64 * (n - finished) as f64;
        let line = match joined {
            Ok(Ok(r)) => {
                let xt = r.summary.as_ref().map_or(String::new(), |s| {
                    format!("  cross-track RMS {:.2} cm", s.rms_cross_track_m * 100.0)
                });
                format!("{} {:?}{xt}", r.id, r.outcome).to_lowercase()
            }
            Ok(Err(e)) => {
                failed.push(e.clone());
                format!("not run: {e}")
            }
            Err(e) => {
                failed.push(e.to_string());
                format!("task failed: {e}")
            }
        };
        println!(
            "[{:>4}/{total}] {line}  | {} elapsed, ETA {}",
            done_before + finished,
            fmt_s(elapsed),
            fmt_s(eta)
        );
    }
    if n > 0 {
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "flew {n} flights in {} ({:.1} flights/min with --jobs {parallel})",
            fmt_s(wall),
            n as f64 * 60.0 / wall.max(1e-9)
        );
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} flight(s) could not run (rerun to retry them): {}",
            failed.len(),
            failed.join("; ")
        ))
    }
}
