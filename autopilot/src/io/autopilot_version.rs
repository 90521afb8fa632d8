//! AUTOPILOT_VERSION (answer to REQUEST_AUTOPILOT_CAPABILITIES and REQUEST_MESSAGE): what we
//! speak, and a PX4 release number, since MAVSDK and QGC choose their PX4 behaviour from it.

use mavlink::dialects::common::*;

/// The PX4 release we follow: 1.15.0, release build (MAVLink's version layout).
pub const FLIGHT_SW_VERSION: u32 = (1 << 24) | (15 << 16) | 0xff;

/// The capabilities we implement.
pub fn capabilities() -> MavProtocolCapability {
    use MavProtocolCapability as C;
    C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
        | C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
        | C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        | C::MAV_PROTOCOL_CAPABILITY_FTP
}

/// The message for system `sysid` (its uid: "MPCS" and the system id).
pub fn encode(sysid: u8) -> MavMessage {
    let mut custom = [0u8; 8];
    custom.copy_from_slice(b"mpcsitl\0");
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: capabilities(),
        uid: 0x4d50_4353_0000_0000 | sysid as u64,
        flight_sw_version: FLIGHT_SW_VERSION,
        middleware_sw_version: 0,
        os_sw_version: 0,
        board_version: 0,
        vendor_id: 0,
        product_id: 0,
        flight_custom_version: custom,
        middleware_custom_version: [0; 8],
        os_custom_version: [0; 8],
        uid2: [0; 18],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px4_1_15_with_mission_int_and_a_per_system_uid() {
        let MavMessage::AUTOPILOT_VERSION(a) = encode(3) else {
            panic!("not AUTOPILOT_VERSION");
        };
        assert_eq!(a.flight_sw_version >> 16, 0x010f);
        assert_eq!(a.uid & 0xff, 3);
        assert_ne!(encode(3), encode(4));
        assert!(a
            .capabilities
            .contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT));
        // MAVLink FTP (read-only, the logs): io/ftp.
        assert!(a
            .capabilities
            .contains(MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_FTP));
        assert_eq!(&a.flight_custom_version, b"mpcsitl\0");
    }
}
