"""Planning for a fleet: several vehicles on one line sharing its hangars' packs and pads."""

from planner.fleet.check import check
from planner.fleet.model import Fleet, FleetSchedule, TimedSortie
from planner.fleet.schedule import timetable
from planner.fleet.solve import FleetResult, solve_fleet

__all__ = ["Fleet", "FleetResult", "FleetSchedule", "TimedSortie", "check", "solve_fleet", "timetable"]
