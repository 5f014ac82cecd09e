"""Synthetic office floors in the S3DIS format: presets, and the building from a layout.

:mod:`~panav.synth.archetypes` draws the floor plan (a :class:`~panav.synth.layout.Layout`),
:mod:`~panav.synth.sampling` samples its surfaces, :mod:`~panav.synth.truth` derives the
ground truth. The presets ``area3``, ``area4`` and ``area5a`` keep the real S3DIS areas'
room counts by type and hallway counts (read from the room graphs vendored in
``panav/data/s3dis_topology``); ``small`` is a tiny ring for tests.
"""
from __future__ import annotations

import json
import re
from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np

from ..errors import InputError
from ..ingest.scene import CLASS_INDEX, Room, Scene
from .archetypes import ARCHETYPES, make_layout
from .layout import Layout, Rect, wall_thickness
from .sampling import Sampler, sample_region
from .truth import derive_truth

ceiling_range = (2.8, 3.2)  # [m] floor to ceiling
floor_z_range = (-1.0, 2.0)  # [m] the floor is not at z = 0


@lru_cache(maxsize=None)
def s3dis_counts(area: str) -> tuple[tuple[str, int], ...]:
    """Room counts by type (hallways included) of a vendored S3DIS room graph (``"3"``, ``"4"``, ``"5a"``)."""
    path = resources.files("panav") / "data" / "s3dis_topology" / f"area_{area}.json"
    nodes = json.loads(path.read_text(encoding="utf-8"))["nodes"]
    return tuple(sorted(Counter(n["type"] for n in nodes).items()))


@dataclass(frozen=True)
class Preset:
    """Room counts by type (``hallway``: the number of hallway segments) and the default archetype."""

    archetype: str
    counts: tuple[tuple[str, int], ...]
    description: str

    @property
    def hallways(self) -> int:
        return dict(self.counts).get("hallway", 0)

    @property
    def room_counts(self) -> dict[str, int]:
        return {t: n for t, n in self.counts if t != "hallway"}


PRESETS: dict[str, Preset] = {
    "small": Preset("ring", (("WC", 1), ("conferenceRoom", 1), ("hallway", 4), ("office", 3), ("storage", 1)),
                    "10 rooms on one ring corridor (tests)"),
    "area3": Preset("double-loaded", s3dis_counts("3"), "S3DIS Area_3's 21 rooms by type and 6 hallways"),
    "area4": Preset("wings", s3dis_counts("4"), "S3DIS Area_4's 41 rooms by type and 14 hallways"),
    "area5a": Preset("core", s3dis_counts("5a"), "S3DIS Area_5a's 66 rooms by type and 15 hallways"),
}


@dataclass
class SynthObject:
    """One annotated object: ``<cls>_<index>`` of a room (points float32 (N, 3) [m])."""

    cls: str
    points: np.ndarray
    colors: np.ndarray


@dataclass
class SynthRoom:
    name: str
    type: str
    rect: tuple[float, float, float, float]  # interior x0, x1, y0, y1 [m]
    objects: list[SynthObject] = field(default_factory=list)

    def to_room(self) -> Room:
        pts = np.concatenate([o.points for o in self.objects])
        cols = np.concatenate([o.colors for o in self.objects])
        labels = np.concatenate([np.full(len(o.points), CLASS_INDEX[o.cls], np.int8) for o in self.objects])
        return Room(self.name, self.type, pts, cols, labels)


@dataclass
class SynthBuilding:
    """A generated building: rooms with their annotated objects, the layout and the ground truth."""

    area: str
    rooms: list[SynthRoom]
    truth: dict
    layout: Layout | None = None

    def scene(self) -> Scene:
        rooms = tuple(sorted((r.to_room() for r in self.rooms), key=lambda r: r.name))
        return Scene(self.area, rooms, source="synthetic")

    @property
    def n_points(self) -> int:
        return int(sum(len(o.points) for r in self.rooms for o in r.objects))


AREA_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")  #: what --area may be: one plain folder name
bytes_per_point = 96  # [bytes] a sampled point while the building is made and written (xyz, colour, copies)


def _check_points(layout, spacing_m: float, ceiling_m: float) -> None:
    """Refuse a spacing whose points would not fit in memory, before sampling any (floor, ceiling and walls of
    every region, furniture included by a factor)."""
    from .._limits import require_memory

    regions = [r for r in layout.regions if r.kind != "void"]
    floor = sum(r.rect.width * r.rect.height for r in regions)
    walls = sum(2 * (r.rect.width + r.rect.height) * ceiling_m for r in regions)
    points = (2 * floor + 2 * walls) / spacing_m ** 2  # both faces of a wall; furniture
    fit = spacing_m * float(np.sqrt(points * bytes_per_point / 4e9))
    require_memory(points * bytes_per_point, what=f"{points:,.0f} points at --spacing {spacing_m:g} m",
                   hint=f"use --spacing {max(fit, spacing_m * 2):.3g} or coarser")


def generate_building(preset: str | Preset = "small", *, archetype: str | None = None, seed: int = 0,
                      spacing_m: float = 0.04, area: str = "Area_1", furniture: bool = True) -> SynthBuilding:
    """Generate a synthetic building.

    Parameters
    ----------
    preset : str or Preset
        Room counts: one of :data:`PRESETS` ('small', 'area3', 'area4', 'area5a').
    archetype : str, keyword-only
        Floor-plan typology (:data:`~panav.synth.archetypes.ARCHETYPES`); default: the preset's.
    seed : int, keyword-only
        Random seed; the same seed gives the same building, point for point.
    spacing_m : float, keyword-only
        Point spacing on surfaces [m].
    area : str, keyword-only
        Area name (``Area_<x>``).
    furniture : bool, keyword-only
        Put furniture in the rooms.

    Returns
    -------
    SynthBuilding
        Rooms with their annotated objects, the layout, and ``truth`` (room types,
        footprints, the door/junction graph).
    """
    if isinstance(preset, str):
        if preset not in PRESETS:
            raise InputError(f"unknown preset '{preset}'", hint=f"one of {', '.join(PRESETS)}")
        preset_name, preset = preset, PRESETS[preset]
    else:
        preset_name = next((k for k, v in PRESETS.items() if v == preset), "custom")
    archetype = archetype or preset.archetype
    if archetype not in ARCHETYPES:
        raise InputError(f"unknown archetype '{archetype}'", hint=f"one of {', '.join(ARCHETYPES)}")
    if not (spacing_m > 0 and np.isfinite(spacing_m)):
        raise InputError(f"spacing must be > 0 m, got {spacing_m}")
    if not AREA_NAME.fullmatch(str(area)):
        raise InputError(f"--area must be a plain folder name such as Area_1 (letters, digits, '_', '-'), got "
                         f"{str(area)[:60]!r}", hint="it names a folder inside OUT, never a path")
    rng = np.random.default_rng(seed)
    ceiling = float(rng.uniform(*ceiling_range))
    z0 = float(np.round(rng.uniform(*floor_z_range), 3))
    ox, oy = float(np.round(rng.uniform(-30, 10), 2)), float(np.round(rng.uniform(-20, 20), 2))
    layout = make_layout(archetype, preset.room_counts, preset.hallways, rng).shifted(ox, oy)
    _check_points(layout, spacing_m, ceiling)
    smp = Sampler(rng, spacing_m, z0)
    regions = sorted((r for r in layout.regions if r.kind != "void"), key=lambda r: r.name)
    tints = rng.normal(0, 10, (len(regions), 3))
    rooms = []
    for region, tint in zip(regions, tints):
        objs = sample_region(region, layout, smp, ceiling, tint, rng, furniture=furniture)
        r: Rect = region.rect
        rooms.append(SynthRoom(region.name, region.type, (r.x0, r.x1, r.y0, r.y1),
                               [SynthObject(c, p, col) for c, p, col in objs]))
    halls = layout.by_kind("hallway")
    truth = {"area": area, "preset": preset_name, "seed": seed, "spacing_m": spacing_m, "floor_z": z0,
             "ceiling_height_m": round(ceiling, 3), "wall_thickness_m": wall_thickness,
             "corridor_width_m": round(float(np.mean([min(h.rect.width, h.rect.height) for h in halls])), 3),
             **derive_truth(layout)}
    return SynthBuilding(area, rooms, truth, layout)
