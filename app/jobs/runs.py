"""The life of a siting or training run's job, the same for both kinds: claimed (queued to running),
ended once with its outcome in one transaction, failed saying why when its job was lost, and settled
when the service starts again."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any, cast

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from app.errors import DomainError
from app.models import SitingRun, TrainingRun
from app.models.base import utcnow
from app.models.status import RunStatus

log = logging.getLogger(__name__)

Run = SitingRun | TrainingRun
RunModel = type[SitingRun] | type[TrainingRun]
Work = Callable[[Session, Any], dict[str, Any]]
"""A run's work: given a session and the (detached) run, the values its row takes when done (flushed,
not committed); a `DomainError` fails the run with its detail."""


def finish(session: Session, model: RunModel, run_id: int, **values: Any) -> str:
    """Move a running run to its outcome; the status it took, or "gone" if it was not running any more."""
    done = session.execute(
        update(model)
        .where(model.id == run_id, model.status == RunStatus.RUNNING)
        .values(finished_at=utcnow(), **values)
    )
    return str(values["status"]) if done.rowcount else "gone"  # type: ignore[attr-defined]


def fail_running(session: Session, model: RunModel, run_id: int, reason: str) -> str:
    """Fail a run that is still running (its job was lost), saying why."""
    return finish(session, model, run_id, status=RunStatus.FAILED, status_reason=reason)


def run_job(sessions: sessionmaker[Session], model: RunModel, run_id: int, work: Work, what: str) -> str:
    """Run one run's job: claim it, do its `work`, store the outcome; returns the run's status after
    (the one it had if it was not queued). An unexpected error fails the run "`what` failed: ..."."""
    with sessions() as session:
        started = session.execute(
            update(model)
            .where(model.id == run_id, model.status == RunStatus.QUEUED)
            .values(status=RunStatus.RUNNING, started_at=utcnow())
        )
        session.commit()
        run = cast(Run, session.get_one(model, run_id))
        if not started.rowcount:  # type: ignore[attr-defined]
            return run.status
    with sessions() as session:
        try:
            values = work(session, run)
        except DomainError as exc:
            session.rollback()
            status = fail_running(session, model, run_id, exc.detail)
        except Exception as exc:
            log.exception("%s run %s failed", what, run_id)
            session.rollback()
            status = fail_running(session, model, run_id, f"{what} failed: {exc}")
        else:
            status = finish(session, model, run_id, status=RunStatus.DONE, **values)
        session.commit()
    return status


def recover(session: Session, model: RunModel, replica: str) -> list[int]:
    """At a start, this replica's running runs are failed (their job died with the process); its queued
    ones are returned, to be run."""
    rows = session.execute(
        select(model.id, model.status).where(
            model.replica == replica, model.status.in_((RunStatus.RUNNING, RunStatus.QUEUED))
        )
    ).all()
    now = utcnow().isoformat(timespec="seconds")
    for run_id, status in rows:
        if status == RunStatus.RUNNING:
            fail_running(
                session, model, run_id, f"interrupted: the service stopped while it ran; found at {now}"
            )
    return [run_id for run_id, status in rows if status == RunStatus.QUEUED]
