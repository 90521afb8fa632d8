//! SYS_STATUS: gyro, accel, mag, baro and GPS present/enabled/healthy (what MAVSDK's
//! `health_all_ok` needs), PREARM_CHECK healthy when the pre-arm checks pass, battery.

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "SYS_STATUS";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let sensors = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS;
    let present = sensors | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
    let mut health = if s.x.is_some() {
        sensors
    } else {
        MavSysStatusSensor::empty()
    };
    if !s.gps_ok {
        // An injected GPS failure: MAVSDK's health then says no global position.
        health.remove(MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS);
    }
    if s.armable || s.armed {
        health |= MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
    }
    Some(MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: present,
        onboard_control_sensors_enabled: present,
        onboard_control_sensors_health: health,
        load: 100,
        voltage_battery: (s.battery.voltage_v() * 1000.0) as u16, // V -> mV
        current_battery: (s.battery.current_a * 100.0) as i16,    // A -> cA
        battery_remaining: (s.battery.remaining() * 100.0).round() as i8,
        ..Default::default()
    }))
}
