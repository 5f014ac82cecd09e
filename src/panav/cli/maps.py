"""``panav synth`` and ``panav build``: buildings in, map bundles out."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from ..maps.metric import MapParams
from ..maps.segment import SegmentOptions
from ..pipeline.build import BuildOptions
from ..topology.graph import TopologyOptions
from ._common import FORCE_HELP, floats, print_json, progress_bar, say
from .inspect import summary
from ._params import names, with_params

app = typer.Typer(add_completion=False, rich_markup_mode=None)
M, S, T, B = MapParams, SegmentOptions, TopologyOptions, BuildOptions


@app.command()
def synth(out_dir: Path = typer.Argument(..., metavar="OUT", help="Folder to write the dataset into."),
          seed: int = typer.Option(0, "--seed", help="Random seed (same seed, same building)."),
          preset: str = typer.Option("small", "--preset", help="Room counts: small | area3 | area4 | area5a."),
          archetype: str = typer.Option(None, "--archetype",
                                        help="Floor plan: double-loaded | core | wings | ring (default: the preset's)."),
          spacing: float = typer.Option(0.04, "--spacing", help="Point spacing on surfaces [m]."),
          area: str = typer.Option("Area_1", "--area", help="Area folder name (Area_<x>)."),
          formats: str = typer.Option("s3dis", "--format", help="Comma list of s3dis, mat, ply (a scan + rooms.yaml), pcd (a lidar SLAM map + "
                                                       "its TUM trajectory, as FAST-LIO saves them), map (a robot's "
                                                       "2-D map.yaml + map.pgm, as slam_toolbox saves it), mesh (a "
                                                       "coloured OBJ mesh, as Matterport or a BIM export gives)."),
          force: bool = typer.Option(False, "--force", help=FORCE_HELP),
          as_json: bool = typer.Option(False, "--json", help="Print what was written as JSON.")) -> None:
    """Generate a synthetic building in the S3DIS on-disk layout (plus truth.json)."""
    from .._io import check_output_dir
    from ..synth import synthesize

    check_output_dir(out_dir, kind="synthetic dataset", force=force, what="OUT")
    t0 = time.perf_counter()
    written = synthesize(out_dir, preset=preset, archetype=archetype, seed=seed, spacing_m=spacing, area=area,
                         formats=names(formats, "--format"), force=force)
    written["seconds"] = round(time.perf_counter() - t0, 3)
    if as_json:
        print_json(written)
        return
    say(f"{preset} building ({written['archetype']}), seed {seed}: {written['rooms']} rooms, {written['points']:,} "
        f"points in {written['seconds']:.1f} s")
    for k in ("s3dis", "mat", "ply", "rooms_file", "pcd", "trajectory", "map", "mesh", "truth"):
        if k in written:
            say(f"  {k:<10} {written[k]}")


def _opt(default, flag: str, text: str):
    """An option declared with None (so the options record's default applies) whose help names that default."""
    return typer.Option(None, flag, help=f"{text} (default {default}).")


# (field of the options record, type, option): what build passes on to each record
MAP_PARAMS = [
    ("resolution", float, _opt(M.resolution, "--resolution", "Cell side [m]")),
    ("ceiling_cut_m", float, _opt(M.ceiling_cut_m, "--ceiling-cut", "Drop points above this height [m]")),
    ("obstacle_band_m", str, _opt("1.8,2.0", "--obstacle-band", "LOW,HIGH [m] band that blocks a cell")),
    ("furniture_band_m", str, typer.Option(None, "--furniture-band",
                                           help="LOW,HIGH [m]: also block furniture (e.g. 0.1,1.2).")),
    ("close_holes_m", float, _opt(M.close_holes_m, "--close-holes", "Radius of hole closing [m]")),
]
SEGMENT_PARAMS = [
    ("door_width_max_m", float, _opt(S.door_width_max_m, "--door-width-max",
                                     "--rooms auto: widest door [m]; wider openings join rooms")),
    ("hall_width_max_m", float, _opt(S.hall_width_max_m, "--hall-width-max", "--rooms auto: widest corridor [m]")),
    ("min_region_m2", float, _opt(S.min_region_m2, "--min-room-area",
                                  "--rooms auto: smaller regions join a neighbour [m2]")),
    ("resolution_m", float, _opt(S.resolution_m, "--seg-resolution",
                                 "--rooms auto: cell side of the segmentation [m] (--resolution when that is coarser)")),
]
TOPOLOGY_PARAMS = [
    ("rule", str, _opt(T.rule, "--topology-rule", "auto | clouds (the paper's, S3DIS) | free-space (own scans)")),
    ("door_gap_m", float, _opt(T.door_gap_m, "--door-gap", "Room-hallway clouds closer than this share a door [m]")),
    ("hall_gap_m", float, _opt(T.hall_gap_m, "--hall-gap", "Hallway clouds closer than this meet [m]")),
    ("min_passage_m", float, _opt(T.min_passage_m, "--min-passage",
                                  "free-space rule: shortest shared free boundary of a door [m]")),
]


@app.command()
@with_params(MAP_PARAMS, "maps")
@with_params(SEGMENT_PARAMS, "segment")
@with_params(TOPOLOGY_PARAMS, "topology_")
def build(ctx: typer.Context,
          source: Path = typer.Argument(..., help="S3DIS Area or room folder, pointcloud.mat, a scan (.ply .las .laz .pcd .e57), a mesh "
                               "(.obj .glb .gltf, .ply with faces) or a robot's map_server map (.yaml)."),
          output: Path = typer.Option(..., "-o", "--output", help="Map folder to write (MAPDIR)."),
          fmt: Optional[str] = _opt(B.fmt, "--format", "auto (by suffix) | s3dis | mat | ply | las | pcd | e57 | mesh | map"),
          rooms: Optional[str] = typer.Option(None, "--rooms",
                                              help="Room polygons (YAML/JSON) of a scan, or 'auto' to find them."),
          room_tolerance: Optional[float] = _opt(B.room_tolerance_m, "--room-tolerance",
                                                 "Scan points this close to a polygon join it [m]"),
          crs: Optional[str] = typer.Option(None, "--crs", help="The scan's coordinate system, EPSG:<code> "
                                                                 "(default: what a LAS header declares)."),
          room_field: Optional[str] = typer.Option(None, "--room-field",
                                                   help="A scan's per-point integer field holding each point's room "
                                                        "(default: room_id or room, and only without --rooms)."),
          topology: Optional[Path] = typer.Option(None, "--topology",
                                                  help="Use this room graph (JSON/YAML nodes + edges) instead."),
          storey: Optional[int] = typer.Option(None, "--storey", help="Which storey of a multi-storey scan to build "
                                                                      "(1 = the lowest, the default)."),
          no_level: bool = typer.Option(False, "--no-level", help="Do not level a tilted scan (nor flatten its "
                                                                  "local floor)."),
          strict_map: bool = typer.Option(False, "--strict-map", help="A robot's map.yaml read exactly as map_server "
                                                                        "reads it (map_saver's legacy 205 as free)."),
          up: Optional[str] = typer.Option(None, "--up", help="The scan's or mesh's up axis as stored: x | y | z "
                                                              "(default: found from its floors and ceilings)."),
          cloud: Optional[str] = _opt(B.cloud, "--cloud", "A scan's kind: auto (told from its spacing and floor "
                                      "coverage) | dense (a scanner's) | lidar-map (a FAST-LIO / LIO-SAM map)"),
          trajectory: Optional[Path] = typer.Option(None, "--trajectory", help="A lidar map's sensor path (TUM 't x y z "
                                                                              "qx qy qz qw' or KITTI poses): free space "
                                                                              "is carved along its rays."),
          robot_height: Optional[float] = typer.Option(None, "--robot-height",
                                                       help="The robot's height [m]: furniture up to it blocks the "
                                                            "routes' map (default 1.2 for a scan of your own; an "
                                                            "S3DIS area keeps the paper's band)."),
          no_cache: bool = typer.Option(False, "--no-cache", help="Do not use panav's cache of parsed files."),
          force: bool = typer.Option(False, "--force", help=FORCE_HELP),
          as_json: bool = typer.Option(False, "--json", help="Print scene.json instead of a summary."),
          maps: dict = None, segment: dict = None, topology_: dict = None) -> None:
    """Build the map bundle (maps.npz, scene.json, pictures) and the room graph of a point cloud or a robot map.

    With --rooms auto, panav finds the rooms and corridor segments itself and writes
    them to MAPDIR/rooms.yaml: correct names and types there, then build again with
    --rooms MAPDIR/rooms.yaml -o NEWDIR.

    A robot's own map (map_server map.yaml + .pgm/.png) is built on its own grid, cell
    for cell, with --rooms auto unless a rooms file is given: export nav2 writes its
    free, occupied and unknown cells back unchanged.
    """
    from .._io import check_output_dir
    from ..config import merge
    from ..pipeline.build import ROOMS_AUTO, build_bundle, write_bundle

    auto = rooms == ROOMS_AUTO
    check_output_dir(output, kind="map bundle", force=force,
                     sources=(source, None if auto or rooms is None else Path(rooms), topology, trajectory))
    maps = dict(maps, obstacle_band_m=floats(maps["obstacle_band_m"], 2, "--obstacle-band"),
                furniture_band_m=floats(maps["furniture_band_m"], 2, "--furniture-band"))
    opts = merge(BuildOptions(cache=not no_cache, topology_file=topology, room_field=room_field, crs=crs,
                              level=not no_level, storey=storey, up=up, strict_map=strict_map,
                              trajectory=trajectory, robot_height_m=robot_height), fmt=fmt, rooms=rooms, cloud=cloud,
                 room_tolerance_m=room_tolerance, maps=merge(MapParams(), **maps),
                 segment=merge(SegmentOptions(), **segment), topology=merge(TopologyOptions(), **topology_))
    t0 = time.perf_counter()
    from ..errors import RoomsNotFoundError

    try:
        with progress_bar(ctx) as prog:
            res = build_bundle(source, opts, progress=prog)
    except RoomsNotFoundError as exc:  # the pictures of what was looked at, in a folder the message names
        from ..pipeline.build import diagnostics_dir, write_diagnostics

        where = write_diagnostics(exc.maps, diagnostics_dir(output)) if exc.maps is not None else None
        if where is not None:
            exc.message = f"{exc.message}; the maps it looked at are in {where}/ (top_view.png, traversable.png)"
        raise
    t1 = time.perf_counter()
    write_bundle(res, output, force=force)
    t2 = time.perf_counter()
    if as_json:
        print_json(res.bundle.scene_dict())
        return
    summary(res.bundle.info(), output)
    if res.found is not None:
        regions, passages = res.found.segmentation.regions, res.found.segmentation.passages
        n_hall = sum(r.type == "hallway" for r in regions)
        say(f"  found     {len(regions) - n_hall} rooms and {n_hall} hallway segments, {len(passages)} passages; "
            f"outlines in {output / 'rooms.yaml'}")
        unsure = [r for r in regions if r.type_uncertain]
        if unsure:
            say(f"  unsure    {len(unsure)} type(s): " + "; ".join(f"{r.name} ({r.type_doubt})" for r in unsure[:4])
                + (f"; and {len(unsure) - 4} more" if len(unsure) > 4 else "") + " (marked in rooms.yaml)")
        say(f"            check rooms.png, correct names and types in rooms.yaml (or `panav label {output}`), "
            f"then: panav build {source} --rooms {output / 'rooms.yaml'} -o NEWDIR")
    tm = res.timings_s
    what = "map cells" if res.input_kind == "map" else "points"
    say(f"read {res.n_points:,} {what} in {tm['read_s']:.2f} s, {'rooms found, ' if res.found else ''}maps and "
        f"topology in {tm['rooms_s'] + tm['maps_s']:.2f} s, wrote {output} in {t2 - t1:.2f} s; {t2 - t0:.2f} s in all")
