//! Rust SITL integration tests over real processes and loopback UDP (see `tests/`).
//!
//! Shared helpers: the mission used by the tests, built around the vehicle's home.

pub mod procfs;

use mavlink::dialects::common::MavCmd;
use quad_model::geo::GeoPoint;
use sitl_harness::Item;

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
