"""Turning a tower order into a route, as the paper does and through our optimal split, and scoring it.

Every baseline searches over tower orders; a decoder makes the route and its objective, which is the
evaluator's objective for the weights (`planner.objective.Scale`), so all solvers are compared on one scale.

- "paper": the paper's greedy swap rule. Walk the order; before flying to the next tower, check that after
  inspecting it the UAV could still reach that tower's nearest hangar with the reserve left (and that the
  sortie's tower cap is not exceeded); if not, fly from the current tower to its nearest hangar, swap the
  battery and go on from there. The last tower flies to its nearest hangar. A tower that cannot be reached
  even from a fresh battery, and every departure over a hangar's limit, is a violation; the order's
  score is then the objective plus `PENALTY` per violation (the evaluator reports the same route as
  infeasible).
- "split": our optimal split (`planner.split`): the cheapest sorties and hangars for the order under the
  energy and departure limits, plus the order's ratio term. An order the split cannot fly falls back to
  the paper's decoding and its penalty, so that the search still sees how far from feasible it is.

The batch kernels run the split's dynamic programme directly (its exact variant); orders that would need
the split's Lagrangian fallback (many limited hangars) are handed to `planner.split.split`. Split costs are
memoised per run (populations repeat orders often): this saves time only, every scored order still counts
as one evaluation.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numba import njit

from planner.flight import CRUISE, FLAT, node_leg_s
from planner.kernel import KernelData, leg_m
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, SearchResult
from planner.split import INF, departure_radix, exact_fits, ratio_sum, split, split_cost, to_route

DecoderName = Literal["paper", "split"]
DECODERS: tuple[DecoderName, ...] = ("paper", "split")
PENALTY = 100.0
MEMO_SIZE = 1_000_000
_EPS = 1e-6  # the evaluator's tolerance on the reserve


@njit(cache=True, nogil=True)
def _greedy(order, xy, wp, lift, fm, up, down, risk, insp, nearest, n, start, usable, maxt, limits,
            route):  # fmt: skip
    """The paper's decoding of `order` into `route` (node numbers); returns the route length, distance,
    ratio sum, latency and the number of violations. Energy and time follow the flight model."""
    m = limits.shape[0]
    flat = fm[FLAT] > 0.0
    departures = np.zeros(m, np.int64)
    cur = n + start
    departures[start] += 1
    route[0] = cur
    length = 1
    energy = up[start]
    count = 0
    clock = up[start]
    distance = 0.0
    latency = 0.0
    violations = 0
    for k in range(order.shape[0]):
        t = order[k]
        home = nearest[t]
        home_s = leg_m(xy, t, n + home) / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, t, n + home)
        back = home_s + down[home]
        need = (
            energy
            + (leg_m(xy, cur, t) / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, cur, t))
            + insp[t]
            + back
        )
        if count > 0 and (need > usable + _EPS or count >= maxt):
            h = nearest[cur]
            distance += leg_m(xy, cur, n + h)
            clock += (
                (leg_m(xy, cur, n + h) / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, cur, n + h))
                + down[h]
                + up[h]
            )
            route[length] = n + h
            length += 1
            departures[h] += 1
            cur = n + h
            energy = up[h]
            count = 0
            need = (
                energy
                + (leg_m(xy, cur, t) / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, cur, t))
                + insp[t]
                + back
            )
        if need > usable + _EPS:
            violations += 1
        leg = leg_m(xy, cur, t) / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, cur, t)
        distance += leg_m(xy, cur, t)
        clock += leg
        latency += risk[t] * clock
        clock += insp[t]
        energy += leg + insp[t]
        cur = t
        count += 1
        route[length] = t
        length += 1
    h = n + nearest[cur]
    distance += leg_m(xy, cur, h)
    route[length] = h
    length += 1
    for j in range(m):
        if departures[j] > limits[j]:
            violations += departures[j] - limits[j]
    ratio = 0.0
    for k in range(order.shape[0] - 1):
        ratio += risk[order[k + 1]] / risk[order[k]]
    return length, distance, ratio, latency, violations


@njit(cache=True, nogil=True)
def _paper_costs(orders, xy, wp, lift, fm, up, down, risk, insp, nearest, n, start, usable, maxt, limits,
                 cd, cr, cl):  # fmt: skip
    """Penalised objective of each row of `orders` under the paper's decoding."""
    out = np.empty(orders.shape[0])
    route = np.empty(2 * n + 2, np.int64)
    for r in range(orders.shape[0]):
        _, distance, ratio, latency, bad = _greedy(
            orders[r], xy, wp, lift, fm, up, down, risk, insp, nearest, n, start, usable, maxt, limits,
            route,
        )  # fmt: skip
        out[r] = cd * distance + cr * ratio + cl * latency + PENALTY * bad
    return out


@njit(cache=True, nogil=True)
def _split_costs(orders, xy, wp, lift, fm, up, down, risk, insp, near, n, start, usable, maxt, cd, cr, cl,
                 limits, radix, exact):  # fmt: skip
    """Split cost plus ratio term of each row of `orders`; inf when the split cannot fly it, NaN when it
    needs the Lagrangian split (done by the caller)."""
    out = np.empty(orders.shape[0])
    for r in range(orders.shape[0]):
        order = orders[r]
        cost = split_cost(
            order, xy, wp, lift, fm, up, down, risk, insp, near, n, start, usable, maxt, cd, cl, limits,
            radix, exact,
        )  # fmt: skip
        if np.isnan(cost) or cost >= INF:
            out[r] = np.nan if np.isnan(cost) else np.inf
        else:
            out[r] = cost + cr * ratio_sum(order, risk)
    return out


class Decoder:
    """Scores tower orders (rows of an int64 array) and turns the best into a route."""

    def __init__(self, data: KernelData, name: DecoderName):
        if name not in DECODERS:
            raise ValueError(f"unknown decoder '{name}'; choose one of {', '.join(DECODERS)}")
        self.data, self.name = data, name
        d = data
        nearest = np.ascontiguousarray(d.near_hangars[:, 0])
        model = (d.xy, d.wp, d.lift, d.fm, d.up_s, d.down_s)
        self._walk = (*model, d.risk, d.inspect_s, nearest, d.n, d.start, d.usable_s, d.max_towers, d.limits)
        self._coefs = (d.coef_distance, d.coef_ratio, d.coef_latency)
        radix, codes = departure_radix(d.limits, d.n)
        self._memo: dict[bytes, float] = {}
        exact = exact_fits(d.n, d.near_hangars.shape[1], codes)
        self._split = (*model, d.risk, d.inspect_s, d.near_hangars, d.n, d.start, d.usable_s, d.max_towers,
                       *self._coefs, d.limits, radix, exact)  # fmt: skip

    @classmethod
    def of(cls, instance: Instance, weights: Weights, name: DecoderName) -> Decoder:
        return cls(KernelData.of(instance, weights), name)

    def costs(self, orders: np.ndarray) -> np.ndarray:
        """The objective of each order (row), with `PENALTY` per violation where it cannot be flown."""
        orders = np.ascontiguousarray(orders, dtype=np.int64)
        if self.name == "paper":
            return _paper_costs(orders, *self._walk, *self._coefs)
        memo = self._memo
        keys = [row.tobytes() for row in orders]
        new = [r for r, key in enumerate(keys) if key not in memo]
        if new:
            if len(memo) + len(new) > MEMO_SIZE:
                memo.clear()
            for r, cost in zip(new, self._split_costs(orders[new]), strict=True):
                memo[keys[r]] = float(cost)
        return np.array([memo[key] for key in keys])

    def _split_costs(self, orders: np.ndarray) -> np.ndarray:
        d = self.data
        out = _split_costs(orders, *self._split)
        for r in np.flatnonzero(np.isnan(out)):
            out[r] = split(d, orders[r]).cost + d.coef_ratio * ratio_sum(orders[r], d.risk)
        bad = ~np.isfinite(out)
        if bad.any():
            out[bad] = _paper_costs(orders[bad], *self._walk, *self._coefs)
        return out

    def route(self, order: np.ndarray) -> list[int]:
        """The route (node numbers) that `costs` scored for `order`."""
        d = self.data
        order = np.ascontiguousarray(order, dtype=np.int64)
        if self.name == "split":
            res = split(d, order)
            if res.feasible:
                return to_route(d, order, res)
        buf = np.empty(2 * d.n + 2, np.int64)
        length, *_ = _greedy(order, *self._walk, buf)
        return [int(v) for v in buf[:length]]


class Scorer:
    """Scores batches of orders for one run: counts evaluations against the monitor's budget, keeps the
    best order, and records each new best in the monitor's history."""

    def __init__(self, decoder: Decoder, monitor: Monitor):
        self.decoder = decoder
        self.monitor = monitor
        self.best_cost = float("inf")
        self.best_order = np.zeros(0, np.int64)

    def remaining(self) -> int | None:
        budget = self.monitor.stop.max_evaluations
        return None if budget is None else max(budget - self.monitor.evaluations, 0)

    def __call__(self, orders: np.ndarray) -> np.ndarray:
        """Costs of the rows of `orders`; rows beyond the evaluation budget are not scored (inf)."""
        left = self.remaining()
        count = orders.shape[0] if left is None else min(orders.shape[0], left)
        costs = np.full(orders.shape[0], np.inf)
        if count > 0:
            costs[:count] = self.decoder.costs(orders[:count])
            self.monitor.evaluated(count)
            k = int(np.argmin(costs))
            if costs[k] < self.best_cost - 1e-12:
                self.best_cost = float(costs[k])
                self.best_order = np.array(orders[k], dtype=np.int64)
            self.monitor.record(float(costs[k]))
        return costs

    def result(self) -> SearchResult:
        """The best order's route and the run's history."""
        return SearchResult(
            route=self.decoder.route(self.best_order),
            history=self.monitor.history,
            iterations=self.monitor.iteration,
            cancelled=self.monitor.cancelled,
        )
