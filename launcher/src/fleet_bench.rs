//! `mpc-sitl fleet-bench --count N --minutes M`: N vehicles (2N processes on free loopback ports)
//! fly the letters back to back for M minutes in real time (lockstep paced by the wall clock),
//! all at once; per vehicle: the real-time factor (vehicle time over wall time), the largest gap
//! between two heartbeats, the mission quality against a lone vehicle's flight, CPU and memory
//! of its two processes (from /proc). Judged on the flights, not on the clock: a starved
//! autopilot slows its paced plant down, which shows as a real-time factor below 1.

use crate::demo::Controller;
use crate::flight::{fly, fly_on, FlightOptions};
use crate::summary::{path_metrics, PathMetrics};
use crate::{mission_file, truth};
use mavlink::dialects::common::MavMessage;
use serde::Serialize;
use sitl_harness::{Program, Sitl, SitlOptions};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Options of `mpc-sitl fleet-bench`.
#[derive(Clone, Debug, clap::Args)]
pub struct FleetBenchArgs {
    /// Vehicles flying at once.
    #[arg(long, default_value_t = 2)]
    pub count: usize,
    /// Wall minutes of flying (each vehicle finishes the mission it is on).
    #[arg(long, default_value_t = 1.0)]
    pub minutes: f64,
    /// Real-time speed factor (1 = real time).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Position controller.
    #[arg(long, value_enum, default_value_t = Controller::Linear)]
    pub controller: Controller,
    /// Folder for the truth logs and `fleet-bench.json`.
    #[arg(long, default_value = "out/fleet-bench")]
    pub out: PathBuf,
}

/// One vehicle's result.
#[derive(Clone, Debug, Serialize)]
pub struct VehicleResult {
    /// Instance K.
    pub vehicle: usize,
    /// Missions flown to the end.
    pub missions: usize,
    /// Vehicle time over wall time (times 1 / --speed), on the arrival of its telemetry.
    pub real_time_factor: f64,
    /// Largest wall gap between two HEARTBEATs on the MAVSDK link, s.
    pub max_heartbeat_gap_s: f64,
    /// Worst |max cross-track - the lone vehicle's| over its missions, m.
    pub cross_track_diff_m: f64,
    /// CPU of its plant + autopilot over the window, % of one core.
    pub cpu_percent: f64,
    /// Resident memory of its plant + autopilot at the end, MiB.
    pub rss_mib: f64,
}

fn proc_cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the command's closing parenthesis: utime and stime are the 12th and 13th.
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // Clock ticks: 100 per second on Linux (USER_HZ).
    f.get(11)
        .zip(f.get(12))
        .map_or(0.0, |(u, s)| (u + s) / 100.0)
}

fn proc_rss_mib(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

fn opts(a: &FleetBenchArgs, truth_log: PathBuf, realtime: bool) -> FlightOptions {
    let id = if a.controller == Controller::Nonlinear {
        1
    } else {
        0
    };
    let mut plant_args = Vec::new();
    if realtime {
        plant_args = vec!["--realtime".into(), "--speed".into(), a.speed.to_string()];
    }
    FlightOptions {
        mission: None,
        scale: 1.0,
        takeoff_alt_m: 2.0,
        plant_args,
        autopilot_args: vec!["--param".into(), format!("MPC_CONTROLLER={id}")],
        truth_log,
        timeout_vehicle_s: 400.0,
        progress: false,
        paused_start: true,
    }
}

async fn vehicle(
    program: PathBuf,
    a: FleetBenchArgs,
    k: usize,
    lone: PathMetrics,
) -> Result<VehicleResult, String> {
    let o = opts(&a, a.out.join(format!("truth-{k}.csv")), true);
    let mut so = SitlOptions::new(
        Program::new(&program, &["plant"]),
        Program::new(&program, &["autopilot"]),
    );
    so.plant_args = o.plant_args.clone();
    so.plant_args.push("--paused".into());
    so.autopilot_args = o.autopilot_args.clone();
    so.truth_log = Some(o.truth_log.clone());
    so.instance = (k % 250) as u8;
    let mut sitl = Sitl::start(so)
        .await
        .map_err(|e| format!("vehicle {k}: {e}"))?;
    let pids: Vec<u32> = [sitl.plant.id(), sitl.autopilot.id()]
        .into_iter()
        .flatten()
        .collect();
    let client = sitl.mavsdk_client().ok_or("no MAVSDK socket")?;
    let mut rx = client.subscribe();
    // Heartbeat gaps, and the vehicle clock against the wall clock on arrival of each
    // ATTITUDE_QUATERNION (from the first one after the paused start to the last one).
    let watch = tokio::spawn(async move {
        let (mut last_hb, mut worst) = (None::<Instant>, 0.0f64);
        let (mut first, mut last) = (None::<(Instant, f64)>, None::<(Instant, f64)>);
        loop {
            match rx.recv().await {
                Ok(m) => match &m.msg {
                    MavMessage::HEARTBEAT(_) => {
                        let now = Instant::now();
                        if let Some(l) = last_hb {
                            worst = worst.max((now - l).as_secs_f64());
                        }
                        last_hb = Some(now);
                    }
                    MavMessage::ATTITUDE_QUATERNION(q) if q.time_boot_ms > 500 => {
                        let sample = (Instant::now(), q.time_boot_ms as f64 * 1e-3);
                        first.get_or_insert(sample);
                        last = Some(sample);
                    }
                    _ => {}
                },
                Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => {}
                Err(tokio::sync::broadcast::error::RecvError::Closed) => break,
            }
        }
        let rtf = first.zip(last).map_or(0.0, |(a, b)| {
            (b.1 - a.1) / (b.0 - a.0).as_secs_f64().max(1e-9)
        });
        (worst, rtf)
    });
    let cpu0: f64 = pids.iter().map(|p| proc_cpu_s(*p)).sum();
    let (t0, end) = (
        Instant::now(),
        Instant::now() + Duration::from_secs_f64(a.minutes * 60.0),
    );
    let mut recs = Vec::new();
    while Instant::now() < end {
        let resume = recs.is_empty().then_some(sitl.sim_control);
        let r = fly_on(&client, &o, resume)
            .await
            .map_err(|e| format!("vehicle {k}: {e}"))?;
        recs.push(r);
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = pids.iter().map(|p| proc_cpu_s(*p)).sum::<f64>() - cpu0;
    let rss = pids.iter().map(|p| proc_rss_mib(*p)).sum();
    drop(client);
    let (gap, rtf) = watch.await.unwrap_or((f64::NAN, f64::NAN));
    let log = sitl.stop().await;
    let samples = truth::read(&log).map_err(|e| e.to_string())?;
    let mut diff = 0.0f64;
    for r in &recs {
        let part: Vec<_> = samples
            .iter()
            .filter(|s| s.t_s >= r.start_s && s.t_s <= r.start_s + r.sim_s)
            .copied()
            .collect();
        let poly = mission_file::reference_polyline(&r.items, &r.home);
        let m = path_metrics(&part, &poly).map_err(|e| format!("vehicle {k}: {e}"))?;
        diff = diff.max((m.max_cross_track_m - lone.max_cross_track_m).abs());
    }
    Ok(VehicleResult {
        vehicle: k,
        missions: recs.len(),
        real_time_factor: rtf / a.speed,
        max_heartbeat_gap_s: gap,
        cross_track_diff_m: diff,
        cpu_percent: 100.0 * cpu / wall.max(1e-9),
        rss_mib: rss,
    })
}

/// Run the fleet benchmark.
pub async fn run(program: PathBuf, a: FleetBenchArgs) -> Result<Vec<VehicleResult>, String> {
    std::fs::create_dir_all(&a.out).map_err(|e| format!("creating {}: {e}", a.out.display()))?;
    println!("fleet-bench: a lone vehicle first (lockstep), for the mission quality");
    let lone_opts = opts(&a, a.out.join("truth-lone.csv"), false);
    let rec = fly(&program, &lone_opts)
        .await
        .map_err(|e| format!("lone flight: {e}"))?;
    let samples = truth::read(&rec.truth_log).map_err(|e| e.to_string())?;
    let lone = path_metrics(
        &samples,
        &mission_file::reference_polyline(&rec.items, &rec.home),
    )
    .map_err(|e| e.to_string())?;
    println!(
        "fleet-bench: {} vehicles flying the letters for {} min at {}x real time",
        a.count, a.minutes, a.speed
    );
    let mut set = tokio::task::JoinSet::new();
    for k in 0..a.count {
        set.spawn(vehicle(program.clone(), a.clone(), k, lone.clone()));
    }
    let mut results = Vec::new();
    while let Some(r) = set.join_next().await {
        results.push(r.map_err(|e| e.to_string())??);
    }
    results.sort_by_key(|r| r.vehicle);
    println!(" vehicle  missions  RTF     max HB gap  xtrack diff  CPU     RSS");
    for r in &results {
        println!(
            " {:>7}  {:>8}  {:.3}   {:>7.2} s  {:>8.2} mm  {:>5.1} %  {:>5.1} MiB",
            r.vehicle,
            r.missions,
            r.real_time_factor,
            r.max_heartbeat_gap_s,
            r.cross_track_diff_m * 1e3,
            r.cpu_percent,
            r.rss_mib
        );
    }
    let min_rtf = results
        .iter()
        .map(|r| r.real_time_factor)
        .fold(f64::INFINITY, f64::min);
    let cpu: f64 = results.iter().map(|r| r.cpu_percent).sum::<f64>() / results.len().max(1) as f64;
    println!("fleet-bench: {} vehicles, lowest real-time factor {min_rtf:.3}, {cpu:.1} % of a core per vehicle", results.len());
    let path = a.out.join("fleet-bench.json");
    let json = serde_json::to_string_pretty(&results).map_err(|e| e.to_string())?;
    std::fs::write(&path, json).map_err(|e| e.to_string())?;
    println!("wrote {}", path.display());
    Ok(results)
}
