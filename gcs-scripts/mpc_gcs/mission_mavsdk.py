"""Fly a mission with mavsdk 4 (native binding): connect, wait until ready, upload, arm,
start, print progress, return or land, wait for disarm.

    python gcs-scripts/mission_mavsdk.py                          # the letters, course scale
    python gcs-scripts/mission_mavsdk.py --mission gcs-scripts/missions/square.plan
    python gcs-scripts/mission_mavsdk.py --mission letters-x10 --url udpin://0.0.0.0:14541

Exit status 0 when the vehicle flew the mission and disarmed on the ground, 1 on any
failure (with the reason on stderr), 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys
import time

from . import missions as M


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="mission_mavsdk.py",
        description="Fly a mission with mavsdk 4: upload, arm, start, RTL or land, wait for disarm.",
    )
    p.add_argument("--url", default="udpin://0.0.0.0:14540", help="MAVSDK connection URL (default %(default)s)")
    p.add_argument(
        "--mission",
        default="letters",
        help="built-in name (letters, letters-x10, square) or a QGC .plan / WPL 110 .waypoints file (default %(default)s)",
    )
    p.add_argument(
        "--end",
        choices=["auto", "rtl", "land"],
        default="auto",
        help="after the last item: auto = as the mission says (its own LAND/RTL), else RTL; "
        "rtl / land = command it (default %(default)s)",
    )
    p.add_argument("--takeoff-alt", type=float, help="set MIS_TAKEOFF_ALT first, m")
    p.add_argument(
        "--timeout",
        type=float,
        default=600.0,
        help="budget for the whole flight in vehicle seconds (default %(default)s)",
    )
    p.add_argument(
        "--wall-timeout",
        type=float,
        default=900.0,
        help="hard cap in wall-clock seconds, whatever the vehicle clock does (default %(default)s)",
    )
    p.add_argument(
        "--as-written",
        action="store_true",
        help="fly the mission's coordinates as they are; by default a mission planned more than "
        "1 km from the vehicle's home (the shipped ones are planned at EPFL, the px4 profile's home "
        "is PX4's) is flown around the vehicle's home instead, its local offsets kept",
    )
    p.add_argument("--quiet", action="store_true", help="only the final line")
    return p.parse_args(argv)


async def fly(args: argparse.Namespace) -> int:
    from .tester import Tester  # imported late so --help works without mavsdk

    log = (lambda s: None) if args.quiet else (lambda s: print(s, flush=True))
    mission = M.load(args.mission)
    log(f"mission {mission.name}: {len(mission)} items")
    async with Tester(args.url, log=log) as t:
        await t.wait_until_ready()
        if not getattr(args, "as_written", False):
            home = await t.home()
            e, n, _ = mission.home.to_local_enu(home)
            if math.hypot(e, n) > 1000.0:
                log(
                    f"mission planned {math.hypot(e, n) / 1000:.0f} km from the vehicle's home: "
                    f"flown around it ({home.lat_deg:.6f}, {home.lon_deg:.6f}; --as-written to fly it as planned)"
                )
                mission = M.relocate(mission, home)
        if args.takeoff_alt is not None:
            await t.set_takeoff_altitude(args.takeoff_alt)
        await t.upload_mission(mission)
        t0 = await t.vehicle_time_s()
        await t.arm()
        await t.start_mission()

        async def status_line() -> None:
            while True:
                s = await t.snapshot()
                log(
                    f"  t={s.vehicle_time_s - t0:7.1f} s  {s.flight_mode:<16} item {s.mission_current}/{s.mission_total}"
                    f"  alt {s.rel_alt_m:6.2f} m  {'armed' if s.armed else 'disarmed'}"
                )
                await asyncio.sleep(1.0)

        ticker = asyncio.create_task(status_line())
        try:
            await t.wait_until_mission_finished(
                args.timeout,
                on_progress=lambda cur, tot, vt: log(f"progress {cur}/{tot} at t={vt - t0:.1f} s"),
            )
            log("mission finished")
            plan = M.to_simple_plan(mission)
            ends_itself = plan.rtl_after or (plan.steps and plan.steps[-1].action == "land")
            if args.end == "rtl" or (args.end == "auto" and not ends_itself):
                log("return to launch")
                await t.return_to_launch()
            elif args.end == "land":
                log("land")
                await t.land()
            used = await t.vehicle_time_s() - t0
            await t.wait_until_disarmed(max(60.0, args.timeout - used))
        finally:
            ticker.cancel()
        flown = await t.vehicle_time_s() - t0
    print(f"OK: {mission.name} flown and disarmed, {flown:.1f} s of vehicle time", flush=True)
    return 0


def main(argv=None) -> int:
    args = parse_args(argv)
    wall0 = time.monotonic()
    try:
        return asyncio.run(asyncio.wait_for(fly(args), args.wall_timeout))
    except asyncio.TimeoutError:
        print(f"FAILED: no result within {args.wall_timeout:.0f} s of wall time", file=sys.stderr)
    except M.MissionFileError as e:
        print(f"FAILED: mission: {e}", file=sys.stderr)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # mavsdk's ActionError/MissionError, TesterError: all end the flight
        print(f"FAILED after {time.monotonic() - wall0:.0f} s: {type(e).__name__}: {e}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
