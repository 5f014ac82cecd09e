"""A robot's own 2-D map: a Nav2 / ROS map_server map (``map.yaml`` + ``map.pgm`` or ``.png``).

The YAML gives ``image`` (relative to the YAML's folder), ``resolution`` [m/pixel],
``origin`` [x, y, yaw] (the pose [m, m, rad] of the image's lower-left pixel), ``negate``,
``occupied_thresh``, ``free_thresh`` and ``mode`` (``trinary``, ``scale`` or ``raw``). Each
pixel is read as map_server reads it:

* shade = the mean of its red, green and blue / 255 (in ``trinary``, an alpha channel is
  averaged in as a fourth: opaque counts as white, transparent as black); occupancy p = 1 - shade (``negate: 1``: p = shade);
* ``trinary``: p >= occupied_thresh is occupied (100), p <= free_thresh free (0), else
  unknown (-1); ``scale``: the same, values between them scaled to 1-99, transparent
  pixels unknown; ``raw``: the pixel value itself, 0-100, anything else unknown.

As Nav2's static costmap layer reads them (its default ``trinary_costmap``), values
0-99 are free and 100 occupied.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFormatError, InputError, PanavWarning

MODES = ("trinary", "scale", "raw")  #: map_server's image modes
OCCUPIED, FREE, UNKNOWN = 100, 0, -1  #: map_server's cell values
max_map_pixels = 400_000_000  # a 20 km x 20 km floor at 1 m, or 1 km x 1 km at 5 cm
max_yaml_bytes = 64 * 1024  # [bytes] a map.yaml is a few hundred bytes
max_resolution_m = 1.0  # [m/pixel] a coarser map is no floor map (map_saver writes 0.01-0.1)
bytes_per_pixel_read = 48  # [bytes] decoding a pixel (its bands as float64, the shade, the values)
alpha_warn_share = 0.01  # [1] of the pixels: alpha turning more of them from unknown to free is warned of


map_saver_unknown = 205  #: the grey map_saver writes for unknown cells
map_saver_free_thresh = 0.196  #: the free_thresh at which map_server reads 205 as unknown ((255 - 205) / 255 = 0.196)


class MapSaverWarning(PanavWarning):
    """A map saved by Nav2's map_saver before its 2025 fix (Humble, Iron: ``free_thresh: 0.25``) holds unknown as
    205, which map_server then reads as free; panav reads it as unknown (``--strict-map``: as map_server does)."""


class MapAlphaWarning(PanavWarning):
    """An opaque alpha channel, averaged in as map_server does in ``trinary`` mode, turns grey
    (unknown) pixels into free ones; map_saver writes no alpha, so the image was made elsewhere."""


@dataclass(frozen=True)
class GridMap:
    """A map_server map as the robot's map server publishes it.

    Attributes
    ----------
    path : str
        The YAML file.
    image_path : str
        The image it names.
    resolution : float
        Cell side [m].
    origin : tuple of float
        (x [m], y [m], yaw [rad]) of the lower-left corner of the image.
    values : ndarray of int8, shape (H, W)
        map_server's cell values, row 0 the image's top row: 100 occupied, 0 free, -1
        unknown (``scale``: 1-99 between; ``raw``: 0-100).
    negate : int
    occupied_thresh, free_thresh : float
    mode : str
    """

    path: str
    image_path: str
    resolution: float
    origin: tuple[float, float, float]
    values: np.ndarray
    negate: int = 0
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196
    mode: str = "trinary"

    @property
    def free(self) -> np.ndarray:
        """bool (H, W): cells a robot may drive (values 0-99, as Nav2's static layer reads them)."""
        return (self.values >= 0) & (self.values < OCCUPIED)

    @property
    def occupied(self) -> np.ndarray:
        """bool (H, W): cells of value 100."""
        return self.values >= OCCUPIED

    @property
    def unknown(self) -> np.ndarray:
        """bool (H, W): cells of value -1."""
        return self.values < 0

    def to_dict(self) -> dict:
        """What scene.json records of the input map (no pixels)."""
        return {"yaml": self.path, "image": self.image_path, "resolution": self.resolution,
                "origin": [float(v) for v in self.origin], "negate": self.negate,
                "occupied_thresh": self.occupied_thresh, "free_thresh": self.free_thresh, "mode": self.mode,
                "shape": [int(v) for v in self.values.shape]}


def decode_map_image(img: np.ndarray, *, mode: str = "trinary", negate: int = 0, occupied_thresh: float = 0.65,
                     free_thresh: float = 0.196) -> np.ndarray:
    """map_server's cell values (int8 (H, W)) of an image (uint8 (H, W), (H, W, 3) or (H, W, 4)).

    See the module docstring for the rules.
    """
    a = np.asarray(img)
    if a.dtype != np.uint8:
        a = (a.astype(np.float64) / (65535.0 if a.max(initial=0) > 255 else 255.0) * 255.0).round().astype(np.uint8)
    alpha = None
    if a.ndim == 3:
        if a.shape[2] in (2, 4):
            alpha = a[..., -1].astype(np.float64)
            colour = a[..., :-1].astype(np.float64)
        else:
            colour = a.astype(np.float64)
        chans = [colour[..., k] for k in range(colour.shape[2])]
        if len(chans) == 1:  # grey: map_server reads red = green = blue = the grey
            chans = chans * 3
        if mode == "trinary" and alpha is not None:  # averaged in as a fourth channel (opaque 255, as white)
            chans.append(alpha)
        shade = sum(chans) / len(chans) / 255.0
    else:
        shade = a.astype(np.float64) / 255.0
    out = np.full(shade.shape, UNKNOWN, np.int8)
    if mode == "raw":
        v = np.round(shade * 255.0)
        ok = v <= 100
        out[ok] = v[ok].astype(np.int8)
        return out
    occ = shade if negate else 1.0 - shade
    if mode == "scale":
        mid = (occ > free_thresh) & (occ < occupied_thresh)
        out[mid] = np.rint((occ[mid] - free_thresh) / (occupied_thresh - free_thresh) * 99.0).clip(1, 99).astype(np.int8)
    out[occ >= occupied_thresh] = OCCUPIED
    out[occ <= free_thresh] = FREE
    if mode == "scale" and alpha is not None:
        out[alpha < 255] = UNKNOWN
    return out


def _number(path: Path, d: dict, key: str, default=None, *, lo=None, hi=None) -> float:
    v = d.get(key, default)
    if v is None:
        raise DataFormatError(f"{path.name}: a map_server map needs '{key}'")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise DataFormatError(f"{path.name}: '{key}' must be a number, got {v!r}") from None
    if not math.isfinite(f) or (lo is not None and f < lo) or (hi is not None and f > hi):
        raise DataFormatError(f"{path.name}: '{key}' = {f:g} is out of range")
    return f


def _negate(path: Path, v) -> int:
    """map_server's ``negate``: the integer 0 or 1 (yaml-cpp's ``as<int>``: 0.5 or true are refused, as there)."""
    if isinstance(v, bool) or not (isinstance(v, int) or (isinstance(v, str) and v.strip() in ("0", "1"))) \
            or int(v) not in (0, 1):
        raise DataFormatError(f"{path.name}: 'negate' must be 0 or 1, got {v!r} (map_server refuses it too)")
    return int(v)


def _warn_alpha(image: Path, arr: np.ndarray, values: np.ndarray, **thresholds) -> None:
    """Warn when the alpha channel alone makes unknown pixels free (see :class:`MapAlphaWarning`)."""
    import warnings

    without = decode_map_image(arr[..., :-1] if arr.shape[2] == 4 else arr[..., 0], mode="trinary", **thresholds)
    turned = (values == FREE) & (without == UNKNOWN)
    if turned.mean() > alpha_warn_share:
        warnings.warn(f"{image.name}: its alpha channel, averaged in as map_server does in trinary mode, turns "
                      f"{turned.mean():.0%} of the pixels from unknown to free (grey outside the walls becomes floor); "
                      "save the image without alpha, as map_saver does", MapAlphaWarning,
                      stacklevel=3)


IMAGE_SUFFIXES = (".pgm", ".png", ".ppm", ".pbm", ".bmp", ".jpg", ".jpeg", ".tif", ".tiff")  #: a map's image, not its YAML


def load_map(path: str | os.PathLike, *, strict: bool = False, max_pixels: int | None = None,
             too_big_hint: str | None = None) -> GridMap:
    """Read a map_server map (YAML + image), as map_server would.

    One exception, unless ``strict``: a ``trinary`` map whose ``free_thresh`` lies above
    :data:`map_saver_free_thresh` and whose image holds the grey 205 is map_saver's legacy (Nav2 Humble and Iron
    wrote ``free_thresh: 0.25`` beside unknown cells of 205, slam_toolbox issue 587, Nav2 PR 5278): map_server reads
    those cells as free; panav reads them as unknown and warns (:class:`MapSaverWarning`), so the map builds as the
    same map saved with 0.196. ``max_pixels``: a larger image is refused from its header (``too_big_hint`` says
    what to do), before it is decoded.

    Raises
    ------
    InputError
        The file or its image is missing.
    DataFormatError
        A malformed YAML, an unknown mode, thresholds out of order, an unreadable image.
    """
    from .._io import load_structured

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such file: {path}")
    if path.suffix.lower() in IMAGE_SUFFIXES:  # the map's picture, not the map: its YAML says how to read it
        beside = sorted(p.name for p in path.parent.glob("*.yaml"))[:3]
        raise InputError(f"{path.name} is the map's image; give its YAML (map_server's description of it: resolution, "
                         "origin, thresholds)", hint=f"e.g. {path.parent / beside[0]}" if beside else
                         "map_saver writes NAME.yaml beside NAME.pgm")
    d = load_structured(path, max_bytes=max_yaml_bytes)
    if not isinstance(d, dict) or "image" not in d:
        raise DataFormatError(f"{path.name}: not a map_server map (no 'image' entry)",
                              hint="a Nav2 map YAML has image, resolution, origin, negate, occupied_thresh, free_thresh")
    res = _number(path, d, "resolution", lo=1e-4)
    if res > max_resolution_m:
        raise DataFormatError(f"{path.name}: 'resolution' is {res:g} m per pixel; a floor map's is at most "
                              f"{max_resolution_m:g} (map_saver writes 0.05)", hint="resolution is metres per pixel")
    origin = d.get("origin", [0.0, 0.0, 0.0])
    if not isinstance(origin, (list, tuple)) or len(origin) not in (2, 3):
        raise DataFormatError(f"{path.name}: 'origin' must be [x, y, yaw], got {origin!r}")
    try:
        ox, oy, yaw = (float(v) for v in (*origin, 0.0)[:3])
    except (TypeError, ValueError):
        raise DataFormatError(f"{path.name}: 'origin' must be numbers [x, y, yaw], got {origin!r}") from None
    if not all(math.isfinite(v) and abs(v) < 1e7 for v in (ox, oy, yaw)):
        raise DataFormatError(f"{path.name}: 'origin' must be finite metres and radians, got {origin!r}")
    mode = str(d.get("mode", "trinary")).lower()
    if mode not in MODES:
        raise DataFormatError(f"{path.name}: unknown mode '{mode}'", hint=f"one of {', '.join(MODES)}")
    negate = _negate(path, d.get("negate", 0))
    occ = _number(path, d, "occupied_thresh", 0.65, lo=0.0, hi=1.0)
    free = _number(path, d, "free_thresh", 0.196, lo=0.0, hi=1.0)
    if not free < occ:
        raise DataFormatError(f"{path.name}: free_thresh ({free:g}) must be below occupied_thresh ({occ:g})")
    image = Path(str(d["image"]))
    image = image if image.is_absolute() else path.parent / image
    if not image.is_file():
        if image.exists():
            raise DataFormatError(f"{path.name}: its image {image} is not a regular file",
                                  hint="'image' names the PGM or PNG map_saver wrote")
        raise InputError(f"{path.name}: its image {image} does not exist",
                         hint="'image' is relative to the YAML file's folder")
    from PIL import Image

    Image.MAX_IMAGE_PIXELS = max_map_pixels
    try:
        with Image.open(image) as im:
            if im.width * im.height > max_map_pixels:
                raise DataFormatError(f"{image.name}: {im.width} x {im.height} pixels is more than panav maps "
                                      f"({max_map_pixels:,})")
            if max_pixels is not None and im.width * im.height > max_pixels:
                area = im.width * im.height * res * res
                raise InputError(f"{image.name}: a {im.width:,} x {im.height:,} map ({area:,.0f} m2 at {res:g} m) is "
                                 f"more than one building's floor ({max_pixels:,} cells)", hint=too_big_hint)
            from .._limits import require_memory

            require_memory(im.width * im.height * (bytes_per_pixel_read + 8 * len(im.getbands())),
                           what=f"{image.name}: a {im.width:,} x {im.height:,} map",
                           hint="crop the map to the building, or save it coarser")
            if im.mode in ("P", "PA"):
                im = im.convert("RGBA")
            elif im.mode in ("I;16", "I;16B", "I"):
                im = im.point(lambda v: v / 256).convert("L") if im.mode != "I" else im.convert("L")
            arr = np.asarray(im)
    except (InputError, MemoryError):
        raise
    except Exception as exc:  # PIL's many errors on a malformed image (OSError, ValueError, SyntaxError, ...)
        why = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{image.name}: not a readable map image ({why})") from None
    values = decode_map_image(arr, mode=mode, negate=negate, occupied_thresh=occ, free_thresh=free)
    if mode == "trinary" and not negate and not strict and free > map_saver_free_thresh + 1e-9:
        legacy = (arr == map_saver_unknown) if arr.ndim == 2 else \
            (arr[..., :min(3, arr.shape[2])] == map_saver_unknown).all(axis=2)
        turned = legacy & (values == FREE)
        if turned.any():
            import warnings

            values = values.copy()
            values[turned] = UNKNOWN
            warnings.warn(MapSaverWarning(
                f"{path.name}: free_thresh {free:g} reads map_saver's unknown grey (205) as free, as map_server does "
                f"({turned.mean():.0%} of the pixels): a map saved by Nav2 Humble or Iron; panav reads them as unknown "
                f"(set free_thresh: 0.196 in {path.name} so that map_server does too, or --strict-map to read them as "
                "free)"), stacklevel=2)
    if mode == "trinary" and arr.ndim == 3 and arr.shape[2] in (2, 4):
        _warn_alpha(image, arr, values, negate=negate, occupied_thresh=occ, free_thresh=free)
    return GridMap(str(path), str(image), res, (ox, oy, yaw), values, negate, occ, free, mode)
