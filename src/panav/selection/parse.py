"""Tolerant parsing of a VLM's answer: JSON in code fences or prose, ids as 2, "2" or "path_2"."""
from __future__ import annotations

import json
import re
from dataclasses import dataclass

_FENCE = re.compile(r"```(?:json|JSON)?\s*(.*?)```", re.S)
_ID = re.compile(r"^\s*(?:path[\s_#-]*|route[\s_#-]*|id[\s_#-]*)?(\d+)\s*$", re.I)
_LOOSE_ID = re.compile(r'"?path_id"?\s*[:=]\s*"?(?:path[\s_#-]*)?(\d+)(?![\d.eE])', re.I)


@dataclass(frozen=True)
class Answer:
    """What one answer says: ``path_id`` (None if none could be read)."""

    path_id: int | None
    observation: str = ""
    reasoning: str = ""


def parse_id(value) -> int | None:
    """2, 2.0, "2", "path_2", "Path 2" -> 2; anything else -> None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, str):
        m = _ID.match(value)
        if m:
            return int(m.group(1))
    return None


def _objects(text: str):
    """Every top-level {...} block of ``text`` that parses as a JSON object, last first."""
    found = []
    depth, start, in_str, esc = 0, -1, False, False
    for i, ch in enumerate(text):
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
            continue
        if ch == '"':
            in_str = True
        elif ch == "{":
            if depth == 0:
                start = i
            depth += 1
        elif ch == "}" and depth:
            depth -= 1
            if depth == 0:
                try:
                    obj = json.loads(text[start:i + 1])
                    if isinstance(obj, dict):
                        found.append(obj)
                except ValueError:
                    pass
    return found[::-1]


def json_objects(text: str) -> list[dict]:
    """The JSON objects of a model's reply: those in code fences first, then any in the text (last first)."""
    return [b for f in _FENCE.findall(text) for b in _objects(f)] + _objects(text)


def parse_answer(text: str | None) -> Answer:
    """Read ``path_id``, ``observation`` and ``reasoning`` from a model's reply.

    Looks in code fences first, then any JSON object in the text (the last one wins),
    then a loose ``path_id: 2`` pattern. Empty or refusing answers give ``path_id=None``.
    """
    if not text or not text.strip():
        return Answer(None)
    for obj in json_objects(text):
        key = next((k for k in obj if k.lower().replace(" ", "_") in ("path_id", "pathid", "id", "path")), None)
        if key is not None:
            pid = parse_id(obj[key])
            if pid is not None:
                return Answer(pid, str(obj.get("observation", "")), str(obj.get("reasoning", "")))
    m = _LOOSE_ID.search(text)
    if m:
        return Answer(int(m.group(1)))
    return Answer(None)
