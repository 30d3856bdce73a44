"""Starting tower orders for the searches: randomised nearest neighbour, risk-first, random."""

from __future__ import annotations

import numpy as np
from numba import njit

from planner.kernel import KernelData


@njit(cache=True)
def _nearest_neighbour(dist, n, first_node, noise, rnd):
    """Greedy order from `first_node`; each step picks among the nearest by distance * (1 + noise * u)."""
    visited = np.zeros(n, np.bool_)
    order = np.empty(n, np.int64)
    cur = first_node
    for k in range(n):
        best = -1
        best_d = np.inf
        for t in range(n):
            if not visited[t]:
                d = dist[cur, t] * (1.0 + noise * rnd[k, t % rnd.shape[1]])
                if d < best_d:
                    best_d = d
                    best = t
        order[k] = best
        visited[best] = True
        cur = best
    return order


def nearest_neighbour(data: KernelData, rng: np.random.Generator, noise: float = 0.0) -> np.ndarray:
    """Nearest-neighbour order from the start hangar, perturbed by `noise` for diversity."""
    rnd = rng.random((data.n, min(data.n, 64)))
    return _nearest_neighbour(data.dist, data.n, data.n + data.start, noise, rnd)


def risk_first(data: KernelData) -> np.ndarray:
    """Towers by falling risk: the order the ratio term rewards most."""
    return np.argsort(-data.risk, kind="stable").astype(np.int64)


def initial_orders(data: KernelData, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """`count` diverse orders: the input order (a line's own order is often a good one), plain and
    perturbed nearest neighbour, risk-first, and random ones."""
    orders = [np.arange(data.n, dtype=np.int64), nearest_neighbour(data, rng), risk_first(data)]
    while len(orders) < count:
        if len(orders) % 2 == 0 or data.n > 300:
            orders.append(nearest_neighbour(data, rng, noise=0.3))
        else:
            orders.append(rng.permutation(data.n).astype(np.int64))
    return orders[:count]
