"""E57 (ASTM E2807), the exchange format of terrestrial scanners (Leica, Faro, NavVis, Matterport exports).

Read through pye57 (libE57Format; the extra ``panav[e57]``): every scan of the file, each
in cartesian or spherical coordinates and moved by its pose into the file's frame; colour
(scaled by the file's colour limits) and intensity where the scans have them; points
whose invalid state is set (no return) are skipped and counted.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import DataFormatError, InputError
from .._limits import require_memory
from .raw import RawCloud, pose_problem


def _limits(header, name: str, default: tuple[float, float]) -> tuple[float, float]:
    """The (min, max) a scan declares for a field group (``colorLimits``, ``intensityLimits``), or ``default``."""
    try:
        node = header.node[name]
        keys = ("colorRedMinimum", "colorRedMaximum") if name == "colorLimits" else ("intensityMinimum",
                                                                                      "intensityMaximum")
        return float(node[keys[0]].value()), float(node[keys[1]].value())
    except Exception:  # the group is optional in E57
        return default


bytes_per_point = 96  # [bytes] what reading takes per point (pye57's float64 columns, the cloud's copies)


def _check_pose(path: Path, i: int, header) -> None:
    """Refuse a scan pose that is no rigid motion (:func:`panav.ingest.raw.pose_problem`)."""
    try:
        q, t = header.rotation, header.translation
    except Exception:  # no pose: the identity
        return
    why = pose_problem(q, t)
    if why:
        raise DataFormatError(f"{path.name}: scan {i + 1}'s pose is no rigid motion: {why}",
                              hint="fix the scan's pose in the E57 (a unit quaternion, finite translation)")


def read_e57(path: str | Path) -> RawCloud:
    """Read every scan of an E57 file into one cloud in the file's frame.

    Returns
    -------
    RawCloud
        ``rgb`` uint8 when every scan has colour; ``intensity`` normalised to 0-1 by each
        scan's limits when every scan has it.

    Raises
    ------
    InputError
        pye57 is not installed (``pip install 'panav[e57]'``).
    DataFormatError
        Not a readable E57 file, or one with no scan.
    """
    path = Path(path)
    try:
        import pye57
    except ImportError as exc:
        raise InputError("reading E57 needs pye57", hint="pip install 'panav[e57]'") from exc
    try:
        e57 = pye57.E57(str(path))
    except Exception as exc:  # libE57Format's own exception types
        why = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path}: not a readable E57 file ({why})") from None
    try:
        n = e57.scan_count
        if n == 0:
            raise DataFormatError(f"{path.name}: the E57 file holds no scan")
        xyz, rgb, inten, invalid, notes = [], [], [], 0, []
        total = sum(int(e57.get_header(i).point_count) for i in range(n))
        require_memory(total * bytes_per_point, what=f"{path.name}: {total:,} points",
                       hint="a smaller or subsampled scan")
        for i in range(n):  # loop over scans, each read whole
            header = e57.get_header(i)
            _check_pose(path, i, header)
            fields = set(header.point_fields)
            data = e57.read_scan(i, intensity="intensity" in fields, colors="colorRed" in fields,
                                 transform=True, ignore_missing_fields=True)
            got = len(data["cartesianX"])
            invalid += int(header.point_count) - got
            xyz.append(np.column_stack([data["cartesianX"], data["cartesianY"], data["cartesianZ"]]))
            if "colorRed" in data:
                lo, hi = _limits(header, "colorLimits", (0.0, 255.0))
                c = np.column_stack([data["colorRed"], data["colorGreen"], data["colorBlue"]]).astype(np.float64)
                rgb.append(np.clip((c - lo) / max(hi - lo, 1e-12) * 255.0, 0, 255).round().astype(np.uint8))
            else:
                rgb.append(None)
            if "intensity" in data:
                lo, hi = _limits(header, "intensityLimits", (0.0, 1.0))
                inten.append((np.asarray(data["intensity"], np.float64) - lo) / max(hi - lo, 1e-12))
            else:
                inten.append(None)
    except InputError:
        raise
    except Exception as exc:
        why = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(f"{path}: an E57 scan could not be read ({why})") from None
    finally:
        e57.close()
    if n > 1:
        notes.append(f"{path.name}: {n} scans merged, each moved by its pose into the file's frame")
    if invalid:
        notes.append(f"{path.name}: {invalid:,} points with an invalid state (no return) skipped")
    cloud_rgb = np.concatenate(rgb) if all(c is not None for c in rgb) else None
    cloud_i = np.concatenate(inten) if all(c is not None for c in inten) else None
    return RawCloud(np.concatenate(xyz).astype(np.float64), cloud_rgb, cloud_i, {}, None, invalid, notes)
