"""What each mavsdk major puts on the wire for our mission files, seen by a probe vehicle
(no simulator): the Mission-plugin conversion must reproduce the file's items, and MAVSDK's
own QGC importer must read our .plan as we do."""

from __future__ import annotations

import asyncio
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from mpc_gcs import missions as M
from mpc_gcs import sim as S
from mpc_gcs.tester import Tester
from probe_vehicle import ProbeVehicle

MISSIONS = Path(__file__).resolve().parents[1] / "missions"
SCRIPTS = MISSIONS.parent


def same_items(wire, file_items, global_frame: int):
    """The probe's MISSION_ITEM_INTs against the file's items (positions to 1e-7 degree)."""
    assert [w.command for w in wire] == [i.command for i in file_items]
    for w, i in zip(wire, file_items):
        if i.command in M.NAV_COMMANDS:
            assert w.frame == global_frame
            assert w.x == round(i.x * 1e7) and w.y == round(i.y * 1e7)
            assert abs(w.z - i.z) < 1e-4
        if i.command == M.NAV_WAYPOINT:
            assert abs(w.param2 - i.param2) < 1e-6, "acceptance radius"
            assert w.param1 == i.param1, "hold time (0: fly-through, 0.5 s: a stop)"
        if i.command == M.DO_CHANGE_SPEED:
            assert abs(w.param2 - i.param2) < 1e-6, "speed"


@pytest.mark.parametrize("name", ["mpc_letters", "square", "mpc_letters_x10"])
def test_mavsdk4_mission_plugin_uploads_the_file_items(name):
    port = S.free_udp_port()
    mission = M.load(MISSIONS / f"{name}.plan")

    async def upload():
        with ProbeVehicle(port) as v:
            async with Tester(f"udpin://127.0.0.1:{port}", log=lambda s: None) as t:
                await t.wait_until_ready(10.0)
                await t.upload_mission(mission)
                return list(v.items)

    wire = asyncio.run(asyncio.wait_for(upload(), 60))
    same_items(wire, mission.items, global_frame=3)  # mavsdk 4 writes frame 3


def test_mavsdk4_qgc_importer_reads_our_plan_as_we_do():
    port = S.free_udp_port()
    plan = MISSIONS / "mpc_letters.plan"

    async def imp():
        with ProbeVehicle(port):
            async with Tester(f"udpin://127.0.0.1:{port}", log=lambda s: None) as t:
                return await t.mission_raw.import_qgroundcontrol_mission(str(plan))

    data = asyncio.run(asyncio.wait_for(imp(), 60))
    ours = M.load(plan).items
    theirs = data.mission_items
    assert len(theirs) == len(ours)
    for a, b in zip(ours, theirs):
        assert (a.command, a.frame) == (b.command, b.frame)
        if a.command in M.NAV_COMMANDS:
            assert b.x == round(a.x * 1e7) and b.y == round(a.y * 1e7) and abs(b.z - a.z) < 1e-4


def classic_runners():
    """(label, argv prefix) for both ways to run an unmodified classic-API script."""
    return [
        ("mavsdk==3.17.4 in .venv-grpc", [S.grpc_python() or "missing-.venv-grpc"]),
        ("mavsdk-grpc 4.0.5 as mavsdk", [sys.executable, "-m", "mpc_gcs.grpc_alias"]),
    ]


@pytest.mark.parametrize("label, runner", classic_runners(), ids=["mavsdk3", "mavsdk-grpc4"])
def test_classic_grpc_api_uploads_the_file_items(label, runner, tmp_path):
    port, grpc_port = S.free_udp_port(), S.free_tcp_port()
    code = textwrap.dedent(
        f"""
        import asyncio, sys
        sys.path.insert(0, {str(SCRIPTS)!r})
        from mavsdk import System
        from mavsdk.mission import MissionPlan
        import mission_grpc
        from mpc_gcs import missions
        async def main():
            drone = System(port={grpc_port})
            await drone.connect(system_address="udpin://127.0.0.1:{port}")
            try:
                async for s in drone.core.connection_state():
                    if s.is_connected:
                        break
                plan = missions.to_simple_plan(missions.load("square"))
                await drone.mission.set_return_to_launch_after_mission(plan.rtl_after)
                await drone.mission.upload_mission(MissionPlan(mission_grpc.to_classic_items(plan)))
                print("uploaded")
            finally:
                drone._stop_mavsdk_server()
        asyncio.run(asyncio.wait_for(main(), 40))
        """
    )
    script = tmp_path / "upload_classic.py"
    script.write_text(code)
    with ProbeVehicle(port) as v:
        r = subprocess.run(runner + [str(script)], capture_output=True, text=True, timeout=60, cwd=SCRIPTS)
        wire = list(v.items)
    assert "uploaded" in r.stdout, f"{label}: " + r.stdout + r.stderr[-2000:]
    items = M.load("square").items
    same_items(wire, items, global_frame=6)  # the 3.x API writes frame 6
    assert math.isnan(wire[-1].param1) or wire[-1].param1 == 0.0
