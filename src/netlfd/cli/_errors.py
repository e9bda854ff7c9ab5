"""One-line errors for the commands on user data: ``error: ...`` on stderr and exit code 2."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import typer

__all__ = ["user_errors", "fail"]


def fail(message: str) -> None:
    """Print ``error: message`` (on one line) to stderr and exit with code 2 (bad input)."""
    typer.echo("error: " + " ".join(str(message).split()), err=True)
    raise typer.Exit(2)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn the errors bad input raises (ValueError, missing or unreadable files) into :func:`fail`."""
    try:
        yield
    except (ValueError, OSError, KeyError) as err:
        fail(str(err) if not isinstance(err, KeyError) else f"missing entry {err}")
