"""Planning for a fleet: several vehicles on one line sharing its hangars' packs and pads."""

from planner.fleet.check import check
from planner.fleet.model import Fleet, FleetSchedule, TimedSortie
from planner.fleet.schedule import timetable

__all__ = ["Fleet", "FleetSchedule", "TimedSortie", "check", "timetable"]
