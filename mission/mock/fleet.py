"""Several mock vehicles in one process, as several PX4 SITL instances: each on its own UDP endpoint with
its own MAVLink system id (1, 2, ...), home, battery, flight and faults' state; one thread serves them all
at one speed-up."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Mapping, Sequence

from mission.mock.autopilot import MockAutopilot, serve
from mission.mock.faults import Faults
from mission.plan import UavProfile

Home = tuple[float, float, float]


class MockFleet:
    """Vehicle k (from 1) listens on `endpoints[k-1]`'s URL, stands at its home and has system id k;
    the faults apply to each vehicle on its own (its own flights counted, its own random losses)."""

    def __init__(
        self,
        endpoints: Sequence[tuple[str, Home]],
        uav: UavProfile,
        *,
        speedup: float = 1.0,
        swap_s: float = 120.0,
        faults: Faults | None = None,
        params: Mapping[str, float] | None = None,
    ):
        if not endpoints:
            raise ValueError("a fleet needs at least one vehicle")
        self.vehicles: list[MockAutopilot] = []
        try:
            for k, (listen, home) in enumerate(endpoints, start=1):
                own = None if faults is None else dataclasses.replace(faults, seed=faults.seed + k - 1)
                self.vehicles.append(
                    MockAutopilot(
                        listen,
                        home,
                        uav,
                        speedup=speedup,
                        swap_s=swap_s,
                        faults=own,
                        params=params,
                        system_id=k,
                    )
                )
        except (ValueError, OSError):
            self._close()
            raise
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> MockFleet:
        self._thread = threading.Thread(target=self.run, name="mock-fleet", daemon=True)
        self._thread.start()
        return self

    def run(self) -> None:
        """Serve every vehicle until `stop`."""
        serve(self.vehicles, self._stop)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self._close()

    def _close(self) -> None:
        for vehicle in self.vehicles:
            vehicle.link.close()

    def __enter__(self) -> MockFleet:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
