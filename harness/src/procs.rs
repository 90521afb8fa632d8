//! Starting the plant and the autopilot as child processes.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Mutex;
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};

use crate::proxy::{LinkProxy, LossSpec};

/// Errors starting the processes.
#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    /// Spawning failed.
    #[error("spawning {prog}: {source}")]
    Spawn {
        /// Program.
        prog: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The child did not print its `listening` line.
    #[error("{0} did not report its ports: {1}")]
    NoListeningLine(String, String),
    /// Building the binaries failed.
    #[error("cargo build failed: {0}")]
    Build(String),
    /// Socket error.
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
}

/// A program and the arguments that come before ours (`mpc-sitl` + `plant`).
#[derive(Clone, Debug)]
pub struct Program {
    /// Executable.
    pub exe: PathBuf,
    /// Leading arguments.
    pub leading: Vec<String>,
}

static BUILD: Mutex<bool> = Mutex::new(false);

impl Program {
    /// A program with leading arguments.
    pub fn new(exe: impl Into<PathBuf>, leading: &[&str]) -> Self {
        Self {
            exe: exe.into(),
            leading: leading.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// The directory of the running executable's profile (`target/<profile>/`): the parent of
    /// `deps/` for test executables.
    pub fn profile_dir() -> Option<PathBuf> {
        let exe = std::env::current_exe().ok()?;
        let dir = exe.parent()?;
        Some(if dir.ends_with("deps") {
            dir.parent()?.to_path_buf()
        } else {
            dir.to_path_buf()
        })
    }

    /// `target/<profile>/<name>`, building `sitl-plant` and `autopilot` once (same profile) if it
    /// is missing. Do not rely on the build from inside `cargo test` of a package that cargo is
    /// still building: prefer a binary of the test's own package (`CARGO_BIN_EXE_*`).
    pub fn in_target_dir(name: &str) -> Result<Self, HarnessError> {
        let dir =
            Self::profile_dir().ok_or_else(|| HarnessError::Build("no executable path".into()))?;
        let exe = dir.join(name);
        if !exe.exists() {
            let mut built = BUILD.lock().unwrap_or_else(|e| e.into_inner());
            if !*built {
                let release = dir.file_name().map(|n| n == "release").unwrap_or(false);
                let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
                let mut c = std::process::Command::new(cargo);
                c.args(["build", "-p", "sitl-plant", "-p", "autopilot"]);
                if release {
                    c.arg("--release");
                }
                let out = c.output().map_err(|e| HarnessError::Build(e.to_string()))?;
                if !out.status.success() {
                    return Err(HarnessError::Build(
                        String::from_utf8_lossy(&out.stderr).into_owned(),
                    ));
                }
                *built = true;
            }
        }
        Ok(Self {
            exe,
            leading: vec![],
        })
    }

    fn command(&self, args: &[String]) -> Command {
        let mut c = Command::new(&self.exe);
        c.args(&self.leading).args(args);
        c.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .kill_on_drop(true);
        c
    }
}

/// What to start.
#[derive(Clone, Debug)]
pub struct SitlOptions {
    /// The plant program.
    pub plant: Program,
    /// The autopilot program.
    pub autopilot: Program,
    /// Extra plant arguments (e.g. `--payload-kg 1.1 --payload-at 20`).
    pub plant_args: Vec<String>,
    /// Extra autopilot arguments (e.g. `--param MIS_TAKEOFF_ALT=5`).
    pub autopilot_args: Vec<String>,
    /// Where the plant writes its truth log (None: a fresh file in the temp dir).
    pub truth_log: Option<PathBuf>,
    /// Instance (system id 1 + K).
    pub instance: u8,
    /// The autopilot's parameter file (None: a fresh one in the temp dir).
    pub params_file: Option<PathBuf>,
    /// Put a lossy [`LinkProxy`] between the autopilot and the plant.
    pub link_loss: Option<LossSpec>,
}

impl SitlOptions {
    /// Defaults with the given programs.
    pub fn new(plant: Program, autopilot: Program) -> Self {
        Self {
            plant,
            autopilot,
            plant_args: vec![],
            autopilot_args: vec![],
            truth_log: None,
            instance: 0,
            params_file: None,
            link_loss: None,
        }
    }
}

/// A running plant + autopilot pair and the ground-station sockets they talk to.
pub struct Sitl {
    /// The plant process.
    pub plant: Child,
    /// The autopilot process.
    pub autopilot: Child,
    /// The plant's autopilot-link address.
    pub plant_link: SocketAddr,
    /// The plant's sim-control address.
    pub sim_control: SocketAddr,
    /// The autopilot's plant-link local address.
    pub autopilot_plant: SocketAddr,
    /// The autopilot's MAVSDK-link local address (it sends from here).
    pub autopilot_mavsdk: SocketAddr,
    /// The autopilot's GCS-link local address.
    pub autopilot_gcs: SocketAddr,
    /// Our socket the autopilot's MAVSDK link sends to.
    pub mavsdk_sock: Option<tokio::net::UdpSocket>,
    /// Our socket the autopilot's GCS link sends to.
    pub gcs_sock: Option<tokio::net::UdpSocket>,
    /// The truth log path.
    pub truth_log: PathBuf,
    /// The vehicle's system id.
    pub sysid: u8,
    /// The lossy proxy on the plant link, if asked for.
    pub proxy: Option<LinkProxy>,
}

async fn read_listening(
    child: &mut Child,
    prefix: &str,
    what: &str,
) -> Result<String, HarnessError> {
    let stdout = child
        .stdout
        .take()
        .ok_or_else(|| HarnessError::NoListeningLine(what.into(), "no stdout".into()))?;
    let mut lines = BufReader::new(stdout).lines();
    let line = tokio::time::timeout(Duration::from_secs(30), async {
        while let Ok(Some(l)) = lines.next_line().await {
            if l.starts_with(prefix) {
                return Some(l);
            }
        }
        None
    })
    .await
    .ok()
    .flatten()
    .ok_or_else(|| HarnessError::NoListeningLine(what.into(), "timed out or exited".into()))?;
    // Keep draining stdout so the child never blocks on a full pipe.
    tokio::spawn(async move { while let Ok(Some(_)) = lines.next_line().await {} });
    Ok(line)
}

/// The value of `key=` in a listening line; for `a->b` values, the part before `->`.
pub fn field(line: &str, key: &str) -> Option<SocketAddr> {
    line.split_whitespace()
        .find_map(|t| t.strip_prefix(&format!("{key}=")))
        .and_then(|v| v.split("->").next())
        .and_then(|v| v.parse().ok())
}

fn temp_path(name: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    std::env::temp_dir().join(format!("sitl-{}-{n}-{name}", std::process::id()))
}

impl Sitl {
    /// Start the plant, then the autopilot pointed at it and at two fresh client sockets.
    pub async fn start(opts: SitlOptions) -> Result<Self, HarnessError> {
        let mavsdk_sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await?;
        let gcs_sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await?;
        let truth_log = opts
            .truth_log
            .clone()
            .unwrap_or_else(|| temp_path("truth.csv"));
        let mut pargs: Vec<String> = vec![
            "--bind".into(),
            "127.0.0.1:0".into(),
            "--sim-control-bind".into(),
            "127.0.0.1:0".into(),
            "--truth-log".into(),
            truth_log.display().to_string(),
        ];
        pargs.extend(opts.plant_args.iter().cloned());
        let mut plant =
            opts.plant
                .command(&pargs)
                .spawn()
                .map_err(|source| HarnessError::Spawn {
                    prog: opts.plant.exe.display().to_string(),
                    source,
                })?;
        let pl = read_listening(&mut plant, "sitl-plant listening", "plant").await?;
        let plant_link = field(&pl, "link")
            .ok_or_else(|| HarnessError::NoListeningLine("plant".into(), pl.clone()))?;
        let sim_control = field(&pl, "sim_control")
            .ok_or_else(|| HarnessError::NoListeningLine("plant".into(), pl.clone()))?;
        let proxy = match opts.link_loss {
            Some(spec) => Some(LinkProxy::start(plant_link, spec).await?),
            None => None,
        };
        let plant_for_autopilot = proxy.as_ref().map_or(plant_link, |p| p.autopilot_side);
        let params_file = opts
            .params_file
            .clone()
            .unwrap_or_else(|| temp_path("params").join("params.toml"));
        let mut aargs: Vec<String> = vec![
            "--instance".into(),
            opts.instance.to_string(),
            "--plant".into(),
            plant_for_autopilot.to_string(),
            "--mavsdk-addr".into(),
            mavsdk_sock.local_addr()?.to_string(),
            "--mavsdk-bind".into(),
            "127.0.0.1:0".into(),
            "--gcs-addr".into(),
            gcs_sock.local_addr()?.to_string(),
            "--gcs-bind".into(),
            "127.0.0.1:0".into(),
            "--params-file".into(),
            params_file.display().to_string(),
        ];
        // Flight logs in a temp folder, not in the test's working directory.
        if !opts.autopilot_args.iter().any(|a| a == "--log-dir") {
            let logs = temp_path("log");
            aargs.extend(["--log-dir".into(), logs.display().to_string()]);
        }
        aargs.extend(opts.autopilot_args.iter().cloned());
        let mut autopilot =
            opts.autopilot
                .command(&aargs)
                .spawn()
                .map_err(|source| HarnessError::Spawn {
                    prog: opts.autopilot.exe.display().to_string(),
                    source,
                })?;
        let al = read_listening(&mut autopilot, "autopilot listening", "autopilot").await?;
        let autopilot_mavsdk = field(&al, "mavsdk")
            .ok_or_else(|| HarnessError::NoListeningLine("autopilot".into(), al.clone()))?;
        let autopilot_plant = field(&al, "plant")
            .ok_or_else(|| HarnessError::NoListeningLine("autopilot".into(), al.clone()))?;
        let autopilot_gcs = field(&al, "gcs")
            .ok_or_else(|| HarnessError::NoListeningLine("autopilot".into(), al.clone()))?;
        Ok(Self {
            plant,
            autopilot,
            plant_link,
            sim_control,
            autopilot_plant,
            autopilot_mavsdk,
            autopilot_gcs,
            mavsdk_sock: Some(mavsdk_sock),
            gcs_sock: Some(gcs_sock),
            truth_log,
            sysid: opts.instance + 1,
            proxy,
        })
    }

    /// A client on the MAVSDK link (takes the socket; once).
    pub fn mavsdk_client(&mut self) -> Option<crate::Client> {
        self.mavsdk_sock
            .take()
            .map(|s| crate::Client::new(s, self.autopilot_mavsdk, self.sysid))
    }

    /// A client on the GCS link (takes the socket; once).
    pub fn gcs_client(&mut self) -> Option<crate::Client> {
        self.gcs_sock
            .take()
            .map(|s| crate::Client::new(s, self.autopilot_gcs, self.sysid))
    }

    /// Stop both (SIGTERM-like kill) and wait, so the plant flushes its truth log.
    pub async fn stop(mut self) -> PathBuf {
        terminate(&mut self.autopilot).await;
        terminate(&mut self.plant).await;
        self.truth_log.clone()
    }

    /// The truth log path.
    pub fn truth_log(&self) -> &Path {
        &self.truth_log
    }

    /// Wait (at most `wall`) for the plant to exit by itself (`--duration-s` reached); whether it
    /// did. The truth log is complete then.
    pub async fn wait_plant_exit(&mut self, wall: Duration) -> bool {
        matches!(
            tokio::time::timeout(wall, self.plant.wait()).await,
            Ok(Ok(s)) if s.success()
        )
    }
}

async fn terminate(c: &mut Child) {
    #[cfg(unix)]
    if let Some(pid) = c.id() {
        // SIGTERM so the plant flushes its truth log; kill after a grace period.
        let _ = std::process::Command::new("kill")
            .arg("-TERM")
            .arg(pid.to_string())
            .status();
        if tokio::time::timeout(Duration::from_secs(5), c.wait())
            .await
            .is_ok()
        {
            return;
        }
    }
    let _ = c.kill().await;
}
