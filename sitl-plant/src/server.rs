//! The tokio shell: owns the two sockets, the timers and the truth log, and drives [`Sim`].

use crate::link::{self, parse_datagram, Rejection};
use crate::sim::{LinkEvent, Sim};
use crate::sim_control;
use crate::truth_log::TruthLog;
use crate::{Args, PlantError};
use mavlink::dialects::common::{MavMessage, MavSeverity};
use std::collections::HashMap;
use std::future::Future;
use std::io::Write;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;
use tokio::time::{interval, MissedTickBehavior};
use tracing::{debug, info, warn};

/// Lockstep: wall time after which an unanswered state is sent again.
const RESEND_PERIOD: Duration = Duration::from_millis(100);
/// At most one log line (and STATUSTEXT) per rejection kind per this interval.
const LOG_INTERVAL: Duration = Duration::from_secs(1);
/// Real time: never integrate more than this many periods in one wake-up (after a stall).
const MAX_CATCH_UP_PERIODS: u64 = 100;

/// One log line per kind per [`LOG_INTERVAL`], with a count of what was suppressed.
#[derive(Default)]
struct RateLimit {
    last: HashMap<&'static str, (Instant, u64)>,
}

impl RateLimit {
    /// `Some(suppressed)` if a line for `kind` may be written now.
    fn allow(&mut self, kind: &'static str) -> Option<u64> {
        let now = Instant::now();
        match self.last.get_mut(kind) {
            Some((at, suppressed)) if now.duration_since(*at) < LOG_INTERVAL => {
                *suppressed += 1;
                None
            }
            Some((at, suppressed)) => {
                let n = *suppressed;
                *at = now;
                *suppressed = 0;
                Some(n)
            }
            None => {
                self.last.insert(kind, (now, 0));
                Some(0)
            }
        }
    }
}

struct Shell {
    link: UdpSocket,
    ctl: UdpSocket,
    sim: Sim,
    args: Args,
    truth: Option<TruthLog>,
    reply_to: Option<SocketAddr>,
    seq: u8,
    limits: RateLimit,
    last_input_wall: Option<Instant>,
    rotors_cut: bool,
}

impl Shell {
    async fn send(&mut self, to: SocketAddr, msg: &MavMessage) {
        let bytes = link::datagram(self.seq, msg);
        self.seq = self.seq.wrapping_add(1);
        if let Err(e) = self.link.send_to(&bytes, to).await {
            debug!("send to {to}: {e}");
        }
    }

    async fn send_state(&mut self) {
        let Some(to) = self.reply_to else { return };
        let report = self.sim.report();
        let hil = report.hil_state_quaternion(&self.args.home);
        let odo = report.odometry(self.sim.noise_std());
        self.send(to, &hil).await;
        self.send(to, &odo).await;
        self.sim.mark_sent();
    }

    async fn reject(&mut self, from: SocketAddr, r: &Rejection) {
        if matches!(r, Rejection::Stale { .. }) {
            // Normal after a re-send: the autopilot answered both copies.
            debug!("link: {r}");
            return;
        }
        if let Some(suppressed) = self.limits.allow(r.kind()) {
            warn!("link: rejected {r} from {from} (keeping the last valid input; {suppressed} similar suppressed)");
            let text = format!("plant: rejected {r}");
            self.send(
                from,
                &link::statustext(MavSeverity::MAV_SEVERITY_WARNING, &text),
            )
            .await;
        }
    }

    fn log_row(&mut self) -> Result<(), PlantError> {
        if let Some(log) = self.truth.as_mut() {
            let p = self.sim.plant();
            // From the integer period count, so the column reads 0.01, 0.02, ... exactly.
            log.row(
                self.sim.time_us() as f64 / 1e6,
                p.state(),
                self.sim.input(),
                p.disturbances(),
                p.landed(),
            )
            .map_err(PlantError::TruthLog)?;
        }
        Ok(())
    }

    /// Log, step, and tell whether the run reached --duration-s.
    fn advance(&mut self) -> Result<bool, PlantError> {
        // The row shows the disturbances the coming period really uses.
        self.sim.apply_pending();
        self.log_row()?;
        self.sim.advance();
        let done = self
            .args
            .duration_s
            .is_some_and(|d| self.sim.time_us() as f64 / 1e6 >= d - 1e-9);
        Ok(done)
    }

    /// Handle one link datagram; `Ok(true)` when the run is over.
    async fn on_link_datagram(
        &mut self,
        bytes: &[u8],
        from: SocketAddr,
    ) -> Result<bool, PlantError> {
        let (msgs, _bad) = parse_datagram(bytes);
        if msgs.is_empty() {
            self.reject(from, &Rejection::Unparseable).await;
            return Ok(false);
        }
        for (header, msg) in msgs {
            match self.sim.on_link_message(&header, &msg) {
                LinkEvent::Rejected(r) => self.reject(from, &r).await,
                LinkEvent::Ignored => {
                    if self.reply_to.is_some()
                        && self.sim.peer_system_id() == Some(header.system_id)
                    {
                        self.reply_to = Some(from);
                    }
                }
                LinkEvent::Contact => {
                    let first = self.reply_to.is_none();
                    self.reply_to = Some(from);
                    if first {
                        info!("autopilot (system {}) at {from}", header.system_id);
                        self.send_state().await;
                    }
                }
                LinkEvent::Input => {
                    self.reply_to = Some(from);
                    self.last_input_wall = Some(Instant::now());
                    if self.rotors_cut {
                        self.rotors_cut = false;
                        info!("autopilot inputs resumed");
                    }
                    if !self.args.realtime && self.sim.answered() {
                        if self.advance()? {
                            self.send_state().await;
                            return Ok(true);
                        }
                        self.send_state().await;
                    }
                }
            }
        }
        Ok(false)
    }

    async fn on_ctl_datagram(&mut self, bytes: &[u8], from: SocketAddr) {
        let (msgs, _bad) = parse_datagram(bytes);
        for (_, msg) in msgs {
            let mut d = self.sim.next_disturbances();
            let reply = sim_control::handle(&msg, &mut d);
            if reply.changed {
                self.sim.set_next_disturbances(d);
            }
            if let Some(note) = &reply.note {
                // Every change is logged; refusals at most once per LOG_INTERVAL (a flood of
                // bad requests must not become a flood of log lines).
                if reply.changed {
                    info!("sim-control from {from}: {note}");
                } else if let Some(suppressed) = self.limits.allow("sim-control refusal") {
                    info!("sim-control from {from}: {note} ({suppressed} similar suppressed)");
                }
            }
            for m in &reply.messages {
                let bytes = link::datagram(0, m);
                if let Err(e) = self.ctl.send_to(&bytes, from).await {
                    debug!("sim-control reply to {from}: {e}");
                }
            }
        }
    }

    /// Real time: integrate up to the wall clock; `Ok(true)` when the run is over.
    async fn on_realtime_tick(&mut self, started: Instant) -> Result<bool, PlantError> {
        if let Some(last) = self.last_input_wall {
            let silent = last.elapsed().as_secs_f64();
            if !self.rotors_cut && silent > self.args.hold_timeout_s {
                self.rotors_cut = true;
                self.sim.cut_rotors();
                let text = format!("plant: autopilot silent {silent:.1} s, rotors cut");
                warn!("{text}");
                if let Some(to) = self.reply_to {
                    self.send(
                        to,
                        &link::statustext(MavSeverity::MAV_SEVERITY_CRITICAL, &text),
                    )
                    .await;
                }
            }
        }
        let period_s = f64::from(self.args.step_ms) * 1e-3;
        let target = (started.elapsed().as_secs_f64() * self.args.speed / period_s) as u64;
        let mut n = 0;
        while self.sim.time_us() < target * u64::from(self.args.step_ms) * 1000
            && n < MAX_CATCH_UP_PERIODS
        {
            n += 1;
            let done = self.advance()?;
            self.send_state().await;
            if done {
                return Ok(true);
            }
        }
        Ok(false)
    }

    fn finish(&mut self) -> Result<(), PlantError> {
        self.log_row()?;
        if let Some(log) = self.truth.as_mut() {
            log.flush().map_err(PlantError::TruthLog)?;
        }
        Ok(())
    }
}

/// Run the plant until `shutdown` resolves or `--duration-s` of simulated time has passed.
pub async fn run(args: Args, shutdown: impl Future<Output = ()>) -> Result<(), PlantError> {
    args.validate().map_err(PlantError::Args)?;
    let bind = |addr: SocketAddr| async move {
        UdpSocket::bind(addr)
            .await
            .map_err(|source| PlantError::Bind { addr, source })
    };
    let link = bind(args.link_addr()).await?;
    let ctl = bind(args.sim_control_addr()).await?;
    let (link_addr, ctl_addr) = (link.local_addr()?, ctl.local_addr()?);
    {
        // Harnesses bind port 0 and read the real ports from this one line.
        let mut out = std::io::stdout().lock();
        writeln!(
            out,
            "sitl-plant listening link={link_addr} sim_control={ctl_addr}"
        )?;
        out.flush()?;
    }
    let truth = match &args.truth_log {
        Some(p) => Some(TruthLog::create(p).map_err(PlantError::TruthLog)?),
        None => None,
    };
    let mode = if args.realtime {
        format!("real time x{}", args.speed)
    } else {
        "lockstep".to_string()
    };
    info!(
        "plant {mode}, period {} ms, RK4 at {} Hz",
        args.step_ms, args.rate_hz
    );
    let mut shell = Shell {
        link,
        ctl,
        sim: Sim::new(&args),
        args,
        truth,
        reply_to: None,
        seq: 0,
        limits: RateLimit::default(),
        last_input_wall: None,
        rotors_cut: false,
    };
    let result = event_loop(&mut shell, shutdown).await;
    let flushed = shell.finish();
    result.and(flushed)
}

async fn event_loop(
    shell: &mut Shell,
    shutdown: impl Future<Output = ()>,
) -> Result<(), PlantError> {
    tokio::pin!(shutdown);
    let mut link_buf = vec![0u8; 65_536];
    let mut ctl_buf = vec![0u8; 65_536];
    let mut resend = interval(RESEND_PERIOD);
    resend.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let rt_period = Duration::from_secs_f64(
        (f64::from(shell.args.step_ms) * 1e-3 / shell.args.speed).max(1e-3),
    );
    let mut rt_tick = interval(rt_period);
    rt_tick.set_missed_tick_behavior(MissedTickBehavior::Delay);
    let mut rt_started: Option<Instant> = None;
    let realtime = shell.args.realtime;
    if shell.args.duration_s.is_some_and(|d| d <= 0.0) {
        return Ok(());
    }
    loop {
        tokio::select! {
            biased;
            () = &mut shutdown => {
                info!("shutdown at t = {:.3} s", shell.sim.plant().time_s());
                return Ok(());
            }
            r = shell.link.recv_from(&mut link_buf) => match r {
                Ok((n, from)) => {
                    let bytes = link_buf[..n].to_vec();
                    let sent_before = shell.sim.time_us();
                    if shell.on_link_datagram(&bytes, from).await? {
                        info!("duration reached at t = {:.3} s", shell.sim.plant().time_s());
                        return Ok(());
                    }
                    if shell.sim.time_us() != sent_before {
                        resend.reset();
                    }
                    if realtime && rt_started.is_none() && shell.reply_to.is_some() {
                        rt_started = Some(Instant::now());
                    }
                }
                // e.g. ECONNREFUSED after the autopilot's port went away: keep serving.
                Err(e) => debug!("link recv: {e}"),
            },
            r = shell.ctl.recv_from(&mut ctl_buf) => match r {
                Ok((n, from)) => {
                    let bytes = ctl_buf[..n].to_vec();
                    shell.on_ctl_datagram(&bytes, from).await;
                }
                Err(e) => debug!("sim-control recv: {e}"),
            },
            _ = resend.tick(), if !realtime => {
                if shell.reply_to.is_some() {
                    shell.send_state().await;
                }
            }
            _ = rt_tick.tick(), if realtime && rt_started.is_some() => {
                if let Some(started) = rt_started {
                    if shell.on_realtime_tick(started).await? {
                        return Ok(());
                    }
                }
            }
        }
    }
}
