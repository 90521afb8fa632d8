//! The MPC autopilot: a pure, synchronous, deterministic core inside a thin tokio shell.
//!
//! # Layout
//! - [`control`]: the linear MPC cascade (x, y, z, yaw), terminal sets, observer; the nonlinear MPC.
//! - [`core`]: commander, mission, reference path: pure state machines that take time as an argument.
//! - [`params`]: the parameter table (name, type, default, min, max, unit) and its persistence.
//! - [`io`]: the tokio shell: sockets, timers, MAVLink conversion, telemetry streams.
//!
//! # Running it
//! The binary `autopilot` (and `mpc-sitl autopilot`, which re-executes this library) takes
//! [`Args`]; [`main_with_args`] builds the runtime and stops on SIGINT/SIGTERM; [`run`] is the
//! same with an injectable shutdown, for tests.

pub mod control;
pub mod core;
// The shell owns the wall clock (timers, SYSTEM_TIME, solve timing); `clippy.toml` forbids
// clocks and unseeded randomness everywhere else in the crate.
#[allow(clippy::disallowed_methods, clippy::disallowed_types)]
pub mod io;
pub mod params;
pub mod ulog;

use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

/// Command line of the autopilot process.
///
/// Ports follow PX4 multi-vehicle SITL: instance K has system id 1+K, sends to MAVSDK on
/// 14540+K, to ground stations on 14550, and talks to the plant on 4560+K. After binding, one line
/// `autopilot listening plant=LOCAL mavsdk=LOCAL->REMOTE gcs=LOCAL->REMOTE` is printed on stdout.
#[derive(Clone, Debug, clap::Parser)]
#[command(
    name = "autopilot",
    about = "MPC autopilot for the SITL quadcopter (MAVLink, PX4-compatible)"
)]
pub struct Args {
    /// Vehicle instance K: system id 1+K and every default port shifted by K.
    #[arg(long, default_value_t = 0)]
    pub instance: u8,
    /// Plant address (default 127.0.0.1:4560+K).
    #[arg(long)]
    pub plant: Option<SocketAddr>,
    /// Local address of the plant socket.
    #[arg(long, default_value = "127.0.0.1:0")]
    pub plant_bind: SocketAddr,
    /// Where MAVSDK listens (default 127.0.0.1:14540+K).
    #[arg(long)]
    pub mavsdk_addr: Option<SocketAddr>,
    /// Local address of the MAVSDK link (default 127.0.0.1:14580+K, as PX4).
    #[arg(long)]
    pub mavsdk_bind: Option<SocketAddr>,
    /// Where ground stations listen (QGroundControl, pymavlink, MAVProxy).
    #[arg(long, default_value = "127.0.0.1:14550")]
    pub gcs_addr: SocketAddr,
    /// Local address of the ground-station link (default 127.0.0.1:18570+K, as PX4).
    #[arg(long)]
    pub gcs_bind: Option<SocketAddr>,
    /// Persisted parameters (TOML, written atomically). Default:
    /// $XDG_STATE_HOME (or ~/.local/state, or the temp dir)/mpc-sitl/instance-K/params.toml.
    #[arg(long)]
    pub params_file: Option<PathBuf>,
    /// Do not read or write a parameter file.
    #[arg(long)]
    pub no_params_file: bool,
    /// Parameter override NAME=VALUE (repeatable), applied after the file.
    #[arg(long = "param", value_parser = parse_param)]
    pub params: Vec<(String, f64)>,
    /// Flight logs (ULog, `YYYY-MM-DD/HH_MM_SS.ulg`), as PX4 SITL: `log/` in the working
    /// directory. SDLOG_MODE says when one is written (-1: never).
    #[arg(long, default_value = "log")]
    pub log_dir: PathBuf,
}

fn parse_param(s: &str) -> Result<(String, f64), String> {
    let (n, v) = s
        .split_once('=')
        .ok_or_else(|| format!("{s:?}: expected NAME=VALUE"))?;
    let v: f64 = v.trim().parse().map_err(|e| format!("{s:?}: {e}"))?;
    Ok((n.trim().to_string(), v))
}

fn local(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

/// The default per-instance state directory.
pub fn default_state_dir(instance: u8) -> PathBuf {
    let base = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("mpc-sitl").join(format!("instance-{instance}"))
}

impl Args {
    /// Resolve defaults into the shell's configuration.
    pub fn config(&self) -> io::shell::Config {
        let k = self.instance as u16;
        io::shell::Config {
            sysid: self.instance.saturating_add(1),
            plant: self.plant.unwrap_or(local(4560 + k)),
            plant_bind: self.plant_bind,
            mavsdk: (
                self.mavsdk_bind.unwrap_or(local(14580 + k)),
                self.mavsdk_addr.unwrap_or(local(14540 + k)),
            ),
            gcs: (self.gcs_bind.unwrap_or(local(18570 + k)), self.gcs_addr),
            params_file: if self.no_params_file {
                None
            } else {
                Some(
                    self.params_file
                        .clone()
                        .unwrap_or_else(|| default_state_dir(self.instance).join("params.toml")),
                )
            },
            overrides: self.params.clone(),
            log_dir: Some(self.log_dir.clone()),
        }
    }
}

/// Run until `shutdown` resolves.
pub async fn run(
    args: Args,
    shutdown: impl Future<Output = ()>,
) -> Result<(), io::shell::RunError> {
    io::shell::run(args.config(), shutdown).await
}

/// Build a runtime, run until SIGINT/SIGTERM, map the result to an exit code.
pub fn main_with_args(args: Args) -> ExitCode {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .try_init();
    let rt = match tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("autopilot: runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    rt.block_on(async move {
        let shutdown = async {
            #[cfg(unix)]
            {
                use tokio::signal::unix::{signal, SignalKind};
                match signal(SignalKind::terminate()) {
                    Ok(mut term) => {
                        tokio::select! {
                            _ = tokio::signal::ctrl_c() => {},
                            _ = term.recv() => {},
                        }
                    }
                    Err(_) => {
                        let _ = tokio::signal::ctrl_c().await;
                    }
                }
            }
            #[cfg(not(unix))]
            {
                let _ = tokio::signal::ctrl_c().await;
            }
        };
        match run(args, shutdown).await {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("autopilot: {e}");
                ExitCode::FAILURE
            }
        }
    })
}
