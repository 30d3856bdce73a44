"""Demo data for `make run`: the paper's 20 towers placed on a real map, the real 499-tower
Santivañez–Palca line with its towers' ground elevations, sited hangars and SYNTHETIC risk, the paper's UAV
and simulated vehicles: sim-1 in the paper20 line's hangar I, sim-2 and sim-3 (and any further) in sited
hangars spread along the real line, so that two vehicles can fly it at once as a fleet.

Each dataset is written in one transaction through the ordinary service functions (they flush; the load
commits each dataset) and is skipped when it exists already, so loading twice changes nothing."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import Engine, select
from sqlalchemy.orm import Session, sessionmaker

from app.errors import Conflict, DomainError
from app.jobs.local import LocalJobQueue
from app.models import Hangar, Line, Plan, RiskAssessment, UavProfile, Vehicle
from app.models.status import PLAN_FINISHED, PlanStatus, VehicleState
from app.schemas.fleet import UavProfileCreate, VehicleCreate, VehicleUpdate
from app.schemas.line import LineCreate
from app.schemas.plan import PlanCreate
from app.schemas.risk import TrainRequest
from app.schemas.siting import SitingRequest
from app.services import fleet, lines, plans, risk, risk_records, siting, tower_import, vehicle_state
from mission.plan import place_instance
from planner import read_instance
from planner.geo import centroid, to_local, to_wgs84

REPO = Path(__file__).resolve().parents[2]
SHARED_ENV = "TOWERPATROL_SHARED_DIR"
OSM = "© OpenStreetMap contributors, ODbL"
PAPER20 = REPO / "planner" / "instances" / "paper20.json"
PAPER20_LINE = "paper20 (demo)"
REAL_LINE = "Santivañez–Palca 230 kV"
UAV_NAME = "paper UAV"
VEHICLE_NAME = "sim-1"
PAPER20_PLAN = "paper20 plan from hangar I"
PAPER_RISK_VERSION = "paper20 P_i (the paper's values, not a model)"
DEFAULT_VEHICLE_URL = "udpout://127.0.0.1:14600"
DEFAULT_VEHICLE_URLS = (DEFAULT_VEHICLE_URL, "udpout://127.0.0.1:14601", "udpout://127.0.0.1:14602")
"""Where sim-1, sim-2 and sim-3 are pointed until `towerpatrol run` points them at its mock."""
# k-means with 10 hangars serves every tower of the real line (bench/README.md, "Hangar siting").
REAL_LINE_HANGARS = 10
REAL_LINE_BATTERY_SETS = 60
# A sited hangar's elevation: inverse-distance weighting (1/d²) of its nearest towers' elevations.
HANGAR_IDW_TOWERS = 3


class DemoDataMissing(RuntimeError):
    """The shared data directory (real line geometry) cannot be found."""


def shared_dir() -> Path:
    """`$TOWERPATROL_SHARED_DIR`, else the first `shared/` with a `data/lines` beside the repository or
    one of its parents (CI puts shared/ beside the clone)."""
    env = os.environ.get(SHARED_ENV)
    candidates = [Path(env)] if env else [p / "shared" for p in REPO.parents]
    for path in candidates:
        if (path / "data" / "lines" / "santivanez_palca_230kv.csv").is_file():
            return path
    where = f"{SHARED_ENV}={env}" if env else f"a shared/ directory beside {REPO} (or set {SHARED_ENV})"
    raise DemoDataMissing(
        f"demo data not found: expected data/lines/santivanez_palca_230kv.csv and linares_stations.csv "
        f"under {where}"
    )


@dataclass
class DemoReport:
    """What a load did: the datasets created and those that existed already."""

    created: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)


def _first_station(shared: Path) -> tuple[float, float]:
    """Base station B1 of the Linares data set (MIT), where the paper's hangar I is put."""
    rows = (shared / "data" / "lines" / "linares_stations.csv").read_text(encoding="utf-8").splitlines()
    _name, lat, lon = rows[1].split(",")
    return float(lat), float(lon)


# The paper's UAV flown as a PX4 tuned for mountain lines (MPC_Z_V_AUTO_UP 5, MPC_Z_V_AUTO_DN 3): at PX4's
# defaults (3 and 1.5 m/s) the planner finds no flyable plan of the Santivañez–Palca line in 30 s, its
# towers at 1,300-4,700 m and the demo's ten hangars far apart in height.
DEMO_CLIMB_MPS, DEMO_DESCENT_MPS = 5.0, 3.0


def _paper_profile(session: Session) -> UavProfile:
    inst = read_instance(PAPER20)
    return fleet.create_profile(
        session,
        UavProfileCreate(
            name=UAV_NAME,
            cruise_speed_mps=inst.uav.cruise_speed_mps,
            endurance_s=inst.uav.endurance_s,
            reserve_fraction=inst.uav.reserve_fraction,
            inspect_s=float(inst.inspect_s[0]),
            climb_rate_mps=DEMO_CLIMB_MPS,
            descent_rate_mps=DEMO_DESCENT_MPS,
        ),
    )


def _paper20(session: Session, shared: Path) -> None:
    """The paper's 20 towers and hangars I–III, hangar I on Linares station B1; risk the paper's P_i."""
    inst = place_instance(read_instance(PAPER20), _first_station(shared), anchor="I")
    data = {
        "name": PAPER20_LINE,
        "source": "the paper's 20-tower example (local metres) placed with hangar I at Linares base "
        "station B1; risk: the paper's P_i, not observed",
        "attribution": "placement: grvc-robotics-lab/multiUAV_planner stations (MIT)",
    }
    line = lines.create_line(session, LineCreate.model_validate(data))
    assert inst.origin_lat_lon is not None
    latlon = to_wgs84(np.asarray(inst.xy, float), inst.origin_lat_lon)
    n = inst.num_towers
    csv = "number,lat,lon,inspect_s\n" + "".join(
        f"{tid},{latlon[i, 0]},{latlon[i, 1]},{inst.inspect_s[i]}\n" for i, tid in enumerate(inst.tower_ids)
    )
    lines.add_towers(session, line.id, tower_import.parse_towers(csv.encode(), "csv", line.id, 0))
    for j, hid in enumerate(inst.hangar_ids):
        lat, lon = latlon[n + j]
        sets = int(inst.max_departures[j])
        session.add(Hangar(name=hid, line_id=line.id, lat=float(lat), lon=float(lon), battery_sets=sets))
    towers = {t.number: t.id for t in lines.line_towers(session, line.id)}
    session.add_all(
        RiskAssessment(tower_id=towers[int(tid)], p_high=float(p), model_version=PAPER_RISK_VERSION)
        for tid, p in zip(inst.tower_ids, inst.risk, strict=True)
    )


def _synthetic_table(numbers: list[int]) -> bytes:
    """One SYNTHETIC decision record per tower (planner.risk.synthetic, the paper's abnormal share)."""
    from planner.risk.io import format_table
    from planner.risk.synthetic import PAPER_ABNORMAL, PAPER_RECORDS, synthetic_records

    n = len(numbers)
    rows = format_table(synthetic_records(n, round(n * PAPER_ABNORMAL / PAPER_RECORDS), seed=1)).splitlines()
    header = rows[0].split(",")
    out = ["tower," + ",".join(header[1:])]
    out += [
        f"{number}," + ",".join(row.split(",")[1:]) for number, row in zip(numbers, rows[1:], strict=True)
    ]
    return ("\n".join(out) + "\n").encode()


def _real_line_csv(shared: Path) -> bytes:
    """The line's towers (`seq,osm_node_id,lat,lon`) with each one's ground elevation joined on `seq`
    from `santivanez_palca_230kv_elevation.csv` (SRTM30_PLUS, coarse: see its README)."""
    folder = shared / "data" / "lines"
    path = folder / "santivanez_palca_230kv_elevation.csv"
    if not path.is_file():
        raise DemoDataMissing(f"demo data not found: {path} (the ground elevations of {REAL_LINE})")
    with path.open(encoding="utf-8", newline="") as f:
        elevation = {row["seq"]: row["ground_elevation_m"] for row in csv.DictReader(f)}
    with (folder / "santivanez_palca_230kv.csv").open(encoding="utf-8", newline="") as f:
        towers = list(csv.DictReader(f))
    missing = [t["seq"] for t in towers if not elevation.get(t["seq"])]
    if missing:
        raise DemoDataMissing(f"{path.name} has no elevation for tower(s) {', '.join(missing[:10])}")
    out = io.StringIO()
    writer = csv.DictWriter(
        out, ["seq", "osm_node_id", "lat", "lon", "ground_elevation_m"], lineterminator="\n"
    )
    writer.writeheader()
    writer.writerows({**t, "ground_elevation_m": elevation[t["seq"]]} for t in towers)
    return out.getvalue().encode()


def _interpolate_hangars(session: Session, line_id: int) -> None:
    """Give the line's hangars that have no elevation of their own one from the towers: the
    inverse-distance weighting (weights 1/d², d on a local plane) of the `HANGAR_IDW_TOWERS` nearest
    towers' ground elevations; a hangar on a tower takes that tower's. Marked "interpolated": a DEM import
    replaces it."""
    towers = lines.line_towers(session, line_id)
    hangars = session.scalars(select(Hangar).where(Hangar.line_id == line_id)).all()
    todo = [h for h in hangars if h.elevation_source is None]
    if not towers or not todo:
        return
    t_lat = np.array([t.lat for t in towers])
    t_lon = np.array([t.lon for t in towers])
    ground = np.array([t.ground_elevation_m for t in towers])
    origin = centroid(t_lat, t_lon)
    t_xy = to_local(t_lat, t_lon, origin)
    h_xy = to_local(np.array([h.lat for h in todo]), np.array([h.lon for h in todo]), origin)
    k = min(HANGAR_IDW_TOWERS, len(towers))
    for hangar, xy in zip(todo, h_xy, strict=True):
        d = np.hypot(*(t_xy - xy).T)
        near = np.argsort(d)[:k]
        if d[near[0]] < 1e-6:
            z = float(ground[near[0]])
        else:
            w = 1.0 / d[near] ** 2
            z = float(np.sum(w * ground[near]) / np.sum(w))
        hangar.elevation_m, hangar.elevation_source = round(z, 2), "interpolated"


def _real_line(session: Session, shared: Path) -> None:
    """The OSM line's 499 towers with their ground elevations (source "import"), SYNTHETIC risk records,
    a model trained on them and the towers assessed with it, and hangars sited by k-means at elevations
    interpolated from the towers."""
    data = {
        "name": REAL_LINE,
        "voltage_kv": 230,
        "source": "OpenStreetMap way 758630749 (Bolivia); ground elevations SRTM30_PLUS (coarse); "
        "risk records SYNTHETIC (planner/risk/synthetic.py)",
        "attribution": OSM,
    }
    line = lines.create_line(session, LineCreate.model_validate(data))
    towers = tower_import.parse_towers(_real_line_csv(shared), "csv", line.id, 0)
    lines.add_towers(session, line.id, towers)
    risk_records.import_records(session, line.id, _synthetic_table([t.number for t in towers]))
    model, _ = risk.train_model(session, TrainRequest(line_id=line.id))
    risk.assess_line(session, line.id, model.id)
    profile = session.scalars(select(UavProfile).where(UavProfile.name == UAV_NAME)).one()
    request = SitingRequest(
        uav_profile_id=profile.id,
        k=[REAL_LINE_HANGARS],
        fewest=False,
        time_limit_s=1.0,
        apply=True,
        battery_sets=REAL_LINE_BATTERY_SETS,
    )
    siting.site_line(session, line.id, request)
    _interpolate_hangars(session, line.id)


def vehicle_name(k: int) -> str:
    """The name of demo vehicle k (from 1): sim-1, sim-2, ..."""
    return f"sim-{k}"


def _real_line_home(session: Session, k: int, count: int) -> Hangar:
    """Home of demo vehicle k (from 2) of `count`: the real line's sited hangar nearest the tower at
    fraction (k - 1) / count of the line (its middle for two vehicles, a third and two thirds for three),
    not taken by a vehicle before it."""
    line_id = session.scalars(select(Line.id).where(Line.name == REAL_LINE)).one()
    towers = lines.line_towers(session, line_id)
    tower = towers[round((k - 1) / count * (len(towers) - 1))]
    taken = set(session.scalars(select(Vehicle.home_hangar_id).where(Vehicle.home_hangar_id.is_not(None))))
    free = [h for h in session.scalars(select(Hangar).where(Hangar.line_id == line_id)) if h.id not in taken]
    if not free:
        raise DomainError(f"every hangar of {REAL_LINE} is the home of a vehicle already")
    origin = (tower.lat, tower.lon)
    xy = to_local(np.array([h.lat for h in free]), np.array([h.lon for h in free]), origin)
    return free[int(np.argmin(np.hypot(*xy.T)))]


def _vehicle(session: Session, k: int, count: int, url: str) -> None:
    """Demo vehicle k of `count`, at home in the paper20 line's hangar I (sim-1) or in a hangar of the
    real line (`_real_line_home`)."""
    profile = session.scalars(select(UavProfile).where(UavProfile.name == UAV_NAME)).one()
    if k == 1:
        home = session.scalars(select(Hangar).where(Hangar.name == "I")).one()
    else:
        home = _real_line_home(session, k, count)
    fleet.create_vehicle(
        session,
        VehicleCreate(
            name=vehicle_name(k), connection_url=url, uav_profile_id=profile.id, home_hangar_id=home.id
        ),
    )


def _paper20_plan(bind: Engine) -> None:
    """A done plan of paper20 from hangar I, where sim-1 stands, so that it can be dispatched at once
    (a plan's default start is the hangar nearest the first tower, III here)."""
    sessions = sessionmaker(bind, expire_on_commit=False)
    database_url = bind.url.render_as_string(hide_password=False)
    queue = LocalJobQueue(sessions, database_url, "demo load", progress_interval_s=1.0)
    try:
        with sessions.begin() as session:
            line_id = session.scalars(select(Line.id).where(Line.name == PAPER20_LINE)).one()
            profile_id = session.scalars(select(UavProfile.id).where(UavProfile.name == UAV_NAME)).one()
            start_id = session.scalars(select(Hangar.id).where(Hangar.name == "I")).one()
            request = PlanCreate(
                line_id=line_id, uav_profile_id=profile_id, start_hangar_id=start_id, time_limit_s=2.0
            )
            plan_id = plans.create_plan(session, request, queue, "demo load").id
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            with sessions() as session:
                plan = session.get(Plan, plan_id)
                if plan is not None and plan.status in PLAN_FINISHED:
                    break
            time.sleep(0.1)
    finally:
        queue.shutdown()
    if plan is None or plan.status != PlanStatus.DONE:
        raise DomainError(f"the demo plan of {PAPER20_LINE} did not finish: {plan and plan.status_reason}")


def _paper20_plan_exists(session: Session) -> bool:
    start = select(Hangar.id).where(Hangar.name == "I").scalar_subquery()
    stmt = select(Plan.id).where(Plan.start_hangar_id == start, Plan.status == PlanStatus.DONE)
    return session.scalar(stmt.limit(1)) is not None


def load_demo(
    bind: Engine, shared: Path | None = None, vehicle_urls: Sequence[str] = DEFAULT_VEHICLE_URLS
) -> DemoReport:
    """Load every demo dataset that is not there yet, each in its own transaction; one vehicle per URL
    (sim-1, sim-2, ...), each pointed at its URL when created."""
    shared = shared or shared_dir()
    report = DemoReport()

    def named(model: type[Line] | type[UavProfile] | type[Vehicle], name: str) -> Callable[[Session], bool]:
        return lambda s: s.scalar(select(model.id).where(model.name == name)) is not None

    steps: list[tuple[str, Callable[[Session], bool], Callable[[Session], Any]]] = [
        (UAV_NAME, named(UavProfile, UAV_NAME), _paper_profile),
        (PAPER20_LINE, named(Line, PAPER20_LINE), lambda s: _paper20(s, shared)),
        (REAL_LINE, named(Line, REAL_LINE), lambda s: _real_line(s, shared)),
        *(
            (
                vehicle_name(k),
                named(Vehicle, vehicle_name(k)),
                partial(_vehicle, k=k, count=len(vehicle_urls), url=url),
            )
            for k, url in enumerate(vehicle_urls, start=1)
        ),
        (PAPER20_PLAN, _paper20_plan_exists, lambda _s: _paper20_plan(bind)),
    ]
    sessions = sessionmaker(bind, expire_on_commit=False)
    for name, exists, make in steps:
        with sessions() as session:
            if exists(session):
                report.skipped.append(name)
                continue
            try:
                make(session)
                session.commit()
            except DomainError as exc:
                session.rollback()
                raise DomainError(f"demo data '{name}' could not be loaded: {exc.detail}") from exc
            report.created.append(name)
    return report


@dataclass(frozen=True)
class SimVehicle:
    """Where the mock autopilot of a demo vehicle must stand and what it flies like."""

    name: str
    url: str
    hangar: str
    home: tuple[float, float, float]
    cruise_speed_mps: float
    endurance_s: float
    climb_mps: float
    descent_mps: float


def point_vehicle(session: Session, url: str, name: str = VEHICLE_NAME) -> SimVehicle:
    """Point demo vehicle `name` at `url` (where `towerpatrol run` starts its mock), say where it
    stands (its home hangar's position and pad altitude: the mock starts there) and store that: docked
    in its home hangar, wherever it landed before. A dispatch still active from the last run keeps the
    word on where the vehicle is (`vehicle_state.place` refuses it; its runner resumes it)."""
    vehicle = session.scalars(select(Vehicle).where(Vehicle.name == name)).one_or_none()
    if vehicle is None:
        raise DemoDataMissing(f"vehicle {name} does not exist: run `towerpatrol demo load`")
    fleet.update_vehicle(session, vehicle.id, VehicleUpdate(connection_url=url))
    profile = fleet.get_profile(session, vehicle.uav_profile_id)
    hangar = session.get(Hangar, vehicle.home_hangar_id) if vehicle.home_hangar_id else None
    if hangar is None:
        raise DemoDataMissing(f"vehicle {name} has no home hangar: give it one")
    with contextlib.suppress(Conflict):
        vehicle_state.place(session, vehicle, {"hangar_id": hangar.id, "state": VehicleState.DOCKED})
    home = (hangar.lat, hangar.lon, hangar.elevation_m)
    return SimVehicle(
        name,
        url,
        f"hangar {hangar.name}",
        home,
        profile.cruise_speed_mps,
        profile.endurance_s,
        profile.climb_rate_mps,
        profile.descent_rate_mps,
    )
