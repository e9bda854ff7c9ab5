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

# The exception class typer's own error handling catches (typer vendors its click; take it from there).
_ClickException = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")


class UserError(_ClickException):
    """A user error shown as one message (in the CLI's error box), exit code 2 like a usage error."""

    exit_code = 2


def user_error(err: BaseException) -> UserError | None:
    """The one-line message of a user error raised under a command, or None for anything else.

    User errors are ValueError (bad values, refused files and folders, configuration mismatches) and
    OSError about a path (missing file or folder, existing file, permissions); an OSError without a
    file name is not one. Set ``NETLFD_DEBUG=1`` to get tracebacks instead.
    """
    if os.environ.get("NETLFD_DEBUG"):
        return None
    if isinstance(err, OSError) and err.filename is not None:
        where = err.filename if err.filename2 is None else f"{err.filename} -> {err.filename2}"
        return UserError(f"{err.strerror or type(err).__name__}: {where}")
    if isinstance(err, ValueError):
        return UserError(str(err) or type(err).__name__)
    return None


class _Group(TyperGroup):
    """Top-level group: every command and sub-command runs inside its ``invoke``."""

    def invoke(self, ctx: typer.Context):
        try:
            return super().invoke(ctx)
        except (ValueError, OSError) as err:
            converted = user_error(err)
            if converted is None:
                raise
            raise converted from err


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
