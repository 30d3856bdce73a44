"""Our fleet planner: one line, M vehicles, the makespan first.

    f = makespan_s / T_ref + SECONDARY * (alpha * distance_m / D_ref + beta * risk_term)

`T_ref` = (D_ref / cruise speed + sum of inspection times) / M, the time M vehicles would need if they
shared the work evenly and never flew a metre more than the line's spanning tree; `D_ref` and the risk
term are `planner.objective.Scale`'s (for several vehicles the ratio term sums each vehicle's consecutive
pairs, the latency term takes each tower's arrival time in the fleet schedule). `weights` weigh only the
secondary terms, which `SECONDARY` keeps from outweighing a second of makespan.

Route first, cluster second, twice over:

1. **Giant tour.** The single-vehicle HGS (`planner.hgs`) searches tower orders with half the budget,
   from the instance's start (a single vehicle's own start); its best order is the giant tour.
2. **Decode.** The vehicles are ordered by where their start hangars lie along the tour (the tower
   nearest each start), and the tour is cut into M consecutive segments, vehicle k flying the k-th. A
   vehicle's segment is flown from where its start lies in it: a start inside the segment sends the
   vehicle out along the shorter side, inspecting every other tower, and back with the others, then over
   the longer side (no sortie flies empty). Each segment is split into sorties by the exact split
   (`planner.split.split`) on the sub-problem of its towers from that vehicle's start hangar, with the
   hangars' departure limits what the earlier vehicles left. The cuts balance the vehicles' busy times
   (their sorties' flight times plus swaps): from equal shares, each cut moves by bisection to where its
   two neighbours' times cross, M passes over the cuts.
3. **Educate and time.** Each vehicle's segment is educated as the HGS educates a route (local search
   and split until neither improves, on its sub-problem), and `planner.fleet.schedule.timetable` gives
   the earliest schedule under the packs and pads rules: the makespan the objective counts.
4. **Own pads.** Vehicles that land anywhere may deadlock on pads (each waits for a pad another holds:
   with one pad a hangar and a vehicle in each, every landing elsewhere does) or wait for them (the
   timetable with a pad for every vehicle everywhere lands earlier). Then the tour is decoded again with
   each vehicle landing only on pads of its own: its start hangar's, and a spare pad (one more than the
   vehicles starting there) of a hangar, given to the vehicle whose segment lies nearest it along the
   tour. No hangar then has more vehicles landing on it than pads, so no vehicle ever waits for a pad,
   and packs never run out for good (each landing brings one): whenever every vehicle can fly its
   segment landing only there, the timetable exists. The better plan is kept.
5. **Improve.** With the other half of the budget, mutations of the best giant tour (a segment reversed
   or a tower moved next to a near one) are decoded the same way and kept when the objective falls.

One vehicle is the single-vehicle plan, scheduled.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from planner.fleet.model import Fleet, FleetSchedule
from planner.fleet.schedule import Priced, Sortie, price_route, timetable_priced
from planner.hgs import HGS, HGSParams, _Search
from planner.kernel import KernelData
from planner.local_search import tower_neighbours
from planner.model import Instance
from planner.objective import Scale, Weights
from planner.search import Monitor, ProgressCallback, Stop
from planner.split import SplitResult, ratio_sum, split
from planner.warmup import ensure_compiled

SECONDARY = 0.01
FAR = 1e18  # a node number no sub-problem has (terrain tables of the towers left out)


@dataclass(frozen=True)
class FleetResult:
    """The best fleet schedule found and how the search went; `schedule` None: nothing feasible found
    (`reasons` says why). `first_feasible_s` is the search time until the first feasible schedule."""

    schedule: FleetSchedule | None
    makespan_s: float | None
    distance_m: float | None
    objective: float | None
    runtime_s: float
    search_s: float
    first_feasible_s: float | None
    iterations: int
    history: list[tuple[float, int, float]]
    reasons: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON: per vehicle its sorties with times and figures, and the plan's figures."""
        vehicles: dict[str, list[dict[str, Any]]] = {}
        for s in self.schedule.sorties if self.schedule else ():
            vehicles.setdefault(s.vehicle, []).append(
                {k: v for k, v in s.to_dict().items() if k != "vehicle"}
            )
        return {
            "vehicles": vehicles,
            "makespan_s": self.makespan_s,
            "distance_m": self.distance_m,
            "objective": self.objective,
            "feasible": self.schedule is not None,
            "reasons": list(self.reasons),
            "runtime_s": self.runtime_s,
            "search_s": self.search_s,
            "first_feasible_s": self.first_feasible_s,
            "iterations": self.iterations,
            "history": [{"time_s": t, "iteration": i, "objective": f} for t, i, f in self.history],
        }


@dataclass(frozen=True)
class _Plan:
    """A decoded fleet plan; `crowded`: the pads made it land later than pads for all would."""

    schedule: FleetSchedule
    objective: float
    crowded: bool


def solve_fleet(
    instance: Instance,
    fleet: Fleet,
    weights: Weights | None = None,
    stop: Stop | None = None,
    seed: int = 0,
    on_progress: ProgressCallback | None = None,
) -> FleetResult:
    """Plan `instance` for `fleet`: deterministic for a seed when stopped by iterations or stagnation."""
    ensure_compiled()
    clock = time.perf_counter()
    weights = weights or Weights()
    stop = stop or Stop()
    rng = np.random.default_rng(seed)
    first, second = _halves(stop)
    tour_monitor = Monitor(first, on_progress, started=clock)
    lead = replace(instance, start=fleet.starts[0]) if fleet.size == 1 else instance
    found = HGS()(lead, weights, tour_monitor, rng)
    monitor = Monitor(second, on_progress, started=clock)
    search = _FleetSearch(instance, fleet, weights, monitor, rng, started=clock)
    best = None
    if found.route:
        tour = np.array([v for v in found.route if v < instance.num_towers], np.int64)
        best = search.run(tour)
    iterations = tour_monitor.iteration + monitor.iteration
    search_s = time.perf_counter() - clock
    if best is None:
        why = (
            "no tower order can be flown"
            if not found.route
            else "no cut of a giant tour could be scheduled (a vehicle cannot fly its share of the line, "
            "landing anywhere or on pads of its own: more vehicles, hangars or departures may help)"
        )
        return FleetResult(None, None, None, None, search_s, search_s, None, iterations, monitor.history,
                           (f"{why} (stop: {stop.describe()})",))  # fmt: skip
    return FleetResult(
        schedule=best.schedule,
        makespan_s=best.schedule.makespan_s,
        distance_m=best.schedule.distance_m,
        objective=best.objective,
        runtime_s=time.perf_counter() - clock,
        search_s=search_s,
        first_feasible_s=search.first_feasible_s,
        iterations=iterations,
        history=monitor.history,
    )


def _halves(stop: Stop) -> tuple[Stop, Stop]:
    """The giant tour's share of the stop and the fleet search's (each at least one iteration; the time
    limit is half of it for the giant tour, all of it, counted from the same start, for the rest)."""

    def half(value: float | None, rest: bool) -> float | None:
        return value if value is None or rest else value / 2

    def count(value: int | None, rest: bool) -> int | None:
        return None if value is None else max(1, value - value // 2 if rest else value // 2)

    first = Stop(half(stop.time_limit_s, False), count(stop.max_iterations, False), stop.max_stagnation,
                 count(stop.max_evaluations, False))  # fmt: skip
    rest = Stop(half(stop.time_limit_s, True), count(stop.max_iterations, True), stop.max_stagnation,
                count(stop.max_evaluations, True))  # fmt: skip
    return first, rest


class _FleetSearch:
    """Decodes giant tours into fleet schedules and keeps the best (steps 2–5 of the module docstring)."""

    def __init__(self, instance: Instance, fleet: Fleet, weights: Weights, monitor: Monitor,
                 rng: np.random.Generator, started: float):  # fmt: skip
        self.instance, self.fleet, self.weights = instance, fleet, weights
        self.monitor, self.rng, self.started = monitor, rng, started
        self.data = KernelData.of(instance, weights)
        self.nb = tower_neighbours(self.data, 8)
        scale = Scale.of(instance)
        self.scale = scale
        speed = instance.uav.cruise_speed_mps
        self.t_ref = (scale.distance_ref_m / speed + float(instance.inspect_s.sum())) / fleet.size
        self.first_feasible_s: float | None = None
        # the fleet with a pad for every vehicle in every hangar, where pads may bind: what they cost
        roomy = bool((fleet.pads < fleet.size).any())
        self.roomy = replace(fleet, pads=np.full(instance.num_hangars, fleet.size)) if roomy else None
        hangar_xy = instance.xy[instance.num_towers :]
        self.hangar_nearest = cKDTree(instance.xy[: instance.num_towers]).query(hangar_xy)[1]
        self.nearest = [int(self.hangar_nearest[s]) for s in fleet.starts]

    def run(self, tour: np.ndarray) -> _Plan | None:
        best = self.decode(tour)
        self.note(best)
        self.monitor.step()
        while not self.monitor.done():
            child = self.mutate(tour)
            plan = self.decode(child)
            if plan is not None and (best is None or plan.objective < best.objective - 1e-12):
                best, tour = plan, child
                self.note(best)
            self.monitor.step()
        return best

    def note(self, plan: _Plan | None) -> None:
        if plan is not None:
            if self.first_feasible_s is None:
                self.first_feasible_s = time.perf_counter() - self.started
            self.monitor.record(plan.objective)

    def mutate(self, tour: np.ndarray) -> np.ndarray:
        """A segment of up to 20 towers reversed, or a tower moved next to one of its near towers."""
        n = len(tour)
        child = tour.copy()
        if n < 3:
            return child
        if self.rng.random() < 0.5:
            i = int(self.rng.integers(n - 1))
            j = min(n, i + 2 + int(self.rng.integers(19)))
            child[i:j] = child[i:j][::-1]
            return child
        t = int(self.rng.integers(n))
        near = int(self.nb[t, int(self.rng.integers(self.nb.shape[1]))])
        rest = child[child != t]
        at = int(np.flatnonzero(rest == near)[0]) + int(self.rng.integers(2))
        return np.insert(rest, at, t)

    # -- decoding ---------------------------------------------------------------------------------------

    def decode(self, tour: np.ndarray) -> _Plan | None:
        """The fleet plan of a giant tour: balanced cuts, educated segments, the timetable; landing
        anywhere, then (if that deadlocks, fails or waits for pads) on the vehicles' own pads, the
        better kept."""
        where = np.empty(len(tour), np.int64)
        where[tour] = np.arange(len(tour))
        vehicles = sorted(range(self.fleet.size), key=lambda k: (int(where[self.nearest[k]]), k))
        anywhere: list[np.ndarray | None] = [None] * self.fleet.size
        cuts = self.balance(tour, vehicles, anywhere)
        if cuts is None:
            return None
        free = self.fly(tour, vehicles, cuts, anywhere)
        if free is not None and not free.crowded:
            return free
        landing = self.own_pads(where, vehicles, cuts)
        cuts = self.balance(tour, vehicles, landing)
        own = None if cuts is None else self.fly(tour, vehicles, cuts, landing)
        plans = [p for p in (free, own) if p is not None]
        return min(plans, key=lambda p: p.objective) if plans else None

    def fly(self, tour: np.ndarray, vehicles: list[int], cuts: list[int],
            landing: Sequence[np.ndarray | None]) -> _Plan | None:  # fmt: skip
        """Each vehicle's segment educated on its sub-problem, then the timetable of them all."""
        limits = self.data.limits.copy()
        routes: list[list[Priced]] = [[] for _ in vehicles]
        ratio = 0.0
        for k, lo, hi in zip(vehicles, cuts[:-1], cuts[1:], strict=True):
            if hi == lo:
                continue
            sub, order = self.segment(tour[lo:hi], k, limits, landing[k])
            search = _Search(sub, tower_neighbours(sub, 8), HGSParams(), self.monitor, self.rng)
            educated = search.educate(order)
            result = educated.route if educated is not None else split(sub, order)
            if educated is not None:
                order = educated.order
            if not result.feasible:
                return None
            limits -= np.bincount(result.hangars[:-1], minlength=self.data.m)
            flown = tour[lo:hi][order]
            routes[k] = price_route(self.instance, _sorties(flown, result))
            ratio += ratio_sum(flown, self.data.risk)
        schedule = timetable_priced(self.instance, self.fleet, routes)
        self.monitor.evaluated()
        if schedule is None:
            return None
        roomy = schedule if self.roomy is None else timetable_priced(self.instance, self.roomy, routes)
        span = schedule.makespan_s if roomy is None else roomy.makespan_s
        crowded = schedule.makespan_s > span + 1e-6 * max(1.0, span)
        return _Plan(schedule, self.objective(schedule, routes, ratio), crowded)

    def own_pads(self, where: np.ndarray, vehicles: list[int], cuts: list[int]) -> list[np.ndarray | None]:
        """Where each vehicle may land so that no pad is ever wanted by more vehicles than it has: its
        start hangar, and the spare pads (more than the vehicles starting there) of a hangar go to the
        vehicles whose segments lie nearest it along the tour (between `cuts`), one pad each."""
        m, pads = self.data.m, self.fleet.pads
        landing = [np.zeros(m, np.bool_) for _ in vehicles]
        for k, start in enumerate(self.fleet.starts):
            landing[k][start] = True
        spans = {k: (lo, hi) for k, lo, hi in zip(vehicles, cuts[:-1], cuts[1:], strict=True)}
        for h in range(m):
            spare = int(pads[h]) - self.fleet.starts.count(h)
            if spare <= 0:
                continue
            q = int(where[self.hangar_nearest[h]])

            def gap(k: int, q: int = q) -> tuple[float, int, int]:
                lo, hi = spans[k]
                inside = max(lo - q, 0, q - hi + 1) if hi > lo else np.inf
                return inside, abs(int(where[self.nearest[k]]) - q), k

            for k in sorted((k for k in vehicles if self.fleet.starts[k] != h), key=gap)[:spare]:
                landing[k][h] = True
        return list(landing)

    def objective(self, schedule: FleetSchedule, routes: Sequence[Sequence[Priced]], ratio: float) -> float:
        """The module docstring's f of a schedule."""
        latency = 0.0
        for vehicle, route in zip(self.fleet.vehicle_ids, routes, strict=True):
            for priced, timed in zip(route, schedule.of(vehicle), strict=True):
                latency += priced.latency_s + priced.risk * timed.depart_s
        secondary = self.scale.objective(self.weights, schedule.distance_m, ratio, latency)
        return schedule.makespan_s / self.t_ref + SECONDARY * secondary

    def balance(self, tour: np.ndarray, vehicles: list[int],
                landing: Sequence[np.ndarray | None]) -> list[int] | None:  # fmt: skip
        """Cut points (0 = c_0 <= ... <= c_M = n) that even out the vehicles' times: from equal shares of
        towers, each cut in turn moves, by bisection, to where its two vehicles' times cross (one's grows
        and the other's shrinks as it moves), for M passes; None if a vehicle cannot fly its share."""
        n, size = len(tour), len(vehicles)
        memo: dict[tuple[int, int, int], float] = {}

        def busy(j: int, lo: int, hi: int) -> float:
            if hi == lo:
                return 0.0
            key = (j, lo, hi)
            if key not in memo:
                sub, order = self.segment(tour[lo:hi], vehicles[j], self.data.limits, landing[vehicles[j]])
                memo[key] = self.busy_s(tour[lo:hi][order], split(sub, order))
            return memo[key]

        cuts = [round(j * n / size) for j in range(size + 1)]
        for _ in range(size if size > 1 else 0):
            for j in range(size - 1):
                lo, hi = cuts[j], cuts[j + 2]
                good, bad = lo, hi  # the cut moves right from `good`, left from `bad`
                while bad - good > 1:
                    mid = (good + bad) // 2
                    left, right = busy(j, lo, mid), busy(j + 1, mid, hi)
                    # a share a vehicle cannot fly (its start far outside it) is shrunk: it is no
                    # sign of the other vehicle's being the less busy
                    if left == np.inf or (right < np.inf and left < right):
                        good = mid
                    else:
                        bad = mid
                cuts[j + 1] = min((good, bad), key=lambda c: max(busy(j, lo, c), busy(j + 1, c, hi)))
        times = [busy(j, cuts[j], cuts[j + 1]) for j in range(size)]
        return cuts if max(times) < np.inf else None

    def busy_s(self, flown: np.ndarray, result: SplitResult) -> float:
        """A vehicle's time from its first take-off to its last landing, packs aside: flight plus swaps."""
        if not result.feasible:
            return np.inf
        route = price_route(self.instance, _sorties(flown, result))
        return sum(s.energy_s for s in route) + self.fleet.swap_s * (len(route) - 1)

    def segment(self, towers: np.ndarray, vehicle: int, limits: np.ndarray,
                landing: np.ndarray | None) -> tuple[KernelData, np.ndarray]:  # fmt: skip
        """The sub-problem of `towers` from the vehicle's start (its own node numbers 0..k-1), landing
        only where `landing` allows (None: anywhere), and the order the vehicle flies them in: out along
        the shorter side of its start and back, then on."""
        start = self.fleet.starts[vehicle]
        sub = sub_problem(self.data, towers, start, limits, landing)
        k = len(towers)
        hangar = self.data.xy[self.data.n + start]
        p = int(np.argmin(np.hypot(*(self.data.xy[towers] - hangar).T)))
        local = np.arange(k, dtype=np.int64)
        left, right = local[:p][::-1], local[p:]
        if len(left) <= len(right):
            order = np.concatenate([left[0::2], left[1::2][::-1], right])
        else:
            order = np.concatenate([right[0::2], right[1::2][::-1], left])
        return sub, order


def sub_problem(
    data: KernelData, towers: np.ndarray, start: int, limits: np.ndarray, landing: np.ndarray | None = None
) -> KernelData:
    """`data` restricted to `towers` (global node numbers), as towers 0..k-1 with every hangar after
    them, flown from hangar `start` within departure `limits`: what `split` and the local search take.
    `landing` (a mask over the hangars) keeps only those as the towers' candidate hangars, nearest first:
    the split lands nowhere else."""
    k, n, m = len(towers), data.n, data.m
    near, near_m = data.near_hangars[towers], data.near_hangar_m[towers]
    if landing is not None and not landing.all():
        allowed = np.flatnonzero(landing)
        gaps = np.hypot(*(data.xy[towers][:, None, :] - data.xy[n + allowed][None, :, :]).transpose(2, 0, 1))
        rank = np.argsort(gaps, axis=1, kind="stable")[:, : near.shape[1]]  # ties by hangar index
        near, near_m = allowed[rank], np.take_along_axis(gaps, rank, axis=1)
    rows = np.concatenate([towers, np.arange(n, n + m)])
    lift = data.lift
    if lift.shape[1]:
        local = np.full(n + m, FAR)
        local[rows] = np.arange(k + m)
        lift = data.lift[rows].copy()
        other = lift[:, :, 0]
        valid = other >= 0
        other[valid] = local[other[valid].astype(np.int64)]
    arrays = {
        "xy": data.xy[rows],
        "wp": data.wp[rows],
        "lift": lift,
        "risk": data.risk[towers],
        "inspect_s": data.inspect_s[towers],
        "near_hangars": near,
        "near_hangar_m": near_m,
        "limits": limits.astype(np.int64),
    }
    for name, value in arrays.items():  # read-only, as the instance's: the kernels' compiled types
        arrays[name] = np.ascontiguousarray(value)
        arrays[name].setflags(write=getattr(data, name).flags.writeable)
    return replace(data, n=k, start=start, max_towers=min(data.max_towers, k), **arrays)


def _sorties(order: np.ndarray, result: SplitResult) -> list[Sortie]:
    """The split's sorties as (from hangar, to hangar, tower node numbers)."""
    return [
        (int(result.hangars[j]), int(result.hangars[j + 1]),
         tuple(int(t) for t in order[result.starts[j] : result.starts[j + 1]]))
        for j in range(len(result.starts) - 1)
    ]  # fmt: skip
