"""``report.html``: one self-contained page to look at a plan or an evaluation in a browser.

Everything the page needs is inside the file: the map layers as data URIs, the routes,
rooms and votes as JSON, the viewer's script and styles inline (``panav/data/report.html``).
It opens from ``file://``, keeps working after the folder is moved or zipped, and loads
nothing from the network. The viewer pans (drag) and zooms (wheel), shows a scale bar and
the map-frame coordinates [m] under the pointer with the room there, and switches layers
(top view, rooms, traversability, exposure or risk field) and every candidate on and off.

Library code: builds the page from a plan's or an evaluation's records and the map
bundles; it never prints.
"""
from __future__ import annotations

import base64
import html
import io
import os
from importlib import resources
from pathlib import Path

import numpy as np
from PIL import Image

from . import render
from ._io import to_json, write_text_atomic
from .errors import InputError
from .maps.bundle import load_bundle
from .records import PlanFile, Results, read_plan_file, read_results
from .selection.privacy import rule_exposure

layer_max_px = 1600  # [px] long side of each map layer in the page
room_grid_max = 512  # [cells] long side of the room-lookup grid behind the hover text
path_tolerance_m = 0.05  # [m] routes are drawn from their simplified polylines


def _encode_layer(img: np.ndarray, fmt: str) -> bytes:
    pil = render.fit(img, layer_max_px)
    buf = io.BytesIO()
    if fmt == "png":
        pil.save(buf, format="PNG", compress_level=render.PNG_LEVEL)
    else:
        pil.convert("RGB").save(buf, format="JPEG", quality=82)
    return buf.getvalue()


def _uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64," + base64.b64encode(data).decode()


def _data_uri(img: np.ndarray, fmt: str) -> str:
    return _uri(_encode_layer(img, fmt), "image/png" if fmt == "png" else "image/jpeg")


def field_png(values: np.ndarray, mask: np.ndarray) -> bytes:
    """A field (values in [0, 1]; float (H, W)) as a page layer: inferno colours, transparent outside ``mask``."""
    return _encode_layer(_field_image(values, mask, "inferno"), "png")


def _indexed_layer(index: np.ndarray, colours: np.ndarray, alpha: np.ndarray) -> str:
    """A page layer of few colours as a palette PNG's data URI: ``index`` (uint8 (H, W)) into ``colours``
    (uint8 (n, 3), n <= 256) with each colour's ``alpha`` (n,). Exact colours, scaled by nearest cell (a room's
    edge is not blended into its neighbour's), and about 4x faster to write than the RGBA picture."""
    pil = Image.fromarray(np.ascontiguousarray(index, np.uint8)).convert("P")  # grey k is index k
    long = max(pil.size)
    if long > layer_max_px:
        k = layer_max_px / long
        pil = pil.resize((max(1, round(pil.size[0] * k)), max(1, round(pil.size[1] * k))), Image.Resampling.NEAREST)
    pil.putpalette(np.asarray(colours, np.uint8).ravel().tolist())
    buf = io.BytesIO()
    pil.save(buf, format="PNG", compress_level=render.PNG_LEVEL, transparency=bytes(int(a) for a in alpha))
    return _uri(buf.getvalue(), "image/png")


def _rgba(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    return np.dstack([rgb, alpha.astype(np.uint8)])


def _field_image(values: np.ndarray, mask: np.ndarray, cmap: str) -> np.ndarray:
    """A colour-mapped field (values in [0, 1]) with transparency outside ``mask``."""
    return _rgba(render.colour_mapped(values, cmap), np.where(mask, 200, 0))


def robot_map_layer(maps, alignment: dict | None, *, frame_offset_m=None) -> np.ndarray | None:
    """The robot map's occupied cells drawn on the bundle's grid (RGBA uint8 (H, W, 4)), through the alignment
    ``panav align --to`` stored; None without one, or when its robot map can no longer be read."""
    if not alignment or not alignment.get("robot_map"):
        return None
    from .errors import PanavError
    from .ingest.gridmap import load_map

    try:
        robot = load_map(alignment["robot_map"])
    except (PanavError, OSError):
        return None
    r, c = np.nonzero(robot.occupied)
    H, _ = robot.values.shape
    ox, oy, ryaw = robot.origin
    px, py = (c + 0.5) * robot.resolution, (H - 1 - r + 0.5) * robot.resolution
    cr, sr = np.cos(ryaw), np.sin(ryaw)
    wx, wy = ox + cr * px - sr * py, oy + sr * px + cr * py  # the robot map's world frame (its origin pose)
    yaw, tx, ty = float(alignment["yaw_rad"]), float(alignment["x_m"]), float(alignment["y_m"])
    ca, sa = np.cos(yaw), np.sin(yaw)
    dx, dy = wx - tx, wy - ty  # map = R scan + t, so scan = R^T (map - t)
    off = (frame_offset_m or (0.0, 0.0))[:2]
    sx, sy = ca * dx + sa * dy - off[0], -sa * dx + ca * dy - off[1]
    row, col = maps.grid.world_to_cell(sx, sy)
    ok = maps.grid.contains(row, col)
    img = np.zeros((*maps.grid.shape, 4), np.uint8)
    img[row[ok], col[ok]] = (200, 30, 30, 230)
    return img


def area_data(maps, *, frame_offset_m=None, alignment: dict | None = None, segmentation: dict | None = None) -> dict:
    """The map part of a page: extent [m], image layers, rooms and the room-lookup grid.

    ``segmentation``: scene.json's record of ``--rooms auto``; a room whose type it holds uncertain says so
    (``type_doubt``) where the pointer names the room.

    ``frame_offset_m``: a georeferenced scan's shift (scene.json); the pointer then also
    reads in the scan's own coordinates. ``alignment``: scene.json's record; after ``panav align
    --to``, the robot map's walls are a layer (:func:`robot_map_layer`).
    """
    g = maps.grid
    H, W = g.shape
    x0, y0 = g.origin_m
    extent = [x0, y0, x0 + W * g.resolution, y0 + H * g.resolution]
    pal = render.room_palette(len(maps.rooms))
    has = maps.room_id >= 0
    if len(maps.rooms) < 256:  # index 0: no room (transparent), room k: k + 1
        rooms_src = _indexed_layer(np.where(has, maps.room_id + 1, 0).astype(np.uint8),
                                   np.vstack([np.zeros((1, 3), np.uint8), pal]), [0] + [150] * len(maps.rooms))
    else:
        rooms_rgb = np.zeros((H, W, 3), np.uint8)
        rooms_rgb[has] = pal[maps.room_id[has]]
        rooms_src = _data_uri(_rgba(rooms_rgb, np.where(has, 150, 0)), "png")
    trav_src = _indexed_layer(maps.traversable.astype(np.uint8), np.array([[40, 40, 40], [255, 255, 255]], np.uint8),
                              [170, 170])
    layers = [{"id": "top", "name": "top view", "src": _data_uri(render.top_view_image(maps), "jpeg"), "on": True},
              {"id": "rooms", "name": "rooms", "src": rooms_src, "on": False},
              {"id": "trav", "name": "traversability", "src": trav_src, "on": False}]
    robot = robot_map_layer(maps, alignment, frame_offset_m=frame_offset_m)
    if robot is not None:
        layers.append({"id": "robot", "name": "robot map (aligned)", "src": _data_uri(robot, "png"), "on": False})
    step = max(1, int(np.ceil(max(H, W) / room_grid_max)))
    grid = maps.room_id[::step, ::step].astype(np.int16)
    doubts = {d["name"]: d["type_doubt"] for d in (segmentation or {}).get("regions", []) if d.get("type_doubt")}
    off = [float(v) for v in (frame_offset_m or (0.0, 0.0))[:2]]
    return {"extent": [round(v, 4) for v in extent], "resolution": g.resolution,
            "frame_offset": off if any(off) else None,
            "layers": layers,
            "rooms": [{"id": r.id, "name": r.name, "type": r.type, "center": [round(r.center_m[0], 3),
                                                                             round(r.center_m[1], 3)]}
                      | ({"type_doubt": doubts[r.name]} if r.name in doubts else {})
                      for r in maps.rooms],
            "room_grid": {"rows": int(grid.shape[0]), "cols": int(grid.shape[1]), "cell_m": step * g.resolution,
                          "data": base64.b64encode(grid.tobytes()).decode()}}


def _xy(points) -> list:
    return [[round(float(x), 3), round(float(y), 3)] for x, y in points]


def polyline_exposure(E: np.ndarray, grid, waypoints_m) -> float | None:
    """The exposure integral [exposure x m] along a polyline (waypoints [m], map frame), sampled every cell."""
    pts = np.asarray(waypoints_m, np.float64).reshape(-1, 2)
    if len(pts) < 2:
        return None
    seg = np.diff(pts, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    n = np.maximum(1, np.ceil(seg_len / grid.resolution).astype(np.int64))
    idx = np.repeat(np.arange(len(seg)), n)
    t = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + 0.5) / np.repeat(n, n)
    xy = pts[idx] + seg[idx] * t[:, None]
    r, c = grid.world_to_cell(xy[:, 0], xy[:, 1])
    ok = grid.contains(r, c)
    v = np.zeros(len(xy))
    v[ok] = E[r[ok], c[ok]]
    return float((v * np.repeat(seg_len / n, n)).sum())


def episode_data(plan: PlanFile, *, area: str, title: str, pareto_png: bytes | None = None,
                 field: tuple[str, bytes] | None = None, exposure: dict | None = None) -> dict:
    """The route part of a page from a plan.json's record (with ``p_risk`` per candidate when evaluated).

    ``exposure``: candidate id -> its exposure integral (the privacy rule's layer), for the price slider of a
    plan; an evaluated plan's slider uses each candidate's P_risk instead.
    """
    cands = [{"id": c.id, "kind": c.kind, "rooms": list(c.rooms), "length_m": c.length_m, "p_risk": c.p_risk,
              "exposure": None if exposure is None or exposure.get(c.id) is None else round(exposure[c.id], 4),
              "xy": _xy(c.waypoints_m)} for c in plan.candidates]
    sel = plan.selection
    votes = [{"sample": v.get("sample"), "path_id": v.get("path_id"), "valid": v.get("valid"),
              "observation": v.get("observation", ""), "reasoning": v.get("reasoning", ""),
              "error": v.get("error"), "latency_s": v.get("latency_s")} for v in sel.get("votes", [])]
    chosen = next((c for c in cands if c["id"] == plan.selected), None)
    ends = chosen or (cands[0] if cands else None)
    out = {"title": title, "area": area, "start": plan.start, "goal": plan.goal,
           "instruction": plan.instruction, "selector": plan.selector,
           "selected": plan.selected, "candidates": cands,
           "baseline": None if plan.baseline_length_m is None else {
               "xy": _xy(plan.baseline_waypoints_m), "length_m": plan.baseline_length_m,
               "p_risk": plan.baseline_p_risk},
           "start_xy": ends["xy"][0] if ends and ends["xy"] else None,
           "goal_xy": ends["xy"][-1] if ends and ends["xy"] else None,
           "votes": votes, "tally": sel.get("tally"), "model": sel.get("model"),
           "vote_agreement": (sel.get("vlm") or {}).get("vote_agreement"), "fallback": sel.get("fallback"),
           "selections": None if plan.evaluation is None else plan.evaluation.to_dict()["selections"],
           "privacy_path": sel.get("privacy_path"), "privacy": (sel.get("privacy") or {}).get("scores"),
           "time": plan.time, "route_note": plan.route_note}
    if pareto_png:
        out["pareto"] = _uri(pareto_png, "image/png")
    if field:
        out["field"] = {"name": field[0], "src": _uri(field[1], "image/png")}
    return out


def page(data: dict, *, title: str) -> str:
    """The HTML text: the template with ``data`` (JSON) and ``title`` filled in."""
    tpl = (resources.files("panav") / "data" / "report.html").read_text(encoding="utf-8")
    return tpl.replace("__TITLE__", html.escape(title)).replace("__DATA__", _payload(data))


def _payload(data: dict) -> str:
    """``data`` as JSON with <, > and & as \\u escapes: inert inside a script element whatever the user's text holds."""
    return to_json(data, indent=None).replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _exposure_for(bundle, plan: PlanFile) -> tuple[np.ndarray, np.ndarray]:
    """The plan's exposure layer (the privacy rule's, as the planner saw it) and where it is non-zero."""
    E = rule_exposure(bundle.maps, plan.instruction, exclude=(plan.start, plan.goal),
                      range_m=(plan.selection.get("privacy_path") or {}).get("exposure_range_m"))
    return E, bundle.maps.traversable & (E > 0)


def write_plan_report(outdir: str | os.PathLike, bundle, plan: PlanFile) -> Path:
    """Write ``outdir/report.html`` for one plan (its map bundle and its plan.json record)."""
    E, mask = _exposure_for(bundle, plan)
    title = f"panav plan: {plan.start} -> {plan.goal}"
    area = area_data(bundle.maps, frame_offset_m=bundle.frame_offset_m, alignment=bundle.alignment,
                     segmentation=bundle.segmentation)
    exposure = {c.id: polyline_exposure(E, bundle.maps.grid, c.waypoints_m) for c in plan.candidates}
    data = {"kind": "plan", "title": title, "areas": {"map": area},
            "episodes": [episode_data(plan, area="map", title=title, exposure=exposure,
                                      field=("exposure (rule weights)", field_png(np.minimum(E, 1.0), mask)))]}
    target = Path(outdir) / "report.html"
    write_text_atomic(target, page(data, title=title))
    return target


def write_evaluation_report(outdir: str | os.PathLike, results: Results) -> Path:
    """Write ``outdir/report.html`` for an evaluation: the table, the choice per area, every episode."""
    outdir = Path(outdir)
    areas, episodes = {}, []
    bundles = {}
    for row in results.episodes:
        plan_path = outdir / (row.plan or "")
        plan = read_plan_file(plan_path)
        name = row.area
        if name not in bundles:
            ref = results.areas.get(name)
            bundles[name] = load_bundle(ref.path if ref else name)
        folder = plan_path.parent
        if name not in areas:
            areas[name] = area_data(bundles[name].maps, frame_offset_m=bundles[name].frame_offset_m,
                                    segmentation=bundles[name].segmentation)
        layer = folder / "risk_layer.png"
        pareto = (folder / "pareto.png").read_bytes() if (folder / "pareto.png").is_file() else None
        ep = episode_data(plan, area=name, title=f"{name}: {row.start} -> {row.goal}", pareto_png=pareto,
                          field=("risk field (P_risk)", layer.read_bytes()) if layer.is_file() else None)
        ep["methods"] = {m: v.to_dict() for m, v in row.methods.items()}
        ep["choice"] = row.choice
        ep["folder"] = str(folder.relative_to(outdir))
        episodes.append(ep)
    summary = results.summary
    title = "panav evaluation"
    data = {"kind": "evaluation", "title": title, "areas": areas, "episodes": episodes,
            "methods": list(results.methods), "summary": summary.to_dict(),
            "choice_lines": {a: summary.choice_line(a) for a in summary.areas}}
    target = outdir / "report.html"
    write_text_atomic(target, page(data, title=title))
    return target


def rewrite(folder: str | os.PathLike) -> Path:
    """``panav report DIR``: (re)write report.html of a plan or an evaluation output folder.

    Only in a folder panav wrote as a plan or an evaluation, and only when its report.html is
    panav's too: a folder of the user's is refused (InputError), whatever files it holds.
    """
    from ._io import foreign_files, read_marker

    folder = Path(folder)
    marker = read_marker(folder)
    if marker is None or marker["kind"] not in ("plan", "evaluation"):
        what = "a folder panav did not write" if marker is None else f"a panav {marker['kind']}"
        raise InputError(f"{folder} is {what}, not a plan or an evaluation; report.html is written only there",
                         hint="give a folder written by `panav plan` or `panav evaluate`")
    if "report.html" in foreign_files(folder, marker):
        raise InputError(f"{folder}/report.html is not panav's; refusing to overwrite it",
                         hint="move it, then run `panav report` again")
    if (folder / "results.json").is_file():
        return write_evaluation_report(folder, read_results(folder / "results.json"))
    if (folder / "plan.json").is_file():
        plan = read_plan_file(folder / "plan.json")
        if not plan.map_dir or not Path(plan.map_dir, "scene.json").is_file():
            raise InputError(f"the map folder of {folder}/plan.json is not found ({plan.map_dir})",
                             hint="plan again with `panav plan MAPDIR ...`")
        return write_plan_report(folder, load_bundle(plan.map_dir), plan)
    raise InputError(f"{folder} holds neither plan.json nor results.json",
                     hint="give a folder written by `panav plan` or `panav evaluate`")


replay_lead_s = 5.0  # [s] a replay starts this long before the first robot leaves
replay_step = 5  # recorded frames per replay frame (the simulation records every 0.2 s: one replay frame a second)


def _points(xy: np.ndarray) -> list:
    """[x, y] rounded to cm, or None where NaN, of points (N, 2) [m]."""
    return [None if not np.isfinite(p[0]) else [round(float(p[0]), 2), round(float(p[1]), 2)] for p in xy]


def simulation_report_data(bundles: dict, replays: dict, results: dict) -> dict:
    """What the simulation page shows: the results' table and, per (building, scenario) replay (the first episode's
    first run of each policy, :func:`panav.simulation.simulate`'s ``replays``), the top view and the people's and
    robots' positions once a second."""
    from .occupancy import hhmm

    out = []
    for (building, scenario), (ep, runs) in replays.items():
        maps = bundles[building].maps
        base, s = render.replay_base(maps)
        longest = max(runs.values(), key=lambda r: len(r.t_s))
        leave = min(float(r.depart_s) for r in runs.values() if np.isfinite(r.depart_s))
        first = int(np.searchsorted(longest.t_s, leave - replay_lead_s))  # from just before the first departure
        idx = np.arange(first, len(longest.t_s), replay_step)
        people = [[p for p in _points(longest.people_xy[k].astype(np.float64)) if p is not None] for k in idx]
        robots = {}
        for pol, r in runs.items():
            n = len(r.t_s)
            robots[pol] = [_points(r.robot_xy[[k]])[0] if k < n else None for k in idx]
        g = maps.grid
        out.append({"title": f"{building}, {scenario}: {ep.start} -> {ep.goal}", "base": _data_uri(base, "jpeg"),
                    "width": int(base.shape[1]), "height": int(base.shape[0]), "scale": s,
                    "origin": [float(g.origin_m[0]), float(g.origin_m[1])], "res": float(g.resolution),
                    "rows": int(g.height), "t_s": [round(float(longest.t_s[k]), 2) for k in idx],
                    "clock": [hhmm(float(longest.t_s[k])) for k in idx], "people": people,
                    "seated": [p for p in _points(longest.seated_at(longest.t_s[idx[0]] if len(idx) else np.nan))
                               if p is not None], "robots": robots})
    return {"options": results["options"], "table": results["table"], "replays": out}


def simulation_page(data: dict, *, title: str) -> str:
    """The simulation report's HTML text (``panav simulate``'s report.html: the table and the replays' time
    sliders)."""
    tpl = (resources.files("panav") / "data" / "simulation.html").read_text(encoding="utf-8")
    colors = "[" + ", ".join(f'"rgb{c}"' for c in render.CANDIDATE_RGB) + "]"
    return (tpl.replace("__TITLE__", html.escape(title)).replace("__COLORS__", colors)
            .replace("__DATA__", _payload(data)))
