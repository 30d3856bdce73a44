"""Exact fleet planning for small lines: a mixed-integer program solved by HiGHS that proves the least
makespan, used to judge the fleet heuristic (`planner.fleet.solve`) where an optimum can be known.

The program is a set partitioning over sorties with one hangar walk per vehicle:

- **Sorties.** Every sortie that could fly is enumerated: from hangar a, a set S of towers, landing at
  hangar b, with S in its quickest order (Held-Karp over the subsets, energy first, then distance),
  within one battery's `usable_s` and the towers-per-sortie cap, and priced like `planner.fleet.check`
  (take-off, the legs' `Instance.leg_s`, the inspections, landing). Empty hops a -> b (a != b) are
  sorties too: a vehicle may have to move to a hangar it can reach its towers from. The quickest order
  is enough: a schedule flying S in a slower order lands no earlier.
- **Columns.** ``y[v, s]`` is how often vehicle v flies sortie s (binary for a sortie with towers, at
  most n + 1 for an empty hop), ``end[v, h]`` marks where v stays at the end, T is the makespan.
- **Rows.** Each tower is in exactly one chosen sortie; per vehicle, flow conservation on the hangars
  with its sorties as arcs (out - in = 1 at its start, -1 at its end, 0 elsewhere); each hangar's
  `max_departures` over all vehicles; ``T >= sum_s y[v, s] * (energy_s + swap_s) - swap_s`` per
  vehicle (its sorties back to back, no swap after the last). (Ordering the loads of vehicles that
  start at the same hangar, to break their symmetry, made HiGHS slower on the test lines: left out.)
- **Lazy walk cuts.** Balanced flows may still fall apart into a walk from the start plus cycles
  elsewhere. After each solve every vehicle's arcs are split into connected hangar sets; a set C with
  arcs that does not hold the vehicle's start gets, for every vehicle w starting outside C and every
  sortie e inside C that was flown, ``y[w, e] <= ub_e * sum(y[w, f] for f entering C)``; then HiGHS
  solves again, until every vehicle's sorties form one walk from its start (an Euler trail).

That program relaxes the pack and pad rules of `planner.fleet.model`: its optimum is a lower bound on
every fleet schedule's makespan. The schedule is then built from it, each vehicle's sorties back to back
along its walk from time 0, and judged by `planner.fleet.check`: if the check passes, the relaxation's
optimum flies, so it is the optimum of the full problem (``optimal``). If packs or pads are broken, the
schedule is returned with its violations and ``optimal`` is False; the bound stays a bound.

Among the schedules with the least makespan, a second solve (T capped at the optimum) takes the one with
the least total time in the air, so that vehicles off the critical path fly no needless hops. It may
take as long as the first solve, no longer; if it has no answer by then, the first solve's schedule
stands (the makespan is the same).

Sizes: sorties grow as 2^towers x hangars^2, columns as that times the vehicles. Measured on 2 shared
cores (tests/planner/test_fleet_exact.py's line, about three towers a battery): 8 towers with a hangar
at each end, 122 sorties, are proven in 0.1-0.5 s for 1, 2 and 3 vehicles; with a third hangar off the
middle, 361 sorties, in 0.1-2.6 s, except two vehicles from one end: 10 s (150 walk cuts in several
rounds; putting every hangar set's cuts in at once was no faster).
"""

from __future__ import annotations

import itertools
import math
import time
from collections import defaultdict
from dataclasses import dataclass, field

import highspy
import numpy as np
from highspy._core import _Highs

from planner.exact import InfeasibleError, Row, _add_rows, _Program
from planner.fleet.check import check
from planner.fleet.model import Fleet, FleetSchedule, TimedSortie
from planner.model import Instance

MAX_TOWERS = 10
MAX_HANGARS = 4
_ON = 0.5  # a binary above this is taken as 1
_FITS_S = 1e-9  # a sortie fits one battery up to this much over


@dataclass(frozen=True)
class ExactFleetResult:
    """The best schedule found, its makespan and HiGHS's proven lower bound on every schedule's.

    `optimal`: HiGHS closed the relaxation and `violations` (the checker's) is empty, so no schedule
    lands its last sortie earlier than `makespan_s`.
    """

    schedule: FleetSchedule
    makespan_s: float
    optimal: bool
    lower_bound_s: float
    violations: tuple[str, ...]
    sorties: int
    cuts: int
    runtime_s: float


@dataclass(frozen=True)
class _Sortie:
    """A sortie the program may choose: hangar indices, towers in flight order, its price."""

    start: int
    end: int
    towers: tuple[int, ...]
    energy_s: float
    distance_m: float


def _price(inst: Instance, start: int, towers: tuple[int, ...], end: int) -> tuple[float, float]:
    """Distance (m) and energy (s in the air) of flying `towers` in order from hangar `start` to `end`."""
    n = inst.num_towers
    nodes = [n + start, *towers, n + end]
    distance = sum(inst.leg_m(p, q) for p, q in itertools.pairwise(nodes))
    energy = float(inst.up_s[start] + inst.down_s[end])
    energy += sum(inst.leg_s(p, q) for p, q in itertools.pairwise(nodes))
    energy += sum(float(inst.inspect_s[t]) for t in towers)
    return distance, energy


def enumerate_sorties(inst: Instance) -> list[_Sortie]:
    """Every sortie within one battery: each (from, tower set, to) in its quickest order, and every empty
    hop between two hangars."""
    n, m, usable = inst.num_towers, inst.num_hangars, inst.uav.usable_s
    cap = inst.uav.max_towers_per_sortie or n
    leg = np.array([[inst.leg_s(p, q) for q in range(n + m)] for p in range(n + m)])
    dist = np.array([[inst.leg_m(p, q) for q in range(n + m)] for p in range(n + m)])
    home = float(inst.down_s.min()) + leg[:n, n:].min(axis=1)  # least energy from a tower to a pad
    out: list[_Sortie] = []
    for a in range(m):
        # best[mask][t]: (energy, distance, order) of the quickest way from a over the towers in mask,
        # ending at t's inspection
        best: dict[int, dict[int, tuple[float, float, tuple[int, ...]]]] = defaultdict(dict)
        for t in range(n):
            e = float(inst.up_s[a]) + leg[n + a, t] + float(inst.inspect_s[t])
            if e + home[t] <= usable + _FITS_S:
                best[1 << t][t] = (e, dist[n + a, t], (t,))
        for mask in sorted(range(1, 1 << n), key=int.bit_count):
            ends = best.get(mask)
            if not ends:
                continue
            for b in range(m):
                e, d, order = min(
                    (e + leg[t, n + b] + float(inst.down_s[b]), d + dist[t, n + b], order)
                    for t, (e, d, order) in ends.items()
                )
                if e <= usable + _FITS_S:
                    out.append(_Sortie(a, b, order, e, d))
            if mask.bit_count() == cap:
                continue
            for t, (e, d, order) in ends.items():
                for u in range(n):
                    if mask >> u & 1:
                        continue
                    e2 = e + leg[t, u] + float(inst.inspect_s[u])
                    if e2 + home[u] > usable + _FITS_S:
                        continue
                    here = best[mask | 1 << u]
                    item = (e2, d + dist[t, u], (*order, u))
                    if u not in here or item < here[u]:
                        here[u] = item
        for b in range(m):
            if a != b:
                e = float(inst.up_s[a]) + leg[n + a, n + b] + float(inst.down_s[b])
                if e <= usable + _FITS_S:
                    out.append(_Sortie(a, b, (), e, dist[n + a, n + b]))
    return out


@dataclass
class _Formulation:
    """The program for one instance and fleet, with the column of every named variable."""

    inst: Instance
    fleet: Fleet
    sorties: list[_Sortie]
    prog: _Program = field(default_factory=_Program)
    y: dict[tuple[int, int], int] = field(default_factory=dict)  # (vehicle, sortie) -> column
    bound: dict[int, int] = field(default_factory=dict)  # sortie -> upper bound of its y
    makespan: int = -1
    cut_sets: set[frozenset[int]] = field(default_factory=set)

    def build(self) -> None:
        inst, fleet, prog = self.inst, self.fleet, self.prog
        n, m, swap = inst.num_towers, inst.num_hangars, fleet.swap_s
        self.makespan = prog.continuous(1.0, 0.0, math.inf)
        covers: list[dict[int, float]] = [{} for _ in range(n)]
        departures: list[dict[int, float]] = [{} for _ in range(m)]
        for k, s in enumerate(self.sorties):
            self.bound[k] = 1 if s.towers else n + 1
        for v in range(fleet.size):
            flow: list[dict[int, float]] = [{} for _ in range(m)]
            load: dict[int, float] = {}
            for k, s in enumerate(self.sorties):
                c = self.y[v, k] = prog.continuous(0.0, 0.0, float(self.bound[k]))
                prog.integer.append(c)
                for t in s.towers:
                    covers[t][c] = 1.0
                departures[s.start][c] = 1.0
                flow[s.start][c] = flow[s.start].get(c, 0.0) + 1.0
                flow[s.end][c] = flow[s.end].get(c, 0.0) - 1.0
                load[c] = s.energy_s + swap
            ends = [prog.binary(0.0) for _ in range(m)]
            for h in range(m):
                rhs = 1.0 if h == fleet.starts[v] else 0.0
                prog.row(rhs, {**flow[h], ends[h]: 1.0}, rhs)
            prog.row(1.0, dict.fromkeys(ends, 1.0), 1.0)
            prog.row(-swap, {self.makespan: 1.0, **{c: -w for c, w in load.items()}}, math.inf)
        for t in range(n):
            prog.row(1.0, covers[t], 1.0)
        for h in range(m):
            if int(inst.max_departures[h]) < len(self.sorties) * fleet.size:
                prog.row(-math.inf, departures[h], float(inst.max_departures[h]))

    def chosen(self, values: np.ndarray, v: int) -> list[_Sortie]:
        """Vehicle v's sorties in `values`, each as often as it is flown."""
        return [s for k, s in enumerate(self.sorties) for _ in range(round(float(values[self.y[v, k]])))]

    def walk_cuts(self, values: np.ndarray) -> list[Row]:
        """Cuts against every vehicle's sorties that lie in a hangar set its walk never reaches."""
        cuts: list[Row] = []
        for v in range(self.fleet.size):
            flown = [self.sorties[k] for k in range(len(self.sorties)) if values[self.y[v, k]] > _ON]
            for group in _components([(s.start, s.end) for s in flown]):
                if self.fleet.starts[v] not in group:
                    cuts += self.reach_cuts(frozenset(group))
        return cuts

    def reach_cuts(self, group: frozenset[int]) -> list[Row]:
        """For each vehicle starting outside the hangar set `group` and each sortie inside it: flown
        only if the vehicle flies into the set (once per set)."""
        if group in self.cut_sets:
            return []
        self.cut_sets.add(group)
        inside = [k for k, s in enumerate(self.sorties) if s.start in group and s.end in group]
        entering = [k for k, s in enumerate(self.sorties) if s.start not in group and s.end in group]
        cuts: list[Row] = []
        for w in range(self.fleet.size):
            if self.fleet.starts[w] in group:
                continue
            into = {self.y[w, f]: -1.0 for f in entering}
            cuts += [(-math.inf, 0.0, {self.y[w, k]: 1.0 / self.bound[k], **into}) for k in inside]
        return cuts


def _components(arcs: list[tuple[int, int]]) -> list[set[int]]:
    """The hangar sets that `arcs` connect (direction ignored)."""
    parent: dict[int, int] = {}

    def root(h: int) -> int:
        parent.setdefault(h, h)
        while parent[h] != h:
            parent[h] = parent[parent[h]]
            h = parent[h]
        return h

    for a, b in arcs:
        parent[root(a)] = root(b)
    groups: dict[int, set[int]] = defaultdict(set)
    for h in list(parent):
        groups[root(h)].add(h)
    return list(groups.values())


def _walk(start: int, sorties: list[_Sortie]) -> list[_Sortie]:
    """The sorties in an order that flies them as one walk from hangar `start` (Hierholzer)."""
    out: dict[int, list[_Sortie]] = defaultdict(list)
    for s in sorted(sorties, key=lambda s: (s.end, s.towers)):
        out[s.start].append(s)
    stack: list[tuple[int, _Sortie | None]] = [(start, None)]
    trail: list[_Sortie] = []
    while stack:
        at, via = stack[-1]
        if out[at]:
            s = out[at].pop()
            stack.append((s.end, s))
        else:
            stack.pop()
            if via is not None:
                trail.append(via)
    if len(trail) != len(sorties):
        raise AssertionError("a vehicle's sorties do not form one walk from its start")
    return trail[::-1]


def _timetable(inst: Instance, fleet: Fleet, walks: list[list[_Sortie]]) -> FleetSchedule:
    """Each vehicle's walk back to back from time 0, `swap_s` on the pad between two sorties."""
    timed: list[TimedSortie] = []
    for vehicle, walk in zip(fleet.vehicle_ids, walks, strict=True):
        clock = 0.0
        for s in walk:
            distance, energy = _price(inst, s.start, s.towers, s.end)
            timed.append(
                TimedSortie(
                    vehicle=vehicle,
                    from_hangar=inst.hangar_ids[s.start],
                    to_hangar=inst.hangar_ids[s.end],
                    towers=tuple(inst.tower_ids[t] for t in s.towers),
                    depart_s=clock,
                    land_s=clock + energy,
                    distance_m=distance,
                    energy_s=energy,
                )
            )
            clock += energy + fleet.swap_s
    return FleetSchedule(tuple(timed))


@dataclass
class _Run:
    """The outcome of solving until every vehicle's sorties form one walk (or the time is up)."""

    values: np.ndarray | None
    proven: bool
    bound: float
    cuts: int


def _solve_walks(h: _Highs, model: _Formulation, deadline: float) -> _Run:
    run = _Run(None, False, -math.inf, 0)
    while True:
        # a kept solution would be a MIP start that the new cuts make infeasible: start clean
        h.clearSolver()
        h.setOptionValue("time_limit", max(deadline - time.perf_counter(), 1e-3))
        h.run()
        status, info = h.getModelStatus(), h.getInfo()
        if status == highspy.HighsModelStatus.kInfeasible:
            raise InfeasibleError("no fleet schedule covers every tower within one battery a sortie")
        if math.isfinite(info.mip_dual_bound):
            run.bound = max(run.bound, float(info.mip_dual_bound))
        if info.primal_solution_status != int(highspy.SolutionStatus.kSolutionStatusFeasible):
            return run
        values = np.asarray(h.getSolution().col_value)
        cuts = model.walk_cuts(values)
        if not cuts:
            run.values, run.proven = values, status == highspy.HighsModelStatus.kOptimal
            return run
        if status != highspy.HighsModelStatus.kOptimal or time.perf_counter() >= deadline:
            return run
        run.cuts += _add_rows(h, cuts)


def solve_fleet_exact(instance: Instance, fleet: Fleet, time_limit_s: float = 60.0) -> ExactFleetResult:
    """The least-makespan schedule of `fleet` on `instance`, proven within `time_limit_s` when possible."""
    n, m = instance.num_towers, instance.num_hangars
    if n > MAX_TOWERS or m > MAX_HANGARS:
        raise ValueError(
            f"the exact fleet solver takes at most {MAX_TOWERS} towers and {MAX_HANGARS} hangars; "
            f"'{instance.name}' has {n} towers and {m} hangars"
        )
    if fleet.battery_sets.shape != (m,):
        raise ValueError(f"the fleet describes {fleet.battery_sets.shape[0]} hangars, the instance {m}")
    if not time_limit_s > 0:
        raise ValueError(f"time_limit_s must be > 0, got {time_limit_s}")
    began = time.perf_counter()
    deadline = began + time_limit_s
    model = _Formulation(instance, fleet, enumerate_sorties(instance))
    model.build()
    h = _Highs()  # the core class: the wrapper prints a banner on construction
    h.setOptionValue("output_flag", False)
    h.setOptionValue("random_seed", 0)
    h.setOptionValue("mip_rel_gap", 1e-9)
    h.setOptionValue("mip_abs_gap", 1e-6)
    model.prog.pass_relaxation(h)
    model.prog.make_integral(h)
    first = _solve_walks(h, model, deadline)
    first_s = time.perf_counter() - began
    if first.values is None:
        raise TimeoutError(
            f"no fleet schedule found for '{instance.name}' within {time_limit_s} s "
            f"(lower bound {first.bound:.1f} s)"
        )
    values, cuts = first.values, first.cuts
    if first.proven:
        # the least air time among the least-makespan schedules: T capped, the sorties' energy as cost
        best = float(values[model.makespan])
        h.changeColBounds(model.makespan, 0.0, best + 1e-9 * max(1.0, best))
        h.changeColCost(model.makespan, 0.0)
        columns = np.array(list(model.y.values()), dtype=np.int32)
        energy = np.array([model.sorties[k].energy_s for _, k in model.y])
        h.changeColsCost(len(columns), columns, energy)
        second = _solve_walks(h, model, min(deadline, time.perf_counter() + max(first_s, 1.0)))
        cuts += second.cuts
        if second.values is not None:
            values = second.values
    walks = [_walk(fleet.starts[v], model.chosen(values, v)) for v in range(fleet.size)]
    schedule = _timetable(instance, fleet, walks)
    violations = tuple(check(instance, fleet, schedule))
    makespan = schedule.makespan_s
    return ExactFleetResult(
        schedule=schedule,
        makespan_s=makespan,
        optimal=first.proven and not violations and makespan <= first.bound + 1e-6 * max(1.0, makespan),
        lower_bound_s=first.bound,
        violations=violations,
        sorties=len(model.sorties),
        cuts=cuts,
        runtime_s=time.perf_counter() - began,
    )
