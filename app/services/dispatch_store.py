"""A dispatch's state and events in the database: mission's `DispatchStore` over the dispatches and
dispatch_events tables."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from app.models import Dispatch, DispatchEvent
from app.models.base import utcnow
from mission.store import DispatchEvent as MissionEvent
from mission.store import DispatchState


class DbDispatchStore:
    """mission's `DispatchStore` over the dispatches and dispatch_events tables: one commit per step,
    so a restarted service resumes the dispatch at the right sortie."""

    def __init__(self, sessions: sessionmaker[Session], dispatch_id: int):
        self.sessions, self.dispatch_id = sessions, dispatch_id

    def load(self) -> DispatchState | None:
        with self.sessions() as session:
            state = session.scalar(select(Dispatch.state).where(Dispatch.id == self.dispatch_id))
        return None if state is None else DispatchState.from_dict(state)

    def save(self, state: DispatchState) -> None:
        with self.sessions() as session:
            session.execute(
                update(Dispatch)
                .where(Dispatch.id == self.dispatch_id)
                .values(
                    state=state.to_dict(), status=str(state.status), error=state.error, updated_at=utcnow()
                )
            )
            session.commit()

    def append_event(self, event: MissionEvent) -> None:
        with self.sessions() as session:
            session.add(
                DispatchEvent(
                    dispatch_id=self.dispatch_id,
                    time=datetime.fromisoformat(event.at),
                    kind=event.kind,
                    sortie=event.sortie,
                    detail=dict(event.detail),
                )
            )
            session.commit()
