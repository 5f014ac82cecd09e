"""Meshes (OBJ, GLB/glTF, PLY with faces) sampled into point clouds.

Phone and tablet LiDAR apps and photogrammetry export meshes, whose large flat floors and
walls have few vertices: a mesh read as its vertices is mostly "unobserved". Here every
triangle is sampled uniformly by area at ``spacing_m`` (about one point per
``spacing_m``^2, a seeded draw, so the same file gives the same cloud), coloured from the
texture (the UV at the sample), the vertex colours (interpolated) or the face colours,
whichever the mesh has. Loading is trimesh's (it applies a glTF scene's node transforms).

The up axis: ``up`` when given (``--up x|y|z``); else the one axis whose faces all face one way while the
others' face each other (:data:`one_sided`: a floor with no ceiling between walls); else the one along which the
mesh's faces' area-weighted normals point most (a building's floors and ceilings outweigh any one wall direction),
unless that lead is slim (under :data:`up_margin`), where the format's own convention (glTF and GLB are Y-up) or
z is kept and a warning says the choice is uncertain. Y-up meshes (glTF's convention, most apps' OBJ) are turned
Z-up, and the note says so. The build then checks the result as for any scan
(:func:`panav.maps.level.orient_scene`: a floor below its ceiling). Faces with a vertex that is not a finite
number, or beyond :data:`panav.ingest.raw.max_coordinate_m`, are skipped and counted (a warning says how many);
the samples are bounded by :data:`max_samples` and by the memory left.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataFormatError, EmptyDataError, InputError, PanavWarning
from .raw import RawCloud, max_coordinate_m, z_up

MESH_SUFFIXES = (".obj", ".glb", ".gltf")  #: always meshes; a .ply is one when it has faces
spacing_default = 0.01  # [m] sample spacing: four samples per 2 cm map cell on average
max_samples = 40_000_000  # a mesh needing more samples at the spacing is sampled coarser (and says so)
bytes_per_sample = 120  # [bytes] a sample while it is drawn (face index, barycentric, xyz, colour)
one_sided = 0.6  # faces along an axis all facing one way (|sum of normals| / sum of |normals|): an open floor
up_margin = 1.5  # the largest area share must lead the next by this factor, else the convention is kept
AXES = "xyz"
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


def _up_axis(tri: np.ndarray, *, convention: int = 2) -> tuple[int, np.ndarray, str | None]:
    """Index of the up axis, the per-face area [m2] (float64 (F,)) and a warning when the choice is uncertain."""
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    absolute = np.abs(cross).sum(axis=0)
    share = absolute / max(float(absolute.sum()), 1e-300)
    facing = np.abs(cross.sum(axis=0)) / np.maximum(absolute, 1e-300)  # 1: every face looks the same way
    alone = [i for i in range(3) if facing[i] > one_sided and share[i] > 0.1
             and all(facing[j] < 0.5 * one_sided for j in range(3) if j != i)]
    if len(alone) == 1:  # a floor with no ceiling over it (walls face each other, a floor faces up alone)
        return alone[0], area, None
    order = np.argsort(share)[::-1]
    best, second = int(order[0]), int(order[1])
    if share[best] >= up_margin * share[second]:
        return best, area, None
    pick = convention if convention in (best, second) else best
    why = (f"the mesh's up axis is uncertain (faces facing {AXES[best]}: {share[best]:.0%}, {AXES[second]}: "
           f"{share[second]:.0%}); took {AXES[pick]}: check top_view.png, or give --up x|y|z")
    return pick, area, why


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


def _colours(mesh, face: np.ndarray, bary) -> np.ndarray | None:
    """The samples' colours (uint8 (N, 3)) or None; ``bary()`` gives their barycentric weights (float64 (N, 3)),
    made only for the kinds that blend vertices' or texels' colours."""
    kind = getattr(mesh.visual, "kind", None)
    if kind == "texture":
        return _texture_colours(mesh, face, bary())
    if kind == "vertex":
        vc = np.asarray(mesh.visual.vertex_colors, np.float64)[:, :3]
        return np.einsum("nk,nkj->nj", bary(), vc[mesh.faces[face]]).round().astype(np.uint8)
    if kind == "face":
        return np.asarray(mesh.visual.face_colors)[face, :3].astype(np.uint8)
    return None


def read_mesh(path: str | Path, *, spacing_m: float = spacing_default, up: str | None = None) -> RawCloud:
    """Sample a mesh's surfaces into a cloud (see the module docstring).

    Parameters
    ----------
    path : path-like
        ``.obj``, ``.glb``, ``.gltf`` or ``.ply`` with faces.
    spacing_m : float, keyword-only
        Mean distance between samples [m] (about one per ``spacing_m``^2 of surface).
    up : {'x', 'y', 'z'}, optional, keyword-only
        The mesh's up axis (default: found, see the module docstring).

    Returns
    -------
    RawCloud
        ``kind`` 'mesh'; ``rgb`` uint8 when the mesh has a texture or colours.
    """
    import warnings

    from .._limits import require_memory
    from ..errors import MalformedRowsWarning

    path = Path(path)
    if up is not None and up not in AXES:
        raise InputError(f"--up must be x, y or z, got {up!r}")
    mesh = _load(path)
    verts = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64)
    if verts.ndim != 2 or verts.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise DataFormatError(f"{path.name}: not a triangle mesh of 3-D vertices (vertices {verts.shape}, faces "
                              f"{faces.shape})")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(verts)):
        bad_idx = (faces < 0).any(axis=1) | (faces >= len(verts)).any(axis=1)
        warnings.warn(MalformedRowsWarning(f"{path.name}: skipped {int(bad_idx.sum()):,} face(s) naming a vertex "
                                           "the mesh does not have"), stacklevel=3)
        faces = faces[~bad_idx]
    bad_vert = ~(np.isfinite(verts).all(axis=1) & (np.abs(verts) <= max_coordinate_m).all(axis=1))
    bad = bad_vert[faces].any(axis=1) if bad_vert.any() else np.zeros(len(faces), bool)
    if bad.any():
        first = np.flatnonzero(bad)[:5] + 1
        warnings.warn(MalformedRowsWarning(
            f"{path.name}: skipped {int(bad.sum()):,} face(s) with a vertex that is not a finite number or lies "
            f"beyond {max_coordinate_m:g} m (faces {', '.join(map(str, first))}{', ...' if bad.sum() > 5 else ''})"),
            stacklevel=3)
        faces = faces[~bad]
    if len(faces) == 0:
        raise EmptyDataError(f"{path.name}: no face of the mesh has finite vertices within {max_coordinate_m:g} m")
    tri = verts[faces]  # (F, 3, 3)
    convention = 1 if path.suffix.lower() in (".glb", ".gltf") else 2
    found, area, uncertain = _up_axis(tri, convention=convention)
    notes = []
    if up is not None:
        found = AXES.index(up)
    elif uncertain:
        warnings.warn(PanavWarning(f"{path.name}: {uncertain}"), stacklevel=3)
    total = float(area.sum())
    if not total > 0 or not np.isfinite(total):
        raise EmptyDataError(f"{path.name}: the mesh's faces have no area")
    spacing = float(spacing_m)
    need = total / spacing ** 2
    if need > max_samples:
        spacing = float(np.sqrt(total / max_samples))
        notes.append(f"{path.name}: {total:,.0f} m2 of surface sampled at {spacing * 100:.1f} cm (not "
                     f"{spacing_m * 100:.1f} cm: at most {max_samples:,} samples)")
    require_memory(min(need, max_samples) * bytes_per_sample, what=f"sampling {path.name}'s {total:,.0f} m2",
                   hint="give a coarser sample spacing")
    rng = np.random.default_rng(sampling_seed)
    expect = area / spacing ** 2
    counts = np.floor(expect + rng.random(len(expect))).astype(np.int64)  # unbiased: E[count] = area / spacing^2
    face = np.repeat(np.arange(len(faces)), counts)
    r1, r2 = rng.random(len(face)), rng.random(len(face))
    s = np.sqrt(r1)
    u, w = s * (1.0 - r2), s * r2  # uniform over the triangle: v0 + u (v1 - v0) + w (v2 - v0)
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    xyz = np.empty((len(face), 3), np.float64)
    for j in range(3):  # per axis: no (N, 3, 3) gather of the triangles (10x faster, 72 bytes a sample less)
        xyz[:, j] = v0[face, j] + u * e1[face, j] + w * e2[face, j]
    rgb = _colours(mesh, face, lambda: np.column_stack([1.0 - s, u, w]))
    if found != 2:  # Y-up (glTF, most apps) or X-up: turned Z-up, keeping a right-handed frame
        xyz = z_up(xyz, found)
        notes.append(f"{path.name}: the mesh is {AXES[found].upper()}-up; turned Z-up "
                     f"({'x, -z, y' if found == 1 else 'y, z, x'})")
    if len(xyz) < 3:
        raise EmptyDataError(f"{path.name}: its {len(faces):,} faces ({total:.3g} m2) hold no sample at "
                             f"{spacing * 100:.1f} cm: not a building's surfaces")
    notes.append(f"{path.name}: a mesh of {len(faces):,} faces ({total:,.0f} m2) sampled into {len(xyz):,} points "
                 f"({spacing * 100:.1f} cm apart)")
    return RawCloud(xyz, rgb, None, {}, None, 0, notes, kind="mesh")
