//! One vehicle flies the same square mission (takeoff, three 10 m corners, RTL) over and over
//! against the in-process plant, as a ground station repeating `square.plan` would: every flight
//! must look like the first, down to its first rotor command (before the fix the controller's
//! observers kept the ground's wind-up from the last landing, -2.3 kg, into the next takeoff).
//! Prints one line per flight so a trend is visible before any break.
//!
//! The fixture's QP solves have no wall-clock limit, so the clarabel clock defect (see
//! `docs/reliability.md`, "200 flights in a row") shows only with a wall-clock limit,
//! `SOAK_SOLVE_FRAC=0.5` (the default before `MPC_SOLVE_FRAC` became 0). `SOAK_FLIGHTS` (default 4) sets the count.

use autopilot::core::commander::NavMode;
use autopilot::core::geo::LocalOrigin;
use autopilot::core::mission::item::{cmd, frame};
use autopilot::core::mission::RawItem;
use autopilot::core::vehicle::{Request, Vehicle};
use nalgebra::Vector3;
use quad_model::ix;

mod common;
use common::{run_until, Sim, ORIGIN};

fn item(seq: u16, command: u16, east_m: f64, north_m: f64, alt_m: f32) -> RawItem {
    let g = LocalOrigin(ORIGIN).to_geo(&Vector3::new(east_m, north_m, 0.0));
    RawItem {
        seq,
        frame: frame::GLOBAL_RELATIVE_ALT_INT,
        command,
        current: (seq == 0) as u8,
        autocontinue: 1,
        params: [0.5, 0.5, 0.0, f32::NAN],
        x: (g.lat_deg * 1e7).round() as i32,
        y: (g.lon_deg * 1e7).round() as i32,
        z: alt_m,
    }
}

/// `square.plan` around the origin.
fn square() -> Vec<RawItem> {
    vec![
        item(0, cmd::TAKEOFF, 0.0, 0.0, 2.5),
        item(1, cmd::WAYPOINT, 10.0, 0.0, 2.5),
        item(2, cmd::WAYPOINT, 10.0, 10.0, 2.5),
        item(3, cmd::WAYPOINT, 0.0, 10.0, 2.5),
        RawItem {
            frame: frame::MISSION,
            params: [0.0; 4],
            x: 0,
            y: 0,
            z: 0.0,
            ..item(4, cmd::RTL, 0.0, 0.0, 0.0)
        },
    ]
}

/// What one flight looked like on the simulated truth.
#[derive(Clone, Copy, Debug)]
struct Flight {
    duration_s: f64,
    max_tilt_rad: f64,
    max_speed_m_s: f64,
    extra_mass_kg: f64,
    yaw_at_arm_rad: f64,
    /// Where it took off (where the last flight landed), local ENU, m.
    at_arm_m: [f64; 2],
    /// The first rotor command of the flight.
    first_u: [f64; 4],
}

fn fly(v: &mut Vehicle, sim: &mut Sim) -> Option<Flight> {
    let mut notes = vec![];
    run_until(v, sim, 1.0, &mut notes, |_, _| false);
    v.store_mission(square()).unwrap();
    let yaw_at_arm_rad = sim.x[ix::YAW];
    let at_arm_m = [sim.x[ix::X], sim.x[ix::Y]];
    v.request(Request::Arm).unwrap();
    v.request(Request::SetMode(NavMode::Mission)).unwrap();
    let t0 = sim.t_s;
    let (mut max_tilt_rad, mut max_speed_m_s) = (0.0f64, 0.0f64);
    let mut first_u = None;
    let done = run_until(v, sim, 200.0, &mut notes, |v, s| {
        let u = v.actuators();
        if first_u.is_none() && u.amax() > 0.0 {
            first_u = Some([u[0], u[1], u[2], u[3]]);
        }
        max_tilt_rad = max_tilt_rad
            .max(s.x[ix::ROLL].abs())
            .max(s.x[ix::PITCH].abs());
        max_speed_m_s = max_speed_m_s.max(s.x.fixed_rows::<3>(ix::VX).norm());
        !v.armed()
    });
    done.then(|| Flight {
        duration_s: sim.t_s - t0,
        max_tilt_rad,
        max_speed_m_s,
        extra_mass_kg: v.control_stats().extra_mass_kg.unwrap_or(f64::NAN),
        yaw_at_arm_rad,
        at_arm_m,
        first_u: first_u.unwrap_or_default(),
    })
}

#[test]
fn the_same_square_flies_the_same_every_time() {
    let n: usize = std::env::var("SOAK_FLIGHTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4);
    let mut v = match std::env::var("SOAK_SOLVE_FRAC") {
        // The shell's default is 0.5: a wall-clock limit on every QP solve.
        Ok(f) => {
            let mut p = autopilot::params::ParamTable::new();
            p.set("MPC_SOLVE_FRAC", f.parse().expect("a number"), false)
                .expect("MPC_SOLVE_FRAC in range");
            Vehicle::new(p, ORIGIN)
        }
        Err(_) => common::vehicle(),
    };
    let mut sim = Sim::new();
    let mut first: Option<Flight> = None;
    for k in 1..=n {
        let f = fly(&mut v, &mut sim).unwrap_or_else(|| panic!("flight {k} did not end"));
        eprintln!(
            "flight {k:3}: {:6.1} s, tilt {:.4} rad, speed {:.2} m/s, mass {:+.3} kg, yaw at arm {:+.4} rad, \
             from ({:+.3}, {:+.3}) m",
            f.duration_s,
            f.max_tilt_rad,
            f.max_speed_m_s,
            f.extra_mass_kg,
            f.yaw_at_arm_rad,
            f.at_arm_m[0],
            f.at_arm_m[1],
        );
        let f0 = *first.get_or_insert(f);
        // Nothing of the last flight's controller state carries over into the takeoff.
        assert_eq!(f.first_u, f0.first_u, "flight {k}: first command");
        assert!(
            (f.max_tilt_rad - f0.max_tilt_rad).abs() < 0.01,
            "flight {k}: {f:?} vs the first {f0:?}"
        );
        assert!(
            (f.duration_s - f0.duration_s).abs() < 1.0,
            "flight {k}: {f:?}"
        );
    }
}
