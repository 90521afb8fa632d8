//! One UDP endpoint to a ground station: a bound socket, the peer we send to (sending first, as
//! PX4 does), its own sequence counter and rate table.
//!
//! Who the peer is: PX4 locks a UDP link to the first address it hears and never moves it. We
//! do the same while that peer talks, and let a HEARTBEAT from another address take the link only
//! after the peer has been silent for [`TAKEOVER_SILENCE_S`] (a ground station restarted on a
//! new port), so nobody takes the link away from a ground station that is talking. The shell
//! passes only trusted heartbeats here (signed ones, once signing is on).

use crate::core::notice::{Notice, Severity};
use crate::core::time::WallTime;
use crate::io::telemetry::RateTable;
use crate::io::wire::{Encoder, Identity};
use mavlink::dialects::common::{MavAutopilot, MavMessage, MavType, HEARTBEAT_DATA};
use std::net::SocketAddr;
use tokio::net::UdpSocket;

/// A link's peer silent (no accepted frame) this long, wall s, may be replaced: three missed
/// 1 Hz heartbeats, MAVSDK's and PX4's own link-loss figure.
pub const TAKEOVER_SILENCE_S: f64 = 3.0;

/// What a HEARTBEAT from `from` did to the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Takeover {
    /// From the peer itself.
    Peer,
    /// The peer was silent: the link moved to the sender.
    Moved,
    /// The peer is talking: the link stays (first refusal for this sender, worth a warning).
    RefusedNew,
    /// The peer is talking: the link stays (already warned about this sender).
    Refused,
}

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
    /// Wall time a (trusted) HEARTBEAT was last heard from the peer.
    pub last_heartbeat: Option<WallTime>,
    /// Wall time any accepted frame was last heard from the peer.
    pub last_heard: Option<WallTime>,
    /// The last sender refused the link (warn once per sender).
    refused_from: Option<SocketAddr>,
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
            last_heartbeat: None,
            last_heard: None,
            refused_from: None,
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

    /// An accepted frame from `from`.
    pub fn heard(&mut self, from: SocketAddr, now: WallTime) {
        if from == self.remote {
            self.last_heard = Some(now);
        }
    }

    /// A trusted HEARTBEAT from `from`: the peer's keeps the link alive; another address's moves
    /// the link only if the peer has been silent for [`TAKEOVER_SILENCE_S`].
    pub fn heard_heartbeat(&mut self, from: SocketAddr, now: WallTime) -> Takeover {
        if from == self.remote {
            self.last_heartbeat = Some(now);
            self.last_heard = Some(now);
            return Takeover::Peer;
        }
        let silent = self
            .last_heard
            .is_none_or(|t| now.since(t) >= TAKEOVER_SILENCE_S);
        if silent {
            tracing::info!(link = self.name, %from, "ground station moved");
            self.remote = from;
            self.last_heartbeat = Some(now);
            self.last_heard = Some(now);
            self.refused_from = None;
            Takeover::Moved
        } else if self.refused_from != Some(from) {
            self.refused_from = Some(from);
            Takeover::RefusedNew
        } else {
            Takeover::Refused
        }
    }
}

/// Whether a HEARTBEAT comes from a ground station (MAV_TYPE_GCS, or no autopilot: what
/// pymavlink and MAVSDK send), the only kind that keeps a link alive or moves it.
pub fn is_ground_station(h: &HEARTBEAT_DATA) -> bool {
    h.mavtype == MavType::MAV_TYPE_GCS || h.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
}

impl Takeover {
    /// What to tell the ground stations about it, if anything (`link`'s name, its peer `peer`,
    /// the sender `from`).
    pub fn notice(self, link: &str, peer: SocketAddr, from: SocketAddr) -> Option<Notice> {
        (self == Takeover::RefusedNew).then(|| {
            Notice::new(
                Severity::Warning,
                format!("{link} link: ignoring {from}, {peer} is talking"),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::wire::Identity;

    async fn link() -> GcsLink {
        let id = Identity {
            sysid: 1,
            compid: 1,
        };
        let local = "127.0.0.1:0".parse().unwrap();
        GcsLink::bind("gcs", local, "127.0.0.1:14550".parse().unwrap(), id)
            .await
            .unwrap()
    }

    #[tokio::test]
    async fn a_talking_peer_keeps_the_link_and_a_silent_one_loses_it() {
        let mut l = link().await;
        let peer: SocketAddr = "127.0.0.1:14550".parse().unwrap();
        let other: SocketAddr = "127.0.0.1:40000".parse().unwrap();
        assert_eq!(
            l.heard_heartbeat(peer, WallTime::from_s(1.0)),
            Takeover::Peer
        );
        // The peer talks (any frame) every second: the other address never gets the link.
        for k in 0..10 {
            let t = 1.5 + k as f64;
            l.heard(peer, WallTime::from_s(t));
            let want = if k == 0 {
                Takeover::RefusedNew
            } else {
                Takeover::Refused
            };
            assert_eq!(l.heard_heartbeat(other, WallTime::from_s(t + 0.1)), want);
            assert_eq!(l.remote, peer);
        }
        // Frames from the other address do not count as the peer talking.
        l.heard(other, WallTime::from_s(12.0));
        assert_eq!(
            l.heard_heartbeat(other, WallTime::from_s(10.5 + TAKEOVER_SILENCE_S)),
            Takeover::Moved
        );
        assert_eq!(l.remote, other);
        assert_eq!(
            l.last_heartbeat,
            Some(WallTime::from_s(10.5 + TAKEOVER_SILENCE_S))
        );
    }

    #[tokio::test]
    async fn before_anyone_spoke_the_first_heartbeat_takes_the_link() {
        let mut l = link().await;
        let other: SocketAddr = "127.0.0.1:40001".parse().unwrap();
        assert_eq!(
            l.heard_heartbeat(other, WallTime::from_s(0.0)),
            Takeover::Moved
        );
        assert_eq!(l.remote, other);
    }

    #[test]
    fn who_counts_as_a_ground_station_and_what_a_refusal_says() {
        let hb = |mavtype, autopilot| HEARTBEAT_DATA {
            mavtype,
            autopilot,
            ..Default::default()
        };
        use MavAutopilot::*;
        use MavType::*;
        assert!(is_ground_station(&hb(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID)));
        assert!(is_ground_station(&hb(
            MAV_TYPE_GENERIC,
            MAV_AUTOPILOT_INVALID
        )));
        assert!(!is_ground_station(&hb(
            MAV_TYPE_QUADROTOR,
            MAV_AUTOPILOT_PX4
        )));
        let (a, b): (SocketAddr, SocketAddr) = (
            "127.0.0.1:1".parse().unwrap(),
            "127.0.0.1:2".parse().unwrap(),
        );
        let n = Takeover::RefusedNew.notice("gcs", a, b).unwrap();
        assert_eq!(
            n.text,
            "gcs link: ignoring 127.0.0.1:2, 127.0.0.1:1 is talking"
        );
        for t in [Takeover::Peer, Takeover::Moved, Takeover::Refused] {
            assert!(t.notice("gcs", a, b).is_none());
        }
    }
}
