"""Composes the stages for one episode: plan (stage 4), pictures, selection (stage 5), outputs.

The CLI and the evaluation harness call this; each stage only sees the previous one's
public results.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from . import render
from .errors import InputError
from .maps.bundle import MapBundle
from .planning import Plan, plan_routes, save_plan
from .selection import (SELECTORS, VLMOptions, room_doors, select_privacy, select_shortest, select_vlm)
from .topology import topomap_from_bundle

IMAGE_FORMATS = ("png", "jpeg")


@dataclass(frozen=True)
class PlanOptions:
    """Everything ``panav plan`` can be told (see the CLI for units and defaults)."""

    k: int = 5
    transit: tuple[str, ...] = ("hallway",)
    detour_rule: str = "combined"
    overlap: float = 0.7
    robot_radius_m: float = 0.2
    centre_weight: float = 1.0
    centre_range_m: float = 0.6
    selector: str = "shortest"
    vlm: VLMOptions | None = None
    on_vlm_failure: str = "error"
    max_image_px: int = render.max_side_default
    image_format: str = "png"
    room_labels: bool = False

    def validate(self) -> None:
        if self.selector not in SELECTORS:
            raise InputError(f"unknown selector '{self.selector}'", hint=f"one of {', '.join(SELECTORS)}")
        if self.image_format not in IMAGE_FORMATS:
            raise InputError(f"unknown image format '{self.image_format}'", hint="png or jpeg")
        if self.max_image_px < 64:
            raise InputError(f"--max-image-px must be >= 64, got {self.max_image_px}")
        if self.selector == "vlm":
            if self.vlm is None:
                raise InputError("--selector vlm needs a model", hint="use --vlm-model NAME or set PANAV_VLM_MODEL")
            self.vlm.validate()


def candidate_pictures(plan: Plan, bundle: MapBundle, opts: PlanOptions) -> tuple[list[bytes], str]:
    """Encoded pictures of the candidates (the VLM's input), in candidate order, and their MIME type."""
    out = []
    for c in plan.candidates:
        img = render.candidate_image(bundle.maps, c.path.cells, label=f"path_{c.id}", room_labels=opts.room_labels,
                                     max_side=opts.max_image_px)
        out.append(render.encode(img, opts.image_format))
    return out, "image/png" if opts.image_format == "png" else "image/jpeg"


def costmap_for(bundle: MapBundle, opts: PlanOptions):
    """The planning costmap of a bundle for these options (build once, reuse per episode)."""
    from .planning import build_costmap

    return build_costmap(bundle.maps.traversable, bundle.grid.resolution, robot_radius_m=opts.robot_radius_m,
                         centre_weight=opts.centre_weight, centre_range_m=opts.centre_range_m)


def plan_candidates(bundle: MapBundle, start: str, goal: str, instruction: str, opts: PlanOptions, *,
                    costmap=None) -> tuple[Plan, list[bytes], str]:
    """Candidates and their encoded pictures (no selection yet): (plan, pictures, MIME type)."""
    graph = topomap_from_bundle(bundle.rooms, bundle.edges).graph()
    plan = plan_routes(bundle.maps, graph, start, goal, instruction=instruction, k=opts.k, transit=opts.transit,
                       rule=opts.detour_rule, overlap=opts.overlap, robot_radius_m=opts.robot_radius_m,
                       centre_weight=opts.centre_weight, centre_range_m=opts.centre_range_m, costmap=costmap)
    t = time.perf_counter()
    images, mime = candidate_pictures(plan, bundle, opts)
    plan.timings["pictures_s"] = time.perf_counter() - t
    return plan, images, mime


def make_plan(bundle: MapBundle, start: str, goal: str, instruction: str, opts: PlanOptions, *,
              backend=None, cache=None) -> tuple[Plan, list[bytes]]:
    """Plan, draw and select for one episode. Returns the plan and the candidate pictures."""
    opts.validate()
    plan, images, mime = plan_candidates(bundle, start, goal, instruction, opts)
    t = time.perf_counter()
    apply_selector(plan, opts.selector, bundle, images, mime, opts, backend=backend, cache=cache)
    plan.timings["selection_s"] = time.perf_counter() - t
    return plan, images


def apply_selector(plan: Plan, selector: str, bundle: MapBundle, images: list[bytes], mime: str, opts: PlanOptions, *,
                   backend=None, cache=None) -> Plan:
    """Run one selector on ``plan`` (sets ``selector``, ``selected`` and its record)."""
    if selector == "shortest":
        return select_shortest(plan)
    doors = room_doors(bundle.rooms, bundle.edges)
    if selector == "privacy":
        return select_privacy(plan, doors)
    if selector == "vlm":
        if opts.vlm is None:
            raise InputError("--selector vlm needs a model", hint="use --vlm-model NAME or set PANAV_VLM_MODEL")
        if backend is None:
            from .selection import OpenAICompatibleBackend

            backend = OpenAICompatibleBackend(opts.vlm.model, base_url=opts.vlm.base_url)
        return select_vlm(plan, images, mime, backend, opts.vlm, on_failure=opts.on_vlm_failure, rooms=doors,
                          cache=cache)
    raise InputError(f"unknown selector '{selector}'", hint=f"one of {', '.join(SELECTORS)}")


def write_plan(plan: Plan, bundle: MapBundle, images: list[bytes], outdir: str | Path, opts: PlanOptions) -> Path:
    """Write the candidate pictures, overview.png and (last) plan.json into ``outdir``."""
    outdir = Path(outdir)
    render.save_plan_pictures(plan, bundle.maps, outdir, max_side=opts.max_image_px, room_labels=opts.room_labels,
                              encoded=images if opts.image_format == "png" else None)
    save_plan(plan, outdir / "plan.json")
    return outdir / "plan.json"
