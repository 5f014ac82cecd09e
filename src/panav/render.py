"""Every picture panav draws (PNG, via Pillow). Library code elsewhere never draws.

Images are (H, W, 3) uint8 arrays in the map's image convention (row 0 = north).
"""
from __future__ import annotations

import colorsys
import io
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
PNG_LEVEL = 1  # zlib level: a drawn picture encodes 3x faster than at the default 6, its file about 3% larger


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
    """The top-view colour map; unobserved cells white (those the top view leaves black: a robot map's own
    unknown shade stays as it is)."""
    tv = maps.top_view
    black = ((tv[..., 0] | tv[..., 1] | tv[..., 2]) == 0) & np.isnan(maps.height)  # planes or-ed: faster than any()
    return tv + black[..., None] * np.asarray(UNOBSERVED_RGB, np.uint8)  # a black cell plus the colour is the colour


def traversable_image(maps) -> np.ndarray:
    """White where traversable, dark elsewhere."""
    return np.asarray([BLOCKED_RGB, FREE_RGB], np.uint8)[maps.traversable.view(np.uint8)]  # a lookup, not masks


def lidar_free_space_image(free_space) -> np.ndarray:
    """A lidar map's inferred free space (:class:`~panav.maps.lidar.LidarFreeSpace`): walls black, furniture grey,
    the furniture's runs that part the rooms (its ``partitions``) orange, floor seen (or carved) dark green, floor
    inferred (spread, enclosed) light green, unknown white."""
    fs = free_space
    img = np.full(fs.room_space.shape + (3,), 255, np.uint8)
    img[fs.room_space] = (190, 225, 190)
    img[fs.room_space & ~fs.traversable] = (150, 150, 150)
    img[fs.evidence & fs.traversable] = (70, 160, 70)
    img[fs.partitions & ~fs.traversable] = (230, 130, 0)
    img[fs.walls] = (0, 0, 0)
    return img


def room_map_image(maps, *, labels: bool = True, max_side: int = max_side_default) -> np.ndarray:
    """Rooms in distinct colours, blocked cells darkened, names at the room centres.

    Scaled to ``max_side`` px before the names are written, so they stay legible.
    """
    n = len(maps.rooms)
    pal = np.concatenate([room_palette(n)[:n], np.full((1, 3), 255, np.uint8)])  # the last entry: no room (white)
    lut = np.concatenate([pal, (pal * 0.55).astype(np.uint8)])  # then each darkened, for the blocked cells
    lut[-1] = 255
    key = np.where(maps.room_id >= 0, maps.room_id, n)  # one lookup over the grid, not a mask per colour
    key += (n + 1) * ~maps.traversable
    img = lut[key]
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


palette_colours = 256  # a drawn picture's palette (a candidate's, the overview's, a replay's)


def _palette(pil: Image.Image) -> Image.Image:
    """``pil`` (RGB) as a palette image: every pixel of one of the drawing's own colours (:data:`INK_RGB`: paths,
    markers, white, black) keeps it exactly, the rest takes its octree bucket's colour (the palette's remaining
    entries, no dithering). The top view's speckle is what it loses (a mean of about 3 levels); the PNG is about 3x
    smaller and 1.5x faster to write than the RGB one."""
    ink = _INK_KEYS
    n = palette_colours - len(ink)
    q = pil.quantize(n, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    idx = np.array(q, np.uint8)
    rgb = np.asarray(pil)
    key = (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2]
    hit = np.isin(key, ink)
    idx[hit] = n + np.searchsorted(ink, key[hit])
    pal = list(q.getpalette()[:3 * n]) + [0] * max(0, 3 * n - len(q.getpalette()))
    pal += [int(v) for k in ink for v in ((k >> 16) & 255, (k >> 8) & 255, k & 255)]
    out = Image.fromarray(idx, mode="P")
    out.putpalette(pal)
    return out


def _png(pil: Image.Image, target, palette: bool) -> None:
    if palette and pil.mode == "RGB":
        pil = _palette(pil)
    pil.save(target, format="PNG", compress_level=PNG_LEVEL)


def save_png(img: np.ndarray, path: str | os.PathLike, *, max_side: int = max_side_default,
             palette: bool = False) -> Path:
    """Save an image as PNG (atomically), scaled so its long side is <= ``max_side`` px; ``palette``: as a
    256-colour palette PNG (:func:`_palette`; for drawn pictures, never for a map layer)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        _png(fit(img, max_side), tmp, palette)
    return path


PATH_RGB = (220, 20, 20)  # a candidate on its own picture: red, as the paper's Fig. 3
START_RGB = (20, 170, 60)  # green circle
GOAL_RGB = (30, 80, 230)  # blue square
#: distinct colours of the overview's candidates: no green or blue, the start's and goal's colours
CANDIDATE_RGB = [(220, 20, 20), (230, 140, 0), (150, 40, 190), (200, 60, 140), (120, 120, 0), (90, 60, 30),
                 (0, 0, 0), (250, 90, 70), (170, 110, 60), (110, 60, 130)]
#: the colours a drawn picture's palette keeps exact
INK_RGB = [UNOBSERVED_RGB, BLOCKED_RGB, (0, 0, 0), PATH_RGB, START_RGB, GOAL_RGB, *CANDIDATE_RGB]
_INK_KEYS = np.unique(np.asarray(INK_RGB, np.uint32) @ np.asarray([1 << 16, 1 << 8, 1], np.uint32))  # packed r, g, b
jpeg_quality_default = 80  # VLM payloads: sharp paths and labels at a sixth of the PNG's bytes


def scale_bar_m(width_px: int, m_per_px: float) -> float:
    """A round length [m] (1, 2 or 5 x 10^k) whose bar is about a fifth of ``width_px``."""
    target = width_px / 5 * m_per_px
    k = 10 ** np.floor(np.log10(max(target, 1e-9)))
    return float(max((m for m in (k, 2 * k, 5 * k) if m <= target), default=k))


def _scale_bar(d: ImageDraw.ImageDraw, size: tuple[int, int], m_per_px: float, font_px: int) -> None:
    """A black-and-white scale bar in the lower-left corner of an image of ``size`` (w, h) px."""
    w, h = size
    length = scale_bar_m(w, m_per_px)
    px = length / m_per_px
    x0, y0 = font_px, h - font_px * 1.2
    thick = max(3, font_px // 4)
    f = font(font_px)
    label = f"{length:g} m"
    tb = d.textbbox((0, 0), label, font=f)
    d.rectangle((x0 - 6, y0 - tb[3] - thick - 10, x0 + max(px, tb[2]) + 6, y0 + thick + 6), fill=(255, 255, 255))
    d.rectangle((x0, y0, x0 + px, y0 + thick), fill=(0, 0, 0))
    d.text((x0, y0 - tb[3] - 6), label, fill=(0, 0, 0), font=f)


def _header(pil: Image.Image, text: str, font_px: int, *, legend: bool = True) -> Image.Image:
    """``pil`` below a white strip holding ``text`` (the candidate's id) and the start/goal legend."""
    f = font(font_px)
    band = int(font_px * 1.6)
    canvas = Image.new("RGB", (pil.size[0], pil.size[1] + band), (255, 255, 255))
    canvas.paste(pil, (0, band))
    d = ImageDraw.Draw(canvas)
    d.text((font_px // 2, (band - font_px) // 2), text, fill=(0, 0, 0), font=f)
    if legend:
        small = font(max(10, font_px * 2 // 3))
        r = max(5, font_px // 4)
        x = canvas.size[0] - 12 * font_px
        y = band // 2
        if x > d.textbbox((0, 0), text, font=f)[2] + font_px:
            d.ellipse((x - r, y - r, x + r, y + r), fill=START_RGB)
            d.text((x + 2 * r, y - font_px // 3), "start", fill=(0, 0, 0), font=small)
            x += 5 * font_px
            d.rectangle((x - r, y - r, x + r, y + r), fill=GOAL_RGB)
            d.text((x + 2 * r, y - font_px // 3), "goal", fill=(0, 0, 0), font=small)
    d.line((0, band - 1, canvas.size[0], band - 1), fill=(0, 0, 0), width=2)
    return canvas


def _scaled_base(maps, max_side: int, room_labels: bool, *, clear_of=(), clear_px: float = 0.0):
    """The top view fitted to ``max_side`` with the room names; a name whose centre lies within ``clear_px`` of a
    cell of ``clear_of`` (the start and goal markers) is written that far below it, so no marker hides it."""
    img = top_view_image(maps)
    pil = fit(img, max_side)
    s = pil.size[1] / img.shape[0]
    if room_labels:
        marks = [((c[0] + 0.5) * s, (c[1] + 0.5) * s) for c in clear_of if c is not None]
        items = []
        for r in maps.rooms:
            y, x = r.center_cell[0] * s, r.center_cell[1] * s
            if any(abs(y - my) < clear_px and abs(x - mx) < 3 * clear_px for my, mx in marks):
                y += 1.6 * clear_px
            items.append(((y, x), r.name))
        pil = Image.fromarray(draw_labels(np.asarray(pil), items))
    return pil.convert("RGB"), s


def labelled_top_view(maps, *, max_side: int = max_side_default) -> np.ndarray:
    """The top-view colour map with every room's name at its centre (the room-sensitivity request's picture)."""
    return np.asarray(_scaled_base(maps, max_side, True)[0])


room_crop_margin_m = 1.0  # [m] of surroundings around a room's crop
room_crop_side_px = 768  # [px] long side of a room's crop (upscaled when the room is small)
ROOM_OUTLINE_RGB = (230, 30, 30)


def room_crop_image(maps, name: str, *, margin_m: float = room_crop_margin_m,
                    max_side: int = room_crop_side_px) -> np.ndarray:
    """The top view around one room, its outline red and everything else dimmed, with a scale bar.

    What ``panav label`` shows the VLM: the furniture in the room tells its use.
    """
    room = maps.room(name)
    mask = maps.room_id == room.id
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        raise ValueError(f"room {name} has no cell on the map")
    res = maps.grid.resolution
    m = int(round(margin_m / res))
    H, W = mask.shape
    r0, r1 = max(0, rows.min() - m), min(H, rows.max() + m + 1)
    c0, c1 = max(0, cols.min() - m), min(W, cols.max() + m + 1)
    img = top_view_image(maps)[r0:r1, c0:c1].astype(np.float32)
    inside = mask[r0:r1, c0:c1]
    img[~inside] = img[~inside] * 0.45 + 255 * 0.2  # surroundings dimmed
    sub = img.astype(np.uint8)
    scale = max_side / max(sub.shape[:2])
    size = (max(1, round(sub.shape[1] * scale)), max(1, round(sub.shape[0] * scale)))
    big = np.asarray(Image.fromarray(sub).resize(size, Image.NEAREST if scale > 1 else Image.BILINEAR)).copy()
    # the outline: cells of the room with a neighbour outside it, scaled, then widened to about 4 px
    from scipy import ndimage

    edge = inside & ~(np.roll(inside, 1, 0) & np.roll(inside, -1, 0) & np.roll(inside, 1, 1) & np.roll(inside, -1, 1))
    line = np.asarray(Image.fromarray(edge).resize(size, Image.NEAREST))
    big[ndimage.binary_dilation(line, iterations=max(1, int(round(3 / max(scale, 1.0)))))] = ROOM_OUTLINE_RGB
    pil = Image.fromarray(big)
    _scale_bar(ImageDraw.Draw(pil), pil.size, res / scale, max(12, pil.size[0] // 40))
    return np.asarray(pil.convert("RGB"))


def _xy(cells: np.ndarray, s: float, off: float = 0.0) -> list[float]:
    """The picture's x, y [px] of cells' centres (int (K, 2) (row, col); ``s`` px per cell, shifted by ``off`` px),
    flat (x0, y0, x1, y1, ...), as ``ImageDraw.line`` takes them."""
    cells = np.asarray(cells).reshape(-1, 2)
    return ((cells[:, ::-1] + 0.5) * s + off).ravel().tolist()


def _marker(d: ImageDraw.ImageDraw, cell, s: float, radius: int, fill, square: bool = False) -> None:
    x, y = (cell[1] + 0.5) * s, (cell[0] + 0.5) * s
    box = (x - radius, y - radius, x + radius, y + radius)
    (d.rectangle if square else d.ellipse)(box, fill=fill, outline=(255, 255, 255), width=max(1, radius // 4))


def candidate_image(maps, cells: np.ndarray, *, label: str, start_cell=None, goal_cell=None,
                    color=PATH_RGB, room_labels: bool = True, max_side: int = max_side_default) -> np.ndarray:
    """One candidate on the top-view map: a thick line, start (green circle) and goal (blue square).

    The id (``label``) and the start/goal legend sit in a header strip above the map,
    never on it, so no marker or metre of the route is hidden; a scale bar is drawn in
    the lower-left corner; room names are written at the sent size (``room_labels``).

    Parameters
    ----------
    maps : MetricMaps
    cells : ndarray of int, shape (K, 2)
        (row, col) of the path.
    label : str
        Written in large type in the header strip (e.g. ``path_2``).
    start_cell, goal_cell : (int, int), optional
        Default: the path's ends.
    max_side : int
        Long side of the map part of the picture [px].

    Returns
    -------
    ndarray of uint8, shape (h, w, 3)
    """
    return next(candidate_images(maps, [(cells, label)], start_cell=start_cell, goal_cell=goal_cell, color=color,
                                 room_labels=room_labels, max_side=max_side))


def candidate_images(maps, items, *, start_cell=None, goal_cell=None, color=PATH_RGB, room_labels: bool = True,
                     max_side: int = max_side_default):
    """:func:`candidate_image` of every (cells, label) of ``items``, one at a time (a generator of uint8
    (h, w, 3) arrays); the labelled top view under them is drawn once for the candidates that share their start
    and goal cells."""
    bases: dict = {}
    for cells, label in items:
        yield _candidate(maps, cells, label, start_cell, goal_cell, color, room_labels, max_side, bases)


def _candidate(maps, cells, label, start_cell, goal_cell, color, room_labels, max_side, bases) -> np.ndarray:
    if len(cells):
        start_cell = start_cell if start_cell is not None else cells[0]
        goal_cell = goal_cell if goal_cell is not None else cells[-1]
    long0 = max_side  # the fitted map's long side [px], at most max_side
    key = tuple(None if c is None else (int(c[0]), int(c[1])) for c in (start_cell, goal_cell))
    if key not in bases:
        bases[key] = _scaled_base(maps, max_side, room_labels, clear_of=(start_cell, goal_cell),
                                  clear_px=2.5 * max(3, round(long0 / 220)))
    base, s = bases[key]
    pil = base.copy()
    d = ImageDraw.Draw(pil)
    long = max(pil.size)
    width = max(3, round(long / 220))
    pts = _xy(cells, s)
    if len(pts) >= 4:
        d.line(pts, fill=color, width=width, joint="curve")
    if len(cells):
        _marker(d, start_cell, s, width * 2, START_RGB)
        _marker(d, goal_cell, s, width * 2, GOAL_RGB, square=True)
    font_px = max(16, long // 40)
    _scale_bar(d, pil.size, maps.grid.resolution / s, max(12, long // 60))
    return np.asarray(_header(pil, label, font_px))


def overview_image(maps, paths, *, room_labels: bool = True, max_side: int = max_side_default) -> np.ndarray:
    """All candidates in different colours with a legend.

    ``paths``: (label, cells, legend text) per candidate, drawn in :data:`CANDIDATE_RGB` order.
    """
    ends = (paths[0][1][0], paths[0][1][-1]) if paths and len(paths[0][1]) else ()
    pil, s = _scaled_base(maps, max_side, room_labels, clear_of=ends, clear_px=3.5 * max(2, round(max_side / 300)))
    d = ImageDraw.Draw(pil)
    long = max(pil.size)
    width = max(2, round(long / 300))
    for i, (_, cells, _) in enumerate(paths):
        off = (i - (len(paths) - 1) / 2) * width * 0.8  # side by side where paths share a corridor
        pts = _xy(cells, s, off)
        if len(pts) >= 4:
            d.line(pts, fill=CANDIDATE_RGB[i % len(CANDIDATE_RGB)], width=width, joint="curve")
    if paths and len(paths[0][1]):
        _marker(d, paths[0][1][0], s, width * 3, START_RGB)
        _marker(d, paths[0][1][-1], s, width * 3, GOAL_RGB, square=True)
    size = max(12, long // 60)
    _scale_bar(d, pil.size, maps.grid.resolution / s, size)
    f = font(size)
    lines = [(CANDIDATE_RGB[i % len(CANDIDATE_RGB)], f"{label}: {text}") for i, (label, _, text) in enumerate(paths)]
    lines += [(START_RGB, "start (circle)"), (GOAL_RGB, "goal (square)")] if paths else []
    if lines:  # the legend goes in a band below the map, never over it
        band = int(len(lines) * size * 1.4 + size)
        canvas = Image.new("RGB", (pil.size[0], pil.size[1] + band), (255, 255, 255))
        canvas.paste(pil, (0, 0))
        pil = canvas
        d = ImageDraw.Draw(pil)
        x, y = size, pil.size[1] - band + size // 2
        for col, text in lines:
            d.rectangle((x, y + size * 0.2, x + size, y + size * 0.9), fill=col)
            d.text((x + 1.5 * size, y), text, fill=(0, 0, 0), font=f)
            y += size * 1.4
    return np.asarray(pil)


def encode(img: np.ndarray, fmt: str = "png", *, quality: int = jpeg_quality_default,
           palette: bool = False) -> bytes:
    """PNG or JPEG bytes of an image; ``palette``: a PNG as a 256-colour palette PNG (see :func:`save_png`)."""
    buf = io.BytesIO()
    if fmt == "png":
        _png(Image.fromarray(img), buf, palette)
    else:
        Image.fromarray(img).save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def save_plan_pictures(plan, maps, outdir, *, max_side: int = max_side_default, room_labels: bool = True,
                       encoded: list[bytes] | None = None) -> list[Path]:
    """Write ``candidate_<id>.png`` for every candidate and ``overview.png``; stale candidate
    pictures of an earlier, larger plan are removed. ``encoded``: PNG bytes already made
    (the VLM's input), written as they are. Returns the paths written."""
    from ._io import write_bytes_atomic

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    shown = ("route", "frontier")  # the candidates the VLM is shown: their pictures are already encoded
    route_ids = [c.id for c in plan.candidates if c.kind in shown]
    for c in plan.candidates:
        target = outdir / f"candidate_{c.id}.png"
        if encoded is not None and c.kind in shown:
            write_bytes_atomic(target, encoded[route_ids.index(c.id)])
            written.append(target)
        else:
            label = f"path_{c.id}" if c.kind == "route" else f"path_{c.id} ({c.kind})"
            img = candidate_image(maps, c.path.cells, label=label, room_labels=room_labels, max_side=max_side)
            written.append(save_png(img, target, max_side=max_side, palette=True))
    items = [(f"path_{c.id}" + ("" if c.kind == "route" else f" ({c.kind})"), c.path.cells,
              f"{c.path.length_m:.1f} m via {', '.join(c.rooms[1:-1]) or 'direct'}") for c in plan.candidates]
    written.append(save_png(overview_image(maps, items, max_side=max_side), outdir / "overview.png", max_side=max_side,
                            palette=True))
    keep = {p.name for p in written}
    for old in outdir.glob("candidate_*.png"):
        if old.name not in keep:
            old.unlink()
    return written


def colour_mapped(values: np.ndarray, cmap: str) -> np.ndarray:
    """A field's values (float (H, W), clipped to [0, 1]) in a matplotlib colour map's colours (uint8 (H, W, 3)).

    The colour map's own lookup (value x takes entry floor(x N), 1.0 the last, as matplotlib does it), on uint8
    colours: the same picture as colouring the grid in floating point, in a tenth of the time.
    """
    lut = _colour_table(cmap)
    n = len(lut)
    return lut[np.minimum((np.clip(values, 0, 1) * n).astype(np.intp), n - 1)]


@lru_cache(maxsize=4)
def _colour_table(cmap: str) -> np.ndarray:
    from matplotlib import colormaps

    cm = colormaps[cmap]
    return (cm(np.arange(cm.N))[:, :3] * 255).astype(np.uint8)


def risk_field_image(G: np.ndarray, domain: np.ndarray, paths, *, chosen=None, labels: bool = True,
                     max_side: int = max_side_default) -> np.ndarray:
    """The risk field (the paper's Fig. 4) with candidate paths and the chosen one.

    ``G`` (H, W) in [0, 1] is drawn with the 'inferno' colour map inside the domain (grey
    outside); ``paths``: (label, cells) per candidate, drawn thin in white; ``chosen``:
    (label, cells) drawn thick in cyan, with start and goal marked.
    """
    rgb = colour_mapped(G, "inferno")
    rgb[~domain] = (90, 90, 90)
    pil = fit(rgb, max_side)
    s = pil.size[1] / G.shape[0]
    d = ImageDraw.Draw(pil)
    long = max(pil.size)
    for _, cells in paths:
        pts = _xy(cells, s)
        if len(pts) >= 4:
            d.line(pts, fill=(235, 235, 235), width=max(1, round(long / 600)))
    if chosen is not None:
        label, cells = chosen
        pts = _xy(cells, s)
        if len(pts) >= 4:
            d.line(pts, fill=(0, 230, 255), width=max(3, round(long / 250)), joint="curve")
            _marker(d, cells[0], s, max(4, long // 150), START_RGB)
            _marker(d, cells[-1], s, max(4, long // 150), GOAL_RGB, square=True)
    if chosen is not None and labels:
        return np.asarray(_header(pil, chosen[0], max(14, long // 40)))
    return np.asarray(pil)


def _figure(size_in: tuple[float, float]):
    """A matplotlib :class:`~matplotlib.figure.Figure` of ``size_in`` [inch] at 110 dpi, on its own Agg
    canvas: no pyplot, no global backend switch, safe in threads and beside a notebook's figures."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _png_of(fig, *, margins: tuple[float, float, float, float] | None = None) -> bytes:
    """The figure as PNG bytes; ``margins`` (left, right, bottom, top as shares of the figure) instead of
    matplotlib's tight layout, which measures every text twice (half a chart's time)."""
    if margins is None:
        fig.tight_layout()
    else:
        fig.subplots_adjust(left=margins[0], right=margins[1], bottom=margins[2], top=margins[3])
    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": PNG_LEVEL})
    return buf.getvalue()


def bar_chart_png(areas: list[str], methods: list[str], p_risk: dict, distance: dict) -> bytes:
    """P_risk and distance per method and area, two panels (matplotlib, PNG bytes).

    ``p_risk[area][method]`` and ``distance[area][method]`` [m] are the sums over the area's episodes.
    """
    fig = _figure((11, 4))
    axes = fig.subplots(1, 2)
    width = 0.8 / max(1, len(methods))
    x = np.arange(len(areas))
    for ax, data, title in ((axes[0], p_risk, "P_risk (sum over episodes)"), (axes[1], distance, "Distance [m] (sum over episodes)")):
        for i, m in enumerate(methods):
            ax.bar(x + (i - (len(methods) - 1) / 2) * width, [data[a].get(m, np.nan) for a in areas], width, label=m)
        ax.set_xticks(x, areas)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=8)
    # margins from the tick labels, not tight_layout (which draws every text twice: a third of the chart's time)
    left, gap = _left_margin(fig, axes[0]), _left_margin(fig, axes[1]) + 0.02
    right, bottom, top = 0.99, 0.1, 0.92
    width = (right - left - gap) / 2  # each panel's share of the figure's width
    fig.subplots_adjust(wspace=gap / width)
    return _png_of(fig, margins=(left, right, bottom, top))


_PARETO_MARGINS = (0.98, 0.1, 0.94)  # right, bottom, top: room for the x axis's label and the title


def _left_margin(fig, ax) -> float:
    """The left margin (share of the figure's width) the y axis's widest tick label and its label need."""
    labels = ax.yaxis.get_major_formatter().format_ticks(ax.get_yticks())
    chars = max((len(t) for t in labels), default=1)
    return min(0.3, (0.09 * chars + 0.45) / fig.get_figwidth())  # [in] per character at 10 pt, label and pads


def pareto_png(points: list[tuple[int, float, float]], front: list[int], marks: dict[str, tuple[float, float]], *,
               title: str = "", curve: list[tuple[float, float, str]] | None = None,
               budget: tuple[float, float] | None = None) -> bytes:
    """The price of privacy of one episode (matplotlib, PNG bytes).

    ``points``: every candidate as (id, distance [m], P_risk); ``front``: the ids on the
    Pareto front (no other candidate is both shorter and lower in P_risk); ``marks``:
    named methods (A*, the oracle, each selector) at (distance [m], P_risk); ``curve``:
    optional (distance [m], P_risk, label) points of a parameter sweep, joined by a line;
    ``budget``: (the detour budget R, its length R x the shortest feasible path [m]): a vertical line,
    paths to its right are over the budget.
    """
    fig = _figure((6.4, 4.6))
    ax = fig.subplots()
    if points:
        _, d, r = zip(*points)
        ax.scatter(d, r, s=36, c="#9aa5b1", label="candidates", zorder=2)
        for cid, dd, rr in points:
            ax.annotate(f"path_{cid}", (dd, rr), textcoords="offset points", xytext=(5, 4), fontsize=7, color="#52606d")
        fr = sorted((dd, rr) for cid, dd, rr in points if cid in front)
        if fr:
            ax.plot(*zip(*fr), "-", color="#3e4c59", lw=1.2, label="Pareto front", zorder=3)
    if curve:
        cd, cr, cl = zip(*curve)
        ax.plot(cd, cr, "--o", color="#7b2cbf", ms=4, lw=1.2, label="privacy-path sweep", zorder=3)
        for dd, rr, lab in curve:
            ax.annotate(lab, (dd, rr), textcoords="offset points", xytext=(4, -10), fontsize=7, color="#7b2cbf")
    others = ["s", "D", "^", "v", "P", "h"]
    for i, (name, (dd, rr)) in enumerate(marks.items()):  # A* and the oracle as rings, so a method on them shows
        if name in ("astar", "oracle"):
            col, size = ("#d64545", 260) if name == "astar" else ("#f0b429", 170)
            ax.scatter([dd], [rr], marker="o", s=size, facecolors="none", edgecolors=col, linewidths=2.2, label=name,
                       zorder=5)
        else:
            ax.scatter([dd], [rr], marker=others[i % len(others)], s=55, color=f"C{i % 10}", edgecolor="black",
                       linewidth=0.6, label=name, zorder=4)
    if budget is not None:
        ax.axvline(budget[1], ls=":", lw=1.4, color="#1f7a4d", label=f"detour budget {budget[0]:g}x "
                                                                        f"({budget[1]:.1f} m)", zorder=1)
    ax.margins(x=0.1)  # the candidates' names stay inside the axes (no tight layout makes room for them)
    ax.set_xlabel("distance [m]")
    ax.set_ylabel("P_risk")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    return _png_of(fig, margins=(_left_margin(fig, ax), *_PARETO_MARGINS))


ALIGN_FREE, ALIGN_OCCUPIED, ALIGN_UNKNOWN = (235, 235, 235), (60, 60, 60), (175, 175, 175)  #: the robot map's shades
ALIGN_WALL = (230, 60, 30)  #: the scan's walls over the robot map


def alignment_image(robot, walls_xy: np.ndarray, *, title: str = "", max_side: int = max_side_default) -> np.ndarray:
    """The robot map in grey with the scan's walls in colour, after alignment.

    Parameters
    ----------
    robot : GridMap
        The robot's map (:func:`panav.ingest.gridmap.load_map`), drawn on its own grid (image frame).
    walls_xy : ndarray of float, shape (N, 2)
        The scan's wall points [m] in the robot map's image frame (its origin, no yaw).
    title : str, keyword-only
        A line above the picture (the transform and its scores).

    Returns
    -------
    ndarray of uint8, shape (H', W', 3)
    """
    H, W = robot.values.shape
    img = np.empty((H, W, 3), np.uint8)
    img[...] = ALIGN_UNKNOWN
    img[robot.free] = ALIGN_FREE
    img[robot.occupied] = ALIGN_OCCUPIED
    ox, oy = robot.origin[:2]
    col = np.floor((walls_xy[:, 0] - ox) / robot.resolution).astype(np.int64)
    row = H - 1 - np.floor((walls_xy[:, 1] - oy) / robot.resolution).astype(np.int64)
    ok = (row >= 0) & (row < H) & (col >= 0) & (col < W)
    img[row[ok], col[ok]] = ALIGN_WALL
    pil = fit(img, max_side)
    if title:
        pil = _header(pil, title, max(12, pil.width // 60), legend=False)
    # the legend: what each colour is, in a strip below the map
    size = max(12, pil.width // 60)
    f = font(size)
    items = [(ALIGN_WALL, "the scan's walls, moved by the transform found"), (ALIGN_OCCUPIED, "robot map: occupied"),
             (ALIGN_FREE, "robot map: free"), (ALIGN_UNKNOWN, "robot map: unknown")]
    band = int(size * 1.8)
    out = Image.new("RGB", (pil.width, pil.height + band * len(items) + size // 2), (255, 255, 255))
    out.paste(pil, (0, 0))
    d = ImageDraw.Draw(out)
    for i, (rgb, text) in enumerate(items):
        y = pil.height + size // 2 + i * band
        d.rectangle((size, y, 2 * size, y + size), fill=tuple(int(v) for v in rgb), outline=(0, 0, 0))
        d.text((3 * size, y - size // 8), text, fill=(0, 0, 0), font=f)
    return np.asarray(out)


def simulation_png(rows: list[dict]) -> bytes:
    """Encounters (mean, 95 % interval) and travel time per policy, one group per building and scenario
    (``panav simulate``'s table rows; matplotlib, PNG bytes)."""
    fig = _figure((11, 4))
    groups = sorted({(r["building"], r["scenario"]) for r in rows})
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    width = 0.8 / max(1, len(policies))
    by = {(r["building"], r["scenario"], r["policy"]): r for r in rows}
    for ax, metric, unit in ((fig.add_subplot(1, 2, 1), "encounters", "encounters per trip"),
                             (fig.add_subplot(1, 2, 2), "travel_time_s", "travel time [s]")):
        for j, pol in enumerate(policies):
            xs, ys, lo, hi = [], [], [], []
            for i, g in enumerate(groups):
                r = by.get((*g, pol))
                if r is None:
                    continue
                xs.append(i + (j - (len(policies) - 1) / 2) * width)
                ys.append(r[metric])
                ci = r[metric + "_ci95"]
                lo.append(max(0.0, r[metric] - ci[0]))
                hi.append(max(0.0, ci[1] - r[metric]))
            ax.bar(xs, ys, width, yerr=[lo, hi], capsize=2, label=pol)
        ax.set_xticks(range(len(groups)), [f"{b}\n{s}" for b, s in groups], fontsize=7)
        ax.set_ylabel(unit)
    fig.axes[0].legend(fontsize=7)
    return _png_of(fig)


def replay_image(maps, robots: dict, people_xy: np.ndarray, seated_xy: np.ndarray, *, title: str = "",
                 max_side: int = max_side_default) -> np.ndarray:
    """One simulated trip replayed on the top view: the walkers' trails (blue, their last place a dot), the seated
    people (grey dots) and each policy's robot track (``robots``: label -> float (F, 2) [m], NaN off its way), with
    a legend band. ``people_xy``: float (F, P, 2) [m] of the same frames, NaN when not walking."""
    pil, s = _scaled_base(maps, max_side, True)
    d = ImageDraw.Draw(pil)
    long = max(pil.size)
    width = max(2, round(long / 350))
    g = maps.grid

    def px(xy):
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        x = (xy[:, 0] - g.origin_m[0]) / g.resolution * s
        y = (g.height - (xy[:, 1] - g.origin_m[1]) / g.resolution) * s
        return np.column_stack([x, y])

    P = people_xy.shape[1] if people_xy.ndim == 3 else 0
    for k in range(P):  # loop over walkers (a trail each)
        tr = people_xy[:, k]
        ok = np.isfinite(tr[:, 0])
        if ok.sum() >= 2:
            pts = [tuple(p) for p in px(tr[ok][:: max(1, int(ok.sum() // 200))])]
            d.line(pts, fill=(70, 120, 220), width=max(1, width // 2))
            x, y = pts[-1]
            d.ellipse((x - width, y - width, x + width, y + width), fill=(30, 70, 200))
    for x, y in px(seated_xy) if len(seated_xy) else []:
        d.ellipse((x - width, y - width, x + width, y + width), fill=(110, 110, 110))
    for i, (label, tr) in enumerate(robots.items()):
        ok = np.isfinite(np.asarray(tr)[:, 0])
        if ok.sum() >= 2:
            off = (i - (len(robots) - 1) / 2) * width * 0.9  # side by side where tracks share a corridor
            pts = [(x + off, y + off) for x, y in px(np.asarray(tr)[ok])]
            d.line(pts, fill=CANDIDATE_RGB[i % len(CANDIDATE_RGB)], width=width, joint="curve")
    size = max(12, long // 60)
    f = font(size)
    lines = [(CANDIDATE_RGB[i % len(CANDIDATE_RGB)], f"robot: {label}") for i, label in enumerate(robots)]
    lines += [((70, 120, 220), "walkers' trails (dot: last seen)"), ((110, 110, 110), "seated people")]
    band = int((len(lines) + (1 if title else 0)) * size * 1.4 + size)
    canvas = Image.new("RGB", (pil.size[0], pil.size[1] + band), (255, 255, 255))
    canvas.paste(pil, (0, 0))
    d = ImageDraw.Draw(canvas)
    x, y = size, pil.size[1] + size // 2
    if title:
        d.text((x, y), title, fill=(0, 0, 0), font=f)
        y += size * 1.4
    for col, text in lines:
        d.rectangle((x, y + size * 0.2, x + size, y + size * 0.9), fill=col)
        d.text((x + 1.5 * size, y), text, fill=(0, 0, 0), font=f)
        y += size * 1.4
    return np.asarray(canvas)


def replay_base(maps, *, max_side: int = max_side_default) -> tuple[np.ndarray, float]:
    """The top view with room names fitted to ``max_side`` px (RGB uint8 (h, w, 3)) and its scale [px per cell], for
    a replay drawn over it (world (x, y) [m] -> px: ((x - x0) / res * s, (H - (y - y0) / res) * s))."""
    pil, s = _scaled_base(maps, max_side, True)
    return np.asarray(pil), float(s)
