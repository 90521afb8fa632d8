//! Physical parameters of the quadcopter (course `Quad.m`).

use nalgebra::{Matrix4, Vector3};

/// Physical parameters. All SI units; rotor inputs are the model's dimensionless thrust units.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Total mass in kg.
    pub mass_kg: f64,
    /// Gravitational acceleration in m/s^2.
    pub g_m_s2: f64,
    /// Principal moments of inertia (body x, y, z) in kg m^2.
    pub inertia_kg_m2: Vector3<f64>,
    /// Thrust per unit rotor input in N (row 1 of K).
    pub k_f_n: f64,
    /// Roll / pitch moment per unit rotor input in N m (kF * arm length).
    pub k_f_arm_nm: f64,
    /// Yaw moment per unit rotor input in N m.
    pub k_m_nm: f64,
    /// Lower rotor input bound.
    pub u_min: f64,
    /// Upper rotor input bound.
    pub u_max: f64,
}

impl Params {
    /// The course's nominal vehicle: 8 kg, inertia diag(10, 10, 15), inputs in [0, 1.5].
    pub fn nominal() -> Self {
        Self {
            mass_kg: 8.0,
            g_m_s2: 9.81,
            inertia_kg_m2: Vector3::new(10.0, 10.0, 15.0),
            k_f_n: 28.0,
            k_f_arm_nm: 5.6,
            k_m_nm: 11.0,
            u_min: 0.0,
            u_max: 1.5,
        }
    }

    /// The same vehicle with `extra_kg` of payload (inertia unchanged, as a point mass at the centre).
    pub fn with_payload(&self, extra_kg: f64) -> Self {
        Self {
            mass_kg: self.mass_kg + extra_kg,
            ..self.clone()
        }
    }

    /// The input-to-wrench matrix K: `[F; M_alpha; M_beta; M_gamma] = K u`.
    pub fn wrench_matrix(&self) -> Matrix4<f64> {
        let (f, l, m) = (self.k_f_n, self.k_f_arm_nm, self.k_m_nm);
        Matrix4::new(
            f, f, f, f, //
            0.0, l, 0.0, -l, //
            -l, 0.0, l, 0.0, //
            m, -m, m, -m,
        )
    }

    /// Hover input per rotor, m g / (4 kF): 0.70071 for the nominal vehicle.
    pub fn hover_input(&self) -> f64 {
        self.mass_kg * self.g_m_s2 / (4.0 * self.k_f_n)
    }
}

impl Default for Params {
    fn default() -> Self {
        Self::nominal()
    }
}
