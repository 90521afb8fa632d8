"""Global <-> local ENU projection, the same formula as ``quad_model::geo`` in Rust.

Equirectangular on a sphere of the WGS-84 equatorial radius around a home point, so a
waypoint written here and read back by the autopilot lands within a micrometre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_378_137.0


@dataclass(frozen=True)
class GeoPoint:
    lat_deg: float
    lon_deg: float
    alt_m: float

    def to_local_enu(self, home: "GeoPoint") -> tuple[float, float, float]:
        """ENU offset of this point from ``home``, m."""
        north = math.radians(self.lat_deg - home.lat_deg) * EARTH_RADIUS_M
        east = (
            math.radians(self.lon_deg - home.lon_deg)
            * EARTH_RADIUS_M
            * math.cos(math.radians(home.lat_deg))
        )
        return (east, north, self.alt_m - home.alt_m)

    @staticmethod
    def from_local_enu(home: "GeoPoint", east_m: float, north_m: float, up_m: float) -> "GeoPoint":
        return GeoPoint(
            lat_deg=home.lat_deg + math.degrees(north_m / EARTH_RADIUS_M),
            lon_deg=home.lon_deg
            + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg)))),
            alt_m=home.alt_m + up_m,
        )


#: The course's home (the demo's, and the tests' course profile): EPFL, Lausanne.
EPFL = GeoPoint(46.5191, 6.5668, 400.0)

#: The plant's default home (``sitl-plant`` without ``--home``): PX4 SITL's, Zurich.
PX4_HOME = GeoPoint(47.397742, 8.545594, 488.0)
