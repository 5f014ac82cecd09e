"""The README's benchmark tables are benchmarks/results.json's (``python benchmarks/readme_tables.py``)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_readme_tables_are_the_last_benchmark_runs():
    spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "benchmarks" / "readme_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    readme = (ROOT / "README.md").read_text()
    assert len(mod.BLOCK.findall(readme)) >= 3  # scan conditions, real maps, alignment
    assert mod.render(readme, mod.tables()) == readme, "run: python benchmarks/readme_tables.py"
