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


def out_and_back(data: KernelData) -> np.ndarray | None:
    """For a start inside a line (its nearest tower of the input order away from both ends): out along
    the shorter side inspecting every other tower, back over the others, then along the longer side, so
    that no two consecutive towers are far apart and every sortie can be split (straight out to the far
    end and back past the start would need a sortie to cross the line empty). None for a start near an
    end, where the input order does."""
    n = data.n
    d = np.hypot(*(data.xy[:n] - data.xy[n + data.start]).T)
    p = int(np.argmin(d))
    if min(p, n - 1 - p) < max(2, n // 10):
        return None
    left, right = np.arange(p, -1, -1), np.arange(p + 1, n)
    if len(left) > len(right):
        left, right = np.arange(p, n), np.arange(p - 1, -1, -1)
    order = np.concatenate([left[0::2], left[1::2][::-1], right])
    return order.astype(np.int64)


def initial_orders(
    data: KernelData, neighbours: np.ndarray, rng: np.random.Generator, count: int
) -> Iterator[np.ndarray]:
    """`count` diverse orders, made one at a time so that the first can be searched at once: for a start
    inside the line the out-and-back order, the input order (a line's own order is often a good one),
    plain and perturbed nearest neighbour, risk-first, and random ones."""
    inside = out_and_back(data)
    first = [] if inside is None else [lambda: inside]
    first += [lambda: np.arange(data.n, dtype=np.int64), lambda: nearest_neighbour(data, neighbours, rng)]
    first.append(lambda: risk_first(data))
    for made in range(count):
        if made < len(first):
            yield first[made]()
        elif made % 2 == 0 or data.n > 300:
            yield nearest_neighbour(data, neighbours, rng, noise=0.3)
        else:
            yield rng.permutation(data.n).astype(np.int64)
