"""OFFBOARD with the real mavsdk 4 package, as PX4's ``test_multicopter_offboard.cpp`` flies it,
judged on the plant's truth log; the vehicle-side refusal checked with pymavlink."""

from __future__ import annotations

import asyncio
import math

from mpc_gcs import truth as T
from mpc_gcs.link import Link, mav
from mpc_gcs.offboard_mavsdk import fly
from mpc_gcs.tester import Tester


def test_offboard_goto_velocity_stop_and_offboard_land(sim):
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
