//! SYSTEM_TIME: the host's wall clock (as PX4 SITL reports it; MAVSDK `unix_epoch_time()`) and
//! the vehicle's time since boot.

use super::Snapshot;
use mavlink::dialects::common::*;

/// Stream name.
pub const NAME: &str = "SYSTEM_TIME";

/// Encode; nothing until the shell knows the wall clock.
pub fn encode(s: &Snapshot) -> Option<MavMessage> {
    let unix_usec = s.unix_time_usec?;
    Some(MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
        time_unix_usec: unix_usec,
        time_boot_ms: s.time_boot_ms(),
    }))
}
