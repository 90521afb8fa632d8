"""Missions as MAVLink items: the built-in letters and square, and QGC ``.plan`` / WPL 110 files.

A :class:`Mission` is the list of MISSION_ITEM_INT-shaped items a ground station uploads
(command, frame, param1..4, x = latitude, y = longitude, z = altitude) plus the planned home.
The same items are written to both file formats, so a ``.plan`` and a ``.waypoints`` of one
mission upload identical items.

Standard library only (see the package docstring).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Optional

from .geo import EPFL, GeoPoint

# MAV_CMD values used here.
NAV_WAYPOINT = 16
NAV_LOITER_UNLIM = 17
NAV_LOITER_TIME = 19
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178

# MAV_FRAME values used here.
FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6

#: Commands with a position (x, y, z meaningful).
NAV_COMMANDS = {NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF}

#: The course's "MPC" corners (x east, y north), m, 0.5 m grid: ``quad_model::letters::CORNERS_M``.
LETTER_CORNERS_M: tuple[tuple[float, float], ...] = (
    # M
    (0.0, 0.0), (0.0, 1.0), (0.5, 0.5), (1.0, 1.0), (1.0, 0.0),
    # P
    (1.5, 0.0), (1.5, 1.0), (2.0, 1.0), (2.0, 0.5), (1.5, 0.5), (1.5, 0.0),
    # C
    (3.5, 0.0), (2.5, 0.0), (2.5, 1.0), (3.5, 1.0),
)

#: The hold MAVSDK writes into a waypoint that is not fly-through, s.
MAVSDK_STOP_HOLD_S = 0.5

#: The course flies the letters in this time, s.
COURSE_DURATION_S = 40.0


class MissionFileError(ValueError):
    """A mission file that cannot be read, with the reason."""


@dataclass(frozen=True)
class Item:
    """One mission item as MISSION_ITEM_INT carries it (x/y in degrees here, not 1e7 ints)."""

    command: int
    frame: int = FRAME_GLOBAL_RELATIVE_ALT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = math.nan
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    autocontinue: bool = True

    @property
    def has_position(self) -> bool:
        # NAV_LAND with x = y = 0 means "land where you are".
        return self.command in NAV_COMMANDS and not (self.x == 0.0 and self.y == 0.0)

    def params(self) -> tuple[float, float, float, float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4, self.x, self.y, self.z)


@dataclass
class Mission:
    items: list[Item]
    home: GeoPoint = EPFL
    name: str = "mission"
    #: Only for QGC's time estimates; the vehicle gets speeds from DO_CHANGE_SPEED items.
    cruise_speed_m_s: float = 2.0

    def __len__(self) -> int:
        return len(self.items)

    def local_path_m(self) -> list[tuple[float, float, float]]:
        """ENU positions (m, relative to home) of the positioned items, in order."""
        path = []
        for it in self.items:
            if not it.has_position:
                continue
            e, n, _ = GeoPoint(it.x, it.y, 0.0).to_local_enu(self.home)
            path.append((e, n, it.z if it.frame in (3, 6) else it.z - self.home.alt_m))
        return path

    def ends_with_rtl(self) -> bool:
        return bool(self.items) and self.items[-1].command == NAV_RETURN_TO_LAUNCH

    def ends_with_land(self) -> bool:
        return bool(self.items) and self.items[-1].command == NAV_LAND


# ---------------------------------------------------------------------------------------------
# Built-in missions
# ---------------------------------------------------------------------------------------------


def letters_length_m(scale: float = 1.0) -> float:
    c = LETTER_CORNERS_M
    return scale * sum(math.dist(c[i - 1], c[i]) for i in range(1, len(c)))


def letters_mission(
    scale: float = 1.0,
    home: GeoPoint = EPFL,
    takeoff_alt_m: float = 2.0,
    speed_m_s: Optional[float] = None,
    acceptance_m: Optional[float] = None,
    end: str = "rtl",
    max_speed_m_s: float = math.inf,
) -> Mission:
    """The "MPC" letters: take off at the first corner, fly the 15 corners, return (or land).

    Course scale (``scale=1``): 0.5 m grid, 3.5 m by 1 m, the altitude climbing along the path
    from the takeoff altitude to 1 m above it (the course's z = t/T ramp), at the course pace
    (11.91 m in 40 s, 0.30 m/s). ``scale`` multiplies every length, the climb and the pace
    (optionally capped at ``max_speed_m_s``). These are the launcher's built-in letters
    (``launcher/src/mission_file.rs``) at any scale. Measured in lockstep, x10 at 2.98 m/s:
    cross-track RMS 0.013 m, max 0.094 m, max tilt 8.3 degrees.
    """
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(f"scale must be a positive number, got {scale}")
    acc = 0.05 * scale if acceptance_m is None else acceptance_m
    total = letters_length_m(scale)
    speed = min(total / COURSE_DURATION_S, max_speed_m_s) if speed_m_s is None else speed_m_s

    def at(i: int) -> GeoPoint:
        e, n = LETTER_CORNERS_M[i]
        return GeoPoint.from_local_enu(home, scale * e, scale * n, 0.0)

    items = [
        Item(NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, 0.0, 0.0, 0.0, math.nan, home.lat_deg, home.lon_deg, takeoff_alt_m),
        Item(DO_CHANGE_SPEED, FRAME_MISSION, 1.0, speed, -1.0, 0.0, 0.0, 0.0, 0.0),
    ]
    s = 0.0
    for i in range(len(LETTER_CORNERS_M)):
        if i > 0:
            s += scale * math.dist(LETTER_CORNERS_M[i - 1], LETTER_CORNERS_M[i])
        alt = takeoff_alt_m + scale * s / total
        p = at(i)
        # param1 hold 0 s (fly through), param2 acceptance radius, param4 yaw NaN (keep heading).
        items.append(Item(NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, 0.0, acc, 0.0, math.nan, p.lat_deg, p.lon_deg, round(alt, 4)))
    if end == "rtl":
        items.append(Item(NAV_RETURN_TO_LAUNCH, FRAME_MISSION, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    elif end == "land":
        last = at(len(LETTER_CORNERS_M) - 1)
        items.append(Item(NAV_LAND, FRAME_GLOBAL_RELATIVE_ALT, 0.0, 0.0, 0.0, math.nan, last.lat_deg, last.lon_deg, 0.0))
    else:
        raise ValueError(f"end must be 'rtl' or 'land', got {end!r}")
    name = "mpc_letters" if scale == 1.0 else f"mpc_letters_x{scale:g}"
    return Mission(items, home, name, cruise_speed_m_s=speed)


def square_mission(
    side_m: float = 10.0,
    alt_m: float = 2.5,
    home: GeoPoint = EPFL,
    rtl: bool = True,
    acceptance_m: float = 0.5,
) -> Mission:
    """PX4's "fly square mission including RTL", smaller: take off, three corners, return.

    Corners (side, 0), (side, side), (0, side) east/north of home at ``alt_m``, each a stop
    (0.5 s hold: what MAVSDK writes for ``is_fly_through=False``); the fourth side is flown by
    the final RTL (or a waypoint back home and a land when ``rtl=False``).
    """
    hold = MAVSDK_STOP_HOLD_S
    items = [Item(NAV_TAKEOFF, FRAME_GLOBAL_RELATIVE_ALT, 0.0, 0.0, 0.0, math.nan, home.lat_deg, home.lon_deg, alt_m)]
    for e, n in ((side_m, 0.0), (side_m, side_m), (0.0, side_m)):
        p = GeoPoint.from_local_enu(home, e, n, 0.0)
        items.append(Item(NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, hold, acceptance_m, 0.0, math.nan, p.lat_deg, p.lon_deg, alt_m))
    if rtl:
        items.append(Item(NAV_RETURN_TO_LAUNCH, FRAME_MISSION, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    else:
        items.append(Item(NAV_WAYPOINT, FRAME_GLOBAL_RELATIVE_ALT, 0.0, acceptance_m, 0.0, math.nan, home.lat_deg, home.lon_deg, alt_m))
        items.append(Item(NAV_LAND, FRAME_GLOBAL_RELATIVE_ALT, 0.0, 0.0, 0.0, math.nan, home.lat_deg, home.lon_deg, 0.0))
    return Mission(items, home, "square", cruise_speed_m_s=2.0)


BUILTIN = {
    "letters": lambda: letters_mission(1.0),
    "letters-x10": lambda: letters_mission(10.0),
    "square": lambda: square_mission(),
}


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------


def load(source: str | Path, home: GeoPoint | None = None) -> Mission:
    """A built-in name (``letters``, ``letters-x10``, ``square``) or a ``.plan`` / ``.waypoints`` file."""
    if isinstance(source, str) and source in BUILTIN:
        m = BUILTIN[source]()
        return relocate(m, home) if home is not None else m
    path = Path(source)
    try:
        text = path.read_text()
    except OSError as e:
        raise MissionFileError(f"{path}: {e.strerror or e}") from e
    if path.suffix == ".plan" or text.lstrip().startswith("{"):
        return parse_plan(text, name=path.stem)
    if text.startswith("QGC WPL"):
        return parse_wpl(text, name=path.stem)
    raise MissionFileError(f"{path}: neither a QGC .plan (JSON) nor a 'QGC WPL 110' file")


def relocate(m: Mission, home: GeoPoint) -> Mission:
    """The same mission around another home (local offsets kept)."""
    items = []
    for it in m.items:
        if it.command in NAV_COMMANDS and it.frame != FRAME_MISSION:
            e, n, _ = GeoPoint(it.x, it.y, 0.0).to_local_enu(m.home)
            p = GeoPoint.from_local_enu(home, e, n, 0.0)
            z = it.z if it.frame in (3, 6) else it.z - m.home.alt_m + home.alt_m
            items.append(replace(it, x=p.lat_deg, y=p.lon_deg, z=z))
        else:
            items.append(it)
    return Mission(items, home, m.name, m.cruise_speed_m_s)


def _num(v, what: str) -> float:
    if v is None:
        return math.nan
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MissionFileError(f"{what}: not a number: {v!r}")
    return float(v)


def parse_plan(text: str, name: str = "plan") -> Mission:
    """QGroundControl ``.plan`` (JSON, mission version 2; SimpleItem entries)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise MissionFileError(f"not JSON: {e}") from e
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan" or "mission" not in doc:
        raise MissionFileError("not a QGC plan: needs fileType 'Plan' and a 'mission'")
    mis = doc["mission"]
    hp = mis.get("plannedHomePosition")
    home = EPFL
    if isinstance(hp, list) and len(hp) == 3:
        home = GeoPoint(*(_num(v, "plannedHomePosition") for v in hp))
    items: list[Item] = []
    for k, raw in enumerate(mis.get("items", [])):
        where = f"mission item {k}"
        if raw.get("type") != "SimpleItem":
            raise MissionFileError(f"{where}: only SimpleItem is supported, got {raw.get('type')!r}")
        params = raw.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise MissionFileError(f"{where}: params must be a list of 7 numbers")
        p = [_num(v, where) for v in params]
        items.append(
            Item(
                command=int(raw["command"]),
                frame=int(raw.get("frame", FRAME_GLOBAL_RELATIVE_ALT)),
                param1=p[0], param2=p[1], param3=p[2], param4=p[3],
                x=p[4], y=p[5], z=p[6],
                autocontinue=bool(raw.get("autoContinue", True)),
            )
        )
    cruise = mis.get("cruiseSpeed", 2.0)
    return Mission(items, home, name, cruise_speed_m_s=float(cruise) if cruise else 2.0)


def parse_wpl(text: str, name: str = "waypoints") -> Mission:
    """QGC WPL 110: line 0 is the home position (Mission Planner / QGC convention), then the items."""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].startswith("QGC WPL 110"):
        raise MissionFileError("first line must be 'QGC WPL 110'")
    rows = []
    for ln_no, ln in enumerate(lines[1:], start=2):
        f = ln.split()
        if len(f) != 12:
            raise MissionFileError(f"line {ln_no}: expected 12 fields, got {len(f)}")
        try:
            rows.append((int(f[0]), int(f[1]), int(f[2]), int(f[3]), *map(float, f[4:11]), int(f[11])))
        except ValueError as e:
            raise MissionFileError(f"line {ln_no}: {e}") from e
    home = EPFL
    if rows and rows[0][0] == 0:
        r = rows.pop(0)
        home = GeoPoint(r[8], r[9], r[10])
    items = []
    for expect, r in enumerate(rows, start=1):
        if r[0] != expect:
            raise MissionFileError(f"item index {r[0]} out of sequence (expected {expect})")
        items.append(Item(r[3], r[2], r[4], r[5], r[6], r[7], r[8], r[9], r[10], bool(r[11])))
    return Mission(items, home, name)


def _json_num(v: float):
    # QGC writes NaN as null; keep integers integral so the files read well.
    if math.isnan(v):
        return None
    return int(v) if float(v).is_integer() and abs(v) < 1e15 else v


def to_plan(m: Mission) -> str:
    items = []
    for k, it in enumerate(m.items):
        entry = {
            "autoContinue": it.autocontinue,
            "command": it.command,
            "doJumpId": k + 1,
            "frame": it.frame,
            "params": [_json_num(v) for v in it.params()],
            "type": "SimpleItem",
        }
        if it.command in NAV_COMMANDS:
            entry.update({"AMSLAltAboveTerrain": None, "Altitude": _json_num(it.z), "AltitudeMode": 1})
        items.append(entry)
    doc = {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": round(m.cruise_speed_m_s, 4),
            "firmwareType": 12,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": round(m.cruise_speed_m_s, 4),
            "items": items,
            "plannedHomePosition": [m.home.lat_deg, m.home.lon_deg, m.home.alt_m],
            "vehicleType": 2,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
    return json.dumps(doc, indent=4) + "\n"


def _wpl_num(v: float, digits: int) -> str:
    if math.isnan(v):
        return "nan"
    return f"{v:.{digits}f}"


def to_wpl(m: Mission) -> str:
    h = m.home
    out = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{h.lat_deg:.8f}\t{h.lon_deg:.8f}\t{h.alt_m:.6f}\t1"]
    for k, it in enumerate(m.items, start=1):
        ps = "\t".join(_wpl_num(v, 6) for v in (it.param1, it.param2, it.param3, it.param4))
        out.append(
            f"{k}\t0\t{it.frame}\t{it.command}\t{ps}\t{_wpl_num(it.x, 8)}\t{_wpl_num(it.y, 8)}\t{_wpl_num(it.z, 6)}\t{int(it.autocontinue)}"
        )
    return "\n".join(out) + "\n"


def write_all(directory: Path, missions: Iterable[Mission]) -> list[Path]:
    written = []
    for m in missions:
        for suffix, text in ((".plan", to_plan(m)), (".waypoints", to_wpl(m))):
            p = directory / f"{m.name}{suffix}"
            p.write_text(text)
            written.append(p)
    return written


# ---------------------------------------------------------------------------------------------
# The MAVSDK Mission plugin's view: waypoints with actions, speed and an RTL flag
# ---------------------------------------------------------------------------------------------


@dataclass
class SimpleStep:
    """What one ``mavsdk`` ``MissionItem`` holds (both API majors share these fields)."""

    lat_deg: float
    lon_deg: float
    rel_alt_m: float
    speed_m_s: float = math.nan
    is_fly_through: bool = True
    acceptance_radius_m: float = math.nan
    loiter_time_s: float = math.nan
    yaw_deg: float = math.nan
    action: str = "none"  # "none" | "takeoff" | "land"


@dataclass
class SimplePlan:
    steps: list[SimpleStep] = field(default_factory=list)
    rtl_after: bool = False


def to_simple_plan(m: Mission) -> SimplePlan:
    """Fold the raw items into the Mission plugin's model.

    MAVSDK writes a step's speed as a DO_CHANGE_SPEED *after* its item, so a DO_CHANGE_SPEED
    item goes onto the step before it (or the first step if it leads); a final RTL becomes
    ``set_return_to_launch_after_mission(True)``. Anything the plugin cannot say is refused.
    """
    plan = SimplePlan()
    pending_speed = math.nan
    for k, it in enumerate(m.items):
        if it.command == DO_CHANGE_SPEED:
            if plan.steps:
                plan.steps[-1].speed_m_s = it.param2
            else:
                pending_speed = it.param2
            continue
        if it.command == NAV_RETURN_TO_LAUNCH:
            if k != len(m.items) - 1:
                raise MissionFileError(f"item {k}: RTL only as the last item for the Mission plugin")
            plan.rtl_after = True
            continue
        if it.command == NAV_LAND and plan.steps and plan.steps[-1].action == "none":
            prev = plan.steps[-1]
            same_place = not it.has_position or (
                abs(it.x - prev.lat_deg) < 1e-7 and abs(it.y - prev.lon_deg) < 1e-7
            )
            if same_place:
                # MAVSDK writes a "land" step as its waypoint followed by NAV_LAND there.
                prev.action = "land"
                continue
            # Fly to the landing point at the current altitude, then land.
            plan.steps.append(SimpleStep(it.x, it.y, prev.rel_alt_m, action="land"))
            continue
        if it.command not in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LOITER_TIME):
            raise MissionFileError(f"item {k}: command {it.command} has no Mission-plugin form (use MissionRaw)")
        if it.frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
            rel = it.z - m.home.alt_m
        else:
            rel = it.z
        hold = it.param1 if it.command in (NAV_WAYPOINT, NAV_LOITER_TIME) else 0.0
        step = SimpleStep(
            lat_deg=it.x,
            lon_deg=it.y,
            rel_alt_m=rel,
            speed_m_s=pending_speed,
            is_fly_through=not (hold > 0.0),
            acceptance_radius_m=it.param2 if it.command == NAV_WAYPOINT and it.param2 > 0 else math.nan,
            # Not fly-through already means a 0.5 s hold; a longer one needs MAVSDK's loiter time.
            loiter_time_s=hold if hold > MAVSDK_STOP_HOLD_S else math.nan,
            yaw_deg=it.param4,
            action="takeoff" if it.command == NAV_TAKEOFF else "none",
        )
        pending_speed = math.nan
        plan.steps.append(step)
    return plan


# ---------------------------------------------------------------------------------------------
# Command line: regenerate the shipped files, or show what a file uploads
# ---------------------------------------------------------------------------------------------


def shipped() -> list[Mission]:
    """The missions shipped in ``gcs-scripts/missions/`` (a test checks the files match)."""
    return [letters_mission(1.0), letters_mission(10.0), square_mission()]


def main(argv=None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m mpc_gcs.missions", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="write the shipped missions as .plan and .waypoints")
    w.add_argument("dir", type=Path)
    s = sub.add_parser("show", help="print the items a mission (name or file) uploads")
    s.add_argument("mission")
    args = p.parse_args(argv)
    if args.cmd == "write":
        for path in write_all(args.dir, shipped()):
            print(path)
        return 0
    try:
        m = load(args.mission)
    except MissionFileError as e:
        print(f"error: {e}")
        return 1
    print(f"{m.name}: {len(m)} items, home {m.home.lat_deg:.7f} {m.home.lon_deg:.7f} {m.home.alt_m:.1f} m")
    for k, it in enumerate(m.items):
        print(f"{k:3d} cmd {it.command:3d} frame {it.frame} p1-4 {it.param1:g} {it.param2:g} {it.param3:g} {it.param4:g}"
              f"  x {it.x:.7f} y {it.y:.7f} z {it.z:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
