//! 200 flights in a row like the first (issue 10, point 4): one plant and one autopilot, in
//! lockstep, fly the same mission again and again, as a ground station repeating a square would
//! (upload, arm, start, wait for the landing and disarm). Every flight is judged on the plant's
//! truth log against the first one: nothing may carry over from one flight to the next.
//!
//! Before the fix, flights turned unstable after 64-69 squares: clarabel's clock kept the time of
//! every earlier solve, so the QP time limit (`MPC_SOLVE_FRAC`) ran out before the solve started
//! (see `docs/reliability.md`, "200 flights in a row"; the unit test on it is `control::qp`).
//!
//! Short form (the suite): `SOAK_FLIGHTS` (default 80) flights of a 3 m square that lands where
//! it took off. It catches state carried from flight to flight; it hardly needs the QP solver
//! (the unconstrained shortcut and the active-set certificate answer almost every step), so it
//! does not reach the clarabel defect. Long form, which does (before the fix it failed its first
//! flight on a loaded machine): `SOAK_FLIGHTS=200 SOAK_PLAN=gcs-scripts/missions/square.plan`
//! (a path relative to the workspace root), the attacker's 10 m square with RTL.

use mpc_sitl::flight::{fly_on, FlightOptions, FlightRecord};
use mpc_sitl::mission_file::{self, MissionItem, CMD_LAND, CMD_TAKEOFF, CMD_WAYPOINT};
use mpc_sitl::summary::{path_metrics, PathMetrics};
use mpc_sitl::truth;
use nalgebra::Vector3;
use quad_model::geo::GeoPoint;
use sitl_harness::{Program, Sitl, SitlOptions};

/// MAV_CMD_NAV_LOITER_TIME (not part of the reference polyline).
const CMD_LOITER_TIME: u16 = 19;

/// The plant's default home (where every run starts and the truth log's origin).
const HOME: GeoPoint = GeoPoint::EPFL;

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Three sides of a 3 m square at 2 m from its first corner above home, then back over it, a
/// 3 s stop and a vertical landing there, so the next flight takes off from the same
/// spot (about 35 s of vehicle time). The reference polyline is the waypoints: the metrics'
/// stretch ends at the last corner, before the return.
fn short_square() -> Vec<MissionItem> {
    let at = |command, e: f64, n: f64, alt_m: f32, radius_m: f32| {
        let g = GeoPoint::from_local_enu(&HOME, &Vector3::new(e, n, 0.0));
        MissionItem {
            frame: mission_file::FRAME_GLOBAL_RELATIVE_ALT,
            command,
            autocontinue: true,
            params: [0.0, radius_m, 0.0, f32::NAN],
            x: (g.lat_deg * 1e7).round() as i32,
            y: (g.lon_deg * 1e7).round() as i32,
            z: alt_m,
        }
    };
    vec![
        at(CMD_TAKEOFF, 0.0, 0.0, 2.0, 0.0),
        at(CMD_WAYPOINT, 0.0, 0.0, 2.0, 0.05),
        at(CMD_WAYPOINT, 3.0, 0.0, 2.0, 0.3),
        at(CMD_WAYPOINT, 3.0, 3.0, 2.0, 0.3),
        at(CMD_WAYPOINT, 0.0, 3.0, 2.0, 0.3),
        MissionItem {
            params: [3.0, 0.0, 0.0, f32::NAN],
            ..at(CMD_LOITER_TIME, 0.0, 0.0, 2.0, 0.0)
        },
        at(CMD_LAND, 0.0, 0.0, 0.0, 0.0),
    ]
}

fn mission() -> Vec<MissionItem> {
    match std::env::var("SOAK_PLAN") {
        Ok(p) => {
            let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
            mission_file::read(&root.join(p)).expect("SOAK_PLAN is a mission file")
        }
        Err(_) => short_square(),
    }
}

/// One flight's numbers: the truth-log metrics and what the vehicle reported.
#[derive(Clone, Debug)]
struct Judged {
    path: PathMetrics,
    /// Lift-off to touchdown, s.
    duration_s: f64,
    mass_est_kg: f64,
    fallbacks: f64,
}

/// Judge the flight that ended at `rec`'s end and began after the previous one ended at `from_s`
/// (the client's start time may lag the lift-off by a few lockstep periods).
fn judge(
    from_s: f64,
    rec: &FlightRecord,
    truth: &[truth::TruthSample],
    poly: &[[f64; 3]],
) -> Judged {
    let t1 = rec.start_s + rec.sim_s;
    let rows: Vec<_> = truth
        .iter()
        .copied()
        .filter(|s| s.t_s > from_s && s.t_s <= t1)
        .collect();
    // In the air: from lift-off to touchdown on the truth (the time on the ground before the
    // takeoff depends on the ground station's round trips, not on the vehicle).
    let air: Vec<f64> = rows.iter().filter(|s| !s.landed).map(|s| s.t_s).collect();
    Judged {
        path: path_metrics(&rows, poly).expect("the flight reached its first corner"),
        duration_s: air.last().zip(air.first()).map_or(0.0, |(b, a)| b - a),
        mass_est_kg: rec.mass_est_kg.last().map_or(f64::NAN, |m| m.1),
        fallbacks: rec.fallbacks.unwrap_or(0.0),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_flight_of_a_long_run_flies_like_the_first() {
    let n: usize = env_or("SOAK_FLIGHTS", 80);
    let exe = env!("CARGO_BIN_EXE_mpc-sitl");
    // The course profile at the course's home (the mission is built around it).
    let mut o = SitlOptions::new(
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    );
    o.plant_args = mpc_sitl::profile::Profile::Course.plant_args(None);
    let mut sitl = Sitl::start(o).await.expect("start plant and autopilot");
    let client = sitl.mavsdk_client().expect("a fresh pair has its client");
    let items = mission();
    let opts = FlightOptions {
        mission: Some(items.clone()),
        scale: 1.0,
        takeoff_alt_m: 2.0,
        plant_args: vec![],
        autopilot_args: vec![],
        truth_log: sitl.truth_log().to_path_buf(),
        timeout_vehicle_s: 300.0,
        progress: false,
        paused_start: false,
    };
    let wall0 = std::time::Instant::now();
    let mut recs = Vec::with_capacity(n);
    for k in 1..=n {
        let rec = match fly_on(&client, &opts, None).await {
            Ok(r) => r,
            Err(e) => panic!("flight {k} of {n} failed: {e}"),
        };
        let mass = rec.mass_est_kg.last().map_or(f64::NAN, |m| m.1);
        println!(
            "soak flight {k:3}/{n}: {:5.1} s vehicle, {:4.1} s wall, mass est {mass:+.3} kg, \
             fallbacks {} (total), max solve {:.0} us",
            rec.sim_s,
            rec.wall_s,
            rec.fallbacks.unwrap_or(0.0),
            rec.solve_us.iter().cloned().fold(0.0, f64::max),
        );
        recs.push(rec);
    }
    drop(client);
    let path = sitl.stop().await;
    let truth = truth::read(&path).expect("truth log");
    let poly = mission_file::reference_polyline(&items, &HOME);
    let ends = std::iter::once(0.0).chain(recs.iter().map(|r| r.start_s + r.sim_s));
    let judged: Vec<Judged> = ends
        .zip(&recs)
        .map(|(from_s, r)| judge(from_s, r, &truth, &poly))
        .collect();
    let first = &judged[0];
    let mut worst = [0.0f64; 5];
    for (k, j) in judged.iter().enumerate() {
        let d = [
            (j.path.rms_cross_track_m - first.path.rms_cross_track_m).abs(),
            (j.path.max_cross_track_m - first.path.max_cross_track_m).abs(),
            (j.path.rms_alt_err_m - first.path.rms_alt_err_m).abs(),
            (j.path.max_tilt_rad - first.path.max_tilt_rad).abs(),
            (j.duration_s - first.duration_s).abs(),
        ];
        for (w, v) in worst.iter_mut().zip(d) {
            *w = w.max(v);
        }
        if k == 0 || k + 1 == judged.len() || k % 20 == 19 {
            println!(
                "soak truth {:3}: cross-track rms {:.2} max {:.2} cm, alt err rms {:.2} cm, \
                 max tilt {:.4} rad, {:.1} s, mass est {:+.3} kg",
                k + 1,
                j.path.rms_cross_track_m * 100.0,
                j.path.max_cross_track_m * 100.0,
                j.path.rms_alt_err_m * 100.0,
                j.path.max_tilt_rad,
                j.duration_s,
                j.mass_est_kg,
            );
        }
    }
    println!(
        "soak: {n} flights in {:.0} s wall; worst difference from the first: cross-track rms \
         {:.2} mm, max {:.2} mm, alt err rms {:.2} mm, tilt {:.4} rad, duration {:.2} s; \
         fallbacks {} -> {}",
        wall0.elapsed().as_secs_f64(),
        worst[0] * 1e3,
        worst[1] * 1e3,
        worst[2] * 1e3,
        worst[3],
        worst[4],
        first.fallbacks,
        judged[n - 1].fallbacks,
    );
    let last = &judged[n - 1];
    let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol;
    assert!(
        close(
            last.path.rms_cross_track_m,
            first.path.rms_cross_track_m,
            0.002
        ) && close(
            last.path.max_cross_track_m,
            first.path.max_cross_track_m,
            0.005
        ) && close(last.path.rms_alt_err_m, first.path.rms_alt_err_m, 0.002)
            && close(last.path.max_tilt_rad, first.path.max_tilt_rad, 0.01)
            && close(last.duration_s, first.duration_s, 0.15),
        "flight {n} differs from the first: {last:?} vs {first:?}"
    );
}
