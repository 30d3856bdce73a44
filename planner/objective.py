"""The objective of paper eq. 3, made dimensionless so that alpha and beta trade its two terms off.

    f = alpha * distance_m / D_ref + beta * risk_term

- `D_ref` is the length of a minimum spanning tree over the towers and the start hangar: a lower bound
  on the distance of any route, so the distance term is >= 1 and near 1 for good routes.
- risk term "ratio" (the paper's): sum of P_next / P_current over consecutive towers in inspection order
  (hangar stops do not break the order), divided by the number of such pairs, n - 1.
- risk term "latency": sum of P_t * arrival_t (seconds from the first take-off), divided by
  sum(P_t) * T_ref with T_ref = (D_ref / v + sum of inspection times) / 2, about the mean arrival time of
  a risk-blind route; below 1 means risky towers are reached early.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Literal

import numpy as np

from planner.bounds import euclidean_mst
from planner.model import Instance

RiskTerm = Literal["ratio", "latency"]

_SCALES: dict[int, Scale] = {}  # by id of a live instance; an instance's finaliser removes its entry


@dataclass(frozen=True)
class Weights:
    """alpha weighs distance, beta the chosen risk term; both >= 0 and not both zero."""

    alpha: float = 1.0
    beta: float = 0.0
    risk_term: RiskTerm = "ratio"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.alpha) and np.isfinite(self.beta)):
            raise ValueError("alpha and beta must be finite")
        if self.alpha < 0 or self.beta < 0:
            raise ValueError("alpha and beta must be >= 0")
        if self.alpha + self.beta <= 0:
            raise ValueError("alpha and beta must not both be 0")
        if self.risk_term not in ("ratio", "latency"):
            raise ValueError("risk_term must be 'ratio' or 'latency'")


@dataclass(frozen=True)
class Scale:
    """The instance's reference values that make both terms dimensionless."""

    distance_ref_m: float
    ratio_pairs: int
    latency_ref: float

    @classmethod
    def of(cls, instance: Instance) -> Scale:
        """The instance's scale, computed once per instance (it is immutable; the MST takes 0.5 s on
        50,000 towers, and the planner and the evaluator both ask)."""
        key = id(instance)
        if key not in _SCALES:
            _SCALES[key] = cls._compute(instance)
            weakref.finalize(instance, _SCALES.pop, key, None)
        return _SCALES[key]

    @classmethod
    def _compute(cls, instance: Instance) -> Scale:
        n = instance.num_towers
        d_ref = max(float(euclidean_mst(instance.xy[[*range(n), instance.start_node]])[2].sum()), 1e-9)
        t_ref = 0.5 * (d_ref / instance.uav.cruise_speed_mps + float(instance.inspect_s.sum()))
        return cls(
            distance_ref_m=d_ref,
            ratio_pairs=max(n - 1, 1),
            latency_ref=max(float(instance.risk.sum()) * t_ref, 1e-9),
        )

    def coefficients(self, weights: Weights) -> tuple[float, float]:
        """Per-metre and per-unit-of-raw-risk weights: f = a * distance_m + b * raw risk term."""
        denom = self.ratio_pairs if weights.risk_term == "ratio" else self.latency_ref
        return weights.alpha / self.distance_ref_m, weights.beta / denom

    def objective(self, weights: Weights, distance_m: float, ratio_sum: float, latency: float) -> float:
        a, b = self.coefficients(weights)
        return a * distance_m + b * (ratio_sum if weights.risk_term == "ratio" else latency)
