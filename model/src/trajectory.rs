//! A time-parametrised polyline: the letters path flown as a trajectory (for the in-process
//! flights, figures and benches; the autopilot's mission-to-path planner is separate).
//!
//! Each segment is flown with a symmetric accelerate / decelerate profile between corner speeds.
//! The corner speed shrinks with the turn angle (`κ cos(θ/2)`: zero for a reversal, full on a
//! straight continuation) so the corner can be turned with little rounding, and the acceleration
//! is the smallest that fits the whole path into the given duration (found by bisection).

use crate::letters::CORNERS_M;

/// A polyline with its speed profile.
#[derive(Clone, Debug)]
pub struct PolylineTrajectory {
    corners: Vec<(f64, f64)>,
    corner_speed: Vec<f64>,
    /// Start time of each segment, s (last entry: end of the path).
    t_start: Vec<f64>,
    accel_m_s2: f64,
}

impl PolylineTrajectory {
    /// Fly `corners` in `duration_s` with corner-speed scale `kappa_m_s`.
    pub fn new(corners: &[(f64, f64)], duration_s: f64, kappa_m_s: f64) -> Self {
        assert!(corners.len() >= 2 && duration_s > 0.0);
        let n = corners.len();
        let mut corner_speed = vec![0.0; n];
        for i in 1..n - 1 {
            let (a, b, c) = (corners[i - 1], corners[i], corners[i + 1]);
            let (u, v) = ((b.0 - a.0, b.1 - a.1), (c.0 - b.0, c.1 - b.1));
            let cos = (u.0 * v.0 + u.1 * v.1) / (norm(u) * norm(v));
            let half = (0.5 * (1.0 + cos)).max(0.0).sqrt(); // cos(θ/2)
            corner_speed[i] = kappa_m_s * half * half;
        }
        let mut traj = Self {
            corners: corners.to_vec(),
            corner_speed,
            t_start: vec![0.0; n],
            accel_m_s2: 1.0,
        };
        // total time decreases with the acceleration: bisect for the duration
        let (mut lo, mut hi) = (1e-4_f64, 100.0_f64);
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if traj.total_time(mid) > duration_s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        traj.accel_m_s2 = hi;
        let mut t = 0.0;
        for i in 0..n - 1 {
            traj.t_start[i] = t;
            t += traj.segment_time(i, hi);
        }
        traj.t_start[n - 1] = t;
        traj
    }

    /// The course's letters in `duration_s` (40 s in the course).
    pub fn letters(duration_s: f64) -> Self {
        Self::new(&CORNERS_M, duration_s, 0.2)
    }

    /// The corners.
    pub fn corners(&self) -> &[(f64, f64)] {
        &self.corners
    }

    /// Path acceleration used by the profile, m/s².
    pub fn accel_m_s2(&self) -> f64 {
        self.accel_m_s2
    }

    /// Duration of the whole path, s.
    pub fn duration_s(&self) -> f64 {
        *self.t_start.last().expect("at least two corners")
    }

    /// Position (x, y) at time `t_s` (clamped to the ends).
    pub fn position(&self, t_s: f64) -> (f64, f64) {
        let n = self.corners.len();
        if t_s <= 0.0 {
            return self.corners[0];
        }
        if t_s >= self.duration_s() {
            return self.corners[n - 1];
        }
        let i = self.t_start.partition_point(|&s| s <= t_s) - 1;
        let i = i.min(n - 2);
        let s = self.distance_along(i, t_s - self.t_start[i]);
        let (a, b) = (self.corners[i], self.corners[i + 1]);
        let l = norm((b.0 - a.0, b.1 - a.1));
        let f = (s / l).clamp(0.0, 1.0);
        (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
    }

    fn seg(&self, i: usize) -> (f64, f64, f64) {
        let (a, b) = (self.corners[i], self.corners[i + 1]);
        (
            norm((b.0 - a.0, b.1 - a.1)),
            self.corner_speed[i],
            self.corner_speed[i + 1],
        )
    }

    fn peak(&self, i: usize, acc: f64) -> f64 {
        let (l, v0, v1) = self.seg(i);
        (acc * l + 0.5 * (v0 * v0 + v1 * v1)).sqrt()
    }

    fn segment_time(&self, i: usize, acc: f64) -> f64 {
        let (_, v0, v1) = self.seg(i);
        (2.0 * self.peak(i, acc) - v0 - v1) / acc
    }

    fn total_time(&self, acc: f64) -> f64 {
        (0..self.corners.len() - 1)
            .map(|i| self.segment_time(i, acc))
            .sum()
    }

    /// Distance travelled along segment `i` after `tau` seconds in it.
    fn distance_along(&self, i: usize, tau: f64) -> f64 {
        let a = self.accel_m_s2;
        let (l, v0, _) = self.seg(i);
        let vp = self.peak(i, a);
        let t1 = (vp - v0) / a;
        if tau <= t1 {
            v0 * tau + 0.5 * a * tau * tau
        } else {
            let t2 = tau - t1;
            let s1 = v0 * t1 + 0.5 * a * t1 * t1;
            (s1 + vp * t2 - 0.5 * a * t2 * t2).min(l)
        }
        .clamp(0.0, l)
    }
}

fn norm(v: (f64, f64)) -> f64 {
    (v.0 * v.0 + v.1 * v.1).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::distance_to_polyline;

    #[test]
    fn letters_take_the_given_time_and_pass_every_corner() {
        let t = PolylineTrajectory::letters(40.0);
        assert!((t.duration_s() - 40.0).abs() < 1e-6, "{}", t.duration_s());
        for (i, c) in CORNERS_M.iter().enumerate() {
            let p = t.position(t.t_start[i]);
            assert!(norm((p.0 - c.0, p.1 - c.1)) < 1e-9, "corner {i}");
        }
        // continuous and on the path everywhere
        let mut prev = t.position(0.0);
        for k in 1..=4000 {
            let p = t.position(k as f64 * 0.01);
            assert!(distance_to_polyline(p, &CORNERS_M) < 1e-9);
            assert!(norm((p.0 - prev.0, p.1 - prev.1)) < 0.01, "jump at {k}");
            prev = p;
        }
    }
}
