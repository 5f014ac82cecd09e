"""The scan frame versus the robot's map frame: a 2-D rigid transform (x, y, yaw).

``map = R(yaw) @ scan + (x, y)``. :func:`estimate_alignment` fits it by least squares
(the Kabsch/Umeyama solution without scale) to two or more point pairs, as when a scan
is aligned by hand to the robot's lidar map (the paper's real-office experiment).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Alignment:
    """scan -> map: rotate by ``yaw_rad`` about the scan origin, then shift by (x_m, y_m)."""

    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0
    residual_m: float | None = None  # RMS error of the fit [m], when estimated
    pairs: int = 0

    @property
    def identity(self) -> bool:
        return self.x_m == 0 and self.y_m == 0 and self.yaw_rad == 0

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """Map-frame (x, y) [m] of scan-frame points (N, 2) [m]."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return xy @ np.array([[c, s], [-s, c]]) + np.array([self.x_m, self.y_m])

    def inverse(self, xy: np.ndarray) -> np.ndarray:
        """Scan-frame (x, y) [m] of map-frame points (N, 2) [m]."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2) - np.array([self.x_m, self.y_m])
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return xy @ np.array([[c, -s], [s, c]])

    def after_shift(self, offset_xy) -> "Alignment":
        """The transform of points first shifted by ``offset_xy`` [m], then by this one.

        A georeferenced scan's maps live in a local frame (scan = local + offset); the
        export applies ``align.after_shift(offset)`` to local coordinates, so that
        every output is in the scan's own frame (or the robot's, when aligned).
        """
        ox, oy = (float(v) for v in offset_xy)
        if ox == 0 and oy == 0:
            return self
        sx, sy = self.apply(np.array([[ox, oy]]))[0] - np.array([self.x_m, self.y_m])  # R @ offset
        return Alignment(self.x_m + float(sx), self.y_m + float(sy), self.yaw_rad, self.residual_m, self.pairs)

    def to_dict(self) -> dict:
        return {"x_m": round(self.x_m, 6), "y_m": round(self.y_m, 6), "yaw_rad": round(self.yaw_rad, 9),
                "residual_m": None if self.residual_m is None else round(self.residual_m, 6), "pairs": self.pairs}

    @classmethod
    def from_dict(cls, d: dict | None) -> "Alignment":
        if not d:
            return cls()
        return cls(float(d["x_m"]), float(d["y_m"]), float(d["yaw_rad"]), d.get("residual_m"), int(d.get("pairs", 0)))

    @classmethod
    def parse(cls, text: str, *, option: str = "--align") -> "Alignment":
        """``"x,y,yaw"`` with x, y [m] and yaw [rad]; ``option``: the option it came from, for the message."""
        try:
            x, y, yaw = (float(v) for v in text.split(","))
        except ValueError:
            raise InputError(f"{option} must be x,y,yaw (metres, metres, radians), got '{text[:60]}'") from None
        if not all(math.isfinite(v) and abs(v) < 1e7 for v in (x, y, yaw)):
            raise InputError(f"{option} needs finite numbers under 1e7 (metres, metres, radians), got '{text[:60]}'")
        return cls(x, y, yaw)


def parse_pair(text: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """``"sx,sy:mx,my"`` -> ((sx, sy), (mx, my)) [m]."""
    try:
        a, b = text.split(":")
        sx, sy = (float(v) for v in a.split(","))
        mx, my = (float(v) for v in b.split(","))
    except ValueError:
        raise InputError(f"a point pair is scan_x,scan_y:map_x,map_y in metres, got '{text}'") from None
    if not all(math.isfinite(v) and abs(v) < 1e7 for v in (sx, sy, mx, my)):
        raise InputError(f"--pair needs finite coordinates under 1e7 m, got '{text}'")
    return (sx, sy), (mx, my)


def estimate_alignment(scan_xy, map_xy) -> Alignment:
    """Least-squares rigid transform taking ``scan_xy`` (N, 2) onto ``map_xy`` (N, 2) [m].

    Raises
    ------
    InputError
        Fewer than two pairs, or the scan points (nearly) coincide, so the rotation is
        undetermined.
    """
    p = np.asarray(scan_xy, dtype=np.float64).reshape(-1, 2)
    q = np.asarray(map_xy, dtype=np.float64).reshape(-1, 2)
    if len(p) != len(q):
        raise InputError("as many scan points as map points are needed")
    if len(p) < 2:
        raise InputError(f"an alignment needs at least two point pairs, got {len(p)}",
                         hint="give --pair scan_x,scan_y:map_x,map_y twice or more")
    pc, qc = p.mean(axis=0), q.mean(axis=0)
    P, Q = p - pc, q - qc
    if np.sqrt((P ** 2).sum(axis=1).max()) < 1e-3:
        raise InputError("the scan points coincide: the rotation is undetermined",
                         hint="pick points at least a metre apart")
    # 2-D Kabsch: yaw maximising sum(q . R p)
    num = float((P[:, 0] * Q[:, 1] - P[:, 1] * Q[:, 0]).sum())
    den = float((P[:, 0] * Q[:, 0] + P[:, 1] * Q[:, 1]).sum())
    yaw = math.atan2(num, den)
    c, s = math.cos(yaw), math.sin(yaw)
    t = qc - pc @ np.array([[c, s], [-s, c]])
    a = Alignment(float(t[0]), float(t[1]), yaw)
    res = float(np.sqrt(((a.apply(p) - q) ** 2).sum(axis=1).mean()))
    return Alignment(a.x_m, a.y_m, a.yaw_rad, res, len(p))
