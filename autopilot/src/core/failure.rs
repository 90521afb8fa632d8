//! Failure injection (MAV_CMD_INJECT_FAILURE) as PX4 SITL answers it, for the units that exist
//! here, and what each injected failure does. Pure: the shell and the vehicle ask it what to
//! send and what they sense.
//!
//! PX4 (read: `commander/failure_detector/FailureInjector.cpp` for motors,
//! `simulation/battery_simulator/BatterySimulator.cpp` for the battery, the SITL sensor
//! simulators for GPS, `mavlink_receiver.cpp` for the `SYS_FAILURE_EN` gate, docs
//! `debug/failure_injection`): a unit/type the system implements is ACCEPTED, any other is
//! UNSUPPORTED; `SYS_FAILURE_EN` 0 is DENIED before anyone looks at it (the shell checks it).
//!
//! | unit (param1) | types (param2) | instance (param3) | effect |
//! |---|---|---|---|
//! | 101 motor | 0 ok, 1 off | 0 all, 1..4 one rotor | the plant gets 0 for that rotor (the MPC does not know: the vehicle falls, as in PX4 SITL) |
//! | 4 GPS | 0 ok, 1 off | 0 or 1 | the autopilot loses its horizontal position: frozen at the last fix, velocity unknown (0); the failsafe descends |
//! | 100 battery | 0 ok, 1 off | 0 | the battery reads empty: PX4's low-battery warnings and `COM_LOW_BAT_ACT` |
//!
//! Motor "stuck" and "wrong" are UNSUPPORTED (PX4's injector has no stuck motor; "wrong" only
//! falsifies ESC telemetry, which this vehicle does not send); so is every sensor unit but GPS
//! (there are no simulated IMU / baro / mag sensors yet: the plant reports the state).

use crate::core::notice::{Notice, Severity};
use quad_model::{ix, Input4, State12};

/// MAVLink FAILURE_UNIT values used here.
pub mod unit {
    /// FAILURE_UNIT_SENSOR_GPS.
    pub const GPS: u32 = 4;
    /// FAILURE_UNIT_SYSTEM_BATTERY.
    pub const BATTERY: u32 = 100;
    /// FAILURE_UNIT_SYSTEM_MOTOR.
    pub const MOTOR: u32 = 101;
}

/// MAVLink FAILURE_TYPE values used here.
pub mod kind {
    /// FAILURE_TYPE_OK: back to normal.
    pub const OK: u32 = 0;
    /// FAILURE_TYPE_OFF.
    pub const OFF: u32 = 1;
}

/// The failures in effect.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Failures {
    /// Rotors switched off, bit i = rotor i+1.
    motors_off: u8,
    /// GPS off: the horizontal position the autopilot keeps (east, north, m), frozen at the last
    /// fix.
    gps_frozen_en_m: Option<[f64; 2]>,
    gps_off: bool,
    battery_empty: bool,
}

/// Why an injection was not done: the COMMAND_ACK is UNSUPPORTED, the text says what is.
pub type Unsupported = Notice;

impl Failures {
    /// MAV_CMD_INJECT_FAILURE p1 `unit`, p2 `kind`, p3 `instance` (rounded as PX4 does). On
    /// success, the STATUSTEXT PX4 prints for it.
    pub fn inject(&mut self, unit: u32, kind: u32, instance: u32) -> Result<Notice, Unsupported> {
        let unsupported = |what: &str| {
            Notice::new(
                Severity::Warning,
                format!("failure injection: {what} (unit {unit}, type {kind}, instance {instance}) not supported"),
            )
        };
        match (unit, kind) {
            (unit::MOTOR, kind::OK | kind::OFF) => {
                let mask: u8 = match instance {
                    0 => 0b1111,
                    1..=4 => 1 << (instance - 1),
                    _ => return Err(unsupported("motor instance")),
                };
                let which = if instance == 0 {
                    "all motors".to_string()
                } else {
                    format!("motor {instance}")
                };
                if kind == kind::OFF {
                    self.motors_off |= mask;
                    Ok(Notice::new(
                        Severity::Warning,
                        format!("CMD_INJECT_FAILURE, {which} off"),
                    ))
                } else {
                    self.motors_off &= !mask;
                    Ok(Notice::new(
                        Severity::Info,
                        format!("CMD_INJECT_FAILURE, {which} ok"),
                    ))
                }
            }
            (unit::GPS, kind::OK | kind::OFF) if instance <= 1 => {
                self.gps_off = kind == kind::OFF;
                if !self.gps_off {
                    self.gps_frozen_en_m = None;
                }
                Ok(if self.gps_off {
                    Notice::new(Severity::Warning, "CMD_INJECT_FAILURE, GPS off")
                } else {
                    Notice::new(Severity::Info, "CMD_INJECT_FAILURE, GPS ok")
                })
            }
            (unit::BATTERY, kind::OK | kind::OFF) if instance == 0 => {
                self.battery_empty = kind == kind::OFF;
                Ok(if self.battery_empty {
                    Notice::new(Severity::Warning, "CMD_INJECT_FAILURE, battery empty")
                } else {
                    Notice::new(Severity::Info, "CMD_INJECT_FAILURE, battery ok")
                })
            }
            (unit::MOTOR | unit::GPS | unit::BATTERY, _) => Err(unsupported("this failure type")),
            _ => Err(unsupported("this unit")),
        }
    }

    /// What reaches the plant for commanded rotor inputs `u`: 0 on a rotor that is off.
    pub fn rotor_outputs(&self, mut u: Input4) -> Input4 {
        for (i, v) in u.iter_mut().enumerate() {
            if self.motors_off & (1 << i) != 0 {
                *v = 0.0;
            }
        }
        u
    }

    /// Rotors off, bit i = rotor i+1.
    pub fn motors_off(&self) -> u8 {
        self.motors_off
    }

    /// The state the autopilot senses from the plant's report `x`. GPS off: the horizontal
    /// position stays at the last fix and the horizontal velocity is unknown (reported 0), so
    /// the controllers see no horizontal error and only level the vehicle; altitude, attitude
    /// and rates still come from the (simulated) baro and IMU.
    pub fn sense(&mut self, mut x: State12) -> State12 {
        if !self.gps_off {
            return x;
        }
        let [e, n] = *self.gps_frozen_en_m.get_or_insert([x[ix::X], x[ix::Y]]);
        x[ix::X] = e;
        x[ix::Y] = n;
        x[ix::VX] = 0.0;
        x[ix::VY] = 0.0;
        x
    }

    /// The autopilot has a horizontal position (no GPS failure).
    pub fn position_valid(&self) -> bool {
        !self.gps_off
    }

    /// The battery reads empty.
    pub fn battery_empty(&self) -> bool {
        self.battery_empty
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_types_and_instances_as_px4_answers_them() {
        let mut f = Failures::default();
        // (unit, type, instance, accepted)
        let rows = [
            (unit::MOTOR, kind::OFF, 2, true),
            (unit::MOTOR, kind::OFF, 5, false),
            (unit::MOTOR, 2, 1, false), // stuck: PX4's injector has none
            (unit::MOTOR, 4, 1, false), // wrong: ESC telemetry only
            (unit::GPS, kind::OFF, 0, true),
            (unit::GPS, 2, 0, false),
            (unit::BATTERY, kind::OFF, 1, false), // PX4: instance 0 only
            (unit::BATTERY, kind::OFF, 0, true),
            (0, kind::OFF, 0, false),   // gyro: no simulated IMU
            (105, kind::OFF, 0, false), // MAVLink signal
        ];
        for (u, k, i, ok) in rows {
            let r = f.inject(u, k, i);
            assert_eq!(r.is_ok(), ok, "unit {u} type {k} instance {i}: {r:?}");
        }
        assert_eq!(f.motors_off(), 0b0010);
        assert!(!f.position_valid());
        assert!(f.battery_empty());
        f.inject(unit::MOTOR, kind::OFF, 0).unwrap();
        assert_eq!(f.motors_off(), 0b1111);
        f.inject(unit::MOTOR, kind::OK, 3).unwrap();
        assert_eq!(f.motors_off(), 0b1011);
        f.inject(unit::MOTOR, kind::OK, 0).unwrap();
        f.inject(unit::GPS, kind::OK, 0).unwrap();
        f.inject(unit::BATTERY, kind::OK, 0).unwrap();
        assert_eq!(f, Failures::default());
    }

    #[test]
    fn a_motor_off_gets_zero_and_the_others_what_was_commanded() {
        let mut f = Failures::default();
        f.inject(unit::MOTOR, kind::OFF, 1).unwrap();
        let u = f.rotor_outputs(Input4::new(0.7, 0.8, 0.9, 1.0));
        assert_eq!(u, Input4::new(0.0, 0.8, 0.9, 1.0));
    }

    #[test]
    fn gps_off_freezes_the_horizontal_position_at_the_last_fix() {
        let mut f = Failures::default();
        let mut x = State12::zeros();
        x[ix::X] = 3.0;
        x[ix::Y] = -2.0;
        x[ix::Z] = 5.0;
        x[ix::VX] = 0.4;
        assert_eq!(f.sense(x), x);
        f.inject(unit::GPS, kind::OFF, 0).unwrap();
        let first = f.sense(x);
        assert_eq!(
            (first[ix::X], first[ix::Y], first[ix::VX]),
            (3.0, -2.0, 0.0)
        );
        // The vehicle drifts; the autopilot does not see it. Altitude still comes through.
        x[ix::X] = 9.0;
        x[ix::Z] = 4.0;
        let later = f.sense(x);
        assert_eq!((later[ix::X], later[ix::Z]), (3.0, 4.0));
        f.inject(unit::GPS, kind::OK, 0).unwrap();
        assert_eq!(f.sense(x)[ix::X], 9.0);
    }
}
