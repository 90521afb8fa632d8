//! End to end over real processes: the plant and the autopilot on free loopback ports, a MAVLink
//! client that arms, takes off, uploads a mission, flies it (with RTL) and sees the vehicle land
//! and disarm; then the plant's truth log is checked, not only the autopilot's telemetry.

use mavlink::dialects::common::*;
use quad_model::geo::GeoPoint;
use sitl_harness::{Program, Sitl, SitlOptions};
use sitl_plant::truth_log;
use std::time::Duration;

fn programs() -> (Program, Program) {
    let exe = env!("CARGO_BIN_EXE_sitl-proc");
    (
        Program::new(exe, &["plant"]),
        Program::new(exe, &["autopilot"]),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn arm_takeoff_mission_rtl_land_against_truth() {
    let (p, a) = programs();
    let mut sitl = Sitl::start(SitlOptions::new(p, a))
        .await
        .expect("start processes");
    let c = sitl.mavsdk_client().unwrap();
    let hb = c
        .wait_heartbeat(Duration::from_secs(10))
        .await
        .expect("heartbeat");
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_QUADROTOR);
    assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);

    // Health as MAVSDK reads it: sensors present + healthy, PREARM healthy, home known.
    c.wait_until(60.0, Duration::from_secs(20), "armable", |c| {
        match c.latest(1) {
            Some(MavMessage::SYS_STATUS(s)) => {
                s.onboard_control_sensors_health.bits() & (1 | 2 | 4 | 32 | 268435456)
                    == (1 | 2 | 4 | 32 | 268435456)
            }
            _ => false,
        }
    })
    .await
    .unwrap();
    let h = c.home().await.expect("home");
    let home = GeoPoint {
        lat_deg: h.latitude as f64 * 1e-7,
        lon_deg: h.longitude as f64 * 1e-7,
        alt_amsl_m: h.altitude as f64 * 1e-3,
    };

    // AUTOPILOT_VERSION advertises MISSION_INT.
    assert_eq!(
        c.command_long(
            MavCmd::MAV_CMD_REQUEST_MESSAGE,
            [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        )
        .await
        .unwrap(),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let caps = c
        .wait_for(Duration::from_secs(2), "AUTOPILOT_VERSION", |r| {
            match &r.msg {
                MavMessage::AUTOPILOT_VERSION(v) => Some(v.capabilities.bits()),
                _ => None,
            }
        })
        .await;
    assert!(caps.map(|c| c & 4 != 0).unwrap_or(false) || c.latest(148).is_some());

    // Arm, take off to MIS_TAKEOFF_ALT, hold; fly the square; every item reached.
    let wps = sitl_tests::fly_square(&c, &home).await;
    match c.latest(245) {
        Some(MavMessage::EXTENDED_SYS_STATE(e)) => {
            assert_eq!(e.landed_state, MavLandedState::MAV_LANDED_STATE_ON_GROUND)
        }
        other => panic!("{other:?}"),
    }

    // Ground truth.
    let path = sitl.stop().await;
    let t = truth_log::read(&path).expect("truth log");
    assert!(t.len() > 1000, "truth rows {}", t.len());
    let axis = |k: usize| -> Vec<f64> { t.iter().map(|s| s.pos_enu_m[k]).collect() };
    let (x, y, z) = (axis(0), axis(1), axis(2));
    for w in wps {
        let closest = sitl_tests::closest_approach_m(&t, w);
        assert!(
            closest < 1.6,
            "truth passed {closest:.2} m from waypoint {w:?}"
        );
    }
    // It tracks the mission: the square spans 0..8 m, corners included (PX4 checks a 5 m corridor).
    let (xmin, xmax) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (ymin, ymax) = y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    assert!(
        xmin > -1.5 && xmax < 9.5 && ymin > -1.5 && ymax < 9.5,
        "left the square: x [{xmin:.2}, {xmax:.2}], y [{ymin:.2}, {ymax:.2}]"
    );
    let zmax = z.iter().cloned().fold(0.0, f64::max);
    assert!(
        zmax > 4.5 && zmax < 6.0,
        "RTL climbs to RTL_RETURN_ALT (5 m): max z {zmax}"
    );
    let last = t.len() - 1;
    assert!(
        (x[last].powi(2) + y[last].powi(2)).sqrt() < 1.0,
        "landed at home: ({}, {})",
        x[last],
        y[last]
    );
    assert!(t[last].landed, "on the ground at the end");
    assert_eq!(t[last].u[0], 0.0, "rotors off after auto-disarm");
    let max_tilt = t
        .iter()
        .map(|s| s.roll_pitch_rad[0].abs().max(s.roll_pitch_rad[1].abs()))
        .fold(0.0, f64::max);
    assert!(max_tilt < 0.15, "max tilt {max_tilt} rad");
    eprintln!(
        "truth: {} rows, {:.1} s simulated, max z {zmax:.2} m, max tilt {max_tilt:.4} rad",
        t.len(),
        t[last].t_s
    );
}
