"""Every command of the README's, the tutorial's and the lidar how-to's command blocks runs as written, offline.

A ``sh`` block's ``panav`` commands run in order in one fresh folder (continuation lines joined, comments dropped);
a block whose first line says ``# needs ...`` (a VLM server) is left out, as it says. Other tools' commands (make,
pip, ros2, python3) are not panav's to run.
"""
from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", "docs/tutorial.md", "docs/howto/lidar-map.md")
BLOCK = re.compile(r"```sh\n(.*?)```", re.S)


def commands(page: str) -> list[list[str]]:
    """The panav commands of a page's runnable ``sh`` blocks, as argument lists."""
    out = []
    for block in BLOCK.findall((ROOT / page).read_text()):
        lines = block.splitlines()
        if lines and lines[0].lstrip().startswith("# needs"):
            continue
        joined = re.sub(r"\\\n\s*", " ", "\n".join(lines))
        for line in joined.splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] == "panav":
                out.append(words[1:])
    return out


def test_the_pages_have_commands_and_say_what_the_others_need():
    for page in PAGES:
        assert commands(page), page
    text = (ROOT / "README.md").read_text()
    for block in BLOCK.findall(text):  # a VLM command is only in a block that says it needs a server
        if "--selector vlm" in block or "label " in block:
            assert block.lstrip().startswith("# needs"), block


@pytest.mark.parametrize("page", PAGES)
def test_every_command_of_the_page_runs_as_written(page, tmp_path, monkeypatch, cli):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    for args in commands(page):
        code, out, err = cli(*args)
        assert code == 0, f"{page}: panav {' '.join(args)}\n{err}"
