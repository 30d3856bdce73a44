"""Live feeds of dispatches for the event streams: one poller per dispatch, however many streams watch
it. The poller reads the dispatch and its new events in a short session every `poll_s` (no connection
is held in between) and wakes every stream of that dispatch; a hundred dashboards on one flight cost
one read per poll, not a hundred."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from typing import Any

from anyio import to_thread

from app.models.status import DISPATCH_FINAL

Read = Callable[[int, int], tuple[dict[str, Any], list[dict[str, Any]]]]
"""(dispatch id, after event id) -> the dispatch as the API shows it, its events after that id."""


@dataclass
class Feed:
    """What the poller has read of one dispatch: every event from the first, the latest dispatch, and
    a version that moves on each read; `error` once the poller stopped on one."""

    events: list[dict[str, Any]] = field(default_factory=list)
    dispatch: dict[str, Any] | None = None
    version: int = 0
    error: Exception | None = None
    changed: asyncio.Condition = field(default_factory=asyncio.Condition)
    watchers: int = 0
    task: asyncio.Task[None] | None = None

    async def moved(self, version: int, timeout_s: float) -> bool:
        """Whether the feed moves past `version` within `timeout_s`."""
        async with self.changed:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.changed.wait_for(lambda: self.version != version), timeout_s)
        return self.version != version

    @property
    def ended(self) -> bool:
        finished = self.dispatch is not None and self.dispatch["status"] in DISPATCH_FINAL
        return finished or self.error is not None


class Feeds:
    """The feeds of the dispatches being watched, on the event loop of the streams."""

    def __init__(self, read: Read, poll_s: float):
        self.read, self.poll_s = read, poll_s
        self._feeds: dict[int, Feed] = {}

    @contextlib.asynccontextmanager
    async def watch(self, dispatch_id: int) -> AsyncIterator[Feed]:
        """The dispatch's feed while the caller watches it; its poller stops with the last watcher."""
        feed = self._feeds.get(dispatch_id)
        if feed is None:
            feed = self._feeds[dispatch_id] = Feed()
            feed.task = asyncio.create_task(self._poll(dispatch_id, feed))
        feed.watchers += 1
        try:
            yield feed
        finally:
            feed.watchers -= 1
            if feed.watchers == 0:
                if self._feeds.get(dispatch_id) is feed:
                    del self._feeds[dispatch_id]
                if feed.task is not None:
                    feed.task.cancel()

    async def _poll(self, dispatch_id: int, feed: Feed) -> None:
        last = 0
        while True:
            try:
                dispatch, new = await to_thread.run_sync(self.read, dispatch_id, last)
            except Exception as exc:  # the dispatch went away, the database did: the streams end
                feed.error = exc
            else:
                if new:
                    last = new[-1]["id"]
                    feed.events.extend(new)
                feed.dispatch = dispatch
            async with feed.changed:
                feed.version += 1
                feed.changed.notify_all()
            if feed.ended:
                if self._feeds.get(dispatch_id) is feed:
                    del self._feeds[dispatch_id]  # a new watcher starts a fresh feed
                return
            await asyncio.sleep(self.poll_s)
