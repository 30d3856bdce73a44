"""Flat arrays the numba kernels work on, derived once per (instance, weights), and the leg length.

No kernel holds a dense distance matrix: legs are measured from the nodes' coordinates when they are
needed, and each tower keeps its nearest hangars, so memory grows linearly with the line.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from numba import NumbaWarning, njit, objmode
from scipy.spatial import cKDTree

from planner.model import Instance
from planner.objective import Scale, Weights

# Kernels that run long look at the clock every CLOCK_EVERY steps (a call back into Python, about 1 us).
CLOCK_EVERY = 64

# numba warns that a nogil kernel's clock reading takes the GIL; it does, briefly, and that is intended
warnings.filterwarnings("ignore", message="Code running in object mode", category=NumbaWarning)


@njit(cache=True)
def clock_s():
    """`time.perf_counter()` from inside a kernel, so that long kernels honour a deadline."""
    with objmode(now="float64"):
        now = time.perf_counter()
    return now


@njit(cache=True, nogil=True)
def leg_m(xy, p, q):
    """Straight-line length in metres between nodes p and q (rows of `xy`)."""
    dx = xy[p, 0] - xy[q, 0]
    dy = xy[p, 1] - xy[q, 1]
    return np.sqrt(dx * dx + dy * dy)


@dataclass(frozen=True)
class KernelData:
    """Everything a split or local-search kernel needs, as contiguous arrays and scalars.

    `near_hangars[t]` lists the hangars by distance from tower t (at most `hangar_candidates`) and
    `near_hangar_m[t]` their distances: a sortie may only start or end at one of the candidates of its
    first or last tower. With few hangars the list holds all of them and the split is exact. Distances
    are measured between `xy`; energy is priced by the flight model `fm` between the working points
    (`wp`: x, y, altitude; over terrain the surveyed legs' times `lift`, `planner.terrain`), plus each
    hangar's take-off `up_s` and landing `down_s` (`planner.flight`).
    """

    n: int
    m: int
    xy: np.ndarray
    wp: np.ndarray
    lift: np.ndarray
    fm: np.ndarray
    up_s: np.ndarray
    down_s: np.ndarray
    risk: np.ndarray
    inspect_s: np.ndarray
    near_hangars: np.ndarray
    near_hangar_m: np.ndarray
    limits: np.ndarray
    start: int
    usable_s: float
    max_towers: int
    coef_distance: float
    coef_ratio: float
    coef_latency: float

    @classmethod
    def of(cls, instance: Instance, weights: Weights, hangar_candidates: int = 12) -> KernelData:
        n, m = instance.num_towers, instance.num_hangars
        a, b = Scale.of(instance).coefficients(weights)
        near_m, near = nearest_hangars(instance, hangar_candidates)
        uav = instance.uav
        return cls(
            n=n,
            m=m,
            xy=np.ascontiguousarray(instance.xy, dtype=np.float64),
            wp=instance.wp,
            lift=np.ascontiguousarray(instance.lift, dtype=np.float64),
            fm=np.ascontiguousarray(instance.fm, dtype=np.float64),
            up_s=np.ascontiguousarray(instance.up_s, dtype=np.float64),
            down_s=np.ascontiguousarray(instance.down_s, dtype=np.float64),
            risk=np.ascontiguousarray(instance.risk),
            inspect_s=np.ascontiguousarray(instance.inspect_s),
            near_hangars=near,
            near_hangar_m=near_m,
            limits=np.minimum(instance.max_departures, n + 1).astype(np.int64),
            start=instance.start,
            usable_s=uav.usable_s,
            max_towers=uav.max_towers_per_sortie or n,
            coef_distance=a,
            coef_ratio=b if weights.risk_term == "ratio" else 0.0,
            coef_latency=b if weights.risk_term == "latency" else 0.0,
        )


def nearest_hangars(instance: Instance, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Distances and indices of each tower's `count` nearest hangars, nearest first (ties by index)."""
    n, m = instance.num_towers, instance.num_hangars
    k = min(m, count)
    dist, idx = cKDTree(instance.xy[n:]).query(instance.xy[:n], k=k)
    dist, idx = np.asarray(dist).reshape(n, k), np.asarray(idx).reshape(n, k)
    order = np.lexsort((idx, dist), axis=1) if k > 1 else np.zeros((n, 1), np.int64)
    idx = np.take_along_axis(idx, order, axis=1)
    dist = np.take_along_axis(dist, order, axis=1)
    return np.ascontiguousarray(dist, dtype=np.float64), np.ascontiguousarray(idx, dtype=np.int64)
