"""Flight-card verbs over mavsdk 4 (native binding), after PX4's ``autopilot_tester``.

Every wait is measured on *vehicle* time, read from the autopilot's telemetry timestamps
(ATTITUDE_QUATERNION.time_boot_ms, as PX4's tester does), so a flight simulated faster or
slower than real time gets the same budget. A generous wall-clock cap still ends a wait
whose vehicle clock stopped (plant gone), so nothing hangs.

    async with Tester("udpin://0.0.0.0:14540") as t:
        await t.wait_until_ready()
        await t.upload_mission(missions.load("square"))
        await t.arm()
        await t.start_mission()
        await t.wait_until_mission_finished(timeout_s=300)
        await t.wait_until_disarmed(timeout_s=120)
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass
from typing import Awaitable, Callable, Optional

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from . import missions as M


class TesterError(RuntimeError):
    """A flight-card step that did not happen, with what was seen instead."""


@dataclass
class Snapshot:
    vehicle_time_s: float
    armed: bool
    in_air: bool
    flight_mode: str
    rel_alt_m: float
    lat_deg: float
    lon_deg: float
    mission_current: int
    mission_total: int


def mavsdk_items(plan: M.SimplePlan) -> list[MissionItem]:
    """The Mission plugin's items for a :class:`missions.SimplePlan` (mavsdk 4 names)."""
    actions = {
        "none": MissionItem.VehicleAction.NONE,
        "takeoff": MissionItem.VehicleAction.TAKEOFF,
        "land": MissionItem.VehicleAction.LAND,
    }
    out = []
    for s in plan.steps:
        out.append(
            MissionItem(
                latitude_deg=s.lat_deg,
                longitude_deg=s.lon_deg,
                relative_altitude_m=s.rel_alt_m,
                speed_m_s=s.speed_m_s,
                is_fly_through=s.is_fly_through,
                gimbal_pitch_deg=math.nan,
                gimbal_yaw_deg=math.nan,
                camera_action=MissionItem.CameraAction.NONE,
                loiter_time_s=s.loiter_time_s,
                camera_photo_interval_s=1.0,
                acceptance_radius_m=s.acceptance_radius_m,
                yaw_deg=s.yaw_deg,
                camera_photo_distance_m=math.nan,
                vehicle_action=actions[s.action],
            )
        )
    return out


class Tester:
    __test__ = False  # not a pytest class

    def __init__(
        self,
        url: str = "udpin://0.0.0.0:14540",
        wall_cap_factor: float = 4.0,
        wall_cap_min_s: float = 60.0,
        min_wall_s: float = 5.0,
        log: Callable[[str], None] = print,
    ):
        self.url = url
        self.wall_cap_factor = wall_cap_factor
        self.wall_cap_min_s = wall_cap_min_s
        self.min_wall_s = min_wall_s
        self.log = log
        self._mavsdk: Optional[Mavsdk] = None
        self.system = None

    # -- connection -------------------------------------------------------------------------

    async def __aenter__(self) -> "Tester":
        await self.connect()
        return self

    async def __aexit__(self, *exc) -> None:
        self.close()

    async def connect(self, timeout_s: float = 30.0) -> None:
        """Wait (wall clock: no vehicle clock yet) for the first autopilot on ``url``."""
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        self._mavsdk = Mavsdk(cfg)
        await self._mavsdk.add_any_connection(self.url)
        self.log(f"waiting for an autopilot on {self.url}")
        self.system = await self._mavsdk.first_autopilot(timeout_s=timeout_s)
        if self.system is None:
            raise TesterError(f"no autopilot heard on {self.url} within {timeout_s:.0f} s")
        self.telemetry = TelemetryAsync(self.system)
        self.action = ActionAsync(self.system)
        self.mission = MissionAsync(self.system)
        self.mission_raw = MissionRawAsync(self.system)
        self.param = ParamAsync(self.system)
        self.log(f"connected to system {await self.system.get_system_id()}")

    def close(self) -> None:
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None

    # -- the vehicle clock ------------------------------------------------------------------

    async def vehicle_time_s(self) -> float:
        """Autopilot time since boot, s (0 until the first ATTITUDE_QUATERNION)."""
        q = await self.telemetry.attitude_quaternion()
        return q.timestamp_us * 1e-6

    async def wait_for(
        self,
        what: str,
        predicate: Callable[[], Awaitable[bool]],
        timeout_s: float,
        poll_s: float = 0.05,
    ) -> float:
        """Poll ``predicate`` until true; fail after ``timeout_s`` of vehicle time.

        Returns the vehicle time it took. The wall cap is ``wall_cap_factor`` times the
        vehicle budget (at least ``wall_cap_min_s``): it only catches a stopped clock. A
        vehicle-time failure also needs ``min_wall_s`` of wall time: in lockstep the vehicle
        clock can outrun MAVSDK's own wall-clock retries (0.5-1 s) many times over.
        """
        wall_cap = max(self.wall_cap_min_s, self.wall_cap_factor * timeout_s)
        wall0 = time.monotonic()
        t0 = await self.vehicle_time_s()
        while True:
            if await predicate():
                return await self.vehicle_time_s() - t0
            now = await self.vehicle_time_s()
            if t0 == 0.0 and now > 0.0:
                t0 = now  # the clock started while we waited
            if t0 > 0.0 and now - t0 > timeout_s and time.monotonic() - wall0 > self.min_wall_s:
                raise TesterError(f"{what}: not within {timeout_s:.1f} s of vehicle time")
            if time.monotonic() - wall0 > wall_cap:
                raise TesterError(
                    f"{what}: not within {wall_cap:.0f} s of wall time "
                    f"(vehicle clock advanced {now - t0:.1f} s)"
                )
            await asyncio.sleep(poll_s)

    # -- flight-card verbs ------------------------------------------------------------------

    async def wait_until_ready(self, timeout_s: float = 30.0) -> None:
        """health_all_ok, then is_armable (PX4 tester: 30 s and 45 s)."""

        async def healthy() -> bool:
            return bool(await self.telemetry.health_all_ok())

        async def armable() -> bool:
            return bool((await self.telemetry.health()).is_armable)

        await self.wait_for("health_all_ok", healthy, timeout_s)
        await self.wait_for("is_armable", armable, 1.5 * timeout_s)
        self.log("vehicle ready (health all ok, armable)")

    async def set_takeoff_altitude(self, alt_m: float) -> None:
        await self.action.set_takeoff_altitude(alt_m)

    async def arm(self) -> None:
        await self.action.arm()
        await self.wait_for("armed", self._armed, 5.0)
        self.log("armed")

    async def takeoff(self) -> None:
        await self.action.takeoff()

    async def land(self) -> None:
        await self.action.land()

    async def return_to_launch(self) -> None:
        await self.action.return_to_launch()

    async def upload_mission(self, mission: M.Mission) -> None:
        """Upload through the Mission plugin (what a PX4 user's script does)."""
        plan = M.to_simple_plan(mission)
        await self.mission.set_return_to_launch_after_mission(plan.rtl_after)
        await self.mission.upload_mission(MissionPlan(mavsdk_items(plan)))
        self.log(f"uploaded {len(plan.steps)} mission items" + (" + RTL" if plan.rtl_after else ""))

    async def start_mission(self) -> None:
        await self.mission.start_mission()
        self.log("mission started")

    async def progress(self) -> tuple[int, int]:
        p = await self.mission.mission_progress()
        return p.current, p.total

    async def wait_until_mission_finished(
        self, timeout_s: float, on_progress: Optional[Callable[[int, int, float], None]] = None
    ) -> float:
        last = [(-2, -2)]

        async def finished() -> bool:
            cur = await self.progress()
            if cur != last[0]:
                last[0] = cur
                if on_progress is not None:
                    on_progress(cur[0], cur[1], await self.vehicle_time_s())
            return bool(await self.mission.is_mission_finished())

        return await self.wait_for("mission finished", finished, timeout_s)

    async def wait_until_in_air(self, timeout_s: float = 45.0) -> float:
        async def in_air() -> bool:
            return bool(await self.telemetry.in_air())

        return await self.wait_for("in air", in_air, timeout_s)

    async def wait_until_altitude(self, rel_alt_m: float, tol_m: float, timeout_s: float) -> float:
        async def there() -> bool:
            return abs((await self.telemetry.position()).relative_altitude_m - rel_alt_m) < tol_m

        return await self.wait_for(f"altitude {rel_alt_m:.2f} m", there, timeout_s)

    async def wait_until_disarmed(self, timeout_s: float = 180.0) -> float:
        async def disarmed() -> bool:
            return not await self._armed()

        t = await self.wait_for("disarmed", disarmed, timeout_s)
        self.log("disarmed")
        return t

    async def home(self):
        """The vehicle's home (HOME_POSITION) as a :class:`mpc_gcs.geo.GeoPoint`."""
        from .geo import GeoPoint

        h = await self.telemetry.home()
        return GeoPoint(h.latitude_deg, h.longitude_deg, h.absolute_altitude_m)

    async def snapshot(self) -> Snapshot:
        pos = await self.telemetry.position()
        cur, tot = await self.progress()
        return Snapshot(
            vehicle_time_s=await self.vehicle_time_s(),
            armed=await self._armed(),
            in_air=bool(await self.telemetry.in_air()),
            flight_mode=(await self.telemetry.flight_mode()).name,
            rel_alt_m=pos.relative_altitude_m,
            lat_deg=pos.latitude_deg,
            lon_deg=pos.longitude_deg,
            mission_current=cur,
            mission_total=tot,
        )

    async def _armed(self) -> bool:
        return bool(await self.telemetry.armed())


__all__ = ["Tester", "TesterError", "Snapshot", "mavsdk_items", "ActionError"]
