//! The state and input layout.
//!
//! x = [ωx ωy ωz, α β γ, vx vy vz, x y z]: body rates (rad/s), roll / pitch / yaw (rad),
//! world ENU velocity (m/s), world ENU position (m). u = [u1 u2 u3 u4] rotor inputs in [0, 1.5].

use nalgebra::{SVector, Vector3};

/// The 12-element state vector (layout in [`ix`]).
pub type State12 = SVector<f64, 12>;
/// The four rotor inputs.
pub type Input4 = SVector<f64, 4>;

/// Index of every state component; use these instead of bare numbers.
pub mod ix {
    /// Body rate about x (roll rate), rad/s.
    pub const WX: usize = 0;
    /// Body rate about y (pitch rate), rad/s.
    pub const WY: usize = 1;
    /// Body rate about z (yaw rate), rad/s.
    pub const WZ: usize = 2;
    /// Roll α, rad.
    pub const ROLL: usize = 3;
    /// Pitch β, rad.
    pub const PITCH: usize = 4;
    /// Yaw γ, rad (counter-clockwise about ENU up).
    pub const YAW: usize = 5;
    /// Velocity east, m/s.
    pub const VX: usize = 6;
    /// Velocity north, m/s.
    pub const VY: usize = 7;
    /// Velocity up, m/s.
    pub const VZ: usize = 8;
    /// Position east, m.
    pub const X: usize = 9;
    /// Position north, m.
    pub const Y: usize = 10;
    /// Position up, m.
    pub const Z: usize = 11;
    /// Body rates.
    pub const OMEGA: [usize; 3] = [WX, WY, WZ];
    /// Euler angles.
    pub const ANGLES: [usize; 3] = [ROLL, PITCH, YAW];
    /// Velocity.
    pub const VEL: [usize; 3] = [VX, VY, VZ];
    /// Position.
    pub const POS: [usize; 3] = [X, Y, Z];
}

/// Typed accessors on the state vector.
pub trait StateExt {
    /// Body rates ωx, ωy, ωz in rad/s.
    fn omega_rad_s(&self) -> Vector3<f64>;
    /// Roll, pitch, yaw in rad.
    fn euler_rad(&self) -> Vector3<f64>;
    /// ENU velocity in m/s.
    fn vel_enu_m_s(&self) -> Vector3<f64>;
    /// ENU position in m.
    fn pos_enu_m(&self) -> Vector3<f64>;
    /// Tilt angle between body z and world up, rad.
    fn tilt_rad(&self) -> f64;
}

impl StateExt for State12 {
    fn omega_rad_s(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(ix::WX).into()
    }
    fn euler_rad(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(ix::ROLL).into()
    }
    fn vel_enu_m_s(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(ix::VX).into()
    }
    fn pos_enu_m(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(ix::X).into()
    }
    fn tilt_rad(&self) -> f64 {
        (self[ix::ROLL].cos() * self[ix::PITCH].cos())
            .clamp(-1.0, 1.0)
            .acos()
    }
}
