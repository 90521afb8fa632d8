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
}
