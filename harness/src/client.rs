// Frame 6 (GLOBAL_RELATIVE_ALT_INT) is deprecated in the XML but is what MAVSDK 3 uploads.
#![allow(deprecated)]

//! A small async MAVLink ground station for tests and the demo: sysid 245 / compid 190 like
//! MAVSDK, 1 Hz heartbeats, commands resent every 0.5 s up to 4 times, the mission and parameter
//! microservices, and waits measured on vehicle time (ATTITUDE_QUATERNION.time_boot_ms).

use mavlink::dialects::common::*;
use mavlink::{MavHeader, MavlinkReader, Message};
use num_traits::FromPrimitive;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::net::UdpSocket;
use tokio::sync::broadcast;

/// Our identity (MAVSDK's defaults).
pub const GCS_SYSID: u8 = 245;
/// Our component id.
pub const GCS_COMPID: u8 = 190;

/// Client errors.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// No answer in time.
    #[error("timeout waiting for {0}")]
    Timeout(String),
    /// The vehicle refused.
    #[error("refused: {0}")]
    Refused(String),
    /// Socket error.
    #[error("socket: {0}")]
    Io(#[from] std::io::Error),
}

/// A received message.
#[derive(Clone, Debug)]
pub struct Rx {
    /// Sender system.
    pub sysid: u8,
    /// Sender component.
    pub compid: u8,
    /// The message.
    pub msg: MavMessage,
}

/// A mission item as on the wire (MISSION_ITEM_INT fields).
#[derive(Clone, Copy, Debug)]
pub struct Item {
    /// Seq.
    pub seq: u16,
    /// MAV_FRAME.
    pub frame: MavFrame,
    /// MAV_CMD.
    pub command: MavCmd,
    /// Current flag.
    pub current: u8,
    /// Autocontinue.
    pub autocontinue: u8,
    /// param1..4.
    pub params: [f32; 4],
    /// Lat 1e7.
    pub x: i32,
    /// Lon 1e7.
    pub y: i32,
    /// Alt.
    pub z: f32,
}

impl PartialEq for Item {
    /// Bitwise on floats: NaN == NaN (byte-exact round trips).
    fn eq(&self, o: &Self) -> bool {
        self.seq == o.seq
            && self.frame == o.frame
            && self.command == o.command
            && self.current == o.current
            && self.autocontinue == o.autocontinue
            && self
                .params
                .iter()
                .zip(&o.params)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            && self.x == o.x
            && self.y == o.y
            && self.z.to_bits() == o.z.to_bits()
    }
}

impl Item {
    /// NAV_WAYPOINT in frame 6 (relative altitude), like MAVSDK 3.
    pub fn waypoint(
        seq: u16,
        lat_deg: f64,
        lon_deg: f64,
        rel_alt_m: f32,
        hold_s: f32,
        radius_m: f32,
    ) -> Self {
        Self {
            seq,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            current: (seq == 0) as u8,
            autocontinue: 1,
            params: [hold_s, radius_m, 0.0, f32::NAN],
            x: (lat_deg * 1e7).round() as i32,
            y: (lon_deg * 1e7).round() as i32,
            z: rel_alt_m,
        }
    }

    /// A command without position (frame MISSION), e.g. DO_CHANGE_SPEED, NAV_RETURN_TO_LAUNCH.
    pub fn command(seq: u16, command: MavCmd, params: [f32; 4]) -> Self {
        Self {
            seq,
            frame: MavFrame::MAV_FRAME_MISSION,
            command,
            current: (seq == 0) as u8,
            autocontinue: 1,
            params,
            x: 0,
            y: 0,
            z: 0.0,
        }
    }

    fn to_msg(self, target: u8) -> MavMessage {
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            param1: self.params[0],
            param2: self.params[1],
            param3: self.params[2],
            param4: self.params[3],
            x: self.x,
            y: self.y,
            z: self.z,
            seq: self.seq,
            command: self.command,
            target_system: target,
            target_component: 1,
            frame: self.frame,
            current: self.current,
            autocontinue: self.autocontinue,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        })
    }

    fn from_msg(m: &MISSION_ITEM_INT_DATA) -> Self {
        Self {
            seq: m.seq,
            frame: m.frame,
            command: m.command,
            current: m.current,
            autocontinue: m.autocontinue,
            params: [m.param1, m.param2, m.param3, m.param4],
            x: m.x,
            y: m.y,
            z: m.z,
        }
    }
}

struct Shared {
    latest: HashMap<u32, MavMessage>,
    seq: u8,
    texts: Vec<String>,
    reached: Vec<u16>,
}

/// The client.
pub struct Client {
    sock: Arc<UdpSocket>,
    /// Where the vehicle's link is (we send there).
    pub remote: SocketAddr,
    /// The vehicle's system id.
    pub target: u8,
    shared: Arc<Mutex<Shared>>,
    tx: broadcast::Sender<Rx>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
}

impl Drop for Client {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

fn parse(buf: &[u8]) -> Vec<Rx> {
    let mut out = vec![];
    let mut r = MavlinkReader::new(buf);
    for _ in 0..64 {
        match r.read_any_raw_message::<MavMessage>() {
            Ok(raw) => {
                if let Ok(msg) = MavMessage::parse(raw.version(), raw.message_id(), raw.payload()) {
                    out.push(Rx {
                        sysid: raw.system_id() as u8,
                        compid: raw.component_id(),
                        msg,
                    });
                }
            }
            Err(mavlink::error::MessageReadError::Io(_)) => break,
            Err(_) => continue,
        }
    }
    out
}

/// Fixed-size text.
pub fn name16(s: &str) -> mavlink::types::CharArray<16> {
    let mut b = [0u8; 16];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    mavlink::types::CharArray::new(b)
}

/// Text of a fixed-size field.
pub fn text_of<const N: usize>(a: &mavlink::types::CharArray<N>) -> String {
    let b: &[u8; N] = a;
    let end = b.iter().position(|&c| c == 0).unwrap_or(N);
    String::from_utf8_lossy(&b[..end]).into_owned()
}

impl Client {
    /// A client on a bound socket, talking to `remote` (the vehicle's link address).
    pub fn new(sock: UdpSocket, remote: SocketAddr, target: u8) -> Self {
        let sock = Arc::new(sock);
        let shared = Arc::new(Mutex::new(Shared {
            latest: HashMap::new(),
            seq: 0,
            texts: vec![],
            reached: vec![],
        }));
        let (tx, _) = broadcast::channel(8192);
        let mut c = Self {
            sock,
            remote,
            target,
            shared,
            tx,
            tasks: vec![],
        };
        // Receiver.
        let (s, sh, tx) = (c.sock.clone(), c.shared.clone(), c.tx.clone());
        c.tasks.push(tokio::spawn(async move {
            let mut buf = vec![0u8; 4096];
            while let Ok((n, _)) = s.recv_from(&mut buf).await {
                for rx in parse(&buf[..n]) {
                    {
                        let mut g = sh.lock().unwrap_or_else(|e| e.into_inner());
                        if let MavMessage::STATUSTEXT(t) = &rx.msg {
                            g.texts.push(text_of(&t.text));
                        }
                        if let MavMessage::MISSION_ITEM_REACHED(r) = &rx.msg {
                            g.reached.push(r.seq);
                        }
                        g.latest.insert(rx.msg.message_id(), rx.msg.clone());
                    }
                    let _ = tx.send(rx);
                }
            }
        }));
        // Heartbeats, 1 Hz.
        let (s, sh, remote) = (c.sock.clone(), c.shared.clone(), c.remote);
        c.tasks.push(tokio::spawn(async move {
            let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_GCS,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_UNINIT,
                mavlink_version: 3,
            });
            loop {
                let f = encode(&sh, &hb);
                let _ = s.send_to(&f, remote).await;
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
        }));
        c
    }

    /// Stop sending heartbeats (to test the link-loss failsafe).
    pub fn stop_heartbeats(&mut self) {
        if self.tasks.len() > 1 {
            self.tasks.remove(1).abort();
        }
    }

    /// Subscribe to every received message from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<Rx> {
        self.tx.subscribe()
    }

    /// Send a message.
    pub async fn send(&self, msg: &MavMessage) -> Result<(), ClientError> {
        let f = encode(&self.shared, msg);
        self.sock.send_to(&f, self.remote).await?;
        Ok(())
    }

    /// Send raw bytes (fuzzing).
    pub async fn send_raw(&self, bytes: &[u8]) -> Result<(), ClientError> {
        self.sock.send_to(bytes, self.remote).await?;
        Ok(())
    }

    /// The latest message with this id.
    pub fn latest(&self, msg_id: u32) -> Option<MavMessage> {
        self.shared
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .latest
            .get(&msg_id)
            .cloned()
    }

    /// Every STATUSTEXT so far.
    pub fn texts(&self) -> Vec<String> {
        self.shared
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .texts
            .clone()
    }

    /// Every MISSION_ITEM_REACHED seq so far, in order.
    pub fn reached(&self) -> Vec<u16> {
        self.shared
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .reached
            .clone()
    }

    /// Wait (wall clock) for a message matching `f`, received after `rx` subscribed.
    pub async fn wait_on<T>(
        rx: &mut broadcast::Receiver<Rx>,
        timeout: Duration,
        what: &str,
        mut f: impl FnMut(&Rx) -> Option<T>,
    ) -> Result<T, ClientError> {
        let res = tokio::time::timeout(timeout, async {
            loop {
                match rx.recv().await {
                    Ok(m) => {
                        if let Some(t) = f(&m) {
                            return Some(t);
                        }
                    }
                    Err(broadcast::error::RecvError::Lagged(_)) => continue,
                    Err(broadcast::error::RecvError::Closed) => return None,
                }
            }
        })
        .await;
        res.ok()
            .flatten()
            .ok_or_else(|| ClientError::Timeout(what.into()))
    }

    /// Wait for a message matching `f` (from now on).
    pub async fn wait_for<T>(
        &self,
        timeout: Duration,
        what: &str,
        f: impl FnMut(&Rx) -> Option<T>,
    ) -> Result<T, ClientError> {
        let mut rx = self.subscribe();
        Self::wait_on(&mut rx, timeout, what, f).await
    }

    /// The first vehicle HEARTBEAT from compid 1.
    pub async fn wait_heartbeat(&self, timeout: Duration) -> Result<HEARTBEAT_DATA, ClientError> {
        if let Some(MavMessage::HEARTBEAT(h)) = self.latest(0) {
            return Ok(h);
        }
        let t = self.target;
        self.wait_for(timeout, "HEARTBEAT", |r| match &r.msg {
            MavMessage::HEARTBEAT(h) if r.sysid == t && r.compid == 1 => Some(h.clone()),
            _ => None,
        })
        .await
    }

    /// Vehicle time from the latest ATTITUDE_QUATERNION, s.
    pub fn vehicle_time_s(&self) -> Option<f64> {
        match self.latest(31) {
            Some(MavMessage::ATTITUDE_QUATERNION(a)) => Some(a.time_boot_ms as f64 * 1e-3),
            _ => None,
        }
    }

    /// Wait until `pred` holds on the latest telemetry, checking on every message; gives up after
    /// `vehicle_s` of vehicle time (or `wall` of wall time as a safety net).
    pub async fn wait_until(
        &self,
        vehicle_s: f64,
        wall: Duration,
        what: &str,
        mut pred: impl FnMut(&Client) -> bool,
    ) -> Result<(), ClientError> {
        let mut rx = self.subscribe();
        let start = self.vehicle_time_s();
        let deadline = tokio::time::Instant::now() + wall;
        loop {
            if pred(self) {
                return Ok(());
            }
            if let (Some(s), Some(n)) = (start, self.vehicle_time_s()) {
                if n - s > vehicle_s {
                    return Err(ClientError::Timeout(format!(
                        "{what} (after {vehicle_s} s vehicle time)"
                    )));
                }
            }
            match tokio::time::timeout_at(deadline, rx.recv()).await {
                Err(_) => return Err(ClientError::Timeout(format!("{what} (wall clock)"))),
                Ok(Err(broadcast::error::RecvError::Closed)) => {
                    return Err(ClientError::Timeout(what.into()))
                }
                Ok(_) => {}
            }
        }
    }

    /// Wait until the latest SYS_STATUS reports the pre-arm checks healthy
    /// (`MAV_SYS_STATUS_PREARM_CHECK`), as MAVSDK's `health_all_ok` does before a script arms:
    /// in real time the controller's start-up build takes wall seconds in which arming is refused.
    pub async fn wait_armable(&self, vehicle_s: f64, wall: Duration) -> Result<(), ClientError> {
        self.wait_until(vehicle_s, wall, "armable (SYS_STATUS PREARM_CHECK)", |c| {
            matches!(c.latest(<SYS_STATUS_DATA as mavlink::MessageData>::ID), Some(MavMessage::SYS_STATUS(s))
                if s.onboard_control_sensors_health.contains(MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK))
        })
        .await
    }

    /// Armed, per the latest HEARTBEAT.
    pub fn armed(&self) -> bool {
        matches!(self.latest(0), Some(MavMessage::HEARTBEAT(h)) if h.base_mode.bits() & 128 != 0)
    }

    /// PX4 (main, sub) mode per the latest HEARTBEAT.
    pub fn px4_mode(&self) -> Option<(u8, u8)> {
        match self.latest(0) {
            Some(MavMessage::HEARTBEAT(h)) => Some((
                ((h.custom_mode >> 16) & 0xff) as u8,
                (h.custom_mode >> 24) as u8,
            )),
            _ => None,
        }
    }

    /// Relative altitude from GLOBAL_POSITION_INT, m.
    pub fn relative_alt_m(&self) -> Option<f64> {
        match self.latest(33) {
            Some(MavMessage::GLOBAL_POSITION_INT(g)) => Some(g.relative_alt as f64 * 1e-3),
            _ => None,
        }
    }

    /// HOME_POSITION (requesting it if not yet seen). The vehicle refuses the request
    /// (TEMPORARILY_REJECTED) until it has a position, so ask again, as MAVSDK does, for up to 15 s.
    pub async fn home(&self) -> Result<HOME_POSITION_DATA, ClientError> {
        for _ in 0..30 {
            if let Some(MavMessage::HOME_POSITION(h)) = self.latest(242) {
                return Ok(h);
            }
            let mut rx = self.subscribe();
            let _ = self
                .command_long(
                    MavCmd::MAV_CMD_REQUEST_MESSAGE,
                    [242.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                )
                .await?;
            let got =
                Self::wait_on(
                    &mut rx,
                    Duration::from_millis(500),
                    "HOME_POSITION",
                    |r| match &r.msg {
                        MavMessage::HOME_POSITION(h) => Some(h.clone()),
                        _ => None,
                    },
                )
                .await;
            if let Ok(h) = got {
                return Ok(h);
            }
        }
        Err(ClientError::Timeout("HOME_POSITION".into()))
    }

    /// COMMAND_LONG, resent every 0.5 s up to 4 sends (as MAVSDK); the ACK result.
    pub async fn command_long(
        &self,
        command: MavCmd,
        p: [f32; 7],
    ) -> Result<MavResult, ClientError> {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: self.target,
            target_component: 1,
            confirmation: 0,
        });
        self.command_msg(command, &msg).await
    }

    /// COMMAND_INT with the same retries.
    #[allow(clippy::too_many_arguments)]
    pub async fn command_int(
        &self,
        command: MavCmd,
        frame: MavFrame,
        p: [f32; 4],
        x: i32,
        y: i32,
        z: f32,
    ) -> Result<MavResult, ClientError> {
        let msg = MavMessage::COMMAND_INT(COMMAND_INT_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            x,
            y,
            z,
            command,
            target_system: self.target,
            target_component: 1,
            frame,
            current: 0,
            autocontinue: 0,
        });
        self.command_msg(command, &msg).await
    }

    async fn command_msg(
        &self,
        command: MavCmd,
        msg: &MavMessage,
    ) -> Result<MavResult, ClientError> {
        let mut rx = self.subscribe();
        for _ in 0..4 {
            self.send(msg).await?;
            let r = Self::wait_on(
                &mut rx,
                Duration::from_millis(500),
                "COMMAND_ACK",
                |r| match &r.msg {
                    MavMessage::COMMAND_ACK(a) if a.command == command && r.compid == 1 => {
                        Some(a.result)
                    }
                    _ => None,
                },
            )
            .await;
            if let Ok(res) = r {
                return Ok(res);
            }
        }
        Err(ClientError::Timeout(format!("COMMAND_ACK for {command:?}")))
    }

    /// Command that must be ACCEPTED.
    pub async fn command_ok(&self, command: MavCmd, p: [f32; 7]) -> Result<(), ClientError> {
        match self.command_long(command, p).await? {
            MavResult::MAV_RESULT_ACCEPTED => Ok(()),
            r => Err(ClientError::Refused(format!("{command:?}: {r:?}"))),
        }
    }

    /// Arm.
    pub async fn arm(&self) -> Result<(), ClientError> {
        self.command_ok(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )
        .await
    }

    /// Take off to MIS_TAKEOFF_ALT (all params NaN, as MAVSDK's PX4 path).
    pub async fn takeoff(&self) -> Result<(), ClientError> {
        self.command_ok(MavCmd::MAV_CMD_NAV_TAKEOFF, [f32::NAN; 7])
            .await
    }

    /// DO_SET_MODE with a PX4 mode (AUTO = 4, sub: 3 hold, 4 mission, 5 RTL, 6 land).
    pub async fn set_mode(&self, main: u8, sub: u8) -> Result<(), ClientError> {
        let base = 1.0 + if self.armed() { 128.0 } else { 0.0 };
        self.command_ok(
            MavCmd::MAV_CMD_DO_SET_MODE,
            [
                base,
                main as f32,
                sub as f32,
                f32::NAN,
                f32::NAN,
                f32::NAN,
                f32::NAN,
            ],
        )
        .await
    }

    /// MAVSDK's start_mission: DO_SET_MODE 4/4.
    pub async fn start_mission(&self) -> Result<(), ClientError> {
        self.set_mode(4, 4).await
    }

    /// Upload a mission; Ok on MISSION_ACK ACCEPTED, else the ACK type.
    pub async fn upload_mission(
        &self,
        items: &[Item],
    ) -> Result<Result<(), MavMissionResult>, ClientError> {
        let mut rx = self.subscribe();
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: self.target,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        });
        self.send(&count).await?;
        let mut retries = 0;
        loop {
            let r = Self::wait_on(
                &mut rx,
                Duration::from_millis(500),
                "MISSION_REQUEST_INT/ACK",
                |r| match &r.msg {
                    MavMessage::MISSION_REQUEST_INT(q) => Some(Ok(q.seq)),
                    MavMessage::MISSION_ACK(a) => Some(Err(a.mavtype)),
                    _ => None,
                },
            )
            .await;
            match r {
                Ok(Ok(seq)) => match items.get(seq as usize) {
                    Some(it) => self.send(&it.to_msg(self.target)).await?,
                    None => {
                        return Err(ClientError::Refused(format!(
                            "vehicle asked for item {seq}"
                        )))
                    }
                },
                Ok(Err(MavMissionResult::MAV_MISSION_ACCEPTED)) => return Ok(Ok(())),
                Ok(Err(e)) => return Ok(Err(e)),
                Err(_) => {
                    retries += 1;
                    if retries > 5 {
                        return Err(ClientError::Timeout("mission upload".into()));
                    }
                    self.send(&count).await?;
                }
            }
        }
    }

    /// Download the mission.
    pub async fn download_mission(&self) -> Result<Vec<Item>, ClientError> {
        let mut rx = self.subscribe();
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.target,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        self.send(&list).await?;
        let n = Self::wait_on(
            &mut rx,
            Duration::from_secs(2),
            "MISSION_COUNT",
            |r| match &r.msg {
                MavMessage::MISSION_COUNT(c) => Some(c.count),
                _ => None,
            },
        )
        .await?;
        let mut items = vec![];
        for seq in 0..n {
            let req = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: self.target,
                target_component: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            });
            self.send(&req).await?;
            let it = Self::wait_on(
                &mut rx,
                Duration::from_secs(2),
                "MISSION_ITEM_INT",
                |r| match &r.msg {
                    MavMessage::MISSION_ITEM_INT(m) if m.seq == seq => Some(Item::from_msg(m)),
                    _ => None,
                },
            )
            .await?;
            items.push(it);
        }
        if n > 0 {
            self.send(&MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: self.target,
                target_component: 1,
                mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                opaque_id: 0,
            }))
            .await?;
        }
        Ok(items)
    }

    /// PARAM_SET; the PARAM_VALUE echo (value, type).
    pub async fn param_set(
        &self,
        name: &str,
        value: f32,
        ty: MavParamType,
    ) -> Result<(f32, MavParamType), ClientError> {
        let mut rx = self.subscribe();
        let m = MavMessage::PARAM_SET(PARAM_SET_DATA {
            param_value: value,
            target_system: self.target,
            target_component: 1,
            param_id: name16(name),
            param_type: ty,
        });
        for _ in 0..3 {
            self.send(&m).await?;
            let r = Self::wait_on(
                &mut rx,
                Duration::from_millis(700),
                "PARAM_VALUE",
                |r| match &r.msg {
                    MavMessage::PARAM_VALUE(p) if text_of(&p.param_id) == name => {
                        Some((p.param_value, p.param_type))
                    }
                    _ => None,
                },
            )
            .await;
            if let Ok(v) = r {
                return Ok(v);
            }
        }
        Err(ClientError::Timeout(format!("PARAM_VALUE {name}")))
    }

    /// PARAM_REQUEST_READ by name.
    pub async fn param_get(&self, name: &str) -> Result<(f32, MavParamType), ClientError> {
        let mut rx = self.subscribe();
        let m = MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: self.target,
            target_component: 1,
            param_id: name16(name),
        });
        self.send(&m).await?;
        Self::wait_on(
            &mut rx,
            Duration::from_secs(2),
            "PARAM_VALUE",
            |r| match &r.msg {
                MavMessage::PARAM_VALUE(p) if text_of(&p.param_id) == name => {
                    Some((p.param_value, p.param_type))
                }
                _ => None,
            },
        )
        .await
    }

    /// PARAM_REQUEST_LIST: every PARAM_VALUE (name -> (value, type)), checking param_count.
    pub async fn param_list(&self) -> Result<HashMap<String, (f32, MavParamType)>, ClientError> {
        let mut rx = self.subscribe();
        self.send(&MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: self.target,
            target_component: 1,
        }))
        .await?;
        let mut out = HashMap::new();
        let mut total = None;
        while total.map(|t| out.len() < t).unwrap_or(true) {
            let (n, v, ty, count) = Self::wait_on(
                &mut rx,
                Duration::from_secs(2),
                "PARAM_VALUE (list)",
                |r| match &r.msg {
                    MavMessage::PARAM_VALUE(p) => Some((
                        text_of(&p.param_id),
                        p.param_value,
                        p.param_type,
                        p.param_count,
                    )),
                    _ => None,
                },
            )
            .await?;
            total = Some(count as usize);
            out.insert(n, (v, ty));
        }
        Ok(out)
    }
}

fn encode(sh: &Arc<Mutex<Shared>>, msg: &MavMessage) -> Vec<u8> {
    let seq = {
        let mut g = sh.lock().unwrap_or_else(|e| e.into_inner());
        g.seq = g.seq.wrapping_add(1);
        g.seq
    };
    let mut buf = vec![];
    let _ = mavlink::write_v2_msg(
        &mut buf,
        MavHeader {
            system_id: GCS_SYSID as u32,
            component_id: GCS_COMPID,
            sequence: seq,
        },
        msg,
    );
    buf
}

/// A MAV_RESULT from its number (for raw ACK checks).
pub fn mav_result(v: u8) -> Option<MavResult> {
    MavResult::from_u8(v)
}
