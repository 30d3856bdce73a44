"""Naive Bayes risk model over the six influence factors (paper eqs. 1-2, denominator corrected).

For a tower with factor categories A = (IF_1 .. IF_6), B1 = high-risk (abnormal), B2 = low-risk (normal):

    P_H = P(B1|A) = P(B1) prod_i P(IF_i|B1) / (P(B1) prod_i P(IF_i|B1) + P(B2) prod_i P(IF_i|B2))
    P_L = P(B2|A) = 1 - P_H

The paper prints P(IF_i|B1) in both denominator terms; Bayes' rule needs P(IF_i|B2) in the second, as here.
A factor missing for a tower is left out of both products (it is marginalised out, not read as zero).

Training: P(B1), P(B2) are the class frequencies of the records; P(IF_i = c | B) is the Laplace-smoothed
frequency (count + alpha) / (N_B,i + alpha * C_i) over the records of state B whose factor i is present,
fitted per factor with scikit-learn's CategoricalNB so that a record missing one factor still counts for
the others. The model is plain data (`to_dict` / `from_dict`) so it can be stored as JSON.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.special import expit
from sklearn.naive_bayes import CategoricalNB

from planner.risk.factors import (
    ABNORMAL,
    FACTOR_NAMES,
    FACTORS,
    NORMAL,
    Record,
    RiskInputError,
    as_records,
    matrix,
)
from planner.risk.quantise import check_thresholds, encode, fit_bins, n_categories

MODEL_FORMAT = "towerpatrol-risk-naive-bayes/1"


@dataclass(frozen=True)
class TrainConfig:
    """How to train: quantile intervals per continuous factor unless `thresholds` sets them; smoothing.
    Bad settings are refused here (`ValueError`; `RiskInputError` naming each bad threshold), before any
    record is read."""

    n_bins: int = 4
    thresholds: Mapping[str, Sequence[float]] | None = None
    alpha: float = 1.0

    def __post_init__(self) -> None:
        if self.n_bins < 1:
            raise ValueError("n_bins must be >= 1")
        if not self.alpha > 0:
            raise ValueError("alpha (Laplace smoothing) must be > 0")
        check_thresholds(self.thresholds or {})


@dataclass(frozen=True)
class RiskModel:
    """A fitted model: log priors and per-factor log likelihoods, index 0 = normal (B2), 1 = abnormal (B1)."""

    bins: tuple[tuple[float, ...], ...]
    log_prior: tuple[float, float]
    log_likelihood: tuple[np.ndarray, ...]  # per factor, shape (2, categories)
    class_counts: tuple[int, int]
    alpha: float
    version: str = ""
    metrics: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        if not self.version:
            object.__setattr__(self, "version", "nb-" + self.fingerprint())

    def fingerprint(self) -> str:
        """A short hash of the parameters: equal parameters give equal default versions."""
        text = json.dumps(self._parameters(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def _parameters(self) -> dict[str, Any]:
        return {
            "alpha": self.alpha,
            "class_counts": {NORMAL: self.class_counts[0], ABNORMAL: self.class_counts[1]},
            "log_prior": {NORMAL: self.log_prior[0], ABNORMAL: self.log_prior[1]},
            "factors": [
                {
                    "name": f.name,
                    "kind": "ordinal" if f.ordinal else "continuous",
                    "thresholds": list(t),
                    "levels": list(f.levels),
                    "log_likelihood": {NORMAL: ll[0].tolist(), ABNORMAL: ll[1].tolist()},
                }
                for f, t, ll in zip(FACTORS, self.bins, self.log_likelihood, strict=True)
            ],
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON form: format, version, parameters, intervals, metrics (no pickle: storable in a DB column)."""
        return {
            "format": MODEL_FORMAT,
            "version": self.version,
            "source": self.source,
            **self._parameters(),
            "metrics": dict(self.metrics),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RiskModel:
        """Rebuild a model from `to_dict` output; raises `RiskInputError` naming what is wrong."""
        if not isinstance(data, Mapping) or data.get("format") != MODEL_FORMAT:
            raise RiskInputError([f"not a risk model: 'format' must be '{MODEL_FORMAT}'"])
        try:
            factors = data["factors"]
            names = [f["name"] for f in factors]
            if names != list(FACTOR_NAMES):
                raise RiskInputError([f"model factors {names} are not the expected {list(FACTOR_NAMES)}"])
            bins = tuple(tuple(float(v) for v in f["thresholds"]) for f in factors)
            ll = tuple(
                np.array([f["log_likelihood"][NORMAL], f["log_likelihood"][ABNORMAL]], dtype=float)
                for f in factors
            )
            model = cls(
                bins=bins,
                log_prior=(float(data["log_prior"][NORMAL]), float(data["log_prior"][ABNORMAL])),
                log_likelihood=ll,
                class_counts=(int(data["class_counts"][NORMAL]), int(data["class_counts"][ABNORMAL])),
                alpha=float(data["alpha"]),
                version=str(data["version"]),
                metrics=dict(data.get("metrics", {})),
                source=str(data.get("source", "")),
            )
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, RiskInputError):
                raise
            raise RiskInputError([f"risk model is malformed: {type(exc).__name__}: {exc}"]) from None
        for i, (cats, lik) in enumerate(zip(n_categories(bins), ll, strict=True)):
            if lik.shape != (2, cats) or not np.all(np.isfinite(lik)):
                raise RiskInputError(
                    [
                        f"risk model factor '{FACTOR_NAMES[i]}': likelihood table has shape "
                        f"{lik.shape}, expected (2, {cats}) finite values"
                    ]
                )
        return model

    def with_metrics(self, metrics: Mapping[str, Any]) -> RiskModel:
        return replace(self, metrics=dict(metrics))

    def log_odds(self, x: np.ndarray) -> np.ndarray:
        """log P(B1|A) - log P(B2|A) per row of factor values (NaN = missing, left out)."""
        codes = encode(x, self.bins)
        out = np.full(len(x), self.log_prior[1] - self.log_prior[0])
        for i, lik in enumerate(self.log_likelihood):
            present = codes[:, i] >= 0
            c = codes[present, i]
            out[present] += lik[1, c] - lik[0, c]
        return out

    def p_high(self, x: np.ndarray) -> np.ndarray:
        """P_H of paper eq. 1 (corrected) per row of factor values."""
        return np.asarray(expit(self.log_odds(x)), dtype=float)


def check_training(records: Sequence[Record]) -> None:
    """Refuse tables that cannot train: empty, one state only, or a factor with no value anywhere."""
    if not records:
        raise RiskInputError(["the decision table is empty: training needs records of both states"])
    y = np.array([r.abnormal for r in records], dtype=bool)
    if y.all() or not y.any():
        only = ABNORMAL if y.all() else NORMAL
        raise RiskInputError(
            [
                f"the decision table has only '{only}' records ({len(y)}); training needs "
                f"both '{ABNORMAL}' and '{NORMAL}' records"
            ]
        )
    x = matrix(records)
    empty = [FACTOR_NAMES[i] for i in range(x.shape[1]) if np.isnan(x[:, i]).all()]
    if empty:
        raise RiskInputError([f"factor '{name}' has no value in any record" for name in empty])


def fit(
    records: Iterable[Mapping[str, Any] | Record], config: TrainConfig | None = None, *, source: str = ""
) -> RiskModel:
    """Train on decision records (mappings keyed by factor name plus `state`, or `Record`s)."""
    config = config or TrainConfig()
    recs = as_records(records, with_state=True)
    check_training(recs)
    x = matrix(recs)
    y = np.array([r.abnormal for r in recs], dtype=np.int64)
    bins = fit_bins(x, config.n_bins, config.thresholds)
    codes = encode(x, bins)
    likelihoods = []
    for i, cats in enumerate(n_categories(bins)):
        present = codes[:, i] >= 0
        nb = CategoricalNB(alpha=config.alpha, min_categories=cats, fit_prior=False)
        nb.partial_fit(codes[present, i : i + 1], y[present], classes=np.array([0, 1]))
        likelihoods.append(np.asarray(nb.feature_log_prob_[0], dtype=float))
    counts = np.bincount(y, minlength=2)
    log_prior = np.log(counts / counts.sum())
    return RiskModel(
        bins=bins,
        log_prior=(float(log_prior[0]), float(log_prior[1])),
        log_likelihood=tuple(likelihoods),
        class_counts=(int(counts[0]), int(counts[1])),
        alpha=config.alpha,
        source=source,
    )


@dataclass(frozen=True)
class TowerScore:
    tower_id: str | None
    p_high: float

    def to_dict(self) -> dict[str, Any]:
        return {"tower_id": self.tower_id, "p_high": self.p_high}


def score(model: RiskModel, towers: Iterable[Mapping[str, Any] | Record]) -> list[TowerScore]:
    """`P_H` per tower, from rows keyed by factor name (a `state` column, if any, is ignored)."""
    recs = as_records(towers, with_state=False)
    if not recs:
        return []
    p = model.p_high(matrix(recs))
    return [TowerScore(r.tower_id, float(v)) for r, v in zip(recs, p, strict=True)]
