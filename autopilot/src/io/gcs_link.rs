//! One UDP endpoint to a ground station: a bound socket, the peer we send to (sending first, as
//! PX4 does), its own sequence counter and rate table.

use crate::io::telemetry::RateTable;
use crate::io::wire::{Encoder, Identity};
use mavlink::dialects::common::MavMessage;
use std::net::SocketAddr;
use tokio::net::UdpSocket;

/// A ground-station link.
pub struct GcsLink {
    /// Name for logs ("mavsdk", "gcs").
    pub name: &'static str,
    /// The socket (bound once).
    pub sock: UdpSocket,
    /// Where we send.
    pub remote: SocketAddr,
    /// Frame encoder.
    pub enc: Encoder,
    /// Stream rates on this link.
    pub rates: RateTable,
    /// Wall time a HEARTBEAT was last heard on this link, s.
    pub last_heartbeat_s: Option<f64>,
    /// HOME_POSITION was requested before home was known: send it once it is.
    pub pending_home: bool,
}

impl GcsLink {
    /// Bind `local`, talk to `remote`.
    pub async fn bind(
        name: &'static str,
        local: SocketAddr,
        remote: SocketAddr,
        id: Identity,
    ) -> std::io::Result<Self> {
        let sock = UdpSocket::bind(local).await?;
        Ok(Self {
            name,
            sock,
            remote,
            enc: Encoder::new(id),
            rates: RateTable::new(),
            last_heartbeat_s: None,
            pending_home: false,
        })
    }

    /// Send a message (UDP: a full buffer drops it, like any lost datagram).
    pub fn send(&mut self, msg: &MavMessage) {
        let f = self.enc.encode(msg);
        let _ = self.sock.try_send_to(&f, self.remote);
    }

    /// Send an already encoded frame.
    pub fn send_raw(&mut self, frame: &[u8]) {
        let _ = self.sock.try_send_to(frame, self.remote);
    }

    /// A valid HEARTBEAT from a new address moves the link there (a client restarted on a new
    /// port); garbage never does.
    pub fn heard_heartbeat(&mut self, from: SocketAddr, now_s: f64) {
        self.last_heartbeat_s = Some(now_s);
        if from != self.remote {
            tracing::info!(link = self.name, %from, "ground station moved");
            self.remote = from;
        }
    }
}
