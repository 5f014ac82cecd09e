"""The ``panav`` command. It only parses, calls the library and prints.

Each :class:`~panav.errors.PanavError` becomes one line on stderr and its
:class:`~panav.errors.ExitStatus`; tracebacks only with ``--debug``.
"""
from __future__ import annotations

import contextlib
import json
import sys
import time
import warnings
from pathlib import Path
from typing import Iterator, List, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from . import __version__
from .errors import ExitStatus, InputError, PanavError, PanavWarning

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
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
    """A ``progress(stage, done, total)`` callback drawing rich bars on stderr."""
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
          preset: str = typer.Option("small", "--preset", help="small | area3 | area4 | area5a"),
          spacing: float = typer.Option(0.04, "--spacing", help="Point spacing on surfaces [m]."),
          area: str = typer.Option("Area_1", "--area", help="Area folder name (Area_<x>)."),
          formats: str = typer.Option("s3dis", "--format", help="Comma list of s3dis, mat, ply."),
          as_json: bool = typer.Option(False, "--json", help="Print what was written as JSON.")) -> None:
    """Generate a synthetic building in the S3DIS on-disk layout (plus truth.json)."""
    from .synth import synthesize

    t0 = time.perf_counter()
    written = synthesize(out_dir, preset=preset, seed=seed, spacing_m=spacing, area=area,
                         formats=tuple(f.strip() for f in formats.split(",") if f.strip()))
    written["seconds"] = round(time.perf_counter() - t0, 3)
    if as_json:
        _print_json(written)
        return
    out.print(f"[bold]{preset}[/] building, seed {seed}: {written['rooms']} rooms, {written['points']:,} points "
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
          rooms: Optional[Path] = typer.Option(None, "--rooms", help="Room polygons (YAML/JSON) for a scan."),
          room_tolerance: float = typer.Option(0.25, "--room-tolerance",
                                               help="Scan points this close to a polygon join it [m]."),
          ceiling_cut: float = typer.Option(1.5, "--ceiling-cut", help="Drop points above this height [m]."),
          obstacle_band: str = typer.Option("1.8,2.0", "--obstacle-band", help="LOW,HIGH [m] band that blocks a cell."),
          furniture_band: Optional[str] = typer.Option(None, "--furniture-band",
                                                       help="LOW,HIGH [m]: also block furniture (e.g. 0.1,1.2)."),
          close_holes: float = typer.Option(0.06, "--close-holes", help="Radius of hole closing [m]."),
          no_cache: bool = typer.Option(False, "--no-cache", help="Do not use panav's cache of parsed files."),
          as_json: bool = typer.Option(False, "--json", help="Print scene.json instead of a summary.")) -> None:
    """Build the map bundle (maps.npz, scene.json, pictures) of a point cloud."""
    from .ingest import load_scene
    from .maps import MapBundle, build_maps, save_bundle

    t0 = time.perf_counter()
    with progress_bar() as prog:
        scene = load_scene(source, fmt=fmt, rooms=rooms, cache=not no_cache, progress=prog,
                           tolerance_m=room_tolerance)
        t1 = time.perf_counter()
        maps = build_maps(scene, resolution=resolution, ceiling_cut_m=ceiling_cut,
                          obstacle_band_m=_floats(obstacle_band, 2, "--obstacle-band"),
                          furniture_band_m=_floats(furniture_band, 2, "--furniture-band"),
                          close_holes_m=close_holes, progress=prog)
    t2 = time.perf_counter()
    bundle = MapBundle(maps, source=scene.source)
    save_bundle(bundle, output)
    t3 = time.perf_counter()
    if as_json:
        _print_json(bundle.scene_dict())
        return
    _summary(bundle, output)
    out.print(f"read {scene.n_points:,} points in {t1 - t0:.2f} s, maps in {t2 - t1:.2f} s, "
              f"wrote {output} in {t3 - t2:.2f} s")


def _summary(bundle, mapdir: Path) -> None:
    m = bundle.maps
    H, W = m.grid.shape
    types: dict[str, int] = {}
    for r in m.rooms:
        types[r.type] = types.get(r.type, 0) + 1
    out.print(f"[bold]{mapdir}[/]  ({bundle.source})")
    out.print(f"  grid      {H} x {W} cells at {m.grid.resolution} m, origin ({m.grid.origin_m[0]:.3f}, "
              f"{m.grid.origin_m[1]:.3f}) m, {W * m.grid.resolution:.1f} x {H * m.grid.resolution:.1f} m")
    out.print(f"  floor     z = {m.floor_z:.3f} m; traversable {m.traversable.sum() * m.grid.resolution ** 2:.1f} m2")
    out.print(f"  rooms     {len(m.rooms)}: " + ", ".join(f"{n} {t}" for t, n in sorted(types.items())))
    if bundle.edges:
        out.print(f"  topology  {len(bundle.edges)} edges")
    blocked = [r.name for r in m.rooms if not r.center_free]
    if blocked:
        err.print(f"[yellow]warning:[/] rooms with no traversable cell: {', '.join(blocked)}")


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


# --------------------------------------------------------------------------- entry point


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if issubclass(category, PanavWarning):
        err.print(f"[yellow]warning:[/] {message}", markup=True, highlight=False)
    else:
        err.print(f"warning: {category.__name__}: {message}", markup=False)


def main(argv: Optional[List[str]] = None) -> int:
    """Run the CLI; returns the exit status (see :class:`ExitStatus`)."""
    warnings.showwarning = _show_warning
    warnings.simplefilter("default")
    try:
        app(args=argv, prog_name="panav", standalone_mode=True)
        return ExitStatus.OK
    except SystemExit as e:  # typer's own exits: --help, usage errors (2)
        code = e.code
        return code if isinstance(code, int) else (ExitStatus.OK if code is None else ExitStatus.ERROR)
    except KeyboardInterrupt:
        err.print("interrupted")
        return ExitStatus.INTERRUPTED
    except PanavError as e:
        if _state["debug"]:
            err.print_exception()
        err.print(f"[red]error:[/] {e.message}" + (f"\n  hint: {e.hint}" if e.hint else ""), markup=True,
                  highlight=False)
        return e.exit_status
    except Exception as e:  # a bug: one line, the traceback with --debug
        if _state["debug"]:
            err.print_exception()
        err.print(f"[red]internal error:[/] {type(e).__name__}: {e} (run with --debug for the traceback)",
                  markup=True, highlight=False)
        return ExitStatus.ERROR

if __name__ == "__main__":
    raise SystemExit(main())
