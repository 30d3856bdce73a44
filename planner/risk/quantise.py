"""Quantisation of the continuous factors into intervals (paper section III: "map the characteristics of
each influencing factor to a certain interval").

A factor's intervals are given by increasing interior thresholds t_1 < ... < t_q: interval 0 is
(-inf, t_1), interval j is [t_j, t_{j+1}), the last is [t_q, +inf). Thresholds are either set by a utility
or learned as quantiles of the training values (scikit-learn's KBinsDiscretizer, strategy "quantile"),
so that each interval holds about the same number of records. The ordinal hazard level keeps its four
levels as categories.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Mapping, Sequence

import numpy as np
from sklearn.preprocessing import KBinsDiscretizer

from planner.risk.factors import FACTORS, RiskInputError


def learn_thresholds(values: np.ndarray, n_bins: int) -> tuple[float, ...]:
    """Interior quantile thresholds of the present (non-NaN) values; fewer when values repeat."""
    x = values[~np.isnan(values)].reshape(-1, 1)
    if n_bins < 2 or len(np.unique(x)) < 2:
        return ()
    disc = KBinsDiscretizer(n_bins=n_bins, encode="ordinal", strategy="quantile")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "bins whose width are too small" merge silently
        disc.fit(x)
    edges = np.asarray(disc.bin_edges_[0], dtype=float)[1:-1]
    return tuple(float(e) for e in np.unique(edges))


def check_thresholds(thresholds: Mapping[str, Sequence[float]]) -> None:
    """Refuse thresholds a utility sets for a factor that is not continuous, or that are not finite and
    strictly increasing, naming each factor."""
    continuous = [f.name for f in FACTORS if not f.ordinal]
    unknown = sorted(set(thresholds) - set(continuous))
    problems = [f"thresholds given for unknown or ordinal factor '{name}'" for name in unknown]
    for name in continuous:
        t = tuple(float(v) for v in thresholds.get(name, ()))
        if not all(math.isfinite(v) for v in t) or any(a >= b for a, b in itertools.pairwise(t)):
            problems.append(f"thresholds of '{name}' must be finite and strictly increasing: {t}")
    if problems:
        raise RiskInputError(problems)


def fit_bins(
    x: np.ndarray, n_bins: int, thresholds: Mapping[str, Sequence[float]] | None = None
) -> tuple[tuple[float, ...], ...]:
    """Thresholds per factor (empty for the ordinal one): the utility's where given, else learned."""
    given = dict(thresholds or {})
    check_thresholds(given)
    out: list[tuple[float, ...]] = []
    for i, factor in enumerate(FACTORS):
        if factor.ordinal:
            out.append(())
        elif factor.name in given:
            out.append(tuple(float(v) for v in given[factor.name]))
        else:
            out.append(learn_thresholds(x[:, i], n_bins))
    return tuple(out)


def n_categories(bins: Sequence[Sequence[float]]) -> tuple[int, ...]:
    """Categories per factor: intervals for a continuous factor, levels for the ordinal one."""
    return tuple(len(f.levels) if f.ordinal else len(b) + 1 for f, b in zip(FACTORS, bins, strict=True))


def encode(x: np.ndarray, bins: Sequence[Sequence[float]]) -> np.ndarray:
    """Category index of every value as an int array, -1 where the value is missing."""
    codes = np.full(x.shape, -1, dtype=np.int64)
    for i, (factor, t) in enumerate(zip(FACTORS, bins, strict=True)):
        col = x[:, i]
        present = ~np.isnan(col)
        if factor.ordinal:
            codes[present, i] = col[present].astype(np.int64)
        else:
            codes[present, i] = np.searchsorted(np.asarray(t, dtype=float), col[present], side="right")
    return codes


def describe_intervals(factor_index: int, thresholds: Sequence[float]) -> list[str]:
    """Human-readable intervals of one factor, e.g. ['< 2', '[2, 5)', '>= 5']."""
    factor = FACTORS[factor_index]
    if factor.ordinal:
        return list(factor.levels)
    if not thresholds:
        return ["all values"]
    t = [f"{v:g}" for v in thresholds]
    return [f"< {t[0]}", *[f"[{a}, {b})" for a, b in itertools.pairwise(t)], f">= {t[-1]}"]
