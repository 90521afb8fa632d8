//! ACTUATOR_OUTPUT_STATUS: the four rotor commands as sent to the plant, in the model's units
//! (0 to 1.5; 0 while disarmed). MAVSDK `actuator_output_status()`, the monitor's rotor panel.

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "ACTUATOR_OUTPUT_STATUS";

/// Encode.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let mut actuator = [0.0f32; 32];
    for (a, u) in actuator.iter_mut().zip(s.rotors.iter()) {
        *a = *u as f32;
    }
    Some(MavMessage::ACTUATOR_OUTPUT_STATUS(
        ACTUATOR_OUTPUT_STATUS_DATA {
            time_usec: s.time_usec,
            active: 0b1111,
            actuator,
        },
    ))
}
