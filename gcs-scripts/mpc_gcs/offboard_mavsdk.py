"""An OFFBOARD flight with mavsdk 4, the way PX4 users write one (PX4's
``test_multicopter_offboard.cpp``): take off, stream a position setpoint, ``offboard.start()``,
goto, a velocity setpoint, ``offboard.stop()`` (Hold), and an offboard landing at 1 m/s down
until the vehicle auto-disarms. Every wait runs on vehicle time (see :mod:`mpc_gcs.tester`).

    python gcs-scripts/offboard_mavsdk.py --url udpin://0.0.0.0:14540

Returns a :class:`Result` with what was measured (positions are MAVSDK's ``position_velocity_ned``).
"""

from __future__ import annotations

import argparse
import asyncio
import math
from dataclasses import dataclass, field
from typing import Optional

from mavsdk.asyncio.plugins.offboard import (
    OffboardAsync,
    OffboardError,
    OffboardResult,
    PositionNedYaw,
    VelocityNedYaw,
)
from mavsdk.plugins.telemetry import FlightMode

from .tester import Tester, TesterError


@dataclass
class Result:
    start_without_setpoint: str = ""
    goto_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goto_time_s: float = math.nan
    goto_error_m: float = math.nan
    velocity_moved_east_m: float = math.nan
    hold_drift_m: float = math.nan
    modes: list[str] = field(default_factory=list)


async def ned(t: Tester) -> tuple[float, float, float]:
    p = (await t.telemetry.position_velocity_ned()).position
    return (p.north_m, p.east_m, p.down_m)


async def flight_mode(t: Tester) -> FlightMode:
    return await t.telemetry.flight_mode()


async def fly(
    t: Tester,
    goto_ned_m: tuple[float, float, float] = (3.0, 2.0, -3.0),
    takeoff_alt_m: float = 2.0,
    log=print,
    between=None,
) -> Result:
    """The flight card. ``between(step)`` (async, optional) runs after each named step."""
    r = Result(goto_ned_m=goto_ned_m)
    off = OffboardAsync(t.system)

    async def step(name: str) -> None:
        r.modes.append(f"{name}:{(await flight_mode(t)).name}")
        if between is not None:
            await between(name)

    await t.wait_until_ready()
    await t.set_takeoff_altitude(takeoff_alt_m)
    await t.arm()
    await t.takeoff()
    await t.wait_until_altitude(takeoff_alt_m, 0.2, 60.0)
    await step("takeoff")

    # MAVSDK refuses start() before a setpoint (client side); the vehicle refuses OFFBOARD
    # without a fresh stream (DO_SET_MODE 6 -> TEMPORARILY_REJECTED), see the tests.
    try:
        await off.start()
        r.start_without_setpoint = "accepted"
    except OffboardError as e:
        r.start_without_setpoint = e.result.name
    log(f"offboard.start() without a setpoint: {r.start_without_setpoint}")

    # Stream the current position first, then start (PX4 needs the stream before the switch).
    here = await ned(t)
    await off.set_position_ned(PositionNedYaw(here[0], here[1], here[2], 0.0))
    await off.start()

    async def offboard() -> bool:
        return await flight_mode(t) == FlightMode.OFFBOARD

    await t.wait_for("flight mode Offboard", offboard, 10.0)
    await step("offboard")

    n, e, d = goto_ned_m
    await off.set_position_ned(PositionNedYaw(n, e, d, 90.0))

    async def there() -> bool:
        return math.dist(await ned(t), goto_ned_m) < 0.3

    r.goto_time_s = await t.wait_for(f"goto {goto_ned_m}", there, 60.0)
    t0 = await t.vehicle_time_s()

    async def settled() -> bool:
        return await t.vehicle_time_s() - t0 > 5.0

    await t.wait_for("settle", settled, 30.0)
    r.goto_error_m = math.dist(await ned(t), goto_ned_m)
    log(f"goto {goto_ned_m}: reached in {r.goto_time_s:.1f} s, error after 5 s {r.goto_error_m:.3f} m")
    await step("goto")

    e0 = (await ned(t))[1]
    await off.set_velocity_ned(VelocityNedYaw(0.0, 1.0, 0.0, 90.0))

    async def moved() -> bool:
        return (await ned(t))[1] > e0 + 3.0

    await t.wait_for("velocity 1 m/s east", moved, 30.0)
    r.velocity_moved_east_m = (await ned(t))[1] - e0
    await step("velocity")

    await off.stop()  # Hold

    async def hold() -> bool:
        return await flight_mode(t) == FlightMode.HOLD

    await t.wait_for("flight mode Hold", hold, 10.0)
    t1 = await t.vehicle_time_s()

    async def braked() -> bool:
        return await t.vehicle_time_s() - t1 > 15.0

    await t.wait_for("brake in hold", braked, 30.0)
    p0 = await ned(t)
    t2 = await t.vehicle_time_s()

    async def held() -> bool:
        return await t.vehicle_time_s() - t2 > 5.0

    await t.wait_for("hold", held, 30.0)
    r.hold_drift_m = math.dist(await ned(t), p0)
    await step("hold")

    # PX4's offboard_land: over home, then 1 m/s down until the vehicle disarms itself.
    await off.set_position_ned(PositionNedYaw(0.0, 0.0, -takeoff_alt_m, 0.0))
    await off.start()

    async def over_home() -> bool:
        return math.dist(await ned(t), (0.0, 0.0, -takeoff_alt_m)) < 0.3

    await t.wait_for("back over home", over_home, 60.0)
    await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 1.0, 0.0))
    await t.wait_until_disarmed(120.0)
    await step("landed")
    return r


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", default="udpin://0.0.0.0:14540", help="MAVSDK connection URL")
    ap.add_argument("--north", type=float, default=3.0)
    ap.add_argument("--east", type=float, default=2.0)
    ap.add_argument("--alt", type=float, default=3.0, help="goto altitude above home, m")
    a = ap.parse_args(argv)

    async def run() -> Result:
        async with Tester(a.url) as t:
            return await fly(t, (a.north, a.east, -a.alt))

    try:
        r = asyncio.run(run())
    except (TesterError, OffboardError) as e:
        print(f"offboard flight failed: {e}")
        return 1
    print(r)
    return 0


__all__ = ["fly", "main", "Result", "OffboardResult"]
