"""The training job: fit the risk model a training run asks for and store it (or find the equal one
stored) in one transaction; and the recovery of runs a stopped service left."""

from __future__ import annotations

import logging
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from app.errors import DomainError
from app.models import TrainingRun
from app.models.base import utcnow
from app.models.status import TrainingStatus
from app.schemas.risk import TrainRequest
from app.services.risk import train_model

log = logging.getLogger(__name__)


def _finish(session: Session, run_id: int, **values: Any) -> str:
    done = session.execute(
        update(TrainingRun)
        .where(TrainingRun.id == run_id, TrainingRun.status == TrainingStatus.RUNNING)
        .values(finished_at=utcnow(), **values)
    )
    return str(values["status"]) if done.rowcount else "gone"  # type: ignore[attr-defined]


def run_training(sessions: sessionmaker[Session], run_id: int) -> str:
    """Run one training run's job; returns its status after (the one it had if it was not queued).
    Records that cannot train a model fail the run with the reason."""
    with sessions() as session:
        started = session.execute(
            update(TrainingRun)
            .where(TrainingRun.id == run_id, TrainingRun.status == TrainingStatus.QUEUED)
            .values(status=TrainingStatus.RUNNING, started_at=utcnow())
        )
        session.commit()
        run = session.get_one(TrainingRun, run_id)
        if not started.rowcount:  # type: ignore[attr-defined]
            return run.status
    data = TrainRequest.model_validate(run.request)
    with sessions() as session:
        try:
            model, created = train_model(session, data)
        except DomainError as exc:
            session.rollback()
            status = _finish(session, run_id, status=TrainingStatus.FAILED, status_reason=exc.detail)
        except Exception as exc:
            log.exception("training run %s failed", run_id)
            session.rollback()
            status = _finish(
                session, run_id, status=TrainingStatus.FAILED, status_reason=f"training failed: {exc}"
            )
        else:
            status = _finish(session, run_id, status=TrainingStatus.DONE, model_id=model.id, created=created)
        session.commit()
    return status


def fail_running(session: Session, run_id: int, reason: str) -> str:
    """Fail a run that is still running (its job was lost), saying why."""
    return _finish(session, run_id, status=TrainingStatus.FAILED, status_reason=reason)


def recover_training(session: Session, replica: str) -> list[int]:
    """At a start, this replica's running runs are failed (their job died with the process) and its
    queued ones are returned to be run."""
    rows = session.execute(
        select(TrainingRun.id, TrainingRun.status).where(
            TrainingRun.replica == replica,
            TrainingRun.status.in_((TrainingStatus.RUNNING, TrainingStatus.QUEUED)),
        )
    ).all()
    now = utcnow().isoformat(timespec="seconds")
    for run_id, status in rows:
        if status == TrainingStatus.RUNNING:
            fail_running(session, run_id, f"interrupted: the service stopped while it ran; found at {now}")
    return [run_id for run_id, status in rows if status == TrainingStatus.QUEUED]
