//! The table test of the stick, orbit and follow-target modes (PX4's rules: POSCTL / ALTCTL need
//! manual control to be entered or armed in, orbit and follow-me fly from the air, a stick
//! mode's lost sticks are `NAV_RCL_ACT`).

use super::*;
use ManualLossAction as L;
use NavMode as M;
use State::*;

/// (what, state, mode, event, sticks fresh, expected)
type Row = (
    &'static str,
    State,
    NavMode,
    Event,
    bool,
    Result<(State, NavMode), Denied>,
);

fn ctx(sticks: bool) -> Context {
    Context {
        prearm: PreArm::all_ok(),
        has_mission: true,
        offboard_signal: false,
        manual_control: sticks,
    }
}

#[test]
fn stick_orbit_and_follow_transition_table() {
    let set = Event::SetMode;
    let no = |w| Err(Denied::NoManualControl(w));
    #[rustfmt::skip]
    let rows: Vec<Row> = vec![
        // Position / altitude mode.
        ("select position mode while disarmed (PX4 allows)", Disarmed, M::Hold, set(M::Posctl), false, Ok((Disarmed, M::Posctl))),
        ("arm in position mode without sticks", Disarmed, M::Posctl, Event::Arm, false, no("arming in a stick mode")),
        ("arm in altitude mode without sticks", Disarmed, M::Altctl, Event::Arm, false, no("arming in a stick mode")),
        ("arm in position mode with sticks (on the ground, throttle takes off)", Disarmed, M::Posctl, Event::Arm, true, Ok((Posctl, M::Posctl))),
        ("arm in altitude mode with sticks", Disarmed, M::Altctl, Event::Arm, true, Ok((Altctl, M::Altctl))),
        ("position mode from hold without sticks", Hold, M::Hold, set(M::Posctl), false, no("position mode")),
        ("altitude mode from hold without sticks", Hold, M::Hold, set(M::Altctl), false, no("altitude mode")),
        ("position mode from hold", Hold, M::Hold, set(M::Posctl), true, Ok((Posctl, M::Posctl))),
        ("position mode from the ground", ArmedOnGround, M::Hold, set(M::Posctl), true, Ok((Posctl, M::Posctl))),
        ("altitude mode from mission", Mission, M::Mission, set(M::Altctl), true, Ok((Altctl, M::Altctl))),
        ("position -> altitude", Posctl, M::Posctl, set(M::Altctl), true, Ok((Altctl, M::Altctl))),
        ("position -> hold", Posctl, M::Posctl, set(M::Hold), false, Ok((Hold, M::Hold))),
        ("position -> mission", Posctl, M::Posctl, set(M::Mission), false, Ok((Mission, M::Mission))),
        ("position -> takeoff", Posctl, M::Posctl, Event::Takeoff, false, Ok((Takeoff, M::Takeoff))),
        ("reposition from position mode", Posctl, M::Posctl, Event::Reposition, true, Ok((Hold, M::Hold))),
        ("disarm in position mode in the air refused", Posctl, M::Posctl, Event::Disarm { force: false }, true, Err(Denied::InAir)),
        ("throttle down onto the ground", Posctl, M::Posctl, Event::TouchedDown, true, Ok((Landed, M::Posctl))),
        ("landed in altitude mode", Altctl, M::Altctl, Event::TouchedDown, true, Ok((Landed, M::Altctl))),
        // NAV_RCL_ACT.
        ("sticks lost -> hold (1, 0)", Posctl, M::Posctl, Event::ManualControlLost(L::Hold), false, Ok((Hold, M::Hold))),
        ("sticks lost -> return (2)", Posctl, M::Posctl, Event::ManualControlLost(L::ReturnToLaunch), false, Ok((Rtl, M::Rtl))),
        ("sticks lost -> land (3)", Altctl, M::Altctl, Event::ManualControlLost(L::Land), false, Ok((Land, M::Land))),
        ("sticks lost -> terminate (5)", Posctl, M::Posctl, Event::ManualControlLost(L::Terminate), false, Ok((Disarmed, M::Hold))),
        ("sticks lost -> disarm (6)", Altctl, M::Altctl, Event::ManualControlLost(L::Disarm), false, Ok((Disarmed, M::Hold))),
        ("sticks lost outside a stick mode ignored", Mission, M::Mission, Event::ManualControlLost(L::Land), false, Ok((Mission, M::Mission))),
        // Orbit.
        ("orbit while disarmed", Disarmed, M::Hold, set(M::Orbit), false, Err(Denied::NotArmed("orbit"))),
        ("orbit on the ground", ArmedOnGround, M::Hold, set(M::Orbit), false, Err(Denied::OnGround("orbit"))),
        ("orbit from hold", Hold, M::Hold, set(M::Orbit), false, Ok((Orbit, M::Orbit))),
        ("orbit from takeoff", Takeoff, M::Takeoff, set(M::Orbit), false, Ok((Orbit, M::Orbit))),
        ("orbit from mission", Mission, M::Mission, set(M::Orbit), false, Ok((Orbit, M::Orbit))),
        ("orbit from position mode", Posctl, M::Posctl, set(M::Orbit), true, Ok((Orbit, M::Orbit))),
        ("hold from orbit", Orbit, M::Orbit, set(M::Hold), false, Ok((Hold, M::Hold))),
        ("rtl from orbit", Orbit, M::Orbit, set(M::Rtl), false, Ok((Rtl, M::Rtl))),
        ("reposition from orbit", Orbit, M::Orbit, Event::Reposition, false, Ok((Hold, M::Hold))),
        ("touchdown ignored in orbit", Orbit, M::Orbit, Event::TouchedDown, false, Ok((Orbit, M::Orbit))),
        // Follow target.
        ("follow target while disarmed", Disarmed, M::Hold, set(M::FollowTarget), false, Err(Denied::NotArmed("follow target"))),
        ("follow target on the ground", Landed, M::Land, set(M::FollowTarget), false, Err(Denied::OnGround("follow target"))),
        ("follow target from hold", Hold, M::Hold, set(M::FollowTarget), false, Ok((FollowTarget, M::FollowTarget))),
        ("hold from follow target (MAVSDK stop)", FollowTarget, M::FollowTarget, set(M::Hold), false, Ok((Hold, M::Hold))),
        ("land from follow target", FollowTarget, M::FollowTarget, set(M::Land), false, Ok((Land, M::Land))),
        ("plant lost in follow target disarms", FollowTarget, M::FollowTarget, Event::PlantLost, false, Ok((Disarmed, M::Hold))),
    ];
    for (what, s, m, ev, sticks, want) in rows {
        let got = transition(s, m, ev, &ctx(sticks)).map(|n| (n.state, n.mode));
        assert_eq!(got, want, "{what}");
    }
    assert!(Denied::NoManualControl("position mode")
        .to_string()
        .contains("MANUAL_CONTROL"));
}

/// PX4's custom modes for the new modes, both ways (px4_custom_mode.h).
#[test]
fn px4_custom_modes_of_the_new_modes() {
    for (m, main, sub, custom) in [
        (M::Posctl, 3, 0, 3u32 << 16),
        (M::Orbit, 3, 1, (3 << 16) | (1 << 24)),
        (M::Altctl, 2, 0, 2 << 16),
        (M::FollowTarget, 4, 8, (4 << 16) | (8 << 24)),
    ] {
        assert_eq!(m.px4_mode(), (main, sub));
        assert_eq!(m.custom_mode(), custom);
        assert_eq!(NavMode::from_px4(main, sub), Some(m));
    }
    // POSCTL's SLOW sub mode is flown as POSCTL.
    assert_eq!(NavMode::from_px4(3, 2), Some(M::Posctl));
}
