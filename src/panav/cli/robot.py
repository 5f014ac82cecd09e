"""``panav export nav2``, ``panav align`` and ``panav cache``: to the robot, and panav's cache."""
from __future__ import annotations

import math
from pathlib import Path
from typing import List, Optional

import typer

from ..export.nav2 import ExportOptions as X
from ..errors import InputError
from ._common import FORCE_HELP, print_json, say

app = typer.Typer(add_completion=False, rich_markup_mode=None)
export_app = typer.Typer(help="Export a map and a plan for a robot.", no_args_is_help=True, rich_markup_mode=None)
cache_app = typer.Typer(help="panav's cache of parsed point clouds and VLM answers.", no_args_is_help=True,
                        rich_markup_mode=None)
app.add_typer(export_app, name="export")
app.add_typer(cache_app, name="cache")


@export_app.command("nav2")
def export_nav2(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
                output: Path = typer.Option(..., "-o", "--output", help="Folder for the Nav2 files."),
                plan: Optional[Path] = typer.Option(None, "--plan", help="plan.json (or its folder) of the route."),
                align: Optional[str] = typer.Option(None, "--align", help="x,y,yaw [m, m, rad] scan -> robot map "
                                                                          "(default: the one `panav align` stored)."),
                spacing: Optional[float] = typer.Option(None, "--spacing", help=f"Waypoint spacing [m] (default {X.spacing_m})."),
                privacy_costs: bool = typer.Option(False, "--privacy-weighted-costs",
                                                   help="Route graph edge costs weighted by privacy exposure."),
                privacy_max_cost: Optional[int] = typer.Option(None, "--privacy-max-cost",
                                                               help="Mask cost (0-100) at exposure 1 (an office door; "
                                                                    f"default {X.privacy_max_cost})."),
                exposure_range: Optional[float] = typer.Option(None, "--exposure-range",
                                                               help="Walking distance [m] at which an occupied room's "
                                                                    f"exposure falls to 0 (default {X.exposure_range_m})."),
                with_map: bool = typer.Option(False, "--with-map", help="After `align --to`: also write map.pgm, the "
                                                                        "scan's map on the robot map's grid (Nav2 "
                                                                        "keeps localising on the robot's own map)."),
                force: bool = typer.Option(False, "--force", help=FORCE_HELP),
                as_json: bool = typer.Option(False, "--json", help="Print the files written as JSON.")) -> None:
    """Nav2 map (map.pgm/yaml), waypoints, path, rooms and route graph (GeoJSON), privacy mask."""
    from .._io import check_output_dir
    from ..config import merge
    from ..export import Alignment, ExportOptions, export_nav2 as run_export
    from ..maps.bundle import load_bundle
    from ..planning import load_plan

    check_output_dir(output, kind="Nav2 export", force=force, sources=(mapdir, plan))
    bundle = load_bundle(mapdir)
    written = run_export(bundle, output, plan=load_plan(plan) if plan is not None else None,
                         alignment=Alignment.parse(align) if align else None,
                         opts=merge(ExportOptions(privacy_weighted_costs=privacy_costs, with_map=with_map),
                                    spacing_m=spacing,
                                    privacy_max_cost=privacy_max_cost, exposure_range_m=exposure_range), force=force)
    if as_json:
        print_json(written)
        return
    for name, path in written.items():
        say(f"  {name:<28} {path}")
    robot = (bundle.alignment or {}).get("robot_map")
    if robot and align is None and "map.pgm" not in written:
        say(f"no map.pgm: keep the robot's own map ({robot}) for map_server and localisation; the privacy mask, "
            "route graph and waypoints are on its grid and in its frame (--with-map writes the scan's map too)")
    if plan is None:
        say("no --plan given: wrote the map, room graph and privacy mask only (no waypoints)")


@app.command()
def align(mapdir: Path = typer.Argument(..., help="A map folder written by `panav build`."),
          to: Optional[Path] = typer.Option(None, "--to", help="The robot's map_server map (map.yaml): find the "
                                                               "transform by itself."),
          pairs: Optional[List[str]] = typer.Option(None, "--pair", help="scan_x,scan_y:map_x,map_y [m]; two or "
                                                                         "more (one with --to)."),
          near: Optional[str] = typer.Option(None, "--near", help="With --to: a rough guess x,y,yaw [m, m, rad] of "
                                                                  "the transform to search around."),
          strict_map: bool = typer.Option(False, "--strict-map", help="With --to: read the robot's map exactly as "
                                                                        "map_server does (map_saver's legacy 205 as "
                                                                        "free)."),
          as_json: bool = typer.Option(False, "--json", help="Print the alignment as JSON.")) -> None:
    """Tie the scan's frame to the robot map's: from point pairs, or found by itself with --to.

    With --to, the scan's walls are matched to the robot map's occupied cells over every yaw
    and shift (correlative search, then ICP), and MAPDIR/alignment.png shows the result. When
    two poses fit nearly as well (a symmetric floor) or little overlaps, nothing is stored and
    the message names both: give one --pair or a rough --near.
    """
    from ..export import estimate_alignment, parse_pair
    from ..maps.bundle import load_bundle, update_scene_json

    bundle = load_bundle(mapdir)  # a real bundle, or a clear error
    parsed = [parse_pair(p) for p in pairs or ()]
    if to is None:
        if not parsed:
            raise InputError("give --to ROBOT_MAP.yaml, or two or more --pair scan_x,scan_y:map_x,map_y")
        a = estimate_alignment([p[0] for p in parsed], [p[1] for p in parsed])
        update_scene_json(mapdir, alignment=a.to_dict())
        if as_json:
            print_json(a.to_dict())
            return
        say(f"alignment scan -> map: x {a.x_m:.3f} m, y {a.y_m:.3f} m, yaw {math.degrees(a.yaw_rad):.2f} deg "
            f"({a.yaw_rad:.5f} rad); RMS residual {a.residual_m:.3f} m over {a.pairs} pairs")
        say(f"stored in {mapdir}/scene.json; `panav export nav2` uses it")
        return
    _align_to(bundle, mapdir, to, parsed, near, as_json, strict_map)


def _align_to(bundle, mapdir: Path, to: Path, parsed, near, as_json: bool, strict_map: bool = False) -> None:
    from .. import render
    from .._io import add_to_manifest, check_can_write, write_bytes_atomic
    from ..export.frames import Alignment
    from ..export.register import register_to_map, scan_points, to_robot_image
    from ..ingest.gridmap import load_map
    from ..maps.bundle import update_scene_json

    check_can_write(mapdir, ["alignment.png"], what="align --to")  # before the search
    guess = None
    if near is not None:
        g = Alignment.parse(near, option="--near")
        guess = (g.x_m, g.y_m, g.yaw_rad)
    robot = load_map(to, strict=strict_map)
    if len(parsed) > 1:
        raise InputError("with --to, give at most one --pair (it ties one scan point to its place on the map)")
    reg = register_to_map(bundle, robot, near=guess, pair=parsed[0] if parsed else None)
    check_can_write(mapdir, ["alignment.png"], what="align --to")  # again: one may have appeared meanwhile
    d = {**reg.to_dict(), "robot_map": str(to)}
    update_scene_json(mapdir, alignment=d)
    walls = scan_points(bundle.maps)[0]
    a = reg.alignment
    title = (f"scan -> {to.name}: x {a.x_m:.2f} m, y {a.y_m:.2f} m, yaw {math.degrees(a.yaw_rad):.1f} deg; "
             f"overlap {reg.overlap:.0%}, RMS {reg.residual_m * 100:.1f} cm, confidence {reg.confidence:.2f}")
    png = render.encode(render.alignment_image(robot, to_robot_image(a, bundle, robot, walls), title=title))
    write_bytes_atomic(Path(mapdir) / "alignment.png", png)
    add_to_manifest(mapdir, ["alignment.png"])
    if as_json:
        print_json(d)
        return
    say(f"alignment scan -> {to}: x {a.x_m:.3f} m, y {a.y_m:.3f} m, yaw {math.degrees(a.yaw_rad):.2f} deg "
        f"({a.yaw_rad:.5f} rad) in {reg.seconds:.1f} s")
    say(f"  overlap {reg.overlap:.0%} of the scan's free space on the robot's; walls RMS {reg.residual_m * 100:.1f} cm "
        f"({reg.inlier_share:.0%} within 20 cm); confidence {reg.confidence:.2f}")
    say(f"  look at {mapdir}/alignment.png; stored in {mapdir}/scene.json: `panav export nav2` uses it")


@cache_app.command("info")
def cache_info(as_json: bool = typer.Option(False, "--json", help="Print as JSON.")) -> None:
    """Where the cache is, what it holds and its size cap (PANAV_CACHE_MAX)."""
    from .._io import cache_stats

    info = cache_stats()
    if as_json:
        print_json(info)
        return
    say(f"cache {info['folder']}: {info['bytes'] / 1e6:.1f} MB of {info['max_bytes'] / 1e6:.0f} MB "
        "(PANAV_CACHE_MAX); least recently used files go first")
    for k, v in info["kinds"].items():
        say(f"  {k:<6} {v['files']:>6} files  {v['bytes'] / 1e6:10.1f} MB")


@cache_app.command("clear")
def cache_clear(kind: str = typer.Option("all", "--kind", help="all | s3dis | vlm")) -> None:
    """Delete the cache's files (only panav's own cache folders)."""
    from .._io import clear_cache

    n, b = clear_cache(kind)
    say(f"removed {n} cache file(s), {b / 1e6:.1f} MB")
