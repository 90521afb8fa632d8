//! Global (WGS-84 latitude, longitude, altitude) <-> local ENU around a home point.
//!
//! A local tangent-plane (equirectangular) projection on a sphere of the WGS-84 equatorial radius:
//! exact enough for SITL flights of a few kilometres, and the same formula on both ends of every
//! link (plant, autopilot, ground-station tools), so a point survives the round trip to the millimetre.

use nalgebra::Vector3;

/// Earth radius used by the projection, m (WGS-84 semi-major axis).
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// A geodetic point: degrees, degrees, metres above mean sea level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoPoint {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Altitude above mean sea level, m.
    pub alt_amsl_m: f64,
}

impl GeoPoint {
    /// PX4 SITL's default home (its SIH and Gazebo worlds): Zurich, 488 m AMSL; the plant's
    /// default, so scripts written for PX4 SITL with hard-coded coordinates fly unchanged.
    pub const PX4_HOME: GeoPoint = GeoPoint {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_amsl_m: 488.0,
    };

    /// The course's home: EPFL, Lausanne (the demo's course profile flies here).
    pub const EPFL: GeoPoint = GeoPoint {
        lat_deg: 46.5191,
        lon_deg: 6.5668,
        alt_amsl_m: 400.0,
    };

    /// ENU offset of `self` from `home`, m.
    pub fn to_local_enu(&self, home: &GeoPoint) -> Vector3<f64> {
        let north = (self.lat_deg - home.lat_deg).to_radians() * EARTH_RADIUS_M;
        let east = (self.lon_deg - home.lon_deg).to_radians()
            * EARTH_RADIUS_M
            * home.lat_deg.to_radians().cos();
        Vector3::new(east, north, self.alt_amsl_m - home.alt_amsl_m)
    }

    /// The point at ENU offset `enu_m` from `home`.
    pub fn from_local_enu(home: &GeoPoint, enu_m: &Vector3<f64>) -> GeoPoint {
        GeoPoint {
            lat_deg: home.lat_deg + (enu_m[1] / EARTH_RADIUS_M).to_degrees(),
            lon_deg: home.lon_deg
                + (enu_m[0] / (EARTH_RADIUS_M * home.lat_deg.to_radians().cos())).to_degrees(),
            alt_amsl_m: home.alt_amsl_m + enu_m[2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_round_trip_is_exact_to_a_micrometre() {
        let home = GeoPoint::EPFL;
        for enu in [
            Vector3::new(3.5, 1.0, 2.0),
            Vector3::new(-1500.0, 800.0, -3.0),
        ] {
            let g = GeoPoint::from_local_enu(&home, &enu);
            assert!((g.to_local_enu(&home) - enu).amax() < 1e-6);
        }
    }

    #[test]
    fn one_e7_degree_of_latitude_is_about_1_1_cm() {
        let home = GeoPoint::EPFL;
        let p = GeoPoint {
            lat_deg: home.lat_deg + 1e-7,
            ..home
        };
        assert!((p.to_local_enu(&home)[1] - 0.01113).abs() < 1e-4);
    }
}
