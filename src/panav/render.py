"""Every picture panav draws (PNG, via Pillow). Library code elsewhere never draws.

Images are (H, W, 3) uint8 arrays in the map's image convention (row 0 = north).
"""
from __future__ import annotations

import colorsys
import os
from functools import lru_cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ._io import atomic_path

UNOBSERVED_RGB = (255, 255, 255)
FREE_RGB = (255, 255, 255)
BLOCKED_RGB = (30, 30, 30)
max_side_default = 2048  # [px] long side of a picture


@lru_cache(maxsize=16)
def font(size: int) -> ImageFont.ImageFont:
    """Pillow's bundled scalable font at ``size`` px."""
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1 has no sized default font
        return ImageFont.load_default()


def room_palette(n: int) -> np.ndarray:
    """``n`` distinct, light colours (uint8, (n, 3)); golden-ratio hues."""
    out = np.zeros((max(n, 1), 3), np.uint8)
    for k in range(n):
        r, g, b = colorsys.hsv_to_rgb((k * 0.618033988749895) % 1.0, 0.45, 0.95)
        out[k] = (int(r * 255), int(g * 255), int(b * 255))
    return out


def top_view_image(maps) -> np.ndarray:
    """The top-view colour map; unobserved cells white."""
    img = maps.top_view.copy()
    img[np.isnan(maps.height)] = UNOBSERVED_RGB
    return img


def traversable_image(maps) -> np.ndarray:
    """White where traversable, dark elsewhere."""
    img = np.empty(maps.traversable.shape + (3,), np.uint8)
    img[:] = BLOCKED_RGB
    img[maps.traversable] = FREE_RGB
    return img


def room_map_image(maps, *, labels: bool = True, max_side: int = max_side_default) -> np.ndarray:
    """Rooms in distinct colours, blocked cells darkened, names at the room centres.

    Scaled to ``max_side`` px before the names are written, so they stay legible.
    """
    pal = room_palette(len(maps.rooms))
    img = np.full(maps.room_id.shape + (3,), 255, np.uint8)
    has = maps.room_id >= 0
    img[has] = pal[maps.room_id[has]]
    img[has & ~maps.traversable] = (img[has & ~maps.traversable] * 0.55).astype(np.uint8)
    small = np.asarray(fit(img, max_side))
    if labels:
        s = small.shape[0] / img.shape[0]
        small = draw_labels(small, [((r.center_cell[0] * s, r.center_cell[1] * s), r.name) for r in maps.rooms])
    return small


def draw_labels(img: np.ndarray, items, *, size: int | None = None) -> np.ndarray:
    """Write text ``name`` centred at pixel (row, col) for each ((row, col), name)."""
    pil = Image.fromarray(img)
    d = ImageDraw.Draw(pil)
    size = size or max(10, min(22, max(img.shape[:2]) // 70))
    f = font(size)
    for (r, c), text in items:
        d.text((int(c), int(r)), text, fill=(0, 0, 0), font=f, anchor="mm", stroke_width=max(1, size // 8),
               stroke_fill=(255, 255, 255))
    return np.asarray(pil)


def fit(img: np.ndarray, max_side: int = max_side_default) -> Image.Image:
    """A Pillow image whose long side is at most ``max_side`` px (area-averaged)."""
    pil = Image.fromarray(img)
    long = max(pil.size)
    if long > max_side:
        s = max_side / long
        pil = pil.resize((max(1, round(pil.size[0] * s)), max(1, round(pil.size[1] * s))), Image.Resampling.BOX)
    return pil


def save_png(img: np.ndarray, path: str | os.PathLike, *, max_side: int = max_side_default) -> Path:
    """Save an image as PNG (atomically), scaled so its long side is <= ``max_side`` px."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fit(img, max_side).save(tmp, format="PNG", optimize=False)
    return path
