//! BATTERY_STATUS: the simulated 4S pack.

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "BATTERY_STATUS";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let b = &s.battery;
    let cell_mv = (b.voltage_v() / 4.0 * 1000.0) as u16;
    let mut voltages = [u16::MAX; 10];
    voltages[..4].fill(cell_mv);
    Some(MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        current_consumed: b.consumed_mah as i32,
        energy_consumed: -1,
        temperature: i16::MAX,
        voltages,
        current_battery: (b.current_a * 100.0) as i16, // A -> cA
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: (b.remaining() * 100.0).round() as i8,
        time_remaining: 0,
        ..Default::default()
    }))
}
