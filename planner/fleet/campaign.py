"""A campaign: a fleet's routes flown over several days, each day within its flight window, and which
towers are due for inspection.

The fleet solver plans every vehicle's sorties as one sequence (`planner.fleet.solve`); `by_days` cuts
each vehicle's sequence into days. Day by day, every vehicle flies the next sorties of its sequence that
land within the day's window, from the hangar where it stood at the end of the day before, and the
timetable (`planner.fleet.schedule.timetable`) gives each its time. Overnight every pack is charged again
(every hangar starts the day with its spare packs and each vehicle with a charged one). A sortie is
never split: a vehicle whose next sortie would land after the window waits for the next day.

Revisit rule (`revisit_days`): a tower whose probability of high-risk operation P is at least 0.7 is
inspected every 7 days, at least 0.4 every 14 days, any other every 30 days; a tower never inspected is
due at once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from datetime import date, timedelta

from planner.fleet.model import Fleet, FleetSchedule, TimedSortie
from planner.model import Instance

REVISIT = ((0.7, 7), (0.4, 14), (0.0, 30))
"""(least P, days between inspections), riskiest first."""

SortiePlan = tuple[int, int, tuple[int, ...]]
"""One sortie to fly: from hangar index, to hangar index, tower node numbers in order."""
Timetable = Callable[[Instance, Fleet, Sequence[Sequence[SortiePlan]]], FleetSchedule | None]


def revisit_days(p_high: float, rule: Sequence[tuple[float, int]] = REVISIT) -> int:
    """Days between two inspections of a tower of risk `p_high` under `rule`."""
    for least, days in rule:
        if p_high >= least:
            return days
    return rule[-1][1]


def due_date(last: date | None, p_high: float, rule: Sequence[tuple[float, int]] = REVISIT) -> date | None:
    """When a tower last inspected on `last` is due again (None: never inspected, due at once)."""
    return None if last is None else last + timedelta(days=revisit_days(p_high, rule))


def due_towers(
    last: Mapping[str, date | None],
    risk: Mapping[str, float],
    day: date,
    rule: Sequence[tuple[float, int]] = REVISIT,
) -> list[str]:
    """The towers due on `day`, most overdue first (never inspected first of all), riskier first among
    equals."""
    due = []
    for tower, p in risk.items():
        when = due_date(last.get(tower), p, rule)
        if when is None or when <= day:
            due.append((when or date.min, -p, tower))
    return [tower for _, _, tower in sorted(due)]


@dataclass(frozen=True)
class Days:
    """The campaign's days in order (`schedules[d]`, times in seconds from that day's window opening)
    and the sorties no day within the campaign could hold, per vehicle."""

    schedules: tuple[FleetSchedule, ...]
    left: tuple[tuple[SortiePlan, ...], ...]

    @property
    def done(self) -> bool:
        return not any(self.left)


def by_days(
    instance: Instance,
    fleet: Fleet,
    routes: Sequence[Sequence[SortiePlan]],
    window_s: float,
    days: int,
    timetable: Timetable,
    sorties_per_day: int | None = None,
) -> Days:
    """Cut the vehicles' sortie sequences `routes` into at most `days` days of `window_s` seconds each,
    at most `sorties_per_day` sorties a vehicle a day; `ValueError` if a sortie is longer than a whole
    window (it could never fly)."""
    if not window_s > 0 or days < 1:
        raise ValueError("a campaign needs a window of more than 0 s and at least one day")
    todo = [list(r) for r in routes]
    starts = list(fleet.starts)
    out: list[FleetSchedule] = []
    for _ in range(days):
        if not any(todo):
            break
        day_fleet = replace(fleet, starts=tuple(starts))
        cap = [len(r) if sorties_per_day is None else min(len(r), sorties_per_day) for r in todo]
        schedule, counts = _fit_day(instance, day_fleet, todo, cap, window_s, timetable)
        if not schedule.sorties:
            raise ValueError(
                f"no sortie fits a flight window of {window_s / 3600:.2f} h: the next sorties of the "
                "vehicles are longer than the window, or their hangars' pads or packs never free up"
            )
        out.append(schedule)
        for k, count in enumerate(counts):
            if count:
                starts[k] = todo[k][count - 1][1]
            todo[k] = todo[k][count:]
    return Days(tuple(out), tuple(tuple(r) for r in todo))


def _fit_day(
    instance: Instance,
    fleet: Fleet,
    todo: list[list[SortiePlan]],
    counts: list[int],
    window_s: float,
    timetable: Timetable,
) -> tuple[FleetSchedule, list[int]]:
    """The longest prefixes of each vehicle's remaining sorties that all land within the window: time
    them all, keep what lands in time, time the kept prefixes again (a vehicle that stays on its pad may
    hold up another), until everything kept lands in time."""
    while True:
        schedule = timetable(instance, fleet, [r[:c] for r, c in zip(todo, counts, strict=True)])
        if schedule is None:  # a deadlock over pads: the vehicle with the most sorties gives up its last
            k = max((k for k, c in enumerate(counts) if c), key=lambda k: counts[k])
            counts[k] -= 1
            continue
        late = False
        for k, vehicle in enumerate(fleet.vehicle_ids):
            kept = _landed_by(schedule.of(vehicle), window_s)
            if kept < counts[k]:
                counts[k], late = kept, True
        if not late:
            return schedule, counts


def _landed_by(sorties: Sequence[TimedSortie], window_s: float) -> int:
    """How many of a vehicle's sorties, in order, land by `window_s`."""
    for count, s in enumerate(sorties):
        if s.land_s > window_s + 1e-6:
            return count
    return len(sorties)
