"""Geofence with the real mavsdk 4 package, as a PX4 user drives it: upload an inclusion polygon
(Geofence plugin), download it back, a refused upload keeps it, clear it; then a goto that would
leave the fence is stopped by GF_ACTION (default 2, hold), judged on the plant's truth log."""

from __future__ import annotations

import asyncio

import pytest
from mavsdk.asyncio.plugins.geofence import (
    Circle,
    FenceType,
    GeofenceAsync,
    GeofenceData,
    GeofenceError,
    Point,
    Polygon,
)

from mavsdk.plugins.mission_raw import MissionItem as RawItem
from mavsdk.plugins.mission_raw import MissionRawError

from mpc_gcs import truth as T
from mpc_gcs.geo import GeoPoint
from mpc_gcs.tester import Tester

HALF_M = 8.0  # half side of the square fence around home


def square(home: GeoPoint, h: float) -> Polygon:
    pts = [GeoPoint.from_local_enu(home, e, n, 0.0) for e, n in ((-h, -h), (h, -h), (h, h), (-h, h))]
    return Polygon([Point(p.lat_deg, p.lon_deg) for p in pts], FenceType.INCLUSION)


def test_geofence_upload_download_clear_and_a_goto_stopped_at_the_fence(sim):
    out = {}

    async def flight():
        async with Tester(sim.mavsdk_url) as t:
            await t.wait_until_ready()
            h = await t.telemetry.home()
            home = GeoPoint(h.latitude_deg, h.longitude_deg, h.absolute_altitude_m)
            fence = GeofenceAsync(t.system)

            # Upload, download (same polygon), a refused upload keeps it, clear, upload again.
            poly = square(home, HALF_M)
            hole = GeoPoint.from_local_enu(home, 3.0, 3.0, 0.0)
            circle = Circle(Point(hole.lat_deg, hole.lon_deg), 1.0, FenceType.EXCLUSION)
            await fence.upload_geofence(GeofenceData([poly], [circle]))
            got = await fence.download_geofence()
            out["down_polys"] = [
                [(p.latitude_deg, p.longitude_deg) for p in g.points] for g in got.polygons
            ]
            out["down_circles"] = [(c.radius, c.fence_type) for c in got.circles]
            out["sent"] = [(p.latitude_deg, p.longitude_deg) for p in poly.points]
            # The Geofence plugin refuses bad fences itself; MissionRaw sends what it is given: a
            # polygon announcing 4 vertices with 3 sent, which the vehicle must refuse.
            bad = [
                RawItem(i, 5, 5001, 0, 1, 4.0, 0.0, 0.0, 0.0,
                        round(p.latitude_deg * 1e7), round(p.longitude_deg * 1e7), 0.0, 1)
                for i, p in enumerate(poly.points[:3])
            ]
            with pytest.raises(MissionRawError) as refused:
                await t.mission_raw.upload_geofence(bad)
            out["refused"] = str(refused.value)
            out["after_refusal"] = len((await fence.download_geofence()).polygons)
            # Rally points (QGC's Rally tab / MissionRaw): stored apart from the fence.
            rp = GeoPoint.from_local_enu(home, -4.0, 4.0, 0.0)
            rally = [RawItem(0, 6, 5100, 0, 1, 0.0, 0.0, 0.0, 0.0,
                             round(rp.lat_deg * 1e7), round(rp.lon_deg * 1e7), 5.0, 2)]
            await t.mission_raw.upload_rally_points(rally)
            out["rally"] = [(r.command, r.x, r.y, r.z, r.mission_type)
                            for r in await t.mission_raw.download_rallypoints()]
            out["rally_sent"] = [(r.command, r.x, r.y, r.z, r.mission_type) for r in rally]
            await fence.clear_geofence()
            out["after_clear"] = await fence.download_geofence()
            await fence.upload_geofence(GeofenceData([poly], []))

            # Take off inside, then a goto 20 m east: the breach holds it near the fence.
            await t.set_takeoff_altitude(2.5)
            await t.arm()
            await t.takeoff()
            await t.wait_until_altitude(2.5, 0.3, 40.0)
            far = GeoPoint.from_local_enu(home, 20.0, 0.0, 0.0)
            await t.action.goto_location(far.lat_deg, far.lon_deg, home.alt_m + 2.5, float("nan"))

            async def held() -> bool:
                p = await t.telemetry.position_velocity_ned()
                v = p.velocity
                return (
                    p.position.east_m > HALF_M
                    and abs(v.north_m_s) + abs(v.east_m_s) < 0.1
                    and (await t.telemetry.flight_mode()).name == "HOLD"
                )

            await t.wait_for("stopped beyond the fence edge", held, 60.0)
            out["mode"] = (await t.telemetry.flight_mode()).name
            await t.land()
            await t.wait_until_disarmed(60.0)

    asyncio.run(asyncio.wait_for(flight(), 240.0))
    sim.stop()
    print(out)
    # The polygon comes back vertex for vertex (1e-7 deg on the wire), the circle too.
    assert len(out["down_polys"]) == 1
    for (la, lo), (sla, slo) in zip(out["down_polys"][0], out["sent"], strict=True):
        assert abs(la - sla) < 1e-7 and abs(lo - slo) < 1e-7
    assert out["down_circles"] == [(1.0, FenceType.EXCLUSION)]
    assert "INVALID_SEQUENCE" in out["refused"], out["refused"]
    assert out["after_refusal"] == 1, "a refused upload keeps the stored fence"
    assert not out["after_clear"].polygons and not out["after_clear"].circles
    assert out["rally"] == out["rally_sent"]
    assert out["mode"] == "HOLD"

    truth = T.load(sim.truth_log)
    max_east = max(truth["x"])
    print(f"max east {max_east:.2f} m")
    assert HALF_M < max_east < HALF_M + 9.0, f"went {max_east:.1f} m east (fence at {HALF_M} m, goto at 20 m)"


def test_fence_capabilities_params_and_a_zone_without_home_dropped_pymavlink(sim):
    """AUTOPILOT_VERSION announces fence and rally; GF_* read as PX4's; an inclusion circle that
    does not contain home is stored as sent but not used, with PX4's critical text
    (navigator/geofence.cpp), so arming is not refused by it."""
    from mpc_gcs.link import Link, mav
    from mpc_gcs.missions import Item

    gcs = Link(sim.gcs_url)
    try:
        gcs.wait_heartbeat(30.0)
        assert gcs.command_long(mav.MAV_CMD_REQUEST_MESSAGE, 148) == mav.MAV_RESULT_ACCEPTED
        gcs.wait_wall("AUTOPILOT_VERSION", lambda m: True, 3.0, types=["AUTOPILOT_VERSION"])
        caps = gcs.last["AUTOPILOT_VERSION"].capabilities
        assert caps & mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        assert caps & mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        assert gcs.param_get("GF_ACTION").value == 2  # PX4's default: hold
        assert gcs.param_get("GF_MAX_HOR_DIST").value == 0.0
        gcs.wait_wall("GLOBAL_POSITION_INT", lambda m: True, 10.0, types=["GLOBAL_POSITION_INT"])
        p = gcs.last["GLOBAL_POSITION_INT"]
        home = GeoPoint(p.lat * 1e-7, p.lon * 1e-7, p.alt * 1e-3)
        far = GeoPoint.from_local_enu(home, 100.0, 0.0, 0.0)
        circle = Item(command=5003, frame=5, param1=20.0, x=far.lat_deg, y=far.lon_deg)
        assert gcs.mission_upload([circle], mission_type=1) == mav.MAV_MISSION_ACCEPTED
        back = gcs.mission_download(mission_type=1)
        assert [(it.command, it.param1) for it in back] == [(5003, 20.0)]
        gcs.spin_wall(0.5)
        assert any("doesn't contain Home" in text for _, _, text in gcs.statustexts), gcs.statustexts
        assert gcs.arm() == mav.MAV_RESULT_ACCEPTED
        assert gcs.arm(False) == mav.MAV_RESULT_ACCEPTED
    finally:
        gcs.close()
