//! The shell: owns the sockets, the wall clock and the one [`Vehicle`]; one task, one `select!`
//! loop, so the core needs no locks. Vehicle time comes from the plant's `time_usec`; protocol
//! timeouts and link watchdogs run on the wall clock, as the clients' timeouts do; heartbeats and
//! stream rates run on the faster of the two (see `TelemetryClock`).

use super::command::{self, Cmd, Follow};
use super::gcs_link::{GcsLink, Takeover};
use super::mission_protocol::{self, MissionProtocol, Peer};
use super::offboard::{self, Offboard};
use super::param_protocol;
use super::plant_link;
use super::signing::{self, Signing, Verdict};
use super::signing_key_file;
use super::telemetry::{self, controller, heartbeat, Battery, Snapshot, STREAMS};
use super::text_budget::{TextBudget, Verdict as TextVerdict};
use super::wire::{self, char_array, Encoder, Identity, Inbound, Signer, Unparsed};
use crate::core::geo::GeoPoint;
use crate::core::notice::{Notice, Severity};
use crate::core::vehicle::{Note, Vehicle};
use crate::io::statustext;
use crate::params::ParamTable;
use mavlink::dialects::common::*;
use mavlink::Message;
use std::future::Future;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};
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
    /// Local origin until the plant tells us its own.
    pub origin: GeoPoint,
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

struct Shell {
    id: Identity,
    v: Vehicle,
    links: Vec<GcsLink>,
    plant: UdpSocket,
    plant_addr: SocketAddr,
    plant_enc: Encoder,
    mission: MissionProtocol,
    offboard: Offboard,
    params_file: Option<PathBuf>,
    signing: Signing,
    signing_file: Option<PathBuf>,
    t0: Instant,
    last_plant_s: Option<f64>,
    lockstep: plant_link::Lockstep,
    odometry_seen: bool,
    origin_from_plant: bool,
    battery: Battery,
    last_state_usec: Option<u64>,
    ground_truth: Option<HIL_STATE_QUATERNION_DATA>,
    next_heartbeat_s: f64,
    gcs_lost_reported: bool,
    telemetry_clock: TelemetryClock,
    last_hb_state: Option<(bool, u32)>,
    text_budget: TextBudget,
}

/// The clock heartbeats run on: it advances by the larger of the wall-clock and the vehicle-time
/// steps. In real time both agree; in a lockstep run faster than real time the
/// streams keep their rates in vehicle time (as PX4 in lockstep does), so a recorder sees every
/// second of the flight; while the vehicle is paused, heartbeats still go out on the wall clock,
/// which is what keeps MAVSDK's 3 s link timeout happy.
#[derive(Clone, Copy, Debug, Default)]
struct TelemetryClock {
    now_s: f64,
    last_wall_s: f64,
    last_vehicle_s: Option<f64>,
}

impl TelemetryClock {
    fn advance(&mut self, wall_s: f64, vehicle_s: Option<f64>) -> f64 {
        let dw = (wall_s - self.last_wall_s).max(0.0);
        let dv = match (vehicle_s, self.last_vehicle_s) {
            (Some(v), Some(last)) => (v - last).max(0.0),
            _ => 0.0,
        };
        self.last_wall_s = wall_s;
        if vehicle_s.is_some() {
            self.last_vehicle_s = vehicle_s;
        }
        self.now_s += dw.max(dv);
        self.now_s
    }
}

fn now_s(t0: Instant) -> f64 {
    t0.elapsed().as_secs_f64()
}

/// Run until `shutdown` resolves.
pub async fn run(cfg: Config, shutdown: impl Future<Output = ()>) -> Result<(), RunError> {
    let id = Identity {
        sysid: cfg.sysid,
        compid: 1,
    };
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
    // The signing key beside the parameter file; a file that cannot be read stops us rather than
    // run with signing silently off.
    let signing_file = cfg.params_file.as_deref().map(signing_key_file::beside);
    let (key, key_ticks) = match &signing_file {
        Some(f) => signing_key_file::load(f)?,
        None => (None, 0),
    };
    // Build the controllers before binding: "listening" means ready to fly.
    let cap = params.get("BAT_CAPACITY");
    let vehicle = Vehicle::new(params, cfg.origin);
    let plant = UdpSocket::bind(cfg.plant_bind)
        .await
        .map_err(|source| RunError::Bind {
            what: "plant",
            addr: cfg.plant_bind,
            source,
        })?;
    let mut links = vec![];
    for (name, (l, r)) in [("mavsdk", cfg.mavsdk), ("gcs", cfg.gcs)] {
        links.push(
            GcsLink::bind(name, l, r, id)
                .await
                .map_err(|source| RunError::Bind {
                    what: name,
                    addr: l,
                    source,
                })?,
        );
    }
    let local = |s: &UdpSocket| s.local_addr().map(|a| a.to_string()).unwrap_or_default();
    // Before the "listening" line, so whoever waits for that one has seen this one.
    if key.is_some() {
        println!("autopilot signing on: unsigned ground-station messages are refused");
    }
    println!(
        "autopilot listening plant={} mavsdk={}->{} gcs={}->{}",
        local(&plant),
        local(&links[0].sock),
        links[0].remote,
        local(&links[1].sock),
        links[1].remote
    );
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let mut sh = Shell {
        id,
        v: vehicle,
        links,
        plant,
        plant_addr: cfg.plant,
        plant_enc: Encoder::new(id),
        mission: MissionProtocol::default(),
        offboard: Offboard::default(),
        params_file: cfg.params_file,
        signing: Signing::new(key, key_ticks),
        signing_file,
        t0: Instant::now(),
        last_plant_s: None,
        lockstep: plant_link::Lockstep::default(),
        odometry_seen: false,
        origin_from_plant: false,
        battery: Battery::new(cap),
        last_state_usec: None,
        ground_truth: None,
        next_heartbeat_s: 0.0,
        telemetry_clock: TelemetryClock::default(),
        gcs_lost_reported: false,
        last_hb_state: None,
        text_budget: TextBudget::default(),
    };
    sh.sync_signing_clock();
    sh.update_signers();
    let mut tick = tokio::time::interval(Duration::from_millis(10));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut pbuf = vec![0u8; 2048];
    let mut b0 = vec![0u8; 2048];
    let mut b1 = vec![0u8; 2048];
    tokio::pin!(shutdown);
    let (built_tx, mut built_rx) = tokio::sync::mpsc::unbounded_channel();
    loop {
        // At most one build in flight (the vehicle coalesces: the latest configuration wins),
        // so a flood of changes costs a few builds, one blocking thread and one controller.
        if let Some(cfg) = sh.v.take_rebuild_request() {
            let tx = built_tx.clone();
            tokio::task::spawn_blocking(move || {
                let r = crate::core::controller::Controller::new(&cfg);
                let _ = tx.send((cfg, r));
            });
        }
        tokio::select! {
            _ = &mut shutdown => break,
            Some((cfg, r)) = built_rx.recv() => {
                sh.v.install_cascade(cfg, r);
                sh.flush_notes();
            }
            r = sh.plant.recv_from(&mut pbuf) => if let Ok((n, from)) = r { sh.on_plant(&pbuf[..n], from) },
            r = sh.links[0].sock.recv_from(&mut b0) => if let Ok((n, from)) = r { sh.on_gcs(0, &b0[..n], from) },
            r = sh.links[1].sock.recv_from(&mut b1) => if let Ok((n, from)) = r { sh.on_gcs(1, &b1[..n], from) },
            _ = tick.tick() => sh.on_tick(),
        }
    }
    // Leave the plant with zero thrust.
    if let Some(t) = sh.lockstep.last_time_usec() {
        let f = sh.plant_enc.encode(&plant_link::actuator_controls(
            t,
            &quad_model::Input4::zeros(),
            false,
        ));
        let _ = sh.plant.try_send_to(&f, sh.plant_addr);
    }
    Ok(())
}

impl Shell {
    fn snapshot(&self) -> Snapshot {
        let v = &self.v;
        Snapshot {
            time_usec: (v.now_s() * 1e6) as u64,
            armed: v.armed(),
            mode: v.mode(),
            critical: self.last_plant_s.is_some() && !v.prearm().plant_link_alive,
            x: v.estimate().copied(),
            origin: *v.origin(),
            home: v.home().copied(),
            landed: v.landed_state(),
            mission_seq: v.mission_current(),
            mission_total: v.mission().len() as u16,
            mission_state: v.mission_state(),
            mission_id: v.mission().id(),
            armable: v.prearm().armable(),
            battery: self.battery,
            control: v.control_stats(),
            rotor_sum: v.actuators().sum(),
            reference: v.reference_state(),
            rotors: v.actuators().into(),
            // The shell owns the clocks; the core never reads them.
            unix_time_usec: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .ok()
                .map(|d| d.as_micros() as u64),
            ground_truth: self.ground_truth.clone(),
        }
    }

    fn broadcast(&mut self, msg: &MavMessage) {
        for l in &mut self.links {
            l.send(msg);
        }
    }

    // ---- signing -----------------------------------------------------------------------------

    /// The signing clock from the wall clock (the shell owns the clocks).
    fn sync_signing_clock(&mut self) {
        if let Ok(d) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
            self.signing
                .set_clock(signing::ticks_from_unix_us(d.as_micros() as u64));
        }
        let t = self.signing.now_ticks();
        for l in &mut self.links {
            l.enc.set_clock(t);
        }
    }

    /// Every link signs with the key (link id = link index), or none does.
    fn update_signers(&mut self) {
        let t = self.signing.now_ticks();
        for (i, l) in self.links.iter_mut().enumerate() {
            let s = self
                .signing
                .key()
                .map(|k| Signer::new(k.clone(), i as u8, t));
            l.enc.set_signer(s);
        }
    }

    /// SETUP_SIGNING (no ACK exists in MAVLink: a STATUSTEXT says what happened; never the key).
    fn on_setup_signing(&mut self, m: &SETUP_SIGNING_DATA, signed: bool) {
        // A key is set for one named vehicle, never by broadcast (target system 0).
        if m.target_system != self.id.sysid {
            return self.reply_text(
                Severity::Warning,
                "SETUP_SIGNING refused: target_system must be this vehicle",
            );
        }
        let setup =
            match self
                .signing
                .plan_setup(m.secret_key, m.initial_timestamp, signed, self.v.armed())
            {
                Ok(s) => s,
                Err(e) => return self.reply_text(Severity::Warning, &e.to_string()),
            };
        if let Some(f) = &self.signing_file {
            let ticks = self.signing.now_ticks().max(setup.initial_timestamp);
            if let Err(e) = signing_key_file::store(f, setup.key.as_ref(), ticks) {
                return self.text(Severity::Error, &format!("SETUP_SIGNING not applied: {e}"));
            }
        }
        let on = setup.key.is_some();
        self.signing.apply(setup);
        self.update_signers();
        let persisted = if self.signing_file.is_some() {
            ""
        } else {
            " (not persisted: no parameter file)"
        };
        if on {
            self.text(
                Severity::Notice,
                &format!("signing on: unsigned messages are refused{persisted}"),
            );
        } else {
            self.text(Severity::Notice, "signing off: every message is accepted");
        }
    }

    fn text(&mut self, severity: Severity, text: &str) {
        tracing::info!(?severity, "{text}");
        let multi_id = self.t0.elapsed().as_millis() as u16;
        for m in statustext::encode(&Notice::new(severity, text), multi_id) {
            self.broadcast(&m);
        }
    }

    /// A STATUSTEXT that answers ground-station traffic (a refusal, an upload's result): within
    /// the [`TextBudget`], so a storm of bad frames cannot turn into a storm of texts.
    fn reply_text(&mut self, severity: Severity, text: &str) {
        match self.text_budget.admit(now_s(self.t0)) {
            TextVerdict::Send { held_back } => {
                if held_back > 0 {
                    tracing::warn!("{held_back} STATUSTEXT replies suppressed (request flood)");
                    self.text(
                        Severity::Warning,
                        &format!("{held_back} replies suppressed: too many bad requests"),
                    );
                }
                self.text(severity, text);
            }
            TextVerdict::Drop => tracing::debug!(?severity, "STATUSTEXT suppressed: {text}"),
        }
    }

    fn flush_notes(&mut self) {
        // Arming, disarming and mode changes go out at once in a HEARTBEAT (besides the 1 Hz
        // ones), so clients running faster than real time never read a stale armed flag.
        let hb_state = (self.v.armed(), self.v.mode().custom_mode());
        if self.last_hb_state != Some(hb_state) {
            self.last_hb_state = Some(hb_state);
            let snap = self.snapshot();
            if let Some(hb) = heartbeat::encode(&snap) {
                self.broadcast(&hb);
            }
        }
        for n in self.v.take_notes() {
            match n {
                Note::Text(n) => self.text(n.severity, &n.text),
                Note::ItemReached(seq) => self.broadcast(&MavMessage::MISSION_ITEM_REACHED(
                    MISSION_ITEM_REACHED_DATA { seq },
                )),
                Note::CurrentChanged => {
                    let s = self.snapshot();
                    if let Some(m) = telemetry::mission_current::encode(&s) {
                        self.broadcast(&m);
                    }
                }
                Note::ParamsReverted(indices) => {
                    for i in indices {
                        if let Some(m) = param_protocol::value(&self.v.params, i) {
                            self.broadcast(&m);
                        }
                    }
                    self.save_params();
                }
            }
        }
    }

    // ---- plant -----------------------------------------------------------------------------

    fn on_plant(&mut self, buf: &[u8], from: SocketAddr) {
        let now = now_s(self.t0);
        self.sync_signing_clock();
        if from != self.plant_addr {
            // Only the configured plant may drive the vehicle's clock and state.
            return;
        }
        for inb in wire::parse_datagram(buf) {
            let Ok(msg) = inb.msg else { continue };
            let state = match &msg {
                MavMessage::ODOMETRY(m) => {
                    self.odometry_seen = true;
                    plant_link::from_odometry(m)
                }
                MavMessage::HIL_STATE_QUATERNION(m) => {
                    self.ground_truth = Some(m.clone());
                    let s = if self.lockstep.use_hil_state(self.odometry_seen, now) {
                        plant_link::from_hil_state(m, &self.v.origin().0)
                    } else {
                        None
                    };
                    self.anchor_origin();
                    s
                }
                MavMessage::STATUSTEXT(_) | MavMessage::NAMED_VALUE_FLOAT(_) => {
                    self.relay_from_plant(&msg);
                    None
                }
                _ => None,
            };
            let Some(s) = state else { continue };
            self.on_plant_state(s, now);
            self.anchor_origin();
        }
    }

    /// One state from the plant: a new one runs the vehicle and is answered; the state answered
    /// last (a re-send: its answer was lost, or the plant is paused) gets the same answer again
    /// without a control step; an older one (reordered) is ignored.
    fn on_plant_state(&mut self, s: plant_link::PlantState, now: f64) {
        let link_lost = self.last_plant_s.is_some() && !self.v.prearm().plant_link_alive;
        let age = self.lockstep.age(s.time_usec, link_lost);
        if age == plant_link::StateAge::Old {
            return;
        }
        if self.last_plant_s.is_none() || link_lost {
            self.v.set_plant_alive(true);
        }
        self.last_plant_s = Some(now);
        if age == plant_link::StateAge::Repeat {
            if let Some(f) = self.lockstep.repeat(now) {
                let _ = self.plant.try_send_to(f, self.plant_addr);
            }
            return;
        }
        if let Some(prev) = self.last_state_usec {
            let dt = s.time_usec.saturating_sub(prev) as f64 * 1e-6;
            self.battery
                .step(dt, self.v.armed(), self.v.actuators().sum());
        }
        self.last_state_usec = Some(s.time_usec);
        if self.v.on_state(s.time_usec as f64 * 1e-6, s.x) {
            let t = Instant::now();
            self.v.control_step();
            self.v.set_solve_time_us(t.elapsed().as_secs_f64() * 1e6);
        }
        let u = self.v.actuators();
        let f = self.plant_enc.encode(&plant_link::actuator_controls(
            s.time_usec,
            &u,
            self.v.armed(),
        ));
        let _ = self.plant.try_send_to(&f, self.plant_addr);
        self.lockstep.answered(s.time_usec, f, now);
        let tel = self
            .telemetry_clock
            .advance(now, Some(s.time_usec as f64 * 1e-6));
        self.publish(tel);
        self.flush_notes();
        self.send_streams(now);
    }

    /// Anchor our local frame at the plant's (once, disarmed): the lat/lon of its
    /// HIL_STATE_QUATERNION minus the local position of the estimate of the same instant.
    fn anchor_origin(&mut self) {
        if self.origin_from_plant || self.v.armed() {
            return;
        }
        let Some(m) = &self.ground_truth else { return };
        if self.last_state_usec != Some(m.time_usec) {
            return;
        }
        if let Some(x) = self.v.estimate() {
            let here = crate::core::geo::LocalOrigin(plant_link::hil_geo(m));
            let o = here.to_geo(&-nalgebra::Vector3::new(
                x[quad_model::ix::X],
                x[quad_model::ix::Y],
                x[quad_model::ix::Z],
            ));
            self.v.set_origin(o);
            self.origin_from_plant = true;
        }
    }

    /// The plant's STATUSTEXT (rejected or foreign frames, rotors cut) and NAMED_VALUE_FLOAT
    /// (`SIM_RTF`, the real-time factor) go on to the ground stations as they are.
    fn relay_from_plant(&mut self, msg: &MavMessage) {
        if let MavMessage::STATUSTEXT(m) = msg {
            tracing::warn!("{}", m.text.to_str().unwrap_or("plant: (unreadable text)"));
        }
        self.broadcast(msg);
    }

    // ---- ground stations -------------------------------------------------------------------

    fn on_gcs(&mut self, link: usize, buf: &[u8], from: SocketAddr) {
        let now = now_s(self.t0);
        self.sync_signing_clock();
        for inb in wire::parse_datagram_keyed(buf, self.signing.key()) {
            // Once signing is on, only what passes here reaches the vehicle (dropped: counted and
            // reported at most every few seconds per kind).
            let verdict = self
                .signing
                .check(inb.sysid, inb.compid, inb.msg_id, inb.signature);
            let Verdict::Accept { signed } = verdict else {
                continue;
            };
            self.links[link].heard(from, now);
            // Trusted: signed, or signing off. An allow-listed unsigned HEARTBEAT is not.
            let trusted = signed || !self.signing.on();
            self.on_inbound(link, inb, from, now, trusted);
        }
        self.signing_reports(now);
        self.flush_notes();
    }

    fn signing_reports(&mut self, now: f64) {
        for t in self.signing.reports(now) {
            tracing::warn!("{t}");
            self.text(Severity::Warning, &t);
        }
    }

    fn addressed_to_us(&self, m: &MavMessage) -> bool {
        let sys_ok = m
            .target_system_id()
            .map(|t| t == 0 || t == self.id.sysid)
            .unwrap_or(true);
        let comp_ok = m
            .target_component_id()
            .map(|t| t == 0 || t == self.id.compid)
            .unwrap_or(true);
        sys_ok && comp_ok
    }

    fn ack(&mut self, link: usize, peer: Peer, command: MavCmd, result: MavResult) {
        self.links[link].send(&MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            progress: 0,
            result_param2: 0,
            target_system: peer.sysid,
            target_component: peer.compid,
        }));
    }

    fn on_inbound(&mut self, link: usize, inb: Inbound, from: SocketAddr, now: f64, trusted: bool) {
        let peer = Peer {
            link,
            sysid: inb.sysid,
            compid: inb.compid,
        };
        let msg = match inb.msg {
            Ok(m) => m,
            Err(u) => return self.on_unparsed(link, peer, &u),
        };
        if !self.addressed_to_us(&msg) {
            return;
        }
        match &msg {
            MavMessage::HEARTBEAT(h) => {
                let gcs = h.mavtype == MavType::MAV_TYPE_GCS
                    || h.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID;
                // Only a trusted HEARTBEAT keeps the link alive or moves it.
                if !gcs || !trusted {
                    return;
                }
                match self.links[link].heard_heartbeat(from, now) {
                    Takeover::Peer | Takeover::Moved => {
                        if self.gcs_lost_reported {
                            self.gcs_lost_reported = false;
                            self.text(Severity::Info, "ground station link regained");
                        }
                    }
                    Takeover::RefusedNew => {
                        let (name, peer) = (self.links[link].name, self.links[link].remote);
                        self.text(
                            Severity::Warning,
                            &format!("{name} link: ignoring {from}, {peer} is talking"),
                        );
                    }
                    Takeover::Refused => {}
                }
            }
            MavMessage::SETUP_SIGNING(m) => self.on_setup_signing(m, trusted),
            MavMessage::COMMAND_LONG(m) => self.on_command(link, peer, &Cmd::from_long(m), now),
            MavMessage::COMMAND_INT(m) => self.on_command(link, peer, &Cmd::from_int(m), now),
            MavMessage::SET_MODE(m) => {
                let r = if m.base_mode.bits() & 1 == 1 {
                    command::set_px4_mode(
                        &mut self.v,
                        ((m.custom_mode >> 16) & 0xff) as u8,
                        (m.custom_mode >> 24) as u8,
                    )
                } else {
                    command::Reply {
                        result: MavResult::MAV_RESULT_DENIED,
                        follow: vec![],
                        text: Some(Notice::new(
                            Severity::Warning,
                            "SET_MODE: only PX4 custom modes",
                        )),
                    }
                };
                // SET_MODE is answered like a command with id 11 (as MAVSDK's ActionServer does).
                let f = self.links[link].enc.encode_raw_command_ack(
                    11,
                    r.result as u8,
                    (peer.sysid, peer.compid),
                );
                self.links[link].send_raw(&f);
                if let Some(n) = r.text {
                    self.reply_text(n.severity, &n.text);
                }
            }
            m if offboard::is_setpoint(m) => {
                if let Some(n) = self.offboard.on_message(&mut self.v, m, now) {
                    self.text(n.severity, &n.text);
                }
            }
            MavMessage::REQUEST_DATA_STREAM(m) => {
                self.links[link].rates.set_group(
                    m.req_stream_id as u8,
                    m.req_message_rate,
                    m.start_stop != 0,
                    now,
                );
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                // No MAVLink FTP here: NAK every request at once (error 4, UnknownCommand) so
                // clients that try FTP first (MAVProxy's parameter download) fall back quickly.
                let req = &f.payload;
                let mut payload = [0u8; 251];
                let seq = u16::from_le_bytes([req[0], req[1]]).wrapping_add(1);
                payload[0..2].copy_from_slice(&seq.to_le_bytes());
                payload[2] = req[2]; // session
                payload[3] = 129; // NAK
                payload[4] = 1; // size
                payload[5] = req[3]; // the request's opcode
                payload[12] = 4; // UnknownCommand
                self.links[link].send(&MavMessage::FILE_TRANSFER_PROTOCOL(
                    FILE_TRANSFER_PROTOCOL_DATA {
                        target_network: 0,
                        target_system: peer.sysid,
                        target_component: peer.compid,
                        payload,
                    },
                ));
            }
            MavMessage::PING(p) if p.target_system == 0 => {
                self.links[link].send(&MavMessage::PING(PING_DATA {
                    time_usec: p.time_usec,
                    seq: p.seq,
                    target_system: peer.sysid,
                    target_component: peer.compid,
                }));
            }
            _ => {
                let armed = self.v.armed();
                if let Some(outs) = param_protocol::on_message(&mut self.v.params, armed, &msg) {
                    self.param_out(link, outs);
                    return;
                }
                if let Some(outs) = self.mission.on_message(now, peer, &msg, &mut self.v) {
                    let set_current = matches!(msg, MavMessage::MISSION_SET_CURRENT(_));
                    self.mission_out(outs);
                    if set_current {
                        let s = self.snapshot();
                        if let Some(m) = telemetry::mission_current::encode(&s) {
                            self.links[link].send(&m);
                        }
                    }
                }
            }
        }
    }

    /// A frame our dialect could not parse (an enum value it does not know), refused in its
    /// microservice's terms when it is addressed to us.
    fn on_unparsed(&mut self, link: usize, peer: Peer, u: &Unparsed) {
        let Some((sys, comp)) = u.targets() else {
            return;
        };
        if !((sys == 0 || sys == self.id.sysid) && (comp == 0 || comp == self.id.compid)) {
            return;
        }
        match *u {
            Unparsed::Command { command, .. } => {
                let f = self.links[link].enc.encode_raw_command_ack(
                    command,
                    MavResult::MAV_RESULT_UNSUPPORTED as u8,
                    (peer.sysid, peer.compid),
                );
                self.links[link].send_raw(&f);
                self.reply_text(
                    Severity::Warning,
                    &format!("command {command} not supported (or a parameter has no valid value)"),
                );
            }
            Unparsed::ParamSet {
                param_id,
                param_type,
                ..
            } => {
                let outs = param_protocol::on_unknown_type(
                    &self.v.params,
                    &param_id,
                    param_type,
                    (peer.sysid, peer.compid),
                );
                self.param_out(link, outs);
            }
            _ => {
                if let Some(outs) = self.mission.on_unparsed(peer, u) {
                    self.mission_out(outs);
                }
            }
        }
    }

    fn param_out(&mut self, link: usize, outs: Vec<param_protocol::Out>) {
        for o in outs {
            match o {
                param_protocol::Out::Reply(m) => self.links[link].send(&m),
                param_protocol::Out::Text(n) => self.reply_text(n.severity, &n.text),
                param_protocol::Out::Changed => self.save_params(),
            }
        }
    }

    fn mission_out(&mut self, outs: Vec<mission_protocol::Out>) {
        for o in outs {
            match o {
                mission_protocol::Out::Send(p, m) => self.links[p.link].send(&m),
                mission_protocol::Out::AckRaw {
                    peer: p,
                    result,
                    mission_type,
                } => {
                    let f = self.links[p.link].enc.encode_raw_mission_ack(
                        result,
                        mission_type,
                        (p.sysid, p.compid),
                    );
                    self.links[p.link].send_raw(&f);
                }
                mission_protocol::Out::Text(n) => self.reply_text(n.severity, &n.text),
            }
        }
    }

    fn save_params(&mut self) {
        if let Some(f) = &self.params_file {
            if let Err(e) = self.v.params.save(f) {
                let t = e.to_string();
                self.text(Severity::Error, &t);
            }
        }
    }

    fn on_command(&mut self, link: usize, peer: Peer, c: &Cmd, now: f64) {
        let r = command::handle(&mut self.v, &mut self.links[link].rates, now, c);
        self.ack(link, peer, c.command, r.result);
        if let Some(n) = &r.text {
            self.reply_text(n.severity, &n.text);
        }
        let snap = self.snapshot();
        for f in r.follow {
            match f {
                Follow::AutopilotVersion => {
                    let caps = MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_INT
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MAVLINK2
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                        | MavProtocolCapability::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY;
                    let mut custom = [0u8; 8];
                    custom.copy_from_slice(b"mpcsitl\0");
                    self.links[link].send(&MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
                        capabilities: caps,
                        uid: 0x4d50_4353_0000_0000 | self.id.sysid as u64,
                        flight_sw_version: (1 << 24) | (15 << 16) | 0xff, // 1.15.0 release
                        middleware_sw_version: 0,
                        os_sw_version: 0,
                        board_version: 0,
                        vendor_id: 0,
                        product_id: 0,
                        flight_custom_version: custom,
                        middleware_custom_version: [0; 8],
                        os_custom_version: [0; 8],
                        uid2: [0; 18],
                    }));
                }
                Follow::Stream(242) if snap.home.is_none() => self.links[link].pending_home = true,
                Follow::Stream(id) => {
                    if let Some((_, s)) = telemetry::stream(id) {
                        if id == 251 {
                            for m in controller::encode_all(&snap) {
                                self.links[link].send(&m);
                            }
                        } else if let Some(m) = (s.encode)(&snap) {
                            self.links[link].send(&m);
                        }
                    }
                }
                Follow::MessageInterval(id) => {
                    let iv = self.links[link].rates.interval_us(id).unwrap_or(0);
                    self.links[link].send(&MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                        interval_us: iv,
                        message_id: id as u16,
                    }));
                }
                Follow::MissionCurrent => {
                    if let Some(m) = telemetry::mission_current::encode(&snap) {
                        self.links[link].send(&m);
                    }
                }
            }
        }
        self.flush_notes();
    }

    /// Heartbeats at 1 Hz on the telemetry clock (streams: `send_streams`).
    fn publish(&mut self, tel_s: f64) {
        if tel_s >= self.next_heartbeat_s {
            self.next_heartbeat_s = tel_s + 1.0;
            let snap = self.snapshot();
            if let Some(hb) = heartbeat::encode(&snap) {
                self.broadcast(&hb);
                let f = self.plant_enc.encode(&hb);
                let _ = self.plant.try_send_to(&f, self.plant_addr);
            }
        }
    }

    // ---- wall-clock tick -----------------------------------------------------------------------

    fn on_tick(&mut self) {
        let now = now_s(self.t0);
        self.sync_signing_clock();
        let tel = self.telemetry_clock.advance(now, None);
        self.publish(tel);
        // Lockstep: our answer may have been lost; the plant re-sends its state too.
        if let Some(f) = self.lockstep.resend_due(now) {
            let _ = self.plant.try_send_to(f, self.plant_addr);
        }
        // Plant watchdog.
        if let Some(t) = self.last_plant_s {
            let timeout = self.v.params.get("COM_PLANT_LOSS_T");
            if now - t > timeout && self.v.prearm().plant_link_alive {
                self.v.set_plant_alive(false);
            }
        }
        // Ground-station watchdog (any link).
        let last_gcs = self
            .links
            .iter()
            .filter_map(|l| l.last_heartbeat_s)
            .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
        if let Some(t) = last_gcs {
            if now - t > self.v.params.get("COM_DL_LOSS_T") && !self.gcs_lost_reported {
                self.gcs_lost_reported = true;
                self.v.gcs_lost();
            }
        }
        // Refusals not reported yet (the rate limit held them back).
        self.signing_reports(now);
        // Mission protocol timeouts.
        let outs = self.mission.on_tick(now);
        self.mission_out(outs);
        self.send_streams(now);
        self.flush_notes();
        let _ = char_array::<1>; // keep the helper in scope for encoders
    }

    /// Send every stream that is due (checked on the wall tick and after every plant state).
    fn send_streams(&mut self, now: f64) {
        let snap = self.snapshot();
        let vehicle_s = self.v.now_s();
        for l in &mut self.links {
            if l.pending_home {
                // Requested before home was known: send it as soon as it is.
                if let Some(m) = telemetry::home_position::encode(&snap) {
                    l.send(&m);
                    l.pending_home = false;
                }
            }
            for i in l.rates.due(now, vehicle_s) {
                let s = &STREAMS[i];
                if s.id == 251 {
                    for m in controller::encode_all(&snap) {
                        l.send(&m);
                    }
                } else if let Some(m) = (s.encode)(&snap) {
                    l.send(&m);
                }
            }
        }
    }
}
