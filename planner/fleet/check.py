"""An independent check of a fleet schedule: it prices every sortie again from the instance's legs and
replays packs and pads hangar by hangar, so that a solver's own figures are never taken on trust.

It shares nothing with the fleet solver but the instance's leg prices (`Instance.leg_s`, `up_s`,
`down_s`), which are the flight model the missions are checked with too. Each broken rule of
`planner.fleet.model` is one violation in words; an empty list means the schedule may fly.
"""

from __future__ import annotations

import itertools
from collections import Counter, defaultdict
from collections.abc import Collection

from planner.fleet.model import Fleet, FleetSchedule, TimedSortie
from planner.model import Instance

EPS_S = 1e-6


def check(
    instance: Instance,
    fleet: Fleet,
    schedule: FleetSchedule,
    window_s: float | None = None,
    towers: Collection[str] | None = None,
) -> list[str]:
    """Every violation of `schedule` (empty: it keeps every rule); `window_s`: every sortie must land by
    then (a day's flight window); `towers`: the towers it must inspect (default: every one; a campaign
    day inspects some)."""
    n = instance.num_towers
    index = instance.node_index()
    problems: list[str] = []
    known = set(fleet.vehicle_ids)
    for s in schedule.sorties:
        if s.vehicle not in known:
            problems.append(f"sortie of unknown vehicle '{s.vehicle}'")
        for node in (s.from_hangar, s.to_hangar):
            if node not in index or index[node] < n:
                problems.append(f"vehicle {s.vehicle}: '{node}' is not a hangar")
        problems += [f"vehicle {s.vehicle}: '{t}' is not a tower" for t in s.towers if index.get(t, n) >= n]
    if problems:
        return problems
    for k, vehicle in enumerate(fleet.vehicle_ids):
        problems += _vehicle(instance, fleet, vehicle, fleet.starts[k], schedule.of(vehicle))
    counts = Counter(t for s in schedule.sorties for t in s.towers)
    problems += [f"tower '{t}' is inspected {c} times" for t, c in sorted(counts.items()) if c > 1]
    wanted = instance.tower_ids if towers is None else towers
    problems += [f"tower '{t}' is never inspected" for t in wanted if t not in counts]
    if towers is not None:
        extra = sorted(set(counts) - set(towers))
        problems += [f"tower '{t}' is inspected but not asked for" for t in extra]
    problems += _departures(instance, schedule)
    problems += _packs(instance, fleet, schedule)
    problems += _pads(instance, fleet, schedule)
    if window_s is not None:
        late = [s for s in schedule.sorties if s.land_s > window_s + EPS_S]
        problems += [f"vehicle {s.vehicle} lands at {s.land_s:.0f} s, after the window's {window_s:.0f} s"
                     for s in late]  # fmt: skip
    return problems


def price(instance: Instance, sortie: TimedSortie) -> tuple[float, float]:
    """Distance (m) and energy (s in the air) of one sortie, leg by leg."""
    index = instance.node_index()
    nodes = [index[sortie.from_hangar], *(index[t] for t in sortie.towers), index[sortie.to_hangar]]
    n = instance.num_towers
    distance = sum(instance.leg_m(p, q) for p, q in itertools.pairwise(nodes))
    energy = float(instance.up_s[nodes[0] - n] + instance.down_s[nodes[-1] - n])
    energy += sum(instance.leg_s(p, q) for p, q in itertools.pairwise(nodes))
    energy += sum(float(instance.inspect_s[t]) for t in nodes[1:-1])
    return distance, energy


def _vehicle(
    instance: Instance, fleet: Fleet, vehicle: str, start: int, sorties: list[TimedSortie]
) -> list[str]:
    problems: list[str] = []
    uav = instance.uav
    at, free_at = instance.hangar_ids[start], 0.0
    for k, s in enumerate(sorties, 1):
        name = f"vehicle {vehicle} sortie {k} ({s.from_hangar} → {s.to_hangar})"
        if s.from_hangar != at:
            problems.append(f"{name}: departs '{s.from_hangar}' but the vehicle stands in '{at}'")
        if s.depart_s < free_at - EPS_S:
            problems.append(f"{name}: departs at {s.depart_s:.1f} s, before it may ({free_at:.1f} s)")
        distance, energy = price(instance, s)
        if abs(energy - s.energy_s) > 1e-6 * max(1.0, energy):
            problems.append(f"{name}: energy is {energy:.1f} s, not the {s.energy_s:.1f} s it claims")
        if abs(distance - s.distance_m) > 1e-6 * max(1.0, distance):
            problems.append(f"{name}: distance is {distance:.1f} m, not the {s.distance_m:.1f} m it claims")
        if energy > uav.usable_s + EPS_S:
            problems.append(f"{name}: needs {energy:.1f} s of one battery's usable {uav.usable_s:.1f} s")
        if abs(s.land_s - (s.depart_s + energy)) > 1e-6 * max(1.0, energy):
            problems.append(f"{name}: lands at {s.land_s:.1f} s, not departure + flight time")
        cap = uav.max_towers_per_sortie
        if cap is not None and len(s.towers) > cap:
            problems.append(f"{name}: {len(s.towers)} towers, at most {cap}")
        at, free_at = s.to_hangar, s.land_s + fleet.swap_s
    return problems


def _departures(instance: Instance, schedule: FleetSchedule) -> list[str]:
    left = Counter(s.from_hangar for s in schedule.sorties)
    limits = dict(zip(instance.hangar_ids, instance.max_departures, strict=True))
    return [f"hangar '{h}' is left {c} times, at most {int(limits[h])}"
            for h, c in sorted(left.items()) if c > limits[h]]  # fmt: skip


def _packs(instance: Instance, fleet: Fleet, schedule: FleetSchedule) -> list[str]:
    """A departure at t needs a pack charged by t that no earlier departure took: with packs ready at
    r_i and departures at t_j, every departure finds one exactly when, at each departure, the packs
    ready by then are at least the departures up to then (Hall's condition for r_i <= t_j)."""
    j = {h: k for k, h in enumerate(instance.hangar_ids)}
    ready: dict[str, list[float]] = defaultdict(list)
    leaving: dict[str, list[float]] = defaultdict(list)
    for k, h in enumerate(instance.hangar_ids):
        ready[h] += [0.0] * (int(fleet.battery_sets[k]) + fleet.starts.count(k))
    for s in schedule.sorties:
        ready[s.to_hangar].append(s.land_s + float(fleet.recharge_s[j[s.to_hangar]]))
        leaving[s.from_hangar].append(s.depart_s)
    problems = []
    for h, times in leaving.items():
        packs = sorted(ready[h])
        for count, t in enumerate(sorted(times), 1):
            charged = sum(1 for r in packs if r <= t + EPS_S)
            if charged < count:
                problems.append(
                    f"hangar '{h}': departure {count} at {t:.0f} s finds no charged pack "
                    f"({charged} charged by then)"
                )
                break
    return problems


def _pads(instance: Instance, fleet: Fleet, schedule: FleetSchedule) -> list[str]:
    """Replay every pad occupation as (time, +1/-1) per hangar; a release at the same instant as a
    claim counts first (one vehicle climbs away as the next starts down)."""
    j = {h: k for k, h in enumerate(instance.hangar_ids)}
    events: dict[str, list[tuple[float, int, str]]] = defaultdict(list)
    for k, vehicle in enumerate(fleet.vehicle_ids):
        at, since = instance.hangar_ids[fleet.starts[k]], 0.0
        for s in schedule.of(vehicle):
            events[at] += [(since, 1, vehicle), (s.depart_s + float(instance.up_s[j[at]]), -1, vehicle)]
            at, since = s.to_hangar, s.land_s - float(instance.down_s[j[s.to_hangar]])
        events[at].append((since, 1, vehicle))
    problems = []
    for h, items in events.items():
        onto = 0
        for t, step, vehicle in sorted(items, key=lambda e: (e[0] - (EPS_S if e[1] < 0 else 0.0), e[1])):
            onto += step
            if onto > fleet.pads[j[h]]:
                problems.append(
                    f"hangar '{h}': {onto} vehicles on its {int(fleet.pads[j[h]])} pad(s) at {t:.0f} s "
                    f"(vehicle {vehicle} comes down)"
                )
                break
    return problems
