//! Process harness and a small MAVLink ground-station client.
//!
//! - [`procs`]: start `sitl-plant` and `autopilot` as real processes on free loopback ports, from
//!   any program plus leading arguments (`target/<profile>/sitl-plant`, or `mpc-sitl plant`),
//!   reading their `listening` lines; children are killed on drop.
//! - [`garbage`]: one seeded generator of hostile datagrams for the attack tests.
//! - [`client`]: an async ground station: heartbeats, commands with ACK and retries, mission
//!   upload/download, parameters, telemetry watch and waits on vehicle time.
//! - [`proxy`]: a lossy loopback proxy for the plant link (drop, duplicate, reorder; seeded).
//! - [`sim_control`]: the plant's sim-control parameters (pause and resume, payload, wind).

pub mod client;
pub mod garbage;
pub mod procs;
pub mod proxy;
pub mod sim_control;

pub use client::{Client, ClientError, Item};
pub use procs::{HarnessError, Program, Sitl, SitlOptions};
pub use proxy::{LinkProxy, LossSpec};
