"""`towerpatrol mock-autopilot`, `towerpatrol export-mission` and `towerpatrol fly`: the MAVLink side."""

from __future__ import annotations

import asyncio
import json
import logging
from pathlib import Path
from typing import Annotated, cast

import typer

from app.cli.exits import fail, verdict
from app.cli.plan import InstanceArg, load
from mission.build import build_plan
from mission.checks import Limits, MissionCheckError, check_missions
from mission.dispatch import Dispatcher, SimulatedHangar
from mission.export import FORMATS, Format, write_exports
from mission.mock.faults import Faults
from mission.mock.fleet import Home, MockFleet
from mission.mock.params import PX4_FLOATS
from mission.plan import DEFAULT_TOWER_HEIGHT_M, MissionPlan, UavProfile, from_evaluation, place_instance
from mission.store import JsonFileStore, Status
from planner import RouteError, evaluate, parse_route

RouteArg = Annotated[str, typer.Argument(help="node ids: 'I → 4 → 12 …', 'I,4,12,…' or a JSON file")]
OriginOpt = Annotated[
    str | None, typer.Option("--origin", help="LAT,LON where a local instance's (0, 0) is placed")
]
TowerHeightOpt = Annotated[float, typer.Option("--tower-height-m", help="height of every tower")]
GroundOpt = Annotated[float, typer.Option("--ground-elevation-m", help="flat ground elevation AMSL")]


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise fail(f"{what} must be {n} comma-separated numbers, got {text!r}")
    return values


def mission_plan(
    instance: Path, route: str, origin: str | None, tower_height_m: float, ground_m: float
) -> MissionPlan:
    """The `MissionPlan` of a route on an instance file (a local instance placed at `origin`)."""
    inst = load(instance)
    if inst.crs == "local":
        if origin is None:
            raise fail(f"{instance} is in local metres: give --origin LAT,LON to place it on the map")
        lat, lon = _floats(origin, 2, "--origin")
        try:
            inst = place_instance(inst, (lat, lon))
        except ValueError as exc:
            raise fail(str(exc)) from None
    text = Path(route).read_text(encoding="utf-8") if Path(route).is_file() else route
    try:
        nodes = json.loads(text) if text.lstrip().startswith("[") and '"' in text else parse_route(text)
        ev = evaluate(inst, parse_route(nodes))
        return from_evaluation(inst, ev, tower_height_m=tower_height_m, ground_elevation_m=ground_m)
    except (RouteError, ValueError) as exc:
        raise fail(str(exc)) from None


def export_cmd(
    instance: InstanceArg,
    route: RouteArg,
    out: Annotated[Path, typer.Option("--out", help="directory to write into")] = Path("."),
    fmt: Annotated[
        str, typer.Option("--format", help="plan (QGroundControl), wpl (WPL 110) or geojson")
    ] = "plan",
    origin: OriginOpt = None,
    tower_height_m: TowerHeightOpt = DEFAULT_TOWER_HEIGHT_M,
    ground_elevation_m: GroundOpt = 0.0,
) -> None:
    """Write the missions of a route: one .plan or .waypoints file per sortie, or one .geojson."""
    if fmt not in FORMATS:
        raise fail(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    plan = mission_plan(instance, route, origin, tower_height_m, ground_elevation_m)
    missions = build_plan(plan)
    try:
        check_missions(missions, plan)
    except MissionCheckError as exc:
        raise fail(str(exc)) from None
    for path in write_exports(plan, missions, out, cast(Format, fmt)):
        typer.echo(str(path))


def fly_cmd(
    instance: InstanceArg,
    route: RouteArg,
    vehicle: Annotated[
        str, typer.Option("--vehicle", help="MAVSDK connection URL, e.g. udpout://127.0.0.1:14580")
    ],
    state: Annotated[Path, typer.Option("--state", help="dispatch state file; resumed if present")] = Path(
        "dispatch-state.json"
    ),
    origin: OriginOpt = None,
    tower_height_m: TowerHeightOpt = DEFAULT_TOWER_HEIGHT_M,
    ground_elevation_m: GroundOpt = 0.0,
    swap_s: Annotated[float, typer.Option("--swap-s", help="simulated hangar battery swap time")] = 5.0,
    flight_timeout_s: Annotated[float | None, typer.Option("--flight-timeout-s", help="per sortie")] = None,
) -> None:
    """Fly a route on a vehicle, sortie after sortie, without the service (resumes from --state)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    logging.getLogger("mavsdk").setLevel(logging.WARNING)
    plan = mission_plan(instance, route, origin, tower_height_m, ground_elevation_m)
    try:
        dispatcher = Dispatcher(
            plan,
            vehicle,
            JsonFileStore(state),
            SimulatedHangar(swap_s),
            limits=Limits(),
            flight_timeout_s=flight_timeout_s,
        )
        result = asyncio.run(dispatcher.run())
    except ValueError as exc:
        raise fail(str(exc)) from None
    typer.echo(f"dispatch {result.status}: sorties " + ", ".join(str(s) for s in result.steps))
    if result.error:
        typer.echo(f"error: {result.error}", err=True)
    raise verdict(result.status == Status.DONE)


def _endpoints(listen: str | None, home: str | None, vehicles: list[str]) -> list[tuple[str, Home]]:
    """(URL, home) of each vehicle: one from --listen and --home, or one per --vehicle URL,LAT,LON,ALT."""
    if vehicles:
        if listen is not None or home is not None:
            raise fail("give either --listen and --home (one vehicle) or --vehicle (one or more), not both")
        out = []
        for text in vehicles:
            url, _, where = text.partition(",")
            lat, lon, alt = _floats(where, 3, f"--vehicle {text!r}: after the URL, LAT,LON,ALT")
            out.append((url, (lat, lon, alt)))
        return out
    if listen is None or home is None:
        raise fail("give --listen URL and --home LAT,LON,ALT, or --vehicle URL,LAT,LON,ALT per vehicle")
    lat, lon, alt = _floats(home, 3, "--home")
    return [(listen, (lat, lon, alt))]


def mock_cmd(
    listen: Annotated[
        str | None,
        typer.Option("--listen", help="udpin://HOST:PORT (bind; GCS uses udpout://) or udpout://HOST:PORT"),
    ] = None,
    home: Annotated[
        str | None, typer.Option("--home", help="LAT,LON,ALT (AMSL) where the vehicle stands")
    ] = None,
    vehicle: Annotated[
        list[str] | None,
        typer.Option(
            "--vehicle",
            help="URL,LAT,LON,ALT: one vehicle of several (repeat it); vehicle k has MAVLink system id k",
        ),
    ] = None,
    speedup: Annotated[
        float, typer.Option("--speedup", help="flight simulated this many times faster")
    ] = 1.0,
    cruise_speed_mps: Annotated[
        float,
        typer.Option("--cruise-speed-mps", help="the vehicle's MPC_XY_CRUISE (MPC_XY_VEL_MAX raised to it)"),
    ] = 20.0,
    climb_mps: Annotated[
        float, typer.Option("--climb-mps", help="the vehicle's MPC_Z_V_AUTO_UP (and MPC_Z_VEL_MAX_UP)")
    ] = PX4_FLOATS["MPC_Z_V_AUTO_UP"],
    descent_mps: Annotated[
        float, typer.Option("--descent-mps", help="the vehicle's MPC_Z_V_AUTO_DN (and MPC_Z_VEL_MAX_DN)")
    ] = PX4_FLOATS["MPC_Z_V_AUTO_DN"],
    endurance_s: Annotated[
        float, typer.Option("--endurance-s", help="flight time of a full battery")
    ] = 2280.0,
    swap_s: Annotated[
        float, typer.Option("--swap-s", help="simulated s after disarming until a full pack")
    ] = 120.0,
    loss_in: Annotated[float, typer.Option("--loss-in", help="fraction of GCS->vehicle messages lost")] = 0.0,
    loss_out: Annotated[
        float, typer.Option("--loss-out", help="fraction of vehicle->GCS messages lost")
    ] = 0.0,
    delay_s: Annotated[float, typer.Option("--delay-s", help="added to vehicle->GCS messages")] = 0.0,
    refuse_item: Annotated[
        int | None, typer.Option("--refuse-item", help="mission seq answered DENIED")
    ] = None,
    refuse_starts: Annotated[
        int, typer.Option("--refuse-starts", help="the first N mission starts on the ground are refused")
    ] = 0,
    drop_link_at_item: Annotated[
        int | None, typer.Option("--drop-link-at-item", help="first upload: link dies after this seq")
    ] = None,
    drop_link_s: Annotated[float, typer.Option("--drop-link-s", help="how long the link stays dead")] = 10.0,
    cut_link_after_s: Annotated[
        float | None,
        typer.Option("--cut-link-after-s", help="first flight: link dies this long after take-off"),
    ] = None,
    cut_link_s: Annotated[float, typer.Option("--cut-link-s", help="how long it stays dead (wall s)")] = 10.0,
    gps_loss_after_s: Annotated[
        float | None,
        typer.Option("--gps-loss-after-s", help="first flight: GNSS lost this long after take-off"),
    ] = None,
    gps_loss_s: Annotated[float, typer.Option("--gps-loss-s", help="how long it stays lost (wall s)")] = 10.0,
    battery_factor: Annotated[
        float, typer.Option("--battery-factor", help="battery drains N times faster")
    ] = 1.0,
    seed: Annotated[int, typer.Option("--seed", help="seed of the injected loss")] = 0,
) -> None:
    """Mock PX4 quadrotors (MAVLink) that fly uploaded missions, with optional fault injection: one
    vehicle (--listen, --home) or several in one process (--vehicle, repeated), each with the faults."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    endpoints = _endpoints(listen, home, vehicle or [])
    try:
        uav = UavProfile(cruise_speed_mps, endurance_s, 0.0)
        faults = Faults(
            loss_in=loss_in,
            loss_out=loss_out,
            delay_s=delay_s,
            refuse_item=refuse_item,
            refuse_starts=refuse_starts,
            drop_link_at_item=drop_link_at_item,
            drop_link_s=drop_link_s,
            cut_link_after_s=cut_link_after_s,
            cut_link_s=cut_link_s,
            gps_loss_after_s=gps_loss_after_s,
            gps_loss_s=gps_loss_s,
            battery_factor=battery_factor,
            seed=seed,
        )
        speeds = {
            "MPC_XY_CRUISE": cruise_speed_mps,
            "MPC_XY_VEL_MAX": max(PX4_FLOATS["MPC_XY_VEL_MAX"], cruise_speed_mps),
            "MPC_Z_V_AUTO_UP": climb_mps,
            "MPC_Z_VEL_MAX_UP": climb_mps,
            "MPC_Z_V_AUTO_DN": descent_mps,
            "MPC_Z_VEL_MAX_DN": descent_mps,
        }
        # the fault hooks only when a fault flag asks for one: a plain mock flies without them
        injected = faults if faults != Faults(seed=seed) else None
        fleet = MockFleet(endpoints, uav, speedup=speedup, swap_s=swap_s, faults=injected, params=speeds)
    except (ValueError, OSError) as exc:
        raise fail(str(exc)) from None
    for mock in fleet.vehicles:
        host, port = mock.address
        typer.echo(
            f"mock autopilot {mock.system_id} on {host}:{port} (PX4 quadrotor, speed-up {speedup:g})",
            err=True,
        )
    typer.echo("Ctrl-C stops the mock autopilot", err=True)
    try:
        fleet.run()
    except KeyboardInterrupt:
        pass
    finally:
        fleet.stop()


def register(cli: typer.Typer) -> None:
    cli.command("mock-autopilot")(mock_cmd)
    cli.command("export-mission")(export_cmd)
    cli.command("fly")(fly_cmd)
