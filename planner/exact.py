"""Exact solver for small instances: a mixed-integer program solved by HiGHS, used to prove optima.

It covers the distance objective and the paper's ratio risk term (both linear in which tower follows
which); the latency term is not linear in arcs and is left to the heuristic's split. Formulation, over
towers t, u and hangars h, with s the start hangar:

- The route is a Hamiltonian path over the towers in inspection order. Every step t -> u of it is one
  binary: ``x[t,u]`` (fly straight on within the sortie) or ``q[t,h,u]`` (land at h, swap the battery,
  take off from h to u). ``f[u]`` marks the first tower (reached from s), ``g[t,h]`` the last one and the
  final landing hangar. Each tower has one step in and one step out. Because every take-off is tied to
  the landing just before it at the same hangar, any solution is one physical walk s -> ... -> h; flow
  conservation at hangars follows and needs no constraint of its own.
- The order successor ``w[t,u] = x[t,u] + sum_h q[t,h,u]`` carries the ratio term ``risk[u] / risk[t]``,
  and positions ``p_t`` in 1..n with Desrochers-Laporte lifted MTZ constraints on ``w`` make the path
  one chain without cycles.
- Energy: ``e_t`` is the battery time spent when the inspection of t is done. A take-off from h to u
  gives ``e_u >= takeoff + d(h,u)/v + inspect_u``; ``x[t,u]`` gives ``e_u >= e_t + d(t,u)/v +
  inspect_u`` (big-M from bounds on e); a landing of t at h needs ``e_t + d(t,h)/v + landing <=
  usable``. Sortie size uses the same MTZ pattern on a counter ``k_t``.
- Departures from h (the first take-off when h = s, plus every ``q[., h, .]``) are capped by
  ``max_departures[h]``.
- Valid inequalities that tighten the weak MTZ relaxation: total flying and inspecting fits in
  (sorties) x (one battery); and rounded capacity cuts ``x(S, S) <= |S| - k(S)`` (a tower set S needs
  at least k(S) sortie segments, from a bin-packing bound on its towers' energy) with subtour cuts
  ``w(S, S) <= |S| - 1``. The cuts are separated greedily on the LP relaxation before branching.

The objective is ``a * distance_m + b * ratio_sum`` with ``(a, b)`` from `Scale.coefficients`, the same
as the evaluator's, scaled so that the costliest step costs 1000: HiGHS's absolute tolerances (about
1e-6) would otherwise take routes that differ in the seventh digit for equals. The returned route is
scored by `evaluate`, which stays the judge.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable
from dataclasses import dataclass, field

import highspy
import numpy as np
from highspy._core import _Highs

from planner.evaluate import Evaluation, evaluate
from planner.model import Instance
from planner.objective import Scale, Weights

# The program grows as towers^2 x hangars. Measured on 2 cores: paper20 is proven in 5-15 s, random
# 9-tower instances in well under a second on average; a 25-tower variant of paper20 still had a 2.3 %
# gap after 240 s, so beyond 25 towers an exact answer is out of reach.
MAX_TOWERS = 25
MAX_HANGARS = 8
_ON = 0.5  # a binary above this is taken as 1
_VIOLATION = 1e-4  # a cut must be violated by this much to be added
_CUT_ROUNDS = 50
_COST_SCALE = 1e3  # the largest step cost in the program, so that HiGHS's 1e-6 tolerances are fine


class InfeasibleError(ValueError):
    """No route meets the battery, departure and sortie-size limits of the instance."""


@dataclass(frozen=True)
class ExactResult:
    """The best route found; `proven_optimal` when HiGHS closed the gap within the time limit and the
    evaluator finds the route feasible.

    `objective` is the evaluator's score of `route`, `mip_objective` the program's value of it and
    `bound` the proven lower bound on every route's objective.
    """

    route: tuple[str, ...]
    objective: float
    mip_objective: float
    bound: float
    mip_gap: float
    proven_optimal: bool
    runtime_s: float
    cuts: int
    evaluation: Evaluation = field(repr=False)


Row = tuple[float, float, dict[int, float]]  # lower, upper, {column: coefficient}


@dataclass
class _Program:
    """Columns and rows collected in Python, handed to HiGHS in a few bulk calls."""

    cost: list[float] = field(default_factory=list)
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    integer: list[int] = field(default_factory=list)
    rows: list[Row] = field(default_factory=list)

    def binary(self, cost: float) -> int:
        self.integer.append(len(self.cost))
        return self.continuous(cost, 0.0, 1.0)

    def continuous(self, cost: float, lower: float, upper: float) -> int:
        self.cost.append(float(cost))
        self.lower.append(float(lower))
        self.upper.append(float(upper))
        return len(self.cost) - 1

    def row(self, lower: float, terms: dict[int, float], upper: float) -> None:
        self.rows.append((float(lower), float(upper), terms))

    def pass_relaxation(self, h: _Highs) -> None:
        """Give HiGHS all columns (continuous for now) and rows."""
        ncol = len(self.cost)
        h.addCols(
            ncol,
            np.array(self.cost),
            np.array(self.lower),
            np.array(self.upper),
            0,
            np.zeros(ncol, dtype=np.int32),
            np.zeros(0, dtype=np.int32),
            np.zeros(0),
        )
        _add_rows(h, self.rows)

    def make_integral(self, h: _Highs) -> None:
        kinds = np.full(len(self.integer), int(highspy.HighsVarType.kInteger), dtype=np.uint8)
        h.changeColsIntegrality(len(self.integer), np.array(self.integer, dtype=np.int32), kinds)


def _add_rows(h: _Highs, rows: list[Row]) -> int:
    """Append `rows` to HiGHS in one call, leaving out zero coefficients; returns how many."""
    starts: list[int] = []
    indices: list[int] = []
    values: list[float] = []
    for _, _, terms in rows:
        starts.append(len(indices))
        for col, coef in terms.items():
            if coef != 0.0:
                indices.append(col)
                values.append(float(coef))
    if rows:
        h.addRows(
            len(rows),
            np.array([r[0] for r in rows]),
            np.array([r[1] for r in rows]),
            len(indices),
            np.array(starts, dtype=np.int32),
            np.array(indices, dtype=np.int32),
            np.array(values),
        )
    return len(rows)


def _add(terms: dict[int, float], col: int, coef: float) -> None:
    terms[col] = terms.get(col, 0.0) + coef


@dataclass(frozen=True)
class _Segments:
    """Lower bound on how many sortie segments a set of towers needs (a bin-packing bound).

    Each tower costs its inspection plus at least its shortest way in (every tower is entered by a leg
    of its own sortie); one battery holds `capacity`: usable energy less take-off, landing and the
    shortest possible final landing leg.
    """

    item: np.ndarray
    capacity: float
    max_towers: int | None

    @classmethod
    def of(cls, inst: Instance) -> _Segments:
        n, uav = inst.num_towers, inst.uav
        d = np.array(inst.dist, dtype=float)
        np.fill_diagonal(d, np.inf)
        way_in = d[:, :n].min(axis=0) / uav.cruise_speed_mps
        capacity = uav.usable_s - uav.fixed_s - d[:n, n:].min() / uav.cruise_speed_mps
        return cls(inst.inspect_s + way_in, capacity, uav.max_towers_per_sortie)

    def needed(self, towers: list[int]) -> int:
        items = np.sort(self.item[towers])
        fit = int(np.searchsorted(np.cumsum(items), self.capacity + 1e-9, side="right"))
        if self.max_towers is not None:
            fit = min(fit, self.max_towers)
        by_count = math.ceil(len(towers) / max(fit, 1))
        by_energy = math.ceil(float(items.sum()) / self.capacity - 1e-9)
        return max(by_count, by_energy, 1)


@dataclass
class _Formulation:
    """The program for one instance and weights, with the column of every named variable."""

    inst: Instance
    weights: Weights
    prog: _Program = field(default_factory=_Program)
    x: dict[tuple[int, int], int] = field(default_factory=dict)
    q: dict[tuple[int, int, int], int] = field(default_factory=dict)
    f: dict[int, int] = field(default_factory=dict)
    g: dict[tuple[int, int], int] = field(default_factory=dict)
    unit: float = 1.0  # program cost per unit of objective, set by `build`

    def build(self) -> None:
        inst, uav, prog = self.inst, self.inst.uav, self.prog
        n, m, v = inst.num_towers, inst.num_hangars, uav.cruise_speed_mps
        d, risk, insp = inst.dist, inst.risk, inst.inspect_s
        a, b = Scale.of(inst).coefficients(self.weights)
        hangars = range(n, n + m)
        start = inst.start_node
        usable = uav.usable_s
        # earliest finish of t's inspection, latest one that still lets the UAV land somewhere
        lo = np.array([uav.takeoff_s + d[n:, t].min() / v + insp[t] for t in range(n)])
        hi = np.array([usable - uav.landing_s - d[t, n:].min() / v for t in range(n)])

        def can_land(t: int, hh: int) -> bool:
            return bool(lo[t] + d[t, hh] / v + uav.landing_s <= usable + 1e-9)

        def can_start(hh: int, u: int) -> bool:
            return bool(uav.takeoff_s + d[hh, u] / v + insp[u] <= hi[u] + 1e-9)

        for t in range(n):
            for u in range(n):
                if t == u:
                    continue
                ratio = b * risk[u] / risk[t]
                if lo[t] + d[t, u] / v + insp[u] <= hi[u] + 1e-9:
                    self.x[t, u] = prog.binary(a * d[t, u] + ratio)
                for hh in hangars:
                    if can_land(t, hh) and can_start(hh, u):
                        self.q[t, hh, u] = prog.binary(a * (d[t, hh] + d[hh, u]) + ratio)
        for u in range(n):
            if can_start(start, u):
                self.f[u] = prog.binary(a * d[start, u])
        for t in range(n):
            for hh in hangars:
                if can_land(t, hh):
                    self.g[t, hh] = prog.binary(a * d[t, hh])
        e = [prog.continuous(0.0, lo[t], max(hi[t], lo[t])) for t in range(n)]
        p = [prog.continuous(0.0, 1.0, float(n)) for _ in range(n)]

        ins: list[dict[int, float]] = [{} for _ in range(n)]
        outs: list[dict[int, float]] = [{} for _ in range(n)]
        take_off: list[dict[int, float]] = [{} for _ in range(n)]  # y[h,u] weighted by d(h,u)/v
        landing: list[dict[int, float]] = [{} for _ in range(n)]  # z[t,h] weighted by d(t,h)/v + landing
        departures: dict[int, dict[int, float]] = {hh: {} for hh in hangars}
        flight: dict[int, float] = {}  # every leg's flying time, for the total energy cut
        for (t, u), c in self.x.items():
            _add(outs[t], c, 1.0)
            _add(ins[u], c, 1.0)
            _add(flight, c, d[t, u] / v)
        for (t, hh, u), c in self.q.items():
            _add(outs[t], c, 1.0)
            _add(ins[u], c, 1.0)
            _add(take_off[u], c, d[hh, u] / v)
            _add(landing[t], c, d[t, hh] / v + uav.landing_s)
            _add(departures[hh], c, 1.0)
            _add(flight, c, (d[t, hh] + d[hh, u]) / v)
        for u, c in self.f.items():
            _add(ins[u], c, 1.0)
            _add(take_off[u], c, d[start, u] / v)
            _add(departures[start], c, 1.0)
            _add(flight, c, d[start, u] / v)
        for (t, hh), c in self.g.items():
            _add(outs[t], c, 1.0)
            _add(landing[t], c, d[t, hh] / v + uav.landing_s)
            _add(flight, c, d[t, hh] / v)

        for t in range(n):
            prog.row(1.0, ins[t], 1.0)
            prog.row(1.0, outs[t], 1.0)
        prog.row(1.0, dict.fromkeys(self.f.values(), 1.0), 1.0)
        prog.row(1.0, dict.fromkeys(self.g.values(), 1.0), 1.0)

        # energy: take-off, flying on within a sortie, landing
        for u in range(n):
            terms = {e[u]: 1.0}
            for c, coef in take_off[u].items():
                _add(terms, c, -coef)
            prog.row(uav.takeoff_s + insp[u], terms, math.inf)
            prog.row(-math.inf, {e[u]: 1.0, **landing[u]}, usable)
        step = {(t, u): d[t, u] / v + insp[u] for (t, u) in self.x}
        for (t, u), c in self.x.items():
            big = hi[t] + step[t, u] - lo[u]
            row = {e[u]: 1.0, e[t]: -1.0, c: -big}
            if (u, t) in self.x:  # lifted: flying u -> t pins e_t = e_u + step(u, t)
                row[self.x[u, t]] = -(big - step[t, u] - step[u, t])
            prog.row(step[t, u] - big, row, math.inf)
        # lifted bounds: a predecessor raises e_u above its own earliest finish, a successor caps e_t
        for u in range(n):
            row = {e[u]: 1.0}
            for t in range(n):
                if (t, u) in self.x and lo[t] + step[t, u] > lo[u]:
                    row[self.x[t, u]] = -(lo[t] + step[t, u] - lo[u])
            prog.row(lo[u], row, math.inf)
        for t in range(n):
            row = {e[t]: 1.0}
            for u in range(n):
                if (t, u) in self.x and hi[u] - step[t, u] < hi[t]:
                    row[self.x[t, u]] = hi[t] - (hi[u] - step[t, u])
            prog.row(-math.inf, row, hi[t])

        # one chain: lifted MTZ on the order successor, first at position 1, last at position n
        succ = self.successors()
        for (t, u), cols in succ.items():
            row = {p[t]: 1.0, p[u]: -1.0}
            for c in cols:
                _add(row, c, float(n))
            for c in succ.get((u, t), []):
                _add(row, c, float(n - 2))
            prog.row(-math.inf, row, float(n - 1))
        for u, c in self.f.items():
            prog.row(-math.inf, {p[u]: 1.0, c: float(n - 1)}, float(n))
        for t in range(n):
            row = {p[t]: 1.0}
            for hh in hangars:
                if (t, hh) in self.g:
                    row[self.g[t, hh]] = -float(n - 1)
            prog.row(1.0, row, math.inf)

        for hh in hangars:
            cap = int(inst.max_departures[hh - n])
            if cap < n:
                prog.row(-math.inf, departures[hh], float(cap))

        cap_towers = uav.max_towers_per_sortie
        if cap_towers is not None and cap_towers < n:
            k = [prog.continuous(0.0, 1.0, float(cap_towers)) for _ in range(n)]
            for (t, u), c in self.x.items():
                prog.row(1.0 - cap_towers, {k[u]: 1.0, k[t]: -1.0, c: -float(cap_towers)}, math.inf)

        # total energy fits the batteries: sorties * (usable - fixed) >= flying + inspecting
        per_sortie = usable - uav.fixed_s
        terms = {c: -coef for c, coef in flight.items()}
        for c in self.q.values():
            _add(terms, c, per_sortie)
        prog.row(float(insp.sum()) - per_sortie, terms, math.inf)
        # and the capacity cut for all towers: enough sorties
        lo_cut, hi_cut, cut = self.capacity_cut(list(range(n)), _Segments.of(inst))
        prog.row(lo_cut, cut, hi_cut)

        largest = max(prog.cost)
        self.unit = _COST_SCALE / largest if largest > 0 else 1.0
        prog.cost = [c * self.unit for c in prog.cost]

    def successors(self) -> dict[tuple[int, int], list[int]]:
        """Columns of w[t,u]: the straight step and every step via a hangar."""
        succ: dict[tuple[int, int], list[int]] = {}
        for (t, u), c in self.x.items():
            succ.setdefault((t, u), []).append(c)
        for (t, _, u), c in self.q.items():
            succ.setdefault((t, u), []).append(c)
        return succ

    def capacity_cut(self, towers: list[int], segments: _Segments) -> Row:
        """x(S, S) <= |S| - k(S) as a row (lower, upper, terms)."""
        inside = set(towers)
        terms = {c: 1.0 for (t, u), c in self.x.items() if t in inside and u in inside}
        return -math.inf, float(len(towers) - segments.needed(towers)), terms

    def subtour_cut(self, towers: list[int]) -> Row:
        """w(S, S) <= |S| - 1 as a row (lower, upper, terms)."""
        inside = set(towers)
        terms = {c: 1.0 for (t, u), c in self.x.items() if t in inside and u in inside}
        terms.update({c: 1.0 for (t, _, u), c in self.q.items() if t in inside and u in inside})
        return -math.inf, float(len(towers) - 1), terms

    def route(self, values: np.ndarray) -> list[str]:
        """Follow the chosen steps from the start hangar to the final landing."""
        inst = self.inst
        first = [u for u, c in self.f.items() if values[c] > _ON]
        step: dict[int, tuple[int | None, int]] = {}
        for (t, u), c in self.x.items():
            if values[c] > _ON:
                step[t] = (None, u)
        for (t, hh, u), c in self.q.items():
            if values[c] > _ON:
                step[t] = (hh, u)
        last = {t: hh for (t, hh), c in self.g.items() if values[c] > _ON}
        nodes = [inst.start_node, first[0]]
        while nodes[-1] not in last:
            hangar, nxt = step[nodes[-1]]
            if hangar is not None:
                nodes.append(hangar)
            nodes.append(nxt)
        nodes.append(last[nodes[-1]])
        return [inst.node_id(v) for v in nodes]


def _greedy_sets(weight: np.ndarray, largest: int) -> Iterable[tuple[list[int], float]]:
    """Tower sets grown from every seed by adding the tower most tied to the set, each with the total
    `weight` of the arcs inside it."""
    n = len(weight)
    sym = weight + weight.T
    for seed in range(n):
        chosen = [seed]
        inside = 0.0
        tie = sym[seed].copy()
        tie[seed] = -np.inf
        while len(chosen) < largest:
            nxt = int(np.argmax(tie))
            inside += float(tie[nxt])
            chosen.append(nxt)
            tie += sym[nxt]
            tie[chosen] = -np.inf
            yield list(chosen), inside


def _separate(
    model: _Formulation, values: np.ndarray, segments: _Segments, seen: set[tuple[str, frozenset[int]]]
) -> list[Row]:
    """Violated capacity and subtour cuts for the LP point `values` (not already in `seen`)."""
    n = model.inst.num_towers
    x = np.zeros((n, n))
    for (t, u), c in model.x.items():
        x[t, u] += values[c]
    w = x.copy()
    for (t, _, u), c in model.q.items():
        w[t, u] += values[c]
    cuts = []
    for towers, inside in _greedy_sets(x, n):
        need = segments.needed(towers)
        key = ("capacity", frozenset(towers))
        if need > 1 and inside > len(towers) - need + _VIOLATION and key not in seen:
            seen.add(key)
            cuts.append(model.capacity_cut(towers, segments))
    for towers, inside in _greedy_sets(w, n - 1):
        key = ("subtour", frozenset(towers))
        if inside > len(towers) - 1 + _VIOLATION and key not in seen:
            seen.add(key)
            cuts.append(model.subtour_cut(towers))
    return cuts


def solve_exact(
    inst: Instance, weights: Weights | None = None, time_limit_s: float = 60.0, rel_gap: float = 1e-7
) -> ExactResult:
    """Solve `inst` to optimality (or the best within `time_limit_s`) for distance and the ratio term."""
    weights = weights or Weights()
    if weights.risk_term != "ratio":
        raise ValueError(
            f"the exact solver handles risk_term 'ratio' only (got '{weights.risk_term}'): "
            "the latency term is not linear in the route's arcs"
        )
    if inst.flight is not None:
        raise ValueError(
            "the exact solver prices the paper's flat model only (level legs at cruise speed); this "
            "instance has a 3-D flight model (its 'flight' object): use the solver 'hgs'"
        )
    if inst.num_towers > MAX_TOWERS or inst.num_hangars > MAX_HANGARS:
        raise ValueError(
            f"the exact solver takes at most {MAX_TOWERS} towers and {MAX_HANGARS} hangars; "
            f"'{inst.name}' has {inst.num_towers} towers and {inst.num_hangars} hangars"
        )
    if not time_limit_s > 0:
        raise ValueError(f"time_limit_s must be > 0, got {time_limit_s}")
    if not 0 <= rel_gap < 1:
        raise ValueError(f"rel_gap must be in [0, 1), got {rel_gap}")
    began = time.perf_counter()
    model = _Formulation(inst, weights)
    model.build()
    # the wrapper class highspy.Highs prints a banner on construction; the core class stays quiet
    h = _Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("random_seed", 0)
    model.prog.pass_relaxation(h)
    segments = _Segments.of(inst)
    seen: set[tuple[str, frozenset[int]]] = set()
    cuts = 0
    for _ in range(_CUT_ROUNDS):
        h.setOptionValue("time_limit", max(time_limit_s - (time.perf_counter() - began), 1e-3))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            break
        added = _add_rows(h, _separate(model, np.asarray(h.getSolution().col_value), segments, seen))
        if not added:
            break
        cuts += added
    # drop the LP point: HiGHS would take it as a MIP start, and 1.16 then misreports the objective
    # (it loses presolve's objective offset when it repairs such a start)
    h.clearSolver()
    model.prog.make_integral(h)
    for option, value in (
        ("time_limit", max(time_limit_s - (time.perf_counter() - began), 1e-3)),
        ("mip_rel_gap", rel_gap),
        ("mip_abs_gap", 1e-9),
    ):
        h.setOptionValue(option, value)
    h.run()
    status = h.getModelStatus()
    info = h.getInfo()
    if status == highspy.HighsModelStatus.kInfeasible:
        raise InfeasibleError(
            f"'{inst.name}' has no route that meets the battery, departure and sortie-size limits"
        )
    if info.primal_solution_status != int(highspy.SolutionStatus.kSolutionStatusFeasible):
        raise TimeoutError(
            f"no route found for '{inst.name}' within {time_limit_s} s "
            f"(HiGHS: {h.modelStatusToString(status)})"
        )
    route = model.route(np.asarray(h.getSolution().col_value))
    evaluation = evaluate(inst, route, weights)
    return ExactResult(
        route=tuple(route),
        objective=evaluation.objective,
        mip_objective=float(info.objective_function_value) / model.unit,
        bound=float(info.mip_dual_bound) / model.unit,
        mip_gap=float(info.mip_gap),
        # the evaluator judges: a route HiGHS accepted within its tolerances but the evaluator does not
        # is returned for inspection, never as a proven optimum
        proven_optimal=status == highspy.HighsModelStatus.kOptimal and evaluation.feasible,
        runtime_s=time.perf_counter() - began,
        cuts=cuts,
        evaluation=evaluation,
    )
