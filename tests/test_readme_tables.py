"""The benchmark tables the docs name exist in benchmarks/results.json, and the README stays a front page."""
from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_table_the_docs_name_is_in_the_last_benchmark_run():
    names = {r["name"] for r in json.loads((ROOT / "benchmarks" / "results.json").read_text())["results"]}
    named = [m for p in (ROOT / "docs").rglob("*.md")
             for m in re.findall(r"<!-- panav:table (.+?) -->", p.read_text())]
    assert len(named) >= 6  # scan conditions, real maps, lidar maps, alignment, the mask ...
    assert set(named) <= names, set(named) - names


def test_the_readme_is_a_front_page_and_its_copied_tables_are_current():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200  # what it is, install, the two commands, a picture, the tour, links
    spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "benchmarks" / "readme_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.render(readme, mod.tables()) == readme, "run: python benchmarks/readme_tables.py"
