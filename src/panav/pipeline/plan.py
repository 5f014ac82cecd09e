"""Composes the stages for one episode: plan (stage 4), pictures, selection (stage 5), outputs.

The CLI and the evaluation harness call this; each stage only sees the previous one's
public results.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from .. import render
from ..errors import InputError
from ..maps.bundle import MapBundle
from ..records import PlanFile
from ..planning import Plan, plan_routes, save_plan
from ..planning import exposure_range_default, max_detour_default, privacy_weight_default
from ..selection import SelectionInput, SelectionOptions, VLMOptions, check_selectors, run_selector
from ..topology import topomap_from_bundle

IMAGE_FORMATS = ("png", "jpeg")


@dataclass(frozen=True)
class PlanOptions:
    """Everything ``panav plan`` can be told (see the CLI for units and defaults)."""

    k: int = 5
    transit: tuple[str, ...] = ("hallway",)
    strict_transit: bool = False  # routes through transit rooms only, never the fallbacks (--transit given)
    detour_rule: str = "combined"
    overlap: float = 0.7
    robot_radius_m: float = 0.2
    centre_weight: float = 1.0
    centre_range_m: float = 0.6
    selector: str = "shortest"
    vlm: VLMOptions | None = None
    on_vlm_failure: str = "error"
    max_image_px: int = render.max_side_default
    image_format: str = "jpeg"  # what the VLM is sent; the files on disk are always PNG
    room_labels: bool = True
    privacy_weight: float | None = None  # a fixed lambda [m of detour per m at exposure 1]; None: not given
    max_detour: float | None = None  # R >= 1: privacy paths within R x the shortest (lambda searched); None: not given
    exposure_range_m: float = exposure_range_default
    profiles: tuple[tuple[str, VLMOptions], ...] = ()  # [vlm.NAME] profiles, run as vlm:NAME
    frontier: int = 0  # privacy-frontier paths added to the candidates (0: the k routes only, as the paper)
    context: str = ""  # what is happening now, for the VLM's prompt (panav plan --at)

    @property
    def detour_budget(self) -> float | None:
        """privacy-path's detour budget R: ``max_detour`` when given, none with a fixed ``privacy_weight``, else
        :data:`panav.planning.max_detour_default`."""
        if self.max_detour is not None:
            return self.max_detour
        return None if self.privacy_weight is not None else max_detour_default

    def selection_options(self) -> SelectionOptions:
        lam = privacy_weight_default if self.privacy_weight is None else self.privacy_weight
        return SelectionOptions(vlm=self.vlm, profiles=dict(self.profiles), on_vlm_failure=self.on_vlm_failure,
                                privacy_weight=lam, exposure_range_m=self.exposure_range_m,
                                max_detour=self.detour_budget, transit=self.transit, context=self.context)

    def validate(self, selectors: tuple[str, ...] | None = None) -> None:
        """Check the options for running ``selectors`` (default: ``selector``); InputError otherwise."""
        from ..errors import check_number
        from ..planning import CostmapParams

        from ..selection.backend import check_base_url

        for v in (self.vlm, *dict(self.profiles).values()):  # a bad URL is refused even when no VLM runs
            if v is not None:
                check_base_url(v.base_url)
        check_selectors(selectors or (self.selector,), self.selection_options())
        CostmapParams(self.robot_radius_m, self.centre_weight, self.centre_range_m).validate()
        check_number("--k", self.k, lo=1, hi=100)
        check_number("--frontier", self.frontier, lo=0, hi=8)
        check_number("--overlap", self.overlap, lo=0.0, hi=1.0)
        if self.image_format not in IMAGE_FORMATS:
            raise InputError(f"unknown image format '{self.image_format}'", hint="png or jpeg")
        if self.max_image_px < 64:
            raise InputError(f"--max-image-px must be >= 64, got {self.max_image_px}")


def named_transit(given: Mapping[str, Any] | None) -> dict:
    """The options ``given`` (None: not given), with ``strict_transit`` when the transit types are named: the types
    a user names are the only ones a route passes (no fallback through other rooms)."""
    given = dict(given or {})
    if given.get("transit") is not None and given.get("strict_transit") is None:
        given["strict_transit"] = True
    return given


def plan_options(given: Mapping[str, Any] | None = None, *, vlm: Mapping[str, Any] | None = None,
                 config_file: str | os.PathLike | None = None, use_cache: bool = True) -> PlanOptions:
    """:class:`PlanOptions` of the values ``given`` (None: not given, the default stays) and the VLM settings.

    ``vlm``: the VLM settings given on the command line (keys of the config file's ``[vlm]``
    table: ``model``, ``base_url``, ``votes``, ...; None: not given), merged with the
    environment and the config file (:func:`panav.config.resolve`); the config file's
    ``[vlm.NAME]`` profiles become the selectors ``vlm:NAME``.
    """
    from ..config import load_profiles, merge, resolve

    given = named_transit(given)
    if given.get("privacy_weight") is not None and given.get("max_detour") is not None:
        raise InputError("give --privacy-weight (a fixed lambda) or --max-detour (a detour budget), not both",
                         hint="--max-detour 1.5 accepts routes up to 50% longer than the shortest")
    st = resolve(dict(vlm or {}), config_file=config_file)
    model = VLMOptions.from_settings(st, use_cache=use_cache) if st.get("model") else None
    profiles = tuple((name, VLMOptions.from_settings(p, name=name, use_cache=use_cache))
                     for name, p in load_profiles(config_file).items())
    return merge(PlanOptions(), **given, vlm=model, profiles=profiles, on_vlm_failure=st.get("on_failure"),
                 max_image_px=st.get("max_image_px"), image_format=st.get("image_format"))


@dataclass(frozen=True)
class CandidatePictures:
    """The candidate routes' pictures, in candidate order: ``payload`` (what a VLM is sent, of type
    ``mime``: JPEG by default) and ``png`` (the files written to disk)."""

    payload: list[bytes]
    mime: str
    png: list[bytes]


def candidate_pictures(plan: Plan, bundle: MapBundle, opts: PlanOptions) -> CandidatePictures:
    """Draw every candidate route once and encode it for the VLM and for the disk."""
    payload, png = [], []
    images = render.candidate_images(bundle.maps, [(c.path.cells, f"path_{c.id}") for c in plan.routes],
                                     room_labels=opts.room_labels, max_side=opts.max_image_px)
    for img in images:
        png.append(render.encode(img, "png", palette=True))
        payload.append(png[-1] if opts.image_format == "png" else render.encode(img, "jpeg"))
    return CandidatePictures(payload, "image/png" if opts.image_format == "png" else "image/jpeg", png)


def costmap_for(bundle: MapBundle, opts: PlanOptions):
    """The planning costmap of a bundle for these options (build once, reuse per episode)."""
    from ..planning import build_costmap

    return build_costmap(bundle.maps.traversable, bundle.grid.resolution, robot_radius_m=opts.robot_radius_m,
                         centre_weight=opts.centre_weight, centre_range_m=opts.centre_range_m)


def plan_candidates(bundle: MapBundle, start: str, goal: str, instruction: str, opts: PlanOptions, *,
                    costmap=None) -> tuple[Plan, CandidatePictures]:
    """Candidates and their pictures (no selection yet)."""
    graph = topomap_from_bundle(bundle.rooms, bundle.edges).graph()
    plan = plan_routes(bundle.maps, graph, start, goal, instruction=instruction, k=opts.k, transit=opts.transit,
                       rule=opts.detour_rule, overlap=opts.overlap, robot_radius_m=opts.robot_radius_m,
                       centre_weight=opts.centre_weight, centre_range_m=opts.centre_range_m, costmap=costmap,
                       strict_transit=opts.strict_transit)
    if opts.frontier:
        plan = with_frontier(plan, bundle, opts, costmap=costmap)
    t = time.perf_counter()
    pics = candidate_pictures(plan, bundle, opts)
    plan.timings["pictures_s"] = time.perf_counter() - t
    return plan, pics


def with_frontier(plan: Plan, bundle: MapBundle, opts: PlanOptions, *, costmap=None) -> Plan:
    """The plan with up to ``opts.frontier`` privacy-frontier paths added as candidates (kind ``frontier``).

    The frontier (:func:`panav.planning.privacy_frontier`) is computed on the privacy rule's
    exposure layer for the plan's instruction (its start and goal rooms left out), the paths that
    repeat a candidate route left out; every candidate's id is then re-ranked by length (0 the
    shortest), so the pictures, the VLM and the oracle see one list. ``plan.params['frontier']``
    records the weights tried and each added path's lambda and exposure.
    """
    from dataclasses import replace

    from ..planning import FRONTIER, Candidate, privacy_frontier
    from ..planning.paths import PathPlanner
    from ..planning.privacy_path import frontier_lambdas
    from ..selection.privacy import rule_exposure

    t0 = time.perf_counter()
    E = rule_exposure(bundle.maps, plan.instruction, exclude=(plan.start, plan.goal), range_m=opts.exposure_range_m)
    planner = PathPlanner(bundle.maps, costmap if costmap is not None else costmap_for(bundle, opts))
    found = list(privacy_frontier(planner, plan.start, plan.goal, E, transit=opts.transit, through=plan.through_rooms,
                                  max_paths=opts.frontier,
                                  against=tuple(c.path.cells for c in plan.routes)))
    cands = [(c.path, c.kind, None) for c in plan.candidates] + [(p, FRONTIER, (lam, e)) for lam, p, e in found]
    cands.sort(key=lambda t: (t[0].length_m, t[1] != "route", t[0].rooms))
    new = [Candidate(i, p, kind) for i, (p, kind, _) in enumerate(cands)]
    rec = {"paths": [{"id": i, "privacy_weight": info[0], "exposure": round(info[1], 4),
                      "length_m": round(p.length_m, 3)} for i, (p, kind, info) in enumerate(cands) if info],
           "lambdas_tried": list(frontier_lambdas), "max_paths": opts.frontier,
           "seconds": round(time.perf_counter() - t0, 3)}
    return replace(plan, candidates=new, params={**plan.params, "frontier": rec},
                   timings={**plan.timings, "frontier_s": time.perf_counter() - t0})


def make_plan(bundle: MapBundle, start: str, goal: str, instruction: str, opts: PlanOptions, *,
              backend=None, cache=None) -> tuple[Plan, CandidatePictures]:
    """Plan, draw and select for one episode. Returns the plan (with its selection) and the route pictures."""
    opts.validate()
    costmap = costmap_for(bundle, opts)  # one costmap for the routes and the selectors
    plan, pics = plan_candidates(bundle, start, goal, instruction, opts, costmap=costmap)
    t = time.perf_counter()
    plan = apply_selector(plan, opts.selector, bundle, pics.payload, pics.mime, opts, backend=backend, cache=cache,
                          costmap=costmap)
    plan.timings["selection_s"] = time.perf_counter() - t
    return plan, pics


def selection_input(plan: Plan, bundle: MapBundle, images: list[bytes], mime: str, opts: PlanOptions, *,
                    backend=None, cache=None, costmap=None, limiters=None) -> SelectionInput:
    """What the selectors of one episode read (share it between selectors: the exposure layer is computed once).

    ``limiters``: VLM request limits shared with other episodes (None: this episode's own).
    """
    return SelectionInput(plan, bundle.maps, opts.selection_options(), tuple(images), mime, backend, cache,
                          costmap if costmap is not None else costmap_for(bundle, opts), limiters)


def apply_selector(plan: Plan, selector: str, bundle: MapBundle, images: list[bytes], mime: str, opts: PlanOptions, *,
                   backend=None, cache=None, inp: SelectionInput | None = None, costmap=None) -> Plan:
    """Run one registered selector; returns a new plan that records its selection (``plan`` is unchanged).
    ``costmap``: the one the candidates were planned on (else built again)."""
    inp = inp or selection_input(plan, bundle, images, mime, opts, backend=backend, cache=cache, costmap=costmap)
    return plan.with_selection(run_selector(selector, inp))


def write_plan(plan: Plan, bundle: MapBundle, pics: CandidatePictures, outdir: str | Path, opts: PlanOptions,
               *, map_dir: str | Path | None = None, force: bool = False) -> Path:
    """Write the candidate pictures, overview.png, plan.json and report.html as the folder ``outdir``,
    whole and atomically. ``map_dir``: the bundle's folder, recorded so ``panav report`` can redraw; ``force``:
    it may replace another kind of panav output."""
    from .. import report
    from .._io import atomic_dir

    outdir = Path(outdir)
    with atomic_dir(outdir, kind="plan", force=force) as tmp:
        render.save_plan_pictures(plan, bundle.maps, tmp, max_side=opts.max_image_px, room_labels=opts.room_labels,
                                  encoded=pics.png)
        save_plan(plan, tmp / "plan.json", map_dir=map_dir)
        report.write_plan_report(tmp, bundle, PlanFile.from_dict(
            plan.to_dict() | ({"map_dir": str(Path(map_dir).resolve())} if map_dir else {})))
    return outdir / "plan.json"


@dataclass(frozen=True)
class RouteListing:
    """``panav routes``: the room sequences found (``rows``: rooms, hops, length [m] or None where the
    rooms have no positions) ranked by length where known, else by hops, and the search's record."""

    rows: list[dict]
    search: object


def list_routes(source: str | os.PathLike, start: str, goal: str, opts: PlanOptions | None = None) -> RouteListing:
    """The candidate room sequences from ``start`` to ``goal`` of a map folder (lengths of their metric
    paths [m]) or of a topology file (lengths from the rooms' positions when every room has one)."""
    from ..planning import candidate_routes
    from ..topology import load_topology

    opts = opts or PlanOptions()
    source = Path(source)
    if source.is_dir():
        from ..maps.bundle import load_bundle

        bundle = load_bundle(source)
        plan = plan_routes(bundle.maps, topomap_from_bundle(bundle.rooms, bundle.edges).graph(), start, goal,
                           k=opts.k, transit=opts.transit, rule=opts.detour_rule, overlap=opts.overlap, baseline=False,
                           strict_transit=opts.strict_transit)
        return RouteListing([{"rooms": list(c.rooms), "hops": len(c.rooms) - 1, "length_m": round(c.path.length_m, 3)}
                             for c in plan.candidates], plan.search)
    graph = load_topology(source).graph()
    search = candidate_routes(graph, start, goal, k=opts.k, transit=opts.transit, rule=opts.detour_rule,
                              overlap=opts.overlap)
    metric = all(graph.nodes[n].get("pos") is not None for n in graph)
    rows = [{"rooms": list(r.rooms), "hops": r.hops, "length_m": round(r.weight, 3) if metric else None}
            for r in search.routes]
    rows.sort(key=lambda r: (r["length_m"] if metric else r["hops"], r["hops"]))
    return RouteListing(rows, search)
