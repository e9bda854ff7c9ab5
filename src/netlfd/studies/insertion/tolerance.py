"""The tolerance each insertion task needs (beyond the paper): oHMM-PA's success against one swept world
value.

Demonstrations and models are recorded once per seed at the study's defaults (the same files and code as
``netlfd study insertion``); only the trial world changes from point to point, so a change in the rate is the
world's, not the teaching's. The grids are fixed before any run (:data:`GRIDS`):

``gear``
    the hold's torsional stiffness about the tool axis, in series with the wrist's 20 N m/rad: none (no give,
    the rigid pads of the default hold), 20, 10, 5, 2 and 1 N m/rad: what soft pads or a compliant wrist
    would give.
``screw``
    the cross recess and the bit scaled together about the screw axis by 0.5, 0.75, 1 (the standard's size),
    1.5 and 2.

Each point runs ``poses`` object poses per seed; the report gives the success rate with its Wilson interval
against the swept value and where the paper's 95 % falls.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

import numpy as np

from netlfd.studies.insertion.config import POSES_PER_SEED, InsertionStudyConfig
from netlfd.studies.insertion.report import wilson
from netlfd.studies.insertion.study import part_columns, plan_units, prepare_task
from netlfd.studies.insertion.trials import run_trial
from netlfd.studies.runner import prepare_folder, run_units, write_csv

__all__ = ["GRIDS", "PAPER_RATE", "RESULT_COLUMNS", "Grid", "ToleranceStudyConfig", "run_tolerance_study"]

#: oHMM-PA's success in the paper's Table I on the gear and the screw (95 % each).
PAPER_RATE = 0.95


@dataclass(frozen=True)
class Grid:
    """One task's swept world value.

    Attributes
    ----------
    field : str
        The task parameter (:class:`~netlfd.envs.InsertionParams` subclass field) set in the trial world.
    label : str
        Its name and unit in the report.
    values : tuple
        The points, in the order of the report; None: the field's "none".
    default : float or None
        The value of the study's defaults, and why (``why``).
    """

    field: str
    label: str
    values: tuple
    default: float | None
    why: str


GRIDS = {
    "gear": Grid(
        "hold_stiffness",
        "hold stiffness about the tool axis (N m/rad)",
        (None, 20.0, 10.0, 5.0, 2.0, 1.0),
        None,
        "the pads are rigid (no source gives the Franka Hand pads' compliance), so the default hold has no "
        "torsional give before it slips",
    ),
    "screw": Grid(
        "recess_scale",
        "recess and bit scale (1 = ISO 4757 size 3 and a PH3 bit)",
        (0.5, 0.75, 1.0, 1.5, 2.0),
        1.0,
        "the M6 pan head's recess is size 3 (ISO 7045) and its bit a PH3 (ISO 8764-1)",
    ),
}
RESULT_COLUMNS = (
    "task", "point", "value", "seed", "pose", "pose_seed", "success", "stop", "false_done", "duration_s",
    "retries", "slips", "part_turn_deg", "part_slide_mm", "grasp_lost",
)  # fmt: skip


def _label(value) -> str:
    return "none" if value is None else f"{value:g}"


@dataclass
class ToleranceStudyConfig:
    """Everything that determines the tolerance study's results (stored in the results folder).

    Attributes
    ----------
    task : {"gear", "screw"}
    poses : int
        Object poses per point and seed (the same poses at every point).
    seed, seeds : int
        Seeds ``seed`` .. ``seed + seeds - 1``, each with its own demonstrations, model and poses.
    n_demos : int
        Demonstrations per seed (the paper's five).
    hmm_iter : int
        Baum-Welch iterations of the key-point HMM.
    time_limit_s : float or None
        Trial time limit; None keeps the task's own.
    """

    task: str = "gear"
    poses: int = 20
    seed: int = 0
    seeds: int = 3
    n_demos: int = 5
    hmm_iter: int = 20
    time_limit_s: float | None = None

    @property
    def grid(self) -> Grid:
        return GRIDS[self.task]

    def base(self) -> InsertionStudyConfig:
        """The insertion study's configuration whose defaults record demonstrations and train the models."""
        return InsertionStudyConfig(
            tasks=[self.task],
            poses=self.poses,
            seed=self.seed,
            seeds=self.seeds,
            n_demos=self.n_demos,
            methods=["ohmm-pa"],
            hmm_iter=self.hmm_iter,
            time_limit_s=self.time_limit_s,
        )

    def check(self) -> None:
        """Refuse an unknown task and impossible counts (ValueError)."""
        if self.task not in GRIDS:
            raise ValueError(f"unknown task {self.task!r} for the tolerance study; choose {sorted(GRIDS)}")
        if not 1 <= self.poses <= POSES_PER_SEED:
            raise ValueError(f"poses must be in 1..{POSES_PER_SEED}, got {self.poses}")
        if self.seeds < 1:
            raise ValueError(f"seeds must be at least 1, got {self.seeds}")
        self.base().check()

    def config(self) -> dict:
        """config.json: these fields, the grid and every default of the insertion study they run under."""
        grid = self.grid
        return asdict(self) | {
            "grid": {"field": grid.field, "values": list(grid.values), "default": grid.default},
            "defaults": asdict(self.base()),
        }


def plan_tolerance_units(cfg: ToleranceStudyConfig) -> list[dict]:
    """Every point x seed x pose: the insertion study's oHMM-PA unit with the point's trial world."""
    grid = cfg.grid
    return [
        unit | {"point": i, "trial_world": {grid.field: value}}
        for i, value in enumerate(grid.values)
        for unit in plan_units(cfg.base())
    ]


def run_tolerance_study(
    cfg: ToleranceStudyConfig,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> Path:
    """Run (or resume) the study; write ``results.csv``, ``summary.csv``, ``report.md`` and ``tolerance.png``.

    Returns
    -------
    Path
        The report.
    """
    from joblib import Parallel, delayed

    cfg.check()
    out = Path(out)
    config = cfg.config()
    prepare_folder(out, config)
    base = cfg.base()
    seeds = base.seed_list
    jobs = min(len(seeds), workers or os.cpu_count() or 1)
    infos = Parallel(n_jobs=jobs)(delayed(prepare_task)(out, cfg.task, s, base) for s in seeds)
    records = run_units(
        partial(run_trial, out=str(out.resolve())),
        plan_tolerance_units(cfg),
        out,
        config,
        workers=workers,
        scheduler=scheduler,
        description="point x seed x pose trials",
        progress=progress,
    )
    grid = cfg.grid
    rows = [
        {
            "task": r["unit"]["task"],
            "point": r["unit"]["point"],
            "value": _label(grid.values[r["unit"]["point"]]),
            **{k: r["unit"][k] for k in ("seed", "pose", "pose_seed")},
            **{k: r["result"][k] for k in ("success", "stop", "false_done", "retries", "slips")},
            "duration_s": round(r["result"]["duration_s"], 3),
            **part_columns(r["result"]),
            "grasp_lost": r["result"]["grasp_lost"],
        }
        for r in records
    ]
    write_csv(out / "results.csv", rows, RESULT_COLUMNS)
    summary = summarise(rows, grid, seeds)
    write_csv(out / "summary.csv", summary)
    n_states = {s: int(i[1]["n_states"]) for s, i in zip(seeds, infos, strict=True) if "n_states" in i[1]}
    return write_tolerance_report(out, cfg, summary, n_states)


def summarise(rows: list[dict], grid: Grid, seeds: list[int]) -> list[dict]:
    """One row per point: trials, successes, rate, its 95 % Wilson interval, the rate per seed, slips, false
    done."""
    summary = []
    for i, value in enumerate(grid.values):
        at = [r for r in rows if r["point"] == i]
        k, n = sum(int(r["success"]) for r in at), len(at)
        lo, hi = wilson(k, n)
        per_seed = []
        for s in seeds:
            mine = [int(r["success"]) for r in at if r["seed"] == s]
            per_seed.append(f"{100 * np.mean(mine):.0f}" if mine else "-")
        summary.append(
            {
                "point": i,
                "value": _label(value),
                "default": int(value == grid.default),
                "trials": n,
                "successes": k,
                "rate": round(k / n, 4) if n else "",
                "wilson_low": round(lo, 4) if n else "",
                "wilson_high": round(hi, 4) if n else "",
                "rate_per_seed_pct": "/".join(per_seed),
                "slips": sum(int(r["slips"]) for r in at),
                "false_done": sum(int(r["false_done"]) for r in at),
            }
        )
    return summary


def _where_paper_falls(summary: list[dict], grid: Grid) -> str:
    reach = [s["value"] for s in summary if s["trials"] and s["rate"] >= PAPER_RATE]
    within = [
        s["value"] for s in summary if s["trials"] and s["wilson_low"] <= PAPER_RATE <= s["wilson_high"]
    ]
    if reach:
        text = f"the rate reaches the paper's {PAPER_RATE:.0%} at {', '.join(reach)}"
    else:
        text = f"no point reaches the paper's {PAPER_RATE:.0%}"
    if within:
        text += f"; {PAPER_RATE:.0%} lies inside the Wilson interval at {', '.join(within)}"
    else:
        text += f"; {PAPER_RATE:.0%} lies inside no point's Wilson interval"
    return text + "."


def write_tolerance_report(out: Path, cfg: ToleranceStudyConfig, summary: list[dict], n_states: dict) -> Path:
    """Write ``report.md`` and ``tolerance.png`` from the per-point summary."""
    from netlfd.plots.insertion import write_tolerance_figure

    grid = cfg.grid
    seeds = cfg.base().seed_list
    lines = [
        f"# Insertion tolerance: {cfg.task}",
        "",
        f"oHMM-PA (the paper's greedy planner) on {cfg.poses} object poses per point and seed; seeds "
        f"{', '.join(map(str, seeds))}, each with its own {cfg.n_demos} demonstrations and model, recorded "
        f"once at the insertion study's defaults; only the trial world's {grid.label} changes. The grid was "
        "fixed before any run.",
        "",
        "## Success against the swept value",
        "",
        f"| {grid.label} | success | 95 % Wilson | successes/trials | per seed (%) | slips | false done |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in summary:
        name = s["value"] + (" (default)" if s["default"] else "")
        if not s["trials"]:
            lines.append(f"| {name} | - | - | 0/0 | - | - | - |")
            continue
        interval = f"[{100 * s['wilson_low']:.0f}, {100 * s['wilson_high']:.0f}]"
        lines.append(
            f"| {name} | {100 * s['rate']:.0f} % | {interval} | {s['successes']}/{s['trials']} "
            f"| {s['rate_per_seed_pct']} | {s['slips']} | {s['false_done']} |"
        )
    lines += [
        "",
        f"Where the paper's {PAPER_RATE:.0%} falls: {_where_paper_falls(summary, grid)}",
        "",
        f"The defaults sit at {_label(grid.default)}: {grid.why}.",
    ]
    if n_states:
        states = ", ".join(f"seed {s}: {n}" for s, n in n_states.items())
        lines += ["", f"Key-point states per seed: {states}."]
    figure = write_tolerance_figure(
        out / "tolerance.png",
        [s["value"] for s in summary],
        [s["rate"] if s["trials"] else np.nan for s in summary],
        [s["wilson_low"] if s["trials"] else np.nan for s in summary],
        [s["wilson_high"] if s["trials"] else np.nan for s in summary],
        xlabel=grid.label,
        default=[s["default"] for s in summary].index(1) if any(s["default"] for s in summary) else None,
        paper=PAPER_RATE,
        title=f"{cfg.task}: oHMM-PA success, {len(seeds)} seeds x {cfg.poses} poses per point",
    )
    lines += ["", f"![success against {grid.field}]({figure.name})", ""]
    report = out / "report.md"
    from netlfd.data.atomic import write_text

    write_text(report, "\n".join(lines))
    return report
