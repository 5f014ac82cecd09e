"""Who is where when: an office day as seats, presence, meetings and trips.

The model is per room. Offices and open spaces have **seats** (desks); a share of them is
occupied by the hour (**presence**, a step curve over the day). People at their desks make
**trips** at a rate per hour (to the WC, the pantry or kitchen, the lobby, another office),
stay a while and walk back. **Meetings** hold a room from a start to an end with a head count:
their people walk in from the offices shortly before the start and back out right after the end,
the one moment of the day when many people cross the corridors at once.

Times are seconds since midnight [s] (``"10:55"`` is 39300 s); :func:`clock` and :func:`hhmm`
convert. The default is :func:`typical_day`, drawn from the room types and areas with a seed;
:func:`panav.occupancy.files.load_occupancy` reads a YAML file (and iCalendar exports of the
meeting rooms' calendars) over it.

:meth:`Occupancy.trips` draws the concrete trips of a time window (what a simulation runs, seeded);
:meth:`Occupancy.expected_trips` gives what a schedule lets a planner expect (the meetings' trips
with their times, the background trips as rates), and :meth:`Occupancy.present` the expected
people in a room at a time.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError

DESK_TYPES = ("office", "openspace")  #: rooms whose seats are desks
MEETING_TYPES = ("conferenceRoom", "auditorium")  #: rooms that hold meetings
TRIP_TYPES = {"WC": "WC", "pantry": "pantry", "lobby": "lobby", "lounge": "pantry", "copyRoom": "copyRoom"}

desk_area_m2 = 9.0  # [m2] office floor per desk
max_desks_per_office = 4
meeting_area_m2 = 2.5  # [m2] conference floor per seat
max_meeting_seats = 16
walk_in_s = (30.0, 150.0)  # [s] before a meeting's start, its people set off (uniform)
walk_out_s = (0.0, 120.0)  # [s] after a meeting's end, its people set off (uniform)
dwell_s = {"WC": (120.0, 300.0), "pantry": (180.0, 600.0), "lobby": (60.0, 240.0), "copyRoom": (60.0, 180.0),
           "office": (120.0, 480.0)}  # [s] time spent at a trip's destination (uniform)

#: share of desks occupied, from each hour (a step curve) [0-1]
PRESENCE = ((0, 0.0), (7, 0.1), (8, 0.35), (9, 0.8), (10, 0.85), (12, 0.5), (13, 0.75), (14, 0.85), (16, 0.7),
            (17, 0.4), (18, 0.1), (20, 0.0))
#: trips per present person per hour, by destination kind; lunch raises the pantry's
TRIP_RATES = {"WC": 0.45, "pantry": 0.3, "lobby": 0.08, "copyRoom": 0.1, "office": 0.3}
LUNCH = (12 * 3600.0, 13 * 3600.0, 1.2)  # [s, s, trips per person per hour] to the pantry, or the lobby without one
expected_step_s = 3.0  # [s] an expected meeting walk is spread over moments of its window this far apart: finer than
#                         the 2-4 s a walker passing the robot stays within an encounter's reach. Coarser (it was 6
#                         moments of a 2-minute window), a robot passing between two moments met none of the walk.
meeting_share = 0.55  # chance a meeting room is booked in a given hour of the working day
meeting_hours = (9, 17)  # the hours in which meetings start


def clock(text: str | float | int) -> float:
    """Seconds since midnight [s] of ``"HH:MM"`` or ``"HH:MM:SS"`` (a number is taken as seconds)."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        if not (0 <= float(text) <= 48 * 3600):
            raise InputError(f"a time of day must be 0-48 h in seconds, got {text}")
        return float(text)
    m = re.fullmatch(r"\s*(\d{1,2}):(\d{2})(?::(\d{2}))?\s*", str(text))
    if not m or int(m.group(2)) > 59 or int(m.group(3) or 0) > 59 or int(m.group(1)) > 47:
        raise InputError(f"not a time of day: {str(text)[:40]!r}", hint="give HH:MM, e.g. 10:55")
    return int(m.group(1)) * 3600.0 + int(m.group(2)) * 60.0 + int(m.group(3) or 0)


def hhmm(t_s: float) -> str:
    """``"HH:MM"`` (``"HH:MM:SS"`` when the seconds are not whole minutes) of seconds since midnight."""
    t = int(round(t_s))
    h, rest = divmod(t, 3600)
    m, s = divmod(rest, 60)
    return f"{h:02d}:{m:02d}" + (f":{s:02d}" if s else "")


@dataclass(frozen=True)
class Meeting:
    """A meeting: ``room`` held from ``start_s`` to ``end_s`` [s since midnight] by ``people``."""

    room: str
    start_s: float
    end_s: float
    people: int
    title: str = ""

    def to_dict(self) -> dict:
        return {"room": self.room, "start": hhmm(self.start_s), "end": hhmm(self.end_s), "people": self.people,
                **({"title": self.title} if self.title else {})}


@dataclass(frozen=True)
class Trip:
    """One person's walk from ``origin`` to ``destination`` (room names), setting off at ``depart_s``.

    ``purpose``: WC, pantry, lobby, copyRoom, office (a visit) or meeting; ``weight``: 1 for a drawn
    trip, the expected number of such trips for :meth:`Occupancy.expected_trips`.
    """

    depart_s: float
    origin: str
    destination: str
    purpose: str
    weight: float = 1.0


@dataclass(frozen=True)
class Occupancy:
    """The occupancy model of one floor.

    Attributes
    ----------
    room_types : mapping of str to str
        Every room's type (hallways included).
    seats : mapping of str to int
        Desks of the desk rooms, seats of the meeting rooms.
    presence : tuple of (float, float)
        (hour, share of desks occupied from that hour) steps, hours ascending.
    trip_rates : mapping of str to float
        Trips per present person per hour by destination kind.
    meetings : tuple of Meeting
    seed : int
        The draw of :meth:`trips` and of who sits where.
    source : str
        Where it came from (``typical day``, a file's path, ...).
    """

    room_types: dict
    seats: dict
    presence: tuple = PRESENCE
    trip_rates: dict = field(default_factory=lambda: dict(TRIP_RATES))
    meetings: tuple = ()
    seed: int = 0
    source: str = "typical day"

    # -- who is in a room -------------------------------------------------------------------------------------------
    def share_present(self, t_s: float) -> float:
        """The share of desks occupied at ``t_s`` [0-1]."""
        h = t_s / 3600.0
        share = 0.0
        for hour, s in self.presence:
            if h >= hour:
                share = s
        return float(share)

    def meetings_at(self, t_s: float) -> list[Meeting]:
        """The meetings running at ``t_s``."""
        return [m for m in self.meetings if m.start_s <= t_s < m.end_s]

    def present(self, room: str, t_s: float) -> float:
        """Expected people in ``room`` at ``t_s`` (desks times the share present, or its meeting's people)."""
        ty = self.room_types.get(room)
        if ty in MEETING_TYPES:
            return float(sum(m.people for m in self.meetings_at(t_s) if m.room == room))
        if ty in DESK_TYPES:
            return self.seats.get(room, 0) * self.share_present(t_s)
        return 0.0

    def desk_rooms(self) -> list[str]:
        return sorted(r for r, t in self.room_types.items() if t in DESK_TYPES and self.seats.get(r, 0) > 0)

    def destinations(self, purpose: str) -> list[str]:
        """The rooms a trip of ``purpose`` goes to (the lobby stands in for a missing pantry)."""
        if purpose == "office":
            return self.desk_rooms()
        rooms = sorted(r for r, t in self.room_types.items() if TRIP_TYPES.get(t) == purpose)
        if not rooms and purpose == "pantry":
            rooms = sorted(r for r, t in self.room_types.items() if TRIP_TYPES.get(t) == "lobby")
        return rooms

    # -- trips ------------------------------------------------------------------------------------------------------
    def _rate(self, purpose: str, t_s: float) -> float:
        r = float(self.trip_rates.get(purpose, 0.0))
        if purpose == "pantry" and LUNCH[0] <= t_s < LUNCH[1]:
            r = max(r, LUNCH[2])
        return r

    def meeting_trips(self, t0_s: float, t1_s: float, *, rng: np.random.Generator | None = None) -> list[Trip]:
        """The walks to and from the meetings that set off in [t0_s, t1_s): with ``rng`` drawn (each person's
        office and moment), without it expected (each desk room weighted by its share of the desks, each walk
        spread over moments :data:`expected_step_s` apart in its window)."""
        offices = self.desk_rooms()
        if not offices:
            return []
        desks = np.array([self.seats[o] for o in offices], np.float64)
        p = desks / desks.sum()
        out: list[Trip] = []
        for m in self.meetings:
            legs = ((m.start_s - walk_in_s[1], m.start_s - walk_in_s[0], True),
                    (m.end_s + walk_out_s[0], m.end_s + walk_out_s[1], False))
            for lo, hi, going in legs:
                if hi < t0_s or lo >= t1_s:
                    continue
                if rng is None:  # spread over the leg's window: its quantiles, each with its share of the people
                    n = max(1, math.ceil((hi - lo) / expected_step_s))
                    for q in (np.arange(n) + 0.5) / n:
                        t = float(lo + q * (hi - lo))
                        if t0_s <= t < t1_s:
                            for o, w in zip(offices, p):
                                a, b = (o, m.room) if going else (m.room, o)
                                out.append(Trip(t, a, b, "meeting", float(m.people * w / n)))
                    continue
                whose = rng.choice(len(offices), size=m.people, p=p)
                when = rng.uniform(lo, hi, size=m.people)
                for k, t in zip(whose.tolist(), when.tolist()):
                    if t0_s <= t < t1_s:
                        a, b = (offices[k], m.room) if going else (m.room, offices[k])
                        out.append(Trip(float(t), a, b, "meeting"))
        return out

    def trips(self, t0_s: float, t1_s: float, *, seed: int | None = None) -> list[Trip]:
        """The trips that set off in [t0_s, t1_s) [s], drawn (seeded: ``seed``, default the model's): the
        meetings' walks and the background trips (Poisson per desk room and purpose, at the presence of the
        moment), sorted by departure."""
        rng = np.random.default_rng(self.seed if seed is None else seed)
        out = self.meeting_trips(t0_s, t1_s, rng=rng)
        step = 60.0  # [s] the rates are taken per minute
        for purpose in sorted(self.trip_rates):
            dests = self.destinations(purpose)
            if not dests:
                continue
            for room in self.desk_rooms():
                for t in np.arange(t0_s, t1_s, step):
                    lam = self.seats[room] * self.share_present(t) * self._rate(purpose, t) * min(step, t1_s - t) / 3600
                    for _ in range(int(rng.poisson(lam))):
                        choices = [d for d in dests if d != room]
                        if not choices:
                            continue
                        dest = choices[int(rng.integers(len(choices)))]
                        out.append(Trip(float(t + rng.uniform(0, min(step, t1_s - t))), room, dest, purpose))
        return sorted(out, key=lambda tr: (tr.depart_s, tr.origin, tr.destination))

    def expected_trips(self, t0_s: float, t1_s: float, *, step_s: float = 60.0) -> list[Trip]:
        """What the schedule lets a planner expect in [t0_s, t1_s): the meetings' walks at their expected
        moments, and the background trips as one weighted trip per desk room, purpose and ``step_s`` [s]
        (weight: the expected count). The people who will really walk are drawn by :meth:`trips`."""
        out = self.meeting_trips(t0_s, t1_s)
        for purpose in sorted(self.trip_rates):
            dests = self.destinations(purpose)
            for room in self.desk_rooms():
                choices = [d for d in dests if d != room]
                for t in np.arange(t0_s, t1_s, step_s):
                    lam = self.seats[room] * self.share_present(t) * self._rate(purpose, t) * step_s / 3600
                    for d in choices:
                        if lam > 0:
                            out.append(Trip(float(t + step_s / 2), room, d, purpose, lam / len(choices)))
        return sorted(out, key=lambda tr: (tr.depart_s, tr.origin, tr.destination))

    def seated(self, t_s: float, *, seed: int | None = None) -> dict[str, int]:
        """People in each room at ``t_s``, drawn (binomial over the desks; a meeting's head count)."""
        rng = np.random.default_rng((self.seed if seed is None else seed) + 1)
        out = {}
        share = self.share_present(t_s)
        for room in sorted(self.room_types):
            ty = self.room_types[room]
            if ty in DESK_TYPES:
                out[room] = int(rng.binomial(self.seats.get(room, 0), share))
            elif ty in MEETING_TYPES:
                out[room] = int(sum(m.people for m in self.meetings_at(t_s) if m.room == room))
        return out

    def with_meeting(self, meeting: Meeting) -> "Occupancy":
        """A copy with ``meeting`` added (an overlapping meeting of its room is dropped)."""
        keep = tuple(m for m in self.meetings if m.room != meeting.room or m.end_s <= meeting.start_s
                     or m.start_s >= meeting.end_s)
        return replace(self, meetings=tuple(sorted(keep + (meeting,), key=lambda m: (m.start_s, m.room))))

    def to_dict(self) -> dict:
        return {"source": self.source, "seed": self.seed, "seats": dict(sorted(self.seats.items())),
                "presence": {f"{int(h):02d}:00": s for h, s in self.presence},
                "trip_rates": dict(sorted(self.trip_rates.items())),
                "meetings": [m.to_dict() for m in self.meetings]}


def typical_day(rooms, *, seed: int = 0) -> Occupancy:
    """A typical office day drawn for a floor's rooms.

    Parameters
    ----------
    rooms : iterable of (str, str, float)
        Each room's name, type and floor area [m2] (a bundle's rooms: ``(r.name, r.type, r.n_cells * res**2)``).
    seed : int, keyword-only
        The meetings drawn, and later who sits and walks.

    Returns
    -------
    Occupancy
        Desks by office area (one per 9 m2, 1-4), meeting seats by area (one per 2.5 m2, up to 16),
        the presence curve :data:`PRESENCE`, the trip rates :data:`TRIP_RATES`, and meetings: each
        meeting room booked in each working hour with chance :data:`meeting_share`, starting on the
        hour or the half hour, 30-60 min long, with 3 people up to its seats.
    """
    rng = np.random.default_rng(seed)
    types, seats = {}, {}
    for name, ty, area in rooms:
        types[name] = ty
        if ty in DESK_TYPES:
            seats[name] = int(np.clip(round(area / desk_area_m2), 1, max_desks_per_office if ty == "office" else 40))
        elif ty in MEETING_TYPES:
            seats[name] = int(np.clip(round(area / meeting_area_m2), 4, max_meeting_seats))
    meetings = []
    for room in sorted(r for r, t in types.items() if t in MEETING_TYPES):
        busy_until = 0.0
        for hour in range(*meeting_hours):
            if rng.random() >= meeting_share:
                continue
            start = hour * 3600.0 + (1800.0 if rng.random() < 0.25 else 0.0)
            length = float(rng.choice([1800.0, 2700.0, 3300.0, 3600.0]))
            if start < busy_until:
                continue
            people = int(rng.integers(3, max(4, seats[room]) + 1))
            meetings.append(Meeting(room, start, start + length, people))
            busy_until = start + length
    return Occupancy(types, seats, meetings=tuple(meetings), seed=seed)


def bundle_rooms(bundle) -> list[tuple[str, str, float]]:
    """(name, type, floor area [m2]) of a map bundle's rooms, for :func:`typical_day`."""
    res = bundle.grid.resolution
    return [(r.name, r.type, r.n_cells * res * res) for r in bundle.rooms]

