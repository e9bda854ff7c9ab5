"""The oHMM-PA insertion study (Table I of the paper): oHMM-PA against offline GMM/HSMM trajectories.

For each task: five scripted kinesthetic demonstrations (recorded once, kept in ``<out>/demos/<task>.h5``),
the models trained on them (``<out>/models/``), then one work unit per method and object pose: a trial
from the bottleneck pose through the same impedance controller, judged by the world's own success test
within the task's time limit.

Methods
-------
``ohmm-pa`` / ``ohmm-pa-exact``
    Key-point HMM and the online executor with the paper's greedy or the shortest-path planner; a commanded
    wrench (the negated force of the targeted key point) on the plug and key tasks, as in the paper.
``gmm10`` / ``gmm49``
    GMR of the pose given time on a 10- / 49-state GMM of (t, pose), each demonstration's time stretched
    to the mean duration (the usual time alignment), replayed at 100 Hz.
``hsmm10``
    A 10-state HSMM of the pose; the state sequence from its forward variable without observations over
    the longest demonstration, the pose the activation-weighted state means.
The offline trajectories hold their last pose until the time limit.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np

from netlfd.studies.runner import prepare_folder, run_units

__all__ = [
    "METHODS",
    "PAPER_TABLE",
    "PAPER_STATES",
    "InsertionStudyConfig",
    "run_insertion_study",
    "run_trial",
    "pose_seed",
]

METHODS = ("ohmm-pa", "ohmm-pa-exact", "gmm10", "gmm49", "hsmm10")
ALL_TASKS = ("gear", "plug", "key", "screw")
#: Table I of the paper (success rates in %, 20 poses; None: not evaluated), for comparison only.
PAPER_TABLE = {
    "gear": {"ohmm-pa": 95, "hsmm10": 25, "gmm10": 20, "gmm49": 50},
    "plug": {"ohmm-pa": 95, "hsmm10": None, "gmm10": None, "gmm49": None},
    "key": {"ohmm-pa": 90, "hsmm10": 70, "gmm10": 50, "gmm49": 30},
    "screw": {"ohmm-pa": 95, "hsmm10": 65, "gmm10": 60, "gmm49": 60},
}
#: Key-point states per task reported in the paper (Sec. IV).
PAPER_STATES = {"gear": 48, "plug": 39, "key": 82, "screw": 35}
#: Tasks on which the paper commanded an external wrench.
FORCE_TASKS = ("plug", "key")


def pose_seed(seed: int, pose: int, n_poses: int) -> int:
    """Object pose seed of evaluation pose ``pose`` for study seed ``seed`` (disjoint per seed)."""
    return seed * n_poses + pose


@dataclass
class InsertionStudyConfig:
    """Everything that determines the study's results (stored in the results folder).

    Attributes
    ----------
    tasks : list of str
    poses : int
        Object poses per task and method.
    seed : int
        Seed of the demonstrations, the models and the poses.
    n_demos : int
    methods : list of str
    angle_deg, min_distance : float
        Key-point extraction (Eq. 3-4).
    hmm_iter : int
        Baum-Welch iterations of the key-point HMM.
    time_limit_s : float or None
        Trial time limit; None keeps each task's own.
    """

    tasks: list[str] = field(default_factory=lambda: list(ALL_TASKS))
    poses: int = 20
    seed: int = 0
    n_demos: int = 5
    methods: list[str] = field(default_factory=lambda: list(METHODS))
    angle_deg: float = 45.0
    min_distance: float = 0.3
    hmm_iter: int = 20
    time_limit_s: float | None = None


# -- data and models -----------------------------------------------------------------------------
def _demos_path(out: Path, task: str) -> Path:
    return out / "demos" / f"{task}.h5"


def load_or_record_demos(out: Path, task: str, n_demos: int, seed: int) -> list[np.ndarray]:
    """The task's demonstrations: read from ``<out>/demos/<task>.h5`` or recorded and written there."""
    from netlfd.envs.demonstrator import demonstrate

    path = _demos_path(out, task)
    if path.exists():
        with h5py.File(path, "r") as f:
            return [f["demos"][name][()] for name in sorted(f["demos"], key=int)]
    demos = demonstrate(task, n_demos=n_demos, seed=seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["task"] = task
        f.attrs["rate_hz"] = 100.0
        f.attrs["channels"] = "x,y,z,r_x,r_y,r_z,F_x,F_y,F_z (m, rad, N; bottleneck frame)"
        group = f.create_group("demos")
        for m, d in enumerate(demos):
            group.create_dataset(str(m), data=d)
    tmp.replace(path)
    return demos


def _fit_gmm_trajectory(demos: Sequence[np.ndarray], n_states: int, seed: int) -> np.ndarray:
    """GMR of the pose given time; each demonstration's time stretched to the mean duration."""
    from netlfd.models import GMR, GaussianMixture

    dt = 0.01
    n_steps = int(round(np.mean([len(d) for d in demos])))
    duration = (n_steps - 1) * dt
    data = [np.column_stack([np.linspace(0.0, duration, len(d)), d[:, :6]]) for d in demos]
    gmm = GaussianMixture(n_states=n_states, random_state=seed).fit(data)
    mean, _ = GMR(gmm, in_dims=[0], out_dims=list(range(1, 7))).predict(np.arange(n_steps) * dt)
    return mean


def _fit_hsmm_trajectory(demos: Sequence[np.ndarray], n_states: int, seed: int) -> np.ndarray:
    """Activation-weighted pose means of the HSMM forward variable, over the longest demonstration."""
    from netlfd.models import HSMM

    hsmm = HSMM(n_states=n_states, random_state=seed).fit([d[:, :6] for d in demos])
    h = hsmm.forward_variable(n_steps=max(len(d) for d in demos))
    return h @ hsmm.means_


def prepare_models(out: Path, task: str, demos: list[np.ndarray], cfg: InsertionStudyConfig) -> dict:
    """Train every method's model on the demonstrations and write it to ``<out>/models``.

    Returns
    -------
    dict
        Per-task facts for the report: number of key-point states and samples per demonstration.
    """
    from netlfd.online.keypoint_hmm import KeyPointHMM

    models = out / "models"
    models.mkdir(parents=True, exist_ok=True)
    info_path = models / f"{task}.json"
    if info_path.exists():
        return json.loads(info_path.read_text())
    methods = set(cfg.methods)
    info: dict = {"task": task, "demo_lengths": [len(d) for d in demos]}
    if methods & {"ohmm-pa", "ohmm-pa-exact"}:
        khmm = KeyPointHMM(
            angle_deg=cfg.angle_deg,
            min_distance=cfg.min_distance,
            n_iter=cfg.hmm_iter,
            random_state=cfg.seed,
        ).fit(demos)
        kp = khmm.keypoints_
        np.savez(
            models / f"{task}_ohmm.npz",
            means=khmm.means_,
            covariances=khmm.covariances_,
            transmat=khmm.transmat_,
            startprob=khmm.startprob_,
            final_states=khmm.final_states_,
            n_demos=np.int64(khmm.n_demos_),
            keypoint_demo=kp.demo,
            keypoint_index=kp.index,
            scale=kp.scale,
            monitor=np.asarray(khmm.hmm_.monitor_.history),
        )
        info["n_states"] = kp.n_points
    for method, n_states in (("gmm10", 10), ("gmm49", 49)):
        if method in methods:
            np.save(models / f"{task}_{method}.npy", _fit_gmm_trajectory(demos, n_states, cfg.seed))
    if "hsmm10" in methods:
        np.save(models / f"{task}_hsmm10.npy", _fit_hsmm_trajectory(demos, 10, cfg.seed))
    info_path.write_text(json.dumps(info))
    return info


def load_keypoint_model(out: Path, task: str) -> SimpleNamespace:
    """The trained key-point HMM's arrays (``means_``, ``covariances_``, ``transmat_``, ...)."""
    with np.load(Path(out) / "models" / f"{task}_ohmm.npz", allow_pickle=False) as f:
        return SimpleNamespace(
            means_=f["means"],
            covariances_=f["covariances"],
            transmat_=f["transmat"],
            startprob_=f["startprob"],
            final_states_=f["final_states"],
            n_demos_=int(f["n_demos"]),
            keypoint_demo=f["keypoint_demo"],
            keypoint_index=f["keypoint_index"],
            monitor=f["monitor"],
        )


# -- one trial -----------------------------------------------------------------------------------
def _make_env(task: str, seed: int, time_limit_s: float | None):
    from netlfd.envs.tasks import TASKS, make_insertion_task

    if time_limit_s is None:
        return make_insertion_task(task, pose_seed=seed)
    params = TASKS[task].params_class(time_limit_s=time_limit_s)
    return make_insertion_task(task, pose_seed=seed, params=params)


def _run_online(env, model, method: str, force: bool) -> dict:
    from netlfd.online.executor import OnlineExecutor
    from netlfd.online.pathplan import PathPlanner

    planner = PathPlanner(
        model, model.final_states_, model.n_demos_, method="exact" if method.endswith("exact") else "greedy"
    )
    executor = OnlineExecutor(planner, dt=env.decision_dt, force_feedforward=force)
    obs = env.reset()
    executor.reset(env.bottleneck_pose)
    success = False
    while not env.timed_out():
        command = executor.step(obs)
        obs = env.step(command.pose, command.wrench)
        if env.success():
            success = True
            break
        if command.done:
            break
    return {
        "success": int(success),
        "duration_s": float(env.time),
        "retries": int(executor.retries_),
        "decisions": int(executor.decisions_),
        "trace": [[round(t, 3), int(c), int(n), o] for t, c, n, o in executor.trace_],
    }


def _run_offline(env, trajectory: np.ndarray) -> dict:
    env.reset()
    success = False
    k = 0
    while not env.timed_out():
        env.step(trajectory[min(k, len(trajectory) - 1)])
        k += 1
        if env.success():
            success = True
            break
    return {"success": int(success), "duration_s": float(env.time), "retries": 0, "decisions": 0}


def run_trial(unit: dict, out: str) -> dict:
    """One work unit: a trial of ``unit["method"]`` on ``unit["task"]`` at pose ``unit["pose"]``.

    ``out`` is the results folder holding the trained models.
    """
    out = Path(out)
    task, method = unit["task"], unit["method"]
    env = _make_env(task, unit["pose_seed"], unit.get("time_limit_s"))
    if method in ("ohmm-pa", "ohmm-pa-exact"):
        result = _run_online(env, load_keypoint_model(out, task), method, task in FORCE_TASKS)
    elif method in ("gmm10", "gmm49", "hsmm10"):
        result = _run_offline(env, np.load(out / "models" / f"{task}_{method}.npy"))
    else:
        raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
    result["progress"] = {k: float(v) for k, v in env.progress().items()}
    return result


# -- the study -----------------------------------------------------------------------------------
def _check(cfg: InsertionStudyConfig) -> None:
    from netlfd.envs.tasks import TASKS

    for task in cfg.tasks:
        if task not in ALL_TASKS:
            raise ValueError(f"unknown task {task!r}; choose from {ALL_TASKS}")
        if task not in TASKS:
            raise ValueError(f"task {task!r} is not available in netlfd.envs yet ({sorted(TASKS)})")
    for method in cfg.methods:
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
    if cfg.poses < 1:
        raise ValueError(f"poses must be at least 1, got {cfg.poses}")


def run_insertion_study(
    cfg: InsertionStudyConfig,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> Path:
    """Run (or resume) the study and write ``results.csv``, ``report.md`` and figures into ``out``.

    Returns
    -------
    Path
        The report.
    """
    from netlfd.plots.insertion import write_figures

    _check(cfg)
    out = Path(out)
    config = asdict(cfg)
    prepare_folder(out, config)  # refuse another configuration before writing anything
    infos = {}
    demos = {}
    for task in cfg.tasks:
        demos[task] = load_or_record_demos(out, task, cfg.n_demos, cfg.seed)
        infos[task] = prepare_models(out, task, demos[task], cfg)
    units = [
        {
            "task": task,
            "method": method,
            "pose": pose,
            "pose_seed": pose_seed(cfg.seed, pose, cfg.poses),
            "time_limit_s": cfg.time_limit_s,
        }
        for task in cfg.tasks
        for method in cfg.methods
        for pose in range(cfg.poses)
    ]
    records = run_units(
        partial(run_trial, out=str(out.resolve())),
        units,
        out,
        config,
        workers=workers,
        scheduler=scheduler,
        description="insertion trials",
        progress=progress,
    )
    progress = {
        (r["unit"]["task"], r["unit"]["method"], r["unit"]["pose"]): r["result"].get("progress", {})
        for r in records
    }
    rows = [
        {
            "task": r["unit"]["task"],
            "method": r["unit"]["method"],
            "pose": r["unit"]["pose"],
            "success": r["result"]["success"],
            "duration_s": round(r["result"]["duration_s"], 3),
            "retries": r["result"]["retries"],
        }
        for r in records
    ]
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    figures = write_figures(out, cfg.tasks, demos, records)
    return write_report(out, cfg, rows, infos, figures, progress)


# -- the report ----------------------------------------------------------------------------------
def _rate(rows: list[dict], task: str, method: str) -> tuple[int, int]:
    hits = [r["success"] for r in rows if r["task"] == task and r["method"] == method]
    return int(sum(hits)), len(hits)


def _wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a success rate k/n (95 %)."""
    if n == 0:
        return (np.nan, np.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def write_report(
    out: Path,
    cfg: InsertionStudyConfig,
    rows: list[dict],
    infos: dict,
    figures: list[Path],
    progress: dict | None = None,
) -> Path:
    """Write ``report.md``: Table I beside the paper's, key-point state counts, durations, figures.

    ``progress`` maps (task, method, pose) to the world's progress measures at the end of the trial.
    """
    lines = [
        "# oHMM-PA insertion study",
        "",
        f"{cfg.poses} object poses per task and method, seed {cfg.seed}, {cfg.n_demos} scripted "
        "kinesthetic demonstrations per task, simulated Panda (MuJoCo) with the same Cartesian impedance "
        "controller for every method. Success is judged from the object state within the task's time "
        "limit. Paper values (real robot, 20 poses) are shown for comparison only.",
        "",
        "## Table I: success rate, ours (paper)",
        "",
        "| task | " + " | ".join(cfg.methods) + " |",
        "|---|" + "---|" * len(cfg.methods),
    ]
    for task in cfg.tasks:
        cells = []
        for method in cfg.methods:
            k, n = _rate(rows, task, method)
            lo, hi = _wilson(k, n)
            paper = PAPER_TABLE.get(task, {}).get(method.replace("-exact", ""), None)
            ref = "-" if paper is None or method.endswith("exact") else f"{paper} %"
            cells.append(f"{100 * k / n:.0f} % ({k}/{n}, CI {100 * lo:.0f}-{100 * hi:.0f}) [{ref}]")
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Cells: our success rate (successes/trials, 95 % Wilson interval) [paper's Table I].",
        "",
        "## Key-point states",
        "",
        "| task | ours | paper | samples per demonstration |",
        "|---|---|---|---|",
    ]
    for task in cfg.tasks:
        info = infos.get(task, {})
        lines.append(
            f"| {task} | {info.get('n_states', '-')} | {PAPER_STATES[task]} | "
            f"{', '.join(str(n) for n in info.get('demo_lengths', []))} |"
        )
    lines += [
        "",
        "## Durations and retries (successful trials)",
        "",
        "| task | method | mean duration (s) | mean retries |",
        "|---|---|---|---|",
    ]
    for task in cfg.tasks:
        for method in cfg.methods:
            ok = [r for r in rows if r["task"] == task and r["method"] == method and r["success"]]
            if ok:
                dur = np.mean([r["duration_s"] for r in ok])
                ret = np.mean([r["retries"] for r in ok])
                lines.append(f"| {task} | {method} | {dur:.2f} | {ret:.1f} |")
            else:
                lines.append(f"| {task} | {method} | - | - |")
    if progress:
        lines += [
            "",
            "## How far failed trials got (median of the world's progress measures, SI units)",
            "",
            "| task | method | failed | progress |",
            "|---|---|---|---|",
        ]
        for task in cfg.tasks:
            for method in cfg.methods:
                failed = [
                    progress.get((task, method, r["pose"]), {})
                    for r in rows
                    if r["task"] == task and r["method"] == method and not r["success"]
                ]
                keys = sorted({k for p in failed for k in p})
                text = ", ".join(f"{k} {np.median([p[k] for p in failed if k in p]):.4g}" for k in keys)
                lines.append(f"| {task} | {method} | {len(failed)} | {text or '-'} |")
    lines += [
        "",
        "Settings: key points with theta = "
        f"{cfg.angle_deg} deg and Delta_min = {cfg.min_distance}; Baum-Welch {cfg.hmm_iter} iterations; "
        f"commanded wrench (negated key-point force) for oHMM-PA on {', '.join(FORCE_TASKS)}; offline "
        "trajectories hold their last pose until the time limit.",
    ]
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figures]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
