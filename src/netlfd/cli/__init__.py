"""The ``netlfd`` command line.

One module per command group; the CLI is the one layer that may import every package.
"""

from __future__ import annotations

from pathlib import Path

import typer

from netlfd.cli.data import data_app
from netlfd.cli.insertion import insertion
from netlfd.cli.letter import letter
from netlfd.cli.skill import inspect_cmd, learn_cmd, reproduce_cmd
from netlfd.cli.teleop import teleop_app

app = typer.Typer(no_args_is_help=True, add_completion=False, help="netlfd: learning in-contact skills")
study_app = typer.Typer(no_args_is_help=True, help="Run the papers' studies.")
app.add_typer(study_app, name="study")
app.add_typer(teleop_app, name="teleop")
app.add_typer(data_app, name="data")
app.command("learn")(learn_cmd)
app.command("reproduce")(reproduce_cmd)
app.command("inspect")(inspect_cmd)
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
