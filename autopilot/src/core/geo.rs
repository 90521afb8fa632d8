//! Global (WGS-84 latitude/longitude/altitude) <-> local ENU around an origin.
//!
//! A flat-earth (equirectangular) projection: missions span at most a few kilometres, where its
//! error is centimetres, and the plant uses the same projection for its own lat/lon.

use nalgebra::Vector3;

/// Mean earth radius, m (the shared one in `quad_model::geo`, so the plant's lat/lon and ours agree).
pub const EARTH_RADIUS_M: f64 = quad_model::geo::EARTH_RADIUS_M;

/// The one geodetic point type of every crate (plant, autopilot, launcher, tests).
pub use quad_model::geo::GeoPoint;

/// The local frame's anchor: the geodetic point of local ENU (0, 0, 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalOrigin(pub GeoPoint);

impl LocalOrigin {
    /// Geodetic point -> local ENU, m (the projection every process uses: `quad_model::geo`).
    pub fn to_enu(&self, p: &GeoPoint) -> Vector3<f64> {
        p.to_local_enu(&self.0)
    }

    /// Local ENU, m -> geodetic point.
    pub fn to_geo(&self, enu_m: &Vector3<f64>) -> GeoPoint {
        GeoPoint::from_local_enu(&self.0, enu_m)
    }
}

/// Model yaw (rad, counter-clockwise from east) from a compass heading (rad, clockwise from north).
pub fn yaw_enu_from_heading(heading_rad: f64) -> f64 {
    wrap_pi(std::f64::consts::FRAC_PI_2 - heading_rad)
}

/// Compass heading (rad, clockwise from north, in [0, 2pi)) from model yaw.
pub fn heading_from_yaw_enu(yaw_rad: f64) -> f64 {
    (std::f64::consts::FRAC_PI_2 - yaw_rad).rem_euclid(std::f64::consts::TAU)
}

pub use quad_model::angle::wrap_pi;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_scale() {
        let o = LocalOrigin(GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_amsl_m: 488.0,
        });
        let p = Vector3::new(120.0, -35.0, 10.0);
        let back = o.to_enu(&o.to_geo(&p));
        assert!((back - p).norm() < 1e-6);
        // One arc-minute of latitude is about one nautical mile.
        let g = GeoPoint {
            lat_deg: o.0.lat_deg + 1.0 / 60.0,
            ..o.0
        };
        assert!((o.to_enu(&g).y - 1855.3).abs() < 5.0);
    }

    #[test]
    fn heading_conventions() {
        assert!((yaw_enu_from_heading(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(yaw_enu_from_heading(std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((heading_from_yaw_enu(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
    }
}
