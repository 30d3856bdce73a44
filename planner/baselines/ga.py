"""A genetic algorithm over tower orders, with the paper's stated parameters.

Generational GA on permutations: binary tournament selection, order crossover (OX: a slice of one parent
kept in place, the rest filled in the other parent's order), swap mutation per gene, and one elite kept.
A decoder (`planner.baselines.decode`) turns each order into a route and its objective; every child of
every generation is one evaluation, as in the textbook GA (population x generations).

Parameters: the paper (section V) gives population 100, 1000 generations ("evolutionary algebra", a
literal translation), crossover probability 0.7 and mutation probability 0.005, read here as per gene:
each position swaps with a random other one with that probability. Tournament size 2, one elite and a
random initial population are the textbook choices the paper leaves open.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.baselines.decode import Decoder, DecoderName, Scorer
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, SearchResult


@dataclass(frozen=True)
class GAParams:
    """Population, generations, crossover and mutation from the paper; the rest textbook defaults."""

    population: int = 100
    generations: int | None = 1000
    crossover: float = 0.7
    mutation: float = 0.005
    tournament: int = 2
    elite: int = 1

    def __post_init__(self) -> None:
        if self.population < 2 or (self.generations is not None and self.generations < 1):
            raise ValueError("GA needs a population >= 2 and generations >= 1")
        if not (0 <= self.crossover <= 1 and 0 <= self.mutation <= 1):
            raise ValueError("crossover and mutation probabilities must be in [0, 1]")
        if self.tournament < 1 or not 0 <= self.elite < self.population:
            raise ValueError("tournament must be >= 1 and 0 <= elite < population")


@njit(cache=True, nogil=True)
def _ox_into(p1, p2, i, j, child, used):
    """Order crossover into `child`: p1[i..j] kept in place, the other genes in p2's order from j + 1."""
    n = p1.shape[0]
    used[:] = False
    for k in range(i, j + 1):
        child[k] = p1[k]
        used[p1[k]] = True
    w = (j + 1) % n
    for q in range(n):
        g = p2[(j + 1 + q) % n]
        if not used[g]:
            child[w] = g
            w = (w + 1) % n


@njit(cache=True, nogil=True)
def _breed(pop, costs, entrants, do_cx, cuts, mutate, targets):
    """One generation's children: tournament winners paired in turn, crossed over where `do_cx`, then
    swap mutation of every gene where `mutate` (with the gene at `targets`)."""
    size, n = pop.shape
    parents = np.empty_like(pop)
    for c in range(size):
        best = entrants[c, 0]
        for k in range(1, entrants.shape[1]):
            if costs[entrants[c, k]] < costs[best]:
                best = entrants[c, k]
        parents[c] = pop[best]
    children = parents.copy()
    used = np.zeros(n, np.bool_)
    for pair in range(size // 2):
        if do_cx[pair]:
            a, b = 2 * pair, 2 * pair + 1
            _ox_into(parents[a], parents[b], cuts[pair, 0], cuts[pair, 1], children[a], used)
            _ox_into(parents[b], parents[a], cuts[pair, 0], cuts[pair, 1], children[b], used)
    for c in range(size):
        for g in range(n):
            if mutate[c, g]:
                h = targets[c, g]
                children[c, g], children[c, h] = children[c, h], children[c, g]
    return children


class GA:
    """Callable solver (see `planner.search.Solver`): a generational GA over tower orders."""

    def __init__(self, decoder: DecoderName, params: GAParams | None = None):
        self.decoder = decoder
        self.params = params or GAParams()

    def __call__(
        self, instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator
    ) -> SearchResult:
        p = self.params
        score = Scorer(Decoder.of(instance, weights, self.decoder), monitor)
        n, size = instance.num_towers, p.population
        pop = np.argsort(rng.random((size, n)), axis=1).astype(np.int64)
        costs = score(pop)
        while not monitor.done() and (p.generations is None or monitor.iteration < p.generations):
            children = _breed(
                pop,
                costs,
                rng.integers(size, size=(size, p.tournament)),
                rng.random(size // 2) < p.crossover,
                np.sort(rng.integers(n, size=(size // 2, 2)), axis=1),
                rng.random((size, n)) < p.mutation,
                rng.integers(n, size=(size, n)),
            )
            child_costs = score(children)
            if p.elite:
                best = np.argsort(costs, kind="stable")[: p.elite]
                worst = np.argsort(-child_costs, kind="stable")[: p.elite]
                children[worst], child_costs[worst] = pop[best], costs[best]
            pop, costs = children, child_costs
            monitor.step()
        return score.result()
