"""Small array helpers that numpy's general path makes slow.

``a.min(axis=0)`` on a tall (N, k) array walks it row by row (numpy 2.4: about 25 ms for a million float32 rows of
three columns); one reduction per column reads each column with the contiguous, vectorised loop (about 1 ms). A
cloud's bounds are taken on every build, so the per-column form is used where the arrays are tall.
"""
from __future__ import annotations

import numpy as np


def column_min(a: np.ndarray) -> np.ndarray:
    """The minimum of each column of ``a`` (shape (N, k), N >= 1): ``a.min(axis=0)``, same dtype and NaNs."""
    return np.array([a[:, k].min() for k in range(a.shape[1])], dtype=a.dtype)


def column_max(a: np.ndarray) -> np.ndarray:
    """The maximum of each column of ``a`` (shape (N, k), N >= 1): ``a.max(axis=0)``, same dtype and NaNs."""
    return np.array([a[:, k].max() for k in range(a.shape[1])], dtype=a.dtype)
