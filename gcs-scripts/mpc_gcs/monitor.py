"""Watch a vehicle with pymavlink: a live one-line status, every message recorded to a
``.tlog`` (readable by pymavlink's ``mavlogdump.py``), and after the flight CSV files and a
PNG of path, altitude, attitude, rotor commands, mass estimate and solver time.

    python gcs-scripts/monitor.py                       # udpin:0.0.0.0:14550 until Ctrl-C
    python gcs-scripts/monitor.py --until-disarmed --out runs/letters
    python gcs-scripts/monitor.py --from-tlog runs/letters/flight.tlog --out runs/letters

Exit status 0 when it heard the vehicle (and, with --until-disarmed, saw a flight end),
1 otherwise.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

#: NAMED_VALUE_FLOAT names the autopilot publishes (docs/mavlink.md); others are kept too.
MASS_NAME = "MPC_MASS"
SOLVE_NAME = "MPC_SOLVUS"


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="monitor.py", description=__doc__.splitlines()[0])
    p.add_argument("--url", default="udpin:0.0.0.0:14550", help="pymavlink connection (default %(default)s)")
    p.add_argument("--out", type=Path, default=Path("."), help="directory for flight.tlog, *.csv, flight.png")
    p.add_argument("--tlog", type=Path, help="record here instead of OUT/flight.tlog")
    p.add_argument("--until-disarmed", action="store_true", help="stop when the vehicle disarms after having armed")
    p.add_argument("--duration", type=float, help="stop after this many seconds of vehicle time")
    p.add_argument("--timeout", type=float, default=3600.0, help="wall-clock cap, s (default %(default)s)")
    p.add_argument("--connect-timeout", type=float, default=30.0, help="wait this long (wall) for a heartbeat")
    p.add_argument("--read-mission", action="store_true", help="download and print the vehicle's mission first")
    p.add_argument("--list-params", action="store_true", help="download and print every parameter first")
    p.add_argument("--from-tlog", type=Path, help="do not connect: make CSV and PNG from this recording")
    p.add_argument("--no-plot", action="store_true", help="CSV only")
    p.add_argument("--mission", help="draw this mission's path (name or .plan/.waypoints) under the flown one")
    return p.parse_args(argv)


class Status:
    """The one-line status, refreshed at most twice a second."""

    def __init__(self, stream=sys.stdout):
        self.stream = stream
        self.tty = stream.isatty()
        self.next = 0.0
        self.vals: dict[str, float] = {}

    def feed(self, link, msg) -> None:
        t = msg.get_type()
        if t == "NAMED_VALUE_FLOAT":
            self.vals[_name(msg.name)] = msg.value
        if time.monotonic() < self.next:
            return
        self.next = time.monotonic() + (0.5 if self.tty else 1.0)
        gp = link.last.get("GLOBAL_POSITION_INT")
        lp = link.last.get("LOCAL_POSITION_NED")
        mc = link.last.get("MISSION_CURRENT")
        alt = gp.relative_alt * 1e-3 if gp is not None else math.nan
        pos = f"E {lp.y:7.2f} N {lp.x:7.2f}" if lp is not None else "E     ?   N     ?  "
        item = f"{mc.seq}/{getattr(mc, 'total', 0)}" if mc is not None else "-"
        mass = self.vals.get(MASS_NAME, math.nan)
        solve = self.vals.get(SOLVE_NAME, math.nan)
        line = (
            f"t {link.vehicle_time_s:8.1f} s  {link.flight_mode():<12} {'ARMED' if link.armed() else 'disarmed':<8}"
            f" alt {alt:6.2f} m  {pos}  item {item:<6} mass {mass:6.3f}  solve {solve:6.0f} us"
        )
        if self.tty:
            self.stream.write("\r" + line[:160])
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def end(self) -> None:
        if self.tty:
            self.stream.write("\n")


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")


def record(args) -> tuple[Path, bool]:
    """Listen and record; returns the tlog path and whether a whole flight was seen."""
    from .link import Link, LinkError

    args.out.mkdir(parents=True, exist_ok=True)
    tlog = args.tlog or args.out / "flight.tlog"
    status = Status()
    link = Link(args.url, tlog=str(tlog), on_message=lambda m: status.feed(link, m), rcvbuf_bytes=8 << 20)
    print(f"listening on {args.url}, recording to {tlog}", flush=True)
    was_armed = False
    flight_done = False
    try:
        hb = link.wait_heartbeat(args.connect_timeout)
        print(f"vehicle: system {hb.get_srcSystem()}, type {hb.type}, autopilot {hb.autopilot}", flush=True)
        if args.list_params:
            for name, pv in sorted(link.param_list().items()):
                print(f"  {name:<16} {pv.value:g}")
        if args.read_mission:
            for k, it in enumerate(link.mission_download()):
                print(f"  {k:3d} cmd {it.command:3d} frame {it.frame} x {it.x:.7f} y {it.y:.7f} z {it.z:.2f}")
        wall_end = time.monotonic() + args.timeout
        t_end = link.vehicle_time_s + args.duration if args.duration else math.inf
        while time.monotonic() < wall_end:
            link.recv(0.2)
            armed = link.armed()
            gp = link.last.get("GLOBAL_POSITION_INT")
            if armed or (gp is not None and gp.relative_alt > 300):
                was_armed = True  # (an armed heartbeat may be lost in a lockstep burst)
            elif was_armed and args.until_disarmed:
                flight_done = True
                break
            if link.vehicle_time_s >= t_end:
                break
    except KeyboardInterrupt:
        pass
    except LinkError as e:
        status.end()
        print(f"FAILED: {e}", file=sys.stderr)
        link.close()
        return tlog, False
    status.end()
    link.close()
    ok = flight_done if args.until_disarmed else True
    return tlog, ok


def load_tlog(path: Path) -> dict[str, list]:
    """Series from a recording, read back with pymavlink (the same reader mavlogdump uses)."""
    from pymavlink import mavutil

    series: dict[str, list] = defaultdict(list)
    log = mavutil.mavlink_connection(str(path))
    while True:
        m = log.recv_match()
        if m is None:
            break
        t = m.get_type()
        if m.get_srcComponent() != 1 and t not in ("NAMED_VALUE_FLOAT",):
            continue
        if t == "LOCAL_POSITION_NED":
            series["position"].append((m.time_boot_ms * 1e-3, m.y, m.x, -m.z, m.vy, m.vx, -m.vz))
        elif t == "ATTITUDE":
            series["attitude"].append((m.time_boot_ms * 1e-3, m.roll, m.pitch, m.yaw))
        elif t == "GLOBAL_POSITION_INT":
            series["global"].append((m.time_boot_ms * 1e-3, m.lat * 1e-7, m.lon * 1e-7, m.relative_alt * 1e-3))
        elif t == "NAMED_VALUE_FLOAT":
            series["named"].append((m.time_boot_ms * 1e-3, _name(m.name), m.value))
        elif t == "ACTUATOR_OUTPUT_STATUS":
            series["rotors"].append((m.time_usec * 1e-6, *m.actuator[:4]))
        elif t == "SERVO_OUTPUT_RAW" and not series.get("rotors_status"):
            series["rotors_pwm"].append((m.time_usec * 1e-6, m.servo1_raw, m.servo2_raw, m.servo3_raw, m.servo4_raw))
        elif t == "HEARTBEAT":
            series["heartbeat"].append((m.base_mode, m.custom_mode))
        series["_count"].append(t)
    return series


def write_csv(series: dict[str, list], out: Path) -> list[Path]:
    heads = {
        "position": ["t_s", "east_m", "north_m", "up_m", "v_east_m_s", "v_north_m_s", "v_up_m_s"],
        "attitude": ["t_s", "roll_rad", "pitch_rad", "yaw_rad"],
        "global": ["t_s", "lat_deg", "lon_deg", "rel_alt_m"],
        "named": ["t_s", "name", "value"],
        "rotors": ["t_s", "u1", "u2", "u3", "u4"],
        "rotors_pwm": ["t_s", "pwm1", "pwm2", "pwm3", "pwm4"],
    }
    written = []
    for key, head in heads.items():
        rows = series.get(key)
        if not rows:
            continue
        p = out / f"{key}.csv"
        with p.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(head)
            w.writerows(rows)
        written.append(p)
    return written


def plot(series: dict[str, list], png: Path, reference=None) -> Path:
    """``reference``: (east, north) points drawn under the flown path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(15, 8))
    pos = series.get("position", [])
    if pos:
        t = [r[0] for r in pos]
        ax[0, 0].plot([r[1] for r in pos], [r[2] for r in pos], lw=1.2, label="flown (LOCAL_POSITION_NED)")
        ax[0, 1].plot(t, [r[3] for r in pos])
    if reference:
        ax[0, 0].plot([c[0] for c in reference], [c[1] for c in reference], "k--", lw=0.8, label="mission")
    ax[0, 0].set(title="path", xlabel="east, m", ylabel="north, m")
    ax[0, 0].axis("equal")
    if ax[0, 0].lines:
        ax[0, 0].legend(fontsize=7)
    ax[0, 1].set(title="altitude", xlabel="vehicle time, s", ylabel="up, m")
    att = series.get("attitude", [])
    if att:
        t = [r[0] for r in att]
        for k, name in ((1, "roll"), (2, "pitch"), (3, "yaw")):
            ax[0, 2].plot(t, [math.degrees(r[k]) for r in att], label=name)
        ax[0, 2].legend(fontsize=7)
    ax[0, 2].set(title="attitude", xlabel="vehicle time, s", ylabel="deg")
    rot = series.get("rotors") or series.get("rotors_pwm") or []
    named = series.get("named", [])
    if not rot:
        # Rotor commands as NAMED_VALUE_FLOAT U1..U4, if that is how they come.
        by = defaultdict(list)
        for t, n, v in named:
            if n in ("U1", "U2", "U3", "U4", "MPC_U1", "MPC_U2", "MPC_U3", "MPC_U4"):
                by[n[-1]].append((t, v))
        for k in sorted(by):
            ax[1, 0].plot([a for a, _ in by[k]], [b for _, b in by[k]], label=f"u{k}")
    else:
        for k in range(1, 5):
            ax[1, 0].plot([r[0] for r in rot], [r[k] for r in rot], label=f"u{k}")
    if ax[1, 0].lines:
        ax[1, 0].legend(fontsize=7)
    else:
        ax[1, 0].text(0.5, 0.5, "no rotor commands in telemetry", ha="center", transform=ax[1, 0].transAxes)
    ax[1, 0].set(title="rotor commands", xlabel="vehicle time, s")
    for axis, name, title, unit in ((ax[1, 1], MASS_NAME, "mass estimate", "kg"), (ax[1, 2], SOLVE_NAME, "solver time", "us")):
        pts = [(t, v) for t, n, v in named if n == name]
        if pts:
            axis.plot([a for a, _ in pts], [b for _, b in pts])
        else:
            axis.text(0.5, 0.5, f"no {name}", ha="center", transform=axis.transAxes)
        axis.set(title=f"{title} ({name})", xlabel="vehicle time, s", ylabel=unit)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return png


def summarise(tlog: Path, out: Path, do_plot: bool = True, mission: str | None = None) -> int:
    series = load_tlog(tlog)
    n = len(series.get("_count", []))
    print(f"{tlog}: {n} messages from the autopilot")
    if n == 0:
        print("FAILED: nothing recorded", file=sys.stderr)
        return 1
    for p in write_csv(series, out):
        print(f"wrote {p}")
    if do_plot:
        ref = None
        if mission:
            from .missions import load

            ref = [(e, n) for e, n, _ in load(mission).local_path_m()]
        print(f"wrote {plot(series, out / 'flight.png', ref)}")
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.from_tlog:
        args.out.mkdir(parents=True, exist_ok=True)
        return summarise(args.from_tlog, args.out, not args.no_plot, args.mission)
    tlog, ok = record(args)
    rc = summarise(tlog, args.out, not args.no_plot, args.mission) if tlog.exists() and tlog.stat().st_size else 1
    if not ok:
        print("FAILED: the flight did not end (no disarm after arming)" if args.until_disarmed else "FAILED", file=sys.stderr)
        return 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
