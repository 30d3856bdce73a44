"""Nightly planning: for each enabled schedule whose cron slot has come, claim the slot, refresh the
line's risk and plan it.

Claiming is an INSERT into schedule_runs under UNIQUE (schedule_id, slot_time): of several replicas
sharing one database exactly one wins; the others skip. Only the newest slot is run (a service that
was down for a week plans once, not seven times), and only slots after the schedule was made."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from zoneinfo import ZoneInfo

from croniter import croniter
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from app.errors import DomainError
from app.jobs.queue import JobQueue
from app.models import Campaign, Schedule, ScheduleRun
from app.schemas.plan import PlanCreate
from app.services import campaigns as campaign_service
from app.services import plans as plan_service
from app.services import risk as risk_service

log = logging.getLogger(__name__)

Clock = Callable[[], datetime]


def system_clock() -> datetime:
    return datetime.now(UTC)


def latest_slot(cron: str, now: datetime, zone: str = "UTC") -> datetime:
    """The newest cron time at or before `now`, the cron read in the time zone `zone`; in UTC."""
    base = now.astimezone(ZoneInfo(zone)) + timedelta(microseconds=1)
    slot: datetime = croniter(cron, base).get_prev(datetime)
    return slot.astimezone(UTC)


def next_slot(cron: str, after: datetime, zone: str = "UTC") -> datetime:
    """The first cron time after `after`, the cron read in the time zone `zone`; in UTC."""
    slot: datetime = croniter(cron, after.astimezone(ZoneInfo(zone))).get_next(datetime)
    return slot.astimezone(UTC)


def claim(session: Session, schedule_id: int, slot: datetime, replica: str) -> ScheduleRun | None:
    """Insert the run row for (schedule, slot); None if another replica already has it."""
    run = ScheduleRun(schedule_id=schedule_id, slot_time=slot, replica=replica)
    session.add(run)
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        return None
    return run


def run_schedule(
    session: Session,
    schedule: Schedule,
    run: ScheduleRun,
    queue: JobQueue,
    replica: str,
    swap_s: float = 0.0,
) -> None:
    """Refresh the line's risk (assess it with the newest model, if any; committed), plan it for the
    claimed slot (a campaign's schedule: the campaign's next day), and link the plan to the run; what
    failed is recorded on the run."""
    notes = []
    try:
        risk_service.refresh_line(session, schedule.line_id)
        session.commit()
    except DomainError as exc:
        session.rollback()
        notes.append(f"risk not refreshed: {exc.detail}")
    if schedule.campaign_id is not None:
        _campaign_night(session, schedule.campaign_id, run, queue, replica, swap_s, notes)
        return
    request = PlanCreate(
        line_id=schedule.line_id,
        uav_profile_id=schedule.uav_profile_id,
        start_hangar_id=schedule.start_hangar_id,
        alpha=schedule.alpha,
        beta=schedule.beta,
        risk_term=schedule.risk_term,  # type: ignore[arg-type]
        solver=schedule.solver,
        time_limit_s=schedule.time_limit_s,
    )
    try:
        plan = plan_service.create_plan(session, request, queue, replica)
        run.plan_id = plan.id
    except DomainError as exc:
        session.rollback()
        notes.append(exc.detail)
    _record(session, run, notes)


def _record(session: Session, run: ScheduleRun, notes: list[str]) -> None:
    """Commit the run with what went wrong, if anything."""
    run.error = "; ".join(notes)[:2000] or None
    session.add(run)
    session.commit()


def _campaign_night(
    session: Session,
    campaign_id: int,
    run: ScheduleRun,
    queue: JobQueue,
    replica: str,
    swap_s: float,
    notes: list[str],
) -> None:
    """Plan a campaign's next day (the first whose window opens after the slot) from what was flown."""
    campaign = session.get_one(Campaign, campaign_id)
    day = campaign_service.next_day(campaign, run.slot_time)
    try:
        plan = campaign_service.plan_day(session, campaign, day, queue, replica, swap_s)
        run.plan_id = None if plan is None else plan.id
        if plan is None:
            notes.append(f"no tower is due on {day}")
    except DomainError as exc:
        session.rollback()
        notes.append(exc.detail)
    _record(session, run, notes)


def run_due(
    sessions: sessionmaker[Session], queue: JobQueue, now: datetime, replica: str, swap_s: float = 0.0
) -> list[int]:
    """Claim and run every slot that is due at `now`; returns the ids of the runs this replica made."""
    made = []
    with sessions() as session:
        schedules = list(session.scalars(select(Schedule).where(Schedule.enabled).order_by(Schedule.id)))
        for schedule in schedules:
            slot = latest_slot(schedule.cron, now, schedule.time_zone)
            if slot < schedule.created_at:
                continue
            taken = session.scalar(
                select(ScheduleRun.id).where(
                    ScheduleRun.schedule_id == schedule.id, ScheduleRun.slot_time == slot
                )
            )
            if taken is not None:
                continue
            run = claim(session, schedule.id, slot, replica)
            if run is None:
                continue
            run_schedule(session, schedule, run, queue, replica, swap_s)
            made.append(run.id)
    return made


class Scheduler:
    """A thread that checks the schedules every `tick_s` seconds by `clock` (injectable for tests)."""

    def __init__(
        self,
        sessions: sessionmaker[Session],
        queue: JobQueue,
        replica: str,
        tick_s: float = 30.0,
        clock: Clock = system_clock,
        swap_s: float = 0.0,
    ):
        self.sessions, self.queue, self.replica, self.swap_s = sessions, queue, replica, swap_s
        self.tick_s, self.clock = tick_s, clock
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="scheduler", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                run_due(self.sessions, self.queue, self.clock(), self.replica, self.swap_s)
            except Exception:
                log.exception("scheduler tick failed")
            self._stop.wait(self.tick_s)

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
