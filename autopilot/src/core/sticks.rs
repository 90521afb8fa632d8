//! Manual control (MANUAL_CONTROL from a joystick or MAVSDK's manual_control plugin) in the
//! vehicle's terms: the four sticks normalised as PX4's `manual_control_setpoint` has them, the
//! freshness rule (`COM_RC_LOSS_T`, on vehicle time as PX4 SITL's lockstep clock) and PX4's
//! stick shaping (`math::expo_deadzone`, lib/mathlib; `Sticks.cpp` in flight_mode_manager).

use crate::core::geo::wrap_pi;

/// The sticks, PX4's `manual_control_setpoint` normalisation: MANUAL_CONTROL x / y / r are
/// -1000..1000 and z 0..1000 with 500 centred (what MAVSDK sends for z 0..1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sticks {
    /// Pitch stick, forward positive, -1..1 (MANUAL_CONTROL x).
    pub pitch: f64,
    /// Roll stick, right positive, -1..1 (y).
    pub roll: f64,
    /// Throttle, -1..1 with 0 centred (z 0..1000 mapped as PX4: z / 500 - 1).
    pub throttle: f64,
    /// Yaw stick, clockwise positive, -1..1 (r).
    pub yaw: f64,
}

impl Sticks {
    /// From MANUAL_CONTROL's integer axes (clamped to their ranges).
    pub fn from_mavlink(x: i16, y: i16, z: i16, r: i16) -> Self {
        let n = |v: i16| (v as f64 / 1000.0).clamp(-1.0, 1.0);
        Self {
            pitch: n(x),
            roll: n(y),
            throttle: (z as f64 / 500.0 - 1.0).clamp(-1.0, 1.0),
            yaw: n(r),
        }
    }

    /// All centred.
    pub fn centred() -> Self {
        Self {
            pitch: 0.0,
            roll: 0.0,
            throttle: 0.0,
            yaw: 0.0,
        }
    }
}

/// How sticks become speeds (`params::Config::sticks`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickConfig {
    /// `MAN_DEADZONE`: stick deadzone around the centre, 0..1.
    pub deadzone: f64,
    /// `MPC_XY_MAN_EXPO`: horizontal expo, 0 linear .. 1 cubic.
    pub expo_xy: f64,
    /// `MPC_Z_MAN_EXPO`: vertical expo.
    pub expo_z: f64,
    /// `MPC_YAW_EXPO`: yaw expo.
    pub expo_yaw: f64,
    /// `MPC_VEL_MANUAL`: horizontal speed at full stick in POSCTL, m/s.
    pub vel_manual_m_s: f64,
    /// `MPC_MAN_Y_MAX`: yaw rate at full stick, rad/s.
    pub yaw_rate_max_rad_s: f64,
    /// `MPC_MAN_TILT_MAX`: tilt at full stick in ALTCTL, rad.
    pub tilt_max_rad: f64,
    /// `COM_RC_LOSS_T`: sticks older than this are lost, s.
    pub loss_t_s: f64,
    /// `COM_RC_IN_MODE`: MANUAL_CONTROL is taken (1 joystick only, 2 and 3 either source; 0 RC
    /// only and 4 disabled ignore it: this simulator has no RC receiver).
    pub accept_mavlink: bool,
}

/// PX4's `math::deadzone`: 0 inside, then linear to +-1.
pub fn deadzone(x: f64, dz: f64) -> f64 {
    let x = x.clamp(-1.0, 1.0);
    if x.abs() <= dz {
        0.0
    } else {
        (x - dz * x.signum()) / (1.0 - dz)
    }
}

/// PX4's `math::expo`: `(1 - e) x + e x^3`.
pub fn expo(x: f64, e: f64) -> f64 {
    let x = x.clamp(-1.0, 1.0);
    let e = e.clamp(0.0, 1.0);
    (1.0 - e) * x + e * x * x * x
}

/// PX4's `math::expo_deadzone`.
pub fn expo_deadzone(x: f64, e: f64, dz: f64) -> f64 {
    expo(deadzone(x, dz), e)
}

/// What the sticks ask for, in the vehicle's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickDemand {
    /// Forward / right, -1..1 after expo and deadzone (body heading frame).
    pub forward: f64,
    /// Right.
    pub right: f64,
    /// Vertical velocity, m/s, up positive.
    pub up_m_s: f64,
    /// Model yaw rate (counter-clockwise positive), rad/s.
    pub yaw_rate_rad_s: f64,
}

/// Shape the sticks (PX4 `Sticks::getPositionExpo` and FlightTaskManualAltitude): throttle to
/// a climb / descent speed within `up_m_s` / `down_m_s`, yaw stick to a rate (clockwise stick =
/// clockwise seen from above = negative model yaw rate).
pub fn demand(s: &Sticks, c: &StickConfig, up_m_s: f64, down_m_s: f64) -> StickDemand {
    let z = expo_deadzone(s.throttle, c.expo_z, c.deadzone);
    StickDemand {
        forward: expo_deadzone(s.pitch, c.expo_xy, c.deadzone),
        right: expo_deadzone(s.roll, c.expo_xy, c.deadzone),
        up_m_s: if z >= 0.0 { z * up_m_s } else { z * down_m_s },
        yaw_rate_rad_s: -expo_deadzone(s.yaw, c.expo_yaw, c.deadzone) * c.yaw_rate_max_rad_s,
    }
}

/// Forward / right in the heading frame at model yaw `yaw_rad` -> world ENU (x east, y north).
pub fn heading_to_enu(forward: f64, right: f64, yaw_rad: f64) -> (f64, f64) {
    let (s, c) = wrap_pi(yaw_rad).sin_cos();
    // Forward is (cos, sin) of the model yaw; right is forward turned clockwise.
    (forward * c + right * s, forward * s - right * c)
}

/// The newest sticks, when they came, and whether any came since arming.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StickStream {
    last: Option<(Sticks, f64)>,
}

impl StickStream {
    /// Take sticks at vehicle time `at_s`.
    pub fn accept(&mut self, s: Sticks, at_s: f64) {
        self.last = Some((s, at_s));
    }

    /// The sticks if younger than `loss_t_s` (PX4: `COM_RC_LOSS_T`).
    pub fn fresh(&self, now_s: f64, loss_t_s: f64) -> Option<Sticks> {
        self.last
            .filter(|(_, at)| now_s < at + loss_t_s)
            .map(|(s, _)| s)
    }

    /// Ever received.
    pub fn seen(&self) -> bool {
        self.last.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamTable;

    #[test]
    fn mavlink_axes_normalise_as_px4() {
        // (x, y, z, r) -> (pitch, roll, throttle, yaw)
        for ((x, y, z, r), want) in [
            ((0, 0, 500, 0), (0.0, 0.0, 0.0, 0.0)),
            ((1000, -1000, 1000, 500), (1.0, -1.0, 1.0, 0.5)),
            ((-1000, 250, 0, -1000), (-1.0, 0.25, -1.0, -1.0)),
            ((2000, 0, 2000, 0), (1.0, 0.0, 1.0, 0.0)),
        ] {
            let s = Sticks::from_mavlink(x, y, z, r);
            assert_eq!(
                (s.pitch, s.roll, s.throttle, s.yaw),
                want,
                "{x} {y} {z} {r}"
            );
        }
    }

    #[test]
    fn expo_deadzone_is_px4s() {
        // (x, expo, deadzone, expected)
        for (x, e, dz, want) in [
            (0.05, 0.6, 0.1, 0.0),
            (-0.1, 0.6, 0.1, 0.0),
            (1.0, 0.6, 0.1, 1.0),
            (-1.0, 0.6, 0.1, -1.0),
            (0.55, 0.0, 0.1, 0.5),
            (0.5, 1.0, 0.0, 0.125),
            (0.5, 0.6, 0.0, 0.4 * 0.5 + 0.6 * 0.125),
        ] {
            let got = expo_deadzone(x, e, dz);
            assert!((got - want).abs() < 1e-12, "{x} {e} {dz}: {got}");
        }
    }

    #[test]
    fn demand_maps_each_stick_to_its_axis() {
        let c = ParamTable::new().config().modes.sticks;
        let full = |p, r, t, y| {
            demand(
                &Sticks {
                    pitch: p,
                    roll: r,
                    throttle: t,
                    yaw: y,
                },
                &c,
                1.0,
                0.7,
            )
        };
        let d = full(1.0, 0.0, 0.0, 0.0);
        assert_eq!(
            (d.forward, d.right, d.up_m_s, d.yaw_rate_rad_s),
            (1.0, 0.0, 0.0, 0.0)
        );
        let d = full(0.0, -1.0, 1.0, 0.0);
        assert_eq!((d.right, d.up_m_s), (-1.0, 1.0));
        assert_eq!(full(0.0, 0.0, -1.0, 0.0).up_m_s, -0.7);
        // Yaw stick right: clockwise, a negative model (counter-clockwise) rate.
        let d = full(0.0, 0.0, 0.0, 1.0);
        assert!((d.yaw_rate_rad_s + c.yaw_rate_max_rad_s).abs() < 1e-12);
    }

    #[test]
    fn heading_frame_rotates_to_enu() {
        use std::f64::consts::FRAC_PI_2;
        // Facing east (yaw 0): forward is east, right is south.
        let (e, n) = heading_to_enu(1.0, 0.0, 0.0);
        assert!((e - 1.0).abs() < 1e-12 && n.abs() < 1e-12);
        let (e, n) = heading_to_enu(0.0, 1.0, 0.0);
        assert!(e.abs() < 1e-12 && (n + 1.0).abs() < 1e-12);
        // Facing north: forward is north, right is east.
        let (e, n) = heading_to_enu(1.0, 1.0, FRAC_PI_2);
        assert!((e - 1.0).abs() < 1e-12 && (n - 1.0).abs() < 1e-12);
    }

    #[test]
    fn sticks_go_stale_after_com_rc_loss_t() {
        let mut s = StickStream::default();
        assert!(!s.seen() && s.fresh(0.0, 0.5).is_none());
        s.accept(Sticks::centred(), 1.0);
        assert!(s.seen());
        assert_eq!(s.fresh(1.49, 0.5), Some(Sticks::centred()));
        assert_eq!(s.fresh(1.5, 0.5), None);
    }
}
