"""panav's exceptions, warnings and process exit statuses.

Library code raises a :class:`PanavError` subclass; the CLI maps each class to one
line on stderr and one :class:`ExitStatus` (tracebacks only with ``--debug``).
"""
from __future__ import annotations

import enum


class ExitStatus(enum.IntEnum):
    """Process exit codes of the ``panav`` command."""

    OK = 0
    ERROR = 1  #: unexpected internal error (a bug: please report it)
    BAD_INPUT = 2  #: a user's mistake: bad path, malformed file, bad option, unknown room
    NO_ROUTE = 3  #: no route between the requested rooms, or it cannot be realised
    VLM_FAILURE = 4  #: the VLM server failed or gave too few valid votes
    INTERRUPTED = 130  #: Ctrl-C


class PanavError(Exception):
    """Base class of every error panav raises on purpose.

    Parameters
    ----------
    message : str
        One line saying what went wrong.
    hint : str, optional
        A suggestion for the user ("did you mean office_3?").
    """

    exit_status = ExitStatus.ERROR

    def __init__(self, message: str, *, hint: str | None = None):
        super().__init__(message)
        self.message = message
        self.hint = hint

    def __str__(self) -> str:  # one line, hint appended
        return f"{self.message} ({self.hint})" if self.hint else self.message


class InputError(PanavError):
    """A user's mistake: missing path, bad option value, unknown name."""

    exit_status = ExitStatus.BAD_INPUT


class DataFormatError(InputError):
    """A file is not in the format it claims to be, or cannot be read."""


class EmptyDataError(InputError):
    """A source holds no usable points (empty area, room with no valid rows)."""


class RoomsNotFoundError(EmptyDataError):
    """``--rooms auto`` found no region large enough for a room; ``maps`` holds the maps it looked at (the first
    pass's :class:`~panav.maps.MetricMaps`), for the diagnostic pictures."""

    maps = None


class UnknownRoomError(InputError):
    """A room name that the scene does not have."""


class NoRouteError(PanavError):
    """No route exists between two rooms, or it cannot be realised on the map."""

    exit_status = ExitStatus.NO_ROUTE


class NoTransitRouteError(NoRouteError):
    """The rooms connect, if at all, only through rooms that are not transit rooms (hallways): no route of the
    paper's kind exists between them."""


class UnrealisedRouteError(NoRouteError):
    """Routes of the rooms' graph join the rooms, but none can be realised on the map (a blocked passage, a room
    cut in two)."""


class VLMError(PanavError):
    """The VLM backend failed (unreachable, too few valid votes)."""

    exit_status = ExitStatus.VLM_FAILURE


class PanavWarning(UserWarning):
    """Base class of panav's warnings (the CLI prints them as one line each)."""


class CacheWarning(PanavWarning):
    """panav's cache cannot be used (read-only, a file, full): the work goes on without it."""


class OutputError(PanavError):
    """An output cannot be written: no space left, a read-only file system (the message names the folder)."""

    exit_status = ExitStatus.BAD_INPUT


class MalformedRowsWarning(PanavWarning):
    """Rows of a data file were skipped (file, line numbers and count in the message)."""


class UnassignedPointsWarning(PanavWarning):
    """Points of a scan fell outside every room polygon (beyond the tolerance)."""


def check_number(name: str, value, *, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
                 hi_open: bool = False, unit: str = "") -> float:
    """``value`` as a float if it is a finite number in range, else InputError naming ``name`` (the option).

    ``lo``/``hi``: bounds (None: unbounded); ``lo_open``/``hi_open``: exclude the bound.
    """
    import math

    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and not isinstance(value, bool)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        rng = ("(" if lo_open else "[") + ("-inf" if lo is None else f"{lo:g}") + ", " + \
              ("inf" if hi is None else f"{hi:g}") + (")" if hi_open or hi is None else "]")
        raise InputError(f"{name} must be a finite number in {rng}{' ' + unit if unit else ''}, got {value!r}")
    return v
