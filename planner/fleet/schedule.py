"""When each vehicle flies: the earliest timetable of given routes under the fleet rules of
`planner.fleet.model`.

`routes[k]` is vehicle k's sorties in flight order, each `(from_hangar, to_hangar, towers)` (hangar
indices, tower node numbers). Each sortie is priced with the instance's flight model (the figures the
checker prices again), then the departures are decided by event-driven list scheduling in time order: of
all vehicles' next sorties, the one that can leave earliest leaves, and that decision is final. A
sortie may leave once

- its vehicle has stood `swap_s` on the pad since it landed (or at its `ready_s`, at first),
- its hangar holds a charged pack no earlier departure took (packs charge `recharge_s` after touch-down;
  the earliest-charged one is taken), and
- a pad of its destination is free from the start of its descent on, for good: a vehicle on a pad
  holds it until its own next departure is decided (a waiting vehicle holds its pad), so a pad is
  released only at a known take-off.

Decisions never go back in time (a departure is never earlier than the last one decided), so what a
vehicle knows when it leaves is what has been decided before: causal, as a dispatcher would fly it.
When no vehicle can ever leave (each waits for a pad another holds) the routes deadlock: None.

Each step looks at every vehicle's next sortie, so S sorties of M vehicles cost O(S * M) steps over the
few pad stays and packs a hangar holds at once: a few milliseconds for hundreds of sorties.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.fleet.model import Fleet, FleetSchedule, TimedSortie
from planner.local_search import _sortie
from planner.model import Instance

INF = float("inf")

Sortie = tuple[int, int, tuple[int, ...]]
"""(from hangar index, to hangar index, tower node numbers) of one sortie."""


@dataclass(frozen=True)
class Priced:
    """One sortie with its flight figures; `latency_s`: its towers' risk-weighted arrival times after
    its departure, `risk`: their risk sum (the fleet objective's latency term)."""

    start: int
    end: int
    towers: tuple[int, ...]
    distance_m: float
    energy_s: float
    latency_s: float
    risk: float


def price_route(instance: Instance, route: Sequence[Sortie]) -> list[Priced]:
    """Distance and energy (time in the air) of each sortie, by the flight model the split prices with."""
    n = instance.num_towers
    xy, wp, lift, fm = instance.xy, instance.wp, instance.lift, instance.fm
    risk, insp, up, down = instance.risk, instance.inspect_s, instance.up_s, instance.down_s
    out = []
    for a, b, towers in route:
        if not towers:
            raise ValueError("a sortie inspects at least one tower")
        buf = np.asarray(towers, np.int64)
        d, e, lat, p = _sortie(buf, len(buf), a, b, xy, wp, lift, risk, insp, n, fm, up, down)
        figures = (float(d), float(e), float(lat), float(p))
        out.append(Priced(int(a), int(b), tuple(int(t) for t in towers), *figures))
    return out


def timetable(
    instance: Instance,
    fleet: Fleet,
    routes: Sequence[Sequence[Sortie]],
    ready_s: Sequence[float] | None = None,
) -> FleetSchedule | None:
    """The earliest schedule of `routes` (one per vehicle, in the fleet's order) that keeps every rule of
    `planner.fleet.model`, or None when the routes deadlock on pads or run out of packs for good."""
    if len(routes) != fleet.size:
        raise ValueError(f"a fleet of {fleet.size} vehicles needs {fleet.size} routes, got {len(routes)}")
    return timetable_priced(instance, fleet, [price_route(instance, r) for r in routes], ready_s)


def timetable_priced(
    instance: Instance,
    fleet: Fleet,
    routes: Sequence[Sequence[Priced]],
    ready_s: Sequence[float] | None = None,
) -> FleetSchedule | None:
    """`timetable` of routes already priced (the solver prices each sortie once)."""
    m, size = instance.num_hangars, fleet.size
    up, down = instance.up_s, instance.down_s
    packs: list[list[float]] = [[0.0] * int(fleet.battery_sets[h]) for h in range(m)]
    at = list(fleet.starts)
    for h in at:
        packs[h].append(0.0)
    # the pad stays of each hangar: vehicle -> [claim, release] (release inf until its departure is decided)
    stays: list[dict[int, list[float]]] = [{} for _ in range(m)]
    for v, h in enumerate(at):
        stays[h][v] = [0.0, INF]
    free = [0.0 if ready_s is None else float(ready_s[v]) for v in range(size)]
    nxt = [0] * size
    now = 0.0
    done: list[TimedSortie] = []
    past: list[list[list[float]]] = [[] for _ in range(m)]  # released stays still ahead of `now`
    remaining = sum(len(r) for r in routes)
    while remaining:
        best, who = INF, -1
        for v in range(size):
            if nxt[v] == len(routes[v]):
                continue
            s = routes[v][nxt[v]]
            pack = packs[s.start][0] if packs[s.start] else INF
            pad = _pad_free_from(stays[s.end], past[s.end], int(fleet.pads[s.end]), v) - s.energy_s
            depart = max(now, free[v], pack, pad + float(down[s.end]))
            if depart < best:
                best, who = depart, v
        if who < 0:
            return None
        s = routes[who][nxt[who]]
        now = best
        land = best + s.energy_s
        heapq.heappop(packs[s.start])
        heapq.heappush(packs[s.end], land + float(fleet.recharge_s[s.end]))
        stay = stays[s.start].pop(who)
        stay[1] = best + float(up[s.start])
        past[s.start].append(stay)
        stays[s.end][who] = [land - float(down[s.end]), INF]
        for h in (s.start, s.end):
            past[h] = [p for p in past[h] if p[1] > now]
        hangars, towers = instance.hangar_ids, tuple(instance.tower_ids[t] for t in s.towers)
        done.append(TimedSortie(fleet.vehicle_ids[who], hangars[s.start], hangars[s.end], towers, best, land,
                                s.distance_m, s.energy_s))  # fmt: skip
        free[who] = land + fleet.swap_s
        nxt[who] += 1
        remaining -= 1
    return FleetSchedule(tuple(done))


def _pad_free_from(stays: dict[int, list[float]], past: list[list[float]], pads: int, me: int) -> float:
    """The earliest time from which one more vehicle may hold a pad for good (`me`'s own stay there ends
    at its take-off, before it comes back down, so it does not count); inf while too many hold one for
    good."""
    spans = [s for v, s in stays.items() if v != me] + past
    if sum(1 for s in spans if s[1] == INF) >= pads:
        return INF
    events = sorted([(s[0], 1) for s in spans] + [(s[1], -1) for s in spans if s[1] < INF],
                    key=lambda e: (e[0], e[1]))  # fmt: skip
    # a release at a claim's instant counts first (as the checker does): sorted by (time, step)
    onto, start = 0, -INF
    for t, step in events:
        onto += step
        if onto >= pads:
            start = INF  # full from here on: free again at a later release, if any
        elif start == INF:
            start = t
    return start
