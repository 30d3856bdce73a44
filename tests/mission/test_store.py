"""Dispatch stores: what is saved comes back, in memory and in a JSON file, and bad files are named."""

from __future__ import annotations

from pathlib import Path

import pytest

from mission.store import DispatchEvent, DispatchState, InMemoryStore, JsonFileStore, Status, Step


def state() -> DispatchState:
    return DispatchState("paper20", "abc123", [Step.DONE, Step.AIRBORNE, Step.PENDING], Status.RUNNING)


@pytest.mark.parametrize("kind", ["memory", "file"])
def test_a_saved_state_and_its_events_come_back(kind: str, tmp_path: Path) -> None:
    """load() returns the last state saved; events are kept in order."""
    store = InMemoryStore() if kind == "memory" else JsonFileStore(tmp_path / "d.json")
    assert store.load() is None
    s = state()
    store.save(s)
    s.steps[2] = Step.UPLOADED  # changing the caller's object does not change what was saved
    loaded = store.load()
    assert loaded is not None and loaded.steps == [Step.DONE, Step.AIRBORNE, Step.PENDING]
    assert loaded.current == 1
    store.append_event(DispatchEvent("uploaded", 2, {"attempts": 1}))
    store.append_event(DispatchEvent("airborne", 2))
    events = store.events if isinstance(store, InMemoryStore) else store.events()
    assert [(e.kind, e.sortie) for e in events] == [("uploaded", 2), ("airborne", 2)]
    assert events[0].detail == {"attempts": 1}


def test_a_file_store_survives_a_new_process_object(tmp_path: Path) -> None:
    """A second JsonFileStore on the same path (a restart) sees the first one's state."""
    JsonFileStore(tmp_path / "d.json").save(state())
    loaded = JsonFileStore(tmp_path / "d.json").load()
    assert loaded is not None and loaded.to_dict() == state().to_dict()


def test_a_corrupt_file_is_named(tmp_path: Path) -> None:
    """A state file that is not JSON is an error naming the file."""
    path = tmp_path / "d.json"
    path.write_text("{not json", encoding="utf-8")
    with pytest.raises(ValueError, match=r"d\.json: not a dispatch state file"):
        JsonFileStore(path).load()


def test_current_is_none_when_all_are_done() -> None:
    """A dispatch whose sorties are all done has no current sortie."""
    assert DispatchState("p", "f", [Step.DONE, Step.DONE]).current is None
