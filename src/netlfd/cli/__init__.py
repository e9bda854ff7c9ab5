"""The ``netlfd`` command line.

One module per command group; the CLI is the one layer that may import every package.
"""

from __future__ import annotations

import os
from pathlib import Path

import typer
from typer.core import TyperGroup

from netlfd.cli.insertion import insertion
from netlfd.cli.letter import letter
from netlfd.cli.teleop import teleop_app


def user_error(err: BaseException) -> str | None:
    """The one-line message of a user error raised under a command, or None for anything else.

    User errors are ValueError (bad values, refused files and folders, configuration mismatches) and
    OSError about a path (missing file or folder, existing file, permissions); an OSError without a
    file name is not one. Set ``NETLFD_DEBUG=1`` to get tracebacks instead.
    """
    if os.environ.get("NETLFD_DEBUG"):
        return None
    if isinstance(err, OSError) and err.filename is not None:
        where = err.filename if err.filename2 is None else f"{err.filename} -> {err.filename2}"
        return f"{err.strerror or type(err).__name__}: {where}"
    if isinstance(err, ValueError):
        return str(err) or type(err).__name__
    return None


class _Group(TyperGroup):
    """Top-level group: every command and sub-command runs inside its ``invoke``, so a user error raised
    anywhere below becomes one line on stderr and exit code 2 (as for a usage error)."""

    def invoke(self, ctx: typer.Context):
        try:
            return super().invoke(ctx)
        except (ValueError, OSError) as err:
            message = user_error(err)
            if message is None:
                raise
            # Plain text, not the error panel: the panel cuts long paths short with an ellipsis.
            typer.echo(f"Error: {message}", err=True)
            raise typer.Exit(code=2) from err


app = typer.Typer(
    cls=_Group, no_args_is_help=True, add_completion=False, help="netlfd: learning in-contact skills"
)
study_app = typer.Typer(no_args_is_help=True, help="Run the papers' studies.")
app.add_typer(study_app, name="study")
app.add_typer(teleop_app, name="teleop")
study_app.command("insertion")(insertion)
study_app.command("letter")(letter)


@app.command()
def run(
    out: Path = typer.Option(Path("results/lasa"), help="Folder for the summary and figure."),
    seed: int = typer.Option(0, help="Random seed."),
) -> None:
    """Run the main job on the embedded default data set and print where its results are."""
    from netlfd.studies.lasa import run_lasa

    summary = run_lasa(out=out, seed=seed)
    typer.echo(summary)
    typer.echo(f"results written to {out.resolve()}")


def main() -> None:  # pragma: no cover - console entry point
    app()
