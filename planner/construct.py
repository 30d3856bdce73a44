"""Starting tower orders for the searches: randomised nearest neighbour, risk-first, random."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numba import njit

from planner.kernel import KernelData, leg_m


@njit(cache=True, nogil=True)
def _nearest_neighbour(xy, neighbours, n, first_node, noise, rnd):
    """Greedy order from `first_node`; each step picks among the unvisited towers by distance * (1 + noise
    * u), looking at the current tower's neighbour list first and at every tower only when all of its
    neighbours are visited (so a line costs about n * neighbours, not n^2)."""
    visited = np.zeros(n, np.bool_)
    order = np.empty(n, np.int64)
    cur = first_node
    width = rnd.shape[1]
    for k in range(n):
        best = -1
        best_d = np.inf
        if cur < n:
            for gi in range(neighbours.shape[1]):
                t = neighbours[cur, gi]
                if not visited[t]:
                    d = leg_m(xy, cur, t) * (1.0 + noise * rnd[k, t % width])
                    if d < best_d:
                        best_d = d
                        best = t
        if best < 0:
            for t in range(n):
                if not visited[t]:
                    d = leg_m(xy, cur, t) * (1.0 + noise * rnd[k, t % width])
                    if d < best_d:
                        best_d = d
                        best = t
        order[k] = best
        visited[best] = True
        cur = best
    return order


def nearest_neighbour(
    data: KernelData, neighbours: np.ndarray, rng: np.random.Generator, noise: float = 0.0
) -> np.ndarray:
    """Nearest-neighbour order from the start hangar, perturbed by `noise` for diversity."""
    rnd = rng.random((data.n, min(data.n, 64)))
    return _nearest_neighbour(data.xy, neighbours, data.n, data.n + data.start, noise, rnd)


def risk_first(data: KernelData) -> np.ndarray:
    """Towers by falling risk: the order the ratio term rewards most."""
    return np.argsort(-data.risk, kind="stable").astype(np.int64)


def initial_orders(
    data: KernelData, neighbours: np.ndarray, rng: np.random.Generator, count: int
) -> Iterator[np.ndarray]:
    """`count` diverse orders, made one at a time so that the first can be searched at once: the input
    order (a line's own order is often a good one), plain and perturbed nearest neighbour, risk-first,
    and random ones."""
    made = 0
    while made < count:
        if made == 0:
            yield np.arange(data.n, dtype=np.int64)
        elif made == 1:
            yield nearest_neighbour(data, neighbours, rng)
        elif made == 2:
            yield risk_first(data)
        elif made % 2 == 0 or data.n > 300:
            yield nearest_neighbour(data, neighbours, rng, noise=0.3)
        else:
            yield rng.permutation(data.n).astype(np.int64)
        made += 1
