//! Starting the shell: the configuration `run` gets from the command line, the errors that stop
//! it, the parameter table it loads, the sockets it binds and the lines it prints once it is
//! ready (the launcher and the tests wait for them).

use super::gcs_link::GcsLink;
use super::signing_key_file;
use super::wire::Identity;
use crate::params::ParamTable;
use std::net::SocketAddr;
use std::path::PathBuf;
use tokio::net::UdpSocket;

/// Everything `run` needs, resolved from the command line.
#[derive(Clone, Debug)]
pub struct Config {
    /// Our system id.
    pub sysid: u8,
    /// Plant address.
    pub plant: SocketAddr,
    /// Local address for the plant socket.
    pub plant_bind: SocketAddr,
    /// MAVSDK link (local, remote).
    pub mavsdk: (SocketAddr, SocketAddr),
    /// GCS link (local, remote).
    pub gcs: (SocketAddr, SocketAddr),
    /// Parameter file.
    pub params_file: Option<PathBuf>,
    /// Overrides applied after loading (not persisted unless changed later).
    pub overrides: Vec<(String, f64)>,
    /// The flight log folder (`None`: no logs).
    pub log_dir: Option<PathBuf>,
}

/// Errors that stop the autopilot.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Binding a socket failed.
    #[error("binding {what} on {addr}: {source}")]
    Bind {
        /// Which link.
        what: &'static str,
        /// Address.
        addr: SocketAddr,
        /// Cause.
        source: std::io::Error,
    },
    /// A parameter override was refused.
    #[error("--param {0}")]
    Param(String),
    /// The signing key file exists but cannot be used (refusing to run open).
    #[error(transparent)]
    KeyFile(#[from] signing_key_file::KeyFileError),
}

/// The parameter table: the file (defaults where it cannot be read), then the overrides.
pub fn load_params(cfg: &Config) -> Result<ParamTable, RunError> {
    let mut params = ParamTable::new();
    if let Some(f) = &cfg.params_file {
        match params.load(f) {
            Ok(warnings) => warnings.iter().for_each(|w| tracing::warn!("{w}")),
            Err(e) => tracing::warn!("{e}; using defaults"),
        }
    }
    for (n, val) in &cfg.overrides {
        params
            .set(n, *val, false)
            .map_err(|e| RunError::Param(e.to_string()))?;
    }
    Ok(params)
}

/// Bind one UDP socket, `what` naming it in the error.
pub async fn bind(what: &'static str, addr: SocketAddr) -> Result<UdpSocket, RunError> {
    UdpSocket::bind(addr)
        .await
        .map_err(|source| RunError::Bind { what, addr, source })
}

/// The two ground-station links: "mavsdk" (index 0) and "gcs" (index 1).
pub async fn bind_links(cfg: &Config, id: Identity) -> Result<Vec<GcsLink>, RunError> {
    let mut links = vec![];
    for (name, (l, r)) in [("mavsdk", cfg.mavsdk), ("gcs", cfg.gcs)] {
        let link = GcsLink::bind(name, l, r, id)
            .await
            .map_err(|source| RunError::Bind {
                what: name,
                addr: l,
                source,
            })?;
        links.push(link);
    }
    Ok(links)
}

/// The lines the launcher and the tests wait for: we are bound and ready to fly.
pub fn announce(plant: &UdpSocket, links: &[GcsLink], signing_on: bool) {
    let local = |s: &UdpSocket| s.local_addr().map(|a| a.to_string()).unwrap_or_default();
    // Before the "listening" line, so whoever waits for that one has seen this one.
    if signing_on {
        println!("autopilot signing on: unsigned ground-station messages are refused");
    }
    println!(
        "autopilot listening plant={} mavsdk={}->{} gcs={}->{}",
        local(plant),
        local(&links[0].sock),
        links[0].remote,
        local(&links[1].sock),
        links[1].remote
    );
    use std::io::Write;
    let _ = std::io::stdout().flush();
}
