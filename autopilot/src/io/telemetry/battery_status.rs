//! BATTERY_STATUS: the simulated 4S pack, with PX4's warning level as the charge state.

use super::Snapshot;
use crate::core::battery_warning::Level;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "BATTERY_STATUS";

/// PX4's warning level as MAV_BATTERY_CHARGE_STATE.
fn charge_state(l: Level) -> MavBatteryChargeState {
    use MavBatteryChargeState::*;
    match l {
        Level::None => MAV_BATTERY_CHARGE_STATE_OK,
        Level::Low => MAV_BATTERY_CHARGE_STATE_LOW,
        Level::Critical => MAV_BATTERY_CHARGE_STATE_CRITICAL,
        Level::Emergency => MAV_BATTERY_CHARGE_STATE_EMERGENCY,
    }
}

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
        charge_state: charge_state(s.battery_level),
        ..Default::default()
    }))
}
