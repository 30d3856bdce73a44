"""Warm start: every planner kernel compiled (or loaded from numba's cache) before the first plan, so that
compilation, 15–34 s cold, is not spent inside a plan's time limit.

`ensure_compiled()` plans small built-in lines through the solvers below `planner.solve.solve` (which
calls it first, so it must not recurse): our HGS and every baseline of `BASELINES` (both decoders), for
both risk terms, on a line without departure limits (the plain split), one whose few hangars' limits
bind (the split that counts departures) and one with many limited hangars (the split's Lagrangian
fallback). The lines are parsed as a real run's instances are, so the kernels see the argument types of
real runs and none is compiled again.

The fleet planner (`planner.fleet.solve`) runs the same kernels on sub-problems of the line, whose arrays
keep the line's types, but it also calls the sortie pricing kernel from Python (every other solver only
calls it from inside kernels): so the warm-up plans the first line for two vehicles too, both risk terms.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
import threading
import time

import numpy as np
from numba.core.dispatcher import Dispatcher

import planner
from planner.baselines import BASELINES
from planner.generate import PAPER_UAV, corridor, hangars_along, line_instance, synthetic_risk
from planner.hgs import HGS
from planner.model import Instance
from planner.objective import Weights
from planner.schema import parse_instance
from planner.search import Monitor, Stop

WEIGHTS = (Weights(1.0, 0.5, "ratio"), Weights(1.0, 0.5, "latency"))

_lock = threading.RLock()
_started = False


def _line(name: str, towers: int, hangar_every: int, max_departures: int | None = None) -> Instance:
    """A synthetic line with a hangar beside every `hangar_every`-th tower, each allowed `max_departures`."""
    rng = np.random.default_rng(0)
    xy = corridor(towers, rng)
    data = line_instance(name, xy, hangars_along(xy, hangar_every), synthetic_risk(towers, rng), PAPER_UAV)
    for hangar in data["hangars"] if max_departures else []:
        hangar["max_departures"] = max_departures
    return parse_instance(data)


def _hubs(name: str, hubs: int) -> Instance:
    """Clusters 2 km apart of two towers 200 m either side of a hub hangar allowed one departure, with a
    spare, unlimited hangar 300 m off: one battery per tower, so the plain split departs twice from every
    hub, and more hubs are over-used than the exact split can count (its Lagrangian fallback runs)."""
    centres = np.arange(hubs) * 2000.0
    towers = np.column_stack([np.repeat(centres, 2) + np.tile([-200.0, 200.0], hubs), np.zeros(2 * hubs)])
    hangars = np.vstack(
        [np.column_stack([centres, np.zeros(hubs)]), np.column_stack([centres, np.full(hubs, 300.0)])]
    )
    data = line_instance(name, towers, hangars, np.linspace(0.2, 0.9, 2 * hubs), PAPER_UAV, inspect_s=1200.0)
    for hangar in data["hangars"][:hubs]:
        hangar["max_departures"] = 1
    return parse_instance(data)


def _warm() -> None:
    one_iteration = Stop(time_limit_s=None, max_iterations=1)  # HGS educates its whole first population
    lines = (
        (_line("warm-up: plain split", 12, 4), one_iteration),
        (_line("warm-up: departures counted", 10, 5, 2), one_iteration),
        (_hubs("warm-up: Lagrangian split", 13), Stop(time_limit_s=None, max_evaluations=1)),  # one order
    )
    lines[0][0].leg_s(0, 1)  # the evaluator calls the leg from Python; the kernels inline it
    for weights in WEIGHTS:
        for instance, stop in lines:
            for solver in (HGS(), *BASELINES.values()):
                solver(instance, weights, Monitor(stop), np.random.default_rng(0))
        # imported here: planner.fleet.solve imports this module for `ensure_compiled`
        from planner.fleet import Fleet, solve_fleet

        line = lines[0][0]
        solve_fleet(line, Fleet.uniform(line, (0, line.num_hangars - 1)), weights, one_iteration)


def ensure_compiled() -> float:
    """Compile or load every planner kernel, once per process: the seconds it took, 0.0 when it was done
    before or is under way in this thread (a solver called by the warm-up). Other threads calling it
    during a warm-up wait for its end."""
    global _started
    with _lock:
        if _started:
            return 0.0
        _started = True
        began = time.perf_counter()
        try:
            _warm()
        except BaseException:
            _started = False
            raise
        return time.perf_counter() - began


def kernels() -> list[Dispatcher]:
    """Every numba kernel of the planner package (all its modules imported), for reports and checks."""
    for info in pkgutil.walk_packages(planner.__path__, "planner."):
        importlib.import_module(info.name)
    found: dict[int, Dispatcher] = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("planner.") and module is not None:
            found.update((id(v), v) for v in vars(module).values() if isinstance(v, Dispatcher))
    return list(found.values())
