//! PING: a request (target system 0) is echoed back to its sender with the same time and
//! sequence, as PX4 does; a PING addressed to a system is a reply, not ours to answer.

use mavlink::dialects::common::*;

/// The answer to `p` from `peer` (system, component), if `p` is a request.
pub fn reply(p: &PING_DATA, peer: (u8, u8)) -> Option<MavMessage> {
    (p.target_system == 0).then_some({
        MavMessage::PING(PING_DATA {
            time_usec: p.time_usec,
            seq: p.seq,
            target_system: peer.0,
            target_component: peer.1,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_echoed_to_the_sender_and_replies_ignored() {
        let ping = |target_system| PING_DATA {
            time_usec: 123_456,
            seq: 7,
            target_system,
            target_component: 0,
        };
        let Some(MavMessage::PING(r)) = reply(&ping(0), (255, 190)) else {
            panic!("no reply");
        };
        assert_eq!(
            (r.time_usec, r.seq, r.target_system, r.target_component),
            (123_456, 7, 255, 190)
        );
        assert!(reply(&ping(1), (255, 190)).is_none());
    }
}
