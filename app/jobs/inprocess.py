"""`JobQueue` that runs planning jobs on a thread pool in the service process, off the event loop."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

from sqlalchemy.orm import Session, sessionmaker

from app.jobs.planning import SolveFn, planner_solve, recover_plans, run_plan


class StopSignal(threading.Event):
    """Set to stop a job; `reason` set means the service stopped it (the plan fails with that reason)."""

    reason: str | None = None


class InProcessJobQueue:
    def __init__(
        self,
        sessions: sessionmaker[Session],
        runner: str,
        workers: int = 1,
        solve: SolveFn = planner_solve,
        progress_interval_s: float = 0.5,
    ):
        self.sessions = sessions
        self.runner = runner
        self.solve = solve
        self.progress_interval_s = progress_interval_s
        self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="plan-job")
        self._stops: dict[int, StopSignal] = {}
        self._lock = threading.Lock()

    def submit(self, plan_id: int) -> None:
        stop = StopSignal()
        with self._lock:
            self._stops[plan_id] = stop
        future = self._pool.submit(
            run_plan, self.sessions, plan_id, stop, self.solve, self.progress_interval_s
        )
        future.add_done_callback(lambda _f: self._forget(plan_id))

    def _forget(self, plan_id: int) -> None:
        with self._lock:
            self._stops.pop(plan_id, None)

    def cancel(self, plan_id: int) -> None:
        with self._lock:
            stop = self._stops.get(plan_id)
        if stop is not None:
            stop.set()

    def recover_on_start(self) -> list[int]:
        with self.sessions() as session:
            queued = recover_plans(session, self.runner)
        for plan_id in queued:
            self.submit(plan_id)
        return queued

    def shutdown(self) -> None:
        with self._lock:
            stops = list(self._stops.values())
        for stop in stops:
            stop.reason = "interrupted: the service shut down while this job was running"
            stop.set()
        self._pool.shutdown(wait=True, cancel_futures=True)
