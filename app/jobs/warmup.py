"""The planner kernels loaded when the service starts, waited for in a background thread: liveness
(`/health`) answers at once, readiness (`/health/ready`) once plans no longer pay for compilation."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable

log = logging.getLogger(__name__)

WarmUp = Callable[[], float]


class KernelLoader:
    """Runs `warm_up` once started (the job queue loading `planner.warmup.ensure_compiled` in a planning
    process); None means there is nothing to load (a stand-in solver), so it is ready at once. A failed
    warm-up is logged and stays not ready."""

    def __init__(self) -> None:
        self._ready = threading.Event()
        self.error: str | None = None

    @property
    def ready(self) -> bool:
        return self._ready.is_set()

    def start(self, warm_up: WarmUp | None) -> None:
        if warm_up is None:
            self._ready.set()
        elif not self.ready:
            self.error = None
            thread = threading.Thread(target=self._run, args=(warm_up,), name="kernels", daemon=True)
            thread.start()

    def _run(self, warm_up: WarmUp) -> None:
        try:
            seconds = warm_up()
        except Exception as exc:
            log.exception("the planner kernels failed to load")
            self.error = f"{type(exc).__name__}: {exc}"
            return
        log.info("planner kernels ready (%.1f s)", seconds)
        self._ready.set()

    def not_ready_reason(self) -> str:
        if self.error is not None:
            return f"planner kernels failed to load: {self.error}"
        return "planner kernels are still loading"
