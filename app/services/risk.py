"""Risk: train the naive Bayes model (`planner.risk`) on the stored decision table, and assess a line's
towers with a stored model (each tower scored from its latest record). A training request is checked and
stored as a training run (`create_training`); its job (`app.jobs.training`) fits (`train_model`).

planner.risk pulls in scikit-learn (seconds to import), so it is imported when a training request is
checked or a model trained or used, not when the service starts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import after_commit
from app.errors import InvalidInput
from app.jobs.queue import JobQueue
from app.models import Line, RiskAssessment, RiskModel, RiskRecord, Tower, TrainingRun
from app.models.base import utcnow
from app.models.status import RunStatus
from app.schemas.risk import TrainRequest
from app.services import crud
from app.services import lines as line_service

if TYPE_CHECKING:
    from planner.risk import RiskModel as Model
    from planner.risk import TrainConfig

FACTOR_COLUMNS = (
    "abnormal_freq_per_year",
    "slope_deg",
    "residential_km",
    "river_km",
    "footing_tilt_permille",
    "hazard_level",
)


def _row(record: RiskRecord) -> dict[str, Any]:
    row: dict[str, Any] = {name: getattr(record, name) for name in FACTOR_COLUMNS}
    row["tower_id"] = str(record.tower_id)
    row["state"] = record.state
    return row


def _model_of(stored: RiskModel) -> Model:
    from planner.risk import RiskInputError
    from planner.risk import RiskModel as Model

    try:
        return Model.from_dict(stored.parameters)
    except RiskInputError as exc:
        raise InvalidInput(
            f"model_id: stored model {stored.version} is unusable: {exc}", "model_id"
        ) from None


def train_config(session: Session, data: TrainRequest) -> TrainConfig:
    """The fit's settings of a request, checked with its line: an unknown line or bad settings (thresholds
    not increasing, say) are 422 naming what is wrong. Whether the records can train a model is found by
    the fit."""
    from planner.risk import TrainConfig

    crud.require_ref(session, Line, data.line_id, "line_id", "line")
    try:
        return TrainConfig(n_bins=data.n_bins, thresholds=data.thresholds, alpha=data.alpha)
    except ValueError as exc:
        raise InvalidInput(f"training settings: {exc}", "body") from None


def train_model(session: Session, data: TrainRequest) -> tuple[RiskModel, bool]:
    """Fit on the decision-table records (those with a state), of one line or all; cross-validated
    metrics are attached (the CPU-bound part: a training run's job, the CLI or the demo load). Returns
    the stored model (flushed) and whether it is new (equal data give the same version, and that model
    is returned again). Records that cannot train a model (too few, one state only) are `InvalidInput`
    saying why: a training run fails with that reason."""
    from planner.risk import RiskInputError, train

    config = train_config(session, data)
    stmt = select(RiskRecord).where(RiskRecord.state.is_not(None)).order_by(RiskRecord.id)
    if data.line_id is not None:
        stmt = stmt.join(Tower, Tower.id == RiskRecord.tower_id).where(Tower.line_id == data.line_id)
    rows = [_row(r) for r in session.scalars(stmt)]
    source = f"{len(rows)} records" + (f" of line {data.line_id}" if data.line_id else "")
    try:
        model = train(rows, config, folds=data.folds, seed=data.seed, source=source)
    except RiskInputError as exc:
        detail = f"the records cannot train a model: {'; '.join(exc.problems[:5])}"
        raise InvalidInput(detail, "body", exc.problems) from None
    existing = session.scalar(select(RiskModel).where(RiskModel.version == model.version))
    if existing is not None:
        return existing, False
    stored = RiskModel(version=model.version, parameters=model.to_dict(), metrics=dict(model.metrics))
    session.add(stored)
    crud.flush(session, f"risk model {model.version} exists")
    return stored, True


def create_training(session: Session, data: TrainRequest, queue: JobQueue, replica: str) -> TrainingRun:
    """Check the request (`train_config`), store the run, queue its job once it is committed."""
    train_config(session, data)
    run = TrainingRun(request=data.model_dump(mode="json"), status=RunStatus.QUEUED, replica=replica)
    session.add(run)
    crud.flush(session, "the training run could not be stored")
    run_id = run.id
    after_commit(session, lambda: queue.train(run_id))
    return run


def get_training(session: Session, training_id: int) -> TrainingRun:
    return crud.get_or_404(session, TrainingRun, training_id, "training run")


@dataclass(frozen=True)
class Assessment:
    model_version: str
    assessed: int
    unassessed_towers: list[int]


def latest_records(session: Session, line_id: int) -> dict[int, RiskRecord]:
    """Each tower's newest record (by observation date, then id)."""
    stmt = (
        select(RiskRecord)
        .join(Tower, Tower.id == RiskRecord.tower_id)
        .where(Tower.line_id == line_id)
        .order_by(RiskRecord.tower_id, RiskRecord.observed_on, RiskRecord.id)
    )
    return {r.tower_id: r for r in session.scalars(stmt)}


def assess_line(session: Session, line_id: int, model_id: int | None) -> Assessment:
    """Score every tower of a line that has a record with the model (default: the newest), and store
    the scores as assessments in one transaction; towers without a record are listed."""
    from planner.risk import score

    line_service.get_line(session, line_id)
    if model_id is None:
        stored = session.scalar(select(RiskModel).order_by(RiskModel.id.desc()).limit(1))
        if stored is None:
            raise InvalidInput("model_id: no risk model is stored yet: train one first", "model_id")
    else:
        found = session.get(RiskModel, model_id)
        if found is None:
            raise InvalidInput(f"model_id: risk model {model_id} does not exist", "model_id")
        stored = found
    model = _model_of(stored)
    towers = line_service.line_towers(session, line_id)
    latest = latest_records(session, line_id)
    scored = score(model, [_row(latest[t.id]) for t in towers if t.id in latest])
    now = utcnow()
    session.add_all(
        RiskAssessment(
            tower_id=int(s.tower_id), p_high=s.p_high, model_version=model.version, assessed_at=now
        )
        for s in scored
        if s.tower_id is not None
    )
    session.flush()
    return Assessment(model.version, len(scored), [t.number for t in towers if t.id not in latest])


def refresh_line(session: Session, line_id: int) -> Assessment | None:
    """The nightly refresh: assess the line with the newest model, if there is one."""
    if session.scalar(select(RiskModel.id).limit(1)) is None:
        return None
    return assess_line(session, line_id, None)
