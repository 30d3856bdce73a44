"""Shared fixtures: the synthetic decision table of the paper's shape and a model trained on it."""

from __future__ import annotations

import pytest

from planner.risk import RiskModel, train
from planner.risk.factors import Record
from planner.risk.synthetic import synthetic_records


@pytest.fixture(scope="session")
def synthetic_table() -> list[Record]:
    return synthetic_records(seed=0)


@pytest.fixture(scope="session")
def synthetic_model(synthetic_table: list[Record]) -> RiskModel:
    return train(synthetic_table, folds=5, seed=0)
