"""Tower risk probabilities (paper section III): naive Bayes over six influence factors.

Pure core: `fit` / `train` take decision records (mappings or `Record`s), `score` returns P_H per tower,
`cross_validate` / `assess` measure the model. File formats live in `planner.risk.io`; a synthetic decision
table of the paper's shape in `planner.risk.synthetic`.
"""

from planner.risk.factors import FACTOR_NAMES, FACTORS, Factor, Record, RiskInputError, parse_records
from planner.risk.metrics import assess, cross_validate, train
from planner.risk.model import MODEL_FORMAT, RiskModel, TowerScore, TrainConfig, fit, score

__all__ = [
    "FACTORS",
    "FACTOR_NAMES",
    "MODEL_FORMAT",
    "Factor",
    "Record",
    "RiskInputError",
    "RiskModel",
    "TowerScore",
    "TrainConfig",
    "assess",
    "cross_validate",
    "fit",
    "parse_records",
    "score",
    "train",
]
