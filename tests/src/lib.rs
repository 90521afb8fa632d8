//! Rust SITL integration tests over real processes and loopback UDP (see `tests/`).
//!
//! Shared helpers: the mission used by the tests, built around the vehicle's home.

pub mod procfs;

use mavlink::dialects::common::{MavCmd, MavMessage, MavParamType, MissionState};
use quad_model::geo::GeoPoint;
use sitl_harness::{Client, Item};
use std::time::Duration;

/// A waypoint `east_m`, `north_m` from home at `alt_m` above it.
pub fn wp(
    home: &GeoPoint,
    seq: u16,
    east_m: f64,
    north_m: f64,
    alt_m: f32,
    hold_s: f32,
    radius_m: f32,
) -> Item {
    let g = GeoPoint::from_local_enu(home, &nalgebra_vec(east_m, north_m));
    Item::waypoint(seq, g.lat_deg, g.lon_deg, alt_m, hold_s, radius_m)
}

fn nalgebra_vec(e: f64, n: f64) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(e, n, 0.0)
}

/// The square-ish mission of the end-to-end test: fly-through corner, a speed change, a stop
/// waypoint with a hold, then return to launch. Returns the items and the waypoints' ENU offsets.
pub fn square_mission(home: &GeoPoint) -> (Vec<Item>, Vec<(f64, f64, f64)>) {
    let items = vec![
        wp(home, 0, 8.0, 0.0, 3.0, 0.0, 1.5),
        Item::command(1, MavCmd::MAV_CMD_DO_CHANGE_SPEED, [1.0, 1.5, -1.0, 0.0]),
        wp(home, 2, 8.0, 8.0, 3.0, 0.0, 1.5),
        wp(home, 3, 0.0, 8.0, 4.0, 1.0, 0.7),
        Item {
            z: 0.0,
            ..Item::command(4, MavCmd::MAV_CMD_NAV_RETURN_TO_LAUNCH, [f32::NAN; 4])
        },
    ];
    (
        items,
        vec![(8.0, 0.0, 3.0), (8.0, 8.0, 3.0), (0.0, 8.0, 4.0)],
    )
}

/// Fly [`square_mission`] as the end-to-end test does: takeoff to 3 m and Hold, upload and read
/// back byte-exact, start, wait until complete and disarmed, every item reached in order.
/// Returns the waypoints' ENU offsets for the truth checks ([`closest_approach_m`]).
pub async fn fly_square(c: &Client, home: &GeoPoint) -> Vec<(f64, f64, f64)> {
    c.param_set("MIS_TAKEOFF_ALT", 3.0, MavParamType::MAV_PARAM_TYPE_REAL32)
        .await
        .unwrap();
    c.arm().await.expect("arm");
    c.takeoff().await.expect("takeoff");
    c.wait_until(
        60.0,
        Duration::from_secs(60),
        "takeoff to 3 m and hold",
        |c| c.px4_mode() == Some((4, 3)) && c.relative_alt_m().map(|a| a > 2.6).unwrap_or(false),
    )
    .await
    .unwrap();
    // Upload, read back byte-exact, start via DO_SET_MODE 4/4 (what MAVSDK's start_mission sends).
    let (items, wps) = square_mission(home);
    c.upload_mission(&items)
        .await
        .unwrap()
        .expect("mission accepted");
    let back = c.download_mission().await.unwrap();
    assert_eq!(back, items, "download returns the items as uploaded");
    c.start_mission().await.expect("start mission");
    c.wait_until(400.0, Duration::from_secs(180), "mission complete and disarmed", |c| {
        let done = matches!(c.latest(42), Some(MavMessage::MISSION_CURRENT(m)) if m.mission_state == MissionState::MISSION_STATE_COMPLETE);
        done && !c.armed()
    })
    .await
    .unwrap();
    assert_eq!(
        c.reached(),
        vec![0, 1, 2, 3, 4],
        "MISSION_ITEM_REACHED for every item, in order"
    );
    wps
}

/// The truth log's closest approach to the ENU point `(e, n, alt)`, m.
pub fn closest_approach_m(
    t: &[sitl_plant::truth_log::TruthSample],
    (e, n, alt): (f64, f64, f64),
) -> f64 {
    quad_model::path::closest_approach_m(t.iter().map(|s| s.pos_enu_m), [e, n, alt])
}
