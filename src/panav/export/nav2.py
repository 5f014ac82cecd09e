"""Export to ROS 2 / Nav2: map, waypoints, path, room polygons, route graph, privacy mask.

* ``map.pgm`` + ``map.yaml`` (map_server, ``mode: trinary``): traversable cells 254 (free),
  observed but blocked cells 0 (occupied), unobserved 205 (unknown). With
  ``free_thresh: 0.196`` map_server reads 205 as unknown (occ = 50/255 = 0.196078 >
  0.196); the older 0.25 would make unknown space drivable.
* ``waypoints.yaml`` / ``.json``: ``frame_id: map`` and ``poses`` (position, orientation
  with the yaw along the path) of the selected route, thinned to ``spacing_m`` but always
  keeping the portals (where the path enters the next room) and the goal.
* ``path.json``: the full path as a nav_msgs/Path-like list of stamped poses.
* ``rooms.geojson``: room polygons and the route (map-frame metres).
* ``route_graph.geojson``: the room graph in the Nav2 Route Server's GeoJSON form:
  ``Point`` nodes (room centres, portals) with ``id`` and ``frame: map``; directed
  ``MultiLineString`` edges with ``id``, ``startid``, ``endid``, ``cost`` (metres, optionally
  times 1 + the mean exposure along the edge) and float ``metadata``; node ids from 0, edge
  ids from 10000.
* ``privacy_mask.pgm`` + ``.yaml`` (``mode: scale``) and ``privacy_filter_params.yaml``: a
  costmap filter mask for the Keepout Filter used as weighted preferred lanes: the
  planner's exposure layer (:func:`panav.planning.exposure_layer`, the rule's room weights
  for the plan's instruction, its start and goal rooms left out), capped at 1 and scaled to
  ``privacy_max_cost``, so the robot's own planner keeps to discreet corridors when it
  replans. Pixel = round(255 * (1 - v / 100)) for a cost v in 0-100.

An :class:`~panav.export.frames.Alignment` (scan -> robot map) is applied to every output,
after a georeferenced scan's shift to a local origin (scene.json ``frame_offset_m``) is
undone: outputs are in the scan's own coordinates unless an alignment says otherwise.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from PIL import Image
from scipy import ndimage

from .._io import atomic_dir, to_json
from ..errors import InputError
from ..maps.bundle import MapBundle
from ..maps.grid import Grid
from ..planning import Plan, exposure_range_default
from ..selection.privacy import rule_exposure
from .frames import Alignment

FREE_PIXEL = 254  #: map.pgm value of a free cell
OCCUPIED_PIXEL = 0  #: map.pgm value of an occupied cell
UNKNOWN_PIXEL = 205  #: map.pgm value of an unknown cell
OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196
NODE_ID_START, EDGE_ID_START = 0, 10000
spacing_default = 1.0  # [m] between waypoints
#: GeoJSON's (2008) ``crs`` member for map-frame metres. A local frame has no EPSG code; a projected CRS in metres
#: (Web Mercator, as the Nav2 Route Server's sample graphs use) keeps GIS tools from reading metres as degrees.
MAP_FRAME_CRS = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::3857"}}
privacy_max_cost_default = 60  # mask cost (0-100) at an office door; < 100 keeps it non-lethal
#: [m] the mask's exposure range: wider than the planner's (panav.planning.exposure_range_default, 2 m, chosen to rank
#: candidates as P_risk does), because the mask's job is to steer the robot's own planner (benchmarks/bench_mask.py:
#: NavFn's cost model reaches 0.32 of A*'s P_risk on double-loaded floors at 3 m, 0.49 at 2 m)
mask_range_default = 3.0


def occupancy_image(maps) -> np.ndarray:
    """uint8 (H, W) trinary map image: 254 free, 0 occupied, 205 unknown."""
    img = np.full(maps.traversable.shape, UNKNOWN_PIXEL, np.uint8)
    img[~np.isnan(maps.height)] = OCCUPIED_PIXEL
    img[maps.traversable] = FREE_PIXEL
    return img


def decode_trinary(img: np.ndarray, *, occupied_thresh: float = OCCUPIED_THRESH, free_thresh: float = FREE_THRESH,
                   negate: int = 0) -> np.ndarray:
    """What map_server makes of a trinary image: int8 100 occupied, 0 free, -1 unknown (inclusive thresholds)."""
    p = img.astype(np.float64)
    occ = p / 255.0 if negate else (255.0 - p) / 255.0
    out = np.full(img.shape, -1, np.int8)
    out[occ >= occupied_thresh] = 100
    out[occ <= free_thresh] = 0
    return out


def decode_scale(img: np.ndarray) -> np.ndarray:
    """Cost 0-100 per pixel of a ``mode: scale`` mask with free 0.0 / occupied 1.0 thresholds."""
    return np.clip(np.round((255.0 - img.astype(np.float64)) / 255.0 * 100.0), 0, 100).astype(np.int8)


def resample(grid: Grid, arrays: dict[str, np.ndarray], fill: dict[str, object],
             align: Alignment) -> tuple[Grid, dict[str, np.ndarray]]:
    """The arrays on a grid in the map frame (nearest cell); a pure shift keeps them as they are."""
    if align.yaw_rad == 0:
        return Grid(grid.resolution, (grid.origin_m[0] + align.x_m, grid.origin_m[1] + align.y_m), grid.shape), arrays
    x0, x1, y0, y1 = grid.extent_m
    corners = align.apply(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    res = grid.resolution
    shape = (int(math.ceil((hi[1] - lo[1]) / res)), int(math.ceil((hi[0] - lo[0]) / res)))
    out_grid = Grid(res, (float(lo[0]), float(lo[1])), shape)
    return out_grid, resample_onto(grid, arrays, fill, align, out_grid)


def resample_onto(grid: Grid, arrays: dict[str, np.ndarray], fill: dict[str, object], align: Alignment,
                  target: Grid, target_yaw_rad: float = 0.0) -> dict[str, np.ndarray]:
    """The arrays (on ``grid``, the scan's frame) on the grid ``target`` of the map frame (the robot map's own, after
    ``align --to``; nearest cell): each target cell's centre, turned by the target's origin yaw [rad] about its
    origin, taken back through ``align``."""
    rr, cc = np.indices(target.shape)
    wx, wy = target.cell_to_world(rr.ravel(), cc.ravel())
    if target_yaw_rad:
        ox, oy = target.origin_m
        c, s = math.cos(target_yaw_rad), math.sin(target_yaw_rad)
        wx, wy = ox + c * (wx - ox) - s * (wy - oy), oy + s * (wx - ox) + c * (wy - oy)
    src = align.inverse(np.column_stack([wx, wy]))
    sr, sc = grid.world_to_cell(src[:, 0], src[:, 1])
    ok = grid.contains(sr, sc)
    out = {}
    for name, a in arrays.items():
        flat = np.full(target.shape[0] * target.shape[1], fill[name], dtype=a.dtype)
        flat[ok] = a[sr[ok], sc[ok]]
        out[name] = flat.reshape(target.shape)
    return out


def _quat(yaw: float) -> dict:
    return {"x": 0.0, "y": 0.0, "z": round(math.sin(yaw / 2), 9), "w": round(math.cos(yaw / 2), 9)}


def _pose(x: float, y: float, yaw: float) -> dict:
    return {"position": {"x": round(float(x), 4), "y": round(float(y), 4), "z": 0.0}, "orientation": _quat(yaw)}


def thin_path(cells: np.ndarray, room_id: np.ndarray, xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """Indices of the waypoints along a path: every portal (the first cell in the next room),
    the goal, and between them points evenly spaced at most ``spacing_m`` [m] of arc length
    apart; the start is left out (the robot is there)."""
    if spacing_m <= 0:
        raise InputError(f"--spacing must be > 0 m, got {spacing_m}")
    n = len(cells)
    if n < 2:
        return np.array([n - 1]) if n else np.empty(0, int)
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    rooms = room_id[cells[:, 0], cells[:, 1]]
    portals = np.flatnonzero(rooms[1:] != rooms[:-1]) + 1
    # between consecutive fixed points (start, portals, goal): evenly spaced, never more than spacing_m apart
    fixed = np.unique(np.concatenate([[0], portals, [n - 1]]))
    targets = [np.linspace(s[a], s[b], int(np.ceil((s[b] - s[a]) / spacing_m - 1e-9)) + 1)[1:-1]
               for a, b in zip(fixed[:-1], fixed[1:])]
    regular = np.searchsorted(s, np.concatenate(targets)) if targets else np.empty(0, int)
    keep = np.unique(np.concatenate([regular, fixed]))
    return keep[keep > 0]


def _yaws(xy: np.ndarray, idx: np.ndarray, start_xy: np.ndarray) -> np.ndarray:
    prev = np.vstack([start_xy[None], xy[idx[:-1]]])
    d = xy[idx] - prev
    yaw = np.arctan2(d[:, 1], d[:, 0])
    if len(idx) >= 2:  # face along the path: towards the next waypoint, the last keeps its heading
        nxt = xy[idx[1:]] - xy[idx[:-1]]
        yaw[:-1] = np.arctan2(nxt[:, 1], nxt[:, 0])
    return yaw


def room_polygons(maps, *, tol_m: float | None = None) -> list[tuple[str, str, np.ndarray]]:
    """(name, type, outline (K, 2) [m] scan frame) per room, traced on the room map (contourpy)."""
    import contourpy

    from .._geometry import simplify

    grid = maps.grid
    out = []
    tol = tol_m if tol_m is not None else grid.resolution
    objs = ndimage.find_objects(maps.room_id + 1, max_label=len(maps.rooms))
    for r, sl in zip(maps.rooms, objs):  # loop over rooms, each on its bounding box
        if sl is None:
            continue
        r0, c0 = sl[0].start - 1, sl[1].start - 1
        sub = np.zeros((sl[0].stop - sl[0].start + 2, sl[1].stop - sl[1].start + 2))
        sub[1:-1, 1:-1] = maps.room_id[sl] == r.id
        lines = contourpy.contour_generator(z=sub).lines(0.5)
        if not lines:
            continue
        ring = max(lines, key=len)  # the outer outline (holes and specks dropped)
        rows, cols = ring[:, 1] + r0, ring[:, 0] + c0
        x, y = grid.cell_to_world(rows, cols)
        poly = simplify(np.column_stack([x, y]), tol)
        if len(poly) >= 4:
            out.append((r.name, r.type, poly))
    return out


def privacy_exposure(bundle: MapBundle, *, instruction: str = "", exclude: tuple[str, ...] = (),
                     range_m: float = exposure_range_default) -> np.ndarray:
    """The planner's exposure layer (float32 (H, W)) with the rule's room weights for ``instruction``.

    The same layer ``privacy`` and ``privacy-path`` use (:func:`panav.planning.exposure_layer`):
    the mask and the weighted route graph show the robot's planner what panav's planner avoids.
    """
    return rule_exposure(bundle.maps, instruction, exclude=exclude, range_m=range_m)


@dataclass(frozen=True)
class ExportOptions:
    spacing_m: float = spacing_default
    privacy_weighted_costs: bool = False
    privacy_max_cost: int = privacy_max_cost_default
    exposure_range_m: float = mask_range_default
    with_map: bool = False  # after align --to: also write the scan's map on the robot map's grid (map.pgm)


def _check_plan(plan: Plan, grid: Grid) -> np.ndarray:
    if plan.selected is None:
        raise InputError("the plan has no selected candidate", hint="plan with --selector")
    cells = plan.candidate(plan.selected).path.cells.astype(np.int64)
    if not plan.grid.same_as(grid):
        raise InputError("the plan was made on another map (its grid differs from the bundle's)",
                         hint="plan again with `panav plan` on this MAPDIR")
    if len(cells) == 0 or not grid.contains(cells[:, 0], cells[:, 1]).all():
        raise InputError("the plan's waypoints lie off the map")
    return cells


def _yaml(obj, header: str = "") -> str:
    return header + yaml.safe_dump(obj, sort_keys=False, default_flow_style=None)


def export_nav2(bundle: MapBundle, outdir: str | os.PathLike, *, plan: Plan | None = None,
                alignment: Alignment | None = None, opts: ExportOptions = ExportOptions(), force: bool = False) -> dict:
    """Write the Nav2 files (see the module docstring) into ``outdir``, atomically as a folder (``force``: it may
    replace another kind of panav output).

    Returns the paths written, by name.
    """
    maps = bundle.maps
    aligned = alignment is not None or bool(bundle.alignment)  # then the robot map's frame, not the scan's
    align = (alignment or Alignment.from_dict(bundle.alignment)).after_shift((bundle.frame_offset_m or (0.0, 0.0))[:2])
    if not 0 < opts.privacy_max_cost <= 100:
        raise InputError(f"--privacy-max-cost must be in (0, 100], got {opts.privacy_max_cost}")
    cells = _check_plan(plan, maps.grid) if plan is not None else None
    if cells is not None and opts.spacing_m <= 0:
        raise InputError(f"--spacing must be > 0 m, got {opts.spacing_m}")
    exposure = privacy_exposure(bundle, instruction=plan.instruction if plan is not None else "",
                                exclude=(plan.start, plan.goal) if plan is not None else (),
                                range_m=opts.exposure_range_m)
    cost = np.round(np.minimum(exposure, 1.0) * opts.privacy_max_cost).astype(np.uint8)
    mask_img = np.round(255.0 * (1.0 - cost / 100.0)).astype(np.uint8)
    layers = {"map": occupancy_image(maps), "mask": mask_img}
    im = bundle.input_map
    native = im is not None and alignment is None and (not bundle.alignment or
                                                       bundle.alignment.get("from") == "map_server origin yaw")
    robot_map = (bundle.alignment or {}).get("robot_map") if alignment is None and not native else None
    write_map = True
    if native:  # a robot's own map: written back on its grid, cell for cell, with its origin pose
        grid_m, arrs = maps.grid, layers
        yaw = float(im["origin"][2]) if len(im.get("origin", ())) > 2 else 0.0
    elif robot_map:  # aligned to the robot's map (align --to): on its grid, resolution and frame
        from ..ingest.gridmap import load_map
        from ..maps.occupancy import grid_of

        if not Path(robot_map).is_file():
            raise InputError(f"the robot map this bundle was aligned to is gone: {robot_map}",
                             hint="align again with `panav align MAPDIR --to ROBOT.yaml`, or give --align x,y,yaw")
        rgm = load_map(robot_map)
        grid_m = grid_of(rgm)
        yaw = float(rgm.origin[2])
        arrs = resample_onto(maps.grid, layers, {"map": UNKNOWN_PIXEL, "mask": 255}, align, grid_m, yaw)
        write_map = opts.with_map  # Nav2 localises on the robot's own map: keep it; the mask fits it cell for cell
    else:
        grid_m, arrs = resample(maps.grid, layers, {"map": UNKNOWN_PIXEL, "mask": 255}, align)
        yaw = 0.0
    written = {}
    outdir = Path(outdir)
    with atomic_dir(outdir, kind="Nav2 export", force=force) as tmp:
        origin = [round(grid_m.origin_m[0], 6), round(grid_m.origin_m[1], 6), round(yaw, 9)]
        if write_map:
            Image.fromarray(arrs["map"], mode="L").save(tmp / "map.pgm", format="PPM")
            (tmp / "map.yaml").write_text(_yaml({"image": "map.pgm", "mode": "trinary",
                                                 "resolution": grid_m.resolution, "origin": origin, "negate": 0,
                                                 "occupied_thresh": OCCUPIED_THRESH, "free_thresh": FREE_THRESH},
                                                "# panav: Nav2 map_server map\n"))
        Image.fromarray(arrs["mask"], mode="L").save(tmp / "privacy_mask.pgm", format="PPM")
        (tmp / "privacy_mask.yaml").write_text(_yaml(
            {"image": "privacy_mask.pgm", "mode": "scale", "resolution": grid_m.resolution, "origin": origin,
             "negate": 0, "occupied_thresh": 1.0, "free_thresh": 0.0},
            "# panav: privacy costmap-filter mask (Keepout Filter, weighted preferred lanes); "
            "pixel = round(255 * (1 - cost / 100))\n"))
        (tmp / "privacy_filter_params.yaml").write_text(_filter_params())
        (tmp / "route_graph.geojson").write_text(to_json(route_graph(bundle, align, exposure=exposure if opts.privacy_weighted_costs else None,
                                                                         aligned=aligned),
                                                         indent=1))
        polys = [(n, t, align.apply(p)) for n, t, p in room_polygons(maps)]
        route_xy = None
        if cells is not None:
            x, y = maps.grid.cell_to_world(cells[:, 0], cells[:, 1])
            route_xy = align.apply(np.column_stack([x, y]))
            idx = thin_path(cells, maps.room_id, route_xy, opts.spacing_m)
            yaws = _yaws(route_xy, idx, route_xy[0])
            wp = {"frame_id": "map", "spacing_m": opts.spacing_m,
                  "poses": [_pose(route_xy[i, 0], route_xy[i, 1], yw) for i, yw in zip(idx, yaws)]}
            (tmp / "waypoints.yaml").write_text(_yaml(wp, "# panav: waypoints of the selected route "
                                                         "(start excluded; portals and goal always kept)\n"))
            (tmp / "waypoints.json").write_text(to_json(wp))
            step = np.diff(route_xy, axis=0)
            step = np.vstack([step, step[-1:]]) if len(step) else np.zeros((1, 2))
            all_yaw = np.arctan2(step[:, 1], step[:, 0])  # heading along the path at each cell
            stamp = {"sec": 0, "nanosec": 0}
            path = {"header": {"frame_id": "map", "stamp": stamp},
                    "poses": [{"header": {"frame_id": "map", "stamp": stamp}, "pose": _pose(px, py, yw)}
                              for (px, py), yw in zip(route_xy.tolist(), all_yaw.tolist())]}
            (tmp / "path.json").write_text(to_json(path, indent=None))
        (tmp / "rooms.geojson").write_text(to_json(rooms_geojson(polys, route_xy, plan, bundle, aligned=aligned), indent=1))
    for name in ("map.pgm", "map.yaml", "privacy_mask.pgm", "privacy_mask.yaml", "privacy_filter_params.yaml",
                 "route_graph.geojson", "rooms.geojson", "waypoints.yaml", "waypoints.json", "path.json"):
        if (outdir / name).exists():
            written[name] = str(outdir / name)
    return written


def _filter_params() -> str:
    params = {
        "privacy_mask_server": {"ros__parameters": {"use_sim_time": False, "frame_id": "map",
                                                    "topic_name": "/privacy_filter_mask",
                                                    "yaml_filename": "privacy_mask.yaml"}},
        "costmap_filter_info_server": {"ros__parameters": {"use_sim_time": False, "type": 0,
                                                           "filter_info_topic": "/costmap_filter_info",
                                                           "mask_topic": "/privacy_filter_mask",
                                                           "base": 0.0, "multiplier": 1.0}},
    }
    head = ("# panav: costmap filter servers for the privacy mask (run nav2_map_server's map_server as\n"
            "# privacy_mask_server and costmap_filter_info_server with these parameters; give yaml_filename as an\n"
            "# absolute path). Then enable the filter in the global (and local) costmap:\n"
            "#   global_costmap:\n#     global_costmap:\n#       ros__parameters:\n"
            "#         filters: [\"keepout_filter\"]\n#         keepout_filter:\n"
            "#           plugin: \"nav2_costmap_2d::KeepoutFilter\"\n#           enabled: True\n"
            "#           filter_info_topic: \"/costmap_filter_info\"\n")
    return _yaml(params, head)


def route_graph(bundle: MapBundle, align: Alignment, *, exposure: np.ndarray | None = None,
                aligned: bool = False) -> dict:
    """The room graph as a Nav2 Route Server GeoJSON FeatureCollection (map frame).

    With ``exposure`` (the exposure layer, float32 (H, W)), an edge costs its length x
    (1 + the mean exposure along it); else its length [m].
    """
    rooms = {r.name: r for r in bundle.rooms}
    feats, node_of = [], {}
    nid = NODE_ID_START

    def node(key, xy, kind, name):
        nonlocal nid
        x, y = align.apply(np.asarray(xy, float))[0]
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [round(float(x), 4),
                                                                                      round(float(y), 4)]},
                      "properties": {"id": nid, "frame": "map", "metadata": {"kind": kind, "name": name}}})
        node_of[key] = (nid, (float(x), float(y)))
        nid += 1

    for r in bundle.rooms:
        node(("room", r.name), r.center_m, "room", r.name)
    eid = EDGE_ID_START
    edges = []
    for e in bundle.edges:
        a, b = e.a, e.b
        if a not in rooms or b not in rooms:
            continue
        if e.portal_m is not None:
            node(("portal", a, b), e.portal_m, "door" if e.kind == "door" else "junction", f"{a}|{b}")
            legs = [(("room", a), ("portal", a, b), a), (("portal", a, b), ("room", b), b)]
        else:
            legs = [(("room", a), ("room", b), None)]
        for u, v, room in legs:
            for s, t in ((u, v), (v, u)):  # both directions
                edges.append((s, t, room))
    grid = bundle.maps.grid
    for s, t, room in edges:
        (si, sxy), (ti, txy) = node_of[s], node_of[t]
        length = max(float(math.dist(sxy, txy)), 1e-3)
        mean_e = 0.0
        if exposure is not None:  # sampled along the leg in the scan frame, where the layer lives
            a_xy, b_xy = align.inverse(np.asarray([sxy, txy], float))
            f = np.linspace(0.0, 1.0, max(2, int(length / grid.resolution / 4)))[:, None]
            pts = a_xy[None] * (1 - f) + b_xy[None] * f
            r, c = grid.world_to_cell(pts[:, 0], pts[:, 1])
            ok = grid.contains(r, c)
            mean_e = float(exposure[r[ok], c[ok]].mean()) if ok.any() else 0.0
        cost = length * (1.0 + mean_e)
        feats.append({"type": "Feature",
                      "geometry": {"type": "MultiLineString", "coordinates": [[list(map(lambda v: round(v, 4), sxy)),
                                                                               list(map(lambda v: round(v, 4), txy))]]},
                      "properties": {"id": eid, "startid": si, "endid": ti, "cost": round(cost, 4),
                                     "overridable": True,
                                     "metadata": {"length_m": round(length, 4),
                                                  "privacy_exposure": round(mean_e, 4)}}})
        eid += 1
    return _collection("graph", feats, bundle, aligned=aligned)


def crs_member(bundle: MapBundle | None, *, aligned: bool = False) -> dict | None:
    """GeoJSON's ``crs`` member for the coordinates an export writes, only where it is right: in a robot map's
    (or a local scan's) frame, metres labelled as Web Mercator as the Route Server's samples do; in a
    georeferenced scan's frame, the scan's own CRS when known (a LAS header, ``--crs``), else no member
    rather than a wrong one."""
    if bundle is None or aligned or not (bundle.frame_offset_m or bundle.crs):
        return MAP_FRAME_CRS
    if bundle.crs:
        return {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::" + bundle.crs.split(":", 1)[1]}}
    return None


def _collection(name: str, feats: list, bundle: MapBundle | None, *, aligned: bool = False) -> dict:
    d = {"type": "FeatureCollection", "name": name}
    crs = crs_member(bundle, aligned=aligned)
    if crs is not None:
        d["crs"] = crs
    d["features"] = feats
    return d


def rooms_geojson(polys, route_xy, plan, bundle: MapBundle | None = None, *, aligned: bool = False) -> dict:
    feats = []
    for name, rtype, poly in polys:
        ring = np.vstack([poly, poly[:1]]).round(4).tolist()
        feats.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]},
                      "properties": {"name": name, "type": rtype}})
    if route_xy is not None:
        sel = plan.candidate(plan.selected)
        feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": route_xy.round(4).tolist()},
                      "properties": {"route": list(sel.rooms), "candidate": sel.id, "kind": sel.kind,
                                     "selector": plan.selector, "length_m": round(sel.path.length_m, 3)}})
    return _collection("rooms", feats, bundle, aligned=aligned)
