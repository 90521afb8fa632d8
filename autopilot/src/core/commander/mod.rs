//! The commander: arming, flight modes and failsafes as one explicit state machine.
//!
//! [`transition`] is a pure function of (state, event, checks); every refusal carries the reason
//! that goes into the COMMAND_ACK / STATUSTEXT. The table test below walks every transition,
//! including the refused ones.

pub mod checks;
#[cfg(test)]
mod modes_table;

pub use checks::PreArm;

/// The commander's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Motors off. `selected` is the mode that arming will enter (reported in the heartbeat).
    Disarmed,
    /// Armed on the ground, idle, waiting for takeoff or a mission.
    ArmedOnGround,
    /// Climbing to the takeoff altitude.
    Takeoff,
    /// Holding a position in the air.
    Hold,
    /// Flying the mission.
    Mission,
    /// Returning to launch.
    Rtl,
    /// Landing where it is.
    Land,
    /// Touched down after a landing; disarms after `COM_DISARM_LAND`.
    Landed,
    /// Following an external setpoint stream (PX4 OFFBOARD).
    Offboard,
    /// Sticks command velocities, centred sticks hold position (PX4 POSCTL).
    Posctl,
    /// Sticks command climb rate and tilt, centred throttle holds altitude (PX4 ALTCTL).
    Altctl,
    /// Circling a centre (PX4 ORBIT, DO_ORBIT).
    Orbit,
    /// Following a FOLLOW_TARGET stream (PX4 AUTO_FOLLOW_TARGET).
    FollowTarget,
}

/// The PX4 flight modes we report and accept (main mode 4 = AUTO).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NavMode {
    /// AUTO_LOITER ("Hold").
    Hold,
    /// AUTO_MISSION.
    Mission,
    /// AUTO_RTL.
    Rtl,
    /// AUTO_LAND.
    Land,
    /// AUTO_TAKEOFF.
    Takeoff,
    /// OFFBOARD (main mode 6).
    Offboard,
    /// POSCTL (main mode 3).
    Posctl,
    /// ALTCTL (main mode 2).
    Altctl,
    /// POSCTL sub mode ORBIT (3, 1): how PX4 reports its orbit nav state.
    Orbit,
    /// AUTO_FOLLOW_TARGET (4, 8).
    FollowTarget,
}

impl NavMode {
    /// PX4 (main mode, sub mode), as px4_custom_mode.h numbers them: AUTO (4) with its sub
    /// modes, OFFBOARD (6, 0), POSCTL (3, 0) with ORBIT (3, 1), ALTCTL (2, 0).
    pub fn px4_mode(self) -> (u8, u8) {
        match self {
            NavMode::Posctl => (3, 0),
            NavMode::Orbit => (3, 1),
            NavMode::Altctl => (2, 0),
            NavMode::FollowTarget => (4, 8),
            NavMode::Takeoff => (4, 2),
            NavMode::Hold => (4, 3),
            NavMode::Mission => (4, 4),
            NavMode::Rtl => (4, 5),
            NavMode::Land => (4, 6),
            NavMode::Offboard => (6, 0),
        }
    }

    /// From PX4 main/sub mode, if we fly it.
    pub fn from_px4(main: u8, sub: u8) -> Option<Self> {
        match (main, sub) {
            (4, 2) => Some(NavMode::Takeoff),
            (4, 3) => Some(NavMode::Hold),
            (4, 4) => Some(NavMode::Mission),
            (4, 5) => Some(NavMode::Rtl),
            (4, 6) => Some(NavMode::Land),
            // PX4 ignores the sub mode of OFFBOARD.
            (6, _) => Some(NavMode::Offboard),
            (4, 8) => Some(NavMode::FollowTarget),
            // PX4's DO_SET_MODE: POSCTL sub mode ORBIT is the orbit nav state, other sub modes
            // (SLOW) are flown as POSCTL here; ALTCTL has none.
            (3, 1) => Some(NavMode::Orbit),
            (3, _) => Some(NavMode::Posctl),
            (2, _) => Some(NavMode::Altctl),
            _ => None,
        }
    }

    /// HEARTBEAT custom_mode (PX4 layout: main << 16 | sub << 24).
    pub fn custom_mode(self) -> u32 {
        let (main, sub) = self.px4_mode();
        ((main as u32) << 16) | ((sub as u32) << 24)
    }
}

/// Inputs to the state machine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// COMPONENT_ARM_DISARM p1=1.
    Arm,
    /// COMPONENT_ARM_DISARM p1=0; `force` with the magic 21196.
    Disarm {
        /// Disarm even in the air.
        force: bool,
    },
    /// NAV_TAKEOFF or AUTO_TAKEOFF.
    Takeoff,
    /// A mode request (DO_SET_MODE, SET_MODE, MISSION_START, NAV_LAND, NAV_RTL...).
    SetMode(NavMode),
    /// DO_REPOSITION: go to a point and hold there.
    Reposition,
    /// The takeoff altitude was reached.
    TakeoffDone,
    /// The mission finished in the air.
    MissionDoneInAir,
    /// The land detector (or the mission's own landing) says we are on the ground.
    TouchedDown,
    /// `COM_DISARM_LAND` elapsed after touchdown.
    DisarmDelayElapsed,
    /// Ground-station link lost during a mission, with the configured action.
    GcsLost(GcsLossAction),
    /// The plant link is gone: nothing we command arrives.
    PlantLost,
    /// The offboard setpoint stream went stale (`COM_OF_LOSS_T`), with `COM_OBL_RC_ACT`.
    OffboardLost(OffboardLossAction),
    /// The sticks went stale in a stick mode (`COM_RC_LOSS_T`), with `NAV_RCL_ACT`.
    ManualControlLost(ManualLossAction),
}

/// What a stick mode does when its sticks are lost (`NAV_RCL_ACT`, PX4's values).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ManualLossAction {
    /// Hold position (1; 0 "disabled" too: a stick mode cannot fly on without sticks).
    Hold,
    /// Return to launch (2, PX4's default).
    ReturnToLaunch,
    /// Land in place (3).
    Land,
    /// Flight termination: motors off (5).
    Terminate,
    /// Disarm (6).
    Disarm,
}

/// What to do when the offboard stream is lost (`COM_OBL_RC_ACT`, PX4's values). Without sticks
/// PX4's position / altitude / manual fallbacks all end up holding position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OffboardLossAction {
    /// Hold position (0 position, 1 altitude, 2 manual, 5 hold).
    Hold,
    /// Return to launch (3).
    ReturnToLaunch,
    /// Land in place (4).
    Land,
}

/// What to do when the ground-station link is lost during a mission (`NAV_DLL_ACT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GcsLossAction {
    /// Keep flying the mission.
    Continue,
    /// Return to launch.
    ReturnToLaunch,
    /// Land in place.
    Land,
}

/// Why an event was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Denied {
    /// A pre-arm check failed.
    #[error("arming refused: {0}")]
    PreArm(String),
    /// Disarming in the air without force.
    #[error("disarm refused: vehicle in the air")]
    InAir,
    /// Needs to be armed.
    #[error("{0} refused: not armed")]
    NotArmed(&'static str),
    /// Needs to be flying.
    #[error("{0} refused: vehicle on the ground")]
    OnGround(&'static str),
    /// No mission stored.
    #[error("mission refused: no mission uploaded")]
    NoMission,
    /// A target beyond a limit (DO_REPOSITION further from home than `MIS_DIST_MAX`).
    #[error("{what} refused: {why}")]
    OutOfRange {
        /// What was refused.
        what: &'static str,
        /// The limit and by how much.
        why: String,
    },
    /// OFFBOARD needs a fresh setpoint stream (PX4 answers TEMPORARILY_REJECTED).
    #[error("{0} refused: no offboard setpoint stream (send setpoints first)")]
    NoOffboardSignal(&'static str),
    /// POSCTL / ALTCTL need fresh sticks (PX4: "manual control lost", TEMPORARILY_REJECTED).
    #[error("{0} refused: no manual control input (send MANUAL_CONTROL first)")]
    NoManualControl(&'static str),
}

/// Everything the transitions look at besides the state.
#[derive(Clone, Debug, PartialEq)]
pub struct Context {
    /// Pre-arm checks.
    pub prearm: PreArm,
    /// A mission is stored.
    pub has_mission: bool,
    /// A valid offboard setpoint arrived within `COM_OF_LOSS_T`.
    pub offboard_signal: bool,
    /// MANUAL_CONTROL arrived within `COM_RC_LOSS_T` (and `COM_RC_IN_MODE` takes it).
    pub manual_control: bool,
}

/// The result of an accepted event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Next {
    /// New state.
    pub state: State,
    /// New selected mode (what the heartbeat reports).
    pub mode: NavMode,
}

/// The transition function.
pub fn transition(state: State, mode: NavMode, ev: Event, ctx: &Context) -> Result<Next, Denied> {
    use State::*;
    let next = |state, mode| Ok(Next { state, mode });
    match ev {
        Event::Arm => match state {
            Disarmed => {
                ctx.prearm.check().map_err(Denied::PreArm)?;
                match mode {
                    NavMode::Mission if ctx.has_mission => next(Mission, NavMode::Mission),
                    NavMode::Takeoff => next(Takeoff, NavMode::Takeoff),
                    // PX4: arming in OFFBOARD needs the stream (the mode must be able to run).
                    NavMode::Offboard if !ctx.offboard_signal => {
                        Err(Denied::NoOffboardSignal("arming in offboard"))
                    }
                    NavMode::Offboard => next(Offboard, NavMode::Offboard),
                    // PX4: a stick mode needs its sticks to arm; armed, throttle takes off.
                    NavMode::Posctl | NavMode::Altctl if !ctx.manual_control => {
                        Err(Denied::NoManualControl("arming in a stick mode"))
                    }
                    NavMode::Posctl => next(Posctl, NavMode::Posctl),
                    NavMode::Altctl => next(Altctl, NavMode::Altctl),
                    _ => next(ArmedOnGround, NavMode::Hold),
                }
            }
            _ => next(state, mode), // already armed: idempotent
        },
        Event::Disarm { force } => match state {
            Disarmed => next(Disarmed, mode),
            ArmedOnGround | Landed => next(Disarmed, NavMode::Hold),
            _ if force => next(Disarmed, NavMode::Hold),
            _ => Err(Denied::InAir),
        },
        Event::Takeoff => match state {
            Disarmed => Err(Denied::NotArmed("takeoff")),
            ArmedOnGround | Landed | Takeoff | Hold => next(Takeoff, NavMode::Takeoff),
            Mission | Rtl | Land | Offboard => next(Takeoff, NavMode::Takeoff),
            Posctl | Altctl | Orbit | FollowTarget => next(Takeoff, NavMode::Takeoff),
        },
        Event::SetMode(m) => set_mode(state, m, ctx),
        Event::Reposition => match state {
            Disarmed => Err(Denied::NotArmed("reposition")),
            ArmedOnGround | Landed => Err(Denied::OnGround("reposition")),
            _ => next(Hold, NavMode::Hold),
        },
        Event::TakeoffDone => match state {
            Takeoff => next(Hold, NavMode::Hold),
            _ => next(state, mode),
        },
        Event::MissionDoneInAir => match state {
            Mission => next(Hold, NavMode::Hold),
            _ => next(state, mode),
        },
        Event::TouchedDown => match state {
            Land | Rtl | Mission | Offboard | Posctl | Altctl => next(Landed, mode),
            _ => next(state, mode),
        },
        Event::DisarmDelayElapsed => match state {
            Landed => next(Disarmed, NavMode::Hold),
            _ => next(state, mode),
        },
        Event::GcsLost(action) => match (state, action) {
            (Mission, GcsLossAction::ReturnToLaunch) => next(Rtl, NavMode::Rtl),
            (Mission, GcsLossAction::Land) => next(Land, NavMode::Land),
            _ => next(state, mode),
        },
        Event::OffboardLost(action) => match (state, action) {
            (Offboard, OffboardLossAction::Hold) => next(Hold, NavMode::Hold),
            (Offboard, OffboardLossAction::ReturnToLaunch) => next(Rtl, NavMode::Rtl),
            (Offboard, OffboardLossAction::Land) => next(Land, NavMode::Land),
            _ => next(state, mode),
        },
        Event::ManualControlLost(action) => match (state, action) {
            (Posctl | Altctl, ManualLossAction::Hold) => next(Hold, NavMode::Hold),
            (Posctl | Altctl, ManualLossAction::ReturnToLaunch) => next(Rtl, NavMode::Rtl),
            (Posctl | Altctl, ManualLossAction::Land) => next(Land, NavMode::Land),
            (Posctl | Altctl, ManualLossAction::Terminate | ManualLossAction::Disarm) => {
                next(Disarmed, NavMode::Hold)
            }
            _ => next(state, mode),
        },
        Event::PlantLost => {
            // Nothing we command reaches the plant: stop commanding (disarm) and report, in
            // the air too (there is nothing else left to do).
            next(Disarmed, NavMode::Hold)
        }
    }
}

/// A mode request (what PX4's commander allows in each state).
fn set_mode(state: State, m: NavMode, ctx: &Context) -> Result<Next, Denied> {
    use State::*;
    let next = |state, mode| Ok(Next { state, mode });
    match (state, m) {
        (_, NavMode::Mission) if !ctx.has_mission => Err(Denied::NoMission),
        (Disarmed, NavMode::Rtl | NavMode::Land) => Err(Denied::NotArmed("mode change")),
        // Orbit and follow-me fly from the air only.
        (Disarmed, NavMode::Orbit) => Err(Denied::NotArmed("orbit")),
        (Disarmed, NavMode::FollowTarget) => Err(Denied::NotArmed("follow target")),
        (ArmedOnGround | Landed, NavMode::Orbit) => Err(Denied::OnGround("orbit")),
        (ArmedOnGround | Landed, NavMode::FollowTarget) => Err(Denied::OnGround("follow target")),
        // PX4 always allows a mode change while disarmed (arming checks the stream).
        (Disarmed, m) => next(Disarmed, m),
        (_, NavMode::Offboard) if !ctx.offboard_signal => Err(Denied::NoOffboardSignal("offboard")),
        (_, NavMode::Offboard) => next(Offboard, NavMode::Offboard),
        (_, NavMode::Posctl | NavMode::Altctl) if !ctx.manual_control => {
            Err(Denied::NoManualControl(if m == NavMode::Posctl {
                "position mode"
            } else {
                "altitude mode"
            }))
        }
        (_, NavMode::Posctl) => next(Posctl, NavMode::Posctl),
        (_, NavMode::Altctl) => next(Altctl, NavMode::Altctl),
        (_, NavMode::Orbit) => next(Orbit, NavMode::Orbit),
        (_, NavMode::FollowTarget) => next(FollowTarget, NavMode::FollowTarget),
        (_, NavMode::Takeoff) => next(Takeoff, NavMode::Takeoff),
        (_, NavMode::Mission) => next(Mission, NavMode::Mission),
        (ArmedOnGround | Landed, NavMode::Hold) => next(state, NavMode::Hold),
        (ArmedOnGround | Landed, NavMode::Rtl) => Err(Denied::OnGround("return to launch")),
        (ArmedOnGround | Landed, NavMode::Land) => next(Landed, NavMode::Land),
        (_, NavMode::Hold) => next(Hold, NavMode::Hold),
        (_, NavMode::Rtl) => next(Rtl, NavMode::Rtl),
        (_, NavMode::Land) => next(Land, NavMode::Land),
    }
}

/// The landed state for EXTENDED_SYS_STATE (never "undefined").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandedState {
    /// MAV_LANDED_STATE_ON_GROUND.
    OnGround,
    /// MAV_LANDED_STATE_IN_AIR.
    InAir,
    /// MAV_LANDED_STATE_TAKEOFF.
    Takeoff,
    /// MAV_LANDED_STATE_LANDING.
    Landing,
}

impl State {
    /// Armed?
    pub fn armed(self) -> bool {
        self != State::Disarmed
    }

    /// Landed state given whether the current activity is a landing.
    pub fn landed_state(self, landing: bool) -> LandedState {
        match self {
            State::Disarmed | State::ArmedOnGround | State::Landed => LandedState::OnGround,
            State::Takeoff => LandedState::Takeoff,
            State::Land => LandedState::Landing,
            _ if landing => LandedState::Landing,
            _ => LandedState::InAir,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use NavMode as M;
    use State::*;

    fn ctx(armable: bool, has_mission: bool) -> Context {
        let mut prearm = PreArm::all_ok();
        if !armable {
            prearm.home_set = false;
        }
        Context {
            prearm,
            has_mission,
            offboard_signal: false,
            manual_control: false,
        }
    }

    fn with_stream(mut c: Context) -> Context {
        c.offboard_signal = true;
        c
    }

    type Row = (
        &'static str,
        State,
        NavMode,
        Event,
        bool,
        bool,
        Result<(State, NavMode), ()>,
    );

    #[test]
    fn transition_table() {
        let rows: Vec<Row> = vec![
            (
                "arm from disarmed",
                Disarmed,
                M::Hold,
                Event::Arm,
                true,
                false,
                Ok((ArmedOnGround, M::Hold)),
            ),
            (
                "arm refused by pre-arm check",
                Disarmed,
                M::Hold,
                Event::Arm,
                false,
                false,
                Err(()),
            ),
            (
                "arm in mission mode starts it",
                Disarmed,
                M::Mission,
                Event::Arm,
                true,
                true,
                Ok((Mission, M::Mission)),
            ),
            (
                "arm in takeoff mode takes off",
                Disarmed,
                M::Takeoff,
                Event::Arm,
                true,
                false,
                Ok((Takeoff, M::Takeoff)),
            ),
            (
                "arm when armed is idempotent",
                Hold,
                M::Hold,
                Event::Arm,
                true,
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "disarm on ground",
                ArmedOnGround,
                M::Hold,
                Event::Disarm { force: false },
                true,
                false,
                Ok((Disarmed, M::Hold)),
            ),
            (
                "disarm in air refused",
                Hold,
                M::Hold,
                Event::Disarm { force: false },
                true,
                false,
                Err(()),
            ),
            (
                "forced disarm in air",
                Mission,
                M::Mission,
                Event::Disarm { force: true },
                true,
                true,
                Ok((Disarmed, M::Hold)),
            ),
            (
                "disarm when disarmed is idempotent",
                Disarmed,
                M::Hold,
                Event::Disarm { force: false },
                true,
                false,
                Ok((Disarmed, M::Hold)),
            ),
            (
                "takeoff when disarmed refused",
                Disarmed,
                M::Hold,
                Event::Takeoff,
                true,
                false,
                Err(()),
            ),
            (
                "takeoff from ground",
                ArmedOnGround,
                M::Hold,
                Event::Takeoff,
                true,
                false,
                Ok((Takeoff, M::Takeoff)),
            ),
            (
                "takeoff resend idempotent",
                Takeoff,
                M::Takeoff,
                Event::Takeoff,
                true,
                false,
                Ok((Takeoff, M::Takeoff)),
            ),
            (
                "takeoff done -> hold",
                Takeoff,
                M::Takeoff,
                Event::TakeoffDone,
                true,
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "mission without mission refused",
                Hold,
                M::Hold,
                Event::SetMode(M::Mission),
                true,
                false,
                Err(()),
            ),
            (
                "mission from hold",
                Hold,
                M::Hold,
                Event::SetMode(M::Mission),
                true,
                true,
                Ok((Mission, M::Mission)),
            ),
            (
                "mission from ground (takes off)",
                ArmedOnGround,
                M::Hold,
                Event::SetMode(M::Mission),
                true,
                true,
                Ok((Mission, M::Mission)),
            ),
            (
                "select mission while disarmed",
                Disarmed,
                M::Hold,
                Event::SetMode(M::Mission),
                true,
                true,
                Ok((Disarmed, M::Mission)),
            ),
            (
                "rtl while disarmed refused",
                Disarmed,
                M::Hold,
                Event::SetMode(M::Rtl),
                true,
                false,
                Err(()),
            ),
            (
                "land while disarmed refused",
                Disarmed,
                M::Hold,
                Event::SetMode(M::Land),
                true,
                false,
                Err(()),
            ),
            (
                "rtl on ground refused",
                ArmedOnGround,
                M::Hold,
                Event::SetMode(M::Rtl),
                true,
                false,
                Err(()),
            ),
            (
                "land on ground -> landed",
                ArmedOnGround,
                M::Hold,
                Event::SetMode(M::Land),
                true,
                false,
                Ok((Landed, M::Land)),
            ),
            (
                "hold on ground stays on ground",
                ArmedOnGround,
                M::Hold,
                Event::SetMode(M::Hold),
                true,
                false,
                Ok((ArmedOnGround, M::Hold)),
            ),
            (
                "hold from mission (pause)",
                Mission,
                M::Mission,
                Event::SetMode(M::Hold),
                true,
                true,
                Ok((Hold, M::Hold)),
            ),
            (
                "rtl from mission",
                Mission,
                M::Mission,
                Event::SetMode(M::Rtl),
                true,
                true,
                Ok((Rtl, M::Rtl)),
            ),
            (
                "land from hold",
                Hold,
                M::Hold,
                Event::SetMode(M::Land),
                true,
                false,
                Ok((Land, M::Land)),
            ),
            (
                "reposition in air -> hold",
                Mission,
                M::Mission,
                Event::Reposition,
                true,
                true,
                Ok((Hold, M::Hold)),
            ),
            (
                "reposition on ground refused",
                ArmedOnGround,
                M::Hold,
                Event::Reposition,
                true,
                false,
                Err(()),
            ),
            (
                "reposition disarmed refused",
                Disarmed,
                M::Hold,
                Event::Reposition,
                true,
                false,
                Err(()),
            ),
            (
                "mission done in air -> hold",
                Mission,
                M::Mission,
                Event::MissionDoneInAir,
                true,
                true,
                Ok((Hold, M::Hold)),
            ),
            (
                "touchdown in land",
                Land,
                M::Land,
                Event::TouchedDown,
                true,
                false,
                Ok((Landed, M::Land)),
            ),
            (
                "touchdown in rtl",
                Rtl,
                M::Rtl,
                Event::TouchedDown,
                true,
                false,
                Ok((Landed, M::Rtl)),
            ),
            (
                "touchdown in mission (land item)",
                Mission,
                M::Mission,
                Event::TouchedDown,
                true,
                true,
                Ok((Landed, M::Mission)),
            ),
            (
                "touchdown ignored in hold",
                Hold,
                M::Hold,
                Event::TouchedDown,
                true,
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "auto-disarm after landing",
                Landed,
                M::Land,
                Event::DisarmDelayElapsed,
                true,
                false,
                Ok((Disarmed, M::Hold)),
            ),
            (
                "disarm delay ignored elsewhere",
                Hold,
                M::Hold,
                Event::DisarmDelayElapsed,
                true,
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "gcs lost in mission -> rtl",
                Mission,
                M::Mission,
                Event::GcsLost(GcsLossAction::ReturnToLaunch),
                true,
                true,
                Ok((Rtl, M::Rtl)),
            ),
            (
                "gcs lost in mission -> land",
                Mission,
                M::Mission,
                Event::GcsLost(GcsLossAction::Land),
                true,
                true,
                Ok((Land, M::Land)),
            ),
            (
                "gcs lost in mission -> continue",
                Mission,
                M::Mission,
                Event::GcsLost(GcsLossAction::Continue),
                true,
                true,
                Ok((Mission, M::Mission)),
            ),
            (
                "gcs lost in hold ignored",
                Hold,
                M::Hold,
                Event::GcsLost(GcsLossAction::Land),
                true,
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "plant lost disarms",
                Mission,
                M::Mission,
                Event::PlantLost,
                true,
                true,
                Ok((Disarmed, M::Hold)),
            ),
        ];
        for (what, s, m, ev, armable, mission, want) in rows {
            let got = transition(s, m, ev, &ctx(armable, mission))
                .map(|n| (n.state, n.mode))
                .map_err(|_| ());
            assert_eq!(got, want, "{what}");
        }
    }

    #[test]
    fn refusals_say_why() {
        let e = transition(Disarmed, M::Hold, Event::Arm, &ctx(false, false)).unwrap_err();
        assert!(e.to_string().contains("home"), "{e}");
        let e =
            transition(Hold, M::Hold, Event::SetMode(M::Mission), &ctx(true, false)).unwrap_err();
        assert_eq!(e, Denied::NoMission);
    }

    #[test]
    fn px4_custom_modes_round_trip() {
        for m in [
            M::Hold,
            M::Mission,
            M::Rtl,
            M::Land,
            M::Takeoff,
            M::Offboard,
        ] {
            let c = m.custom_mode();
            assert_eq!(
                NavMode::from_px4(((c >> 16) & 0xff) as u8, (c >> 24) as u8),
                Some(m)
            );
        }
        assert_eq!(M::Mission.custom_mode(), 67371008);
        assert_eq!(M::Hold.custom_mode(), 50593792);
        assert_eq!(M::Offboard.custom_mode(), 393216);
        assert_eq!(NavMode::from_px4(6, 0), Some(M::Offboard));
        assert_eq!(NavMode::from_px4(6, 3), Some(M::Offboard));
    }

    /// (what, state, mode, event, stream fresh, expected) for OFFBOARD, PX4's rules.
    type OffRow = (
        &'static str,
        State,
        NavMode,
        Event,
        bool,
        Result<(State, NavMode), Denied>,
    );

    #[test]
    fn offboard_transition_table() {
        use OffboardLossAction as L;
        let no = |w| Err(Denied::NoOffboardSignal(w));
        let rows: Vec<OffRow> = vec![
            (
                "select offboard while disarmed (PX4 always allows)",
                Disarmed,
                M::Hold,
                Event::SetMode(M::Offboard),
                false,
                Ok((Disarmed, M::Offboard)),
            ),
            (
                "arm in offboard without a stream",
                Disarmed,
                M::Offboard,
                Event::Arm,
                false,
                no("arming in offboard"),
            ),
            (
                "arm in offboard with a stream",
                Disarmed,
                M::Offboard,
                Event::Arm,
                true,
                Ok((Offboard, M::Offboard)),
            ),
            (
                "offboard on the ground without a stream",
                ArmedOnGround,
                M::Hold,
                Event::SetMode(M::Offboard),
                false,
                no("offboard"),
            ),
            (
                "offboard on the ground with a stream (takes off to it)",
                ArmedOnGround,
                M::Hold,
                Event::SetMode(M::Offboard),
                true,
                Ok((Offboard, M::Offboard)),
            ),
            (
                "offboard from hold without a stream",
                Hold,
                M::Hold,
                Event::SetMode(M::Offboard),
                false,
                no("offboard"),
            ),
            (
                "offboard from hold",
                Hold,
                M::Hold,
                Event::SetMode(M::Offboard),
                true,
                Ok((Offboard, M::Offboard)),
            ),
            (
                "offboard from mission",
                Mission,
                M::Mission,
                Event::SetMode(M::Offboard),
                true,
                Ok((Offboard, M::Offboard)),
            ),
            (
                "offboard from rtl",
                Rtl,
                M::Rtl,
                Event::SetMode(M::Offboard),
                true,
                Ok((Offboard, M::Offboard)),
            ),
            (
                "stop: offboard -> hold",
                Offboard,
                M::Offboard,
                Event::SetMode(M::Hold),
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "land from offboard",
                Offboard,
                M::Offboard,
                Event::SetMode(M::Land),
                false,
                Ok((Land, M::Land)),
            ),
            (
                "rtl from offboard",
                Offboard,
                M::Offboard,
                Event::SetMode(M::Rtl),
                false,
                Ok((Rtl, M::Rtl)),
            ),
            (
                "takeoff from offboard",
                Offboard,
                M::Offboard,
                Event::Takeoff,
                false,
                Ok((Takeoff, M::Takeoff)),
            ),
            (
                "reposition from offboard",
                Offboard,
                M::Offboard,
                Event::Reposition,
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "disarm in offboard in the air refused",
                Offboard,
                M::Offboard,
                Event::Disarm { force: false },
                true,
                Err(Denied::InAir),
            ),
            (
                "stream lost -> hold (COM_OBL_RC_ACT 0/1/2/5)",
                Offboard,
                M::Offboard,
                Event::OffboardLost(L::Hold),
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "stream lost -> land (4)",
                Offboard,
                M::Offboard,
                Event::OffboardLost(L::Land),
                false,
                Ok((Land, M::Land)),
            ),
            (
                "stream lost -> rtl (3)",
                Offboard,
                M::Offboard,
                Event::OffboardLost(L::ReturnToLaunch),
                false,
                Ok((Rtl, M::Rtl)),
            ),
            (
                "stream lost outside offboard ignored",
                Hold,
                M::Hold,
                Event::OffboardLost(L::Land),
                false,
                Ok((Hold, M::Hold)),
            ),
            (
                "touchdown in offboard (descended onto the ground)",
                Offboard,
                M::Offboard,
                Event::TouchedDown,
                true,
                Ok((Landed, M::Offboard)),
            ),
            (
                "landed in offboard auto-disarms",
                Landed,
                M::Offboard,
                Event::DisarmDelayElapsed,
                false,
                Ok((Disarmed, M::Hold)),
            ),
            (
                "plant lost in offboard disarms",
                Offboard,
                M::Offboard,
                Event::PlantLost,
                true,
                Ok((Disarmed, M::Hold)),
            ),
        ];
        for (what, s, m, ev, fresh, want) in rows {
            let c = if fresh {
                with_stream(ctx(true, false))
            } else {
                ctx(true, false)
            };
            let got = transition(s, m, ev, &c).map(|n| (n.state, n.mode));
            assert_eq!(got, want, "{what}");
        }
        assert!(Denied::NoOffboardSignal("offboard")
            .to_string()
            .contains("setpoint"));
    }

    #[test]
    fn landed_state_is_never_undefined() {
        assert_eq!(Disarmed.landed_state(false), LandedState::OnGround);
        assert_eq!(Takeoff.landed_state(false), LandedState::Takeoff);
        assert_eq!(Mission.landed_state(true), LandedState::Landing);
        assert_eq!(Hold.landed_state(false), LandedState::InAir);
    }
}
