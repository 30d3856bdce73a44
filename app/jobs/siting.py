"""The siting job: plan the layouts a siting run compares and store them (and, when asked, the chosen
layout as the line's hangars) in one transaction (`app.jobs.runs` claims and ends the run)."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.jobs.runs import run_job
from app.models import SitingRun
from app.schemas.siting import SitingRequest
from app.services.siting import apply_layout, layouts_of


def _site(session: Session, run: SitingRun) -> dict[str, Any]:
    data = SitingRequest.model_validate(run.request)
    layouts, chosen = layouts_of(run.spec, data)
    picked = None if chosen is None else layouts[chosen]
    created = apply_layout(session, run.line_id, picked, data.battery_sets) if data.apply else []
    return {"layouts": layouts, "chosen": chosen, "created_hangar_ids": created}


def run_siting(sessions: sessionmaker[Session], run_id: int) -> str:
    """Run one siting run's job; returns its status after (the one it had if it was not queued)."""
    return run_job(sessions, SitingRun, run_id, _site, "siting")
