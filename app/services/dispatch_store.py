"""A dispatch's state and events in the database: mission's `DispatchStore` over the dispatches and
dispatch_events tables, kept through a database outage; and the one writer of a dispatch's status.

A dispatch's status and error are stored once, in their columns; its `state` JSON holds the rest of
`mission.store.DispatchState` (the steps, what was inspected), and `stored_state` puts the two together."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterator
from datetime import datetime
from typing import Any

from sqlalchemy import update
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.db import database_unavailable
from app.models import Dispatch, DispatchEvent
from app.models.base import utcnow
from mission.store import DispatchEvent as MissionEvent
from mission.store import DispatchState, Status

log = logging.getLogger(__name__)
RETRY_FIRST_S, RETRY_MAX_S = 0.5, 10.0
"""While the database is unavailable it is tried again after 0.5 s, then after twice as long each time,
at most every 10 s."""


def backoff() -> Iterator[float]:
    """The waits between tries of an unavailable database: 0.5, 1, 2, 4, 8, 10, 10, ... s."""
    wait = RETRY_FIRST_S
    while True:
        yield wait
        wait = min(2 * wait, RETRY_MAX_S)


def stored_state(dispatch: Dispatch) -> DispatchState | None:
    """What `dispatch` has flown: its steps from `state`, its status and error from their columns."""
    if dispatch.state is None:
        return None
    return DispatchState.from_dict({**dispatch.state, "status": dispatch.status, "error": dispatch.error})


def _without_status(state: DispatchState) -> dict[str, Any]:
    data = state.to_dict()
    del data["status"], data["error"]
    return data


def set_status(session: Session, dispatch_id: int, status: Status, error: str | None, **columns: Any) -> None:
    """Write a dispatch's status and error (flushed; the caller commits), with other `columns` of the
    same change. Every change of a dispatch's status after its creation goes through here."""
    session.execute(
        update(Dispatch)
        .where(Dispatch.id == dispatch_id)
        .values(status=status, error=error, updated_at=utcnow(), **columns)
    )


def _first_line(exc: BaseException) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


class DbDispatchStore:
    """mission's `DispatchStore` over the dispatches and dispatch_events tables: one commit per step,
    so a restarted service resumes the dispatch at the right sortie.

    A database outage (`app.db.database_unavailable`) is never raised to the dispatcher, which flies
    on: the latest state and the unwritten events wait here, in order, and the next write writes them
    first, all in one transaction (nothing twice, nothing half). While it fails, a write tries the
    database only at the `backoff`, so an outage does not stall the dispatch loop at every step; the
    runner calls `flush` to write what is `pending` when the dispatcher writes no more."""

    def __init__(self, sessions: sessionmaker[Session], dispatch_id: int):
        self.sessions, self.dispatch_id = sessions, dispatch_id
        self._state: DispatchState | None = None  # the latest state not written yet
        self._events: list[MissionEvent] = []  # the events not written yet, in order
        self._waits: Iterator[float] | None = None  # the backoff while writes fail, else None
        self._retry_at = -math.inf
        self._failing_since = 0.0

    @property
    def pending(self) -> bool:
        """Whether a state or events wait for the database."""
        return self._state is not None or bool(self._events)

    @property
    def retry_in(self) -> float:
        """Seconds until a write tries the database again (0: at once)."""
        return max(0.0, self._retry_at - time.monotonic())

    def load(self) -> DispatchState | None:
        """The pending state if an outage left one (it is newer than the stored one), else the stored
        one. While the database is unavailable and nothing is pending, its error is raised: None would
        say the dispatch never started, and a new state would fly its done sorties again."""
        if self._state is not None:
            return DispatchState.from_dict(self._state.to_dict())
        with self.sessions() as session:
            dispatch = session.get(Dispatch, self.dispatch_id)
            return None if dispatch is None else stored_state(dispatch)

    def save(self, state: DispatchState) -> None:
        self._state = DispatchState.from_dict(state.to_dict())  # a copy: the dispatcher changes its own
        self._write()

    def append_event(self, event: MissionEvent) -> None:
        self._events.append(event)
        self._write()

    def _write(self) -> None:
        if time.monotonic() >= self._retry_at:
            self.flush()

    def flush(self) -> bool:
        """Write what is pending now, in one transaction; whether all is written. A database error that
        is not an outage (the database refuses a value) is raised, and what was pending is dropped: it
        cannot be written."""
        if not self.pending:
            return True
        state, events = self._state, self._events
        try:
            with self.sessions() as session:
                for event in events:
                    session.add(
                        DispatchEvent(
                            dispatch_id=self.dispatch_id,
                            time=datetime.fromisoformat(event.at),
                            kind=event.kind,
                            sortie=event.sortie,
                            detail=dict(event.detail),
                        )
                    )
                    session.flush()  # one INSERT at a time: their ids keep the events' order
                if state is not None:
                    set_status(
                        session, self.dispatch_id, state.status, state.error, state=_without_status(state)
                    )
                session.commit()
        except SQLAlchemyError as exc:
            if not database_unavailable(exc):
                self._state, self._events = None, []
                raise
            self._failed(exc)
            return False
        self._state, self._events = None, []
        if self._waits is not None:
            log.info(
                "dispatch %s: the database is back; %d events and %s written after %.1f s",
                self.dispatch_id,
                len(events),
                "the state" if state is not None else "no state",
                time.monotonic() - self._failing_since,
            )
        self._waits, self._retry_at = None, -math.inf
        return True

    def _failed(self, exc: SQLAlchemyError) -> None:
        now = time.monotonic()
        if self._waits is None:
            self._waits, self._failing_since = backoff(), now
            log.warning(
                "dispatch %s: the database is unavailable; its state and events are kept until it is "
                "back (%s)",
                self.dispatch_id,
                _first_line(exc),
            )
        self._retry_at = now + next(self._waits)
