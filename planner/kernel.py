"""Flat arrays the numba kernels work on, derived once per (instance, weights)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.model import Instance
from planner.objective import Scale, Weights


@dataclass(frozen=True)
class KernelData:
    """Everything a split or local-search kernel needs, as contiguous arrays and scalars.

    `near_hangars[t]` lists the hangars by distance from tower t (at most `hangar_candidates`): a sortie
    may only start or end at one of the candidates of its first or last tower. With few hangars the list
    holds all of them and the split is exact.
    """

    n: int
    m: int
    dist: np.ndarray
    risk: np.ndarray
    inspect_s: np.ndarray
    near_hangars: np.ndarray
    limits: np.ndarray
    start: int
    speed: float
    usable_s: float
    takeoff_s: float
    fixed_s: float
    max_towers: int
    coef_distance: float
    coef_ratio: float
    coef_latency: float

    @classmethod
    def of(cls, instance: Instance, weights: Weights, hangar_candidates: int = 12) -> KernelData:
        n, m = instance.num_towers, instance.num_hangars
        a, b = Scale.of(instance).coefficients(weights)
        k = min(m, hangar_candidates)
        near = np.argsort(instance.dist[:n, n:], axis=1, kind="stable")[:, :k].astype(np.int64)
        uav = instance.uav
        return cls(
            n=n,
            m=m,
            dist=np.ascontiguousarray(instance.dist),
            risk=np.ascontiguousarray(instance.risk),
            inspect_s=np.ascontiguousarray(instance.inspect_s),
            near_hangars=np.ascontiguousarray(near),
            limits=np.minimum(instance.max_departures, n + 1).astype(np.int64),
            start=instance.start,
            speed=uav.cruise_speed_mps,
            usable_s=uav.usable_s,
            takeoff_s=uav.takeoff_s,
            fixed_s=uav.fixed_s,
            max_towers=uav.max_towers_per_sortie or n,
            coef_distance=a,
            coef_ratio=b if weights.risk_term == "ratio" else 0.0,
            coef_latency=b if weights.risk_term == "latency" else 0.0,
        )
