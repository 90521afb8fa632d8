//! Angles: one wrap for every crate, and the branch of an angle nearest another (for headings
//! that cross ±pi between an estimate, a plan and a reference).

use std::f64::consts::{PI, TAU};

/// Wrap an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else {
        w
    }
}

/// The angle equal to `a` modulo 2 pi that is nearest `to`.
pub fn nearest_branch(a: f64, to: f64) -> f64 {
    to + wrap_pi(a - to)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_and_finds_the_near_branch() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert_eq!(wrap_pi(0.5), 0.5);
        // -3.1 is 2 pi - 3.1 past +pi: near 3.1 it reads 3.18.
        assert!((nearest_branch(-3.1, 3.1) - (TAU - 3.1)).abs() < 1e-12);
        assert!((nearest_branch(0.2, 10.0 * PI) - (10.0 * PI + 0.2)).abs() < 1e-9);
    }
}
