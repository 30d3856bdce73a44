"""The kernels' contract with the service: they release the GIL, and a long local search stops at its
deadline instead of running on past the plan's time limit."""

from __future__ import annotations

import time

import numpy as np

from bench.instances import build
from planner import Weights, parse_instance
from planner.kernel import KernelData, clock_s
from planner.local_search import local_search, tower_neighbours
from planner.split import split
from planner.warmup import kernels


def test_every_kernel_releases_the_gil() -> None:
    """Every numba kernel of the planner is nogil (planning in a thread never stalls the API's threads),
    except the clock reader, which calls back into Python by design."""
    held = sorted(k.py_func.__qualname__ for k in kernels() if not k.targetoptions.get("nogil"))
    assert held == [clock_s.py_func.__qualname__]


def test_local_search_stops_at_its_deadline() -> None:
    """With a deadline already past, the local search of a 2000-tower line returns after its first
    clock check (at most `CLOCK_EVERY` towers visited), where a free one evaluates many more moves."""
    inst = parse_instance(build("corridor2000"))
    data = KernelData.of(inst, Weights())
    order = np.arange(inst.num_towers, dtype=np.int64).reshape(-1, 10)[:, ::-1].ravel()  # blocks reversed
    route = split(data, order)
    assert route.feasible
    nb = tower_neighbours(data, 8)
    args = (data, order, route.starts, route.hangars, nb)
    _, _, stopped = local_search(*args, np.random.default_rng(0), deadline=time.perf_counter() - 1.0)
    _, _, free = local_search(*args, np.random.default_rng(0), max_passes=1)
    assert 0 < stopped < free / 10
