"""Meshes (OBJ, GLB/glTF, PLY with faces) sampled into point clouds.

Phone and tablet LiDAR apps and photogrammetry export meshes, whose large flat floors and
walls have few vertices: a mesh read as its vertices is mostly "unobserved". Here every
triangle is sampled uniformly by area at ``spacing_m`` (about one point per
``spacing_m``^2, a seeded draw, so the same file gives the same cloud), coloured from the
texture (the UV at the sample), the vertex colours (interpolated) or the face colours,
whichever the mesh has. Loading is trimesh's (it applies a glTF scene's node transforms).

The up axis: the one along which the mesh's faces' area-weighted normals point most (a
building's floors and ceilings outweigh any one wall direction). Y-up meshes (glTF's
convention, most apps' OBJ) are turned Z-up, and the note says so.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataFormatError, EmptyDataError, InputError
from .raw import RawCloud

MESH_SUFFIXES = (".obj", ".glb", ".gltf")  #: always meshes; a .ply is one when it has faces
spacing_default = 0.01  # [m] sample spacing: four samples per 2 cm map cell on average
max_samples = 40_000_000  # a mesh needing more samples at the spacing is sampled coarser (and says so)
sampling_seed = 0  # the draw is seeded: the same file gives the same cloud


def ply_has_faces(path: str | Path) -> bool:
    """True when a PLY file's header declares a face element with at least one face."""
    with open(path, "rb") as fh:
        head = fh.read(1 << 16)
    end = head.find(b"end_header")
    for line in head[: end if end >= 0 else len(head)].splitlines():
        words = line.split()
        if len(words) == 3 and words[0] == b"element" and words[1] == b"face":
            return words[2].isdigit() and int(words[2]) > 0
    return False


def _load(path: Path):
    try:
        import trimesh
    except ImportError as exc:
        raise InputError("reading meshes needs trimesh", hint="pip install trimesh") from exc
    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types on malformed files
        why = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path}: not a readable mesh ({why})") from None
    if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
        raise EmptyDataError(f"{path.name}: the mesh has no faces", hint="a point cloud? save it as .ply without faces")
    return mesh


def _up_axis(tri: np.ndarray) -> tuple[int, np.ndarray]:
    """Index of the up axis and the per-face area [m2] (float64 (F,))."""
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    return int(np.argmax(np.abs(cross).sum(axis=0))), area


def _texture_colours(mesh, face: np.ndarray, bary: np.ndarray) -> np.ndarray | None:
    visual = mesh.visual
    uv = getattr(visual, "uv", None)
    image = getattr(getattr(visual, "material", None), "image", None)
    if image is None:
        image = getattr(getattr(visual, "material", None), "baseColorTexture", None)
    if uv is None or image is None or len(uv) != len(mesh.vertices):
        return None
    img = np.asarray(image.convert("RGB"))
    h, w = img.shape[:2]
    st = np.einsum("nk,nkj->nj", bary, np.asarray(uv, np.float64)[mesh.faces[face]])
    col = np.clip((st[:, 0] % 1.0) * (w - 1), 0, w - 1).round().astype(np.int64)
    row = np.clip((1.0 - st[:, 1] % 1.0) * (h - 1), 0, h - 1).round().astype(np.int64)
    return img[row, col]


def _colours(mesh, face: np.ndarray, bary: np.ndarray) -> np.ndarray | None:
    kind = getattr(mesh.visual, "kind", None)
    if kind == "texture":
        return _texture_colours(mesh, face, bary)
    if kind == "vertex":
        vc = np.asarray(mesh.visual.vertex_colors, np.float64)[:, :3]
        return np.einsum("nk,nkj->nj", bary, vc[mesh.faces[face]]).round().astype(np.uint8)
    if kind == "face":
        return np.asarray(mesh.visual.face_colors)[face, :3].astype(np.uint8)
    return None


def read_mesh(path: str | Path, *, spacing_m: float = spacing_default) -> RawCloud:
    """Sample a mesh's surfaces into a cloud (see the module docstring).

    Parameters
    ----------
    path : path-like
        ``.obj``, ``.glb``, ``.gltf`` or ``.ply`` with faces.
    spacing_m : float, keyword-only
        Mean distance between samples [m] (about one per ``spacing_m``^2 of surface).

    Returns
    -------
    RawCloud
        ``kind`` 'mesh'; ``rgb`` uint8 when the mesh has a texture or colours.
    """
    path = Path(path)
    mesh = _load(path)
    verts = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64)
    tri = verts[faces]  # (F, 3, 3)
    up, area = _up_axis(tri)
    notes = []
    total = float(area.sum())
    if not total > 0 or not np.isfinite(total):
        raise EmptyDataError(f"{path.name}: the mesh's faces have no area")
    spacing = float(spacing_m)
    need = total / spacing ** 2
    if need > max_samples:
        spacing = float(np.sqrt(total / max_samples))
        notes.append(f"{path.name}: {total:,.0f} m2 of surface sampled at {spacing * 100:.1f} cm (not "
                     f"{spacing_m * 100:.1f} cm: at most {max_samples:,} samples)")
    rng = np.random.default_rng(sampling_seed)
    expect = area / spacing ** 2
    counts = np.floor(expect + rng.random(len(expect))).astype(np.int64)  # unbiased: E[count] = area / spacing^2
    face = np.repeat(np.arange(len(faces)), counts)
    r1, r2 = rng.random(len(face)), rng.random(len(face))
    s = np.sqrt(r1)
    bary = np.column_stack([1.0 - s, s * (1.0 - r2), s * r2])  # uniform over the triangle
    xyz = np.einsum("nk,nkj->nj", bary, tri[face])
    rgb = _colours(mesh, face, bary)
    if up == 1:  # Y-up (glTF, most apps): turn Z-up, keeping a right-handed frame
        xyz = np.column_stack([xyz[:, 0], -xyz[:, 2], xyz[:, 1]])
        notes.append(f"{path.name}: the mesh is Y-up; turned Z-up (x, -z, y)")
    elif up == 0:
        xyz = np.column_stack([xyz[:, 1], xyz[:, 2], xyz[:, 0]])
        notes.append(f"{path.name}: the mesh is X-up; turned Z-up (y, z, x)")
    notes.append(f"{path.name}: a mesh of {len(faces):,} faces ({total:,.0f} m2) sampled into {len(xyz):,} points "
                 f"({spacing * 100:.1f} cm apart)")
    return RawCloud(xyz, rgb, None, {}, None, 0, notes, kind="mesh")
