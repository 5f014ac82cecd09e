"""Occupancy over time: who is where when on a floor (seats, presence, meetings, trips), and the floor as people
use it (:func:`sim_world`: its walkable area, what can be seen from where, where people sit).

:func:`typical_day` draws a day from the room types (the default); :func:`load_occupancy` reads a
YAML file and iCalendar exports over it. A simulation draws the concrete trips of a window with
:meth:`Occupancy.trips`; a planner reads what the schedule lets it expect with
:meth:`Occupancy.expected_trips` and :meth:`Occupancy.present`.
"""
from .files import CalendarWarning, load_occupancy, read_calendar
from .model import (DESK_TYPES, MEETING_TYPES, PRESENCE, TRIP_RATES, Meeting, Occupancy, Trip, bundle_rooms, clock,
                    hhmm, typical_day)
from .world import SimWorld, sim_world

__all__ = ["CalendarWarning", "DESK_TYPES", "MEETING_TYPES", "Meeting", "Occupancy", "PRESENCE", "TRIP_RATES", "Trip",
           "SimWorld", "bundle_rooms", "clock", "hhmm", "load_occupancy", "read_calendar", "sim_world", "typical_day"]
