"""A SYNTHETIC decision table of the paper's shape (372 records, 189 abnormal) for demos and tests.

The paper's records are not public. This table is generated, not observed; its tower ids start with
"SYN-". Generating model (naive Bayes is exactly right for it, so a fitted model can be checked against it):

1. The states are fixed: `n_abnormal` abnormal (B1) and the rest normal (B2), in random order.
2. Given the state, each factor is drawn independently (scipy.stats, parameters in `CONDITIONALS`):

   | factor                  | normal (B2)               | abnormal (B1)             | risk rises with |
   |-------------------------|---------------------------|---------------------------|-----------------|
   | abnormal_freq_per_year  | Gamma(2, scale 0.25)      | Gamma(2, scale 0.45)      | the value       |
   | slope_deg               | 90 * Beta(2, 14)          | 90 * Beta(3, 11)          | the value       |
   | residential_km          | LogNormal(ln 1.2, 0.6)    | LogNormal(ln 0.7, 0.6)    | nearness        |
   | river_km                | LogNormal(ln 1.5, 0.7)    | LogNormal(ln 0.9, 0.7)    | nearness        |
   | footing_tilt_permille   | Gamma(2, scale 1.5)       | Gamma(2, scale 2.5)       | the value       |
   | hazard_level I..IV      | (0.40, 0.30, 0.20, 0.10)  | (0.15, 0.20, 0.30, 0.35)  | the level       |

3. Optionally each factor value is blanked with probability `missing_fraction`.

The true P(B1 | factors) of this model is `true_p_high`; its log-likelihood ratio is monotone in every
factor, in the direction of `RISK_DIRECTION` (+1: higher value is riskier, -1: lower value is riskier).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

from planner.risk.factors import FACTORS, Record

PAPER_RECORDS, PAPER_ABNORMAL = 372, 189

CONDITIONALS: dict[str, tuple[Any, Any]] = {
    "abnormal_freq_per_year": (stats.gamma(2, scale=0.25), stats.gamma(2, scale=0.45)),
    "slope_deg": (stats.beta(2, 14, scale=90), stats.beta(3, 11, scale=90)),
    "residential_km": (stats.lognorm(0.6, scale=1.2), stats.lognorm(0.6, scale=0.7)),
    "river_km": (stats.lognorm(0.7, scale=1.5), stats.lognorm(0.7, scale=0.9)),
    "footing_tilt_permille": (stats.gamma(2, scale=1.5), stats.gamma(2, scale=2.5)),
}
HAZARD_P = (np.array([0.40, 0.30, 0.20, 0.10]), np.array([0.15, 0.20, 0.30, 0.35]))
RISK_DIRECTION = {
    "abnormal_freq_per_year": 1,
    "slope_deg": 1,
    "residential_km": -1,
    "river_km": -1,
    "footing_tilt_permille": 1,
    "hazard_level": 1,
}


def _draw(rng: np.random.Generator, abnormal: np.ndarray) -> np.ndarray:
    x = np.empty((len(abnormal), len(FACTORS)))
    for i, factor in enumerate(FACTORS):
        for state in (0, 1):
            rows = np.flatnonzero(abnormal == state)
            if factor.ordinal:
                x[rows, i] = rng.choice(len(factor.levels), size=len(rows), p=HAZARD_P[state])
            else:
                x[rows, i] = CONDITIONALS[factor.name][state].rvs(size=len(rows), random_state=rng)
    return x


def synthetic_records(
    n: int = PAPER_RECORDS,
    n_abnormal: int = PAPER_ABNORMAL,
    *,
    seed: int = 0,
    missing_fraction: float = 0.0,
    with_state: bool = True,
) -> list[Record]:
    """`n` synthetic decision records, exactly `n_abnormal` abnormal, drawn from the generating model."""
    if not 0 <= n_abnormal <= n:
        raise ValueError(f"need 0 <= n_abnormal <= n, got n_abnormal={n_abnormal}, n={n}")
    if not 0 <= missing_fraction < 1:
        raise ValueError("missing_fraction must be in [0, 1)")
    rng = np.random.default_rng(seed)
    abnormal = rng.permutation(np.r_[np.ones(n_abnormal, dtype=np.int64), np.zeros(n - n_abnormal, np.int64)])
    x = _draw(rng, abnormal)
    x[rng.random(x.shape) < missing_fraction] = math.nan
    width = len(str(n))
    return [
        Record(tuple(float(v) for v in row), f"SYN-{k:0{width}d}", bool(a) if with_state else None)
        for k, (row, a) in enumerate(zip(x, abnormal, strict=True), 1)
    ]


def true_p_high(x: np.ndarray, prior_abnormal: float = PAPER_ABNORMAL / PAPER_RECORDS) -> np.ndarray:
    """P(B1 | factors) under the generating model (missing factors marginalised out)."""
    log_odds = np.full(len(x), math.log(prior_abnormal / (1 - prior_abnormal)))
    for i, factor in enumerate(FACTORS):
        col = x[:, i]
        present = ~np.isnan(col)
        v = col[present]
        if factor.ordinal:
            k = v.astype(np.int64)
            log_odds[present] += np.log(HAZARD_P[1][k]) - np.log(HAZARD_P[0][k])
        else:
            normal, abnormal = CONDITIONALS[factor.name]
            log_odds[present] += abnormal.logpdf(v) - normal.logpdf(v)
    return np.asarray(1.0 / (1.0 + np.exp(-log_odds)), dtype=float)
