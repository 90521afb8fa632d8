"""Fly a fleet with mavsdk 4: one connection (one System) per vehicle on ports BASE+K, every
vehicle's mission at once (each one as `mission_mavsdk` flies it: upload, arm, start, RTL or
land, wait for disarm).

    mpc-sitl sim --count 2 &                            # vehicles 0 and 1: MAVSDK 14540, 14541
    python gcs-scripts/fleet_mavsdk.py --count 2        # both fly the square at once
    python gcs-scripts/fleet_mavsdk.py --count 3 --mission letters --base-port 14540

Ground stations on 14550 (QGroundControl, MAVProxy, pymavlink) see every vehicle's system id
(1+K) at the same time. The vehicles share the plant's default home and fly the same mission
through each other: the simulator has no collisions.

Exit status 0 when every vehicle flew its mission and disarmed, 1 otherwise, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import time

from . import mission_mavsdk


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="fleet_mavsdk.py", description="Fly every vehicle of a fleet at once with mavsdk 4.")
    p.add_argument("--count", type=int, default=2, help="vehicles K = 0 .. count-1 (default %(default)s)")
    p.add_argument("--first", type=int, default=0, help="first vehicle's instance K (default %(default)s)")
    p.add_argument("--base-port", type=int, default=14540, help="MAVSDK port of instance 0 (default %(default)s)")
    p.add_argument("--host", default="0.0.0.0", help="address to listen on (default %(default)s)")
    p.add_argument("--mission", default="square", help="built-in name or a .plan / .waypoints file, flown by each")
    p.add_argument("--end", choices=["auto", "rtl", "land"], default="auto")
    p.add_argument("--timeout", type=float, default=600.0, help="vehicle-time budget per vehicle, s")
    p.add_argument("--wall-timeout", type=float, default=900.0, help="hard wall-clock cap, s")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    if a.count < 1:
        p.error("--count must be >= 1")
    return a


def vehicle_args(a: argparse.Namespace, k: int) -> argparse.Namespace:
    return argparse.Namespace(
        url=f"udpin://{a.host}:{a.base_port + k}",
        mission=a.mission,
        end=a.end,
        takeoff_alt=None,
        timeout=a.timeout,
        wall_timeout=a.wall_timeout,
        quiet=a.quiet,
    )


async def fly_all(a: argparse.Namespace) -> list[object]:
    ks = list(range(a.first, a.first + a.count))
    return await asyncio.gather(*(mission_mavsdk.fly(vehicle_args(a, k)) for k in ks), return_exceptions=True)


def main(argv=None) -> int:
    a = parse_args(argv)
    t0 = time.monotonic()
    try:
        results = asyncio.run(asyncio.wait_for(fly_all(a), a.wall_timeout))
    except asyncio.TimeoutError:
        print(f"FAILED: the fleet was not done within {a.wall_timeout:.0f} s of wall time", file=sys.stderr)
        return 1
    bad = 0
    for k, r in zip(range(a.first, a.first + a.count), results):
        if r != 0:
            bad += 1
            print(f"FAILED: vehicle {k} (system id {k + 1}): {type(r).__name__}: {r}", file=sys.stderr)
    if bad:
        return 1
    print(f"OK: fleet of {a.count} flew and disarmed in {time.monotonic() - t0:.0f} s of wall time", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
