"""Tolerant parsing of a VLM's answer: JSON in code fences or prose, ids as 2, "2" or "path_2"."""
from __future__ import annotations

import json
import re
from dataclasses import dataclass

_ID = re.compile(r"^\s{0,8}(?:path[\s_#-]{0,3}|route[\s_#-]{0,3}|id[\s_#-]{0,3})?(\d{1,9})\s{0,8}$", re.I)
_LOOSE_ID = re.compile(r'"?path_id"?[ \t]{0,8}[:=][ \t]{0,8}"?(?:path[ _#-]{0,3})?(\d{1,9})(?![\d.eE])', re.I)
max_answer_chars = 200_000  #: an answer is read from its first and last 100 k characters (replies are short)
max_id = 10 ** 9  #: larger ids are not a candidate's (and cost nothing to refuse)


def _bounded(text: str) -> str:
    """``text`` cut to its head and tail when longer than :data:`max_answer_chars` (parsing stays linear)."""
    if len(text) <= max_answer_chars:
        return text
    half = max_answer_chars // 2
    return text[:half] + "\n" + text[-half:]


def _fences(text: str) -> list[str]:
    """The contents of the ```...``` blocks of ``text`` (a language tag such as ``json`` dropped), in one pass."""
    out, pos = [], 0
    while True:
        a = text.find("```", pos)
        if a < 0:
            return out
        b = text.find("```", a + 3)
        if b < 0:
            return out
        body = text[a + 3:b]
        if body[:4].lower() == "json":
            body = body[4:]
        out.append(body.strip())
        pos = b + 3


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
        return value if 0 <= value < max_id else None
    if isinstance(value, float) and value.is_integer():
        return int(value) if 0 <= value < max_id else None
    if isinstance(value, str) and len(value) <= 64:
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
                except (ValueError, RecursionError):  # not JSON, nested too deeply, or an int of 5000 digits
                    pass
    return found[::-1]


def json_objects(text: str) -> list[dict]:
    """The JSON objects of a model's reply: those in code fences first, then any in the text (last first).

    Linear in the reply's length, which is bounded (:data:`max_answer_chars`).
    """
    text = _bounded(text)
    return [b for f in _fences(text) for b in _objects(f)] + _objects(text)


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
    m = _LOOSE_ID.search(_bounded(text))
    if m:
        return Answer(int(m.group(1)))
    return Answer(None)
