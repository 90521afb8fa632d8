"""The plant's truth log (CSV, header in ``sitl-plant/src/truth_log.rs``) and path geometry,
so tests judge a flight by what the plant did, not by what the autopilot reports.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence


@dataclass
class Truth:
    """Columns as lists: ``t_s``, ``x``/``y``/``z`` (ENU m), ``roll``, ``pitch``, ``yaw``,
    ``u1``..``u4``, ``extra_mass_kg``, ``landed`` (0/1) and whatever else the header has."""

    cols: dict[str, list[float]]

    def __len__(self) -> int:
        return len(self.cols.get("t_s", []))

    def __getitem__(self, name: str) -> list[float]:
        return self.cols[name]

    def rows_between(self, t0: float, t1: float) -> range:
        t = self.cols["t_s"]
        lo = next((i for i, v in enumerate(t) if v >= t0), len(t))
        hi = next((i for i, v in enumerate(t) if v > t1), len(t))
        return range(lo, hi)

    def xy(self, rows: range | None = None) -> list[tuple[float, float]]:
        rows = rows if rows is not None else range(len(self))
        x, y = self.cols["x"], self.cols["y"]
        return [(x[i], y[i]) for i in rows]

    def airborne_rows(self) -> range:
        landed = self.cols["landed"]
        idx = [i for i, v in enumerate(landed) if v < 0.5]
        return range(idx[0], idx[-1] + 1) if idx else range(0)

    def max_tilt_rad(self) -> float:
        r, p = self.cols["roll"], self.cols["pitch"]
        # Tilt of the body z axis for R = Rx(roll) Ry(pitch) Rz(yaw): cos(tilt) = cos(roll) cos(pitch).
        return max((math.acos(max(-1.0, min(1.0, math.cos(a) * math.cos(b)))) for a, b in zip(r, p)), default=0.0)


def load(path: Path | str) -> Truth:
    with open(path, newline="") as f:
        rd = csv.reader(f)
        head = [h.strip() for h in next(rd)]
        cols: dict[str, list[float]] = {h: [] for h in head}
        for row in rd:
            if len(row) != len(head):
                continue  # a last line cut by a kill
            for h, v in zip(head, row):
                cols[h].append(float(v))
    for need in ("t_s", "x", "y", "z", "landed"):
        if need not in cols:
            raise ValueError(f"{path}: truth log has no column {need!r}")
    return Truth(cols)


def point_segment_m(p, a, b) -> float:
    dx, dy = b[0] - a[0], b[1] - a[1]
    len2 = dx * dx + dy * dy
    t = 0.0 if len2 == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2))
    return math.hypot(p[0] - (a[0] + t * dx), p[1] - (a[1] + t * dy))


def cross_track_m(p, polyline: Sequence[tuple[float, float]]) -> float:
    """Horizontal distance from ``p`` to the nearest point of the polyline."""
    if len(polyline) == 1:
        return math.dist(p, polyline[0])
    return min(point_segment_m(p, polyline[i], polyline[i + 1]) for i in range(len(polyline) - 1))


def corner_miss_m(path: Sequence[tuple[float, float]], corners: Sequence[tuple[float, float]]) -> list[float]:
    """For each corner, the distance to the nearest point of the flown path (as straight pieces)."""
    if len(path) < 2:
        return [math.inf for _ in corners]
    return [cross_track_m(c, path) for c in corners]


def stretch(
    truth: Truth,
    first: tuple[float, float],
    last: tuple[float, float],
    radius_m: float,
    first_alt_m: float | None = None,
) -> range:
    """Rows from the first time within ``radius_m`` of ``first`` (at ``first_alt_m``, if given)
    to the closest approach to ``last`` after it."""
    xy = truth.xy()
    z = truth["z"]

    def at_first(i: int) -> bool:
        near = math.dist(xy[i], first) <= radius_m and truth["landed"][i] < 0.5
        return near and (first_alt_m is None or abs(z[i] - first_alt_m) <= radius_m)

    start = next((i for i in range(len(xy)) if at_first(i)), None)
    if start is None:
        return range(0)
    end = min(range(start, len(xy)), key=lambda i: math.dist(xy[i], last))
    return range(start, end + 1)


def rms(values: Sequence[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan
