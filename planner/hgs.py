"""Our solver: a hybrid genetic search over tower orders (after Vidal's HGS, as in PyVRP).

Individuals are giant tours (tower orders). Each child of an order crossover is "educated": the optimal
split chooses sorties and hangars, local search moves towers within and across sorties under the energy
limits with both risk terms in the move evaluation, and the split runs again, until neither improves.
Survivors are chosen by a biased fitness that ranks cost and contribution to diversity (broken-pairs
distance), and the population restarts around the best after long stagnation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.construct import initial_orders
from planner.kernel import KernelData
from planner.local_search import local_search, tower_neighbours
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, SearchResult
from planner.split import SplitResult, ratio_sum, split, to_route


@dataclass(frozen=True)
class HGSParams:
    """Population sizes and search knobs; the defaults follow PyVRP's where they apply."""

    min_pop: int = 25
    generation: int = 40
    elite: int = 4
    close: int = 5
    neighbours: int = 8
    restart_after: int = 2000
    block_moves_up_to: int = 60

    def __post_init__(self) -> None:
        if min(self.min_pop, self.generation, self.elite, self.close, self.neighbours) < 1:
            raise ValueError("HGS parameters must be >= 1")


@dataclass(eq=False)
class Individual:
    order: np.ndarray
    route: SplitResult
    cost: float
    succ: np.ndarray


@njit(cache=True, nogil=True)
def _ox(p1, p2, i, j):
    """Order crossover: p1[i..j] kept in place, the rest filled in p2's order after j."""
    n = p1.shape[0]
    child = np.full(n, -1, np.int64)
    used = np.zeros(n, np.bool_)
    k = i
    while True:
        child[k] = p1[k]
        used[p1[k]] = True
        if k == j:
            break
        k = (k + 1) % n
    w = (j + 1) % n
    for q in range(n):
        g = p2[(j + 1 + q) % n]
        if not used[g]:
            child[w] = g
            used[g] = True
            w = (w + 1) % n
    return child


def _successors(order: np.ndarray) -> np.ndarray:
    succ = np.empty(len(order), np.int64)
    succ[order[:-1]] = order[1:]
    succ[order[-1]] = -1
    return succ


def _broken_pairs(succ: np.ndarray, others: np.ndarray) -> np.ndarray:
    """For each row of `others` (successor arrays), the share of `succ`'s links it has in neither
    direction, and the same the other way round (the distance is made symmetric by averaging)."""
    n = succ.shape[0]
    idx = np.arange(n)

    def broken(s: np.ndarray, o: np.ndarray) -> np.ndarray:
        valid = s >= 0
        back = o[:, np.where(valid, s, 0)] == idx
        same = valid & ((o == s) | back)
        return 1.0 - same.sum(axis=1) / max(int(valid.sum()), 1)

    there = broken(succ, others)
    back = np.array([broken(o, succ[None, :])[0] for o in others])
    return 0.5 * (there + back)


class HGS:
    """Callable solver (see `planner.search.Solver`)."""

    def __init__(self, params: HGSParams | None = None):
        self.params = params or HGSParams()

    def __call__(
        self, instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator
    ) -> SearchResult:
        data = KernelData.of(instance, weights)
        nb = tower_neighbours(data, self.params.neighbours)
        search = _Search(data, nb, self.params, monitor, rng)
        best = search.run()
        return SearchResult(
            route=[] if best is None else to_route(data, best.order, best.route),
            history=monitor.history,
            iterations=monitor.iteration,
            cancelled=monitor.cancelled,
        )


class _Search:
    def __init__(
        self, data: KernelData, nb: np.ndarray, params: HGSParams, monitor: Monitor, rng: np.random.Generator
    ):
        self.data, self.nb, self.p, self.monitor, self.rng = data, nb, params, monitor, rng
        self.pop: list[Individual] = []
        self.best: Individual | None = None
        self.div = np.zeros((0, 0))
        self.penalties = np.zeros(data.m)  # the split's departure penalties, shared by all its calls

    def educate(self, order: np.ndarray) -> Individual | None:
        """Split, then alternate local search and split until neither improves or time is up."""
        d = self.data
        deadline = self.monitor.deadline()
        route = split(d, order, deadline, self.penalties)
        self.monitor.evaluated()
        if not route.feasible:
            return None
        cost = route.cost + d.coef_ratio * ratio_sum(order, d.risk)
        for _ in range(20):
            if self.monitor.done():
                break
            new_order, _starts, moves = local_search(
                d, order, route.starts, route.hangars, self.nb, self.rng, deadline=deadline
            )
            ratio = d.coef_ratio * ratio_sum(new_order, d.risk)
            new_route = split(d, new_order, deadline, self.penalties, cutoff=cost - ratio - 1e-12)
            self.monitor.evaluated(moves + 1)
            new_cost = new_route.cost + ratio
            if not new_cost < cost - 1e-12:
                if d.n > self.p.block_moves_up_to:
                    break
                new_order, new_route, new_cost = self.block_moves(order, route, cost)
                if not new_cost < cost - 1e-12:
                    break
            order, route, cost = new_order, new_route, new_cost
        return Individual(order, route, cost, _successors(order))

    def block_moves(
        self, order: np.ndarray, route: SplitResult, cost: float
    ) -> tuple[np.ndarray, SplitResult, float]:
        """Reorder whole sorties (reverse one, or move one elsewhere in the sequence) and re-split:
        escapes local optima where every sortie is good but they are flown in a poor sequence."""
        d = self.data
        blocks = [order[route.starts[k] : route.starts[k + 1]] for k in range(len(route.starts) - 1)]
        count = len(blocks)
        candidates: list[list[np.ndarray]] = []
        for k in range(count):
            candidates.append([*blocks[:k], blocks[k][::-1], *blocks[k + 1 :]])
            rest = blocks[:k] + blocks[k + 1 :]
            for at in range(count):
                if at != k:
                    candidates.append([*rest[:at], blocks[k], *rest[at:]])
        for cand in candidates:
            if self.monitor.done():
                break
            new_order = np.concatenate(cand)
            ratio = d.coef_ratio * ratio_sum(new_order, d.risk)
            new_route = split(
                d, new_order, self.monitor.deadline(), self.penalties, cutoff=cost - ratio - 1e-12
            )
            self.monitor.evaluated()
            new_cost = new_route.cost + ratio
            if new_cost < cost - 1e-12:
                return new_order, new_route, new_cost
        return order, route, cost

    def add(self, ind: Individual) -> None:
        if any(abs(o.cost - ind.cost) < 1e-12 and np.array_equal(o.order, ind.order) for o in self.pop):
            return
        if self.pop:
            d = _broken_pairs(ind.succ, np.stack([o.succ for o in self.pop]))
            self.div = np.block([[self.div, d[:, None]], [d[None, :], np.zeros((1, 1))]])
        else:
            self.div = np.zeros((1, 1))
        self.pop.append(ind)
        if self.best is None or ind.cost < self.best.cost - 1e-12:
            self.best = ind
        self.monitor.record(ind.cost)
        if len(self.pop) > self.p.min_pop + self.p.generation:
            self.survivors()

    def fitness(self) -> np.ndarray:
        """Biased fitness: cost rank plus (1 - elite share) times diversity rank; lower is better."""
        size = len(self.pop)
        if size == 1:
            return np.zeros(1)
        costs = np.array([o.cost for o in self.pop])
        close = min(self.p.close, size - 1)
        masked = self.div + np.diag(np.full(size, np.inf))
        div = np.partition(masked, close - 1, axis=1)[:, :close].mean(axis=1)
        cost_rank = np.argsort(np.argsort(costs, kind="stable"), kind="stable") / (size - 1)
        div_rank = np.argsort(np.argsort(-div, kind="stable"), kind="stable") / (size - 1)
        return cost_rank + (1.0 - self.p.elite / size) * div_rank

    def survivors(self) -> None:
        while len(self.pop) > self.p.min_pop:
            fit = self.fitness()
            worst = int(np.argmax(fit))
            if self.pop[worst] is self.best:
                fit[worst] = -np.inf
                worst = int(np.argmax(fit))
            self.pop.pop(worst)
            self.div = np.delete(np.delete(self.div, worst, axis=0), worst, axis=1)

    def tournament(self, fit: np.ndarray) -> Individual:
        i, j = self.rng.integers(len(self.pop), size=2)
        return self.pop[i] if fit[i] <= fit[j] else self.pop[j]

    def populate(self, count: int) -> None:
        for order in initial_orders(self.data, self.nb, self.rng, count):
            ind = self.educate(order)
            if ind is not None:
                self.add(ind)
            self.monitor.report()
            if self.monitor.done():
                return

    def run(self) -> Individual | None:
        """The best individual found before the stop, or None when no order could be flown."""
        d = self.data
        self.populate(max(2, min(2 * self.p.min_pop, 4 + 40000 // max(d.n, 1))))
        for _ in range(1000 * d.n):
            if self.best is not None or self.monitor.done():
                break
            ind = self.educate(self.rng.permutation(d.n).astype(np.int64))
            if ind is not None:
                self.add(ind)
            self.monitor.step()
        if self.best is None:
            return None
        fit = self.fitness()
        last_gain = 0
        while not self.monitor.done():
            if len(self.pop) >= 2:
                a, b = self.tournament(fit), self.tournament(fit)
                i, j = (int(x) for x in self.rng.integers(d.n, size=2))
                child = self.educate(_ox(a.order, b.order, i, j))
                if child is not None:
                    self.add(child)
            else:
                self.populate(4)
            if self.monitor.since_improvement == 0:
                last_gain = self.monitor.iteration
            if self.monitor.iteration - last_gain >= self.p.restart_after:
                keep = self.pop.index(self.best)
                self.pop = [self.best]
                self.div = self.div[keep : keep + 1, keep : keep + 1]
                self.populate(self.p.min_pop)
                last_gain = self.monitor.iteration
            if len(fit) != len(self.pop):
                fit = self.fitness()
            self.monitor.step()
        return self.best
