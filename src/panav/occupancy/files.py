"""Occupancy files: a YAML (or JSON) description of the day, and meeting-room calendars as iCalendar.

The file (its JSON Schema: ``panav/data/occupancy.schema.json``, documented on the docs' Occupancy
page)::

    day: typical            # start from the typical day of the floor's rooms (seeded), or: empty
    seed: 3
    seats: {office_1: 3, conferenceRoom_1: 12}     # desks / seats, over the typical ones
    presence: {"09:00": 0.8, "12:00": 0.4, "13:00": 0.8, "18:00": 0.1}   # share of desks occupied from then
    trip_rates: {WC: 0.5, pantry: 0.3}            # trips per present person per hour
    meetings:                                     # replace the typical day's meetings of their rooms
      - {room: conferenceRoom_1, start: "10:00", end: "10:55", people: 10, title: weekly}
    calendars:                                    # Outlook / Google exports (.ics), relative to this file
      - {file: boardroom.ics, room: conferenceRoom_1}   # every event of the file in this room
      - {file: all_rooms.ics}                     # each event in the room its LOCATION names

An event's room is matched by name, case, spaces, ``-`` and ``_`` ignored (``Conference Room 1``
is ``conferenceRoom_1``). Its head count is its attendees plus the organiser (6 when it lists
none). Only the time of day is used; ``date: 2026-12-21`` in the file keeps the events of that day.
A bad entry is an :class:`~panav.errors.InputError` naming it; an event with no start, or in no
known room, is skipped and counted in a warning.
"""
from __future__ import annotations

import datetime as _dt
import os
import re
import warnings
from pathlib import Path

from .._io import load_structured
from ..errors import DataFormatError, InputError, PanavWarning
from .model import Meeting, Occupancy, clock, typical_day

KEYS = {"day", "seed", "seats", "presence", "trip_rates", "meetings", "calendars", "date"}
default_people = 6  # an event that lists no attendees
max_meetings = 10_000


class CalendarWarning(PanavWarning):
    """Events of a calendar were skipped (no start, no known room)."""


def _key(name: str) -> str:
    return re.sub(r"[\s_\-]+", "", str(name)).lower()


def _room(name, rooms: dict, where: str) -> str:
    found = {_key(r): r for r in rooms}.get(_key(name))
    if found is None:
        close = sorted(rooms, key=lambda r: -len(set(_key(r)) & set(_key(name))))[:3]
        raise InputError(f"{where}: no room named {str(name)[:60]!r}", hint=f"rooms such as {', '.join(close)}")
    return found


def read_calendar(path: str | os.PathLike, rooms: dict, *, room: str | None = None,
                  date: _dt.date | None = None) -> tuple[list[Meeting], int]:
    """The meetings of an iCalendar file (``.ics``) and how many events were skipped.

    Parameters
    ----------
    path : path-like
    rooms : mapping of str to str
        The floor's rooms (name -> type): an event's LOCATION is matched to one (see the module docstring).
    room : str, optional, keyword-only
        Put every event in this room instead.
    date : datetime.date, optional, keyword-only
        Keep only the events of this day.
    """
    try:
        import icalendar
    except ImportError as exc:  # pragma: no cover - a dependency of panav[sim]
        raise InputError("reading calendars needs icalendar", hint="pip install 'panav[sim]'") from exc
    path = Path(path)
    if not path.is_file():
        raise InputError(f"calendar not found: {path}")
    try:
        cal = icalendar.Calendar.from_ical(path.read_bytes())
    except Exception as exc:  # icalendar raises ValueError and others on malformed files
        why = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise DataFormatError(f"{path}: not an iCalendar file ({why})", hint="export the calendar as .ics") from None
    keyed = {_key(r): r for r in rooms}
    out, skipped = [], 0
    for ev in cal.walk("VEVENT"):
        start, end = ev.get("DTSTART"), ev.get("DTEND")
        if start is None:
            skipped += 1
            continue
        s = start.dt
        e = end.dt if end is not None else None
        if not isinstance(s, _dt.datetime):  # an all-day event holds no meeting
            skipped += 1
            continue
        if date is not None and s.date() != date:
            continue
        if e is None:
            dur = ev.get("DURATION")
            e = s + (dur.dt if dur is not None else _dt.timedelta(hours=1))
        where = room or keyed.get(_key(str(ev.get("LOCATION", ""))))
        if where is None:
            skipped += 1
            continue
        att = ev.get("ATTENDEE")
        n = (len(att) if isinstance(att, list) else 1) + 1 if att is not None else default_people
        t0 = s.hour * 3600.0 + s.minute * 60.0 + s.second
        t1 = t0 + max(60.0, (e - s).total_seconds())
        out.append(Meeting(where, t0, t1, int(n), str(ev.get("SUMMARY", ""))[:80]))
    if skipped:
        warnings.warn(CalendarWarning(f"{path}: {skipped} event(s) skipped (all-day, no start, or in no known room)"),
                      stacklevel=2)
    return out, skipped


def load_occupancy(path: str | os.PathLike, rooms, *, seed: int | None = None) -> Occupancy:
    """The occupancy a file describes, over the typical day of ``rooms`` (see the module docstring).

    Parameters
    ----------
    path : path-like
        ``.yaml``, ``.yml`` or ``.json``.
    rooms : iterable of (str, str, float)
        The floor's rooms: name, type, area [m2] (:func:`panav.occupancy.bundle_rooms`).
    seed : int, optional, keyword-only
        Overrides the file's ``seed``.
    """
    path = Path(path)
    data = load_structured(path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: an occupancy file is a mapping (day, seats, meetings, ...)")
    bad = sorted(set(data) - KEYS)
    if bad:
        raise InputError(f"{path}: unknown key(s) {', '.join(map(str, bad))}", hint=f"known: {', '.join(sorted(KEYS))}")
    rooms = list(rooms)
    s = data.get("seed", 0) if seed is None else seed
    if not isinstance(s, int) or isinstance(s, bool):
        raise InputError(f"{path}: seed must be an integer")
    day = data.get("day", "typical")
    if day not in ("typical", "empty"):
        raise InputError(f"{path}: day must be typical or empty, got {str(day)[:30]!r}")
    occ = typical_day(rooms, seed=s)
    if day == "empty":
        occ = Occupancy(occ.room_types, {r: 0 for r in occ.seats}, presence=((0, 0.0),), trip_rates={}, seed=s,
                        source=str(path))
    types = occ.room_types
    seats = dict(occ.seats)
    for name, n in (data.get("seats") or {}).items():
        if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= 1000:
            raise InputError(f"{path}: seats of {name}: a whole number 0-1000, got {str(n)[:20]!r}")
        seats[_room(name, types, f"{path}: seats")] = n
    presence = occ.presence
    if data.get("presence") is not None:
        steps = []
        for t, share in dict(data["presence"]).items():
            if not isinstance(share, (int, float)) or isinstance(share, bool) or not 0 <= share <= 1:
                raise InputError(f"{path}: presence at {t}: a share 0-1, got {str(share)[:20]!r}")
            steps.append((clock(t) / 3600.0, float(share)))
        presence = tuple(sorted(steps))
    rates = dict(occ.trip_rates)
    for purpose, r in (data.get("trip_rates") or {}).items():
        if purpose not in ("WC", "pantry", "lobby", "copyRoom", "office"):
            raise InputError(f"{path}: trip_rates: unknown destination {str(purpose)[:30]!r}",
                             hint="WC, pantry, lobby, copyRoom or office")
        if not isinstance(r, (int, float)) or isinstance(r, bool) or not 0 <= r <= 60:
            raise InputError(f"{path}: trip_rates.{purpose}: trips per person per hour 0-60, got {str(r)[:20]!r}")
        rates[purpose] = float(r)
    date = data.get("date")
    if date is not None and not isinstance(date, _dt.date):
        try:
            date = _dt.date.fromisoformat(str(date))
        except ValueError:
            raise InputError(f"{path}: date must be YYYY-MM-DD, got {str(date)[:30]!r}") from None
    given: list[Meeting] = []
    for i, m in enumerate(data.get("meetings") or []):
        where = f"{path}: meetings[{i}]"
        if not isinstance(m, dict) or not {"room", "start", "end"} <= set(m):
            raise InputError(f"{where}: needs room, start and end (people: optional, default {default_people})")
        t0, t1 = clock(m["start"]), clock(m["end"])
        if t1 <= t0:
            raise InputError(f"{where}: ends at or before it starts")
        n = m.get("people", default_people)
        if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n <= 1000:
            raise InputError(f"{where}: people must be a whole number 0-1000")
        given.append(Meeting(_room(m["room"], types, where), t0, t1, n, str(m.get("title", ""))[:80]))
    for i, c in enumerate(data.get("calendars") or []):
        if not isinstance(c, dict) or "file" not in c:
            raise InputError(f"{path}: calendars[{i}] needs file (and optionally room)")
        room = _room(c["room"], types, f"{path}: calendars[{i}]") if c.get("room") else None
        found, _ = read_calendar(path.parent / str(c["file"]), types, room=room, date=date)
        given += found
    if len(given) > max_meetings:
        raise InputError(f"{path}: {len(given)} meetings; at most {max_meetings}")
    held = {m.room for m in given}
    meetings = tuple(sorted([m for m in occ.meetings if m.room not in held] + given,
                            key=lambda m: (m.start_s, m.room)))
    return Occupancy(types, seats, presence=presence, trip_rates=rates, meetings=meetings, seed=s, source=str(path))
