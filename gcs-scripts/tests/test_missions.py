"""The shipped mission files and the parsers: no simulator needed."""

import math
import re
from pathlib import Path

import pytest

from mpc_gcs import missions as M
from mpc_gcs.geo import EPFL, GeoPoint

HERE = Path(__file__).resolve().parent
MISSIONS = HERE.parent / "missions"
REPO = HERE.parent.parent


def rust_letter_corners() -> list[tuple[float, float]]:
    """The corners as the Rust model crate declares them (the one source of the path)."""
    src = (REPO / "model" / "src" / "letters.rs").read_text()
    body = src.split("CORNERS_M")[1].split("];")[0]
    return [(float(a), float(b)) for a, b in re.findall(r"\(\s*([-\d.]+)\s*,\s*([-\d.]+)\s*\)", body)]


def test_letter_corners_match_the_rust_model():
    assert list(M.LETTER_CORNERS_M) == rust_letter_corners()
    assert len(M.LETTER_CORNERS_M) == 15
    assert M.letters_length_m() == pytest.approx(11.9142, abs=1e-4)


@pytest.mark.parametrize("scale", [1.0, 10.0])
def test_letters_mission_flies_the_corners_climbing_one_metre_per_scale(scale):
    m = M.letters_mission(scale)
    wps = [it for it in m.items if it.command == M.NAV_WAYPOINT]
    assert len(wps) == 15
    assert m.items[0].command == M.NAV_TAKEOFF and m.items[-1].command == M.NAV_RETURN_TO_LAUNCH
    takeoff = m.items[0].z
    for it, (e, n) in zip(wps, M.LETTER_CORNERS_M):
        got = GeoPoint(it.x, it.y, 0).to_local_enu(EPFL)
        assert got[0] == pytest.approx(scale * e, abs=1e-6) and got[1] == pytest.approx(scale * n, abs=1e-6)
    alts = [it.z for it in wps]
    assert alts == sorted(alts)
    assert alts[0] == pytest.approx(takeoff) and alts[-1] == pytest.approx(takeoff + 1.0 * scale)
    assert all(it.param2 == pytest.approx(0.05 * scale) for it in wps), "acceptance radius scales"
    speed = [it for it in m.items if it.command == M.DO_CHANGE_SPEED][0].param2
    assert M.letters_length_m(scale) / speed == pytest.approx(M.COURSE_DURATION_S), "course pace: 40 s"


def test_shipped_files_are_what_the_generator_writes(tmp_path):
    written = M.write_all(tmp_path, M.shipped())
    assert written, "nothing generated"
    for p in written:
        shipped = MISSIONS / p.name
        assert shipped.exists(), f"{shipped} missing: run python -m mpc_gcs.missions write missions"
        assert shipped.read_text() == p.read_text(), f"{shipped} is stale"


@pytest.mark.parametrize("name", ["mpc_letters", "mpc_letters_x10", "square"])
def test_plan_and_waypoints_files_hold_the_same_items(name):
    plan = M.load(MISSIONS / f"{name}.plan")
    wpl = M.load(MISSIONS / f"{name}.waypoints")
    assert plan.home == wpl.home == EPFL
    assert len(plan) == len(wpl) > 0
    for a, b in zip(plan.items, wpl.items):
        assert (a.command, a.frame, a.autocontinue) == (b.command, b.frame, b.autocontinue)
        for u, v in zip(a.params(), b.params()):
            assert (math.isnan(u) and math.isnan(v)) or u == pytest.approx(v, abs=1e-6)


def test_geo_projection_matches_the_rust_one():
    # quad_model::geo tests: 1e-7 degree of latitude is about 1.113 cm at EPFL; round trip exact.
    p = GeoPoint(EPFL.lat_deg + 1e-7, EPFL.lon_deg, EPFL.alt_m)
    assert p.to_local_enu(EPFL)[1] == pytest.approx(0.01113, abs=1e-4)
    for enu in [(3.5, 1.0, 2.0), (-1500.0, 800.0, -3.0)]:
        back = GeoPoint.from_local_enu(EPFL, *enu).to_local_enu(EPFL)
        assert max(abs(a - b) for a, b in zip(back, enu)) < 1e-6


def test_square_mission_ends_with_rtl_and_the_plugin_view_says_so():
    m = M.load("square")
    assert m.ends_with_rtl()
    plan = M.to_simple_plan(m)
    assert plan.rtl_after and [s.action for s in plan.steps] == ["takeoff", "none", "none", "none"]


def test_letters_plugin_view_returns_after_the_last_corner_and_keeps_the_pace():
    plan = M.to_simple_plan(M.load("letters"))
    assert len(plan.steps) == 16 and plan.rtl_after
    assert plan.steps[0].action == "takeoff" and plan.steps[-1].action == "none"
    assert plan.steps[0].speed_m_s == pytest.approx(M.letters_length_m() / 40.0)
    assert all(math.isnan(s.speed_m_s) for s in plan.steps[1:])


def test_a_final_land_on_the_last_waypoint_becomes_its_land_action():
    plan = M.to_simple_plan(M.letters_mission(end="land"))
    assert len(plan.steps) == 16 and not plan.rtl_after and plan.steps[-1].action == "land"


def test_relocate_keeps_local_offsets():
    home = GeoPoint(47.397742, 8.545594, 488.0)
    m = M.relocate(M.letters_mission(), home)
    assert m.local_path_m()[5][:2] == pytest.approx(M.letters_mission().local_path_m()[5][:2], abs=1e-6)


@pytest.mark.parametrize(
    "text, why",
    [
        ("{not json", "not JSON"),
        ('{"fileType": "Plan"}', "needs fileType"),
        ('{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}]}}', "only SimpleItem"),
        ('{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem", "command": 16, "params": [0, 0]}]}}', "7 numbers"),
        ('{"fileType": "Plan", "mission": {"items": [{"type": "SimpleItem", "command": 16, "params": [0,0,0,0,"a",0,0]}]}}', "not a number"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t46\t6\t400\n", "12 fields"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t46\t6\t400\t1\n2\t0\t3\t16\t0\t0\t0\t0\t46\t6\t10\t1\n", "out of sequence"),
        ("QGC WPL 110\n1\t0\t3\t16\tx\t0\t0\t0\t46\t6\t10\t1\n", "line 2"),
    ],
)
def test_broken_files_are_refused_with_the_reason(tmp_path, text, why):
    suffix = ".waypoints" if text.startswith("QGC") else ".plan"
    f = tmp_path / f"bad{suffix}"
    f.write_text(text)
    with pytest.raises(M.MissionFileError, match=why):
        M.load(f)


def test_missing_file_is_a_mission_error(tmp_path):
    with pytest.raises(M.MissionFileError):
        M.load(tmp_path / "nope.plan")
