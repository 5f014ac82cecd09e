"""``panav label``: a VLM types the rooms ``--rooms auto`` found."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from ._common import out, print_json, progress_bar, say, table, warn
from ._params import names
from .shared import vlm_options, vlm_settings

app = typer.Typer(add_completion=False, rich_markup_mode=None)


@app.command()
@vlm_settings
def label(ctx: typer.Context,
          mapdir: Path = typer.Argument(..., help="A map folder built with --rooms auto (it has rooms.yaml)."),
          room: Optional[str] = typer.Option(None, "--room", help="Only these rooms (comma list)."),
          relabel: bool = typer.Option(False, "--relabel", help="Also ask for rooms whose type you set by hand."),
          profile: Optional[str] = typer.Option(None, "--profile",
                                                help="Use this [vlm.NAME] profile of the config file instead."),
          as_json: bool = typer.Option(False, "--json", help="Print a JSON summary."), vlm: dict = None) -> None:
    """Ask a VLM for the type of every room --rooms auto found, from a crop of the top view.

    Writes the answers into MAPDIR/rooms.yaml (with the model's reason as a comment),
    scene.json and labels.json; a type you set by hand is kept unless --relabel.
    """
    from ..selection.labels import label_map

    opts = vlm_options(vlm, profile=profile, what="panav label")
    cache = None
    if not vlm["no_cache"]:
        from ..selection.cache import AnswerCache

        cache = AnswerCache()
    t0 = time.perf_counter()
    with progress_bar(ctx) as prog:
        res = label_map(mapdir, opts, relabel=relabel, only=list(names(room, "--room") or ()) or None, cache=cache,
                        progress=prog)
    if as_json:
        print_json({"changed": {k: {"from": a, "to": b} for k, (a, b) in res.changed.items()},
                    "labels": [{"name": lb.name, "type": lb.type, "tally": lb.votes, "valid": lb.valid,
                                "asked": lb.asked, "failure": lb.failure} for lb in res.labels],
                    "kept_user_types": res.kept_user_types, "not_on_map": res.not_on_map, "written": res.written})
        return
    table(f"room types from {opts.model} ({len(res.labels)} room(s) asked)", ("room", "was", "now", "samples", "reason"),
          [(lb.name, res.changed.get(lb.name, (None, None))[0] or (lb.type or ""), lb.type or "(kept: no quorum)",
            f"{lb.votes.get(lb.type, 0) if lb.type else 0}/{lb.asked}", (lb.failure or lb.reasoning)[:70])
           for lb in res.labels])
    if res.kept_user_types:
        say(f"kept the types you set for {len(res.kept_user_types)} room(s): {', '.join(res.kept_user_types)} "
            "(--relabel asks for them too)")
    if res.not_on_map:
        warn(f"rooms.yaml names room(s) the map does not have (renamed?): {', '.join(res.not_on_map)}; "
             f"rebuild with --rooms {mapdir / 'rooms.yaml'}")
    failed = [lb.name for lb in res.labels if lb.type is None]
    if failed:
        warn(f"no quorum for {', '.join(failed)}: their types are unchanged")
    out.print(f"{len(res.changed)} type(s) changed in {time.perf_counter() - t0:.1f} s; wrote "
              f"{', '.join(res.written)}", markup=False)
