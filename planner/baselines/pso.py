"""Particle swarm over tower orders with random keys (Bean 1994): a particle's position is one key per
tower in [0, 1], and its order is the towers sorted by key.

Global-best PSO with inertia (Shi and Eberhart 1998): v <- w v + c1 r1 (pbest - x) + c2 r2 (gbest - x),
velocity clamped, x <- clip(x + v, 0, 1). A decoder (`planner.baselines.decode`) turns each particle's
order into a route and its objective.

Parameters: the paper (section V) gives population 100, 1000 iterations, inertia weight 0.6 and "search
space 20%", read here as the velocity limit: |v| <= 20 % of the key range. The acceleration constants
c1 = c2 = 2 are Shi and Eberhart's, which the paper does not state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.baselines.decode import Decoder, DecoderName, Scorer
from planner.model import Instance
from planner.objective import Weights
from planner.search import Monitor, SearchResult


@dataclass(frozen=True)
class PSOParams:
    """Swarm size, iterations, inertia and velocity limit from the paper; c1, c2 from Shi and Eberhart."""

    particles: int = 100
    iterations: int | None = 1000
    inertia: float = 0.6
    velocity_limit: float = 0.2
    c1: float = 2.0
    c2: float = 2.0

    def __post_init__(self) -> None:
        if self.particles < 1 or (self.iterations is not None and self.iterations < 1):
            raise ValueError("particles and iterations must be >= 1")
        if not 0 < self.velocity_limit <= 1 or self.inertia < 0 or self.c1 < 0 or self.c2 < 0:
            raise ValueError("PSO needs 0 < velocity_limit <= 1 and inertia, c1, c2 >= 0")


def orders_of(keys: np.ndarray) -> np.ndarray:
    """Random-key decoding: each row's towers sorted by key (ties by tower number)."""
    return np.argsort(keys, axis=1, kind="stable").astype(np.int64)


class PSO:
    """Callable solver (see `planner.search.Solver`): a global-best particle swarm on random keys."""

    def __init__(self, decoder: DecoderName, params: PSOParams | None = None):
        self.decoder = decoder
        self.params = params or PSOParams()

    def __call__(
        self, instance: Instance, weights: Weights, monitor: Monitor, rng: np.random.Generator
    ) -> SearchResult:
        p = self.params
        score = Scorer(Decoder.of(instance, weights, self.decoder), monitor)
        shape = (p.particles, instance.num_towers)
        vmax = p.velocity_limit
        x = rng.random(shape)
        v = rng.uniform(-vmax, vmax, shape)
        costs = score(orders_of(x))
        pbest, pcost = x.copy(), costs.copy()
        while not monitor.done() and (p.iterations is None or monitor.iteration < p.iterations):
            g = pbest[int(np.argmin(pcost))]
            r1, r2 = rng.random(shape), rng.random(shape)
            v = np.clip(p.inertia * v + p.c1 * r1 * (pbest - x) + p.c2 * r2 * (g - x), -vmax, vmax)
            x = np.clip(x + v, 0.0, 1.0)
            costs = score(orders_of(x))
            better = costs < pcost
            pbest[better], pcost[better] = x[better], costs[better]
            monitor.step()
        return score.result()
