//! How far a flown path is from a reference: the horizontal cross-track distance to a polyline,
//! the miss of a corner by a flown path, and the 3-D closest approach to a point.
//!
//! One definition for every judge of a flight: the launcher's summary (on the plant's truth log),
//! the SITL tests' truth checks and the in-process flights of the autopilot's tests and figures.

use nalgebra::{Vector2, Vector3};

/// A point with horizontal coordinates (x east, y north), m; the vertical one, if any, is ignored.
pub trait Xy {
    /// `[x, y]`.
    fn xy(&self) -> [f64; 2];
}

impl<T: Xy + ?Sized> Xy for &T {
    fn xy(&self) -> [f64; 2] {
        (**self).xy()
    }
}

impl Xy for [f64; 2] {
    fn xy(&self) -> [f64; 2] {
        *self
    }
}

impl Xy for [f64; 3] {
    fn xy(&self) -> [f64; 2] {
        [self[0], self[1]]
    }
}

impl Xy for (f64, f64) {
    fn xy(&self) -> [f64; 2] {
        [self.0, self.1]
    }
}

impl Xy for Vector2<f64> {
    fn xy(&self) -> [f64; 2] {
        [self[0], self[1]]
    }
}

impl Xy for Vector3<f64> {
    fn xy(&self) -> [f64; 2] {
        [self[0], self[1]]
    }
}

/// Horizontal distance between `a` and `b`, m.
pub fn horizontal_distance_m(a: impl Xy, b: impl Xy) -> f64 {
    let (a, b) = (a.xy(), b.xy());
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Horizontal distance from `p` to the segment `a`-`b`, m, and the fraction along the segment of
/// its nearest point (0 on a segment of zero length).
pub fn point_segment(p: impl Xy, a: impl Xy, b: impl Xy) -> (f64, f64) {
    let (p, a, b) = (p.xy(), a.xy(), b.xy());
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (horizontal_distance_m(p, [a[0] + t * dx, a[1] + t * dy]), t)
}

/// Cross-track error: horizontal distance from `p` to the polyline through `corners`, m
/// (infinite with fewer than two corners).
pub fn distance_to_polyline<C: Xy>(p: impl Xy, corners: &[C]) -> f64 {
    let p = p.xy();
    corners
        .windows(2)
        .map(|w| point_segment(p, &w[0], &w[1]).0)
        .fold(f64::INFINITY, f64::min)
}

/// Corner miss: horizontal distance from `corner` to the flown path through `samples`, taken
/// as straight between samples, m (infinite for no samples).
pub fn miss_distance_m<S: Xy>(corner: impl Xy, samples: &[S]) -> f64 {
    match samples {
        [] => f64::INFINITY,
        [only] => horizontal_distance_m(corner, only),
        _ => distance_to_polyline(corner, samples),
    }
}

/// Closest approach of the positions `points` to `target` in 3-D, m (infinite for no points).
pub fn closest_approach_m(points: impl IntoIterator<Item = [f64; 3]>, target: [f64; 3]) -> f64 {
    points
        .into_iter()
        .map(|p| {
            ((p[0] - target[0]).powi(2) + (p[1] - target[1]).powi(2) + (p[2] - target[2]).powi(2))
                .sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::letters::CORNERS_M;

    #[test]
    fn cross_track_is_zero_on_the_path_and_the_offset_beside_it() {
        for w in CORNERS_M.windows(2) {
            let mid = [(w[0].0 + w[1].0) / 2.0, (w[0].1 + w[1].1) / 2.0];
            assert!(distance_to_polyline(mid, &CORNERS_M) < 1e-12);
        }
        // Below the M's first stroke and left of everything: the start corner is nearest.
        assert!((distance_to_polyline([-0.3, -0.4], &CORNERS_M) - 0.5).abs() < 1e-12);
        assert_eq!(
            distance_to_polyline([0.0, 0.0], &CORNERS_M[..1]),
            f64::INFINITY
        );
    }

    #[test]
    fn point_segment_gives_the_fraction_and_survives_a_zero_length_segment() {
        let (d, t) = point_segment([1.0, 1.0], [0.0, 0.0], [2.0, 0.0]);
        assert_eq!((d, t), (1.0, 0.5));
        assert_eq!(
            point_segment([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]),
            (5.0, 0.0)
        );
    }

    #[test]
    fn a_corner_cut_short_misses_by_the_distance_to_the_flown_chord() {
        let flown = [[0.0, 0.9], [0.1, 1.0]];
        let miss = miss_distance_m((0.0, 1.0), &flown);
        assert!((miss - 0.5f64.sqrt() * 0.1).abs() < 1e-12, "{miss}");
        assert!((miss_distance_m((0.0, 1.0), &flown[..1]) - 0.1).abs() < 1e-12);
        let empty: [[f64; 2]; 0] = [];
        assert_eq!(miss_distance_m((0.0, 1.0), &empty), f64::INFINITY);
    }

    #[test]
    fn closest_approach_is_three_dimensional() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 3.0], [5.0, 5.0, 5.0]];
        assert_eq!(closest_approach_m(pts, [1.0, 0.0, 0.0]), 1.0);
        assert_eq!(closest_approach_m([], [1.0, 0.0, 0.0]), f64::INFINITY);
    }
}
