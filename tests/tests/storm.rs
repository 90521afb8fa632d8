//! Garbage storms over real sockets (issue 10, attack tests): the shared generator
//! (`sitl_harness::garbage`) sends random bytes, truncated and bit-flipped frames, CRC-valid
//! frames with random and extreme payloads for every message id of the common dialect, and typed
//! messages with hostile fields, to every socket of both processes from foreign addresses. Then
//! the vehicle still flies a mission, its parameters are as they were and its thread count has
//! not grown.
//!
//! Short form in the suite: 10^5 frames. Long form: `STORM_FRAMES=1000000 STORM_SEED=7 cargo test
//! -p sitl-tests --test storm -- --nocapture`. The 3 000 frames/s storm on the GCS links runs in
//! the suite with 2 s windows and asserts counts only (threads, memory, the vehicle still flying
//! and time still advancing); it prints the speeds, which are measured, not asserted. The
//! measurement of docs/reliability.md: `STORM_WINDOW_S=10 cargo test --release -p sitl-tests
//! --test storm storm_3000 -- --nocapture` (`STORM_RATE` to change the rate).

use mavlink::dialects::common::*;
use quad_model::geo::GeoPoint;
use sitl_harness::garbage::{self, Garbage, KINDS};
use sitl_harness::{Client, Program, Sitl, SitlOptions};
use sitl_plant::truth_log;
use sitl_tests::procfs;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

fn programs() -> (Program, Program) {
    let exe = env!("CARGO_BIN_EXE_sitl-proc");
    (
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    )
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// One attacked socket: a name, its address, the attacker's generator (with the system id it
/// claims) and socket.
struct Target {
    name: &'static str,
    to: SocketAddr,
    gen: Garbage,
    from: UdpSocket,
    sent: u64,
}

/// Every socket of both processes, each attacked from its own foreign port.
async fn every_socket(sitl: &Sitl, seed: u64) -> Vec<Target> {
    let list = [
        ("autopilot mavsdk link", sitl.autopilot_mavsdk, 245u8),
        ("autopilot gcs link", sitl.autopilot_gcs, 255),
        // Posing as the plant (its system id) from another address: the autopilot ignores it.
        ("autopilot plant socket", sitl.autopilot_plant, 200),
        // The autopilot's own system id from a foreign address (issue 10, point 5): the plant's
        // link is locked to the autopilot's address and system id and never moves.
        ("plant link", sitl.plant_link, 1),
        ("plant sim-control", sitl.sim_control, 245),
    ];
    let mut out = vec![];
    for (i, (name, to, sysid)) in list.into_iter().enumerate() {
        out.push(Target {
            name,
            to,
            gen: Garbage::new(seed.wrapping_add(i as u64), sysid),
            from: UdpSocket::bind("127.0.0.1:0").await.unwrap(),
            sent: 0,
        });
    }
    out
}

/// Send `total` datagrams round-robin over the targets, `rate_hz` per second overall (0: as
/// fast as the sockets take them, with a pause every 16 so the receivers get to run).
async fn storm(targets: &mut [Target], total: u64, rate_hz: f64) {
    let t0 = Instant::now();
    let n = targets.len() as u64;
    let step = (total / 10).max(1);
    for i in 0..total {
        let t = &mut targets[(i % n) as usize];
        let d = t.gen.next_datagram();
        let _ = t.from.send_to(&d, t.to).await;
        t.sent += 1;
        if rate_hz > 0.0 {
            let due = Duration::from_secs_f64((i + 1) as f64 / rate_hz);
            if let Some(wait) = due.checked_sub(t0.elapsed()) {
                if wait > Duration::from_millis(2) {
                    tokio::time::sleep(wait).await;
                }
            }
        } else if i % 16 == 15 {
            // Gentle enough that no receive buffer overflows on a loaded machine, so every frame
            // sent is a frame the processes had to handle (a datagram the kernel drops on the
            // plant link would only cost a lockstep re-send now, but it would not be an attack).
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        if (i + 1) % step == 0 && rate_hz == 0.0 {
            println!("storm: {} / {total} frames", i + 1);
        }
    }
}

fn port_drops(addrs: &[SocketAddr]) -> Vec<u64> {
    addrs
        .iter()
        .map(|a| procfs::udp_drops(a.port()).unwrap_or(0))
        .collect()
}

fn bits(m: &HashMap<String, (f32, MavParamType)>) -> Vec<(String, u32)> {
    let mut v: Vec<(String, u32)> = m.iter().map(|(k, v)| (k.clone(), v.0.to_bits())).collect();
    v.sort();
    v
}

/// The plant's sim-control parameters (name, value bits), read with PARAM_REQUEST_LIST.
async fn sim_params(to: SocketAddr) -> Vec<(String, u32)> {
    let sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let req = MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA::default());
    sock.send_to(&garbage::frame(245, 190, 0, &req), to)
        .await
        .unwrap();
    let mut out = vec![];
    let mut buf = vec![0u8; 2048];
    while out.len() < 5 {
        let Ok(Ok((n, _))) =
            tokio::time::timeout(Duration::from_secs(3), sock.recv_from(&mut buf)).await
        else {
            break;
        };
        let mut r = mavlink::MavlinkReader::new(&buf[..n]);
        while let Ok((_, MavMessage::PARAM_VALUE(v))) = r.read_any_message::<MavMessage>() {
            out.push((
                sitl_harness::client::text_of(&v.param_id),
                v.param_value.to_bits(),
            ));
        }
    }
    out.sort();
    out
}

async fn home_of(c: &Client) -> GeoPoint {
    let h = c.home().await.expect("home");
    GeoPoint {
        lat_deg: h.latitude as f64 * 1e-7,
        lon_deg: h.longitude as f64 * 1e-7,
        alt_amsl_m: h.altitude as f64 * 1e-3,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn storm_on_every_socket_then_fly_a_mission() {
    let total = env_u64("STORM_FRAMES", 100_000);
    let seed = env_u64("STORM_SEED", 1);
    let (p, a) = programs();
    let mut sitl = Sitl::start(SitlOptions::new(p, a)).await.expect("start");
    let c = sitl.mavsdk_client().unwrap();
    let g = sitl.gcs_client().unwrap();
    c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    g.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
    let home = home_of(&c).await;
    let params_before = c.param_list().await.expect("parameter list");
    let sim_before = sim_params(sitl.sim_control).await;
    assert_eq!(sim_before.len(), 5, "sim-control parameters {sim_before:?}");
    let pid = sitl.autopilot.id().unwrap();
    let (rss0, threads0) = procfs::status(pid).unwrap_or((0, 0));
    let mut targets = every_socket(&sitl, seed).await;
    let addrs: Vec<SocketAddr> = targets.iter().map(|t| t.to).collect();
    let drops0 = port_drops(&addrs);
    let texts0 = c.texts().len();

    storm(&mut targets, total, 0.0).await;

    // Both processes are alive and the autopilot still answers on the attacked link.
    c.wait_for(Duration::from_secs(5), "telemetry after the storm", |_| {
        Some(())
    })
    .await
    .unwrap();
    let a_alive = sitl.autopilot.try_wait().unwrap().is_none();
    let p_alive = sitl.plant.try_wait().unwrap().is_none();
    assert!(
        a_alive && p_alive,
        "alive after the storm (autopilot {a_alive}, plant {p_alive})"
    );
    let drops = port_drops(&addrs);
    for (i, t) in targets.iter().enumerate() {
        println!(
            "storm: {:<24} {:>7} sent, {:>7} dropped by the full receive buffer",
            t.name,
            t.sent,
            drops[i].saturating_sub(drops0[i])
        );
    }
    println!(
        "storm: kinds {:?} = {:?} (per socket)",
        KINDS,
        targets[0].gen.counts()
    );
    let (rss1, threads1) = procfs::status(pid).unwrap_or((0, 0));
    println!(
        "storm: autopilot VmRSS {rss0} -> {rss1} kB, threads {threads0} -> {threads1}, \
         {} STATUSTEXTs reached the MAVSDK client",
        c.texts().len() - texts0
    );
    // No garbage starts a thread (a rebuild would: hostile parameter values are all invalid).
    assert!(
        threads1 <= threads0,
        "autopilot threads {threads0} -> {threads1}"
    );

    // Nothing stored changed: every parameter has its old value, bit for bit.
    let params_after = c.param_list().await.expect("parameter list after");
    assert_eq!(bits(&params_after), bits(&params_before));
    assert_eq!(
        sim_params(sitl.sim_control).await,
        sim_before,
        "sim-control changed"
    );
    // It still refuses in protocol terms.
    assert_eq!(
        c.command_long(
            MavCmd::MAV_CMD_DO_SET_SERVO,
            [1.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        )
        .await
        .unwrap(),
        MavResult::MAV_RESULT_UNSUPPORTED
    );

    // Then it flies the mission of the end-to-end test.
    c.set_mode(4, 3).await.unwrap();
    let wps = sitl_tests::fly_square(&c, &home).await;

    // The plant's truth: as good as the end-to-end flight without a storm (fly_mission.rs).
    let t = truth_log::read(&sitl.stop().await).unwrap();
    for w in wps {
        let closest = sitl_tests::closest_approach_m(&t, w);
        assert!(closest < 1.6, "passed {closest:.2} m from {w:?}");
    }
    let zmax = t.iter().map(|s| s.pos_enu_m[2]).fold(0.0, f64::max);
    assert!(
        zmax > 4.5 && zmax < 6.0,
        "RTL at RTL_RETURN_ALT: max z {zmax}"
    );
    let tilt = t
        .iter()
        .map(|s| s.roll_pitch_rad[0].abs().max(s.roll_pitch_rad[1].abs()))
        .fold(0.0, f64::max);
    assert!(tilt < 0.15, "max tilt {tilt} rad");
    let last = t.last().unwrap();
    assert!(last.landed && last.pos_enu_m[0].hypot(last.pos_enu_m[1]) < 1.0);
}

/// Vehicle seconds per wall second over `window`, and the autopilot's CPU ticks in it, while
/// `storm` (if any) sends its frames at `rate_hz`.
async fn speed_over(
    c: &Client,
    pid: u32,
    window: Duration,
    storm_on: Option<(&mut [Target], f64)>,
) -> (f64, u64) {
    let cpu0 = procfs::cpu_ticks(pid).unwrap_or(0);
    // Start on a fresh vehicle time.
    let _ = c
        .wait_for(Duration::from_secs(2), "attitude", |r| {
            matches!(r.msg, MavMessage::ATTITUDE_QUATERNION(_)).then_some(())
        })
        .await;
    let (w0, v0) = (Instant::now(), c.vehicle_time_s().unwrap_or(0.0));
    match storm_on {
        Some((targets, rate)) => {
            let n = (rate * window.as_secs_f64()) as u64;
            storm(targets, n, rate).await;
        }
        None => tokio::time::sleep(window).await,
    }
    let (w1, v1) = (Instant::now(), c.vehicle_time_s().unwrap_or(0.0));
    let cpu1 = procfs::cpu_ticks(pid).unwrap_or(0);
    ((v1 - v0) / (w1 - w0).as_secs_f64(), cpu1 - cpu0)
}

/// A hover under a garbage storm of `STORM_RATE` (3 000) frames/s on the two GCS links, in
/// lockstep and in real time: the autopilot's threads do not grow, its memory stays bounded, the
/// vehicle keeps its hover and vehicle time keeps advancing. Prints (asserts nothing about time)
/// the speed with and without the storm and the autopilot's CPU.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn storm_3000_fps_on_the_gcs_links_speed_and_memory() {
    let rate = env_u64("STORM_RATE", 3000) as f64;
    let window = Duration::from_secs(env_u64("STORM_WINDOW_S", 2));
    for realtime in [false, true] {
        let (p, a) = programs();
        let mut o = SitlOptions::new(p, a);
        if realtime {
            o.plant_args.push("--realtime".into());
        }
        let mut sitl = Sitl::start(o).await.expect("start");
        let c = sitl.mavsdk_client().unwrap();
        let g = sitl.gcs_client().unwrap();
        c.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
        g.wait_heartbeat(Duration::from_secs(10)).await.unwrap();
        c.param_set("MIS_TAKEOFF_ALT", 3.0, MavParamType::MAV_PARAM_TYPE_REAL32)
            .await
            .unwrap();
        // Both windows in the same hover: a battery that lasts the many vehicle minutes.
        c.param_set(
            "BAT_CAPACITY",
            100000.0,
            MavParamType::MAV_PARAM_TYPE_REAL32,
        )
        .await
        .unwrap();
        c.wait_armable(60.0, Duration::from_secs(60)).await.unwrap();
        c.arm().await.expect("arm");
        c.takeoff().await.unwrap();
        c.wait_until(60.0, Duration::from_secs(120), "hover at 3 m", |c| {
            c.px4_mode() == Some((4, 3)) && c.relative_alt_m().map(|a| a > 2.6).unwrap_or(false)
        })
        .await
        .unwrap();
        let pid = sitl.autopilot.id().unwrap();
        let mut targets = every_socket(&sitl, 11).await;
        targets.truncate(2); // the two GCS links
        for t in &mut targets {
            // Without a signing key the links are open: a valid LAND from anyone lands it. Keep the
            // hover, so both windows measure the same work.
            t.gen = Garbage::new(11 + t.to.port() as u64, 245).inert();
        }
        let st0 = procfs::status(pid).unwrap_or((0, 0));
        let texts0 = c.texts().len();
        let (quiet, cpu_q) = speed_over(&c, pid, window, None).await;
        let (stormy, cpu_s) = speed_over(&c, pid, window, Some((&mut targets, rate))).await;
        let st1 = procfs::status(pid).unwrap_or((0, 0));
        let sent: u64 = targets.iter().map(|t| t.sent).sum();
        let ticks = procfs::clock_ticks_per_s() as f64 * window.as_secs_f64();
        println!(
            "{}: quiet {quiet:.2} vehicle s / wall s (autopilot CPU {:.0} %), storm {stormy:.2} \
             ({:.0} %), ratio {:.2}; {sent} frames at {rate} /s; VmRSS {} -> {} kB, threads {} -> {}; \
             {} STATUSTEXTs to the MAVSDK client",
            if realtime { "real time" } else { "lockstep" },
            cpu_q as f64 / ticks * 100.0,
            cpu_s as f64 / ticks * 100.0,
            stormy / quiet,
            st0.0,
            st1.0,
            st0.1,
            st1.1,
            c.texts().len() - texts0,
        );
        assert!(sent > 0, "the storm was sent");
        assert!(st1.1 <= st0.1, "threads {} -> {}", st0.1, st1.1);
        assert!(st1.0 <= 2 * st0.0.max(1), "VmRSS {} -> {} kB", st0.0, st1.0);
        assert!(stormy > 0.0, "vehicle time stood still under the storm");
        assert!(
            c.armed() && c.px4_mode() == Some((4, 3)),
            "the hover survived the storm"
        );
        sitl.stop().await;
    }
}
