//! MAVLink FTP (FILE_TRANSFER_PROTOCOL): not implemented. Every request gets a NAK at once with
//! error UnknownCommand, so clients that try FTP first (MAVProxy's parameter download, MAVSDK)
//! fall back to the plain protocols quickly instead of timing out.

use mavlink::dialects::common::*;

/// FTP opcode of a NAK response.
const OP_NAK: u8 = 129;
/// FTP error code UnknownCommand.
const ERR_UNKNOWN_COMMAND: u8 = 4;

/// The NAK for request `req` from `peer` (system, component).
pub fn nak(req: &FILE_TRANSFER_PROTOCOL_DATA, peer: (u8, u8)) -> MavMessage {
    // FTP header in the payload: seq u16 (0..2), session 2, opcode 3, size 4, req_opcode 5,
    // burst_complete 6, padding 7, offset u32 (8..12), data from 12.
    let req = &req.payload;
    let mut payload = [0u8; 251];
    let seq = u16::from_le_bytes([req[0], req[1]]).wrapping_add(1);
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = req[2]; // session
    payload[3] = OP_NAK;
    payload[4] = 1; // size: the error code
    payload[5] = req[3]; // the request's opcode
    payload[12] = ERR_UNKNOWN_COMMAND;
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: peer.0,
        target_component: peer.1,
        payload,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_request_is_nakked_with_unknown_command() {
        // (seq, session, opcode) -> NAK with seq + 1 (wrapping), same session, the opcode echoed.
        for (seq, session, opcode) in [(0u16, 0u8, 3u8), (41, 2, 5), (u16::MAX, 1, 15)] {
            let mut payload = [0u8; 251];
            payload[0..2].copy_from_slice(&seq.to_le_bytes());
            payload[2] = session;
            payload[3] = opcode;
            let req = FILE_TRANSFER_PROTOCOL_DATA {
                payload,
                ..Default::default()
            };
            let MavMessage::FILE_TRANSFER_PROTOCOL(r) = nak(&req, (255, 190)) else {
                panic!("not FTP");
            };
            let p = &r.payload;
            assert_eq!(u16::from_le_bytes([p[0], p[1]]), seq.wrapping_add(1));
            assert_eq!(&p[2..6], &[session, OP_NAK, 1, opcode]);
            assert_eq!(p[12], ERR_UNKNOWN_COMMAND);
            assert_eq!((r.target_system, r.target_component), (255, 190));
        }
    }
}
