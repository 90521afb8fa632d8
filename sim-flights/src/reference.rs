//! References over time for the in-process flights, built on the model's letters.

use autopilot::control::RefPoint;
use nalgebra::Vector3;
use quad_model::letters::{paced_position, COURSE_DURATION_S};
use quad_model::trajectory::PolylineTrajectory;

/// The cascade's letters: `path` in the plane (its corner-speed profile), climbing 1 m over the
/// course's 40 s.
pub fn letters_climbing(path: &PolylineTrajectory, t_s: f64) -> RefPoint {
    let (x, y) = path.position(t_s);
    RefPoint {
        pos_enu_m: Vector3::new(x, y, (t_s / COURSE_DURATION_S).min(1.0)),
        yaw_rad: 0.0,
    }
}

/// The letters at the course's pace: the reference moves along the corners at constant speed
/// (11.91 m in 40 s) instead of jumping to the segment end, and climbs z = t / 40 to 1 m.
pub fn letters_reference(t_s: f64) -> RefPoint {
    let t = t_s.clamp(0.0, COURSE_DURATION_S);
    let (x, y) = paced_position(t);
    RefPoint {
        pos_enu_m: Vector3::new(x, y, t / COURSE_DURATION_S),
        yaw_rad: 0.0,
    }
}

/// The 2 m / 45 degree step: from rest at the origin to (2, 2, 2) m and 45 degrees of yaw at t = 0.
pub fn step_reference(_t_s: f64) -> RefPoint {
    RefPoint {
        pos_enu_m: Vector3::new(2.0, 2.0, 2.0),
        yaw_rad: std::f64::consts::FRAC_PI_4,
    }
}
