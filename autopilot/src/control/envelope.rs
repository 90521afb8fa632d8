//! The px4 flight envelope of the linear cascade: translational MPCs in flat coordinates and
//! their exact conversion to rotor commands (docs/control.md, "The px4 envelope").
//!
//! The seed's four subsystems are linearised at hover (`model.md` sections 6-7): `a_x = g β`
//! holds for a few degrees, not at 45. Here the x and y MPCs plan on the chain
//! `[j, a, v, p]` (jerk, acceleration, velocity, position of one world axis) with the snap as
//! input, and z on `[v, p]` with the acceleration as input ([`super::translational`]). The
//! chain is linear and exact; the nonlinearity lives in the map between the flat state and the
//! vehicle's, which this module evaluates exactly (the Euler rates of the model are its body
//! rates; `V = g + a_z + d_z` is the vertical specific force):
//!
//! - `a_y = -V tan α`, `a_x = V tan β / cos α` (body z in the world is
//!   `[sin β, -sin α cos β, cos α cos β]` whatever the yaw), and their time derivatives `j`;
//! - the planned snap gives the roll / pitch accelerations by inverting the second derivatives
//!   (the `ω²` terms included, `V` taken constant over the period), hence the moments;
//! - collective: `T = m (g + a_z) / (cos α cos β)` on the measured attitude, so the vertical
//!   acceleration is the commanded one at any tilt (altitude first, as PX4).
//!
//! At hover this is the seed's x / y chain `[ω, angle, v, p]` scaled (`a = g β`, `j = g ω`), so
//! the seed's structure (LQR terminal cost, invariant terminal set, delta formulation) carries
//! over; the acceleration bound (the tilt's place in the chain) is the square inscribed in the
//! tilt cone, `MPC_TILTMAX_AIR`. Yaw keeps the seed's yaw MPC.
//!
//! A cascade with a separate attitude loop under acceleration (or jerk) commands was built and
//! measured first: with this airframe's roll / pitch authority (0.56 rad/s² for 0.5 rotor
//! units) the inner loop saturates and the outer plans become infeasible (docs/control.md).

use super::translational::TranslationalLimits;
use super::ControlError;
use quad_model::{ix, recombine, Axis, Input4, Params, State12, Subsystem};

/// Which flight envelope the linear cascade flies.
#[derive(Clone, Debug, PartialEq)]
pub enum Envelope {
    /// The seed's four small-angle subsystems recombined linearly (the `course` profile).
    Seed,
    /// Translational MPCs with thrust vectoring and an attitude loop (the `px4` profile).
    Px4(EnvelopeConfig),
}

/// The px4 envelope's limits and tuning. Defaults: PX4 v1.15's parameter defaults
/// (`mc_pos_control_params.c`, `mc_pos_control` / `ControlMath.cpp`).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvelopeConfig {
    /// Largest tilt from vertical, rad (`MPC_TILTMAX_AIR`, 45 degrees).
    pub tilt_max_rad: f64,
    /// Largest horizontal speed per axis, m/s (`MPC_XY_VEL_MAX`, 12).
    pub vel_xy_max_m_s: f64,
    /// Largest climb rate, m/s (`MPC_Z_VEL_MAX_UP`, 3).
    pub vel_up_max_m_s: f64,
    /// Largest descent rate, m/s (`MPC_Z_VEL_MAX_DN`, 1.5).
    pub vel_down_max_m_s: f64,
    /// Largest upward acceleration the z MPC plans, m/s² (`MPC_ACC_UP_MAX`, 4; the airframe
    /// gives 5.0 at 45 degrees of tilt, 11.2 level).
    pub accel_up_max_m_s2: f64,
    /// Largest downward acceleration the z MPC plans, m/s² (`MPC_ACC_DOWN_MAX`, 3).
    pub accel_down_max_m_s2: f64,
    /// State weights `[jerk, acceleration, velocity, position]` of the x and y MPCs.
    pub q_xy: [f64; 4],
    /// Input (snap) weight of the x and y MPCs.
    pub r_xy: f64,
    /// State weights `[velocity, position]` of the z MPC.
    pub q_z: [f64; 2],
    /// Input weight of the z MPC.
    pub r_z: f64,
    /// Terminal-set tightening of the z input box, m/s²: room for the offset-free target `-d`.
    pub z_terminal_margin_m_s2: f64,
    /// Largest roll / pitch differential per rotor, rotor units (room left for the collective):
    /// with the lowest vertical specific force `g - accel_down_max` it sets the snap bound.
    pub attitude_input_max: f64,
}

impl Default for EnvelopeConfig {
    fn default() -> Self {
        Self {
            tilt_max_rad: 45f64.to_radians(),
            vel_xy_max_m_s: 12.0,
            vel_up_max_m_s: 3.0,
            vel_down_max_m_s: 1.5,
            accel_up_max_m_s2: 4.0,
            accel_down_max_m_s2: 3.0,
            q_xy: [0.01, 0.1, 1.0, 1.0],
            r_xy: 0.001,
            q_z: [4.0, 10.0],
            r_z: 1.0,
            z_terminal_margin_m_s2: 1.0,
            attitude_input_max: 0.6,
        }
    }
}

impl EnvelopeConfig {
    /// Largest |a_x|, |a_y| the x and y MPCs plan, m/s²: the square inscribed in the tilt
    /// cone at hover thrust, `g tan(tilt_max) / sqrt 2`, so any pair of them is within the tilt
    /// limit in level flight (6.9 m/s² at 45 degrees; PX4's `MPC_ACC_HOR_MAX` is 5).
    pub fn horizontal_accel_max_m_s2(&self, g_m_s2: f64) -> f64 {
        g_m_s2 * self.tilt_max_rad.tan() * std::f64::consts::FRAC_1_SQRT_2
    }

    /// Largest |snap| the x and y MPCs plan, m/s⁴: what `attitude_input_max` gives level at the
    /// lowest vertical specific force (4.6 m/s⁴ by default; more at tilt, where the same moment
    /// turns the thrust direction faster in `tan`).
    pub fn snap_max_m_s4(&self, params: &Params) -> f64 {
        let b = Subsystem::at_hover(params, Axis::X).b[(0, 0)].abs();
        (params.g_m_s2 - self.accel_down_max_m_s2) * b * self.attitude_input_max
    }

    /// The bounds of one translational MPC (x, y or z).
    pub fn limits(&self, axis: Axis, params: &Params) -> TranslationalLimits {
        let g_m_s2 = params.g_m_s2;
        match axis {
            Axis::Z => TranslationalLimits {
                accel_m_s2: (-self.accel_down_max_m_s2, self.accel_up_max_m_s2),
                vel_m_s: (-self.vel_down_max_m_s, self.vel_up_max_m_s),
                snap_max_m_s4: None,
            },
            Axis::X | Axis::Y | Axis::Yaw => {
                let a = self.horizontal_accel_max_m_s2(g_m_s2);
                TranslationalLimits {
                    accel_m_s2: (-a, a),
                    vel_m_s: (-self.vel_xy_max_m_s, self.vel_xy_max_m_s),
                    snap_max_m_s4: Some(self.snap_max_m_s4(params)),
                }
            }
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<(), ControlError> {
        let bad = |m: &str| Err(ControlError::Config(m.into()));
        if !(self.tilt_max_rad > 0.0 && self.tilt_max_rad <= 1.2) {
            return bad("tilt_max_rad must be in (0, 1.2] rad");
        }
        let positive = [
            self.vel_xy_max_m_s,
            self.vel_up_max_m_s,
            self.vel_down_max_m_s,
            self.accel_up_max_m_s2,
            self.accel_down_max_m_s2,
            self.q_xy[3],
            self.r_xy,
            self.q_z[1],
            self.r_z,
            self.attitude_input_max,
        ];
        if !positive.iter().all(|v| v.is_finite() && *v > 0.0) {
            return bad("envelope limits, position weights and r must be positive");
        }
        if self.accel_down_max_m_s2 >= 0.8 * 9.81 {
            return bad("accel_down_max_m_s2 must leave a fifth of g as thrust");
        }
        if [self.q_xy[0], self.q_xy[1], self.q_xy[2], self.q_z[0]]
            .iter()
            .any(|v| v.is_nan() || *v < 0.0)
        {
            return bad("velocity and rate weights must be >= 0");
        }
        let m = self.z_terminal_margin_m_s2;
        if !(m >= 0.0 && m < self.accel_up_max_m_s2.min(self.accel_down_max_m_s2)) {
            return bad("z_terminal_margin_m_s2 must leave the origin inside the z input box");
        }
        Ok(())
    }
}

/// What the allocation commanded in the last step (telemetry, tests).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Allocation {
    /// Roll acceleration asked of the moments, rad/s².
    pub roll_accel_rad_s2: f64,
    /// Pitch acceleration asked of the moments, rad/s².
    pub pitch_accel_rad_s2: f64,
    /// Collective thrust, N.
    pub thrust_n: f64,
}

/// The flat map: the x / y MPCs' jerk and acceleration from the attitude, their snap to the
/// roll / pitch moments, the z MPC's acceleration to the collective.
#[derive(Clone, Debug)]
pub struct ThrustVectoring {
    params: Params,
    /// Roll / pitch angular acceleration per rotor unit of the y / x differential, rad/s².
    b_roll: f64,
    b_pitch: f64,
    input_max: f64,
    /// The vertical specific force `g + a_z + d_z` of the last step, m/s².
    vertical_m_s2: f64,
    last: Allocation,
}

impl ThrustVectoring {
    /// Build for `config` (nominal vehicle).
    pub fn new(config: &EnvelopeConfig) -> Self {
        let params = Params::nominal();
        // ω̇ per unit w of the seed's x / y subsystems (their first state is the body rate)
        let b = |axis: Axis| Subsystem::at_hover(&params, axis).b[(0, 0)];
        Self {
            b_roll: b(Axis::Y),
            b_pitch: b(Axis::X),
            input_max: config.attitude_input_max,
            vertical_m_s2: params.g_m_s2,
            params,
            last: Allocation::default(),
        }
    }

    /// What the last step commanded.
    pub fn last(&self) -> Allocation {
        self.last
    }

    /// `[[j_x, a_x], [j_y, a_y]]` of the measured attitude and body rates with the last step's
    /// vertical specific force: the x / y MPCs' first two states.
    pub fn flat_state(&self, x: &State12) -> [[f64; 2]; 2] {
        let v = self.vertical_m_s2;
        let (ta, sa) = (x[ix::ROLL].tan(), 1.0 / x[ix::ROLL].cos());
        let (tb, sb) = (x[ix::PITCH].tan(), 1.0 / x[ix::PITCH].cos());
        let (wx, wy) = (x[ix::WX], x[ix::WY]);
        [
            [v * (sb * sb * sa * wy + tb * sa * ta * wx), v * tb * sa],
            [-v * sa * sa * wx, -v * ta],
        ]
    }

    /// Rotor commands: `snap_xy` the x / y MPCs' snaps (m/s⁴), `a_z` the z MPC's acceleration
    /// and `d_z` the z observer's estimate (m/s²; the thrust really gives `a_z + d_z`),
    /// `w_yaw` the yaw MPC's input.
    pub fn allocate(
        &mut self,
        x: &State12,
        snap_xy: [f64; 2],
        a_z: f64,
        d_z: f64,
        w_yaw: f64,
    ) -> Input4 {
        let p = &self.params;
        let v = self.vertical_m_s2;
        let (roll, pitch) = (x[ix::ROLL], x[ix::PITCH]);
        let (ta, sa) = (roll.tan(), 1.0 / roll.cos());
        let (tb, sb) = (pitch.tan(), 1.0 / pitch.cos());
        let (wx, wy) = (x[ix::WX], x[ix::WY]);
        // s_y = -V (sec²α ω̇x + 2 sec²α tanα ωx²)
        let wx_dot = -snap_xy[1] / (v * sa * sa) - 2.0 * ta * wx * wx;
        // s_x = V [sec²β secα ω̇y + 2 sec²β tanβ secα ωy² + 2 sec²β secα tanα ωx ωy
        //          + tanβ secα (tan²α + sec²α) ωx² + tanβ secα tanα ω̇x]
        let rest = 2.0 * sb * sb * tb * sa * wy * wy
            + 2.0 * sb * sb * sa * ta * wx * wy
            + tb * sa * (ta * ta + sa * sa) * wx * wx
            + tb * sa * ta * wx_dot;
        let wy_dot = (snap_xy[0] / v - rest) / (sb * sb * sa);
        let lim = self.input_max;
        let w_pitch = (wy_dot / self.b_pitch).clamp(-lim, lim);
        let w_roll = (wx_dot / self.b_roll).clamp(-lim, lim);
        let cos_tilt = (roll.cos() * pitch.cos()).max(0.5);
        let thrust_n = (p.mass_kg * (p.g_m_s2 + a_z) / cos_tilt).max(0.0);
        self.vertical_m_s2 = (p.g_m_s2 + a_z + d_z).max(0.2 * p.g_m_s2);
        self.last = Allocation {
            roll_accel_rad_s2: wx_dot,
            pitch_accel_rad_s2: wy_dot,
            thrust_n,
        };
        let collective = Input4::repeat(thrust_n / (4.0 * p.k_f_n));
        recombine(&collective, &[w_pitch, w_roll, 0.0, w_yaw]).map(|v| v.clamp(p.u_min, p.u_max))
    }
}

/// Extra mass equivalent to a vertical acceleration disturbance `d` (m/s²), kg. The observer's
/// `d` is what the vehicle accelerates beyond the command `w`; holding altitude the command is
/// `w = -d` with the nominal thrust `m (g + w)`, which lifts `m + Δm` when `m (g - d) = (m + Δm) g`:
/// `Δm = -m d / g` (the seed's rotor-unit formula, in acceleration units).
pub fn extra_mass_from_accel_kg(d_m_s2: f64, params: &Params) -> f64 {
    -params.mass_kg * d_m_s2 / params.g_m_s2
}

/// Total tilt from vertical of an attitude in the model's Euler angles, rad.
pub fn tilt_rad(roll_rad: f64, pitch_rad: f64) -> f64 {
    (roll_rad.cos() * pitch_rad.cos()).clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_model::dynamics::f;

    /// The flat state's time derivative along the model equals the planned snap.
    #[test]
    fn the_commanded_moments_give_the_planned_snap() {
        let mut tv = ThrustVectoring::new(&EnvelopeConfig::default());
        let p = Params::nominal();
        let mut x = State12::zeros();
        x[ix::ROLL] = 0.3;
        x[ix::PITCH] = -0.5;
        x[ix::WX] = 0.1;
        x[ix::WY] = -0.2;
        let snap = [1.5, -2.0];
        let u = tv.allocate(&x, snap, 0.0, 0.0, 0.0);
        // differentiate the flat jerk along the model (central difference of the Euler step)
        let h = 1e-6;
        let dx = f(&p, &x, &u);
        let j = |x: &State12| tv.flat_state(x);
        let (jp, jm) = (j(&(x + dx * h)), j(&(x - dx * h)));
        for (i, s) in snap.iter().enumerate() {
            let got = (jp[i][0] - jm[i][0]) / (2.0 * h);
            assert!((got - s).abs() < 1e-4, "axis {i}: snap {got} vs {s}");
        }
    }

    #[test]
    fn the_flat_acceleration_is_what_the_thrust_gives() {
        let mut tv = ThrustVectoring::new(&EnvelopeConfig::default());
        let p = Params::nominal();
        let mut x = State12::zeros();
        x[ix::ROLL] = -0.4;
        x[ix::PITCH] = 0.6;
        let u = tv.allocate(&x, [0.0; 2], 1.0, 0.0, 0.0);
        let dx = f(&p, &x, &u);
        let a = tv.flat_state(&x);
        assert!((dx[ix::VZ] - 1.0).abs() < 1e-9, "vertical {}", dx[ix::VZ]);
        assert!((dx[ix::VX] - a[0][1]).abs() < 1e-9 && (dx[ix::VY] - a[1][1]).abs() < 1e-9);
    }

    #[test]
    fn the_px4_cascade_builds_with_terminal_sets_and_bad_limits_are_refused() {
        let c = crate::control::Cascade::new(&crate::control::CascadeConfig::px4()).unwrap();
        for axis in Axis::ALL {
            let set = &c.subsystem(axis).terminal_set().set;
            assert!(set.n_rows() > 0, "{axis:?}: no terminal set");
        }
        assert_eq!(c.subsystem(Axis::X).n_states(), 4);
        assert_eq!(c.subsystem(Axis::Z).n_states(), 2);
        let ok = EnvelopeConfig::default();
        assert!(ok.validate().is_ok());
        let mut tilt = ok.clone();
        tilt.tilt_max_rad = 0.0;
        let mut down = ok.clone();
        down.accel_down_max_m_s2 = 9.0;
        let mut margin = ok.clone();
        margin.z_terminal_margin_m_s2 = 3.0;
        let mut weight = ok.clone();
        weight.q_xy[3] = 0.0;
        for bad in [tilt, down, margin, weight] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn level_hover_commands_the_hover_input() {
        let mut tv = ThrustVectoring::new(&EnvelopeConfig::default());
        let u = tv.allocate(&State12::zeros(), [0.0; 2], 0.0, 0.0, 0.0);
        let hover = Params::nominal().hover_input();
        assert!(u.iter().all(|v| (v - hover).abs() < 1e-12), "{u}");
    }

    #[test]
    fn extra_mass_inverts_the_disturbance_of_a_payload() {
        let p = Params::nominal();
        // 2 kg more, held: m (g - d) = (m + 2) g
        let d = -2.0 * p.g_m_s2 / p.mass_kg;
        assert!((extra_mass_from_accel_kg(d, &p) - 2.0).abs() < 1e-12);
    }
}
