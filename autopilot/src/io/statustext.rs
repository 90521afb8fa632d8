//! STATUSTEXT: a core [`Notice`] on the wire. MAV_SEVERITY from [`Severity`]; a text longer than
//! the 50-byte field goes out in numbered chunks (`id` non-zero, `chunk_seq` 0, 1, ...), as PX4
//! and MAVSDK's receiver expect.

use crate::core::notice::{Notice, Severity};
use mavlink::dialects::common::{MavMessage, MavSeverity, STATUSTEXT_DATA};

/// The text field's size, bytes.
const CHUNK: usize = 50;

/// MAV_SEVERITY of a core severity.
pub fn mav_severity(s: Severity) -> MavSeverity {
    match s {
        Severity::Emergency => MavSeverity::MAV_SEVERITY_EMERGENCY,
        Severity::Alert => MavSeverity::MAV_SEVERITY_ALERT,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Error => MavSeverity::MAV_SEVERITY_ERROR,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
        Severity::Debug => MavSeverity::MAV_SEVERITY_DEBUG,
    }
}

/// The STATUSTEXT frames of `n`; `multi_id` (non-zero) names the chunks of a long text.
pub fn encode(n: &Notice, multi_id: u16) -> Vec<MavMessage> {
    let bytes = n.text.as_bytes();
    let chunks: Vec<&[u8]> = if bytes.is_empty() {
        vec![&[][..]]
    } else {
        bytes.chunks(CHUNK).collect()
    };
    let id = if chunks.len() > 1 { multi_id.max(1) } else { 0 };
    chunks
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let mut b = [0u8; CHUNK];
            b[..c.len()].copy_from_slice(c);
            MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity: mav_severity(n.severity),
                text: mavlink::types::CharArray::new(b),
                id,
                chunk_seq: i as u8,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_texts_are_one_frame_long_ones_numbered_chunks() {
        let one = encode(&Notice::new(Severity::Warning, "refused"), 7);
        assert!(matches!(&one[..], [MavMessage::STATUSTEXT(s)]
            if s.id == 0 && s.severity == MavSeverity::MAV_SEVERITY_WARNING));
        let long = encode(&Notice::new(Severity::Info, "x".repeat(120)), 7);
        let seqs: Vec<(u16, u8)> = long
            .iter()
            .map(|m| match m {
                MavMessage::STATUSTEXT(s) => (s.id, s.chunk_seq),
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(seqs, [(7, 0), (7, 1), (7, 2)]);
    }
}
