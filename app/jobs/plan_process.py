"""What a planning process runs: its own engine (made once, when the process starts) and one planning,
siting or training job at a time, so that planning never takes the API process's CPU or GIL.

A cancel reaches the job through the plan row (`cancel_requested`, read at each progress report); the
queue that started the process stops a job at shutdown by ending the process."""

from __future__ import annotations

import os
import threading
import time

from sqlalchemy.orm import Session, sessionmaker

from app.db import make_engine, session_factory
from app.jobs.planning import SolveFn, run_plan
from app.jobs.siting import run_siting
from app.jobs.training import run_training
from app.jobs.warmup import WarmUp

_sessions: sessionmaker[Session] | None = None


def start(database_url: str, owner_pid: int, niceness: int) -> None:
    """The process's initializer: a lower CPU priority (`niceness`, `os.nice`: while plans take every
    core, requests and flights are still served at once; with nothing else to run, a plan loses
    nothing), an engine that keeps no idle
    connection (a job writes progress about twice a second, and an outage must leave no stale connection
    behind), and a watch that ends this process once the process that made the pool (`owner_pid`) is
    gone, killed or not, so that no plan is planned on for a service that no longer exists."""
    global _sessions
    os.nice(niceness)
    _sessions = session_factory(make_engine(database_url, pooled=False))
    threading.Thread(target=_end_with, args=(owner_pid,), name="owner-watch", daemon=True).start()


def _end_with(owner_pid: int, every_s: float = 1.0) -> None:
    while True:
        time.sleep(every_s)
        try:
            os.kill(owner_pid, 0)
        except ProcessLookupError:
            os._exit(1)


def warm(warm_up: WarmUp) -> float:
    """Load the planner kernels in this process (from numba's cache, or compiled and cached); returns
    the seconds it took. Other processes load them from the cache at their first plan."""
    began = time.perf_counter()
    warm_up()
    return time.perf_counter() - began


def site(siting_id: int) -> str:
    """Run one siting run's job in this process; returns its status after it."""
    assert _sessions is not None, "the planning process was not started with `start`"
    return run_siting(_sessions, siting_id)


def train(training_id: int) -> str:
    """Run one training run's job in this process; returns its status after it."""
    assert _sessions is not None, "the planning process was not started with `start`"
    return run_training(_sessions, training_id)


def plan(plan_id: int, solve: SolveFn, progress_interval_s: float) -> str:
    """Run one plan's job in this process; returns the plan's status after it."""
    assert _sessions is not None, "the planning process was not started with `start`"
    return run_plan(_sessions, plan_id, threading.Event(), solve, progress_interval_s)
