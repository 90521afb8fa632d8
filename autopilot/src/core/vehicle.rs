//! The vehicle core: commander, navigation, mission and the cascade, stepped with vehicle time.
//! The shell owns exactly one of these; everything here is synchronous and deterministic.

use crate::control::nmpc::switcher::SwitcherConfig;
use crate::control::{CascadeConfig, ControlOutput, RefPoint};
use crate::core::commander::{
    self, Context, Denied, Event, GcsLossAction, LandedState, NavMode, OffboardLossAction, PreArm,
    State,
};
use crate::core::controller::{self, Controller, Installed, Lifecycle};
use crate::core::geo::{yaw_enu_from_heading, GeoPoint, LocalOrigin};
use crate::core::geofence::{self, Fence, Stored};
use crate::core::mission::exec::{Finish, Frame, MissionExec};
use crate::core::mission::item::ItemPos;
use crate::core::mission::{self, ItemError, MissionStore, RawItem, ValidationLimits};
use crate::core::nav::{land_target, stop_at, NavConfig, NavInput, Rtl};
use crate::core::notice::{Notice, Severity};
use crate::core::offboard::{self, Setpoint, Stream};
use crate::core::planner::{Limits, Planner, Target};
use crate::params::ParamTable;
use nalgebra::Vector3;
use quad_model::{ix, Input4, State12};

/// Land detector: this close to the ground and this slow, for this long.
const LAND_ALT_M: f64 = 0.35;
const LAND_SPEED_M_S: f64 = 0.25;
const LAND_TIME_S: f64 = 1.0;

/// The mission's state as MISSION_CURRENT reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionState {
    /// No mission stored.
    NoMission,
    /// Stored, not started.
    NotStarted,
    /// Flying it.
    Active,
    /// Left mission mode before the end.
    Paused,
    /// Done.
    Complete,
}

/// Something the shell should tell the ground stations.
#[derive(Clone, Debug, PartialEq)]
pub enum Note {
    /// STATUSTEXT.
    Text(Notice),
    /// MISSION_ITEM_REACHED.
    ItemReached(u16),
    /// The current item changed (MISSION_CURRENT now).
    CurrentChanged,
    /// The vehicle set these parameters back (indices): announce the values, persist them.
    ParamsReverted(Vec<usize>),
}

/// Home: where we armed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Home {
    /// Geodetic.
    pub geo: GeoPoint,
    /// Local ENU, m.
    pub enu_m: Vector3<f64>,
    /// Yaw at home, rad.
    pub yaw_rad: f64,
}

/// Requests from ground stations, already typed and in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// Arm.
    Arm,
    /// Disarm (force in the air).
    Disarm {
        /// Force.
        force: bool,
    },
    /// Take off to an altitude above home (None: MIS_TAKEOFF_ALT).
    Takeoff {
        /// Altitude above home, m.
        rel_alt_m: Option<f64>,
    },
    /// Change mode.
    SetMode(NavMode),
    /// Start the mission at an item (None: current).
    MissionStart {
        /// First item.
        first: Option<u16>,
    },
    /// Go to a point and hold (None lat/lon: keep; None alt: keep).
    Reposition {
        /// Latitude, deg.
        lat_deg: Option<f64>,
        /// Longitude, deg.
        lon_deg: Option<f64>,
        /// Altitude AMSL, m.
        alt_amsl_m: Option<f64>,
        /// Heading, rad (None: keep).
        heading_rad: Option<f64>,
    },
    /// New cruise speed (None: default).
    ChangeSpeed {
        /// m/s.
        speed_m_s: Option<f64>,
    },
}

/// What the vehicle is doing in the air.
#[derive(Clone, Debug, PartialEq)]
enum Activity {
    Idle,
    Hold(Target),
    Takeoff(Target),
    Mission(MissionExec),
    /// Return to a destination (home or a rally point; its z is home's ground level).
    Rtl(Rtl, Vector3<f64>),
    Land(Vector3<f64>),
    /// Following the offboard stream; `airborne` once it has left the ground (so that a descent
    /// onto the ground, not the ground it armed on, counts as a touchdown).
    Offboard {
        airborne: bool,
    },
}

/// Controller internals for telemetry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlStats {
    /// Estimated extra mass, kg.
    pub extra_mass_kg: Option<f64>,
    /// Softened constraints in the last step.
    pub softened: u32,
    /// Steps that used the fallback so far.
    pub fallbacks: u64,
    /// Steps in which the controller panicked (caught; the trim input was commanded).
    pub panics: u64,
    /// Solve time of the last step, µs (measured by the shell).
    pub solve_us: f64,
    /// Active controller (0 linear, 1 nonlinear).
    pub active: u8,
}

/// The core.
#[derive(Debug)]
pub struct Vehicle {
    /// Parameters (the shell applies PARAM_SET here).
    pub params: ParamTable,
    params_gen: u64,
    ctl: Lifecycle,
    state: State,
    mode: NavMode,
    activity: Activity,
    mission: MissionStore,
    mission_current: u16,
    mission_state: MissionState,
    fence: Stored<Fence>,
    rally: Stored<Vec<ItemPos>>,
    fence_monitor: geofence::Monitor,
    origin: LocalOrigin,
    home: Option<Home>,
    x: Option<State12>,
    now_s: f64,
    plant_alive: bool,
    planner: Option<Planner>,
    targets: Vec<Target>,
    refs: Vec<RefPoint>,
    last_control_s: Option<f64>,
    u: Input4,
    low_since: Option<f64>,
    touchdown_s: Option<f64>,
    speed_override: Option<f64>,
    stats: ControlStats,
    notes: Vec<Note>,
    pending_takeoff_alt: Option<f64>,
    pending_reposition: Option<Target>,
    offboard: Stream,
    /// Test hook: the next control step panics inside the controller.
    #[cfg(test)]
    inject_panic: bool,
}

impl Vehicle {
    /// A vehicle whose local frame is anchored at `origin` (the plant's (0,0,0)).
    pub fn new(mut params: ParamTable, origin: GeoPoint) -> Self {
        // First build: synchronous (before the shell reports "listening").
        let (ctl, warnings, reverted) = Lifecycle::start(&mut params);
        let mut v = Self {
            params_gen: params.generation(),
            params,
            ctl,
            state: State::Disarmed,
            mode: NavMode::Hold,
            activity: Activity::Idle,
            mission: MissionStore::default(),
            mission_current: 0,
            mission_state: MissionState::NoMission,
            fence: Stored::default(),
            rally: Stored::default(),
            fence_monitor: geofence::Monitor::default(),
            origin: LocalOrigin(origin),
            home: None,
            x: None,
            now_s: 0.0,
            plant_alive: false,
            planner: None,
            targets: vec![],
            refs: vec![],
            last_control_s: None,
            u: Input4::zeros(),
            low_since: None,
            touchdown_s: None,
            speed_override: None,
            stats: ControlStats::default(),
            notes: vec![],
            pending_takeoff_alt: None,
            pending_reposition: None,
            offboard: Stream::default(),
            #[cfg(test)]
            inject_panic: false,
        };
        for w in warnings {
            v.note(Severity::Warning, w);
        }
        if !reverted.is_empty() {
            v.notes.push(Note::ParamsReverted(reverted));
        }
        v
    }

    /// The controller configuration the parameters describe (the kind, `MPC_CONTROLLER`, is
    /// applied per step and is not part of it).
    pub fn controller_config(p: &ParamTable) -> SwitcherConfig {
        controller::config_from(p)
    }

    /// The cascade configuration the parameters describe.
    pub fn cascade_config(p: &ParamTable) -> CascadeConfig {
        controller::cascade_config_from(p)
    }

    fn nav_config(&self) -> NavConfig {
        let p = &self.params;
        NavConfig {
            limits: Limits {
                speed_xy_m_s: self.speed_override.unwrap_or(p.get("MPC_XY_CRUISE")),
                speed_up_m_s: p.get("MPC_Z_VEL_UP"),
                speed_down_m_s: p.get("MPC_Z_VEL_DN"),
                accel_m_s2: p.get("MPC_ACC_MAX"),
                yaw_rate_rad_s: p.get("MPC_YAW_RATE").to_radians(),
            },
            accept_radius_m: p.get("NAV_ACC_RAD"),
            takeoff_alt_m: p.get("MIS_TAKEOFF_ALT"),
            rtl_alt_m: p.get("RTL_RETURN_ALT"),
            land_speed_m_s: p.get("MPC_LAND_SPEED"),
        }
    }

    /// Note a parameter change (runtime ones take effect at the next step; controller ones
    /// ask for a rebuild off the loop).
    fn rebuild_if_needed(&mut self) {
        if self.params.generation() == self.params_gen {
            return;
        }
        self.params_gen = self.params.generation();
        self.ctl.on_params(&self.params);
    }

    /// A controller configuration to build off the loop, if one is wanted and no build is in
    /// flight (at most one at a time; the latest configuration wins).
    pub fn take_rebuild_request(&mut self) -> Option<SwitcherConfig> {
        self.rebuild_if_needed();
        self.ctl.take_request()
    }

    /// Builds started off the loop so far.
    pub fn rebuilds_started(&self) -> u64 {
        self.ctl.rebuilds_started()
    }

    /// Install a controller built for `cfg` (stale builds, for a configuration that has since
    /// changed again, are dropped). A failed build keeps the previous controller and sets the
    /// parameters that made it back, with a STATUSTEXT and their PARAM_VALUEs.
    pub fn install_cascade(&mut self, cfg: SwitcherConfig, built: Result<Controller, String>) {
        self.rebuild_if_needed();
        let r = self.ctl.install(cfg, built, &mut self.params);
        self.announce(r);
    }

    /// Build a pending controller now, on this thread (in-process use without a shell).
    pub fn rebuild_now(&mut self) {
        self.rebuild_if_needed();
        if let Some(r) = self.ctl.build_now(&mut self.params) {
            self.announce(r);
        }
    }

    fn announce(&mut self, r: Installed) {
        match r {
            Installed::Stale => {}
            Installed::Rebuilt { build, changed } => {
                // "controller rebuilt #3: MPC_QX_VEL=1099" (the running number counts every
                // build started, stale ones included).
                let what: Vec<String> = changed
                    .iter()
                    .map(|&i| format!("{}={}", self.params.name(i), self.params.value(i)))
                    .collect();
                self.note(
                    Severity::Info,
                    format!("controller rebuilt #{build}: {}", what.join(" ")),
                );
            }
            Installed::Failed { error, reverted } => {
                let names: Vec<&str> = reverted.iter().map(|&i| self.params.name(i)).collect();
                self.note(
                    Severity::Error,
                    format!(
                        "controller rebuild failed, {} set back: {error}",
                        names.join(", ")
                    ),
                );
                self.rebuild_if_needed();
                self.notes.push(Note::ParamsReverted(reverted));
            }
        }
    }

    fn note(&mut self, severity: Severity, text: String) {
        self.notes.push(Note::Text(Notice::new(severity, text)));
    }

    /// Drain pending notes.
    pub fn take_notes(&mut self) -> Vec<Note> {
        std::mem::take(&mut self.notes)
    }

    // ---- queries for telemetry -------------------------------------------------------------

    /// Commander state.
    pub fn state(&self) -> State {
        self.state
    }
    /// Reported mode.
    pub fn mode(&self) -> NavMode {
        self.mode
    }
    /// Armed?
    pub fn armed(&self) -> bool {
        self.state.armed()
    }
    /// Vehicle time of the last plant state, s.
    pub fn now_s(&self) -> f64 {
        self.now_s
    }
    /// The latest state estimate.
    pub fn estimate(&self) -> Option<&State12> {
        self.x.as_ref()
    }
    /// Home.
    pub fn home(&self) -> Option<&Home> {
        self.home.as_ref()
    }
    /// Local frame origin.
    pub fn origin(&self) -> &LocalOrigin {
        &self.origin
    }
    /// Re-anchor the local frame (from the plant's own lat/lon, before arming).
    pub fn set_origin(&mut self, origin: GeoPoint) {
        if !self.armed() {
            self.origin = LocalOrigin(origin);
            if let Some(h) = self.home {
                self.home = Some(Home {
                    geo: self.origin.to_geo(&h.enu_m),
                    ..h
                });
            }
        }
    }
    /// The stored mission.
    pub fn mission(&self) -> &MissionStore {
        &self.mission
    }
    /// MISSION_CURRENT seq.
    pub fn mission_current(&self) -> u16 {
        match &self.activity {
            Activity::Mission(e) => {
                (e.current() as u16).min(self.mission.len().saturating_sub(1) as u16)
            }
            _ => self.mission_current,
        }
    }
    /// MISSION_CURRENT mission_state.
    pub fn mission_state(&self) -> MissionState {
        self.mission_state
    }
    /// Landed state.
    pub fn landed_state(&self) -> LandedState {
        let landing = match &self.activity {
            Activity::Mission(e) => e.is_landing(),
            Activity::Rtl(r, _) => matches!(r.phase, crate::core::nav::RtlPhase::Land),
            Activity::Land(_) => true,
            Activity::Offboard { airborne: false } => return LandedState::OnGround,
            _ => false,
        };
        self.state.landed_state(landing)
    }
    /// Pre-arm checks now.
    pub fn prearm(&self) -> PreArm {
        PreArm {
            plant_link_alive: self.plant_alive,
            estimate_valid: self.x.is_some(),
            home_set: self.home.is_some(),
            controller_ready: self.ctl.flying().is_some(),
            geofence_breach: self.geofence_arm_check(),
        }
    }
    /// Controller internals.
    pub fn control_stats(&self) -> ControlStats {
        self.stats
    }
    /// The rotor commands now (held between control steps; zero when disarmed).
    pub fn actuators(&self) -> Input4 {
        if self.armed() && self.state != State::ArmedOnGround {
            self.u
        } else {
            Input4::zeros()
        }
    }
    /// The reference now (for logging and telemetry).
    pub fn reference(&self) -> Option<RefPoint> {
        self.planner.map(|p| p.ref_point())
    }
    /// The reference's full state now (position, velocity, yaw) for POSITION_TARGET_LOCAL_NED.
    pub fn reference_state(&self) -> Option<Planner> {
        self.planner
    }

    // ---- events from the shell ------------------------------------------------------------

    /// The plant link state (from the shell's wall-clock watchdog).
    pub fn set_plant_alive(&mut self, alive: bool) {
        if self.plant_alive && !alive {
            self.note(
                Severity::Critical,
                "plant link lost: stopped commanding".into(),
            );
            if self.armed() {
                let _ = self.apply(Event::PlantLost);
            }
            self.x = None;
        }
        if !self.plant_alive && alive {
            self.note(Severity::Info, "plant link up".into());
        }
        self.plant_alive = alive;
    }

    /// Ground-station link lost (from the shell's wall-clock watchdog).
    pub fn gcs_lost(&mut self) {
        let action = GcsLossAction::from_param(self.params.get("NAV_DLL_ACT"));
        if self.state == State::Mission {
            self.note(
                Severity::Critical,
                format!("ground station link lost: {action:?}"),
            );
            let _ = self.apply(Event::GcsLost(action));
        }
    }

    fn ctx(&self) -> Context {
        Context {
            prearm: self.prearm(),
            has_mission: !self.mission.is_empty(),
            offboard_signal: self.offboard_signal(),
        }
    }

    // ---- offboard ----------------------------------------------------------------------------

    /// A valid offboard setpoint (already parsed and checked at the boundary). Body velocities
    /// are rotated with the attitude now, as PX4 does on arrival.
    pub fn offboard_setpoint(&mut self, c: &offboard::Command) {
        let euler = self
            .x
            .map(|x| Vector3::new(x[ix::ROLL], x[ix::PITCH], x[ix::YAW]))
            .unwrap_or_else(Vector3::zeros);
        let sp = offboard::resolve(c, &euler);
        self.offboard.accept(sp, self.now_s);
    }

    /// A valid setpoint arrived within `COM_OF_LOSS_T` (what OFFBOARD needs to start and stay).
    pub fn offboard_signal(&self) -> bool {
        self.offboard
            .fresh(self.now_s, self.params.get("COM_OF_LOSS_T"))
    }

    /// The newest offboard setpoint (local ENU), if any.
    pub fn offboard_latest(&self) -> Option<&Setpoint> {
        self.offboard.latest()
    }

    /// Run an event through the commander and start what the new state needs.
    fn apply(&mut self, ev: Event) -> Result<(), Denied> {
        let next = commander::transition(self.state, self.mode, ev, &self.ctx())?;
        let (old, old_mode) = (self.state, self.mode);
        self.state = next.state;
        self.mode = next.mode;
        if old != next.state || matches!(ev, Event::Takeoff | Event::Reposition) {
            self.enter(old, ev);
        }
        if old_mode != self.mode {
            self.note(Severity::Info, format!("mode {:?}", self.mode));
        }
        Ok(())
    }

    fn nav_input(&self) -> Option<NavInput> {
        let x = self.x.as_ref()?;
        let home = self.home?;
        Some(NavInput {
            now_s: self.now_s,
            pos_enu_m: Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]),
            vel_enu_m_s: Vector3::new(x[ix::VX], x[ix::VY], x[ix::VZ]),
            home_enu_m: home.enu_m,
            landed: self
                .low_since
                .map(|t| self.now_s - t >= LAND_TIME_S)
                .unwrap_or(false),
        })
    }

    fn hold_here(&self) -> Target {
        let cfg = self.nav_config();
        let p = self.planner.unwrap_or_else(|| {
            let x = self.x.unwrap_or_else(State12::zeros);
            Planner::at_rest(Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]), x[ix::YAW])
        });
        let v = p.vel_enu_m_s;
        let stop = p.pos_enu_m + v * v.norm() / (2.0 * cfg.limits.accel_m_s2);
        stop_at(&cfg, stop, None)
    }

    fn enter(&mut self, old: State, ev: Event) {
        let cfg = self.nav_config();
        let Some(inp) = self.nav_input() else {
            self.activity = Activity::Idle;
            return;
        };
        if !old.armed() && self.state.armed() {
            // Home is where we arm.
            let x = self.x.unwrap_or_else(State12::zeros);
            self.home = Some(Home {
                geo: self.origin.to_geo(&inp.pos_enu_m),
                enu_m: inp.pos_enu_m,
                yaw_rad: x[ix::YAW],
            });
            self.planner = Some(Planner::at_rest(inp.pos_enu_m, x[ix::YAW]));
            if let Some(c) = self.ctl.flying_mut() {
                c.rearm(&x);
            }
            self.last_control_s = None;
            self.touchdown_s = None;
            self.speed_override = None;
            self.note(Severity::Info, "armed".into());
        }
        if old.armed() && !self.state.armed() {
            self.note(Severity::Info, "disarmed".into());
        }
        let home = self.home.map(|h| h.enu_m).unwrap_or(inp.pos_enu_m);
        if old == State::Mission
            && self.state != State::Mission
            && self.mission_state == MissionState::Active
        {
            if let Activity::Mission(e) = &self.activity {
                self.mission_current =
                    (e.current() as u16).min(self.mission.len().saturating_sub(1) as u16);
            }
            self.mission_state = MissionState::Paused;
        }
        self.activity = match self.state {
            State::Disarmed | State::ArmedOnGround => Activity::Idle,
            State::Landed => {
                self.touchdown_s = Some(self.now_s);
                match &self.activity {
                    Activity::Mission(_) | Activity::Rtl(..) | Activity::Land(_) => {
                        self.activity.clone()
                    }
                    _ => Activity::Land(inp.pos_enu_m),
                }
            }
            State::Takeoff => {
                let alt = match ev {
                    Event::Takeoff => self.pending_takeoff_alt.take(),
                    _ => None,
                }
                .unwrap_or(cfg.takeoff_alt_m);
                let xy = if matches!(old, State::ArmedOnGround | State::Landed | State::Disarmed) {
                    inp.pos_enu_m
                } else {
                    self.hold_here().pos_enu_m
                };
                Activity::Takeoff(stop_at(&cfg, Vector3::new(xy.x, xy.y, home.z + alt), None))
            }
            State::Hold => match ev {
                Event::Reposition => Activity::Hold(
                    self.pending_reposition
                        .take()
                        .unwrap_or_else(|| self.hold_here()),
                ),
                Event::TakeoffDone => match &self.activity {
                    Activity::Takeoff(t) => Activity::Hold(*t),
                    _ => Activity::Hold(self.hold_here()),
                },
                _ => Activity::Hold(self.hold_here()),
            },
            State::Mission => {
                let start = if self.mission_state == MissionState::Complete {
                    0
                } else {
                    self.mission_current as usize
                };
                self.mission_state = MissionState::Active;
                self.notes.push(Note::CurrentChanged);
                Activity::Mission(MissionExec::new(self.mission.len(), start))
            }
            State::Rtl => {
                let (to, rally) = self.rtl_destination(&inp);
                if let Some(i) = rally {
                    let d = to - inp.pos_enu_m;
                    self.note(
                        Severity::Info,
                        format!(
                            "returning to rally point {i} ({:.0} m), the closest safe point",
                            (d.x * d.x + d.y * d.y).sqrt()
                        ),
                    );
                }
                Activity::Rtl(
                    Rtl::start(
                        &cfg,
                        &NavInput {
                            home_enu_m: to,
                            ..inp
                        },
                    ),
                    to,
                )
            }
            State::Land => Activity::Land(inp.pos_enu_m),
            State::Offboard => Activity::Offboard {
                airborne: inp.pos_enu_m.z - home.z > LAND_ALT_M,
            },
        };
        if matches!(
            self.state,
            State::Takeoff | State::Mission | State::Offboard
        ) {
            // Taking off from the ground: the reference starts where the vehicle is.
            if matches!(old, State::ArmedOnGround | State::Landed | State::Disarmed) {
                let x = self.x.unwrap_or_else(State12::zeros);
                self.planner = Some(Planner::at_rest(inp.pos_enu_m, x[ix::YAW]));
                self.low_since = None;
            }
        }
    }

    /// A ground-station request. Idempotent where the state already matches.
    pub fn request(&mut self, r: Request) -> Result<(), Denied> {
        match r {
            Request::Arm => self.apply(Event::Arm),
            Request::Disarm { force } => self.apply(Event::Disarm { force }),
            Request::Takeoff { rel_alt_m } => {
                if self.state == State::Takeoff && rel_alt_m.is_none() {
                    return Ok(()); // resend of the same takeoff
                }
                self.pending_takeoff_alt = rel_alt_m;
                self.apply(Event::Takeoff)
            }
            Request::SetMode(m) => {
                if m == self.mode && self.state.armed() {
                    return Ok(());
                }
                if m == NavMode::Takeoff {
                    self.pending_takeoff_alt = None;
                    return self.apply(Event::Takeoff).or_else(|e| match self.state {
                        State::Disarmed => self.apply(Event::SetMode(m)),
                        _ => Err(e),
                    });
                }
                self.apply(Event::SetMode(m))
            }
            Request::MissionStart { first } => {
                if let Some(f) = first {
                    if (f as usize) < self.mission.len() {
                        self.mission_current = f;
                        if self.mission_state != MissionState::Active {
                            self.mission_state = MissionState::NotStarted;
                        }
                    }
                }
                if self.state == State::Mission {
                    return Ok(());
                }
                if !self.armed() {
                    // MISSION_START while disarmed selects the mission; arming starts it.
                    return self.apply(Event::SetMode(NavMode::Mission));
                }
                self.apply(Event::SetMode(NavMode::Mission))
            }
            Request::Reposition {
                lat_deg,
                lon_deg,
                alt_amsl_m,
                heading_rad,
            } => {
                let cfg = self.nav_config();
                let here = self.hold_here().pos_enu_m;
                let cur = self.origin.to_geo(&here);
                let g = GeoPoint {
                    lat_deg: lat_deg.unwrap_or(cur.lat_deg),
                    lon_deg: lon_deg.unwrap_or(cur.lon_deg),
                    alt_amsl_m: alt_amsl_m.unwrap_or(cur.alt_amsl_m),
                };
                let mut to = self.origin.to_enu(&g);
                if let Some(h) = self.home {
                    to.z = to.z.max(h.enu_m.z + 0.5);
                    let d = to - h.enu_m;
                    if (d.x * d.x + d.y * d.y).sqrt() > self.params.get("MIS_DIST_MAX") {
                        return Err(Denied::OnGround("reposition beyond MIS_DIST_MAX"));
                    }
                }
                self.pending_reposition =
                    Some(stop_at(&cfg, to, heading_rad.map(yaw_enu_from_heading)));
                let r = self.apply(Event::Reposition);
                self.pending_reposition = None;
                r
            }
            Request::ChangeSpeed { speed_m_s } => {
                self.speed_override = speed_m_s;
                Ok(())
            }
        }
    }

    /// Validate and store a mission (nothing changes on refusal). An empty one clears, exactly
    /// as [`Vehicle::clear_mission`] (MISSION_COUNT 0 and MISSION_CLEAR_ALL alike, as in PX4).
    pub fn store_mission(&mut self, raw: Vec<RawItem>) -> Result<(), ItemError> {
        if raw.is_empty() {
            self.clear_mission();
            return Ok(());
        }
        let items = mission::validate(
            &raw,
            self.home.as_ref().map(|h| &h.geo),
            &self.validation_limits(),
        )?;
        self.mission.replace(raw, items);
        self.mission_current = 0;
        self.mission_state = if self.mission.is_empty() {
            MissionState::NoMission
        } else {
            MissionState::NotStarted
        };
        if self.state == State::Mission {
            // A new mission in flight: restart it from the first item.
            self.activity = Activity::Mission(MissionExec::new(self.mission.len(), 0));
            self.mission_state = MissionState::Active;
        }
        self.notes.push(Note::CurrentChanged);
        Ok(())
    }

    /// Validation limits from parameters.
    pub fn validation_limits(&self) -> ValidationLimits {
        ValidationLimits {
            max_dist_m: self.params.get("MIS_DIST_MAX"),
            max_alt_m: self.params.get("MIS_ALT_MAX"),
        }
    }

    /// Check one item on arrival.
    pub fn check_item(&self, raw: &RawItem) -> Result<(), ItemError> {
        mission::validate_one(
            raw,
            self.home.as_ref().map(|h| &h.geo),
            &self.validation_limits(),
        )
        .map(|_| ())
    }

    /// Remove the mission. In flight, as PX4 does (its mission manager accepts the clear at any
    /// time and the navigator, left without a mission, loiters): a vehicle flying the mission
    /// holds where it is.
    pub fn clear_mission(&mut self) {
        self.mission.clear();
        self.mission_current = 0;
        self.mission_state = MissionState::NoMission;
        self.notes.push(Note::CurrentChanged);
        if self.state == State::Mission {
            if let Err(e) = self.apply(Event::MissionDoneInAir) {
                self.note(Severity::Warning, e.to_string());
            }
            self.note(
                Severity::Warning,
                "mission cleared in flight: holding position".into(),
            );
        }
    }

    /// The stored geofence.
    pub fn fence(&self) -> &Stored<Fence> {
        &self.fence
    }

    /// The stored rally points.
    pub fn rally(&self) -> &Stored<Vec<ItemPos>> {
        &self.rally
    }

    /// Validate and store a geofence (nothing changes on refusal). Allowed in flight, as in
    /// PX4: the new fence is checked from the next step, and a breach of it fires `GF_ACTION`.
    pub fn store_fence(&mut self, raw: Vec<RawItem>) -> Result<(), ItemError> {
        let f = geofence::validate_fence(&raw)?;
        self.fence.replace(raw, f);
        self.fence_monitor = geofence::Monitor::default();
        Ok(())
    }

    /// Validate and store rally points (nothing changes on refusal).
    pub fn store_rally(&mut self, raw: Vec<RawItem>) -> Result<(), ItemError> {
        let r = geofence::validate_rally(&raw)?;
        self.rally.replace(raw, r);
        Ok(())
    }

    /// Remove the geofence.
    pub fn clear_fence(&mut self) {
        self.fence.clear();
        self.fence_monitor = geofence::Monitor::default();
    }

    /// Remove the rally points.
    pub fn clear_rally(&mut self) {
        self.rally.clear();
    }

    fn geofence_limits(&self) -> geofence::SimpleLimits {
        geofence::SimpleLimits::from_params(
            self.params.get("GF_MAX_HOR_DIST"),
            self.params.get("GF_MAX_VER_DIST"),
        )
    }

    /// PX4 refuses to arm outside an inclusion fence (or inside an exclusion zone) unless
    /// `GF_ACTION` is 0: the breach, if so.
    fn geofence_arm_check(&self) -> Option<String> {
        let action = geofence::Action::from_param(self.params.get("GF_ACTION"));
        let x = self.x.as_ref()?;
        if action == geofence::Action::None {
            return None;
        }
        let pos = Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]);
        geofence::zone_breach(self.fence.get(), &self.origin, &pos).map(|b| b.to_string())
    }

    /// The breach check of every navigation step in the air, and `GF_ACTION` when a breach
    /// starts (once per breach: flying back inside re-arms it).
    fn check_geofence(&mut self, inp: &NavInput) {
        let in_air = matches!(
            self.state,
            State::Takeoff
                | State::Hold
                | State::Mission
                | State::Rtl
                | State::Land
                | State::Offboard
        );
        let breach = if in_air {
            geofence::check(
                self.fence.get(),
                &self.geofence_limits(),
                &self.origin,
                &inp.pos_enu_m,
                &inp.home_enu_m,
            )
        } else {
            None
        };
        let Some(b) = self.fence_monitor.update(self.now_s, breach) else {
            return;
        };
        use geofence::Action;
        let action = Action::from_param(self.params.get("GF_ACTION"));
        // Already on the way to safety (return or land): a hold or return would not be safer.
        let safe_already = matches!(self.state, State::Rtl | State::Land);
        let ev = match action {
            Action::None => return,
            Action::Warning => None,
            Action::Hold if self.state == State::Hold => {
                // A hold target beyond the fence (a reposition): stop where we are instead.
                self.activity = Activity::Hold(self.hold_here());
                None
            }
            Action::Hold if !safe_already => Some(Event::SetMode(NavMode::Hold)),
            Action::Return if !safe_already => Some(Event::SetMode(NavMode::Rtl)),
            Action::Land if self.state != State::Land => Some(Event::SetMode(NavMode::Land)),
            Action::Terminate => Some(Event::Disarm { force: true }),
            _ => None,
        };
        self.note(
            Severity::Critical,
            format!("geofence breached: {b}; GF_ACTION {action:?}"),
        );
        if let Some(ev) = ev {
            if let Err(e) = self.apply(ev) {
                self.note(Severity::Warning, e.to_string());
            }
        }
    }

    /// Where RTL goes (PX4 `RTL_TYPE` 0): the closest of home and the rally points, at home's
    /// ground level; the rally index, None for home.
    fn rtl_destination(&self, inp: &NavInput) -> (Vector3<f64>, Option<usize>) {
        let home_geo = self.home.map(|h| h.geo).unwrap_or(self.origin.0);
        let pts: Vec<Vector3<f64>> = self
            .rally
            .get()
            .iter()
            .map(|p| self.origin.to_enu(&p.to_geo(&home_geo)))
            .collect();
        let (mut to, i) = geofence::rtl_destination(&inp.pos_enu_m, &inp.home_enu_m, &pts);
        to.z = inp.home_enu_m.z;
        (to, i)
    }

    /// MISSION_SET_CURRENT.
    pub fn set_current(&mut self, seq: u16) -> bool {
        if (seq as usize) >= self.mission.len() {
            return false;
        }
        self.mission_current = seq;
        if let Activity::Mission(_) = self.activity {
            self.activity = Activity::Mission(MissionExec::new(self.mission.len(), seq as usize));
        } else if self.mission_state == MissionState::Complete {
            self.mission_state = MissionState::NotStarted;
        }
        self.notes.push(Note::CurrentChanged);
        true
    }

    // ---- the plant tick ---------------------------------------------------------------------

    /// A new state from the plant at vehicle time `now`. Returns true when a control step is
    /// due (the shell then calls [`Vehicle::control_step`], timing it).
    pub fn on_state(&mut self, now: crate::core::time::VehicleTime, x: State12) -> bool {
        let now_s = now.as_s();
        if !x.iter().all(|v| v.is_finite()) {
            self.x = None;
            return false;
        }
        self.now_s = now_s;
        self.x = Some(x);
        self.plant_alive = true;
        self.rebuild_if_needed();
        if self.home.is_none() {
            self.home = Some(Home {
                geo: self
                    .origin
                    .to_geo(&Vector3::new(x[ix::X], x[ix::Y], x[ix::Z])),
                enu_m: Vector3::new(x[ix::X], x[ix::Y], x[ix::Z]),
                yaw_rad: x[ix::YAW],
            });
            self.note(Severity::Info, "home set".into());
        }
        // Land detector.
        let home_z = self.home.map(|h| h.enu_m.z).unwrap_or(0.0);
        let low = x[ix::Z] - home_z < LAND_ALT_M && x[ix::VZ].abs() < LAND_SPEED_M_S;
        if low {
            self.low_since.get_or_insert(now_s);
        } else {
            self.low_since = None;
        }
        if !self.armed() {
            return false;
        }
        let ts = self.ctl.flying().map(|c| c.ts_s()).unwrap_or(0.1);
        let due = match self.last_control_s {
            None => true,
            Some(t) => now_s - t >= ts - 1e-6,
        };
        if due {
            self.navigate(ts);
        }
        due && self.ctl.flying().is_some()
    }

    fn navigate(&mut self, ts: f64) {
        let Some(inp) = self.nav_input() else { return };
        self.check_geofence(&inp);
        if !self.armed() {
            return; // flight termination
        }
        let cfg = self.nav_config();
        self.targets.clear();
        let mut events = vec![];
        // An offboard setpoint the planner's targets cannot express (velocities, partial axes).
        let mut offboard_ref: Option<Setpoint> = None;
        // A yaw rate alongside a full position (the target has no yaw; the rate turns the reference).
        let mut offboard_yaw_rate: Option<Setpoint> = None;
        match &mut self.activity {
            Activity::Idle => {}
            Activity::Offboard { airborne } => {
                if inp.pos_enu_m.z - inp.home_enu_m.z > LAND_ALT_M {
                    *airborne = true;
                }
                let loss_t = self.params.get("COM_OF_LOSS_T");
                match self.offboard.latest().copied() {
                    Some(sp) if self.offboard.fresh(self.now_s, loss_t) => {
                        if let Some(p) = sp.full_position() {
                            let floor = inp.home_enu_m.z - offboard::BELOW_GROUND_M;
                            let to = Vector3::new(p.x, p.y, p.z.max(floor));
                            self.targets.push(stop_at(&cfg, to, sp.yaw_rad));
                            if sp.yaw_rad.is_none() && sp.yaw_rate_rad_s.is_some() {
                                offboard_yaw_rate = Some(sp);
                            }
                        } else {
                            offboard_ref = Some(sp);
                        }
                        let ref_low = self
                            .planner
                            .map(|p| p.pos_enu_m.z <= inp.home_enu_m.z + LAND_ALT_M)
                            .unwrap_or(false);
                        if *airborne && inp.landed && ref_low {
                            events.push(Event::TouchedDown);
                        }
                    }
                    _ => {
                        let action =
                            OffboardLossAction::from_param(self.params.get("COM_OBL_RC_ACT"));
                        self.notes.push(Note::Text(Notice::new(Severity::Critical, format!(
                                "offboard setpoints lost for {loss_t:.1} s (COM_OF_LOSS_T): failsafe {action:?}"
                            ))));
                        events.push(Event::OffboardLost(action));
                    }
                }
            }
            Activity::Hold(t) => self.targets.push(*t),
            Activity::Takeoff(t) => {
                self.targets.push(*t);
                if (inp.pos_enu_m.z - t.pos_enu_m.z).abs() < 0.3 {
                    events.push(Event::TakeoffDone);
                }
            }
            Activity::Land(xy) => {
                self.targets
                    .push(land_target(&cfg, *xy, inp.home_enu_m.z, None));
                if inp.landed && self.state == State::Land {
                    events.push(Event::TouchedDown);
                }
            }
            Activity::Rtl(r, to) => {
                let to_inp = NavInput {
                    home_enu_m: *to,
                    ..inp
                };
                self.targets.push(r.step(&cfg, &to_inp));
                if r.done() && self.state == State::Rtl {
                    events.push(Event::TouchedDown);
                }
            }
            Activity::Mission(exec) => {
                let home = self.home.expect("nav_input has home");
                let fr = Frame {
                    origin: self.origin,
                    home: home.geo,
                };
                let before = exec.current();
                exec.step(&cfg, &fr, self.mission.items(), &inp, &mut self.targets);
                for seq in exec.take_reached() {
                    self.notes.push(Note::ItemReached(seq));
                }
                if exec.current() != before {
                    self.notes.push(Note::CurrentChanged);
                }
                match exec.finished() {
                    Some(Finish::Hold) if self.state == State::Mission => {
                        self.mission_state = MissionState::Complete;
                        self.mission_current = self.mission.len().saturating_sub(1) as u16;
                        self.notes
                            .push(Note::Text(Notice::new(Severity::Info, "mission complete")));
                        events.push(Event::MissionDoneInAir);
                    }
                    Some(Finish::Landed) if self.state == State::Mission => {
                        self.mission_state = MissionState::Complete;
                        self.mission_current = self.mission.len().saturating_sub(1) as u16;
                        self.notes.push(Note::Text(Notice::new(
                            Severity::Info,
                            "mission complete, landed",
                        )));
                        events.push(Event::TouchedDown);
                    }
                    _ => {}
                }
            }
        }
        // Touchdown -> disarm after the delay.
        if self.state == State::Landed {
            let delay = self.params.get("COM_DISARM_LAND");
            let t0 = *self.touchdown_s.get_or_insert(self.now_s);
            if self.now_s - t0 >= delay {
                events.push(Event::DisarmDelayElapsed);
            }
        }
        for ev in events {
            if let Err(e) = self.apply(ev) {
                self.note(Severity::Warning, e.to_string());
            }
        }
        if !self.armed() {
            return;
        }
        // Advance the reference one period and preview the horizon.
        let n = self.ctl.flying().map(|c| c.horizon()).unwrap_or(1);
        if self.targets.is_empty() {
            if let Some(p) = self.planner {
                self.targets.push(stop_at(&cfg, p.pos_enu_m, None));
            }
        }
        if let (Some(p), Some(sp)) = (self.planner.as_mut(), offboard_ref) {
            let ground_z = inp.home_enu_m.z;
            if self.last_control_s.is_some() {
                offboard::step_reference(p, &sp, &cfg.limits, ground_z, ts);
            }
            offboard::preview_reference(p, &sp, &cfg.limits, ground_z, ts, n, &mut self.refs);
        } else if let Some(p) = self.planner.as_mut() {
            if self.last_control_s.is_some() {
                if let Some(sp) = &offboard_yaw_rate {
                    offboard::step_yaw(p, sp, &cfg.limits, ts);
                }
                let passed = p.advance(&self.targets, ts);
                if passed > 0 {
                    if let Activity::Mission(e) = &mut self.activity {
                        e.on_ref_passed();
                    }
                    self.targets.remove(0);
                }
            }
            p.preview(&self.targets, ts, n, &mut self.refs);
            if let Some(sp) = &offboard_yaw_rate {
                let mut q = *p;
                for r in self.refs.iter_mut().skip(1) {
                    offboard::step_yaw(&mut q, sp, &cfg.limits, ts);
                    r.yaw_rad = q.yaw_rad;
                }
            }
        }
    }

    /// Run the cascade on the current estimate and reference (the shell times this call).
    pub fn control_step(&mut self) {
        self.last_control_s = Some(self.now_s);
        let (Some(c), Some(x)) = (self.ctl.flying_mut(), self.x.as_ref()) else {
            return;
        };
        if self.refs.is_empty() {
            return;
        }
        let nonlinear = self.params.get("MPC_CONTROLLER") as i64 == 1;
        #[cfg(test)]
        let inject = std::mem::take(&mut self.inject_panic);
        // The last line of defence: a panic in the controller must not take the process (and
        // the vehicle) down. The step commands the trim input, the controller is rebuilt fresh
        // off the loop and the ground stations are told.
        let step = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            #[cfg(test)]
            if inject {
                panic!("injected controller panic");
            }
            c.step(nonlinear, self.now_s, x, &self.refs)
        }));
        let (out, active): (ControlOutput, u8) = match step {
            Ok(r) => r,
            Err(e) => {
                let why = e
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| e.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                self.on_controller_panic(&why);
                return;
            }
        };
        let finite = out.u.iter().all(|v| v.is_finite());
        if out.fallback || !finite {
            self.stats.fallbacks += 1;
            if self.stats.fallbacks == 1 || self.stats.fallbacks.is_multiple_of(100) {
                self.note(
                    Severity::Warning,
                    format!("controller fallback used ({} steps)", self.stats.fallbacks),
                );
            }
        }
        self.u = if finite {
            out.u
        } else {
            quad_model::trim_input(&quad_model::Params::nominal())
        };
        // On the ground the observer sees the ground's reaction as a "disturbance": keep the
        // last airborne estimate for telemetry.
        if self.low_since.is_none() && self.state != State::Landed {
            self.stats.extra_mass_kg = out.extra_mass_kg;
        }
        self.stats.softened = out.softened;
        self.stats.active = active;
    }

    fn on_controller_panic(&mut self, why: &str) {
        self.stats.panics += 1;
        self.stats.fallbacks += 1;
        self.u = quad_model::trim_input(&quad_model::Params::nominal());
        self.ctl.rebuild_fresh();
        if self.stats.panics == 1 || self.stats.panics.is_multiple_of(100) {
            self.note(
                Severity::Critical,
                format!(
                    "controller panicked ({why}); trim thrust, rebuilding it ({} panics)",
                    self.stats.panics
                ),
            );
        }
    }

    /// Record the solve time the shell measured.
    pub fn set_solve_time_us(&mut self, us: f64) {
        self.stats.solve_us = us;
    }
}

#[cfg(test)]
mod param_default_tests {
    use super::*;

    /// The parameter table's defaults are the tuned controller of `control::CascadeConfig::default`
    /// (one tuning, not two that drift apart).
    #[test]
    fn default_parameters_build_the_tuned_cascade() {
        assert_eq!(
            Vehicle::cascade_config(&ParamTable::new()),
            CascadeConfig::default()
        );
    }
}

#[cfg(test)]
mod panic_tests {
    use super::*;

    /// A panic inside the controller is caught: that step commands the trim input, a critical
    /// STATUSTEXT goes out, a fresh controller is built and the vehicle keeps flying.
    #[test]
    fn a_panic_in_the_controller_is_caught_and_the_vehicle_keeps_flying() {
        let mut p = ParamTable::new();
        p.set("MPC_SOLVE_FRAC", 0.0, false).unwrap();
        let origin = GeoPoint {
            lat_deg: 47.397742,
            lon_deg: 8.545594,
            alt_amsl_m: 488.0,
        };
        let mut v = Vehicle::new(p, origin);
        let model = quad_model::Params::nominal();
        let (mut x, mut t) = (State12::zeros(), 0.0);
        let tick = |v: &mut Vehicle, x: &mut State12, t: &mut f64| {
            if v.on_state(crate::core::time::VehicleTime::from_s(*t), *x) {
                v.control_step();
            }
            let u = v.actuators();
            for _ in 0..10 {
                *x = quad_model::rk4_step(&model, x, &u, &Vector3::zeros(), 0.001);
                if x[ix::Z] < 0.0 {
                    x[ix::Z] = 0.0;
                    x[ix::VZ] = x[ix::VZ].max(0.0);
                }
            }
            *t += 0.01;
        };
        for _ in 0..50 {
            tick(&mut v, &mut x, &mut t);
        }
        v.request(Request::Arm).unwrap();
        v.request(Request::Takeoff {
            rel_alt_m: Some(2.0),
        })
        .unwrap();
        for _ in 0..400 {
            tick(&mut v, &mut x, &mut t);
        }
        v.take_notes();
        v.inject_panic = true;
        while v.inject_panic {
            tick(&mut v, &mut x, &mut t);
        }
        assert_eq!(v.control_stats().panics, 1);
        assert!(v.armed());
        let notes = v.take_notes();
        assert!(
            notes.iter().any(
                |n| matches!(n, Note::Text(t) if t.severity == Severity::Critical && t.text.contains("panicked"))
            ),
            "{notes:?}"
        );
        let cfg = v
            .take_rebuild_request()
            .expect("a fresh controller is built");
        let built = Controller::new(&cfg);
        v.install_cascade(cfg, built);
        for _ in 0..300 {
            tick(&mut v, &mut x, &mut t);
        }
        assert!(v.armed() && v.state() == State::Hold, "{:?}", v.state());
        assert!((x[ix::Z] - 2.0).abs() < 0.3, "z {}", x[ix::Z]);
        assert_eq!(v.control_stats().panics, 1);
    }
}
