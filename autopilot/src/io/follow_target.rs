//! FOLLOW_TARGET (MAVSDK's follow_me, QGC's follow-me): the target's position (lat / lon 1e-7
//! deg, AMSL altitude; needs `est_capabilities` bit 0, as PX4's receiver) and, when finite, its
//! NED velocity, converted to the local ENU frame here and handed to the vehicle. Without a
//! position the message is refused with a STATUSTEXT at most every [`TEXT_INTERVAL_S`].

use crate::core::geo::GeoPoint;
use crate::core::notice::{Notice, Severity};
use crate::core::time::WallTime;
use crate::core::vehicle::Vehicle;
use mavlink::dialects::common::FOLLOW_TARGET_DATA;
use nalgebra::Vector3;

/// Minimum wall time between two refusal texts, s.
pub const TEXT_INTERVAL_S: f64 = 5.0;

/// The refusal-text rate limit.
#[derive(Debug, Default)]
pub struct FollowTarget {
    last_text: Option<WallTime>,
}

impl FollowTarget {
    /// Handle one FOLLOW_TARGET at wall time `now`; a STATUSTEXT when one is due.
    pub fn on_message(
        &mut self,
        v: &mut Vehicle,
        m: &FOLLOW_TARGET_DATA,
        now: WallTime,
    ) -> Option<Notice> {
        let lat = m.lat as f64 * 1e-7;
        let lon = m.lon as f64 * 1e-7;
        let ok = m.est_capabilities & 1 != 0
            && m.alt.is_finite()
            && (-90.0..=90.0).contains(&lat)
            && (-180.0..=180.0).contains(&lon);
        if !ok {
            if self
                .last_text
                .is_some_and(|t| now.since(t) < TEXT_INTERVAL_S)
            {
                return None;
            }
            self.last_text = Some(now);
            return Some(Notice::new(
                Severity::Warning,
                "FOLLOW_TARGET refused: no valid position (est_capabilities bit 0, lat/lon, alt)",
            ));
        }
        let g = GeoPoint {
            lat_deg: lat,
            lon_deg: lon,
            alt_amsl_m: m.alt as f64,
        };
        let Some(pos) = v.origin().map(|o| o.to_enu(&g)) else {
            // A target can only be placed once the vehicle's own frame is anchored.
            return None;
        };
        // NED -> ENU.
        let vel = m
            .vel
            .iter()
            .all(|x| x.is_finite())
            .then(|| Vector3::new(m.vel[1] as f64, m.vel[0] as f64, -m.vel[2] as f64));
        v.follow_target(pos, vel);
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::testing::{vehicle, HOME};

    #[test]
    fn positions_are_taken_and_bad_ones_refused() {
        let mut v = vehicle();
        let mut f = FollowTarget::default();
        let t = WallTime::from_s(1.0);
        let good = FOLLOW_TARGET_DATA {
            est_capabilities: 1,
            lat: (HOME.lat_deg * 1e7) as i32,
            lon: (HOME.lon_deg * 1e7) as i32,
            alt: HOME.alt_amsl_m as f32,
            vel: [1.0, 0.0, 0.0],
            ..Default::default()
        };
        assert!(f.on_message(&mut v, &good, t).is_none());
        let mut bad = good.clone();
        bad.est_capabilities = 0;
        assert!(f.on_message(&mut v, &bad, t).is_some());
        assert!(f.on_message(&mut v, &bad, t).is_none(), "rate limited");
    }
}
