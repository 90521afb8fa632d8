//! The FTP payload inside FILE_TRANSFER_PROTOCOL: a 12-byte header (seq u16, session, opcode,
//! size, req_opcode, burst_complete, padding, offset u32) and up to 239 bytes of data.

/// Largest data part of a payload.
pub const MAX_DATA: usize = 239;

/// The request / reply header (payload bytes 0..12) and the data after it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Payload {
    /// Sequence number.
    pub seq: u16,
    /// Session id.
    pub session: u8,
    /// Opcode.
    pub opcode: u8,
    /// Opcode answered (replies).
    pub req_opcode: u8,
    /// Last packet of a burst.
    pub burst_complete: bool,
    /// Offset.
    pub offset: u32,
    /// Data (`size` = its length).
    pub data: Vec<u8>,
}

impl Payload {
    /// Parse; `Err` carries the header when `size` is larger than the data part.
    pub fn parse(p: &[u8; 251]) -> Result<Self, Self> {
        let mut out = Payload {
            seq: u16::from_le_bytes([p[0], p[1]]),
            session: p[2],
            opcode: p[3],
            req_opcode: p[5],
            burst_complete: p[6] != 0,
            offset: u32::from_le_bytes([p[8], p[9], p[10], p[11]]),
            data: vec![],
        };
        let size = p[4] as usize;
        if size > MAX_DATA {
            return Err(out);
        }
        out.data = p[12..12 + size].to_vec();
        Ok(out)
    }

    /// The 251 payload bytes.
    pub fn encode(&self) -> [u8; 251] {
        let mut p = [0u8; 251];
        let n = self.data.len().min(MAX_DATA);
        p[0..2].copy_from_slice(&self.seq.to_le_bytes());
        p[2] = self.session;
        p[3] = self.opcode;
        p[4] = n as u8;
        p[5] = self.req_opcode;
        p[6] = self.burst_complete as u8;
        p[8..12].copy_from_slice(&self.offset.to_le_bytes());
        p[12..12 + n].copy_from_slice(&self.data[..n]);
        p
    }

    /// The path in the data: up to the first NUL.
    pub fn path(&self) -> String {
        let end = self
            .data
            .iter()
            .position(|&b| b == 0)
            .unwrap_or(self.data.len());
        String::from_utf8_lossy(&self.data[..end]).into_owned()
    }
}
