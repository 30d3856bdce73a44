"""The training job: fit the risk model a training run asks for and store it (or find the equal one
stored) in one transaction (`app.jobs.runs` claims and ends the run)."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.jobs.runs import run_job
from app.models import TrainingRun
from app.schemas.risk import TrainRequest
from app.services.risk import train_model


def _train(session: Session, run: TrainingRun) -> dict[str, Any]:
    model, created = train_model(session, TrainRequest.model_validate(run.request))
    return {"model_id": model.id, "created": created}


def run_training(sessions: sessionmaker[Session], run_id: int) -> str:
    """Run one training run's job; returns its status after (the one it had if it was not queued).
    Records that cannot train a model fail the run with the reason."""
    return run_job(sessions, TrainingRun, run_id, _train, "training")
