"""Stages 1-3 in one call: a point cloud to a map bundle with its room graph (``panav build``).

``build_bundle(source, options)`` reads the source (:mod:`panav.ingest`), finds the rooms
when asked (``rooms="auto"``: :func:`panav.maps.auto_rooms`), builds the metric maps
(:mod:`panav.maps`) and the room graph (:mod:`panav.topology`: the paper's point-cloud rule
beside the maps, or the free-space rule on them); :func:`write_bundle` writes the folder.
Everything the CLI's ``build`` does, without printing.
"""
from __future__ import annotations

import os
import re
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..errors import InputError, PanavWarning, check_number
from ..maps.bundle import MapBundle, save_bundle
from ..maps.metric import MapParams
from ..maps.segment import SegmentOptions
from ..topology.graph import TopologyOptions

ROOMS_AUTO = "auto"  #: ``rooms=`` value that asks panav to find the rooms

_ROOMS_HEADER = """panav: rooms and hallway segments found by `panav build {source} --rooms auto`
(polygons in metres, in the scan's frame). Correct names and types (office, conferenceRoom, WC,
storage, ... ; 'room' is a room of unknown use), or run `panav label MAPDIR`; then rebuild with
`panav build {source} --rooms THIS_FILE -o NEWDIR`."""


@dataclass(frozen=True)
class BuildOptions:
    """Everything ``panav build`` can be told (each concern's options in its own record).

    Attributes
    ----------
    fmt : str
        ``auto`` (by suffix) or a format of :data:`panav.ingest.FORMATS`.
    rooms : str, path or None
        A room polygon file (YAML/JSON) of a scan, ``"auto"`` to find the rooms, or None
        (the rooms the source has: S3DIS folders, a per-point room field).
    room_tolerance_m : float
        Scan points this close [m] to a polygon join it.
    maps : MapParams
        Cell side [m] and height bands [m] of the metric maps.
    segment : SegmentOptions
        ``rooms="auto"``'s options; its default cell follows a coarser ``maps`` cell (:meth:`resolved`).
    topology : TopologyOptions
        How the room graph is found.
    topology_file : path or None
        A hand-made room graph (JSON/YAML nodes and edges) used instead.
    cache : bool
        Use panav's cache of parsed point clouds.
    room_field : str or None
        A scan's per-point integer field holding each point's room (see :func:`panav.ingest.load_scan`).
    crs : str or None
        The scan's coordinate reference system, ``EPSG:<code>`` (default: what a LAS header declares);
        the GeoJSON exports of a georeferenced scan carry it.
    level : bool
        Level a scan whose floor is tilted and flatten its local floor (:func:`panav.maps.level.level_scene`);
        S3DIS and 2D-3D-S areas are levelled already and never turned.
    storey : int or None
        Which storey of a multi-storey scan to build (1 = the lowest, the default).
    glass : bool
        Keep a scan's glass partitions as walls (:mod:`panav.maps.glass`).
    strict_map : bool
        Read a robot's map exactly as map_server does, map_saver's legacy grey included
        (:func:`panav.ingest.gridmap.load_map`).
    up : {'x', 'y', 'z'} or None
        The scan's or mesh's up axis, as the file stores it (``--up``); None: found
        (:func:`panav.maps.level.orient_scene`, :mod:`panav.ingest.mesh`).
    cloud : {'auto', 'dense', 'lidar-map'}
        What kind of cloud a scan is (``--cloud``): 'auto' tells it from its spacing and floor coverage
        (:func:`panav.maps.lidar.cloud_kind`); a 'lidar-map' (a FAST-LIO / LIO-SAM map) is built with the
        lidar free-space model (:mod:`panav.maps.lidar`) and, unless a resolution other than the default is
        given, on :data:`panav.maps.lidar.lidar_resolution_m` cells.
    trajectory : path or None
        The lidar's path (``--trajectory``: a TUM or KITTI pose file, :mod:`panav.ingest.trajectory`), in
        the scan's frame: free space is carved along its rays.
    robot_height_m : float or None
        The robot's height [m] (``--robot-height``): furniture from :data:`furniture_low_m` up to it blocks the
        traversability map the routes are planned on. A scan of your own gets it by default
        (:data:`robot_height_default`); an S3DIS or 2D-3D-S area keeps the paper's band unless it is given. The
        rooms are still found on the floor under the paper's band, so that a desk cuts no room in two.
    """

    fmt: str = "auto"
    rooms: str | os.PathLike | None = None
    room_tolerance_m: float = 0.25
    maps: MapParams = field(default_factory=MapParams)
    segment: SegmentOptions = field(default_factory=SegmentOptions)
    topology: TopologyOptions = field(default_factory=TopologyOptions)
    topology_file: str | os.PathLike | None = None
    cache: bool = True
    room_field: str | None = None
    crs: str | None = None
    level: bool = True
    storey: int | None = None
    glass: bool = True
    up: str | None = None
    strict_map: bool = False
    cloud: str = "auto"
    trajectory: str | os.PathLike | None = None
    robot_height_m: float | None = None

    @property
    def auto_rooms(self) -> bool:
        return self.rooms is not None and str(self.rooms) == ROOMS_AUTO

    def resolved(self) -> "BuildOptions":
        """These options with the segmentation's cell following a coarser map cell: ``--resolution 0.1`` alone
        segments on 0.1 m cells, not the default 0.05 m that no map finer than it can give. A segmentation cell
        given finer than ``--resolution`` is still refused by :meth:`validate`, unless it is the default itself
        (which is followed: the library cannot tell it from no value)."""
        from dataclasses import replace

        from ..maps.segment import resolution_default as seg_default

        if self.segment.resolution_m == seg_default and self.maps.resolution > seg_default:
            return replace(self, segment=replace(self.segment, resolution_m=self.maps.resolution))
        return self

    def validate(self) -> None:
        """InputError naming the first option out of range (before any point is read)."""
        from ..ingest import FORMATS

        if self.fmt not in FORMATS:
            raise InputError(f"unknown format '{self.fmt}'", hint=f"one of {', '.join(FORMATS)}")
        self.maps.validate()
        self.topology.validate()
        check_number("--room-tolerance", self.room_tolerance_m, lo=0.0, hi=10.0, unit="m")
        if self.crs is not None and not re.fullmatch(r"EPSG:\d{4,6}", self.crs):
            raise InputError(f"--crs must be EPSG:<code> (e.g. EPSG:32633), got {self.crs[:40]!r}")
        if self.auto_rooms:
            self.segment.validate(map_resolution=self.maps.resolution)
        if self.storey is not None and not (isinstance(self.storey, int) and 1 <= self.storey <= 100):
            raise InputError(f"--storey must be a storey number from 1 (the lowest), got {self.storey!r}")
        if self.rooms is not None and not self.auto_rooms and not Path(self.rooms).exists():
            import difflib

            near_auto = difflib.SequenceMatcher(None, str(self.rooms).lower(), ROOMS_AUTO).ratio() >= 0.6
            raise InputError(f"no such rooms file: {self.rooms}",
                             hint="did you mean --rooms auto (find the rooms)?" if near_auto else
                             "give a rooms file (YAML/JSON: rooms: [{name, type, polygon}]) or --rooms auto")
        if self.robot_height_m is not None:
            check_number("--robot-height", self.robot_height_m, lo=0.3, hi=3.0, unit="m")
        if self.cloud not in CLOUD_KINDS:
            raise InputError(f"--cloud must be one of {', '.join(CLOUD_KINDS)}, got {str(self.cloud)[:30]!r}")
        if self.trajectory is not None and not Path(self.trajectory).is_file():
            raise InputError(f"no such trajectory file: {self.trajectory}",
                             hint="give the lidar's poses as a TUM (t x y z qx qy qz qw) or KITTI file")
        if self.up is not None and self.up not in ("x", "y", "z"):
            raise InputError(f"--up must be x, y or z, got {str(self.up)[:20]!r}")

    def map_kwargs(self) -> dict:
        """The keywords of :func:`panav.maps.build_maps`."""
        p = self.maps
        return {"resolution": p.resolution, "ceiling_cut_m": p.ceiling_cut_m, "obstacle_band_m": p.obstacle_band_m,
                "furniture_band_m": p.furniture_band_m, "close_holes_m": p.close_holes_m, "free_model": p.free_model}


@dataclass(frozen=True)
class BuildResult:
    """What :func:`build_bundle` made: the bundle, the further text files of its folder (``rooms.yaml``
    by name), the rooms found (:class:`~panav.maps.AutoRooms`, with ``rooms="auto"``), the number of
    points read (a 2-D map: its observed cells), the time of each step [s] (``read_s``, ``rooms_s``,
    ``maps_s``) and what the input was (``input_kind``: 'cloud' or 'map')."""

    bundle: MapBundle
    files: dict[str, str]
    found: object | None
    n_points: int
    timings_s: dict[str, float]
    input_kind: str = "cloud"


def build_bundle(source: str | os.PathLike, options: BuildOptions | None = None, *,
                 progress: Callable[[str, int, int], None] | None = None) -> BuildResult:
    """Read ``source`` and build its maps and room graph.

    Parameters
    ----------
    source : path-like
        An S3DIS Area or room folder, a 2D-3D-S ``pointcloud.mat``, a ``.ply``, ``.las`` or ``.laz``.
    options : BuildOptions, optional
    progress : callable, optional, keyword-only
        ``progress(stage, done, total)``, called as the work goes on.

    Returns
    -------
    BuildResult

    Raises
    ------
    InputError
        A bad option, a missing or malformed source, rooms or topology file.
    """
    from ..ingest import load_scene
    from ..maps import auto_rooms, build_maps
    from ..topology import apply_given_topology, build_topology, load_topology, topology_from_maps

    opts = (options or BuildOptions()).resolved()
    opts.validate()
    from ..ingest import detect_format

    if (opts.fmt == "auto" and Path(source).is_file() and detect_format(source) == "map") or opts.fmt == "map":
        return _build_from_map(source, opts, progress=progress)
    rooms_text = None
    if opts.rooms is not None and not opts.auto_rooms and Path(opts.rooms).is_file():
        rooms_text = Path(opts.rooms).read_text(errors="replace")
    t0 = time.perf_counter()
    scene = load_scene(source, fmt=opts.fmt, rooms=ROOMS_AUTO if opts.auto_rooms else opts.rooms, cache=opts.cache,
                       progress=progress, tolerance_m=opts.room_tolerance_m, room_field=opts.room_field,
                       spacing_m=opts.maps.resolution / 2, up=opts.up)
    n_points = scene.n_points
    crs = opts.crs or scene.meta.get("crs")
    scan_meta = dict(scene.meta)
    dropped = 0
    own_scan = scene.source.split(":", 1)[0] not in ("s3dis", "mat")
    map_kw = opts.map_kwargs()
    if own_scan:  # a user's scan: level it, find its storeys, tell a lidar map from a dense scan
        from ..maps.lidar import points_per_voxel, voxel_filtered_per_voxel

        ppv = points_per_voxel(scene.all_points())
        slam = opts.cloud == "lidar-map" or (opts.cloud == "auto" and ppv < voxel_filtered_per_voxel)
        # a SLAM map is gravity-aligned (its IMU): its walls outweigh its sparse floor, so it is never turned
        scene, scan_meta, dropped = prepare_scan(scene, level=opts.level, storey=opts.storey,
                                                    orient=opts.up is None and not slam)
        opts, map_kw, scan_meta = _cloud_model(scene, opts, map_kw, scan_meta, ppv)
    elif opts.cloud == "lidar-map" or opts.trajectory is not None:
        raise InputError("--cloud lidar-map and --trajectory are for a scan of your own (PLY, LAS, PCD, E57), "
                         f"not a {scene.source.split(':', 1)[0]} area")
    t1 = time.perf_counter()
    found = None
    if opts.auto_rooms:
        found = auto_rooms(scene, map_options=map_kw, segment_options=opts.segment.kwargs(),
                           tolerance_m=opts.room_tolerance_m, progress=progress, glass=opts.glass and own_scan)
        scene = found.scene
    t2 = time.perf_counter()
    _check_kept(n_points, scene, dropped)
    height = opts.robot_height_m if opts.robot_height_m is not None else (robot_height_default if own_scan else None)
    if height is not None and map_kw.get("free_model") != "lidar" and opts.maps.furniture_band_m is None:
        # the routes' map: furniture up to the robot's height blocks it (the rooms were found without it)
        map_kw = dict(map_kw, furniture_band_m=(furniture_low_m, float(height)))
        scan_meta["robot_height_m"] = float(height)
    rule = "given" if opts.topology_file is not None else opts.topology.rule_for(scene.source,
                                                                                 auto_rooms=opts.auto_rooms)
    t = opts.topology
    with ThreadPoolExecutor(1) as pool:  # the cloud rule needs only the scene: built beside the maps
        topo_f = None
        if opts.topology_file is not None:
            topo_f = pool.submit(lambda: apply_given_topology(scene.room_names(), load_topology(opts.topology_file)))
        elif rule == "clouds":
            topo_f = pool.submit(build_topology, scene, door_gap_m=t.door_gap_m, hall_gap_m=t.hall_gap_m)
        if found is not None and found.first_pass.lidar is not None:  # the routes' map: the rooms' own free space
            map_kw = dict(map_kw, free_space=(found.first_pass.lidar, found.first_pass.grid))
        maps = build_maps(scene, progress=progress, **map_kw)
        if own_scan and opts.glass and map_kw.get("free_model") != "lidar":  # glass partitions: walls seen above door height only, kept as walls
            from dataclasses import replace

            from ..maps.glass import band_map, close_glass, find_glass_walls, sill_band_m, warn_glass
            from ..maps.segment import overhead_map

            if found is not None and found.glass is not None and found.first_pass.grid.same_as(maps.grid):
                gw = found.glass  # the segmentation's pass found them on this very grid: not searched again
            else:
                gw = find_glass_walls(overhead_map(scene, maps.grid, maps.floor_z), maps.traversable, grid=maps.grid,
                                      sill=band_map(scene, maps.grid, maps.floor_z, sill_band_m))
            maps = replace(maps, traversable=close_glass(maps.traversable, gw, warn=False))
            if gw.segments:
                warn_glass(gw.segments)
                scan_meta["glass_walls_m"] = [list(map(list, sg)) for sg in gw.segments]
        if scan_meta.get("colour") in ("none", "intensity"):  # no colour: the top view shows heights (and intensity)
            from dataclasses import replace

            from ..maps.metric import shade_heights

            relief = shade_heights(maps.height, ceiling_cut_m=maps.params.ceiling_cut_m,
                                   resolution=maps.grid.resolution)
            if scan_meta["colour"] == "intensity":  # intensity, tinted and lit by the heights
                relief = (maps.top_view.astype(np.float32) * intensity_share
                          + relief.astype(np.float32) * (1 - intensity_share)).astype(np.uint8)
            maps = replace(maps, top_view=relief)
        topo = topo_f.result() if topo_f is not None else topology_from_maps(maps, min_passage_m=t.min_passage_m)
    t3 = time.perf_counter()
    files: dict[str, str] = {}
    segmentation = None
    if found is not None:
        from ..ingest.scan import format_rooms_file
        from ..maps.segment import segmentation_dict

        segmentation = segmentation_dict(found.segmentation, opts.segment.kwargs())
        warn_if_no_corridor(found.segmentation, source)
        files["rooms.yaml"] = format_rooms_file(found.polygons, header=_ROOMS_HEADER.format(source=source),
                                                comments=type_doubts(found.segmentation))
    elif rooms_text is not None:
        files["rooms.yaml"] = rooms_text
    offset = tuple(round(float(v), 3) for v in scene.offset_m) if any(scene.offset_m) else None
    scan = {k: scan_meta[k] for k in ("colour", "kind", "cloud", "no_return_points", "orientation", "level", "storeys",
                                      "glass_walls_m", "robot_height_m")
            if k in scan_meta}
    bundle = MapBundle(maps, source=scene.source, edges=tuple(topo.edges), topology_rule=rule,
                       frame_offset_m=offset, segmentation=segmentation, crs=crs, scan=scan or None)
    return BuildResult(bundle, files, found, n_points, {"read_s": t1 - t0, "rooms_s": t2 - t1, "maps_s": t3 - t2})


CLOUD_KINDS = ("auto", "dense", "lidar-map")
robot_height_default = 1.2  # [m] a scan of your own: furniture up to this height blocks the routes' map
furniture_low_m = 0.1  # [m] above the floor: from here up to the robot's height, furniture blocks


def type_doubts(seg) -> dict[str, str]:
    """The rooms.yaml comments of the regions whose type is uncertain (name -> ``type uncertain: why; check``)."""
    return {r.name: f"type uncertain ({r.type_confidence:.2f}): {r.type_doubt}; check it"
            for r in seg.regions if r.type_uncertain}


def _cloud_model(scene, opts: BuildOptions, map_kw: dict, meta: dict, ppv: float):
    """The free-space model a scan needs: (options, build_maps keywords, scan record with ``cloud``).

    'auto' asks :func:`panav.maps.lidar.cloud_kind`; a lidar map gets the lidar model, the lidar grid
    (unless the user chose a resolution) and the trajectory's positions, moved into the map frame.
    """
    from dataclasses import replace

    from ..maps.lidar import cloud_kind, lidar_resolution_m
    from ..maps.metric import estimate_floor_z, resolution_default

    found = cloud_kind(scene.all_points(), estimate_floor_z(scene), ppv=ppv)
    kind = found.kind if opts.cloud == "auto" else opts.cloud
    meta = dict(meta, cloud=found.to_dict() | {"kind": kind, "model": "lidar" if kind == "lidar-map" else "floor",
                                               "told": "found" if opts.cloud == "auto" else "given"})
    if kind != "lidar-map":
        if opts.trajectory is not None:
            raise InputError(f"--trajectory is for a lidar SLAM map; this scan is a dense cloud (points "
                             f"{found.spacing_m * 100:.1f} cm apart, floor returns on {found.floor_coverage:.0%} of "
                             "the floor)", hint="add --cloud lidar-map to treat it as one")
        return opts, map_kw, meta
    map_kw = dict(map_kw, free_model="lidar")
    if opts.maps.resolution == resolution_default:  # the scanner's 2 cm cells: a lidar map's points are 10+ cm apart
        map_kw["resolution"] = lidar_resolution_m
        opts = replace(opts, maps=replace(opts.maps, resolution=lidar_resolution_m))
    opts = replace(opts, maps=replace(opts.maps, free_model="lidar"))
    if opts.trajectory is not None:
        from ..ingest.trajectory import read_trajectory

        poses = read_trajectory(opts.trajectory)
        if "orientation" in meta:
            raise InputError("the scan was turned to put its floor down, and its trajectory would need the same turn",
                             hint="build with --up z (or the file's up axis) to keep the file's frame")
        map_kw["poses_xy"] = poses[:, :2] - np.asarray(scene.offset_m[:2], np.float64)
        meta["cloud"]["trajectory_poses"] = int(len(poses))
    meta["cloud"]["resolution_m"] = map_kw["resolution"]
    return opts, map_kw, meta


intensity_share = 0.55  # of a colourless scan's top view: the rest is the height relief (furniture, walls)
kept_warn_share = 0.6  # a build that keeps less of the points read than this says why


corridor_check_rooms = 4  # --rooms auto finding this many regions and no hallway among them warns


class NoCorridorWarning(PanavWarning):
    """``--rooms auto`` found rooms but no corridor: the floor's routes cannot run through hallways."""


def warn_if_no_corridor(segmentation, source) -> None:
    """:class:`NoCorridorWarning` when ``--rooms auto`` found :data:`corridor_check_rooms` regions or more and none
    is a hallway."""
    regions = segmentation.regions
    if len(regions) >= corridor_check_rooms and not any(r.type == "hallway" for r in regions):
        import warnings

        warnings.warn(NoCorridorWarning(
            f"{Path(str(source)).name}: no corridor found among {len(regions)} regions (none typed hallway): routes "
            f"through hallways will not exist, and a corridor may have been cut into rooms or joined to one; check "
            f"rooms.png and give the corridors type hallway in rooms.yaml"), stacklevel=3)


class PointsLeftOutWarning(PanavWarning):
    """Most of the points read are not in the maps: the reasons, in one line."""


def prepare_scan(scene, *, level: bool = True, storey: int | None = None, orient: bool = True):
    """A user's scan levelled (``level``) and cut to one storey: (scene, scan record, points left out).

    The record (scene.json's ``scan``) says where the colours came from, the tilt found and
    removed, and the storeys found with the one built.

    Warns
    -----
    StoreysWarning
        More than one storey: each floor's height and the ``--storey`` option that picks one.
    """
    import warnings

    from ..maps.level import StoreysWarning, TiltWarning, find_storeys, keep_storey, level_scene, orient_scene

    meta = dict(scene.meta)
    if level and orient:  # (not when the user named the up axis)
        scene, ori = orient_scene(scene)
        if ori.turned_deg > 0:
            meta["orientation"] = ori.to_dict()
            warnings.warn(TiltWarning(
                f"the scan was {ori.how}: turned {ori.turned_deg:.0f} deg so that its floor is down (its floors and "
                f"ceilings {ori.shares[0]:.0%} of the planar surface, the walls {ori.shares[1]:.0%} and "
                f"{ori.shares[2]:.0%}); the maps are in the turned frame: check top_view.png, or build with "
                "--no-level to keep the file's frame"), stacklevel=3)
    if level:
        scene, lv = level_scene(scene)
        meta["level"] = lv.to_dict()
    st = find_storeys(scene)
    k = (storey or 1) - 1
    dropped = 0
    if len(st.floors_z) > 1 or storey is not None:
        scene, dropped = keep_storey(scene, st, k)
        meta["storeys"] = {"floors_z": list(st.floors_z), "ceilings_z": list(st.ceilings_z), "built": k}
    if len(st.floors_z) > 1:
        floors = ", ".join(f"{i + 1} at {z:+.2f} m" for i, z in enumerate(st.floors_z))
        warnings.warn(StoreysWarning(
            f"the scan holds {len(st.floors_z)} storeys (floors: {floors}); built storey {k + 1} only "
            f"({dropped:,} points of the others left out); --storey N builds another"), stacklevel=3)
    return scene, meta, dropped


def _check_kept(n_read: int, scene, dropped: int) -> None:
    """Warn in one line when the maps keep under :data:`kept_warn_share` of the points read, and why."""
    import warnings

    kept = scene.n_points
    if not n_read or kept >= kept_warn_share * n_read or kept + dropped >= kept_warn_share * n_read:
        return  # (points of other storeys: the storeys warning said so)
    why = []
    if dropped:
        why.append(f"{dropped:,} on other storeys (--storey)")
    if scene.unassigned_points:
        why.append(f"{scene.unassigned_points:,} in no room")
    rest = n_read - kept - dropped - scene.unassigned_points
    if rest > 0:
        why.append(f"{rest:,} for other reasons (outliers, malformed)")
    warnings.warn(PointsLeftOutWarning(f"only {kept / n_read:.0%} of the {n_read:,} points read are in the maps: "
                                       + "; ".join(why)), stacklevel=3)


max_map_cells = 25_000_000  # a robot map's cells: a 250 m x 250 m floor at 5 cm (finding its rooms takes minutes)
bytes_per_map_cell = 150  # [bytes] a robot map's build per cell: its layers, the segmentation, the topology (measured:
# 1.05 GB at the peak for 7.2 M cells, 0.3 GB of it the interpreter)


def _build_from_map(source, opts: BuildOptions, *, progress=None) -> BuildResult:
    """A robot's 2-D map (map_server YAML) to a bundle on its own grid; rooms found unless a rooms file is given."""
    import warnings

    from ..ingest.gridmap import load_map
    from ..ingest.scan import format_rooms_file, load_rooms_file
    from ..maps.occupancy import MapYawWarning, maps_from_grid_map
    from ..maps.segment import segmentation_dict
    from ..topology import apply_given_topology, load_topology, topology_from_maps

    from .._limits import require_memory

    t0 = time.perf_counter()
    gm = load_map(source, strict=opts.strict_map, max_pixels=max_map_cells,
                  too_big_hint="crop the map to the building (map_saver writes the whole explored area), or save it "
                               "coarser")
    h, w = gm.values.shape
    require_memory(h * w * bytes_per_map_cell, what=f"building a {w:,} x {h:,} map",
                   hint="crop the map to the building (map_saver writes the whole explored area)")
    auto = opts.rooms is None or opts.auto_rooms
    polys = None if auto else load_rooms_file(opts.rooms)
    t1 = time.perf_counter()
    if progress:
        progress("segment rooms", 0, 1)
    seg_opts = opts.segment.kwargs()
    made = maps_from_grid_map(gm, rooms=ROOMS_AUTO if auto else polys, segment_options=seg_opts, params=opts.maps,
                              tolerance_m=opts.room_tolerance_m)
    if progress:
        progress("segment rooms", 1, 1)
    t2 = time.perf_counter()
    maps = made.maps
    if opts.topology_file is not None:
        rule, topo = "given", apply_given_topology([r.name for r in maps.rooms], load_topology(opts.topology_file))
    else:
        rule, topo = "free-space", topology_from_maps(maps, min_passage_m=opts.topology.min_passage_m)
    t3 = time.perf_counter()
    files = {}
    segmentation = None
    if made.segmentation is not None:
        seg_opts["resolution_m"] = max(seg_opts["resolution_m"], maps.grid.resolution)
        segmentation = segmentation_dict(made.segmentation, seg_opts)
        warn_if_no_corridor(made.segmentation, source)
        files["rooms.yaml"] = format_rooms_file(made.polygons, header=_ROOMS_HEADER.format(source=source),
                                                comments=type_doubts(made.segmentation))
    else:
        files["rooms.yaml"] = Path(opts.rooms).read_text(errors="replace")
    alignment = None
    yaw = float(gm.origin[2])
    if yaw:  # map_server's origin pose: the image's grid turned by yaw about its lower-left corner
        import math

        ox, oy = gm.origin[:2]
        c, s = math.cos(yaw), math.sin(yaw)  # map = R(yaw) (p - o) + o, as panav.export.frames.Alignment stores it
        alignment = {"x_m": round(ox - (c * ox - s * oy), 6), "y_m": round(oy - (s * ox + c * oy), 6),
                     "yaw_rad": round(yaw, 9), "residual_m": None, "pairs": 0, "from": "map_server origin yaw"}
        warnings.warn(MapYawWarning(f"{Path(source).name}: the map's origin has a yaw of {yaw:g} rad; panav works on "
                                    "the image's grid and the exports turn routes and rooms by it"), stacklevel=2)
    bundle = MapBundle(maps, source=f"map:{source}", edges=tuple(topo.edges), topology_rule=rule,
                       segmentation=segmentation, crs=opts.crs, input_map=gm.to_dict(), alignment=alignment,
                       scan={"colour": "map", "kind": "map"})
    n_cells = int(gm.free.sum() + gm.occupied.sum())
    return BuildResult(bundle, files, made if made.segmentation is not None else None, n_cells,
                       {"read_s": t1 - t0, "rooms_s": t2 - t1, "maps_s": t3 - t2}, input_kind="map")


DIAGNOSTICS_KIND = "diagnostics"


def diagnostics_dir(mapdir: str | os.PathLike) -> Path:
    """Where a failed build of ``mapdir`` leaves its pictures: a folder of panav's own state
    (``$PANAV_CACHE_DIR/diagnostics/NAME-<hash of the output's path>``), never beside the output, so that a failed
    run leaves nothing where the user's files are; the next failure of the same output replaces it."""
    import hashlib

    from .._io import cache_dir

    p = Path(mapdir).absolute()
    return cache_dir("diagnostics") / f"{p.name}-{hashlib.sha256(str(p).encode()).hexdigest()[:10]}"


def write_diagnostics(maps, folder: str | os.PathLike) -> Path | None:
    """Write the pictures of the maps a failed ``--rooms auto`` looked at (``top_view.png``, ``traversable.png``
    and, for a lidar map, ``free_space.png``) as the folder ``folder``, whole and atomically; None when ``folder``
    holds something other than an earlier run's diagnostics (a user's folder is never touched)."""
    from .. import render
    from .._io import atomic_dir, panav_kind

    folder = Path(folder)
    if folder.exists() and panav_kind(folder) != DIAGNOSTICS_KIND:
        return None
    with atomic_dir(folder, kind=DIAGNOSTICS_KIND, force=True) as tmp:
        render.save_png(render.top_view_image(maps), tmp / "top_view.png")
        render.save_png(render.traversable_image(maps), tmp / "traversable.png")
        if getattr(maps, "lidar", None) is not None:
            render.save_png(render.lidar_free_space_image(maps.lidar), tmp / "free_space.png")
    return folder


def write_bundle(result: BuildResult | MapBundle, mapdir: str | os.PathLike, *, force: bool = False) -> Path:
    """Write a built bundle (and its further files) as the folder ``mapdir``, whole and atomically (``force``: it
    may replace another kind of panav output)."""
    if isinstance(result, MapBundle):
        return save_bundle(result, mapdir, force=force)
    return save_bundle(result.bundle, mapdir, files=result.files, force=force)
