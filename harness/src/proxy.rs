//! A lossy loopback UDP proxy for the plant link: real sockets between the autopilot and the
//! plant that drop, duplicate and reorder datagrams in both directions, from a seeded RNG.
//!
//! The autopilot is pointed at [`LinkProxy::autopilot_side`] (`--plant`); the proxy forwards to
//! the plant from a socket of its own, so the plant locks to the proxy's address.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use tokio::net::UdpSocket;
use tokio::task::JoinHandle;

/// What happens to datagrams: each is dropped with probability `drop`, sent twice with
/// `duplicate`, or held back and sent after the next datagram of its direction with `reorder`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LossSpec {
    /// Probability a datagram is dropped.
    pub drop: f64,
    /// Probability a datagram is sent twice.
    pub duplicate: f64,
    /// Probability a datagram is held back behind the next one.
    pub reorder: f64,
    /// Seed of the fates (ChaCha8; one stream per direction).
    pub seed: u64,
}

impl LossSpec {
    /// The same fraction `p` of datagrams dropped, duplicated and reordered.
    pub fn uniform(p: f64, seed: u64) -> Self {
        Self {
            drop: p,
            duplicate: p,
            reorder: p,
            seed,
        }
    }
}

/// Counts of one direction.
#[derive(Debug, Default)]
pub struct DirectionStats {
    /// Datagrams received by the proxy.
    pub received: AtomicU64,
    /// Dropped.
    pub dropped: AtomicU64,
    /// Sent twice.
    pub duplicated: AtomicU64,
    /// Held back behind the next one.
    pub reordered: AtomicU64,
}

impl DirectionStats {
    /// (received, dropped, duplicated, reordered).
    pub fn counts(&self) -> [u64; 4] {
        [
            &self.received,
            &self.dropped,
            &self.duplicated,
            &self.reordered,
        ]
        .map(|c| c.load(Ordering::Relaxed))
    }
}

/// Counts of both directions.
#[derive(Debug, Default)]
pub struct ProxyStats {
    /// Autopilot -> plant (HIL_ACTUATOR_CONTROLS, heartbeats).
    pub to_plant: DirectionStats,
    /// Plant -> autopilot (ODOMETRY, HIL_STATE_QUATERNION, texts).
    pub to_autopilot: DirectionStats,
}

/// A running proxy; stops when dropped.
pub struct LinkProxy {
    /// The address the autopilot sends to (give it as `--plant`).
    pub autopilot_side: SocketAddr,
    /// What happened so far.
    pub stats: Arc<ProxyStats>,
    task: JoinHandle<()>,
}

impl Drop for LinkProxy {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// One direction's fate generator and held-back datagram.
struct Lane {
    rng: ChaCha8Rng,
    held: Option<Vec<u8>>,
}

impl Lane {
    /// The datagrams to send now, in order, for `bytes` just received.
    fn route(&mut self, spec: &LossSpec, stats: &DirectionStats, bytes: &[u8]) -> Vec<Vec<u8>> {
        stats.received.fetch_add(1, Ordering::Relaxed);
        let r: f64 = self.rng.gen();
        let mut out = vec![];
        let released = self.held.take();
        if r < spec.drop {
            stats.dropped.fetch_add(1, Ordering::Relaxed);
        } else if r < spec.drop + spec.duplicate {
            stats.duplicated.fetch_add(1, Ordering::Relaxed);
            out.push(bytes.to_vec());
            out.push(bytes.to_vec());
        } else if r < spec.drop + spec.duplicate + spec.reorder && released.is_none() {
            stats.reordered.fetch_add(1, Ordering::Relaxed);
            self.held = Some(bytes.to_vec());
        } else {
            out.push(bytes.to_vec());
        }
        // A held datagram goes out after the one that followed it.
        out.extend(released);
        out
    }
}

impl LinkProxy {
    /// Start a proxy in front of the plant at `plant`.
    pub async fn start(plant: SocketAddr, spec: LossSpec) -> std::io::Result<Self> {
        let ap_side = UdpSocket::bind("127.0.0.1:0").await?;
        let plant_side = UdpSocket::bind("127.0.0.1:0").await?;
        let autopilot_side = ap_side.local_addr()?;
        let stats = Arc::new(ProxyStats::default());
        let st = stats.clone();
        let task = tokio::spawn(async move {
            let mut up = Lane {
                rng: ChaCha8Rng::seed_from_u64(spec.seed),
                held: None,
            };
            let mut down = Lane {
                rng: ChaCha8Rng::seed_from_u64(spec.seed.wrapping_add(1)),
                held: None,
            };
            let mut autopilot: Option<SocketAddr> = None;
            let (mut b1, mut b2) = (vec![0u8; 65_536], vec![0u8; 65_536]);
            loop {
                tokio::select! {
                    r = ap_side.recv_from(&mut b1) => if let Ok((n, from)) = r {
                        autopilot = Some(from);
                        for d in up.route(&spec, &st.to_plant, &b1[..n]) {
                            let _ = plant_side.send_to(&d, plant).await;
                        }
                    },
                    r = plant_side.recv_from(&mut b2) => if let Ok((n, _)) = r {
                        let Some(to) = autopilot else { continue };
                        for d in down.route(&spec, &st.to_autopilot, &b2[..n]) {
                            let _ = ap_side.send_to(&d, to).await;
                        }
                    },
                }
            }
        });
        Ok(Self {
            autopilot_side,
            stats,
            task,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fates_come_in_the_asked_proportions_and_a_held_datagram_follows_the_next() {
        let spec = LossSpec::uniform(0.1, 7);
        let stats = DirectionStats::default();
        let mut lane = Lane {
            rng: ChaCha8Rng::seed_from_u64(7),
            held: None,
        };
        let mut sent = 0;
        for i in 0..10_000u32 {
            sent += lane.route(&spec, &stats, &i.to_le_bytes()).len();
        }
        let [rx, dropped, dup, reord] = stats.counts();
        assert_eq!(rx, 10_000);
        for c in [dropped, dup, reord] {
            assert!((800..1200).contains(&c), "{c}");
        }
        let held = u64::from(lane.held.is_some());
        assert_eq!(sent as u64, rx - dropped + dup - held);
        let mut lane = Lane {
            rng: ChaCha8Rng::seed_from_u64(0),
            held: Some(vec![1]),
        };
        let spec = LossSpec::uniform(0.0, 0);
        assert_eq!(lane.route(&spec, &stats, &[2]), vec![vec![2], vec![1]]);
    }
}
