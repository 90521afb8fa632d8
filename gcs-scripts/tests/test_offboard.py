"""OFFBOARD with the real mavsdk 4 package, as PX4's ``test_multicopter_offboard.cpp`` flies it,
judged on the plant's truth log; the vehicle-side refusal checked with pymavlink."""

from __future__ import annotations

import asyncio
import math
import subprocess
import sys
from pathlib import Path

from mpc_gcs import truth as T
from mpc_gcs.link import Link, mav
from mpc_gcs.offboard_mavsdk import fly
from mpc_gcs.tester import Tester


def test_offboard_goto_velocity_stop_and_offboard_land(paced_sim):
    sim = paced_sim
    goto = (3.0, 2.0, -3.0)  # NED
    refusal = {}

    async def between(step: str) -> None:
        if step == "takeoff":
            # No stream yet: PX4 answers DO_SET_MODE 6 with TEMPORARILY_REJECTED. The GCS link is
            # opened only now: in fast lockstep an idle pymavlink socket fills with old streams.
            gcs = Link(sim.gcs_url)
            try:
                gcs.wait_heartbeat(30.0)
                refusal["ack"] = gcs.set_mode_px4(6, 0)
            finally:
                gcs.close()

    async def flight():
        async with Tester(sim.mavsdk_url) as t:
            return await fly(t, goto, between=between)

    r = asyncio.run(asyncio.wait_for(flight(), 240.0))
    sim.stop()
    print(r)
    assert refusal["ack"] == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert r.start_without_setpoint == "NO_SETPOINT_SET"
    # MAVSDK's flight_mode after each step (disarmed after the landing: Hold again).
    assert [m.split(":")[1] for m in r.modes] == ["HOLD", "OFFBOARD", "OFFBOARD", "OFFBOARD", "HOLD", "HOLD"], r.modes
    assert r.goto_error_m < 0.3, f"settled {r.goto_error_m:.3f} m from the goto point"
    assert r.velocity_moved_east_m > 3.0
    assert r.hold_drift_m < 0.2, f"drifted {r.hold_drift_m:.2f} m in Hold"

    truth = T.load(sim.truth_log)
    n, e, d = goto
    closest = min(
        math.dist((truth["x"][i], truth["y"][i], truth["z"][i]), (e, n, -d)) for i in range(len(truth))
    )
    assert closest < 0.3, f"the plant came within {closest:.3f} m of the goto point"
    assert max(truth["x"]) > e + 3.0, "the velocity setpoint moved it east"
    home = math.dist(truth.xy()[-1], (0.0, 0.0))
    assert home < 2.0, f"landed {home:.2f} m from home (PX4: within 2 m)"
    assert truth["landed"][-1] == 1.0 and abs(truth["z"][-1]) < 0.05


def test_offboard_body_velocity_and_global_position(paced_sim):
    """MAVSDK's set_velocity_body (BODY_NED, rotated by the attitude) and set_position_global
    (GLOBAL_RELATIVE_ALT_INT, the shared projection), judged on the truth log."""
    sim = paced_sim
    from mavsdk.asyncio.plugins.offboard import (
        OffboardAsync,
        PositionGlobalYaw,
        PositionNedYaw,
        VelocityBodyYawspeed,
    )

    async def flight():
        async with Tester(sim.mavsdk_url) as t:
            await t.wait_until_ready()
            await t.arm()
            off = OffboardAsync(t.system)
            # Armed on the ground: stream, start, and OFFBOARD takes off to 2 m facing north.
            await off.set_position_ned(PositionNedYaw(0.0, 0.0, -2.0, 0.0))
            await off.start()

            async def up() -> bool:
                p = (await t.telemetry.position_velocity_ned()).position
                return abs(p.down_m + 2.0) < 0.2

            await t.wait_for("up at 2 m", up, 60.0)
            # Facing north, "forward" is north and "right" is east.
            await off.set_velocity_body(VelocityBodyYawspeed(1.0, 0.5, 0.0, 0.0))

            async def moved() -> bool:
                return (await t.telemetry.position_velocity_ned()).position.north_m > 3.0

            await t.wait_for("forward 3 m", moved, 30.0)
            # A global goto 4 m east of home, 3 m above it.
            home = await t.telemetry.home()
            lat, lon = home.latitude_deg, home.longitude_deg + 4.0 / (6378137.0 * math.cos(math.radians(home.latitude_deg))) * 180.0 / math.pi
            await off.set_position_global(
                PositionGlobalYaw(lat, lon, 3.0, 0.0, PositionGlobalYaw.AltitudeType.REL_HOME)
            )

            async def there() -> bool:
                p = (await t.telemetry.position_velocity_ned()).position
                return math.dist((p.north_m, p.east_m, p.down_m), (0.0, 4.0, -3.0)) < 0.3

            await t.wait_for("global goto", there, 60.0)
            await t.land()
            await t.wait_until_disarmed(120.0)

    asyncio.run(asyncio.wait_for(flight(), 240.0))
    sim.stop()
    truth = T.load(sim.truth_log)
    # Body velocity forward + right while facing north: north and east both grew, north twice as fast.
    i = next(k for k in range(len(truth)) if truth["y"][k] > 3.0)
    assert 1.0 < truth["x"][i] < 2.5, f"east {truth['x'][i]:.2f} m when 3 m north (right 0.5 : forward 1)"
    closest = min(
        math.dist((truth["x"][k], truth["y"][k], truth["z"][k]), (4.0, 0.0, 3.0)) for k in range(len(truth))
    )
    assert closest < 0.3, f"the global goto came within {closest:.3f} m"


def test_the_shipped_offboard_script_flies_its_goto(paced_sim):
    """The README's `gcs-scripts/offboard_mavsdk.py` as a user runs it, judged on the truth log."""
    sim = paced_sim
    script = Path(__file__).resolve().parents[1] / "offboard_mavsdk.py"
    r = subprocess.run(
        [sys.executable, str(script), "--url", sim.mavsdk_url, "--north", "2", "--east", "-1", "--alt", "2.5"],
        capture_output=True, text=True, timeout=240,
    )
    assert r.returncode == 0, f"offboard_mavsdk.py failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    sim.stop()
    truth = T.load(sim.truth_log)
    closest = min(
        math.dist((truth["x"][i], truth["y"][i], truth["z"][i]), (-1.0, 2.0, 2.5)) for i in range(len(truth))
    )
    assert closest < 0.3, f"the plant came within {closest:.3f} m of the script's goto point"
    assert truth["landed"][-1] == 1.0
