"""How good a risk model is: stratified k-fold cross-validation and calibration metrics (scikit-learn).

Reported: accuracy at P_H >= 0.5, ROC AUC, log loss, Brier score, and a reliability table (predicted
P_H in equal-width bins against the observed abnormal rate), from out-of-fold predictions for
`cross_validate`, or from a saved model's predictions on a table for `assess`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from sklearn.calibration import calibration_curve
from sklearn.metrics import accuracy_score, brier_score_loss, log_loss, roc_auc_score
from sklearn.model_selection import StratifiedKFold

from planner.risk.factors import ABNORMAL, NORMAL, Record, RiskInputError, as_records, matrix
from planner.risk.model import RiskModel, TrainConfig, check_training, fit


def reliability_table(y: np.ndarray, p: np.ndarray, n_bins: int = 5) -> list[dict[str, Any]]:
    """Per non-empty bin of predicted P_H: its range, record count, mean prediction, observed rate."""
    observed, predicted = calibration_curve(y, p, n_bins=n_bins, strategy="uniform")
    edges = np.linspace(0.0, 1.0, n_bins + 1)
    which = np.searchsorted(edges[1:-1], p, side="right")  # the binning calibration_curve uses
    counts = np.bincount(which, minlength=n_bins)
    used = np.flatnonzero(counts)
    return [
        {
            "p_from": round(float(edges[b]), 6),
            "p_to": round(float(edges[b + 1]), 6),
            "count": int(counts[b]),
            "mean_predicted": float(mp),
            "observed_abnormal_rate": float(ob),
        }
        for b, mp, ob in zip(used, predicted, observed, strict=True)
    ]


def scores_of(y: np.ndarray, p: np.ndarray, n_bins: int = 5) -> dict[str, Any]:
    """Accuracy, ROC AUC, log loss, Brier score and the reliability table of predictions `p` for `y`."""
    both = len(np.unique(y)) == 2
    return {
        "records": len(y),
        "accuracy": float(accuracy_score(y, p >= 0.5)),
        "roc_auc": float(roc_auc_score(y, p)) if both else None,
        "log_loss": float(log_loss(y, p, labels=[0, 1])),
        "brier": float(brier_score_loss(y, p, pos_label=1)),
        "reliability": reliability_table(y, p, n_bins),
    }


def cross_validate(
    records: Iterable[Mapping[str, Any] | Record],
    config: TrainConfig | None = None,
    *,
    folds: int = 5,
    seed: int = 0,
) -> dict[str, Any]:
    """Stratified k-fold: intervals and probabilities are learned on each training part only."""
    config = config or TrainConfig()
    recs = as_records(records, with_state=True)
    check_training(recs)
    y = np.array([r.abnormal for r in recs], dtype=np.int64)
    fewest = int(min(np.bincount(y, minlength=2)))
    if folds < 2 or folds > fewest:
        raise RiskInputError(
            [f"cross-validation needs 2 <= folds <= {fewest} (records of the rarer state), got folds={folds}"]
        )
    x = matrix(recs)
    p = np.empty(len(recs))
    splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
    for train, test in splitter.split(x, y):
        model = fit([recs[i] for i in train], config)
        p[test] = model.p_high(x[test])
    return {
        "method": f"stratified {folds}-fold cross-validation, seed {seed}",
        "folds": folds,
        **scores_of(y, p),
    }


def assess(model: RiskModel, records: Sequence[Mapping[str, Any] | Record]) -> dict[str, Any]:
    """Metrics of a saved model's P_H on a decision table (e.g. a later season's records)."""
    recs = as_records(records, with_state=True)
    if not recs:
        raise RiskInputError(["the decision table is empty: nothing to assess"])
    y = np.array([r.abnormal for r in recs], dtype=np.int64)
    counts = np.bincount(y, minlength=2)
    return {
        "method": "saved model on the given table",
        "class_counts": {NORMAL: int(counts[0]), ABNORMAL: int(counts[1])},
        **scores_of(y, model.p_high(matrix(recs))),
    }


def train(
    records: Iterable[Mapping[str, Any] | Record],
    config: TrainConfig | None = None,
    *,
    folds: int = 5,
    seed: int = 0,
    source: str = "",
) -> RiskModel:
    """Fit on all records and attach the cross-validated metrics: the service's one training call."""
    recs = as_records(records, with_state=True)
    model = fit(recs, config, source=source)
    return model.with_metrics({"cross_validation": cross_validate(recs, config, folds=folds, seed=seed)})
