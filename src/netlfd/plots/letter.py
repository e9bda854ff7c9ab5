"""Figures of the letter-writing study: error box plots per method (Fig. 7 / 11), an example participant's
demonstrations and reproductions (Fig. 5 / 6 / 9 / 10) and demonstration error against metric (Fig. 4)."""

from __future__ import annotations

from pathlib import Path

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["write_figures", "plot_boxplots", "plot_example", "plot_scatter"]

_MEASURES = (("position_rmse_cm", "position RMSE (cm)"), ("force_rmse_n", "force RMSE (N)"))
_SCATTER_METRICS = (
    ("hssim", "HSSIM"),
    ("force_rmse_lf", "ForceRMSE_LF (N)"),
    ("one_minus_rate", "1-RATE"),
    ("delay_w", "delay (s)"),
)


def plot_boxplots(axes, rows: list[dict], experiment: str, methods: list[str], titles: dict) -> None:
    """One box per method of the position and the force RMSE over participants (two axes)."""
    for ax, (measure, label) in zip(axes, _MEASURES, strict=True):
        data = [
            [r[measure] for r in rows if r["experiment"] == experiment and r["method"] == m] for m in methods
        ]
        ax.boxplot(data, showmeans=True)
        ax.set_xticks(range(1, len(methods) + 1), [titles[m] for m in methods], rotation=35, ha="right")
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)


def _letter(ax, task) -> None:
    ref, _ = task.reference(400)
    ax.plot(ref[:, 0] * 100, ref[:, 1] * 100, color="0.6", lw=4, alpha=0.5, label="reference", zorder=0)


def plot_example(axes, path: Path, task, titles: dict) -> None:
    """Demonstrations (left axis) and each method's reproduction (right axis), coloured by normal force."""
    with h5py.File(path, "r") as f:
        demos = {k: f["demos"][k][()] for k in f["demos"]}
        reps = {k: f["reproductions"][k][()] for k in f["reproductions"]}
    ax_d, ax_r = axes
    _letter(ax_d, task)
    for label, d in demos.items():
        ax_d.plot(d[:, 0] * 100, d[:, 1] * 100, lw=0.9, label=label)
    _letter(ax_r, task)
    order = [m for m in titles if m in reps]
    for m in order:
        r = reps[m]
        on = r[:, 2] > task.f_deposit
        ax_r.plot(
            np.where(on, r[:, 0], np.nan) * 100, np.where(on, r[:, 1], np.nan) * 100, lw=0.9, label=titles[m]
        )
    for ax, title in ((ax_d, "demonstrations"), (ax_r, "reproductions")):
        ax.set_aspect("equal")
        ax.set_xlabel("x (cm)")
        ax.set_ylabel("y (cm)")
        ax.set_title(title)
        ax.legend(fontsize=6, loc="center")


def plot_force_profiles(ax, path: Path, task, titles: dict) -> None:
    """Normal force against letter progress (closest letter point) of the demonstrations and reproductions."""
    with h5py.File(path, "r") as f:
        demos = {k: f["demos"][k][()] for k in f["demos"]}
        reps = {titles.get(k, k): f["reproductions"][k][()] for k in f["reproductions"]}
    s = np.linspace(0, 1, 200)
    ax.plot(s, task.force(s), color="0.5", lw=3, alpha=0.6, label="reference")
    for curves, style in ((demos, {"lw": 0.5, "alpha": 0.45, "ls": "--"}), (reps, {"lw": 1.3})):
        for label, c in curves.items():
            on = c[:, 2] > task.f_deposit
            ax.plot(task.nearest_progress(c[on, :2]), c[on, 2], label=label, **style)
    ax.set_xlabel("letter progress s")
    ax.set_ylabel("normal force (N)")
    ax.legend(fontsize=6, ncol=2)


def plot_scatter(axes, demos: list[dict]) -> None:
    """Demonstration force (row 0) and position (row 1) RMSE against each raw metric (columns)."""
    for col, (metric, label) in enumerate(_SCATTER_METRICS):
        for row, (measure, ylabel) in enumerate((_MEASURES[1], _MEASURES[0])):
            ax = axes[row][col]
            pts = np.array(
                [(d["raw"][metric], d[measure], d["delay_s"]) for d in demos if d["raw"][metric] is not None]
            )
            if len(pts):
                sc = ax.scatter(pts[:, 0], pts[:, 1], c=pts[:, 2], s=10, cmap="viridis")
                if len(pts) > 2 and np.ptp(pts[:, 0]) > 0 and np.ptp(pts[:, 1]) > 0:
                    ax.set_title(f"r = {np.corrcoef(pts[:, 0], pts[:, 1])[0, 1]:+.2f}", fontsize=9)
            ax.set_xlabel(label)
            if col == 0:
                ax.set_ylabel(ylabel)
    if len(demos):
        plt.colorbar(sc, ax=axes, label="delay (s)", shrink=0.6)


def write_figures(out: Path, cfg, records: list[dict], rows: list[dict]) -> list[Path]:
    """Write every figure into ``<out>/figures``; returns their paths."""
    from netlfd.envs.writing import WritingTask
    from netlfd.studies.letter import METHOD_TITLES, METHODS, trajectory_path

    out = Path(out)
    folder = out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    task = WritingTask()
    paths = []
    for experiment in cfg.experiments:
        methods = [
            m for m in METHODS if any(r["experiment"] == experiment and r["method"] == m for r in rows)
        ]
        fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
        plot_boxplots(axes, rows, experiment, methods, METHOD_TITLES)
        fig.suptitle(
            f"Reproduction errors, {experiment.replace('_', '-')} delay, {cfg.participants} participants"
        )
        paths.append(_save(fig, folder / f"boxplots_{experiment}.png"))
        example = trajectory_path(out, cfg.example_participant, experiment)
        if example.exists():
            fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
            plot_example(axes[:2], example, task, METHOD_TITLES)
            plot_force_profiles(axes[2], example, task, METHOD_TITLES)
            fig.suptitle(f"Participant {cfg.example_participant}, {experiment.replace('_', '-')} delay")
            paths.append(_save(fig, folder / f"example_{experiment}.png"))
    if "constant" in cfg.experiments:
        demos = [d for r in records if r["unit"]["experiment"] == "constant" for d in r["result"]["demos"]]
        fig, axes = plt.subplots(2, 4, figsize=(15, 6.5), constrained_layout=True)
        plot_scatter(axes, demos)
        fig.suptitle("Demonstrations under constant delay: error against metric")
        paths.append(_save(fig, folder / "demo_scatter.png"))
    return paths


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
