//! The course's "MPC" letters reference (`Quad.MPC_ref`).

/// The 15 corners (x east, y north) in metres, course scale (0.5 m grid).
pub const CORNERS_M: [(f64, f64); 15] = [
    // M
    (0.0, 0.0),
    (0.0, 1.0),
    (0.5, 0.5),
    (1.0, 1.0),
    (1.0, 0.0),
    // P
    (1.5, 0.0),
    (1.5, 1.0),
    (2.0, 1.0),
    (2.0, 0.5),
    (1.5, 0.5),
    (1.5, 0.0),
    // C
    (3.5, 0.0),
    (2.5, 0.0),
    (2.5, 1.0),
    (3.5, 1.0),
];

/// The course's flight time for the whole path, s.
pub const COURSE_DURATION_S: f64 = 40.0;

/// Cumulative arc length at each corner, m (first 0, last the total 11.9142 m).
pub fn cumulative_length_m() -> [f64; 15] {
    let mut s = [0.0; 15];
    for i in 1..15 {
        let (a, b) = (CORNERS_M[i - 1], CORNERS_M[i]);
        s[i] = s[i - 1] + ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    }
    s
}

/// Total path length, m.
pub fn length_m() -> f64 {
    cumulative_length_m()[14]
}

/// Where the corners flown at constant speed (the whole path in [`COURSE_DURATION_S`]) are at
/// `t_s`: (x, y), m; the start before 0, the last corner after the course.
pub fn paced_position(t_s: f64) -> (f64, f64) {
    let s = cumulative_length_m();
    let total = s[14];
    let t = t_s.clamp(0.0, COURSE_DURATION_S);
    let along = total * t / COURSE_DURATION_S;
    let i = (1..15).find(|&i| s[i] >= along).unwrap_or(14);
    let frac = if s[i] > s[i - 1] {
        (along - s[i - 1]) / (s[i] - s[i - 1])
    } else {
        1.0
    };
    let (a, b) = (CORNERS_M[i - 1], CORNERS_M[i]);
    (a.0 + frac * (b.0 - a.0), a.1 + frac * (b.1 - a.1))
}

/// The course's reference `[x, y, z, yaw]` at time `t_s` for a flight of `duration_s`:
/// xy is the end of the current segment (piecewise constant, no interpolation), z a ramp t/T, yaw 0.
pub fn course_reference(t_s: f64, duration_s: f64) -> [f64; 4] {
    let s = cumulative_length_m();
    let total = s[14];
    let passed = s
        .iter()
        .filter(|&&si| duration_s * si / total <= t_s)
        .count();
    let (x, y) = CORNERS_M[passed.min(14)];
    [x, y, t_s / duration_s, 0.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_has_15_points_14_segments_and_course_length() {
        assert_eq!(CORNERS_M.len(), 15);
        assert!((length_m() - 11.9142).abs() < 1e-4, "{}", length_m());
    }

    #[test]
    fn reference_steps_at_the_course_breakpoints() {
        assert_eq!(course_reference(0.0, 40.0)[..2], [0.0, 1.0]);
        assert_eq!(course_reference(3.3, 40.0)[..2], [0.0, 1.0]);
        assert_eq!(course_reference(3.4, 40.0)[..2], [0.5, 0.5]);
        assert_eq!(course_reference(36.7, 40.0)[..2], [3.5, 1.0]);
        assert_eq!(course_reference(45.0, 40.0)[..2], [3.5, 1.0]);
        assert!((course_reference(20.0, 40.0)[2] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn paced_position_follows_the_corners_at_the_course_pace() {
        assert_eq!(paced_position(-1.0), (0.0, 0.0));
        let end = paced_position(COURSE_DURATION_S);
        assert!((end.0 - 3.5).abs() < 1e-9 && (end.1 - 1.0).abs() < 1e-9);
        for i in 0..400 {
            let p = paced_position(i as f64 * 0.1);
            let d = crate::path::distance_to_polyline(p, &CORNERS_M);
            assert!(d < 1e-9, "t = {}: {d}", i as f64 * 0.1);
        }
        // Constant speed: 11.9142 m / 40 s.
        let (a, b) = (paced_position(1.0), paced_position(2.0));
        let v = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        assert!((v - 11.9142 / 40.0).abs() < 1e-3, "{v}");
    }
}
