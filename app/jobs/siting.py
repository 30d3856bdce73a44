"""The siting job: plan the layouts a siting run compares, store them (and, when asked, the chosen
layout as the line's hangars) in one transaction; and the recovery of runs a stopped service left."""

from __future__ import annotations

import logging
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from app.errors import DomainError
from app.models import SitingRun
from app.models.base import utcnow
from app.models.status import SitingStatus
from app.schemas.siting import SitingRequest
from app.services.siting import apply_layout, layouts_of

log = logging.getLogger(__name__)


def _finish(session: Session, run_id: int, **values: Any) -> str:
    done = session.execute(
        update(SitingRun)
        .where(SitingRun.id == run_id, SitingRun.status == SitingStatus.RUNNING)
        .values(finished_at=utcnow(), **values)
    )
    return str(values["status"]) if done.rowcount else "gone"  # type: ignore[attr-defined]


def run_siting(sessions: sessionmaker[Session], run_id: int) -> str:
    """Run one siting run's job; returns its status after (the one it had if it was not queued)."""
    with sessions() as session:
        started = session.execute(
            update(SitingRun)
            .where(SitingRun.id == run_id, SitingRun.status == SitingStatus.QUEUED)
            .values(status=SitingStatus.RUNNING, started_at=utcnow())
        )
        session.commit()
        run = session.get_one(SitingRun, run_id)
        if not started.rowcount:  # type: ignore[attr-defined]
            return run.status
    data = SitingRequest.model_validate(run.request)
    with sessions() as session:
        try:
            layouts, chosen = layouts_of(run.spec, data)
            picked = None if chosen is None else layouts[chosen]
            created = apply_layout(session, run.line_id, picked, data.battery_sets) if data.apply else []
        except DomainError as exc:
            session.rollback()
            status = _finish(session, run_id, status=SitingStatus.FAILED, status_reason=exc.detail)
        except Exception as exc:
            log.exception("siting run %s failed", run_id)
            session.rollback()
            status = _finish(
                session, run_id, status=SitingStatus.FAILED, status_reason=f"siting failed: {exc}"
            )
        else:
            values = {"layouts": layouts, "chosen": chosen, "created_hangar_ids": created}
            status = _finish(session, run_id, status=SitingStatus.DONE, **values)
        session.commit()
    return status


def fail_running(session: Session, run_id: int, reason: str) -> str:
    """Fail a run that is still running (its job was lost), saying why."""
    return _finish(session, run_id, status=SitingStatus.FAILED, status_reason=reason)


def recover_siting(session: Session, replica: str) -> list[int]:
    """At a start, this replica's running runs are failed (their job died with the process) and its
    queued ones are returned to be run."""
    rows = session.execute(
        select(SitingRun.id, SitingRun.status).where(
            SitingRun.replica == replica, SitingRun.status.in_((SitingStatus.RUNNING, SitingStatus.QUEUED))
        )
    ).all()
    now = utcnow().isoformat(timespec="seconds")
    for run_id, status in rows:
        if status == SitingStatus.RUNNING:
            fail_running(session, run_id, f"interrupted: the service stopped while it ran; found at {now}")
    return [run_id for run_id, status in rows if status == SitingStatus.QUEUED]
