"""Disk cache of VLM answers, so a rerun costs no calls.

Keyed by model, base URL, prompt text, image bytes, temperature and sample index;
stored as one JSON file per answer in panav's cache folder, written atomically; a
corrupt entry is ignored (and rewritten by the next call).
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .._io import cache_dir, touch_cache_entry, write_json_atomic


def cache_key(*, model: str, base_url: str | None, prompt: str, images: list[bytes], temperature: float,
              sample: int) -> str:
    h = hashlib.sha256()
    for part in (model, base_url or "", prompt, f"{temperature:.6g}", str(sample)):
        h.update(part.encode())
        h.update(b"\0")
    for img in images:
        h.update(hashlib.sha256(img).digest())
    return h.hexdigest()


def _no_constant(name: str):
    raise ValueError(f"{name} in a cache entry")  # NaN and Infinity could never be written back as JSON


class AnswerCache:
    """``get(key)`` -> dict or None; ``put(key, dict)``."""

    def __init__(self, folder: Path | None = None):
        self.folder = folder or cache_dir("vlm")

    def _path(self, key: str) -> Path:
        return self.folder / key[:2] / f"{key}.json"

    def get(self, key: str) -> dict | None:
        p = self._path(key)
        try:
            if p.stat().st_size > 4 * 1024 * 1024:
                return None
            d = json.loads(p.read_text(), parse_constant=_no_constant)
        except (OSError, ValueError, RecursionError, UnicodeDecodeError):  # a damaged or poisoned entry: ask again
            return None
        if not (isinstance(d, dict) and isinstance(d.get("text"), str)):
            return None
        touch_cache_entry(p)
        return d

    def put(self, key: str, value: dict) -> None:
        try:
            write_json_atomic(self._path(key), value)
        except OSError:
            pass  # a read-only cache only costs calls
