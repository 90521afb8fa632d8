#!/usr/bin/env python3
"""Fly a mission with the classic gRPC MAVSDK-Python API (``mavsdk`` < 4), written the way
PX4 users have written mission scripts for years: ``System()``, ``connect(system_address=...)``,
``connection_state()``, ``health()``, ``MissionPlan(...)``, ``start_mission()``,
``mission_progress()``, then RTL and ``armed()`` until disarmed.

It needs the classic package under its old import name, so it runs from the second venv
that ``scripts/python-tests.sh`` creates (``.venv-grpc``, ``mavsdk==3.17.4``):

    .venv-grpc/bin/python gcs-scripts/mission_grpc.py --mission gcs-scripts/missions/square.plan

Exit status 0 when the mission was flown and the vehicle disarmed, 1 on failure, 2 for
bad arguments. ``--timeout`` is wall-clock seconds (the classic API has no vehicle clock
helper; run the simulator in real time or give it slack).
"""

import argparse
import asyncio
import os
import sys

from mavsdk import System
from mavsdk.mission import MissionItem, MissionPlan

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mpc_gcs import missions  # noqa: E402  (standard library only)


def to_classic_items(plan):
    actions = {
        "none": MissionItem.VehicleAction.NONE,
        "takeoff": MissionItem.VehicleAction.TAKEOFF,
        "land": MissionItem.VehicleAction.LAND,
    }
    items = []
    for s in plan.steps:
        items.append(
            MissionItem(
                s.lat_deg,
                s.lon_deg,
                s.rel_alt_m,
                s.speed_m_s,
                s.is_fly_through,
                float("nan"),
                float("nan"),
                MissionItem.CameraAction.NONE,
                s.loiter_time_s,
                float("nan"),
                s.acceptance_radius_m,
                s.yaw_deg,
                float("nan"),
                actions[s.action],
            )
        )
    return items


async def print_mission_progress(drone):
    async for mission_progress in drone.mission.mission_progress():
        print(f"Mission progress: {mission_progress.current}/{mission_progress.total}", flush=True)


async def run(args):
    mission = missions.load(args.mission)
    plan = missions.to_simple_plan(mission)

    drone = System(port=args.grpc_port)
    await drone.connect(system_address=args.url)
    try:
        await fly(drone, mission, plan)
    finally:
        # The embedded mavsdk_server would otherwise outlive a failed run.
        drone._stop_mavsdk_server()


async def fly(drone, mission, plan):

    print("Waiting for drone to connect...", flush=True)
    async for state in drone.core.connection_state():
        if state.is_connected:
            print("-- Connected to drone!", flush=True)
            break

    print("Waiting for drone to have a global position estimate...", flush=True)
    async for health in drone.telemetry.health():
        if health.is_global_position_ok and health.is_home_position_ok:
            print("-- Global position estimate OK", flush=True)
            break

    mission_plan = MissionPlan(to_classic_items(plan))
    await drone.mission.set_return_to_launch_after_mission(plan.rtl_after)
    print(f"-- Uploading mission {mission.name} ({len(mission_plan.mission_items)} items)", flush=True)
    await drone.mission.upload_mission(mission_plan)

    print("-- Arming", flush=True)
    await drone.action.arm()

    progress = asyncio.ensure_future(print_mission_progress(drone))
    print("-- Starting mission", flush=True)
    await drone.mission.start_mission()

    while not await drone.mission.is_mission_finished():
        await asyncio.sleep(0.2)
    print("-- Mission finished", flush=True)

    ends_itself = plan.rtl_after or (plan.steps and plan.steps[-1].action == "land")
    if not ends_itself:
        print("-- Return to launch", flush=True)
        await drone.action.return_to_launch()

    async for armed in drone.telemetry.armed():
        if not armed:
            print("-- Disarmed", flush=True)
            break
    progress.cancel()
    print(f"OK: {mission.name} flown and disarmed", flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(
        prog="mission_grpc.py",
        description="Fly a mission with the classic gRPC MAVSDK-Python API (mavsdk < 4).",
    )
    p.add_argument("--url", default="udpin://0.0.0.0:14540", help="system_address for connect() (default %(default)s)")
    p.add_argument(
        "--mission",
        default="letters",
        help="built-in name (letters, letters-x10, square) or a .plan / .waypoints file (default %(default)s)",
    )
    p.add_argument("--grpc-port", type=int, default=50051, help="port of the embedded mavsdk_server (default %(default)s)")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock seconds for the whole flight (default %(default)s)")
    args = p.parse_args(argv)
    try:
        asyncio.run(asyncio.wait_for(run(args), args.timeout))
        return 0
    except asyncio.TimeoutError:
        print(f"FAILED: not done within {args.timeout:.0f} s", file=sys.stderr)
    except missions.MissionFileError as e:
        print(f"FAILED: mission: {e}", file=sys.stderr)
    except Exception as e:  # ActionError, MissionError, grpc errors
        print(f"FAILED: {type(e).__name__}: {e}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
