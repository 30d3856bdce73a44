"""What the mission side does under injected faults, on the mock autopilot over real UDP.

    .venv/bin/python bench/faults.py [--uploads 10] [--links 5] [--speedup 100] [--cases 1 2 3]

Prints three markdown tables for paper20 (placed at Linares B1, flown along the paper's alpha = 1 route):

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

Every mock listens on a port of its own choosing (udpin://127.0.0.1:0).
"""

from __future__ import annotations

import argparse
import asyncio
import time
from collections import Counter
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from mission.build import build_plan
from mission.dispatch import Dispatcher, SimulatedHangar
from mission.geodesy import distance_m
from mission.items import RawItem, same_mission
from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.plan import MissionPlan
from mission.store import DispatchEvent, DispatchState, InMemoryStore
from mission.vehicle import Vehicle, VehicleError
from planner import read_instance
from tests.mission.conftest import LINARES_B1, PAPER20, paper_plan_at, start_mock, url_of

LOSSES = (0.0, 0.2, 0.35)
CUTS_S = (5.0, 30.0, 120.0)
BATTERY_FACTORS = (1.1, 1.5, 2.0)
CUT_AFTER_S = 300.0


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uploads", type=int, default=10, help="uploads per loss level")
    ap.add_argument("--links", type=int, default=5, help="links uploading side by side per loss level")
    ap.add_argument("--speedup", type=float, default=100.0, help="the mock's speed-up for the dispatches")
    ap.add_argument("--cases", type=int, nargs="+", default=[1, 2, 3], choices=[1, 2, 3])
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
    print(f"\ntotal wall {time.monotonic() - began:.0f} s")


if __name__ == "__main__":
    main()
