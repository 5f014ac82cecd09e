"""mkdocs hooks: the pages generated from the code and its outputs.

- ``cli.md``: ``<!-- panav:cli-reference -->`` becomes the reference generated from the commands
  (:func:`panav.cli.reference.markdown`).
- ``benchmarks.md``: ``<!-- panav:benchmark-table -->`` becomes the table of the last ``make bench``
  (``benchmarks/results.json``), ``<!-- panav:privacy-tables -->`` the privacy benchmark's tables.
- ``changelog.md``: ``<!-- panav:changelog -->`` becomes ``CHANGELOG.md``.
- anywhere: ``<!-- panav:table NAME -->`` becomes the ``table_md`` of the result NAME in ``benchmarks/results.json``;
  numpydoc roles (``:class:`x` ``) in the API pages become cross-references.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _benchmark_table() -> str:
    path = ROOT / "benchmarks" / "results.json"
    if not path.is_file():
        return "*No benchmark results yet: run `make bench`.*\n"
    data = json.loads(path.read_text())
    rows = data.get("results", data) if isinstance(data, dict) else data
    head = ["| issue | benchmark | figure | target | met | baseline in the same run |", "|---:|---|---:|---|:-:|---|"]
    out = []
    for r in rows:
        if not isinstance(r, dict) or "name" not in r:
            continue
        base = r.get("baseline") or ""
        if r.get("ratio") is not None:
            base = f"{r['ratio']}x {base}".strip()
        out.append(f"| {r.get('issue', '')} | {r['name']} | {r.get('value')} {r.get('unit', '')} | "
                   f"{r.get('target', '')} | {'yes' if r.get('ok') else '**no**'} | {base} |")
    when = data.get("finished") or data.get("date") or "" if isinstance(data, dict) else ""
    return (f"Figures of the last `make bench`{f' ({when})' if when else ''}, from `benchmarks/results.json`:\n\n"
            + "\n".join(head + out) + "\n")


def _privacy_tables() -> str:
    path = ROOT / "benchmarks" / "results.json"
    rows = json.loads(path.read_text()).get("results", []) if path.is_file() else []
    md = next((r.get("details", {}).get("table_md") for r in rows if r.get("name") == "privacy benchmark wall time"),
              None)
    return md + "\n" if md else "*No privacy benchmark results yet: run `make bench`.*\n"


_TABLE = __import__("re").compile(r"<!-- panav:table (?P<name>.+?) -->")


def _named_table(name: str) -> str:
    path = ROOT / "benchmarks" / "results.json"
    rows = json.loads(path.read_text()).get("results", []) if path.is_file() else []
    md = next((r.get("details", {}).get("table_md") for r in rows if r.get("name") == name), None)
    return md + "\n" if md else f"*No results of '{name}' yet: run `make bench`.*\n"


def on_page_markdown(markdown: str, page, config, files) -> str:
    markdown = _TABLE.sub(lambda m: _named_table(m.group("name")), markdown)
    if "<!-- panav:cli-reference -->" in markdown:
        from panav.cli.reference import markdown as cli_reference

        markdown = markdown.replace("<!-- panav:cli-reference -->", cli_reference().split("\n", 4)[4])  # no 2nd heading
    if "<!-- panav:benchmark-table -->" in markdown:
        markdown = markdown.replace("<!-- panav:benchmark-table -->", _benchmark_table())
    if "<!-- panav:privacy-tables -->" in markdown:
        markdown = markdown.replace("<!-- panav:privacy-tables -->", _privacy_tables())
    if "<!-- panav:changelog -->" in markdown:
        text = (ROOT / "CHANGELOG.md").read_text()
        markdown = markdown.replace("<!-- panav:changelog -->", text.split("\n", 1)[1])
    return markdown


# numpydoc's Sphinx roles (:class:`~panav.maps.AutoRooms`, :func:`x`) as mkdocstrings renders them, raw; made
# cross-references that mkdocs-autorefs resolves (a name it does not know stays code, without a link)
_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj|const):<code>(~?)([^<]+?)</code>")


def on_page_content(html: str, page, config, files) -> str:
    def ref(m: re.Match) -> str:
        ident = m.group(2).strip().lstrip(".")
        title = ident.rsplit(".", 1)[-1] if m.group(1) else ident
        return f'<autoref identifier="{ident}" optional><code>{title}</code></autoref>'

    return _ROLE.sub(ref, html)
