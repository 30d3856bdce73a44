"""Risk records (the paper's decision table), assessments, models and the runs that train them as the API
shows and takes them."""

from __future__ import annotations

from datetime import date, datetime
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, field_validator

from app.models.status import RunStatus
from app.schemas.common import Id, Input, NotBool, Output, Page

HAZARD_LEVELS = {"I": "I", "II": "II", "III": "III", "IV": "IV", "1": "I", "2": "II", "3": "III", "4": "IV"}
STATES = {"abnormal": "abnormal", "high-risk": "abnormal", "high": "abnormal", "1": "abnormal"}
STATES |= {"normal": "normal", "low-risk": "normal", "low": "normal", "0": "normal"}


def _hazard(value: Any) -> Any:
    if isinstance(value, str | int) and not isinstance(value, bool):
        return HAZARD_LEVELS.get(str(value).strip().upper().removeprefix("LEVEL").strip(), value)
    return value


def _state(value: Any) -> Any:
    if isinstance(value, str | int) and not isinstance(value, bool):
        return STATES.get(str(value).strip().lower(), value)
    return value


Hazard = Annotated[Literal["I", "II", "III", "IV"], BeforeValidator(_hazard)]
State = Annotated[Literal["abnormal", "normal"], BeforeValidator(_state)]
Thresholds = Annotated[list[Annotated[float, Field(ge=0, le=1e6), NotBool]], Field(max_length=50)]
CONTINUOUS = ("abnormal_freq_per_year", "slope_deg", "residential_km", "river_km", "footing_tilt_permille")
Distance = Annotated[float, Field(ge=0, le=100_000), NotBool]


class RiskFactors(Input):
    """The six influence factors (paper section III); any may be unknown."""

    abnormal_freq_per_year: Annotated[float, Field(ge=0, le=1_000_000), NotBool] | None = None
    slope_deg: Annotated[float, Field(ge=0, le=90), NotBool] | None = None
    residential_km: Distance | None = None
    river_km: Distance | None = None
    footing_tilt_permille: Annotated[float, Field(ge=0, le=1000), NotBool] | None = None
    hazard_level: Hazard | None = None


class RiskRecordCreate(RiskFactors):
    """An observation of a tower; `state` is the outcome seen (decision-table rows), absent for rows
    that are only to be scored."""

    tower_id: Id
    observed_on: date
    state: State | None = None


class RiskRecordPublic(Output):
    id: int
    tower_id: int
    observed_on: date
    abnormal_freq_per_year: float | None
    slope_deg: float | None
    residential_km: float | None
    river_km: float | None
    footing_tilt_permille: float | None
    hazard_level: str | None
    state: str | None


class RiskRecordsPublic(Page[RiskRecordPublic]):
    pass


class RiskImport(Output):
    line_id: int
    imported: int


class RiskAssessmentPublic(Output):
    id: int
    tower_id: int
    p_high: float
    model_version: str
    assessed_at: datetime


class RiskAssessmentsPublic(Page[RiskAssessmentPublic]):
    pass


class RiskModelPublic(Output):
    id: int
    version: str
    parameters: dict[str, Any]
    metrics: dict[str, Any]
    created_at: datetime


class RiskModelSummary(Output):
    id: int
    version: str
    created_at: datetime


class RiskModelsPublic(Page[RiskModelSummary]):
    pass


class TrainRequest(Input):
    """Train on the stored decision table (records with a state), of one line or of all lines."""

    line_id: Id | None = None
    n_bins: Annotated[int, Field(ge=1, le=20), NotBool] = 4
    thresholds: dict[str, Thresholds] | None = None
    alpha: Annotated[float, Field(gt=0, le=1000), NotBool] = 1.0
    folds: Annotated[int, Field(ge=2, le=50), NotBool] = 5
    seed: Annotated[int, Field(ge=0, le=2**31 - 1), NotBool] = 0

    @field_validator("thresholds")
    @classmethod
    def _continuous_factors_only(cls, value: dict[str, list[float]] | None) -> dict[str, list[float]] | None:
        unknown = sorted(set(value or {}) - set(CONTINUOUS))
        if unknown:
            raise ValueError(f"{', '.join(unknown)}: not a continuous factor ({', '.join(CONTINUOUS)})")
        return value


class TrainingAccepted(Output):
    """The answer to `POST /risk-models`: the queued training run and where to poll it."""

    id: int
    status: RunStatus
    url: str


class TrainingPublic(Output):
    """A training run: its request and status; once done the model (`model_id`) and whether this run
    stored it (`created` false: a model of the same data and settings was stored already)."""

    id: int
    request: dict[str, Any]
    status: RunStatus
    status_reason: str | None
    model_id: int | None
    created: bool | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


class AssessRequest(Input):
    """Which stored model scores the line (default: the newest)."""

    model_id: Id | None = None


class AssessmentRun(Output):
    """What an assessment did: the model used, how many towers were scored, which had no record."""

    line_id: int
    model_version: str
    assessed: int
    unassessed_towers: list[int]
