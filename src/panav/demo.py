"""``make demo``: the main job end to end on the embedded default (a synthetic building).

Runs the same ``panav`` commands a user would type, prints each one, and leaves every
picture in the output folder (default ``./panav-demo``).
"""
from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

from .cli import main as cli_main


def run(*args: str) -> None:
    print(f"\n$ panav {' '.join(shlex.quote(a) for a in args)}", flush=True)
    code = cli_main(list(args))
    if code != 0:
        raise SystemExit(code)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "panav-demo")
    t0 = time.perf_counter()
    data = out / "data"
    run("synth", str(data), "--preset", "area3", "--seed", "3")
    run("build", str(data / "Area_1"), "-o", str(out / "maps_area3"))
    run("info", str(out / "maps_area3"))
    print(f"\ndemo finished in {time.perf_counter() - t0:.1f} s; pictures:")
    for p in sorted(out.rglob("*.png")):
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
