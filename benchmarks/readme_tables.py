"""Copy the benchmark tables into README.md from benchmarks/results.json (``make readme-tables``).

The README holds some of the benchmarks' tables between ``<!-- bench:NAME -->`` and
``<!-- /bench -->`` (NAME: a result's name in results.json); this rewrites what lies between
them, and ``tests/test_readme_tables.py`` fails when the README and results.json disagree.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- bench:(?P<name>[^>]+?) -->\n)(?P<body>.*?)(<!-- /bench -->)", re.S)


def tables(results_path: Path = ROOT / "benchmarks" / "results.json") -> dict[str, str]:
    """Each result's table by its name (its ``readme_md``, a summary, where it has one; else its ``table_md``)."""
    rows = json.loads(results_path.read_text()).get("results", [])
    out = {}
    for r in rows:
        d = r.get("details", {})
        if d.get("readme_md") or d.get("table_md"):
            out[r["name"]] = d.get("readme_md") or d["table_md"]
    return out


def render(readme: str, tabs: dict[str, str]) -> str:
    """The README with every marked block replaced by its table (KeyError: a name results.json lacks)."""
    return BLOCK.sub(lambda m: m.group(1) + tabs[m.group("name")].rstrip("\n") + "\n" + m.group(4), readme)


def main() -> int:
    path = ROOT / "README.md"
    new = render(path.read_text(), tables())
    path.write_text(new)
    print(f"README.md: {len(BLOCK.findall(new))} benchmark table(s) from benchmarks/results.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
