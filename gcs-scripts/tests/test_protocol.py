"""The ground-station side of the MAVLink surface with pymavlink on the GCS port: streams,
mission upload/download, parameters (and their persistence across a restart), refusals."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mpc_gcs import missions as M
from mpc_gcs.link import MAV_PARAM_TYPE_REAL32, Link, mav

STREAMS = [
    "HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED",
    "ATTITUDE", "ATTITUDE_QUATERNION", "GPS_RAW_INT", "BATTERY_STATUS", "VFR_HUD", "MISSION_CURRENT",
    "NAMED_VALUE_FLOAT",
]


@pytest.fixture
def sim(make_sim):
    """Real time x2: nothing here flies, and in fast lockstep the vehicle-time streams arrive
    faster than pure-Python pymavlink parses them, so replies queue behind a backlog."""
    return make_sim(realtime=True, speed=2.0)


@pytest.fixture
def gcs(sim):
    link = Link(sim.gcs_url)
    link.wait_heartbeat(30.0)
    yield link
    link.close()


def test_a_quadrotor_heartbeat_and_every_stream(gcs, sim):
    hb = gcs.last["HEARTBEAT"]
    assert (hb.type, hb.autopilot) == (mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4)
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.get_srcSystem() == sim.system_id and hb.get_srcComponent() == 1
    gcs.spin_wall(3.0)  # stream rates are wall-clock (0.5 Hz for the slowest)
    missing = [s for s in STREAMS if s not in gcs.last]
    assert not missing, f"not streamed on the GCS link: {missing}"
    t0 = gcs.last["ATTITUDE_QUATERNION"].time_boot_ms
    gcs.spin_wall(0.5)
    assert gcs.last["ATTITUDE_QUATERNION"].time_boot_ms > t0, "time_boot_ms does not advance"


def test_position_and_home_are_the_plants_home_at_rest(gcs):
    """The plant starts landed at its --home (EPFL); the autopilot must say the same."""
    from mpc_gcs.geo import EPFL, GeoPoint

    # TEMPORARILY_REJECTED is the right answer until the first plant state set home.
    for _ in range(20):
        if gcs.command_long(mav.MAV_CMD_REQUEST_MESSAGE, 242) == mav.MAV_RESULT_ACCEPTED:
            break
        gcs.spin_wall(0.25)
    home = gcs.wait_wall("HOME_POSITION", lambda m: True, 3.0, types=["HOME_POSITION"])
    gcs.spin_wall(0.5)
    gpi = gcs.last["GLOBAL_POSITION_INT"]
    for what, lat, lon, alt in (
        ("HOME_POSITION", home.latitude, home.longitude, home.altitude),
        ("GLOBAL_POSITION_INT", gpi.lat, gpi.lon, gpi.alt),
    ):
        e, n, u = GeoPoint(lat * 1e-7, lon * 1e-7, alt * 1e-3).to_local_enu(EPFL)
        assert max(abs(e), abs(n), abs(u)) < 0.05, f"{what} is ({e:.1f}, {n:.1f}, {u:.1f}) m ENU from the plant's home"


def test_mission_upload_download_round_trip(gcs):
    items = M.load("letters").items
    assert gcs.mission_upload(items) == mav.MAV_MISSION_ACCEPTED
    back = gcs.mission_download()
    assert len(back) == len(items)
    for k, (a, b) in enumerate(zip(items, back)):
        assert (a.command, a.frame, a.autocontinue) == (b.command, b.frame, b.autocontinue), f"item {k}"
        for u, v, what in zip(a.params()[:4], b.params()[:4], ("p1", "p2", "p3", "p4")):
            same = (math.isnan(u) and math.isnan(v)) or abs(u - v) < 1e-6
            assert same, f"item {k} {what}: uploaded {u}, downloaded {v}"
        if a.frame in (3, 6):
            assert abs(a.x - b.x) < 1.5e-7 and abs(a.y - b.y) < 1.5e-7, f"item {k} position"
            assert abs(a.z - b.z) < 1e-5, f"item {k} altitude"


def test_parameters_set_get_and_persist_across_a_restart(sim):
    link = Link(sim.gcs_url)
    link.wait_heartbeat(30.0)
    params = link.param_list()
    assert "MIS_TAKEOFF_ALT" in params and params["MIS_TAKEOFF_ALT"].type == MAV_PARAM_TYPE_REAL32
    old = params["MPC_XY_CRUISE"].value
    new = 1.25 if abs(old - 1.25) > 1e-3 else 1.5
    echo = link.param_set("MPC_XY_CRUISE", new)
    assert abs(echo.value - new) < 1e-6, f"PARAM_VALUE echo {echo.value}, asked {new}"
    assert abs(link.param_get("MPC_XY_CRUISE").value - new) < 1e-6
    link.close()

    sim.restart_autopilot()
    link = Link(sim.gcs_url)
    link.wait_heartbeat(30.0)
    assert abs(link.param_get("MPC_XY_CRUISE").value - new) < 1e-6, "not persisted across the restart"
    link.close()


def test_nan_and_out_of_range_parameters_echo_the_old_value(gcs):
    old = gcs.param_get("MIS_TAKEOFF_ALT").value
    for bad in (math.nan, math.inf, -5.0, 1e9):
        echo = gcs.param_set("MIS_TAKEOFF_ALT", bad)
        assert abs(echo.value - old) < 1e-6, f"PARAM_SET {bad}: echo {echo.value}, old value {old}"
    assert abs(gcs.param_get("MIS_TAKEOFF_ALT").value - old) < 1e-6


def test_a_bad_waypoint_is_refused_and_the_stored_mission_kept(gcs):
    good = M.load("square").items
    assert gcs.mission_upload(good) == mav.MAV_MISSION_ACCEPTED
    n_text = len(gcs.statustexts)
    bad = list(good)
    bad[2] = replace(bad[2], x=95.0)  # latitude beyond the pole
    ack = gcs.mission_upload(bad)
    assert ack != mav.MAV_MISSION_ACCEPTED, "an out-of-range latitude was accepted"
    gcs.spin_wall(0.5)
    assert len(gcs.statustexts) > n_text, "no STATUSTEXT saying why"
    nan_alt = list(good)
    nan_alt[1] = replace(nan_alt[1], z=math.nan)
    assert gcs.mission_upload(nan_alt) != mav.MAV_MISSION_ACCEPTED, "a NaN altitude was accepted"
    back = gcs.mission_download()
    assert [it.command for it in back] == [it.command for it in good], "the stored mission changed"
    assert abs(back[2].x - good[2].x) < 1.5e-7


def test_unknown_command_is_unsupported(gcs):
    # MAV_CMD_DO_SET_CAM_TRIGG_DIST (206) and an id no dialect defines.
    assert gcs.command_long(206, 1.0) == mav.MAV_RESULT_UNSUPPORTED
    assert gcs.command_long(31999) == mav.MAV_RESULT_UNSUPPORTED
    # Still alive and answering (AUTOPILOT_VERSION needs no plant state, unlike HOME).
    assert gcs.command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148) == mav.MAV_RESULT_ACCEPTED


def test_commands_to_component_zero_are_accepted(gcs):
    """pymavlink's default target component is 0 (broadcast)."""
    assert gcs.command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148, target_component=0) == mav.MAV_RESULT_ACCEPTED
    gcs.wait_wall("AUTOPILOT_VERSION", lambda m: True, 3.0, types=["AUTOPILOT_VERSION"])
    assert gcs.last["AUTOPILOT_VERSION"].capabilities & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT
