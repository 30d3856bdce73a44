"""`towerpatrol run` (what `make run` calls): migrate the database, load the demo, start one mock autopilot
process with the demo vehicles (sim-1, sim-2, ...) each at its home hangar, and the service; print the
dashboard URL, a dispatcher key and the vehicles; Ctrl-C stops both processes."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from types import FrameType
from typing import Annotated

import typer

from app import db
from app.cli.demo import load_into
from app.cli.exits import ExitCode, fail
from app.services import access
from app.services.demo import SimVehicle, point_vehicle, vehicle_name
from app.settings import Settings

KEY_NAME = "towerpatrol run"
# Ready once the planner kernels are loaded: a second from numba's cache, 15-34 s when they compile.
STARTUP_TIMEOUT_S = 120.0


def free_port(kind: socket.SocketKind) -> int:
    """A port the system says is free on 127.0.0.1 now (TCP or UDP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _child(*args: str) -> subprocess.Popen[bytes]:
    """`towerpatrol ARGS` in its own session, so a terminal's Ctrl-C reaches it once, through us."""
    return subprocess.Popen([sys.executable, "-m", "app.cli", *args], start_new_session=True)


def _free_udp_ports(n: int) -> list[int]:
    """`n` distinct UDP ports free on 127.0.0.1 now (held together while chosen, so none repeats)."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [int(s.getsockname()[1]) for s in socks]
    finally:
        for s in socks:
            s.close()


Children = dict[str, subprocess.Popen[bytes]]


def _dead(children: Children) -> str | None:
    """What the first child that ended was and how it ended, or None while all run."""
    for name, child in children.items():
        if child.poll() is not None:
            return f"`towerpatrol {name}` exited with status {child.returncode}"
    return None


def _stop(children: Children, timeout_s: float = 20.0) -> None:
    """SIGINT each child, wait for it, and kill what has not ended by the deadline."""
    for child in children.values():
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout_s
    for child in children.values():
        try:
            child.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def _wait_ready(url: str, children: Children) -> None:
    """Until `/health/ready` answers 200: the service is up and its planner kernels are loaded."""
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < deadline:
        dead = _dead(children)
        if dead:
            raise RuntimeError(dead)
        try:
            with urllib.request.urlopen(f"{url}health/ready", timeout=2) as response:
                if response.status == 200:
                    return
        except (urllib.error.URLError, OSError):
            pass
        time.sleep(0.2)
    raise RuntimeError(f"the service was not ready at {url}health/ready within {STARTUP_TIMEOUT_S:g} s")


def _prepare(url: str, vehicle_urls: list[str]) -> tuple[list[SimVehicle], str]:
    """Migrate, load the demo, point sim-1, sim-2, ... at their mock endpoints, and make a dispatcher key."""
    db.upgrade(url)
    report = load_into(url, vehicle_urls)
    for name in report.created:
        typer.echo(f"loaded demo data: {name}", err=True)
    engine = db.make_engine(url)
    try:
        with db.session_factory(engine).begin() as session:
            sims = [point_vehicle(session, u, vehicle_name(k)) for k, u in enumerate(vehicle_urls, start=1)]
            _, secret = access.create_key(session, KEY_NAME, "dispatcher")
    finally:
        engine.dispose()
    return sims, secret


def _mock_args(sims: list[SimVehicle], ports: list[int], speedup: float) -> list[str]:
    """`towerpatrol mock-autopilot` with one --vehicle per demo vehicle (system id k for sim-k), flying as
    sim-1's UAV profile says (the demo's vehicles share one)."""
    args = ["mock-autopilot"]
    for sim, port in zip(sims, ports, strict=True):
        lat, lon, alt = sim.home
        args += ["--vehicle", f"udpin://127.0.0.1:{port},{lat},{lon},{alt}"]
    first = sims[0]
    return [
        *args,
        "--speedup",
        f"{speedup:g}",
        "--cruise-speed-mps",
        f"{first.cruise_speed_mps:g}",
        "--climb-mps",
        f"{first.climb_mps:g}",
        "--descent-mps",
        f"{first.descent_mps:g}",
        "--endurance-s",
        f"{first.endurance_s:g}",
    ]


def _raise_interrupt(_signum: int, _frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def run(
    host: Annotated[str, typer.Option(help="address the service listens on", envvar="TOWERPATROL_HOST")] = (
        "127.0.0.1"
    ),
    port: Annotated[
        int, typer.Option(help="service port (0: a free one)", min=0, max=65535, envvar="TOWERPATROL_PORT")
    ] = 8000,
    speedup: Annotated[
        float,
        typer.Option(
            help="the mock vehicles fly this many times faster than life", envvar="TOWERPATROL_SPEEDUP"
        ),
    ] = 60.0,
    vehicles: Annotated[
        int, typer.Option(help="demo vehicles sim-1 ... sim-N, all in one mock autopilot", min=1, max=11)
    ] = 3,
) -> None:
    """Bring up the demo: database migrated, demo data, the mock vehicles (sim-1 at paper20's hangar I,
    sim-2 and sim-3 in two hangars of the real line, ...), the service."""
    url = Settings().database_url
    if port == 0:
        port = free_port(socket.SOCK_STREAM)
    mock_ports = _free_udp_ports(vehicles)
    try:
        sims, secret = _prepare(url, [f"udpout://127.0.0.1:{p}" for p in mock_ports])
    except (RuntimeError, ValueError) as exc:
        raise fail(str(exc)) from None
    # Handlers, not SIG_IGN (which a shell's background job inherits), so that the children start with
    # the default dispositions and a SIGINT forwarded to them stops them.
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
    children = {
        "mock-autopilot": _child(*_mock_args(sims, mock_ports, speedup)),
        "serve": _child("serve", "--host", host, "--port", str(port)),
    }
    base = f"http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{port}/"
    try:
        _wait_ready(base, children)
        typer.echo(f"dashboard: {base}")
        typer.echo(f"dispatcher key: {secret}")
        for k, (sim, mock_port) in enumerate(zip(sims, mock_ports, strict=True), start=1):
            typer.echo(
                f"vehicle {sim.name}: mock autopilot system {k} on udp 127.0.0.1:{mock_port}, at "
                f"{sim.hangar}, {speedup:g}x faster than life"
            )
        typer.echo("Ctrl-C stops the service and the mock vehicles.", err=True)
        sys.stdout.flush()
        while (dead := _dead(children)) is None:
            time.sleep(0.5)
        raise RuntimeError(dead)
    except RuntimeError as exc:
        raise fail(str(exc), ExitCode.INTERNAL) from None
    except KeyboardInterrupt:
        typer.echo("stopping", err=True)
    finally:
        _stop(children)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def register(cli: typer.Typer) -> None:
    cli.command("run")(run)
