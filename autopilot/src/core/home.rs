//! Home: set from the first state the plant reports, moved to where the vehicle arms, and
//! re-anchored with the local frame (before arming). Its z is the ground level every mode lands on.

use crate::core::geo::{GeoPoint, LocalOrigin};
use nalgebra::Vector3;

/// Home: where we armed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Home {
    /// Geodetic.
    pub geo: GeoPoint,
    /// Local ENU, m.
    pub enu_m: Vector3<f64>,
    /// Yaw at home, rad.
    pub yaw_rad: f64,
    /// The local frame's origin it was placed from (a home exists only in an anchored frame).
    pub origin: LocalOrigin,
}

impl Home {
    /// Home at a local position (its geodetic point from the frame's origin).
    pub fn at(origin: &LocalOrigin, enu_m: Vector3<f64>, yaw_rad: f64) -> Self {
        Self {
            geo: origin.to_geo(&enu_m),
            enu_m,
            yaw_rad,
            origin: *origin,
        }
    }

    /// The same local point after the local frame moved to `origin`.
    pub fn reanchored(&self, origin: &LocalOrigin) -> Self {
        Self {
            geo: origin.to_geo(&self.enu_m),
            origin: *origin,
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_follows_the_origin_it_is_anchored_to() {
        let o = LocalOrigin(GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_amsl_m: 488.0,
        });
        let h = Home::at(&o, Vector3::new(0.0, 0.0, 0.0), 0.5);
        assert_eq!(h.geo, o.0);
        let o2 = LocalOrigin(GeoPoint {
            alt_amsl_m: 500.0,
            ..o.0
        });
        let h2 = h.reanchored(&o2);
        assert_eq!((h2.enu_m, h2.yaw_rad), (h.enu_m, h.yaw_rad));
        assert!((h2.geo.alt_amsl_m - 500.0).abs() < 1e-9);
    }
}
