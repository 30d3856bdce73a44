"""The exit statuses every `towerpatrol` command uses, defined once (the README's CLI section and
`towerpatrol --help` print `HELP`), and `fail`, the one way a command reports an error."""

from __future__ import annotations

from enum import IntEnum

import typer


class ExitCode(IntEnum):
    """What a command's exit status means, the same for every command."""

    OK = 0
    NEGATIVE = 1
    INVALID = 2
    INTERNAL = 3
    INTERRUPTED = 130


_MEANING = {
    ExitCode.OK: "success (plan, evaluate: the route is feasible)",
    ExitCode.NEGATIVE: "a negative verdict (plan, evaluate, compare: no feasible route, proven or not found; "
    "site-hangars: no layout serves every tower; fly: the dispatch did not finish)",
    ExitCode.INVALID: "bad input, or a usage error",
    ExitCode.INTERNAL: "internal error: a crash, told in one line on stderr (the traceback with --debug), "
    "or for run a service or mock vehicle that stopped",
    ExitCode.INTERRUPTED: "interrupted (Ctrl-C)",
}

HELP = "Exit statuses, the same for every command:\n\n" + "\n\n".join(
    f"{code.value} {meaning}" for code, meaning in _MEANING.items()
)


def fail(message: str, code: ExitCode = ExitCode.INVALID) -> typer.Exit:
    """Print `message` to stderr as one error and return the exit to raise (bad input by default)."""
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


def verdict(ok: bool) -> typer.Exit:
    """The exit of a command that ends in a verdict: OK when it is positive, NEGATIVE otherwise."""
    return typer.Exit(ExitCode.OK if ok else ExitCode.NEGATIVE)
