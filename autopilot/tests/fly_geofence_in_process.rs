//! Geofence flights in process: a mission or a goto that leads out of an inclusion fence is
//! stopped by `GF_ACTION` (hold, or return to the closest rally point), and arming outside the
//! fence is refused. Judged on the simulated truth.

use autopilot::core::commander::State;
use autopilot::core::geo::LocalOrigin;
use autopilot::core::geofence::cmd as fence_cmd;
use autopilot::core::mission::item::{cmd, frame};
use autopilot::core::mission::RawItem;
use autopilot::core::vehicle::{Note, Request, Vehicle};
use autopilot::params::ParamTable;
use nalgebra::Vector3;
use quad_model::ix;

mod common;
use common::{run_until, Sim, ORIGIN};

/// Half side of the square inclusion fence around home, m.
const HALF_M: f64 = 8.0;

fn item(seq: u16, command: u16, f: u8, p1: f32, east_m: f64, north_m: f64, z: f32) -> RawItem {
    let g = LocalOrigin(ORIGIN).to_geo(&Vector3::new(east_m, north_m, 0.0));
    RawItem {
        seq,
        frame: f,
        command,
        current: 0,
        autocontinue: 1,
        params: [p1, 0.0, 0.0, f32::NAN],
        x: (g.lat_deg * 1e7).round() as i32,
        y: (g.lon_deg * 1e7).round() as i32,
        z,
    }
}

/// A square inclusion polygon of half side `h` m centred `east_m` east of home.
fn square_fence(east_m: f64, h: f64) -> Vec<RawItem> {
    [(-h, -h), (h, -h), (h, h), (-h, h)]
        .iter()
        .enumerate()
        .map(|(i, &(e, n))| {
            item(
                i as u16,
                fence_cmd::POLYGON_INCLUSION,
                frame::GLOBAL_INT,
                4.0,
                east_m + e,
                n,
                0.0,
            )
        })
        .collect()
}

fn texts(notes: &[Note]) -> Vec<String> {
    notes
        .iter()
        .filter_map(|n| match n {
            Note::Text(t) => Some(t.text.clone()),
            _ => None,
        })
        .collect()
}

fn east(sim: &Sim) -> f64 {
    sim.x[ix::X]
}

fn speed(sim: &Sim) -> f64 {
    Vector3::new(sim.x[ix::VX], sim.x[ix::VY], sim.x[ix::VZ]).norm()
}

/// Arm and take off to MIS_TAKEOFF_ALT inside the fence.
fn airborne(v: &mut Vehicle, sim: &mut Sim, notes: &mut Vec<Note>) {
    common::take_off(v, sim, notes, None, 30.0);
}

#[test]
fn hold_stops_a_mission_that_leaves_the_fence() {
    let mut v = common::vehicle(); // GF_ACTION default: 2, hold
    let (mut sim, mut notes) = (Sim::new(), vec![]);
    v.store_fence(square_fence(0.0, HALF_M)).unwrap();
    v.store_mission(vec![item(
        0,
        cmd::WAYPOINT,
        frame::GLOBAL_RELATIVE_ALT_INT,
        0.0,
        30.0,
        0.0,
        2.5,
    )])
    .unwrap();
    airborne(&mut v, &mut sim, &mut notes);
    v.request(Request::MissionStart { first: Some(0) }).unwrap();
    assert_eq!(v.state(), State::Mission);
    let mut max_east: f64 = 0.0;
    assert!(
        run_until(&mut v, &mut sim, 40.0, &mut notes, |v, s| {
            max_east = max_east.max(east(s));
            v.state() == State::Hold
        }),
        "the breach did not stop the mission: {:?}",
        texts(&notes)
    );
    let breach_east = east(&sim);
    assert!(
        texts(&notes)
            .iter()
            .any(|t| t.contains("geofence breached") && t.contains("Hold")),
        "{:?}",
        texts(&notes)
    );
    assert!(
        breach_east > HALF_M && breach_east < HALF_M + 1.0,
        "hold starts at the fence, not later: {breach_east:.2} m"
    );
    // It stops and stays stopped, short of the waypoint, still holding.
    run_until(&mut v, &mut sim, 15.0, &mut notes, |_, s| {
        max_east = max_east.max(east(s));
        false
    });
    assert_eq!(v.state(), State::Hold);
    assert!(max_east < HALF_M + 9.0, "overshoot {max_east:.1} m");
    assert!(speed(&sim) < 0.2, "still moving at {:.2} m/s", speed(&sim));
    assert!(
        sim.x[ix::Z] > 2.0,
        "still flying at altitude: {:.2}",
        sim.x[ix::Z]
    );
    // One breach, one action: holding outside does not fire again.
    let fired = texts(&notes)
        .iter()
        .filter(|t| t.contains("geofence breached"))
        .count();
    assert_eq!(fired, 1);
}

#[test]
fn return_action_lands_at_the_closest_rally_point() {
    let mut p = ParamTable::new();
    p.set("GF_ACTION", 3.0, false).unwrap();
    let mut v = common::vehicle_with(p);
    let (mut sim, mut notes) = (Sim::new(), vec![]);
    v.store_fence(square_fence(0.0, HALF_M)).unwrap();
    // Rally point 0 is far; rally point 1 is closer to the breach than home is.
    v.store_rally(vec![
        item(
            0,
            fence_cmd::RALLY_POINT,
            frame::GLOBAL_RELATIVE_ALT_INT,
            0.0,
            -6.0,
            -6.0,
            5.0,
        ),
        item(
            1,
            fence_cmd::RALLY_POINT,
            frame::GLOBAL_RELATIVE_ALT_INT,
            0.0,
            5.0,
            4.0,
            5.0,
        ),
    ])
    .unwrap();
    airborne(&mut v, &mut sim, &mut notes);
    // A goto (DO_REPOSITION) well outside the fence.
    let g = LocalOrigin(ORIGIN).to_geo(&Vector3::new(25.0, 0.0, 0.0));
    v.request(Request::Reposition {
        lat_deg: Some(g.lat_deg),
        lon_deg: Some(g.lon_deg),
        alt_amsl_m: None,
        heading_rad: None,
    })
    .unwrap();
    assert!(
        run_until(&mut v, &mut sim, 40.0, &mut notes, |v, _| v.state()
            == State::Rtl),
        "no return after the breach: {:?}",
        texts(&notes)
    );
    assert!(
        run_until(&mut v, &mut sim, 120.0, &mut notes, |v, _| !v.armed()),
        "no landing: {:?}",
        texts(&notes)
    );
    let t = texts(&notes);
    assert!(t.iter().any(|t| t.contains("rally point 1")), "{t:?}");
    let (e, n) = (sim.x[ix::X], sim.x[ix::Y]);
    assert!(
        (e - 5.0).abs() < 1.0 && (n - 4.0).abs() < 1.0,
        "landed at ({e:.2}, {n:.2}), not at rally point 1 (5, 4)"
    );
    assert!(sim.x[ix::Z] < 0.05);
}

fn texts_of(notes: Vec<Note>) -> Vec<String> {
    notes
        .into_iter()
        .filter_map(|n| match n {
            Note::Text(t) => Some(t.text),
            _ => None,
        })
        .collect()
}

#[test]
fn a_fence_that_home_is_outside_is_dropped_as_px4_does() {
    // PX4's navigator (geofence.cpp): an uploaded inclusion zone that home does not pass makes
    // the geofence invalid ("doesn't contain Home position"); the vehicle then arms and flies
    // without it rather than being kept on the ground by a fence it could never satisfy.
    let mut v = common::vehicle();
    let (mut sim, mut notes) = (Sim::new(), vec![]);
    run_until(&mut v, &mut sim, 0.5, &mut notes, |_, _| false);
    // A fence 100 m east: home is outside it.
    v.store_fence(square_fence(100.0, 10.0)).unwrap();
    let texts = texts_of(v.take_notes());
    assert!(
        texts
            .iter()
            .any(|t| t.contains("doesn't contain Home position")),
        "{texts:?}"
    );
    assert!(
        v.prearm().armable(),
        "the dropped zone does not block arming"
    );
    v.request(Request::Arm).unwrap();
    v.request(Request::Disarm { force: false }).unwrap();
    // A fence around home is kept, and the vehicle arms inside it.
    v.store_fence(square_fence(0.0, 10.0)).unwrap();
    let texts = texts_of(v.take_notes());
    assert!(
        !texts.iter().any(|t| t.contains("Geofence invalid")),
        "{texts:?}"
    );
    v.request(Request::Arm).unwrap();
    assert!(v.armed());
}

#[test]
fn simple_limits_land_beyond_gf_max_hor_dist_and_terminate_above_gf_max_ver_dist() {
    // GF_ACTION 5 (land) on GF_MAX_HOR_DIST, no fence uploaded.
    let mut p = ParamTable::new();
    p.set("GF_ACTION", 5.0, false).unwrap();
    p.set("GF_MAX_HOR_DIST", 6.0, false).unwrap();
    let mut v = common::vehicle_with(p);
    let (mut sim, mut notes) = (Sim::new(), vec![]);
    airborne(&mut v, &mut sim, &mut notes);
    let g = LocalOrigin(ORIGIN).to_geo(&Vector3::new(20.0, 0.0, 0.0));
    v.request(Request::Reposition {
        lat_deg: Some(g.lat_deg),
        lon_deg: Some(g.lon_deg),
        alt_amsl_m: None,
        heading_rad: None,
    })
    .unwrap();
    assert!(
        run_until(&mut v, &mut sim, 40.0, &mut notes, |v, _| v.state()
            == State::Land),
        "{:?}",
        texts(&notes)
    );
    assert!(texts(&notes)
        .iter()
        .any(|t| t.contains("GF_MAX_HOR_DIST") && t.contains("Land")));
    assert!(run_until(&mut v, &mut sim, 60.0, &mut notes, |v, _| !v.armed()));
    let e = east(&sim);
    assert!(e > 6.0 && e < 15.0, "landed {e:.1} m east");

    // GF_ACTION 4 (terminate) on GF_MAX_VER_DIST: motors off during the climb.
    let mut p = ParamTable::new();
    p.set("GF_ACTION", 4.0, false).unwrap();
    p.set("GF_MAX_VER_DIST", 1.5, false).unwrap();
    let mut v = common::vehicle_with(p);
    let (mut sim, mut notes) = (Sim::new(), vec![]);
    run_until(&mut v, &mut sim, 0.5, &mut notes, |_, _| false);
    v.request(Request::Arm).unwrap();
    v.request(Request::Takeoff { rel_alt_m: None }).unwrap();
    let mut top: f64 = 0.0;
    assert!(run_until(&mut v, &mut sim, 30.0, &mut notes, |v, s| {
        top = top.max(s.x[ix::Z]);
        !v.armed()
    }));
    assert!(
        top > 1.5 && top < 2.2,
        "terminated at {top:.2} m (limit 1.5 m)"
    );
    assert_eq!(v.actuators(), quad_model::Input4::zeros());
    assert!(texts(&notes).iter().any(|t| t.contains("Terminate")));
}
