"""Ant colony over tower orders: plain (heuristic 1/d_ij) and the paper's improved one ((P_j/P_i)/d_ij).

The colony is the Ant System of Dorigo and Stützle ("Ant Colony Optimization", 2004, ch. 3), the "original
ACO" the paper compares against. Each ant builds a tower order from the start hangar, choosing the next
tower j with probability proportional to tau_ij^alpha * eta_ij^beta among unvisited towers; a decoder
(`planner.baselines.decode`) turns the order into a route and its objective f. Pheromone evaporates by
rho and every ant deposits Q / f on the arcs of its order; the arcs are directed, since the objective
(the ratio term, the latency term) depends on the direction of travel. tau starts at ants / f_nn, f_nn
the objective of the nearest-neighbour order (the book's rule).

Parameters: the paper (section V) gives population 100 and 500 iterations. It also lists "crossover
probability 0.8, generation gap 0.9 and mutation probability 0.2" for the ACO: those are genetic-algorithm
settings with no meaning in an ant colony, so they are not used. alpha = 1, beta = 2 and Q = 1 are the
book's settings for the Ant System; rho = 0.1 rather than its 0.5, because on paper20 at 100 000
evaluations (weights 0.2/0.8, 0.5/0.5, 0.8/0.2, two seeds) 0.1 beat 0.5 for all four variants, and beta = 2
beat beta = 5 (rho = 0.02 was a little better again, but is outside the usual Ant System range). For the
improved heuristic the start hangar counts as P_i = 1 (a constant factor on one row, which leaves the
first choice's probabilities unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.baselines.decode import Decoder, DecoderName, Scorer
from planner.construct import nearest_neighbour
from planner.local_search import tower_neighbours
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, SearchResult

_MIN_DIST_M = 1e-6


@dataclass(frozen=True)
class ACOParams:
    """Colony size and iterations from the paper; pheromone settings from the Ant System."""

    ants: int = 100
    iterations: int | None = 500
    alpha: float = 1.0
    beta: float = 2.0
    rho: float = 0.1
    q: float = 1.0

    def __post_init__(self) -> None:
        if self.ants < 1 or (self.iterations is not None and self.iterations < 1):
            raise ValueError("ants and iterations must be >= 1")
        if self.alpha < 0 or self.beta < 0 or not 0 < self.rho <= 1 or not self.q > 0:
            raise ValueError("ACO needs alpha, beta >= 0, 0 < rho <= 1 and Q > 0")


@njit(cache=True, nogil=True)
def _construct(choice, rnd):
    """One order per row of `rnd`: from row n of `choice` (the start hangar), roulette over unvisited."""
    ants = rnd.shape[0]
    n = choice.shape[1]
    tours = np.empty((ants, n), np.int64)
    for k in range(ants):
        visited = np.zeros(n, np.bool_)
        cur = n
        for s in range(n):
            total = 0.0
            for j in range(n):
                if not visited[j]:
                    total += choice[cur, j]
            pick = -1
            u = rnd[k, s] * total
            acc = 0.0
            for j in range(n):
                if not visited[j]:
                    acc += choice[cur, j]
                    pick = j
                    if acc >= u and total > 0.0:
                        break
            tours[k, s] = pick
            visited[pick] = True
            cur = pick
    return tours


@njit(cache=True, nogil=True)
def _deposit(tau, tours, amount):
    """Add amount[k] to every arc of ant k's order, the first from the start hangar (row n)."""
    n = tours.shape[1]
    for k in range(tours.shape[0]):
        prev = n
        for s in range(n):
            tau[prev, tours[k, s]] += amount[k]
            prev = tours[k, s]


def heuristic(instance: Instance, improved: bool) -> np.ndarray:
    """eta as an (n + 1) x n matrix: rows are the towers and, last, the start hangar; columns towers."""
    n = instance.num_towers
    rows = [*range(n), instance.start_node]
    d = np.maximum(instance.dist[np.ix_(rows, range(n))], _MIN_DIST_M)
    eta = 1.0 / d
    if improved:
        p_from = np.append(instance.risk, 1.0)
        eta = eta * instance.risk[None, :] / p_from[:, None]
    return eta


class ACO:
    """Callable solver (see `planner.search.Solver`): an Ant System over tower orders."""

    def __init__(self, improved: bool, decoder: DecoderName, params: ACOParams | None = None):
        self.improved = improved
        self.decoder = decoder
        self.params = params or ACOParams()

    def __call__(
        self, instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator
    ) -> SearchResult:
        p = self.params
        decoder = Decoder.of(instance, weights, self.decoder)
        score = Scorer(decoder, monitor)
        n = instance.num_towers
        eta_beta = heuristic(instance, self.improved) ** p.beta
        f_nn = float(
            score(nearest_neighbour(decoder.data, tower_neighbours(decoder.data, 8), rng)[None, :])[0]
        )
        tau = np.full((n + 1, n), p.ants / f_nn)
        while not monitor.done() and (p.iterations is None or monitor.iteration < p.iterations):
            tours = _construct(tau**p.alpha * eta_beta, rng.random((p.ants, n)))
            costs = score(tours)
            tau *= 1.0 - p.rho
            _deposit(tau, tours, np.where(np.isfinite(costs), p.q / costs, 0.0))
            monitor.step()
        return score.result()
