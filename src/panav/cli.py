"""The ``panav`` command. It only parses, calls the library and prints.

Each :class:`~panav.errors.PanavError` becomes one line on stderr and its
:class:`~panav.errors.ExitStatus`; tracebacks only with ``--debug``.
"""
from __future__ import annotations

import contextlib
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Iterator, List, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from . import __version__
from .errors import ExitStatus, InputError, PanavError, PanavWarning
from .selection import fallback_names, selectors_help

SELECTOR_HELP = "One of: " + selectors_help() + "."
FALLBACK_HELP = "What to do when the VLM fails: " + " | ".join(fallback_names()) + "."
PRIVACY_WEIGHT_HELP = ("privacy-path's lambda: metres of detour accepted to avoid walking 1 m at exposure 1 "
                       "(default 4).")
FORCE_HELP = "Replace -o even when it is a folder panav did not write (never the input itself)."
EXPOSURE_RANGE_HELP = "Walking distance [m] at which an occupied room's exposure falls to 0 (default 3)."


# the VLM client's options, shared by plan, evaluate and label (one declaration, one help text)
VLM_MODEL_OPT = typer.Option(None, "--vlm-model", help="Model name (env PANAV_VLM_MODEL).")
VLM_BASE_URL_OPT = typer.Option(None, "--vlm-base-url", help="OpenAI-compatible server, e.g. http://localhost:11434/v1 "
                                                             "(env PANAV_VLM_BASE_URL; default: OpenAI).")
VOTES_OPT = typer.Option(None, "--votes", help="Independent samples (default 5).")
TEMPERATURE_OPT = typer.Option(None, "--temperature", help="Sampling temperature (0.5).")
VLM_TIMEOUT_OPT = typer.Option(None, "--vlm-timeout", help="Per-request timeout [s] (60).")
QUORUM_OPT = typer.Option(None, "--quorum", help="Valid votes needed (a majority).")
VLM_RETRIES_OPT = typer.Option(None, "--vlm-retries", help="Re-asks after an invalid answer (2).")

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,  # help texts hold units in brackets: [m], [s], [px]
                  help="panav: privacy-aware robot navigation (point clouds -> maps -> routes -> VLM choice -> robot).",
                  context_settings={"help_option_names": ["-h", "--help"]})
out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)
_state = {"debug": False, "quiet": False}


def _version(value: bool) -> None:
    if value:
        out.print(f"panav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks on errors."),
          quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bars."),
          version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    _state["debug"] = debug
    _state["quiet"] = quiet


@contextlib.contextmanager
def progress_bar() -> Iterator:
    """A ``progress(stage, done, total)`` callback drawing rich bars on stderr.

    On the first run in a fresh environment it first says that the kernels are being
    compiled (once; cached afterwards), so a still bar is not mistaken for a hang.
    """
    from ._warm import needs_compile

    if not _state["quiet"] and needs_compile():
        err.print("compiling panav's kernels (first run only, about 15 s; `make venv` does it ahead)")
    if _state["quiet"] or not err.is_terminal:
        yield None
        return
    tasks: dict[str, int] = {}
    with Progress(TextColumn("{task.description:<16}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err, transient=True) as prog:
        def cb(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = prog.add_task(stage, total=total)
            prog.update(tasks[stage], completed=done, total=total)
        yield cb


def _floats(text: Optional[str], n: int, what: str) -> Optional[tuple]:
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{what} must be {n} comma-separated numbers, got '{text}'") from None
    if len(vals) != n:
        raise InputError(f"{what} must be {n} comma-separated numbers, got '{text}'")
    return vals


def _print_json(obj) -> None:
    from ._io import to_json

    sys.stdout.write(to_json(obj))


# --------------------------------------------------------------------------- synth


@app.command()
def synth(out_dir: Path = typer.Argument(..., metavar="OUT", help="Folder to write the dataset into."),
          seed: int = typer.Option(0, "--seed", help="Random seed (same seed, same building)."),
          preset: str = typer.Option("small", "--preset", help="Room counts: small | area3 | area4 | area5a."),
          archetype: str = typer.Option(None, "--archetype",
                                        help="Floor plan: double-loaded | core | wings | ring (default: the preset's)."),
          spacing: float = typer.Option(0.04, "--spacing", help="Point spacing on surfaces [m]."),
          area: str = typer.Option("Area_1", "--area", help="Area folder name (Area_<x>)."),
          formats: str = typer.Option("s3dis", "--format", help="Comma list of s3dis, mat, ply."),
          force: bool = typer.Option(False, "--force", help=FORCE_HELP),
          as_json: bool = typer.Option(False, "--json", help="Print what was written as JSON.")) -> None:
    """Generate a synthetic building in the S3DIS on-disk layout (plus truth.json)."""
    from ._io import check_output_dir
    from .synth import synthesize

    check_output_dir(out_dir, force=force, what="OUT")

    t0 = time.perf_counter()
    written = synthesize(out_dir, preset=preset, archetype=archetype, seed=seed, spacing_m=spacing, area=area,
                         formats=tuple(f.strip() for f in formats.split(",") if f.strip()))
    written["seconds"] = round(time.perf_counter() - t0, 3)
    if as_json:
        _print_json(written)
        return
    out.print(f"[bold]{preset}[/] building ({written['archetype']}), seed {seed}: {written['rooms']} rooms, {written['points']:,} points "
              f"in {written['seconds']:.1f} s")
    for k in ("s3dis", "mat", "ply", "rooms_file", "truth"):
        if k in written:
            out.print(f"  {k:<10} {written[k]}")


# --------------------------------------------------------------------------- build


@app.command()
def build(source: Path = typer.Argument(..., help="S3DIS Area or room folder, pointcloud.mat, .ply, .las/.laz."),
          output: Path = typer.Option(..., "-o", "--output", help="Map folder to write (MAPDIR)."),
          resolution: float = typer.Option(0.02, "--resolution", help="Cell side [m]."),
          fmt: str = typer.Option("auto", "--format", help="auto | s3dis | mat | ply | las"),
          rooms: Optional[Path] = typer.Option(None, "--rooms",
                                               help="Room polygons (YAML/JSON) of a scan, or 'auto' to find them."),
          room_tolerance: float = typer.Option(0.25, "--room-tolerance",
                                               help="Scan points this close to a polygon join it [m]."),
          ceiling_cut: float = typer.Option(1.5, "--ceiling-cut", help="Drop points above this height [m]."),
          obstacle_band: str = typer.Option("1.8,2.0", "--obstacle-band", help="LOW,HIGH [m] band that blocks a cell."),
          furniture_band: Optional[str] = typer.Option(None, "--furniture-band",
                                                       help="LOW,HIGH [m]: also block furniture (e.g. 0.1,1.2)."),
          close_holes: float = typer.Option(0.06, "--close-holes", help="Radius of hole closing [m]."),
          door_width_max: float = typer.Option(1.3, "--door-width-max",
                                               help="--rooms auto: widest door [m]; wider openings join rooms."),
          hall_width_max: float = typer.Option(3.0, "--hall-width-max", help="--rooms auto: widest corridor [m]."),
          min_room_area: float = typer.Option(1.0, "--min-room-area",
                                              help="--rooms auto: smaller regions join a neighbour [m2]."),
          seg_resolution: float = typer.Option(0.05, "--seg-resolution",
                                               help="--rooms auto: cell side of the segmentation [m]."),
          topology_rule: str = typer.Option("auto", "--topology-rule",
                                            help="auto | clouds (the paper's, S3DIS) | free-space (own scans)."),
          door_gap: float = typer.Option(0.1, "--door-gap", help="Room-hallway clouds closer than this share a door [m]."),
          hall_gap: float = typer.Option(3.5, "--hall-gap", help="Hallway clouds closer than this meet [m]."),
          min_passage: float = typer.Option(0.3, "--min-passage",
                                            help="free-space rule: shortest shared free boundary of a door [m]."),
          topology: Optional[Path] = typer.Option(None, "--topology",
                                                  help="Use this room graph (JSON/YAML nodes + edges) instead."),
          no_cache: bool = typer.Option(False, "--no-cache", help="Do not use panav's cache of parsed files."),
          force: bool = typer.Option(False, "--force", help=FORCE_HELP),
          as_json: bool = typer.Option(False, "--json", help="Print scene.json instead of a summary.")) -> None:
    """Build the map bundle (maps.npz, scene.json, pictures) and the room graph of a point cloud.

    With --rooms auto, panav finds the rooms and corridor segments itself and writes
    them to MAPDIR/rooms.yaml: correct names and types there, then build again with
    --rooms MAPDIR/rooms.yaml -o NEWDIR.
    """
    from ._io import check_output_dir
    from .ingest import load_scene
    from .maps import MapBundle, build_maps, save_bundle
    from .topology import apply_given_topology, build_topology, load_topology, topology_from_maps

    auto = rooms is not None and str(rooms) == "auto"
    check_output_dir(output, force=force, sources=(source, None if auto else rooms, topology))
    from .errors import check_number
    from .maps import MapParams

    MapParams(resolution=resolution, ceiling_cut_m=ceiling_cut, obstacle_band_m=_floats(obstacle_band, 2, "--obstacle-band"),
              furniture_band_m=_floats(furniture_band, 2, "--furniture-band"), close_holes_m=close_holes).validate()
    check_number("--door-gap", door_gap, lo=0.0, hi=10.0, lo_open=True, unit="m")
    check_number("--hall-gap", hall_gap, lo=0.0, hi=100.0, lo_open=True, unit="m")
    check_number("--room-tolerance", room_tolerance, lo=0.0, hi=10.0, unit="m")
    check_number("--min-passage", min_passage, lo=0.0, hi=10.0, unit="m")
    if topology_rule not in ("auto", "clouds", "free-space"):
        raise InputError(f"--topology-rule must be auto, clouds or free-space, got '{topology_rule}'")
    seg_kw = dict(resolution_m=seg_resolution, door_width_max_m=door_width_max, min_region_m2=min_room_area,
                  hall_width_max_m=hall_width_max)
    map_kw = dict(resolution=resolution, ceiling_cut_m=ceiling_cut,
                  obstacle_band_m=_floats(obstacle_band, 2, "--obstacle-band"),
                  furniture_band_m=_floats(furniture_band, 2, "--furniture-band"), close_holes_m=close_holes)
    if auto:  # options checked before the points are read
        from .maps.segment import check_segment_options

        check_segment_options(**seg_kw, map_resolution=resolution)
    rooms_text = None
    if rooms is not None and not auto and rooms.is_file():
        rooms_text = rooms.read_text(errors="replace")
    t0 = time.perf_counter()
    found = None
    with progress_bar() as prog:
        scene = load_scene(source, fmt=fmt, rooms="auto" if auto else rooms, cache=not no_cache, progress=prog,
                           tolerance_m=room_tolerance)
        t1 = time.perf_counter()
        if auto:
            from .maps import auto_rooms

            found = auto_rooms(scene, map_options=map_kw, segment_options=seg_kw, tolerance_m=room_tolerance,
                               progress=prog)
            scene = found.scene
        own_scan = scene.source.split(":", 1)[0] in ("ply", "las") or auto
        rule = topology_rule if topology_rule != "auto" else ("free-space" if own_scan else "clouds")
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(1) as pool:  # the cloud rule needs only the scene: built beside the maps
            topo_f = None
            if topology is not None:
                topo_f = pool.submit(lambda: apply_given_topology(scene.room_names(), load_topology(topology)))
            elif rule == "clouds":
                topo_f = pool.submit(build_topology, scene, door_gap_m=door_gap, hall_gap_m=hall_gap)
            maps = build_maps(scene, progress=prog, **map_kw)
            topo = topo_f.result() if topo_f is not None else topology_from_maps(maps, min_passage_m=min_passage)
    t3 = time.perf_counter()
    extra: dict = {"topology_rule": "given" if topology is not None else rule}
    if any(scene.offset_m):
        extra["frame_offset_m"] = [round(float(v), 3) for v in scene.offset_m]
    files = {}
    if found is not None:
        from .ingest.scan import format_rooms_file
        from .maps.segment import segmentation_dict

        extra["segmentation"] = segmentation_dict(found.segmentation, seg_kw)
        files["rooms.yaml"] = format_rooms_file(found.polygons, header=_ROOMS_HEADER.format(source=source))
    elif rooms_text is not None:
        files["rooms.yaml"] = rooms_text
    bundle = MapBundle(maps, source=scene.source, edges=tuple(e.to_dict() for e in topo.edges), extra=extra)
    save_bundle(bundle, output, files=files)
    t4 = time.perf_counter()
    if as_json:
        _print_json(bundle.scene_dict())
        return
    _summary(bundle, output)
    if found is not None:
        n_hall = sum(r.type == "hallway" for r in found.segmentation.regions)
        out.print(f"  found     {len(found.segmentation.regions) - n_hall} rooms and {n_hall} hallway segments, "
                  f"{len(found.segmentation.passages)} passages; outlines in {escape(str(output / 'rooms.yaml'))}")
        out.print(f"            check rooms.png, correct names and types in rooms.yaml (or `panav label {escape(str(output))}`),"
                  f" then: panav build {escape(str(source))} --rooms {escape(str(output / 'rooms.yaml'))} -o NEWDIR")
    out.print(f"read {scene.n_points:,} points in {t1 - t0:.2f} s, {'rooms found, ' if found else ''}maps and topology in "
              f"{t3 - t1:.2f} s, wrote {output} in {t4 - t3:.2f} s; {t4 - t0:.2f} s in all")


_ROOMS_HEADER = """panav: rooms and hallway segments found by `panav build {source} --rooms auto`
(polygons in metres, in the scan's frame). Correct names and types (office, conferenceRoom, WC,
storage, ... ; 'room' is a room of unknown use), or run `panav label MAPDIR`; then rebuild with
`panav build {source} --rooms THIS_FILE -o NEWDIR`."""


def _summary(bundle, mapdir: Path) -> None:
    m = bundle.maps
    H, W = m.grid.shape
    types: dict[str, int] = {}
    for r in m.rooms:
        types[r.type] = types.get(r.type, 0) + 1
    out.print(f"[bold]{escape(str(mapdir))}[/]  ({escape(bundle.source)})")
    out.print(f"  grid      {H} x {W} cells at {m.grid.resolution} m, origin ({m.grid.origin_m[0]:.3f}, "
              f"{m.grid.origin_m[1]:.3f}) m, {W * m.grid.resolution:.1f} x {H * m.grid.resolution:.1f} m")
    out.print(f"  floor     z = {m.floor_z:.3f} m; traversable {m.traversable.sum() * m.grid.resolution ** 2:.1f} m2")
    out.print(f"  rooms     {len(m.rooms)}: " + ", ".join(f"{n} {t}" for t, n in sorted(types.items())))
    if bundle.edges:
        out.print(f"  topology  {len(bundle.edges)} edges")
    off = bundle.extra.get("frame_offset_m")
    if off:
        out.print(f"  frame     georeferenced scan shifted to a local origin: scan = map + ({off[0]:,.1f}, {off[1]:,.1f}, "
                  f"{off[2]:,.1f}) m; exports add it back")
    al = bundle.extra.get("alignment")
    if al:
        out.print(f"  alignment scan -> map: x {al['x_m']:.3f} m, y {al['y_m']:.3f} m, yaw {al['yaw_rad']:.4f} rad "
                  f"(RMS {al['residual_m']:.3f} m, {al['pairs']} pairs)")
    blocked = [r.name for r in m.rooms if not r.center_free]
    if blocked:
        err.print(f"[yellow]warning:[/] rooms with no traversable cell: {escape(', '.join(blocked))}")


@app.command()
def info(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
         as_json: bool = typer.Option(False, "--json", help="Print scene.json's content.")) -> None:
    """Summarise a map bundle."""
    from .maps import load_bundle

    bundle = load_bundle(mapdir)
    if as_json:
        _print_json(bundle.scene_dict())
        return
    _summary(bundle, mapdir)


@app.command()
def label(mapdir: Path = typer.Argument(..., help="A map folder built with --rooms auto (it has rooms.yaml)."),
          vlm_model: Optional[str] = VLM_MODEL_OPT,
          vlm_base_url: Optional[str] = VLM_BASE_URL_OPT,
          votes: Optional[int] = VOTES_OPT,
          temperature: Optional[float] = TEMPERATURE_OPT,
          vlm_timeout: Optional[float] = VLM_TIMEOUT_OPT,
          quorum: Optional[int] = QUORUM_OPT,
          vlm_retries: Optional[int] = VLM_RETRIES_OPT,
          room: Optional[str] = typer.Option(None, "--room", help="Only these rooms (comma list)."),
          relabel: bool = typer.Option(False, "--relabel", help="Also ask for rooms whose type you set by hand."),
          profile: Optional[str] = typer.Option(None, "--profile",
                                                help="Use this [vlm.NAME] profile of the config file instead."),
          no_cache: bool = typer.Option(False, "--no-cache", help="Do not reuse cached VLM answers."),
          config: Optional[Path] = typer.Option(None, "--config", help="TOML config file ([vlm] table)."),
          as_json: bool = typer.Option(False, "--json", help="Print a JSON summary.")) -> None:
    """Ask a VLM for the type of every room --rooms auto found, from a crop of the top view.

    Writes the answers into MAPDIR/rooms.yaml (with the model's reason as a comment),
    scene.json and labels.json; a type you set by hand is kept unless --relabel.
    """
    from .config import resolve
    from .selection.labels import label_map

    if profile is not None:  # a profile's settings are its own, as in evaluate
        from .config import load_profiles

        profs = load_profiles(config)
        if profile not in profs:
            raise InputError(f"no VLM profile '{profile}' in the config file "
                             f"(profiles: {', '.join(sorted(profs)) or 'none'})", hint="see README, profiles")
        opts = profile_options(profile, profs[profile], no_cache=no_cache)
    else:
        st = resolve({"model": vlm_model, "base_url": vlm_base_url, "votes": votes, "temperature": temperature,
                      "timeout": vlm_timeout, "quorum": quorum, "retries": vlm_retries}, config_file=config)
        if not st.get("model"):
            raise InputError("panav label needs a model",
                             hint="use --vlm-model NAME, --profile NAME or set PANAV_VLM_MODEL")
        opts = settings_options(st, no_cache=no_cache)
    opts.validate()
    cache = None
    if not no_cache:
        from .selection.cache import AnswerCache

        cache = AnswerCache()
    only = [r.strip() for r in room.split(",") if r.strip()] if room else None
    t0 = time.perf_counter()
    with progress_bar() as prog:
        res = label_map(mapdir, opts, relabel=relabel, only=only, cache=cache, progress=prog)
    if as_json:
        _print_json({"changed": {k: {"from": a, "to": b} for k, (a, b) in res.changed.items()},
                     "labels": [{"name": lb.name, "type": lb.type, "tally": lb.votes, "valid": lb.valid,
                                 "asked": lb.asked, "failure": lb.failure} for lb in res.labels],
                     "kept_user_types": res.kept_user_types, "not_on_map": res.not_on_map, "written": res.written})
        return
    table = Table(title=f"room types from {escape(opts.model)} ({len(res.labels)} room(s) asked)")
    for col in ("room", "was", "now", "samples", "reason"):
        table.add_column(col)
    for lb in res.labels:
        was = res.changed.get(lb.name, (None, None))[0]
        table.add_row(lb.name, escape(was or (lb.type or "")), escape(lb.type or "(kept: no quorum)"),
                      f"{lb.votes.get(lb.type, 0) if lb.type else 0}/{lb.asked}",
                      escape((lb.failure or lb.reasoning)[:70]))
    out.print(table)
    if res.kept_user_types:
        out.print(f"kept the types you set for {len(res.kept_user_types)} room(s): "
                  f"{escape(', '.join(res.kept_user_types))} (--relabel asks for them too)")
    if res.not_on_map:
        err.print(f"[yellow]warning:[/] rooms.yaml names room(s) the map does not have (renamed?): "
                  f"{escape(', '.join(res.not_on_map))}; rebuild with --rooms {escape(str(mapdir / 'rooms.yaml'))}")
    failed = [lb.name for lb in res.labels if lb.type is None]
    if failed:
        err.print(f"[yellow]warning:[/] no quorum for {escape(', '.join(failed))}: their types are unchanged")
    out.print(f"{len(res.changed)} type(s) changed in {time.perf_counter() - t0:.1f} s; wrote "
              f"{escape(', '.join(res.written))}")


# --------------------------------------------------------------------------- rooms, routes, plan


def _graph_of(bundle):
    from .topology import topomap_from_bundle

    return topomap_from_bundle(bundle.rooms, bundle.edges)


@app.command()
def rooms(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
          as_json: bool = typer.Option(False, "--json", help="Print the rooms as JSON.")) -> None:
    """List the rooms with their type, centre and neighbours."""
    from .maps import load_bundle

    bundle = load_bundle(mapdir)
    topo = _graph_of(bundle)
    rows = [{"name": r.name, "type": r.type, "center_m": [round(v, 2) for v in r.center_m],
             "neighbours": topo.neighbours(r.name)} for r in bundle.rooms]
    if as_json:
        _print_json({"rooms": rows})
        return
    table = Table(title=f"{len(rows)} rooms of {mapdir}")
    for col in ("room", "type", escape("centre [m]"), "neighbours"):
        table.add_column(col)
    for r in rows:
        table.add_row(r["name"], r["type"], f"({r['center_m'][0]:.2f}, {r['center_m'][1]:.2f})",
                      ", ".join(r["neighbours"]) or "[yellow]none: left out of routing[/]")
    out.print(table)


def _transit(text: str) -> tuple[str, ...]:
    vals = tuple(t.strip() for t in text.split(",") if t.strip())
    if not vals:
        raise InputError("--transit needs at least one room type")
    return vals


@app.command()
def routes(source: Path = typer.Argument(..., metavar="TOPOLOGY_OR_MAPDIR",
                                         help="A topology file (JSON/YAML) or a map folder."),
           start: str = typer.Option(..., "--start", help="Start room."),
           goal: str = typer.Option(..., "--goal", help="Goal room."),
           k: int = typer.Option(5, "--k", help="Number of candidate routes."),
           transit: str = typer.Option("hallway", "--transit", help="Room types a route may pass through."),
           rule: str = typer.Option("combined", "--detour-rule", help="combined | paper | overlap"),
           overlap: float = typer.Option(0.7, "--overlap", help="Overlap fraction that makes a route a detour."),
           as_json: bool = typer.Option(False, "--json", help="Print JSON.")) -> None:
    """List candidate room sequences (ranked by metric length where known, else hops)."""
    from .planning import candidate_routes, plan_routes
    from .topology import load_topology

    if source.is_dir():
        from .maps import load_bundle

        bundle = load_bundle(source)
        plan = plan_routes(bundle.maps, _graph_of(bundle).graph(), start, goal, k=k, transit=_transit(transit),
                           rule=rule, overlap=overlap, baseline=False)
        search = plan.search
        rows = [{"rooms": list(c.rooms), "hops": len(c.rooms) - 1, "length_m": round(c.path.length_m, 3)}
                for c in plan.candidates]
    else:
        graph = load_topology(source).graph()
        search = candidate_routes(graph, start, goal, k=k, transit=_transit(transit), rule=rule, overlap=overlap)
        metric = all(graph.nodes[n].get("pos") is not None for n in graph)
        rows = [{"rooms": list(r.rooms), "hops": r.hops, "length_m": round(r.weight, 3) if metric else None}
                for r in search.routes]
        rows.sort(key=lambda r: (r["length_m"] if metric else r["hops"], r["hops"]))
    if search.bound:
        err.print(f"[yellow]warning:[/] search stopped early ({search.bound}); there may be more routes")
    if as_json:
        _print_json({"routes": rows, "examined": search.examined, "bound": search.bound, "rule": search.rule})
        return
    table = Table(title=f"{len(rows)} route(s) {start} -> {goal} ({search.examined} examined, rule {search.rule})")
    for col in ("#", "hops", escape("length [m]"), "rooms"):
        table.add_column(col)
    for i, r in enumerate(rows):
        table.add_row(str(i), str(r["hops"]), "-" if r["length_m"] is None else f"{r['length_m']:.1f}",
                      " -> ".join(r["rooms"]))
    out.print(table)


def settings_options(st: dict, *, no_cache: bool = False):
    """VLMOptions of the plain VLM settings (command line, environment and the config's [vlm] table, merged)."""
    from .selection import VLMOptions

    return VLMOptions(st["model"], base_url=st.get("base_url"), votes=st.get("votes", 5),
                      temperature=st.get("temperature", 0.5), timeout_s=st.get("timeout", 60.0),
                      quorum=st.get("quorum"), retries=st.get("retries", 2), use_cache=not no_cache,
                      prompt_file=st.get("prompt"))


def profile_options(name: str, p: dict, *, no_cache: bool = False):
    """VLMOptions of one ``[vlm.NAME]`` profile of the config file (its settings are its own)."""
    from .selection import VLMOptions

    return VLMOptions(p["model"], base_url=p.get("base_url"), votes=p.get("votes", 5),
                      temperature=p.get("temperature", 0.5), timeout_s=p.get("timeout", 60.0),
                      quorum=p.get("quorum"), retries=p.get("retries", 2), use_cache=not no_cache,
                      prompt_file=p.get("prompt"), name=name, api_key_env=p.get("api_key_env"),
                      max_concurrency=p.get("max_concurrency"), requests_per_minute=p.get("requests_per_minute"),
                      price_per_1k_input_tokens=p.get("price_per_1k_input_tokens"),
                      price_per_1k_output_tokens=p.get("price_per_1k_output_tokens"))


def plan_options(*, k, transit, rule, overlap, robot_radius, centre_weight, centre_range, selector, vlm_model,
                 vlm_base_url, votes, temperature, vlm_timeout, quorum, vlm_retries, max_image_px, image_format,
                 prompt, on_vlm_failure, no_cache, config, room_labels, privacy_weight=None, exposure_range=None):
    """PlanOptions from command-line values (None: not given) merged with env and config file.

    The config file's ``[vlm.NAME]`` profiles become ``profiles`` (the selectors ``vlm:NAME``).
    """
    from .config import load_profiles, resolve
    from .pipeline import PlanOptions

    st = resolve({"model": vlm_model, "base_url": vlm_base_url, "votes": votes, "temperature": temperature,
                  "timeout": vlm_timeout, "quorum": quorum, "retries": vlm_retries, "max_image_px": max_image_px,
                  "image_format": image_format, "prompt": prompt, "on_failure": on_vlm_failure}, config_file=config)
    vlm = None
    if st.get("model"):
        vlm = settings_options(st, no_cache=no_cache)
    profiles = tuple((name, profile_options(name, p, no_cache=no_cache)) for name, p in load_profiles(config).items())
    return PlanOptions(k=k, transit=_transit(transit), detour_rule=rule, overlap=overlap, robot_radius_m=robot_radius,
                       centre_weight=centre_weight, centre_range_m=centre_range, selector=selector, vlm=vlm,
                       on_vlm_failure=st.get("on_failure", "error"), max_image_px=st.get("max_image_px", 2048),
                       image_format=st.get("image_format", "jpeg"), room_labels=room_labels, profiles=profiles,
                       **({} if privacy_weight is None else {"privacy_weight": privacy_weight}),
                       **({} if exposure_range is None else {"exposure_range_m": exposure_range}))


def _float_list(text: str, option: str) -> tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(f"{option} takes a comma list of numbers, got {text!r}") from None
    if not vals or not all(math.isfinite(v) and v >= 0 for v in vals):
        raise InputError(f"{option} takes numbers >= 0, got {text!r}")
    return vals


@app.command()
def plan(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
         start: str = typer.Option(..., "--start", help="Start room (e.g. office_3)."),
         goal: str = typer.Option(..., "--goal", help="Goal room (e.g. WC_2)."),
         instruction: str = typer.Option("", "--instruction", help="What is carried, e.g. 'send medicine ...'."),
         output: Path = typer.Option(..., "-o", "--output", help="Folder for plan.json and the pictures."),
         k: int = typer.Option(5, "--k", help="Number of candidate routes."),
         selector: str = typer.Option("shortest", "--selector", help=SELECTOR_HELP),
         transit: str = typer.Option("hallway", "--transit", help="Room types a route may pass through."),
         rule: str = typer.Option("combined", "--detour-rule", help="combined | paper | overlap"),
         overlap: float = typer.Option(0.7, "--overlap", help="Overlap fraction that makes a route a detour."),
         robot_radius: float = typer.Option(0.2, "--robot-radius", help="Obstacles are inflated by this [m]."),
         centre_weight: float = typer.Option(1.0, "--centre-weight",
                                             help="Extra cost near walls (0: no preference for the middle)."),
         centre_range: float = typer.Option(0.6, "--centre-range", help="Reach of that extra cost [m]."),
         vlm_model: Optional[str] = VLM_MODEL_OPT,
         vlm_base_url: Optional[str] = VLM_BASE_URL_OPT,
         votes: Optional[int] = VOTES_OPT,
         temperature: Optional[float] = TEMPERATURE_OPT,
         vlm_timeout: Optional[float] = VLM_TIMEOUT_OPT,
         quorum: Optional[int] = QUORUM_OPT,
         vlm_retries: Optional[int] = VLM_RETRIES_OPT,
         max_image_px: Optional[int] = typer.Option(None, "--max-image-px", help="Long side of the pictures [px]."),
         image_format: Optional[str] = typer.Option(None, "--image-format",
                                                    help="jpeg | png: what the VLM is sent (default jpeg; the files "
                                                         "on disk are PNG)."),
         prompt: Optional[Path] = typer.Option(None, "--prompt", help="Your own system prompt (text file)."),
         on_vlm_failure: Optional[str] = typer.Option(None, "--on-vlm-failure", help=FALLBACK_HELP),
         no_cache: bool = typer.Option(False, "--no-cache", help="Do not reuse cached VLM answers."),
         config: Optional[Path] = typer.Option(None, "--config", help="TOML config file ([vlm] table)."),
         room_labels: bool = typer.Option(True, "--room-labels/--no-room-labels",
                                          help="Room names on the candidate pictures (--no-room-labels: the paper's "
                                               "pictures)."),
         privacy_weight: Optional[float] = typer.Option(None, "--privacy-weight", help=PRIVACY_WEIGHT_HELP),
         exposure_range: Optional[float] = typer.Option(None, "--exposure-range", help=EXPOSURE_RANGE_HELP),
         force: bool = typer.Option(False, "--force", help=FORCE_HELP),
         as_json: bool = typer.Option(False, "--json", help="Print a JSON summary.")) -> None:
    """Candidate routes as metric paths, their pictures, and the chosen one (plan.json)."""
    from ._io import check_output_dir
    from .maps import load_bundle
    from .pipeline import make_plan, write_plan

    opts = plan_options(k=k, transit=transit, rule=rule, overlap=overlap, robot_radius=robot_radius,
                        centre_weight=centre_weight, centre_range=centre_range, selector=selector,
                        vlm_model=vlm_model, vlm_base_url=vlm_base_url, votes=votes, temperature=temperature,
                        vlm_timeout=vlm_timeout, quorum=quorum, vlm_retries=vlm_retries, max_image_px=max_image_px,
                        image_format=image_format, prompt=str(prompt) if prompt else None,
                        on_vlm_failure=on_vlm_failure, no_cache=no_cache, config=config, room_labels=room_labels,
                        privacy_weight=privacy_weight, exposure_range=exposure_range)
    opts.validate()
    check_output_dir(output, force=force, sources=(mapdir, prompt))
    bundle = load_bundle(mapdir)
    with progress_bar() as prog:
        if prog:
            prog("plan", 0, 1)
        p, pics = make_plan(bundle, start, goal, instruction, opts)
        write_plan(p, bundle, pics, output, opts, map_dir=mapdir)
        if prog:
            prog("plan", 1, 1)
    if p.search.bound:
        err.print(f"[yellow]warning:[/] route search stopped early ({p.search.bound})")
    fb = p.selection.get("fallback")
    if fb:
        err.print(f"[yellow]warning:[/] VLM failed ({escape(fb['reason'])}); used the {fb['selector']} selector instead")
    moved = [max(c.path.start_moved_m, c.path.goal_moved_m) for c in p.candidates]
    if moved and max(moved) > 0:
        err.print(f"[yellow]note:[/] start/goal moved off blocked room centres by up to {max(moved):.2f} m")
    if as_json:
        _print_json({"plan": str(output / "plan.json"), "selected": p.selected, "selector": p.selector,
                     "tally": p.selection.get("tally"), "fallback": fb,
                     "candidates": [{"id": c.id, "kind": c.kind, "rooms": list(c.rooms),
                                     "length_m": round(c.path.length_m, 3)} for c in p.candidates]})
        return
    tally = {int(i): n for i, n in (p.selection.get("tally") or {}).items()}
    table = Table(title=f"{len(p.candidates)} candidate(s) {start} -> {goal}")
    for col in ("id", escape("length [m]"), "cells", "rooms") + (("votes",) if tally else ()) + ("",):
        table.add_column(col)
    for c in p.candidates:
        table.add_row(str(c.id) + ("" if c.kind == "route" else f" ({c.kind})"), f"{c.path.length_m:.1f}",
                      str(c.path.length_cells), " -> ".join(c.rooms),
                      *((str(tally.get(c.id, 0)),) if tally else ()),
                      f"[bold green]selected ({p.selector})[/]" if c.id == p.selected else "")
    out.print(table)
    b = p.baseline
    out.print(f"A* baseline: {b.length_m:.1f} m ({b.length_cells} cells); wrote {output}/plan.json, "
              f"overview.png and {len(p.candidates)} candidate picture(s) in "
              f"{sum(v for k, v in p.timings.items() if k != 'total_s'):.2f} s; open {output}/report.html")
    if p.selector == "privacy" and not fb:
        out.print("selector 'privacy' is an offline rule; for the paper's VLM choice use --selector vlm "
                  "--vlm-model NAME [--vlm-base-url URL] (see README)")


@app.command()
def evaluate(episodes: Path = typer.Option(..., "--episodes", help="Episodes file (YAML/JSON)."),
             output: Path = typer.Option(..., "-o", "--output", help="Folder for the results."),
             selectors: str = typer.Option("shortest,privacy", "--selectors",
                                           help="Comma list of selectors. " + SELECTOR_HELP),
             k: int = typer.Option(5, "--k", help="Number of candidate routes."),
             sigma_d: float = typer.Option(15.0, "--sigma-d", help="Scaling factor of the risk field (sigma = mu / sigma_d)."),
             sensitive: str = typer.Option("office,conferenceRoom", "--sensitive", help="Room types of the field's sources."),
             save_field: bool = typer.Option(False, "--save-field", help="Also write risk_field.npy per episode."),
             no_resume: bool = typer.Option(False, "--no-resume", help="Recompute finished episodes."),
             workers: int = typer.Option(2, "--workers", help="Episodes evaluated in parallel."),
             vlm_model: Optional[str] = VLM_MODEL_OPT,
             vlm_base_url: Optional[str] = VLM_BASE_URL_OPT,
             votes: Optional[int] = VOTES_OPT,
             temperature: Optional[float] = TEMPERATURE_OPT,
             vlm_timeout: Optional[float] = VLM_TIMEOUT_OPT,
             quorum: Optional[int] = QUORUM_OPT,
             vlm_retries: Optional[int] = VLM_RETRIES_OPT,
             max_image_px: Optional[int] = typer.Option(None, "--max-image-px", help="Long side of the pictures [px]."),
             image_format: Optional[str] = typer.Option(None, "--image-format",
                                                        help="jpeg | png: what the VLM is sent (default jpeg)."),
             prompt: Optional[Path] = typer.Option(None, "--prompt", help="Your own system prompt (text file)."),
             room_labels: bool = typer.Option(True, "--room-labels/--no-room-labels",
                                              help="Room names on the candidate pictures."),
             on_vlm_failure: Optional[str] = typer.Option(None, "--on-vlm-failure", help=FALLBACK_HELP),
             no_cache: bool = typer.Option(False, "--no-cache", help="Do not reuse cached VLM answers."),
             config: Optional[Path] = typer.Option(None, "--config",
                                                   help="TOML config file ([vlm] table; [vlm.NAME] profiles for "
                                                        "--selectors vlm:NAME)."),
             privacy_weight: Optional[float] = typer.Option(None, "--privacy-weight", help=PRIVACY_WEIGHT_HELP),
             privacy_weights: Optional[str] = typer.Option(
                 None, "--privacy-weights",
                 help="Comma list of lambdas, e.g. 0,0.5,1,2,4,8: run privacy-path at each and draw its "
                      "P_risk-distance curve in pareto.png."),
             exposure_range: Optional[float] = typer.Option(None, "--exposure-range", help=EXPOSURE_RANGE_HELP),
             executor: str = typer.Option("local", "--executor",
                                          help="local (threads of this process) | ray (Ray tasks; pip install "
                                               "'panav[ray]')."),
             ray_address: Optional[str] = typer.Option(None, "--ray-address",
                                                       help="An existing Ray cluster (e.g. ray://head:10001 or "
                                                            "auto); default: start a local Ray instance."),
             force: bool = typer.Option(False, "--force", help=FORCE_HELP),
             as_json: bool = typer.Option(False, "--json", help="Print results.json's summary as JSON.")) -> None:
    """Run every episode with the A* baseline, the selectors and the oracle; the paper's Table II."""
    from .evaluation import evaluate as run_eval
    from .evaluation import load_episodes

    sels = tuple(x.strip() for x in selectors.split(",") if x.strip())
    opts = plan_options(k=k, transit="hallway", rule="combined", overlap=0.7, robot_radius=0.2, centre_weight=1.0,
                        centre_range=0.6, selector=sels[-1] if sels else "shortest", vlm_model=vlm_model,
                        vlm_base_url=vlm_base_url, votes=votes, temperature=temperature, vlm_timeout=vlm_timeout,
                        quorum=quorum, vlm_retries=vlm_retries, max_image_px=max_image_px, image_format=image_format,
                        prompt=str(prompt) if prompt else None, on_vlm_failure=on_vlm_failure, no_cache=no_cache,
                        config=config, room_labels=room_labels,
                        privacy_weight=privacy_weight, exposure_range=exposure_range)
    sweep = _float_list(privacy_weights, "--privacy-weights") if privacy_weights else ()
    eps, _ = load_episodes(episodes)
    from ._io import check_output_dir

    check_output_dir(output, force=force, sources=(episodes, *sorted({e.area for e in eps})))
    with progress_bar() as prog:
        results = run_eval(eps, output, selectors=sels, opts=opts, sigma_d=sigma_d, privacy_weights=sweep,
                           sensitive_types=tuple(t.strip() for t in sensitive.split(",") if t.strip()),
                           save_field=save_field, resume=not no_resume, workers=workers, progress=prog,
                           executor=executor, ray_address=ray_address)
    if as_json:
        _print_json(results.summary.to_dict())
        return
    summary, methods = results.summary, results.methods
    table = Table(title=f"P_risk and distance (cells) over {len(eps)} episode(s), Table II layout")
    table.add_column("method")
    for a in summary.areas:
        table.add_column(f"{a} P_risk", justify="right")
        table.add_column(f"{a} dist", justify="right")
    for m in methods:
        row = [m]
        for a, per in summary.areas.items():
            v = per[m]
            pct = "" if m == "astar" or v.p_risk_vs_astar is None else f" ({100 * v.p_risk_vs_astar:.0f}%)"
            row += [f"{v.p_risk:.3f}{pct}", str(v.length_cells)]
        table.add_row(*row)
    out.print(table)
    if summary.oracle_agreement:
        out.print("agreement with the oracle: " + ", ".join(f"{k} {v:.2f}" for k, v in summary.oracle_agreement.items()))
    for a in summary.areas:
        out.print(f"{a}: {summary.choice_line(a)}", markup=False)
    out.print(f"wrote {output}/results.json, results.md, results.csv, results_bars.png and "
              f"{len(eps)} episode folder(s), each with pareto.png")


@app.command()
def report(folder: Path = typer.Argument(..., help="A folder written by `panav plan` or `panav evaluate`.")) -> None:
    """(Re)write report.html, the page to look at a plan or an evaluation in a browser."""
    from .report import rewrite

    target = rewrite(folder)
    out.print(f"wrote {target} ({target.stat().st_size / 1e6:.1f} MB); open it in a browser", markup=False)


cache_app = typer.Typer(help="panav's cache of parsed point clouds and VLM answers.", no_args_is_help=True,
                        rich_markup_mode=None)
app.add_typer(cache_app, name="cache")


@cache_app.command("info")
def cache_info(as_json: bool = typer.Option(False, "--json", help="Print as JSON.")) -> None:
    """Where the cache is, what it holds and its size cap (PANAV_CACHE_MAX)."""
    from ._io import CACHE_KINDS, cache_dir, cache_entries, cache_max_bytes

    root = cache_dir()
    entries = cache_entries()
    kinds = {k: [e for e in entries if e[0].is_relative_to(root / k)] for k in CACHE_KINDS}
    info = {"folder": str(root), "max_bytes": cache_max_bytes(), "bytes": sum(e[1] for e in entries),
            "kinds": {k: {"files": len(v), "bytes": sum(e[1] for e in v)} for k, v in kinds.items()}}
    if as_json:
        _print_json(info)
        return
    out.print(f"cache {info['folder']}: {info['bytes'] / 1e6:.1f} MB of {info['max_bytes'] / 1e6:.0f} MB "
              f"(PANAV_CACHE_MAX); least recently used files go first", markup=False)
    for k, v in info["kinds"].items():
        out.print(f"  {k:<6} {v['files']:>6} files  {v['bytes'] / 1e6:10.1f} MB", markup=False)


@cache_app.command("clear")
def cache_clear(kind: str = typer.Option("all", "--kind", help="all | s3dis | vlm")) -> None:
    """Delete the cache's files (only panav's own cache folders)."""
    from ._io import CACHE_KINDS, cache_dir, cache_entries

    if kind != "all" and kind not in CACHE_KINDS:
        raise InputError(f"unknown cache kind '{kind}'", hint=f"all, {', '.join(CACHE_KINDS)}")
    root = cache_dir()
    n = b = 0
    for f, size, _ in cache_entries():
        if kind == "all" or f.is_relative_to(root / kind):
            f.unlink(missing_ok=True)
            n, b = n + 1, b + size
    out.print(f"removed {n} cache file(s), {b / 1e6:.1f} MB", markup=False)


export_app = typer.Typer(help="Export a map and a plan for a robot.", no_args_is_help=True, rich_markup_mode=None)
app.add_typer(export_app, name="export")


@export_app.command("nav2")
def export_nav2_cmd(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
                    output: Path = typer.Option(..., "-o", "--output", help="Folder for the Nav2 files."),
                    plan: Optional[Path] = typer.Option(None, "--plan", help="plan.json of the route to follow."),
                    align: Optional[str] = typer.Option(None, "--align",
                                                        help="x,y,yaw [m, m, rad] scan -> robot map "
                                                             "(default: the one `panav align` stored)."),
                    spacing: float = typer.Option(1.0, "--spacing", help="Waypoint spacing [m]."),
                    privacy_costs: bool = typer.Option(False, "--privacy-weighted-costs",
                                                       help="Route graph edge costs weighted by privacy exposure."),
                    privacy_max_cost: int = typer.Option(60, "--privacy-max-cost",
                                                         help="Mask cost (0-100) at exposure 1 (an office door)."),
                    exposure_range: Optional[float] = typer.Option(None, "--exposure-range",
                                                                   help=EXPOSURE_RANGE_HELP),
                    force: bool = typer.Option(False, "--force", help=FORCE_HELP),
                    as_json: bool = typer.Option(False, "--json", help="Print the files written as JSON.")) -> None:
    """Nav2 map (map.pgm/yaml), waypoints, path, rooms and route graph (GeoJSON), privacy mask."""
    from ._io import check_output_dir
    from .export import Alignment, ExportOptions, export_nav2
    from .maps import load_bundle

    from .planning import load_plan

    check_output_dir(output, force=force, sources=(mapdir, plan))
    bundle = load_bundle(mapdir)
    saved = load_plan(plan) if plan is not None else None
    written = export_nav2(bundle, output, plan=saved, alignment=Alignment.parse(align) if align else None,
                          opts=ExportOptions(spacing_m=spacing, privacy_weighted_costs=privacy_costs,
                                             privacy_max_cost=privacy_max_cost,
                                             **({} if exposure_range is None else {"exposure_range_m": exposure_range})))
    if as_json:
        _print_json(written)
        return
    for name, path in written.items():
        out.print(f"  {name:<28} {path}")
    if plan is None:
        out.print("no --plan given: wrote the map, room graph and privacy mask only (no waypoints)")


@app.command()
def align(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
          pairs: List[str] = typer.Option(..., "--pair", help="scan_x,scan_y:map_x,map_y [m]; two or more."),
          as_json: bool = typer.Option(False, "--json", help="Print the alignment as JSON.")) -> None:
    """Estimate the scan -> robot map transform from point pairs and store it in the bundle."""
    from .export import estimate_alignment, parse_pair
    from .maps import load_bundle, update_scene_json

    load_bundle(mapdir)  # a real bundle, or a clear error
    parsed = [parse_pair(p) for p in pairs]
    a = estimate_alignment([p[0] for p in parsed], [p[1] for p in parsed])
    update_scene_json(mapdir, alignment=a.to_dict())
    if as_json:
        _print_json(a.to_dict())
        return
    import math as _math

    out.print(f"alignment scan -> map: x {a.x_m:.3f} m, y {a.y_m:.3f} m, yaw {_math.degrees(a.yaw_rad):.2f} deg "
              f"({a.yaw_rad:.5f} rad); RMS residual {a.residual_m:.3f} m over {a.pairs} pairs")
    out.print(f"stored in {mapdir}/scene.json; `panav export nav2` uses it")


# --------------------------------------------------------------------------- entry point


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if issubclass(category, PanavWarning):
        err.print(f"[yellow]warning:[/] {escape(str(message))}", markup=True, highlight=False)
    else:
        err.print(f"warning: {category.__name__}: {message}", markup=False)


def main(argv: Optional[List[str]] = None) -> int:
    """Run the CLI; returns the exit status (see :class:`ExitStatus`)."""
    warnings.showwarning = _show_warning
    warnings.simplefilter("default")
    try:
        app(args=argv, prog_name="panav", standalone_mode=True)
        return ExitStatus.OK
    except SystemExit as e:  # typer's own exits: --help, usage errors (2), Ctrl-C (130)
        code = e.code
        if code == ExitStatus.INTERRUPTED:
            err.print("interrupted: nothing half-written was left behind")
        return code if isinstance(code, int) else (ExitStatus.OK if code is None else ExitStatus.ERROR)
    except KeyboardInterrupt:
        err.print("interrupted: nothing half-written was left behind")
        return ExitStatus.INTERRUPTED
    except PanavError as e:
        if _state["debug"]:
            err.print_exception()
        err.print(f"[red]error:[/] {escape(e.message)}" + (f"\n  hint: {escape(e.hint)}" if e.hint else ""),
                  markup=True, highlight=False)
        return e.exit_status
    except Exception as e:  # a bug: one line, the traceback with --debug
        if _state["debug"]:
            err.print_exception()
        err.print(f"[red]internal error:[/] {type(e).__name__}: {escape(str(e))} (run with --debug for the traceback)",
                  markup=True, highlight=False)
        return ExitStatus.ERROR

if __name__ == "__main__":
    raise SystemExit(main())
