//! Anchoring the local frame at the plant's: once, while disarmed, the origin becomes the
//! plant's geodetic position (its HIL_STATE_QUATERNION) minus the local position of the estimate
//! of the same instant, so our lat/lon and the plant's agree. Pure: the shell offers each pair
//! it has; the vehicle is told the origin once.

use crate::core::geo::{GeoPoint, LocalOrigin};
use nalgebra::Vector3;

/// Whether the origin has been taken from the plant yet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OriginAnchor {
    anchored: bool,
}

/// One timed fix: a vehicle-time stamp (the plant's `time_usec`, µs) and a value of that instant.
pub type Stamped<T> = (u64, T);

impl OriginAnchor {
    /// Whether the origin has been anchored.
    pub fn anchored(&self) -> bool {
        self.anchored
    }

    /// The plant's position `truth` and the estimate's local position `estimate_enu_m` (ENU, m),
    /// each with its stamp: the origin to use, the first time both are of one instant while
    /// disarmed; None otherwise (and ever after).
    pub fn offer(
        &mut self,
        armed: bool,
        truth: Option<Stamped<GeoPoint>>,
        estimate_enu_m: Option<Stamped<Vector3<f64>>>,
    ) -> Option<GeoPoint> {
        if self.anchored || armed {
            return None;
        }
        let ((t_truth, here), (t_est, p)) = (truth?, estimate_enu_m?);
        if t_truth != t_est {
            return None;
        }
        self.anchored = true;
        Some(LocalOrigin(here).to_geo(&-p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLANT: GeoPoint = GeoPoint {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_amsl_m: 488.0,
    };

    #[test]
    fn once_disarmed_from_one_instant() {
        let p = Vector3::new(3.0, -4.0, 0.5);
        // (armed, truth stamp, estimate stamp) -> anchored?
        let cases = [
            (true, Some(10), Some(10), false),
            (false, Some(10), Some(20), false),
            (false, None, Some(10), false),
            (false, Some(10), None, false),
            (false, Some(10), Some(10), true),
        ];
        for (armed, tt, te, want) in cases {
            let mut a = OriginAnchor::default();
            let o = a.offer(armed, tt.map(|t| (t, PLANT)), te.map(|t| (t, p)));
            assert_eq!(o.is_some(), want, "{armed} {tt:?} {te:?}");
            assert_eq!(a.anchored(), want);
            if let Some(o) = o {
                // The estimate's position, seen from the new origin, is where the plant is (to the
                // projection's micrometres: the two projections have different origins).
                let back = LocalOrigin(o).to_enu(&PLANT);
                assert!((back - p).norm() < 1e-3, "{back}");
                // Never again.
                assert!(a.offer(false, Some((20, PLANT)), Some((20, p))).is_none());
            }
        }
    }
}
