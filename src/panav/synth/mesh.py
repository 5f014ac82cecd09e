"""A synthetic building as a triangle mesh: the stand-in for a Matterport, Polycam or BIM export.

The same surfaces the point sampler covers (each region's floor, ceiling and the inner faces of
its walls, the door openings cut out of them, door leaves and furniture), drawn as exact
triangles instead of jittered points: :class:`MeshSampler` has :class:`~panav.synth.sampling.Sampler`'s
interface, and its ``horizontal``, ``vertical`` and ``box`` return triangle corners, three rows per
triangle, so :func:`~panav.synth.sampling.sample_region` lays out a mesh unchanged. Windows are not
cut (a mesh's glass is wall). The furniture is placed by its own draw of the seed, so it stands
elsewhere than in the point cloud of the same seed; the rooms, doors and walls are the same.

Written as a Wavefront OBJ with vertex colours (``v x y z r g b``), which trimesh, Blender,
MeshLab and Open3D read.
"""
from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from .._io import write_bytes_atomic
from .layout import Layout
from .sampling import Sampler, sample_region

mesh_seed_offset = 7919  # the furniture's draw: seed + this (the point cloud's draw is the seed)


def _quad(a, b, c, d) -> np.ndarray:
    """Two triangles (a, b, c), (a, c, d) of the quad a-b-c-d: float64 (6, 3) [m]."""
    return np.array([a, b, c, a, c, d], np.float64)


class MeshSampler(Sampler):
    """A :class:`~panav.synth.sampling.Sampler` whose surfaces are triangles (three rows per triangle) [m]."""

    def colors(self, n: int, base, spread: float = 12.0) -> np.ndarray:
        """One colour for a surface's corners (no noise: shared corners merge) uint8 (n, 3)."""
        return np.tile(np.clip(np.asarray(base, np.float64), 0, 255).astype(np.uint8), (n, 1))

    def horizontal(self, x0, x1, y0, y1, h) -> np.ndarray:
        z = self.z0 + h
        return _quad((x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)).astype(np.float32)

    def vertical(self, p0, p1, h0, h1, holes=()) -> np.ndarray:
        """The vertical rectangle over p0-p1 (x, y) [m] from h0 to h1 [m], less ``holes`` ((a0, a1, hmax):
        metres along the segment, open from the floor up to hmax [m])."""
        p0 = np.asarray(p0, np.float64)
        p1 = np.asarray(p1, np.float64)
        length = float(np.linalg.norm(p1 - p0))
        if length <= 0 or h1 <= h0:
            return np.empty((0, 3), np.float32)
        d = (p1 - p0) / length
        cuts = sorted({0.0, length, *(min(max(a, 0.0), length) for h in holes for a in h[:2])})
        tris = []
        for a0, a1 in zip(cuts[:-1], cuts[1:]):
            if a1 - a0 <= 1e-9:
                continue
            mid = (a0 + a1) / 2
            bottom = max([h0] + [hmax for ha0, ha1, hmax in holes if ha0 <= mid <= ha1])
            if bottom >= h1:
                continue
            q0, q1 = p0 + a0 * d, p0 + a1 * d
            tris.append(_quad((*q0, self.z0 + bottom), (*q1, self.z0 + bottom), (*q1, self.z0 + h1),
                              (*q0, self.z0 + h1)))
        return (np.concatenate(tris) if tris else np.empty((0, 3))).astype(np.float32)


def building_mesh(layout: Layout, *, floor_z: float, ceiling_m: float, seed: int = 0,
                  furniture: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The triangles of a layout's building.

    Parameters
    ----------
    layout : Layout
        The floor plan (a :class:`~panav.synth.building.SynthBuilding`'s ``layout``).
    floor_z : float, keyword-only
        The floor's height [m].
    ceiling_m : float, keyword-only
        Floor to ceiling [m].
    seed : int, keyword-only
        The furniture's placement and the colours' noise.

    Returns
    -------
    corners : ndarray of float32, shape (3 T, 3)
        The T triangles' corners x, y, z [m], three rows per triangle (counter-clockwise is not promised).
    colors : ndarray of uint8, shape (3 T, 3)
        Each corner's RGB.
    """
    rng = np.random.default_rng(seed + mesh_seed_offset)
    smp = MeshSampler(rng, 1.0, floor_z)
    regions = sorted((r for r in layout.regions if r.kind != "void"), key=lambda r: r.name)
    tints = rng.normal(0, 10, (len(regions), 3))
    xyz, rgb = [], []
    for region, tint in zip(regions, tints):
        for _cls, pts, cols in sample_region(region, layout, smp, ceiling_m, tint, rng, furniture=furniture):
            xyz.append(pts)
            rgb.append(cols)
    return np.concatenate(xyz), np.concatenate(rgb)


def write_obj(corners: np.ndarray, colors: np.ndarray, path: str | os.PathLike) -> Path:
    """Write triangles (:func:`building_mesh`'s arrays) as a Wavefront OBJ with vertex colours, shared corners
    merged; atomically. Returns the path."""
    corners = np.asarray(corners, np.float64).round(4)
    key = np.column_stack([corners, colors.astype(np.float64)])
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3) + 1  # OBJ counts from 1
    buf = io.StringIO()
    buf.write(f"# panav synthetic building mesh: {len(uniq)} vertices, {len(faces)} triangles [m]\n")
    np.savetxt(buf, np.column_stack([uniq[:, :3], uniq[:, 3:] / 255.0]), fmt="v %.4f %.4f %.4f %.4f %.4f %.4f")
    np.savetxt(buf, faces, fmt="f %d %d %d")
    path = Path(path)
    write_bytes_atomic(path, buf.getvalue().encode("ascii"))
    return path
