//! Commands (COMMAND_LONG, COMMAND_INT, and SET_MODE answered like a command): one handler per
//! command, each answered at once with exactly one COMMAND_ACK (never later, so a late ACK can
//! never be taken by MAVSDK for a resend of the same command id). Handlers are idempotent: a
//! resend of a command that already took effect is accepted again without doing it twice
//! (arming an armed vehicle, a takeoff already climbing, the mode we are in).

use crate::core::commander::{Denied, NavMode};
use crate::core::notice::{Notice, Severity};
use crate::core::vehicle::{Request, Vehicle};
use crate::io::autopilot_version;
use crate::io::telemetry::{self, RateTable, Snapshot};
use mavlink::dialects::common::*;

/// A command as received, normalised over COMMAND_LONG / COMMAND_INT.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cmd {
    /// The command.
    pub command: MavCmd,
    /// param1..4.
    pub p: [f32; 4],
    /// COMMAND_LONG param5..7 as floats, or COMMAND_INT x, y (1e-7 deg) and z.
    pub pos: Pos,
}

/// The position part of a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pos {
    /// COMMAND_LONG param5..7.
    Long([f32; 3]),
    /// COMMAND_INT frame, x, y, z.
    Int(MavFrame, i32, i32, f32),
}

impl Cmd {
    /// From COMMAND_LONG.
    pub fn from_long(m: &COMMAND_LONG_DATA) -> Self {
        Self {
            command: m.command,
            p: [m.param1, m.param2, m.param3, m.param4],
            pos: Pos::Long([m.param5, m.param6, m.param7]),
        }
    }
    /// From COMMAND_INT.
    pub fn from_int(m: &COMMAND_INT_DATA) -> Self {
        Self {
            command: m.command,
            p: [m.param1, m.param2, m.param3, m.param4],
            pos: Pos::Int(m.frame, m.x, m.y, m.z),
        }
    }
    fn p5_7(&self) -> [f32; 3] {
        match self.pos {
            Pos::Long(p) => p,
            Pos::Int(_, x, y, z) => [x as f32, y as f32, z],
        }
    }
}

/// Something to send after the ACK.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Follow {
    /// A stream's message, once, now.
    Stream(u32),
    /// AUTOPILOT_VERSION.
    AutopilotVersion,
    /// MESSAGE_INTERVAL for a message id.
    MessageInterval(u32),
    /// MISSION_CURRENT now.
    MissionCurrent,
}

impl Follow {
    /// The follow-up's messages: from the snapshot `s`, the link's `rates`, for vehicle `sysid`.
    pub fn messages(self, s: &Snapshot, rates: &RateTable, sysid: u8) -> Vec<MavMessage> {
        let mut out = vec![];
        let mut send = |m: &MavMessage| out.push(m.clone());
        match self {
            Follow::AutopilotVersion => send(&autopilot_version::encode(sysid)),
            Follow::Stream(id) => {
                if let Some((_, stream)) = telemetry::stream(id) {
                    stream.emit(s, send);
                }
            }
            Follow::MessageInterval(id) => {
                let iv = rates.interval_us(id).unwrap_or(0);
                send(&MavMessage::MESSAGE_INTERVAL(MESSAGE_INTERVAL_DATA {
                    interval_us: iv,
                    message_id: id as u16,
                }))
            }
            Follow::MissionCurrent => {
                if let Some(m) = telemetry::mission_current::encode(s) {
                    send(&m);
                }
            }
        }
        out
    }
}

/// The answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Reply {
    /// COMMAND_ACK result.
    pub result: MavResult,
    /// Messages to send after the ACK.
    pub follow: Vec<Follow>,
    /// STATUSTEXT (severity, text).
    pub text: Option<Notice>,
}

/// The text for a COMMAND_LONG / COMMAND_INT whose command id (or a parameter's enum value) our
/// dialect does not know: the ACK says UNSUPPORTED.
pub fn unsupported(command: u16) -> Notice {
    Notice::new(
        Severity::Warning,
        format!("command {command} not supported (or a parameter has no valid value)"),
    )
}

fn ok() -> Reply {
    Reply {
        result: MavResult::MAV_RESULT_ACCEPTED,
        follow: vec![],
        text: None,
    }
}

fn refuse(result: MavResult, why: impl Into<String>) -> Reply {
    Reply {
        result,
        follow: vec![],
        text: Some(Notice::new(Severity::Warning, why)),
    }
}

fn from_request(v: &mut Vehicle, r: Request) -> Reply {
    match v.request(r) {
        Ok(()) => ok(),
        // PX4 answers a mode its checks cannot run now (no offboard stream) as temporary.
        Err(e @ (Denied::NoOffboardSignal(_) | Denied::NoManualControl(_))) => {
            refuse(MavResult::MAV_RESULT_TEMPORARILY_REJECTED, e.to_string())
        }
        Err(e) => refuse(MavResult::MAV_RESULT_DENIED, e.to_string()),
    }
}

fn finite(v: f32) -> Option<f64> {
    v.is_finite().then_some(v as f64)
}

/// Handle a command; `rates` is the rate table of the link it came on.
pub fn handle(v: &mut Vehicle, rates: &mut RateTable, c: &Cmd) -> Reply {
    use MavCmd::*;
    match c.command {
        MAV_CMD_COMPONENT_ARM_DISARM => arm_disarm(v, c),
        MAV_CMD_NAV_TAKEOFF => takeoff(v, c),
        MAV_CMD_NAV_LAND => from_request(v, Request::SetMode(NavMode::Land)),
        MAV_CMD_NAV_RETURN_TO_LAUNCH => from_request(v, Request::SetMode(NavMode::Rtl)),
        MAV_CMD_NAV_LOITER_UNLIM => from_request(v, Request::SetMode(NavMode::Hold)),
        MAV_CMD_DO_SET_MODE => do_set_mode(v, c),
        MAV_CMD_MISSION_START => mission_start(v, c),
        MAV_CMD_DO_CHANGE_SPEED => change_speed(v, c),
        MAV_CMD_DO_REPOSITION => reposition(v, c),
        MAV_CMD_DO_ORBIT => orbit(v, c),
        MAV_CMD_REQUEST_MESSAGE => request_message(v, c),
        MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES => Reply {
            follow: vec![Follow::AutopilotVersion],
            ..ok()
        },
        MAV_CMD_SET_MESSAGE_INTERVAL => set_message_interval(rates, c),
        MAV_CMD_INJECT_FAILURE => crate::io::inject_failure::handle(v, c),
        MAV_CMD_PREFLIGHT_CALIBRATION => crate::io::calibration::handle(v, c),
        MAV_CMD_GET_MESSAGE_INTERVAL => match finite(c.p[0]) {
            Some(id) if (0.0..65536.0).contains(&id) => Reply {
                follow: vec![Follow::MessageInterval(id as u32)],
                ..ok()
            },
            _ => refuse(
                MavResult::MAV_RESULT_DENIED,
                "GET_MESSAGE_INTERVAL: bad message id",
            ),
        },
        other => refuse(
            MavResult::MAV_RESULT_UNSUPPORTED,
            format!("command {} ({other:?}) not supported", other as u16),
        ),
    }
}

fn arm_disarm(v: &mut Vehicle, c: &Cmd) -> Reply {
    let force = c.p[1] == 21196.0;
    match c.p[0] {
        1.0 => from_request(v, Request::Arm),
        0.0 => from_request(v, Request::Disarm { force }),
        x => refuse(
            MavResult::MAV_RESULT_DENIED,
            format!("ARM_DISARM: param1 {x} is neither 0 nor 1"),
        ),
    }
}

/// NAV_TAKEOFF. param7 is an AMSL altitude (PX4); a value below home + 0.5 m that is a plausible
/// height is taken as relative (what generic clients send). NaN: `MIS_TAKEOFF_ALT`.
fn takeoff(v: &mut Vehicle, c: &Cmd) -> Reply {
    let alt = finite(c.p5_7()[2]);
    let home_amsl = v.home().map(|h| h.geo.alt_amsl_m);
    let max_alt = v.params.config().mission.max_alt_m;
    let rel = match (alt, home_amsl) {
        (None, _) => None,
        (Some(a), Some(h)) if a > h + 0.5 && a - h <= max_alt => Some(a - h),
        (Some(a), _) if (0.5..=max_alt).contains(&a) => Some(a),
        (Some(a), _) => {
            return refuse(
                MavResult::MAV_RESULT_DENIED,
                format!("takeoff altitude {a} m out of range"),
            )
        }
    };
    from_request(v, Request::Takeoff { rel_alt_m: rel })
}

/// DO_SET_MODE with PX4 custom modes: p1 base mode (CUSTOM_MODE_ENABLED), p2 main, p3 sub.
fn do_set_mode(v: &mut Vehicle, c: &Cmd) -> Reply {
    let base = c.p[0];
    if !base.is_finite() || (base as u32) & 1 == 0 {
        return refuse(
            MavResult::MAV_RESULT_DENIED,
            "DO_SET_MODE: only PX4 custom modes (base mode bit 1) are supported",
        );
    }
    let (main, sub) = (c.p[1], c.p[2]);
    if !main.is_finite() || !(0.0..256.0).contains(&main) {
        return refuse(MavResult::MAV_RESULT_DENIED, "DO_SET_MODE: bad main mode");
    }
    let sub = if sub.is_finite() && (0.0..256.0).contains(&sub) {
        sub as u8
    } else {
        0
    };
    set_px4_mode(v, main as u8, sub)
}

/// A PX4 (main, sub) mode request, shared by DO_SET_MODE and SET_MODE.
pub fn set_px4_mode(v: &mut Vehicle, main: u8, sub: u8) -> Reply {
    match NavMode::from_px4(main, sub) {
        Some(NavMode::Mission) => from_request(v, Request::MissionStart { first: None }),
        Some(m) => from_request(v, Request::SetMode(m)),
        None => refuse(
            MavResult::MAV_RESULT_DENIED,
            format!(
                "mode {main}/{sub} not supported (hold, mission, RTL, land, takeoff, offboard, position, altitude, orbit, follow target)"
            ),
        ),
    }
}

fn mission_start(v: &mut Vehicle, c: &Cmd) -> Reply {
    let first = finite(c.p[0])
        .filter(|f| *f >= 0.0 && *f < 65535.0)
        .map(|f| f as u16);
    let mut r = from_request(v, Request::MissionStart { first });
    r.follow.push(Follow::MissionCurrent);
    r
}

fn change_speed(v: &mut Vehicle, c: &Cmd) -> Reply {
    match finite(c.p[1]) {
        Some(s) if s < 0.0 => from_request(v, Request::ChangeSpeed { speed_m_s: None }),
        Some(s) if s > 0.0 && s <= 20.0 => {
            from_request(v, Request::ChangeSpeed { speed_m_s: Some(s) })
        }
        _ => refuse(
            MavResult::MAV_RESULT_DENIED,
            format!("DO_CHANGE_SPEED: speed {} outside (0, 20] m/s", c.p[1]),
        ),
    }
}

/// DO_REPOSITION: COMMAND_INT in frames 0/5 (AMSL) or 3/6 (relative to home), or COMMAND_LONG
/// with lat/lon in degrees (AMSL). p4 yaw in rad (NaN: keep).
fn reposition(v: &mut Vehicle, c: &Cmd) -> Reply {
    // No home: not flying, so the request below is refused by the commander whatever it says.
    let home_alt = v.home().map_or(0.0, |h| h.geo.alt_amsl_m);
    let (lat, lon, alt) = match c.pos {
        Pos::Int(frame, x, y, z) => {
            let rel = match frame {
                MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => false,
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
                | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => true,
                f => {
                    return refuse(
                        MavResult::MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
                        format!("DO_REPOSITION: frame {f:?} not supported"),
                    )
                }
            };
            let ll = |i: i32| if i == 0 { None } else { Some(i as f64 * 1e-7) };
            (
                ll(x),
                ll(y),
                finite(z).map(|a| if rel { a + home_alt } else { a }),
            )
        }
        Pos::Long([lat, lon, alt]) => (finite(lat), finite(lon), finite(alt)),
    };
    if lat.map(|l| !(-90.0..=90.0).contains(&l)).unwrap_or(false)
        || lon.map(|l| !(-180.0..=180.0).contains(&l)).unwrap_or(false)
    {
        return refuse(
            MavResult::MAV_RESULT_DENIED,
            "DO_REPOSITION: latitude/longitude out of range",
        );
    }
    let heading = finite(c.p[3]).map(|y| y.rem_euclid(std::f64::consts::TAU));
    from_request(
        v,
        Request::Reposition {
            lat_deg: lat,
            lon_deg: lon,
            alt_amsl_m: alt,
            heading_rad: heading,
        },
    )
}

/// DO_ORBIT as PX4's FlightTaskOrbit reads it: p1 radius (sign: clockwise positive), p2
/// tangential speed, p3 ORBIT_YAW_BEHAVIOUR (5 unchanged), p5 / p6 centre (COMMAND_INT x / y in
/// 1e-7 deg, INT32_MAX or 0 / 0 unset; COMMAND_LONG degrees), p7 altitude AMSL (whatever the
/// COMMAND_INT frame, as PX4); NaN (unset) keeps the orbit's value, or PX4's default when not
/// orbiting yet (1 m, 1 m/s, front to centre, around the vehicle at its altitude).
fn orbit(v: &mut Vehicle, c: &Cmd) -> Reply {
    use crate::core::geo::GeoPoint;
    use crate::core::modes::orbit::{OrbitRequest, YawBehaviour};
    let yaw = match finite(c.p[2]) {
        None => None,
        Some(5.0) => None,
        Some(y) => match (y.fract() == 0.0 && (0.0..5.0).contains(&y))
            .then(|| YawBehaviour::from_code(y as u8))
            .flatten()
        {
            Some(b) => Some(b),
            None => {
                return refuse(
                    MavResult::MAV_RESULT_DENIED,
                    format!("DO_ORBIT: yaw behaviour {y} is not an ORBIT_YAW_BEHAVIOUR"),
                )
            }
        },
    };
    let (lat, lon, alt) = match c.pos {
        Pos::Int(_, x, y, z) => {
            let unset = x == i32::MAX || x == i32::MIN || (x == 0 && y == 0);
            let ll = (!unset).then_some((x as f64 * 1e-7, y as f64 * 1e-7));
            (ll.map(|l| l.0), ll.map(|l| l.1), finite(z))
        }
        Pos::Long([lat, lon, alt]) => match (finite(lat), finite(lon)) {
            (Some(a), Some(b)) => (Some(a), Some(b), finite(alt)),
            _ => (None, None, finite(alt)),
        },
    };
    if lat.is_some_and(|l| !(-90.0..=90.0).contains(&l))
        || lon.is_some_and(|l| !(-180.0..=180.0).contains(&l))
    {
        return refuse(
            MavResult::MAV_RESULT_DENIED,
            "DO_ORBIT: latitude/longitude out of range",
        );
    }
    // The centre and altitude are global: nothing to orbit around before the frame is anchored.
    let Some(o) = v.origin().copied() else {
        return refuse(
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            "DO_ORBIT: no global position yet",
        );
    };
    let centre_xy_m = lat.zip(lon).map(|(lat_deg, lon_deg)| {
        let p = o.to_enu(&GeoPoint {
            lat_deg,
            lon_deg,
            alt_amsl_m: o.0.alt_amsl_m,
        });
        (p.x, p.y)
    });
    let z_m = alt.map(|a| {
        o.to_enu(&GeoPoint {
            alt_amsl_m: a,
            ..o.0
        })
        .z
    });
    let req = OrbitRequest {
        radius_m: finite(c.p[0]),
        speed_m_s: finite(c.p[1]),
        yaw,
        centre_xy_m,
        z_m,
    };
    from_request(v, Request::Orbit(req))
}

fn request_message(v: &Vehicle, c: &Cmd) -> Reply {
    let Some(id) = finite(c.p[0])
        .filter(|i| (0.0..65536.0).contains(i))
        .map(|i| i as u32)
    else {
        return refuse(
            MavResult::MAV_RESULT_DENIED,
            "REQUEST_MESSAGE: bad message id",
        );
    };
    use mavlink::MessageData;
    const AUTOPILOT_VERSION: u32 = AUTOPILOT_VERSION_DATA::ID;
    const HOME_POSITION: u32 = HOME_POSITION_DATA::ID;
    const MISSION_CURRENT: u32 = MISSION_CURRENT_DATA::ID;
    match id {
        AUTOPILOT_VERSION => Reply {
            follow: vec![Follow::AutopilotVersion],
            ..ok()
        },
        HOME_POSITION if v.home().is_none() => Reply {
            result: MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            follow: vec![],
            text: None,
        },
        MISSION_CURRENT => Reply {
            follow: vec![Follow::MissionCurrent],
            ..ok()
        },
        id if crate::io::telemetry::stream(id).is_some() => Reply {
            follow: vec![Follow::Stream(id)],
            ..ok()
        },
        id => Reply {
            result: MavResult::MAV_RESULT_UNSUPPORTED,
            follow: vec![],
            text: Some(Notice::new(
                Severity::Info,
                format!("REQUEST_MESSAGE {id} not supported"),
            )),
        },
    }
}

fn set_message_interval(rates: &mut RateTable, c: &Cmd) -> Reply {
    let (Some(id), Some(us)) = (finite(c.p[0]), finite(c.p[1])) else {
        return refuse(
            MavResult::MAV_RESULT_DENIED,
            "SET_MESSAGE_INTERVAL: bad parameters",
        );
    };
    if !(0.0..65536.0).contains(&id) {
        return refuse(
            MavResult::MAV_RESULT_DENIED,
            "SET_MESSAGE_INTERVAL: bad message id",
        );
    }
    match rates.set_interval_us(id as u32, us) {
        Ok(()) => ok(),
        Err(_) => Reply {
            result: MavResult::MAV_RESULT_UNSUPPORTED,
            follow: vec![],
            text: Some(Notice::new(
                Severity::Info,
                format!("message {id} is not streamed"),
            )),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::commander::State;
    use crate::io::testing::vehicle;
    use mavlink::MessageData;

    #[test]
    fn follow_ups_become_their_messages() {
        use mavlink::Message;
        let s = Snapshot::example(None);
        let rates = RateTable::new();
        let ids = |f: Follow| {
            let m = f.messages(&s, &rates, 1);
            m.iter().map(|m| m.message_id()).collect::<Vec<_>>()
        };
        // The controller stream is several NAMED_VALUE_FLOATs; one stream is one message; a
        // stream with nothing to say yet (no estimate) sends nothing.
        let nvf = NAMED_VALUE_FLOAT_DATA::ID;
        assert_eq!(ids(Follow::Stream(nvf)), vec![nvf; 6]);
        assert_eq!(
            ids(Follow::Stream(SYS_STATUS_DATA::ID)),
            [SYS_STATUS_DATA::ID]
        );
        assert!(ids(Follow::Stream(ATTITUDE_DATA::ID)).is_empty());
        let av = AUTOPILOT_VERSION_DATA::ID;
        assert_eq!(ids(Follow::AutopilotVersion), [av]);
        let [MavMessage::MESSAGE_INTERVAL(i)] =
            &Follow::MessageInterval(ATTITUDE_DATA::ID).messages(&s, &rates, 1)[..]
        else {
            panic!("not one MESSAGE_INTERVAL");
        };
        assert_eq!(
            (i.message_id, i.interval_us),
            (ATTITUDE_DATA::ID as u16, 100_000)
        );
        assert_eq!(ids(Follow::MissionCurrent), [MISSION_CURRENT_DATA::ID]);
    }

    fn long(command: MavCmd, p: [f32; 7]) -> Cmd {
        Cmd {
            command,
            p: [p[0], p[1], p[2], p[3]],
            pos: Pos::Long([p[4], p[5], p[6]]),
        }
    }

    const NAN7: [f32; 7] = [f32::NAN; 7];

    #[test]
    fn command_table() {
        use MavCmd::*;
        use MavResult::*;
        let rows: Vec<(&str, Cmd, MavResult)> = vec![
            (
                "takeoff while disarmed",
                long(MAV_CMD_NAV_TAKEOFF, NAN7),
                MAV_RESULT_DENIED,
            ),
            (
                "land while disarmed",
                long(MAV_CMD_NAV_LAND, NAN7),
                MAV_RESULT_DENIED,
            ),
            (
                "arm with p1 = 2",
                long(
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    [2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_DENIED,
            ),
            (
                "select offboard while disarmed (PX4 allows; arming checks the stream)",
                long(MAV_CMD_DO_SET_MODE, [1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "arm in offboard without a setpoint stream",
                long(
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_TEMPORARILY_REJECTED,
            ),
            (
                "manual mode not supported",
                long(MAV_CMD_DO_SET_MODE, [1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                MAV_RESULT_DENIED,
            ),
            (
                "mission without mission",
                long(MAV_CMD_DO_SET_MODE, [1.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0]),
                MAV_RESULT_DENIED,
            ),
            (
                "hold while disarmed (select)",
                long(MAV_CMD_DO_SET_MODE, [1.0, 4.0, 3.0, 0.0, 0.0, 0.0, 0.0]),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "speed NaN",
                long(MAV_CMD_DO_CHANGE_SPEED, NAN7),
                MAV_RESULT_DENIED,
            ),
            (
                "speed 5",
                long(
                    MAV_CMD_DO_CHANGE_SPEED,
                    [1.0, 5.0, -1.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "request home",
                long(
                    MAV_CMD_REQUEST_MESSAGE,
                    [242.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "request version",
                long(
                    MAV_CMD_REQUEST_MESSAGE,
                    [148.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "request available modes",
                long(
                    MAV_CMD_REQUEST_MESSAGE,
                    [435.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_UNSUPPORTED,
            ),
            (
                "interval for a stream",
                long(
                    MAV_CMD_SET_MESSAGE_INTERVAL,
                    [245.0, 1e6, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "interval for a non-stream",
                long(
                    MAV_CMD_SET_MESSAGE_INTERVAL,
                    [27.0, 1e6, 0.0, 0.0, 0.0, 0.0, 0.0], // RAW_IMU: PX4 has no such stream
                ),
                MAV_RESULT_UNSUPPORTED,
            ),
            (
                "reposition on the ground",
                long(MAV_CMD_DO_REPOSITION, NAN7),
                MAV_RESULT_DENIED,
            ),
            (
                "servo",
                long(MAV_CMD_DO_SET_SERVO, [1.0, 1500.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                MAV_RESULT_UNSUPPORTED,
            ),
            (
                "arm",
                long(
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "arm resend",
                long(
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "rtl on the ground",
                long(MAV_CMD_NAV_RETURN_TO_LAUNCH, NAN7),
                MAV_RESULT_DENIED,
            ),
            (
                "offboard armed without a setpoint stream",
                long(MAV_CMD_DO_SET_MODE, [129.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
                MAV_RESULT_TEMPORARILY_REJECTED,
            ),
            (
                "takeoff (NaN: MIS_TAKEOFF_ALT)",
                long(MAV_CMD_NAV_TAKEOFF, NAN7),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "takeoff resend",
                long(MAV_CMD_NAV_TAKEOFF, NAN7),
                MAV_RESULT_ACCEPTED,
            ),
            (
                "disarm in the air",
                long(
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_DENIED,
            ),
            (
                "reposition frame 3",
                Cmd {
                    command: MAV_CMD_DO_REPOSITION,
                    p: [f32::NAN, 1.0, f32::NAN, f32::NAN],
                    pos: Pos::Int(
                        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                        465191500,
                        65668000,
                        4.0,
                    ),
                },
                MAV_RESULT_ACCEPTED,
            ),
            (
                "reposition local frame",
                Cmd {
                    command: MAV_CMD_DO_REPOSITION,
                    p: [f32::NAN; 4],
                    pos: Pos::Int(MavFrame::MAV_FRAME_LOCAL_NED, 1, 1, 4.0),
                },
                MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME,
            ),
            (
                "forced disarm",
                long(
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    [0.0, 21196.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                MAV_RESULT_ACCEPTED,
            ),
        ];
        let mut v = vehicle();
        let mut rates = RateTable::new();
        for (what, c, want) in rows {
            let r = handle(&mut v, &mut rates, &c);
            assert_eq!(r.result, want, "{what}: {:?}", r.text);
            if want != MAV_RESULT_ACCEPTED && want != MAV_RESULT_UNSUPPORTED {
                assert!(r.text.is_some(), "{what}: a refusal says why");
            }
        }
        assert_eq!(v.state(), State::Disarmed);
        assert_eq!(rates.interval_us(245), Some(1_000_000));
    }

    #[test]
    fn takeoff_altitude_sources() {
        let mut v = vehicle();
        let mut rates = RateTable::new();
        v.params.set("MIS_TAKEOFF_ALT", 4.0, false).unwrap();
        handle(
            &mut v,
            &mut rates,
            &long(
                MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ),
        );
        // Relative 6 m from a generic client.
        let r = handle(
            &mut v,
            &mut rates,
            &long(
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                [f32::NAN, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 6.0],
            ),
        );
        assert_eq!(r.result, MavResult::MAV_RESULT_ACCEPTED);
        // AMSL far out of range is refused.
        let r = handle(
            &mut v,
            &mut rates,
            &long(
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                [f32::NAN, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, 9000.0],
            ),
        );
        assert_eq!(r.result, MavResult::MAV_RESULT_DENIED);
    }
}
