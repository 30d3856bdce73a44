"""What the mission side does under injected faults, on the mock autopilot over real UDP.

    .venv/bin/python bench/faults.py [--uploads 10] [--links 5] [--speedup 100] [--cases 1 2 3 4]
        [--outages 30 120] [--postgres URL]

Prints four markdown tables for paper20 (placed at Linares B1, flown along the paper's alpha = 1 route):

1. Uploads of sortie 1's mission at 0, 20 and 35 % message loss each way (`Vehicle.upload`, 3 attempts,
   as the dispatcher uploads; spread over `--links` links side by side): successes, false failures
   (reported failed although the vehicle holds the mission) and false successes (reported ok although
   it does not hold exactly this mission). The vehicle's stored mission is emptied before each upload,
   so "holds" always means this upload's doing.
2. Whole dispatches (5 sorties) with the link cut 300 simulated seconds into sortie 1 for 5, 30 and
   120 s of wall clock (`link_timeout_s` 3, `link_wait_s` 600): final status, the "link lost" /
   "link regained" events, missions uploaded against sorties, landings per sortie, towers inspected.
3. A battery draining 1.1, 1.5 and 2 times faster than the profile: status, the error's first words, the
   diversion to the nearest hangar, where the vehicle landed, towers skipped.
4. The service's dispatch runner (`InProcessDispatchRunner`, its `DbDispatchStore`) flying the demo plan
   (`towerpatrol demo load`: paper20 from hangar I, 6 sorties) with the database taken away 300 simulated
   seconds into sortie 1 for 30 and 120 s of wall clock (SQLite: its directory moved away; PostgreSQL,
   with `--postgres` naming a server where a scratch database may be made: connections refused and
   backends ended): final status, what the vehicle flew meanwhile, the events held and whether any was
   lost, written twice or out of order, and how long after the database returned they were written.

Every mock listens on a port of its own choosing (udpin://127.0.0.1:0).
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import tempfile
import time
import uuid
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from sqlalchemy import Engine, create_engine, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from app import db
from app.jobs.dispatching import InProcessDispatchRunner
from app.models import Dispatch, Hangar, Plan
from app.models import DispatchEvent as DbEvent
from app.models import Vehicle as DbVehicle
from app.services.demo import VEHICLE_NAME, load_demo, point_vehicle
from app.services.dispatch_store import DbDispatchStore
from mission.build import build_plan
from mission.dispatch import Dispatcher, SimulatedHangar
from mission.geodesy import distance_m
from mission.items import RawItem, same_mission
from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.mock.params import PX4_FLOATS
from mission.plan import MissionPlan, UavProfile
from mission.store import DispatchEvent, DispatchState, InMemoryStore, Step
from mission.vehicle import Vehicle, VehicleError
from planner import read_instance
from tests.mission.conftest import LINARES_B1, PAPER20, paper_plan_at, start_mock, url_of

LOSSES = (0.0, 0.2, 0.35)
CUTS_S = (5.0, 30.0, 120.0)
BATTERY_FACTORS = (1.1, 1.5, 2.0)
CUT_AFTER_S = 300.0
OUTAGES_S = (30.0, 120.0)
OUTAGE_AFTER_S = 300.0
ENDED = ("done", "failed", "aborted")


def paper_plan() -> MissionPlan:
    """paper20 at Linares B1, as the mission tests fly it."""
    return paper_plan_at(read_instance(PAPER20), LINARES_B1)


def home_of(plan: MissionPlan) -> tuple[float, float, float]:
    """The start hangar: where the mock stands at boot."""
    h = plan.sorties[0].from_hangar
    return h.lat_deg, h.lon_deg, h.elevation_m


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


# --- 1. uploads under message loss -----------------------------------------------------------------


@dataclass
class Upload:
    """One upload: what `Vehicle.upload` reported and what the vehicle then held."""

    ok: bool
    holds: bool
    attempts: int | None
    by_download: bool
    wall_s: float
    error: str | None


def clear_mission(mock: MockAutopilot) -> None:
    """Empty the vehicle's stored mission (on the mock's side, not over the link)."""

    def clear(m: MockAutopilot) -> None:
        m.store.items = []

    mock.locked(clear)


def stored(mock: MockAutopilot) -> list[RawItem]:
    """The mission the vehicle holds."""
    return mock.locked(lambda m: list(m.store.items))  # type: ignore[return-value]


async def upload_once(v: Vehicle, mock: MockAutopilot, items: list[RawItem]) -> Upload:
    """Empty the vehicle's mission, upload `items` with 3 attempts, and check what the vehicle holds."""
    clear_mission(mock)
    began = time.monotonic()
    try:
        report = await v.upload(items, attempts=3)
        ok, attempts, by_download, error = True, report.attempts, report.verified_by_download, None
    except VehicleError as exc:
        ok, attempts, by_download, error = False, None, False, str(exc)
    wall = time.monotonic() - began
    return Upload(ok, same_mission(stored(mock), items), attempts, by_download, wall, error)


async def uploads_on_link(plan: MissionPlan, loss: float, n: int, seed: int) -> list[Upload]:
    """`n` uploads of sortie 1's mission, one after the other, over one link losing `loss` of the
    messages each way (its own mock, `Faults.seed` = `seed`)."""
    items = build_plan(plan)[0].raw()
    mock = start_mock(home_of(plan), plan, Faults(loss_in=loss, loss_out=loss, seed=seed), speedup=100.0)
    try:
        async with await Vehicle.connect(url_of(mock), timeout_s=60.0) as v:
            return [await upload_once(v, mock, items) for _ in range(n)]
    finally:
        mock.stop()


async def uploads_at(plan: MissionPlan, loss: float, n: int, links: int, seed: int) -> list[Upload]:
    """`n` uploads spread over `links` links side by side (seeds `seed`, `seed` + 1, ...)."""
    asyncio.get_running_loop().set_default_executor(ThreadPoolExecutor(4 * links))  # MAVSDK blocks one
    shares = [n // links + (k < n % links) for k in range(links)]
    done = await asyncio.gather(
        *(uploads_on_link(plan, loss, m, seed + k) for k, m in enumerate(shares) if m)
    )
    return [u for runs in done for u in runs]


def upload_row(loss: float, runs: list[Upload], n_items: int) -> list[object]:
    """One line of the upload table."""
    ok = [r for r in runs if r.ok]
    walls = sorted(r.wall_s for r in runs)
    return [
        f"{loss:.0%}",
        n_items,
        len(runs),
        len(ok),
        len(runs) - len(ok),
        sum(not r.ok and r.holds for r in runs),
        sum(r.ok and not r.holds for r in runs),
        sum(r.by_download for r in ok),
        ", ".join(f"{a}x{c}" for a, c in sorted(Counter(r.attempts for r in ok).items())) or "-",
        f"{walls[len(walls) // 2]:.2f} / {walls[-1]:.2f}",
    ]


def case_uploads(plan: MissionPlan, n: int, links: int) -> str:
    """Table 1: uploads at each loss level."""
    n_items = len(build_plan(plan)[0].raw())
    rows, errors = [], []
    for k, loss in enumerate(LOSSES):
        runs = asyncio.run(uploads_at(plan, loss, n, links, seed=100 * (k + 1)))
        rows.append(upload_row(loss, runs, n_items))
        errors += [f"- {loss:.0%}: {r.error}" for r in runs if r.error]
    header = [
        "loss each way", "items", "uploads", "reported ok", "reported failed", "false failures",
        "false successes", "ok only by download", "attempts of the ok (n x count)", "median / max s",
    ]  # fmt: skip
    return table(header, rows) + ("\n\nFailures:\n" + "\n".join(errors) if errors else "")


# --- 2 and 3. whole dispatches --------------------------------------------------------------------


@dataclass
class Flown:
    """A dispatch on a mock: its end state, its events (with their wall time), the mock, the wall time."""

    state: DispatchState
    events: list[tuple[float, DispatchEvent]]
    mock: MockAutopilot
    wall_s: float


def fly(plan: MissionPlan, faults: Faults, speedup: float) -> Flown:
    """Dispatch `plan` on a fresh mock with `faults` (link_timeout_s 3, link_wait_s 600)."""
    mock = MockAutopilot(
        "udpin://127.0.0.1:0", home_of(plan), plan.uav, speedup=speedup, swap_s=120.0, faults=faults
    ).start()
    events: list[tuple[float, DispatchEvent]] = []
    began = time.monotonic()
    dispatcher = Dispatcher(
        plan,
        url_of(mock),
        InMemoryStore(),
        SimulatedHangar(0.2),
        link_timeout_s=3.0,
        link_wait_s=600.0,
        on_event=lambda e: events.append((time.monotonic() - began, e)),
    )
    try:
        state = asyncio.run(dispatcher.run())
    finally:
        mock.stop()
    return Flown(state, events, mock, time.monotonic() - began)


def kinds(f: Flown, kind: str) -> list[DispatchEvent]:
    """The events of `kind`, in order."""
    return [e for _, e in f.events if e.kind == kind]


def sortie_walls(f: Flown) -> str:
    """Wall seconds from each sortie's start to its landing, e.g. '14.2, 13.9'."""
    at: dict[tuple[str, int | None], float] = {}
    for t, e in f.events:
        at.setdefault((e.kind, e.sortie), t)
    spans = [
        at[("landed", k)] - at[("started", k)]
        for k in sorted({e.sortie for _, e in f.events if e.kind == "landed" and e.sortie})
        if ("started", k) in at
    ]
    return ", ".join(f"{s:.1f}" for s in spans) or "-"


def link_pair(f: Flown) -> str:
    """The "link lost" / "link regained" events: counts, order, and the outage the dispatcher measured."""
    order = [e for _, e in f.events if e.kind in ("link lost", "link regained")]
    lost, regained = kinds(f, "link lost"), kinds(f, "link regained")
    if not order:
        return "none"
    paired = [e.kind for e in order] == ["link lost", "link regained"] * (len(order) // 2)
    detail = ", ".join(f"sortie {e.sortie} after {e.detail.get('lost_s')} s" for e in regained)
    return f"{len(lost)} lost / {len(regained)} regained{' (paired)' if paired else ''}; {detail}"


def towers_once(plan: MissionPlan, f: Flown) -> str:
    """Whether every tower was inspected exactly once ('20 of 20 once'), else what is off."""
    seen = Counter(e.detail["tower"] for e in kinds(f, "tower inspected"))
    twice = sorted(t for t, c in seen.items() if c > 1)
    unwatched = sum(bool(e.detail.get("unwatched")) for e in kinds(f, "tower inspected"))
    text = f"{len(seen)} of {len(plan.towers)}" + (" once" if not twice else f", twice: {twice}")
    return text + f" ({unwatched} unwatched)"


def cut_row(plan: MissionPlan, cut_s: float, f: Flown) -> list[object]:
    """One line of the link-cut table."""
    landed = Counter(e.sortie for e in kinds(f, "landed"))
    per_sortie = ",".join(str(landed.get(k, 0)) for k in range(1, len(plan.sorties) + 1))
    return [
        f"{cut_s:g}",
        f.state.status,
        link_pair(f),
        f"{len(f.mock.log.missions)} / {len(plan.sorties)}",
        per_sortie,
        len(f.mock.log.landings),
        towers_once(plan, f),
        sortie_walls(f),
        f"{f.wall_s:.0f}",
        (f.state.error or "")[:120],
    ]


def case_cuts(plan: MissionPlan, speedup: float) -> str:
    """Table 2: the link cut in sortie 1 for each outage."""
    rows = []
    for cut_s in CUTS_S:
        f = fly(plan, Faults(cut_link_after_s=CUT_AFTER_S, cut_link_s=cut_s), speedup)
        rows.append(cut_row(plan, cut_s, f))
    header = [
        "cut s (wall)", "status", "link events", "missions uploaded / sorties", "'landed' per sortie",
        "mock landings", "towers inspected", "sortie wall s (start to landed)", "wall s", "error",
    ]  # fmt: skip
    return table(header, rows)


def battery_row(plan: MissionPlan, factor: float, f: Flown) -> list[object]:
    """One line of the battery table."""
    diverted = kinds(f, "diverted: landing at the nearest hangar")
    skipped = kinds(f, "towers skipped")
    where, distance = "-", "-"
    if diverted:
        hangar = next(h for h in plan.hangars if h.id == diverted[0].detail["hangar"])
        lat, lon, _ = f.mock.log.landings[-1]
        d = distance_m(lat, lon, hangar.lat_deg, hangar.lon_deg)
        where, distance = (
            f"sortie {diverted[0].sortie} to {hangar.id}",
            f"{d:.1f} ({'yes' if d < 10 else 'NO'})",
        )
    emergency = any("Emergency" in text for _, _, text in f.mock.log.statustexts)
    return [
        f"{factor:g}",
        f.state.status,
        " ".join((f.state.error or "-").split()[:12]) + " …",
        where,
        distance,
        len(skipped[0].detail["towers"]) if skipped else "-",
        f"{f.mock.log.min_battery_in_air:.0%}",
        "yes" if emergency else "no",
        f"{f.wall_s:.0f}",
    ]


def case_battery(plan: MissionPlan, speedup: float) -> str:
    """Table 3: a battery draining faster than the profile."""
    flown = [(x, fly(plan, Faults(battery_factor=x), speedup)) for x in BATTERY_FACTORS]
    rows = [battery_row(plan, x, f) for x, f in flown]
    header = [
        "battery factor", "status", "error (first words)", "diverted", "landed m from that hangar (<10)",
        "towers skipped", "lowest battery in air", "emergency text", "wall s",
    ]  # fmt: skip
    errors = "\n".join(f"- {x:g}: {f.state.error}" for x, f in flown)
    return table(header, rows) + "\n\nErrors:\n" + errors


# --- 4. a database outage in flight --------------------------------------------------------------


class SqliteAway:
    """An SQLite database whose directory is moved away (no connection can open the file) and back."""

    def __init__(self, root: Path):
        self.home, self.away = root / "db", root / "db-away"
        self.home.mkdir()
        self.url = f"sqlite:///{self.home / 'bench.db'}"
        self.name = "SQLite"

    def down(self, engine: Engine) -> None:
        self.home.rename(self.away)
        engine.dispose()  # an open connection would still read the moved file

    def up(self) -> None:
        self.away.rename(self.home)

    def close(self) -> None:
        pass


class PostgresAway:
    """A scratch database on the server at `admin_url` that refuses connections, its backends ended,
    and then accepts them again; dropped at `close`."""

    def __init__(self, admin_url: str):
        self.admin = create_engine(make_url(admin_url), isolation_level="AUTOCOMMIT")
        self.db = f"tp_bench_outage_{uuid.uuid4().hex[:12]}"
        with self.admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{self.db}"'))
        self.url = make_url(admin_url).set(database=self.db).render_as_string(hide_password=False)
        self.name = "PostgreSQL"

    def down(self, engine: Engine) -> None:
        with self.admin.connect() as conn:
            conn.execute(text(f'ALTER DATABASE "{self.db}" WITH ALLOW_CONNECTIONS false'))
            conn.execute(
                text("SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = :name"),
                {"name": self.db},
            )

    def up(self) -> None:
        with self.admin.connect() as conn:
            conn.execute(text(f'ALTER DATABASE "{self.db}" WITH ALLOW_CONNECTIONS true'))

    def close(self) -> None:
        self.up()
        with self.admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{self.db}" WITH (FORCE)'))
        self.admin.dispose()


class Keeping(InProcessDispatchRunner):
    """The service's dispatch runner, keeping each event its dispatchers emit (with its wall time) and
    the store they write through, to compare with what reaches the database."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self.emitted: list[tuple[float, DispatchEvent]] = []
        self.stores: list[DbDispatchStore] = []

    def _dispatcher(self, dispatch_id: int, store: DbDispatchStore) -> Dispatcher:
        dispatcher = super()._dispatcher(dispatch_id, store)
        dispatcher.on_event = lambda e: self.emitted.append((time.monotonic(), e))
        self.stores.append(store)
        return dispatcher


class Said(logging.Handler):
    """The store's log lines."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(record.getMessage())


@dataclass
class Outage:
    """One dispatch through one outage: its end, its events as emitted and as stored, the outage's wall
    times, the store's log, and when its store held nothing after the database returned."""

    database: str
    outage_s: float
    status: str
    steps: list[str]
    emitted: list[tuple[float, DispatchEvent]]
    stored: list[DispatchEvent]
    down_at: float
    up_at: float
    written_at: float | None
    mock: MockAutopilot
    wall_s: float
    said: list[str] = field(default_factory=list)


def _demo(sessions: sessionmaker[Session]) -> tuple[int, int]:
    """The demo plan from hangar I and the vehicle sim-1."""
    with sessions() as session:
        hangar = session.scalars(select(Hangar.id).where(Hangar.name == "I")).one()
        plan = session.scalars(
            select(Plan.id).where(Plan.start_hangar_id == hangar, Plan.status == "done").limit(1)
        ).one()
        vehicle = session.scalars(select(DbVehicle.id).where(DbVehicle.name == VEHICLE_NAME)).one()
    return plan, vehicle


def _demo_mock(sessions: sessionmaker[Session], speedup: float) -> MockAutopilot:
    """A mock of sim-1 in hangar I (its speeds and battery, as `towerpatrol run` starts it), sim-1
    pointed at it."""
    with sessions.begin() as session:
        sim = point_vehicle(session, "udpout://127.0.0.1:9")
    speeds = {
        "MPC_XY_CRUISE": sim.cruise_speed_mps,
        "MPC_XY_VEL_MAX": max(PX4_FLOATS["MPC_XY_VEL_MAX"], sim.cruise_speed_mps),
        "MPC_Z_V_AUTO_UP": sim.climb_mps,
        "MPC_Z_VEL_MAX_UP": sim.climb_mps,
        "MPC_Z_V_AUTO_DN": sim.descent_mps,
        "MPC_Z_VEL_MAX_DN": sim.descent_mps,
    }
    uav = UavProfile(sim.cruise_speed_mps, sim.endurance_s, 0.0)
    mock = MockAutopilot(
        "udpin://127.0.0.1:0", sim.home, uav, speedup=speedup, swap_s=120.0, params=speeds
    ).start()
    with sessions.begin() as session:
        point_vehicle(session, url_of(mock))
    return mock


def _until(what: Callable[[], bool], timeout_s: float, why: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not what():
        if time.monotonic() > deadline:
            raise TimeoutError(why)
        time.sleep(0.01)


def through_outage(away: SqliteAway | PostgresAway, outage_s: float, speedup: float) -> Outage:
    """Fly the demo plan with the runner; take the database away `OUTAGE_AFTER_S` simulated seconds
    into sortie 1 for `outage_s` of wall clock; wait for the dispatch to end in the database."""
    db.upgrade(away.url)
    engine = db.make_engine(away.url)
    sessions = db.session_factory(engine)
    load_demo(engine)
    plan_id, vehicle_id = _demo(sessions)
    mock = _demo_mock(sessions, speedup)
    said, store_log = Said(), logging.getLogger("app.services.dispatch_store")
    store_log.addHandler(said)
    store_log.setLevel(logging.INFO)
    runner = Keeping(sessions, "bench", 0.2, 15.0, 1.0, link_timeout_s=3.0, link_wait_s=600.0)
    began = time.monotonic()
    try:
        with sessions() as session:
            row = Dispatch(plan_id=plan_id, vehicle_id=vehicle_id, status="pending", replica="bench")
            session.add(row)
            session.commit()
            dispatch_id = row.id
        runner.start(dispatch_id)
        _until(lambda: mock.locked(lambda m: not m.flight.on_ground) is True, 120, "no take-off")
        time.sleep(OUTAGE_AFTER_S / speedup)
        down_at = time.monotonic()
        away.down(engine)
        time.sleep(max(0.0, down_at + outage_s - time.monotonic()))
        up_at = time.monotonic()
        away.up()
        store = runner.stores[-1]
        _until(lambda: not store.pending, 120, "the store never wrote what it held")
        written_at = time.monotonic()

        def ended() -> bool:
            with sessions() as session:
                return session.scalar(select(Dispatch.status).where(Dispatch.id == dispatch_id)) in ENDED

        _until(ended, 1800, "the dispatch did not end")
        wall = time.monotonic() - began
        with sessions() as session:
            row = session.get_one(Dispatch, dispatch_id)
            status, steps = row.status, list((row.state or {}).get("steps", []))
            stored = [
                DispatchEvent(e.kind, e.sortie, e.detail, e.time.isoformat())
                for e in session.scalars(
                    select(DbEvent).where(DbEvent.dispatch_id == dispatch_id).order_by(DbEvent.id)
                )
            ]
    finally:
        runner.shutdown()
        mock.stop()
        store_log.removeHandler(said)
        store_log.setLevel(logging.NOTSET)
        engine.dispose()
    return Outage(
        away.name, outage_s, status, steps, list(runner.emitted), stored, down_at, up_at, written_at,
        mock, wall, said.lines,
    )  # fmt: skip


def _key(e: DispatchEvent) -> tuple[str, int | None, datetime]:
    """What tells one event from another: its kind, sortie and time."""
    return e.kind, e.sortie, datetime.fromisoformat(e.at)


def outage_row(o: Outage) -> list[object]:
    """One line of the outage table."""
    emitted = [_key(e) for _, e in o.emitted]
    stored = [_key(e) for e in o.stored]
    lost = len(list((Counter(emitted) - Counter(stored)).elements()))
    twice = len(list((Counter(stored) - Counter(emitted)).elements()))
    in_order = [x for x in stored if x in set(emitted)] == emitted
    held = [e for t, e in o.emitted if o.down_at <= t < o.up_at]
    flown = Counter(e.kind for e in held)
    during = (
        f"{len(held)} events: sorties landed {[e.sortie for e in held if e.kind == 'landed'] or '-'}, "
        f"uploaded {[e.sortie for e in held if e.kind == 'uploaded'] or '-'}, "
        f"{flown['tower inspected']} towers inspected"
    )
    landed = Counter(e.sortie for e in o.stored if e.kind == "landed")
    per_sortie = ",".join(str(landed.get(k, 0)) for k in range(1, len(o.steps) + 1))
    resync = "-" if o.written_at is None else f"{o.written_at - o.up_at:.1f}"
    return [
        o.database,
        f"{o.outage_s:g}",
        o.status,
        ", ".join(sorted(set(o.steps))) if set(o.steps) != {str(Step.DONE)} else f"{len(o.steps)} done",
        during,
        f"{lost} / {twice} / {'yes' if in_order else 'NO'}",
        resync,
        per_sortie,
        f"{len(o.mock.log.missions)} / {len(o.steps)}",
        f"{o.wall_s:.0f}",
    ]


def case_outage(speedup: float, outages: Sequence[float], postgres: str | None) -> str:
    """Table 4: the database away in sortie 1 for each outage, on SQLite and (with a server) PostgreSQL."""
    rows, said = [], []
    kinds: list[str] = ["sqlite"] + (["postgres"] if postgres else [])
    for kind in kinds:
        for outage_s in outages:
            with tempfile.TemporaryDirectory(prefix="tp-outage-") as tmp:
                away = SqliteAway(Path(tmp)) if kind == "sqlite" else PostgresAway(postgres or "")
                try:
                    o = through_outage(away, outage_s, speedup)
                finally:
                    away.close()
            rows.append(outage_row(o))
            said += [f"- {o.database}, {o.outage_s:g} s: {line}" for line in o.said]
    header = [
        "database", "outage s (wall)", "status", "steps", "while the database was away",
        "events lost / twice / in order", "s to write them after it returned", "'landed' per sortie",
        "missions uploaded / sorties", "wall s",
    ]  # fmt: skip
    return table(header, rows) + "\n\nThe store's log:\n" + "\n".join(said)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uploads", type=int, default=10, help="uploads per loss level")
    ap.add_argument("--links", type=int, default=5, help="links uploading side by side per loss level")
    ap.add_argument("--speedup", type=float, default=100.0, help="the mock's speed-up for the dispatches")
    ap.add_argument("--cases", type=int, nargs="+", default=[1, 2, 3, 4], choices=[1, 2, 3, 4])
    ap.add_argument("--outages", type=float, nargs="+", default=list(OUTAGES_S), help="case 4: wall s")
    ap.add_argument("--postgres", help="case 4 on PostgreSQL too: a server URL where a database may be made")
    args = ap.parse_args()
    plan = paper_plan()
    began = time.monotonic()
    if 1 in args.cases:
        what = f"{args.uploads} per level over {args.links} links"
        print(f"## Uploads of sortie 1 under message loss ({what})\n")
        print(case_uploads(plan, args.uploads, args.links), flush=True)
    if 2 in args.cases:
        print(f"\n## Link cut {CUT_AFTER_S:g} s (simulated) into sortie 1, mock at {args.speedup:g}x\n")
        print(case_cuts(plan, args.speedup), flush=True)
    if 3 in args.cases:
        print(f"\n## Battery draining faster than planned, mock at {args.speedup:g}x\n")
        print(case_battery(plan, args.speedup), flush=True)
    if 4 in args.cases:
        what = f"{OUTAGE_AFTER_S:g} s (simulated) into sortie 1, mock at {args.speedup:g}x"
        print(f"\n## Database outage {what}\n")
        print(case_outage(args.speedup, args.outages, args.postgres), flush=True)
    print(f"\ntotal wall {time.monotonic() - began:.0f} s")


if __name__ == "__main__":
    main()
