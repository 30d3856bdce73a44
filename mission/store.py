"""Where a dispatch keeps its progress: the `DispatchStore` protocol, an in-memory and a JSON-file store.

The service implements `DispatchStore` over its database; the CLI and the tests use `JsonFileStore` and
`InMemoryStore`. `save` is called after every step, so a restarted dispatch resumes where it stopped.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from enum import StrEnum
from pathlib import Path
from typing import Any, Protocol


class Step(StrEnum):
    """How far one sortie has got, in order."""

    PENDING = "pending"
    UPLOADED = "uploaded"
    STARTED = "started"
    AIRBORNE = "airborne"
    LANDED = "landed"
    DONE = "done"


class Status(StrEnum):
    """A dispatch's state: PENDING (accepted by the service, not yet started by its runner; the
    dispatcher never sets it), RUNNING, HELD (a sortie waits on the ground for the weather; the vehicle
    is still the dispatch's), PAUSED (an operator's pause: the vehicle holds where it is in the air, or
    the next sortie waits on the ground, until continued), LINK_LOST (no telemetry: the vehicle flies
    on by its own failsafe while the dispatcher waits for the link), or ended DONE, FAILED (with the
    error; it can be resumed) or ABORTED."""

    PENDING = "pending"
    RUNNING = "running"
    HELD = "held"
    PAUSED = "paused"
    LINK_LOST = "link_lost"
    DONE = "done"
    FAILED = "failed"
    ABORTED = "aborted"


ACTIVE = (Status.PENDING, Status.RUNNING, Status.HELD, Status.PAUSED, Status.LINK_LOST)
"""The states of a dispatch that has its vehicle: held waits for the weather, paused for an operator's
continue, link_lost for the vehicle to be heard again."""
FINAL = (Status.DONE, Status.FAILED, Status.ABORTED)
"""The states of a dispatch that has ended (a failed one may be resumed; a new dispatch of its plan
continues a failed or aborted one)."""


@dataclass
class DispatchState:
    """A dispatch's progress: one `Step` per sortie; `fingerprint` ties it to the exact missions flown;
    `inspected` the towers whose inspection was recorded (so that a restart or a lost link neither
    repeats nor loses one)."""

    plan_name: str
    fingerprint: str
    steps: list[Step]
    status: Status = Status.RUNNING
    error: str | None = None
    inspected: list[str] = field(default_factory=list)

    @property
    def current(self) -> int | None:
        """Index of the first sortie not done, None when all are."""
        return next((k for k, s in enumerate(self.steps) if s != Step.DONE), None)

    def to_dict(self) -> dict[str, Any]:
        return {**asdict(self), "steps": [str(s) for s in self.steps], "status": str(self.status)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DispatchState:
        return cls(
            data["plan_name"],
            data["fingerprint"],
            [Step(s) for s in data["steps"]],
            Status(data["status"]),
            data.get("error"),
            list(data.get("inspected", [])),
        )


@dataclass(frozen=True)
class DispatchEvent:
    """Something that happened: `kind` (e.g. 'uploaded', 'landed'), the sortie (1-based) and details."""

    kind: str
    sortie: int | None = None
    detail: dict[str, Any] = field(default_factory=dict)
    at: str = field(default_factory=lambda: datetime.now(UTC).isoformat())

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class DispatchStore(Protocol):
    """Persistence of one dispatch: its state and its event log."""

    def load(self) -> DispatchState | None: ...

    def save(self, state: DispatchState) -> None: ...

    def append_event(self, event: DispatchEvent) -> None: ...


class InMemoryStore:
    """A `DispatchStore` that lives as long as the object (tests; one process)."""

    def __init__(self) -> None:
        self.state: DispatchState | None = None
        self.events: list[DispatchEvent] = []

    def load(self) -> DispatchState | None:
        return None if self.state is None else DispatchState.from_dict(self.state.to_dict())

    def save(self, state: DispatchState) -> None:
        self.state = DispatchState.from_dict(state.to_dict())

    def append_event(self, event: DispatchEvent) -> None:
        self.events.append(event)


class JsonFileStore:
    """A `DispatchStore` in one JSON file, replaced atomically on every write (CLI; restarts)."""

    def __init__(self, path: Path):
        self.path = path

    def _read(self) -> dict[str, Any]:
        if not self.path.exists():
            return {"state": None, "events": []}
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{self.path}: not a dispatch state file: {exc}") from None
        if not isinstance(data, dict) or "events" not in data:
            raise ValueError(f"{self.path}: not a dispatch state file")
        return data

    def _write(self, data: dict[str, Any]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.path.parent, prefix=self.path.name, suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=1)
        os.replace(tmp, self.path)

    def load(self) -> DispatchState | None:
        state = self._read()["state"]
        return None if state is None else DispatchState.from_dict(state)

    def save(self, state: DispatchState) -> None:
        data = self._read()
        data["state"] = state.to_dict()
        self._write(data)

    def append_event(self, event: DispatchEvent) -> None:
        data = self._read()
        data["events"].append(event.to_dict())
        self._write(data)

    def events(self) -> list[DispatchEvent]:
        return [DispatchEvent(**e) for e in self._read()["events"]]
