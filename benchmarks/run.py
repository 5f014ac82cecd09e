"""Run every benchmark, print a table and write benchmarks/results.json.

Usage: ``make bench`` (or ``python benchmarks/run.py [name-filter] [--merge]``; ``--merge`` replaces the
filtered benchmarks' entries in results.json, marked ``re-measured``). The filter matches part of a benchmark's
name, or the whole name when it ends in ``$`` (``bench_dynamic$`` is not ``bench_dynamic_bound``).
"""
from __future__ import annotations

import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
MODULES = ["bench_startup", "bench_ingest_maps", "bench_planning", "bench_evaluation", "bench_exposure", "bench_privacy", "bench_scale",
           "bench_segmentation", "bench_ipa", "bench_conditions", "bench_align", "bench_mask", "bench_lidar_maps", "bench_dynamic"]


def main(argv: list[str]) -> int:
    from rich.console import Console
    from rich.table import Table

    os.environ.setdefault("PANAV_CACHE_DIR", str(HERE / ".cache"))
    merge = "--merge" in argv  # re-run the matching benchmarks and replace their entries in results.json
    argv = [a for a in argv if a != "--merge"]
    flt = argv[0] if argv else ""
    console = Console()
    results = []
    for mod_name in MODULES:
        mod = importlib.import_module(mod_name)
        for bench in mod.BENCHES:
            if flt and (bench.__name__ != flt[:-1] if flt.endswith("$") else flt not in bench.__name__):
                continue
            t = time.perf_counter()
            console.print(f"running {mod_name}.{bench.__name__} ...")
            for r in bench():
                results.append(r)
            console.print(f"  done in {time.perf_counter() - t:.1f} s")
    table = Table(title="panav benchmarks")
    for col in ("issue", "benchmark", "value", "target", "baseline / ratio", "ok"):
        table.add_column(col)
    for r in results:
        base = f"{r.baseline}: {r.ratio}x" if r.baseline and r.ratio is not None else ""
        table.add_row(str(r.issue), r.name, f"{r.value} {r.unit}", r.target, base,
                      "[green]yes[/]" if r.ok else "[red]NO[/]")
    console.print(table)
    for r in results:
        if "table_md" in r.details:
            console.print(f"\n{r.name}:\n{r.details['table_md']}", markup=False)
    out = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "results": [r.to_dict() for r in results]}
    if not flt:
        (HERE / "results.json").write_text(json.dumps(out, indent=1) + "\n")
    elif merge and (HERE / "results.json").is_file():
        old = json.loads((HERE / "results.json").read_text())
        new = {r["name"]: r for r in out["results"]}
        for r in new.values():
            r["details"]["re-measured"] = out["date"]
        old["results"] = [new.pop(r["name"], r) for r in old["results"]] + list(new.values())
        (HERE / "results.json").write_text(json.dumps(old, indent=1) + "\n")
    missed = [r for r in results if not r.ok]
    console.print(f"{len(results) - len(missed)} of {len(results)} targets met"
                  + ("; missed: " + "; ".join(f"{r.name} ({r.value} {r.unit}, target {r.target})" for r in missed)
                     if missed else ""))
    return 0  # a missed target is a finding for the table, not a failed run


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
