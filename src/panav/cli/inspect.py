"""``panav info`` and ``panav rooms``: look at a map bundle (fast: no kernels, no readers)."""
from __future__ import annotations

from pathlib import Path

import typer

from ._common import JSON_HELP, print_json, say, table, warn

app = typer.Typer(add_completion=False, rich_markup_mode=None)
MAPDIR_ARG = typer.Argument(..., help="A map folder written by `panav build`.")


def scan_lines(scan: dict | None) -> list[str]:
    """Lines of ``panav info`` on what was found about a scan (scene.json's ``scan`` record)."""
    if not scan or scan.get("kind") == "map":
        return []
    out = []
    colour = {"rgb": "the scan's colours", "intensity": "intensity (the scan has no colour)",
              "none": "heights, shaded (the scan has neither colour nor intensity)"}.get(scan.get("colour"))
    if colour:
        out.append(f"top view  from {colour}")
    cl = scan.get("cloud")
    if cl:
        what = ("a lidar SLAM map: free space from its returns and the walls' enclosure (panav.maps.lidar)"
                if cl.get("kind") == "lidar-map" else "a dense scan: free space from its floor points")
        how = "found" if cl.get("told") == "found" else "given (--cloud)"
        traj = f"; {cl['trajectory_poses']} trajectory poses carved" if cl.get("trajectory_poses") else ""
        out.append(f"cloud     {what}, {how}: points about {cl.get('spacing_m', 0) * 100:.0f} cm apart, floor returns "
                   f"on {cl.get('floor_coverage', 0):.0%} of the floor{traj}")
    ori = scan.get("orientation")
    if ori:
        from ..maps.level import describe_turn

        how = describe_turn(ori["turned_deg"], bool(ori.get("flipped")))
        out.append(f"up        the scan was {how}: turned {ori['turned_deg']:.0f} deg so that its floor is down")
    lv = scan.get("level")
    if lv and lv.get("applied"):
        out.append(f"level     tilt {lv['tilt_deg']:.2f} deg found and removed (rising towards {lv['axis_deg']:.0f} "
                   f"deg); floor residual {lv['residual_m'] * 100:.1f} cm RMS")
    elif lv:
        out.append(f"level     level within {lv['tilt_deg']:.2f} deg (left as it is); floor residual "
                   f"{lv['residual_m'] * 100:.1f} cm RMS")
    if scan.get("robot_height_m"):
        out.append(f"robot     furniture up to {scan['robot_height_m']:g} m blocks the routes' map (--robot-height)")
    st = scan.get("storeys")
    if st and len(st.get("floors_z", ())) > 1:
        out.append(f"storeys   {len(st['floors_z'])} (floors at " + ", ".join(f"{z:.2f}" for z in st["floors_z"])
                   + f" m); built storey {st['built'] + 1}")
    return out


def summary(info, mapdir: Path) -> None:
    """Print a bundle's grid, floor, rooms, graph, frame and alignment (a :class:`~panav.maps.BundleInfo`);
    warn of rooms with no free cell."""
    g = info.grid
    H, W = g.shape
    types: dict[str, int] = {}
    for r in info.rooms:
        types[r.type] = types.get(r.type, 0) + 1
    say(f"{mapdir}  ({info.source})")
    say(f"  grid      {H} x {W} cells at {g.resolution} m, origin ({g.origin_m[0]:.3f}, {g.origin_m[1]:.3f}) m, "
        f"{W * g.resolution:.1f} x {H * g.resolution:.1f} m")
    im = info.scene.get("input_map")
    if im:
        say(f"  input     robot map {im.get('yaml')} ({im.get('mode')}); the bundle keeps its grid cell for cell")
        say(f"  free      {info.traversable_m2:.1f} m2")
    else:
        say(f"  floor     z = {info.floor_z:.3f} m; traversable {info.traversable_m2:.1f} m2")
    for line in scan_lines(info.scene.get("scan")):
        say(f"  {line}")
    say(f"  rooms     {len(info.rooms)}: " + ", ".join(f"{n} {t}" for t, n in sorted(types.items())))
    if info.edges:
        say(f"  topology  {len(info.edges)} edges ({info.topology_rule or 'clouds'} rule)")
    off = info.frame_offset_m
    if off:
        say(f"  frame     georeferenced scan shifted to a local origin: scan = map + ({off[0]:,.1f}, {off[1]:,.1f}, "
            f"{off[2]:,.1f}) m; exports add it back")
    al = info.alignment
    if al:
        how = (f"RMS {al['residual_m']:.3f} m, {al['pairs']} pairs" if al.get("residual_m") is not None
               else al.get("from") or al.get("method") or "given")
        say(f"  alignment scan -> map: x {al['x_m']:.3f} m, y {al['y_m']:.3f} m, yaw {al['yaw_rad']:.4f} rad ({how})")
    blocked = [r.name for r in info.rooms if not r.center_free]
    if blocked:
        warn(f"rooms with no traversable cell: {', '.join(blocked)}")


@app.command()
def info(mapdir: Path = MAPDIR_ARG, as_json: bool = typer.Option(False, "--json", help="Print scene.json.")) -> None:
    """Summarise a map bundle."""
    from ..maps.bundle import read_bundle_info

    info = read_bundle_info(mapdir)
    if as_json:
        print_json(info.scene)
        return
    summary(info, mapdir)


@app.command()
def rooms(mapdir: Path = MAPDIR_ARG, as_json: bool = typer.Option(False, "--json", help=JSON_HELP)) -> None:
    """List the rooms with their type, centre and neighbours."""
    from ..maps.bundle import load_bundle
    from ..topology import topomap_from_bundle

    bundle = load_bundle(mapdir)
    topo = topomap_from_bundle(bundle.rooms, bundle.edges)
    rows = [{"name": r.name, "type": r.type, "center_m": [round(v, 2) for v in r.center_m],
             "neighbours": topo.neighbours(r.name)} for r in bundle.rooms]
    if as_json:
        print_json({"rooms": rows})
        return
    table(f"{len(rows)} rooms of {mapdir}", ("room", "type", "centre [m]", "neighbours"),
          [(r["name"], r["type"], f"({r['center_m'][0]:.2f}, {r['center_m'][1]:.2f})",
            ", ".join(r["neighbours"]) or "none: left out of routing") for r in rows])
