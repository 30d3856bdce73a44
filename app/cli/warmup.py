"""`towerpatrol warmup`: compile the planner's numba kernels into numba's cache ahead of the first plan
(`make` and the container image run it), so that neither a plan nor a service start pays for it."""

from __future__ import annotations

import os

import typer

from planner.warmup import ensure_compiled, kernels


def warmup() -> None:
    """Compile the planner kernels (or load them from numba's cache) and say how many and how long."""
    seconds = ensure_compiled()
    found = kernels()
    compiled = sum(sum(k.stats.cache_misses.values()) for k in found)
    loaded = sum(sum(k.stats.cache_hits.values()) for k in found)
    caches = [str(k.stats.cache_path) for k in found if k.stats.cache_path]
    typer.echo(
        f"planner kernels ready in {seconds:.1f} s: {compiled} compiled, {loaded} loaded from numba's cache"
        + (f" under {os.path.commonpath(caches)}" if caches else " (no kernel is cached)")
    )


def register(cli: typer.Typer) -> None:
    cli.command("warmup")(warmup)
