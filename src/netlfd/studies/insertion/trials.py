"""One trial of the insertion study: from the bottleneck pose until the robot stops, judged by the world.

Every method drives the same impedance controller within the same time limit. The robot stops on what it
senses: oHMM-PA when its executor holds a final state in pose and wrench; an offline trajectory when it has
been played to its end and the arm has held still for ``HOLD_TIME``; any method at the time limit. Only
then does the study ask the world whether the task is done; a stop on "done" that the world does not confirm
is a false done.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from netlfd.studies.insertion.config import base_method, commands_wrench
from netlfd.studies.insertion.models import load_baseline, load_keypoint_model

__all__ = ["HOLD_TIME", "STILL_ANGULAR_SPEED", "STILL_SPEED", "held_force_tolerance", "run_trial"]

#: An offline trajectory's end counts as reached when the arm moves slower than these (m/s, rad/s) for
#: HOLD_TIME (s): the executor's own defaults for "not moving" and "held".
STILL_SPEED = 0.002
STILL_ANGULAR_SPEED = np.deg2rad(2.0)
HOLD_TIME = 0.3


def held_force_tolerance(bottleneck_pos_std: float) -> float:
    """Per-axis force tolerance of "final state held", N: the impedance spring's force at the typical pose
    offset between a demonstration's end and a trial's (sqrt(2) coarse-stage errors), which a robot at rest
    in a seated part feels as a steady contact force that no demonstration had."""
    from netlfd.control.impedance import nonlinear_spring_force

    return float(nonlinear_spring_force(np.array([np.sqrt(2.0) * bottleneck_pos_std]))[0])


def _make_env(unit: dict):
    from netlfd.envs.tasks import TASKS, make_insertion_task

    options = {"coarse": unit.get("coarse", "gaussian")}
    if unit.get("time_limit_s") is not None:
        options["time_limit_s"] = unit["time_limit_s"]
    params = TASKS[unit["task"]].params_class(**options)
    return make_insertion_task(unit["task"], pose_seed=unit["pose_seed"], params=params)


def _run_online(env, model, exact: bool, force: bool) -> dict:
    from netlfd.online.executor import OnlineExecutor
    from netlfd.online.pathplan import PathPlanner

    planner = PathPlanner(model, model.final_states_, model.n_demos_, method="exact" if exact else "greedy")
    force_std = np.sqrt(np.einsum("nii->ni", model.covariances_)[:, 6:9])
    executor = OnlineExecutor(
        planner,
        dt=env.decision_dt,
        force_feedforward=force,
        force_std=force_std,
        force_tol=held_force_tolerance(env.params.bottleneck_pos_std),
    )
    obs = env.reset()
    executor.reset(env.bottleneck_pose)
    stop = "timeout"
    while not env.timed_out():
        command = executor.step(obs)
        if command.done:
            stop = "done"
            break
        obs = env.step(command.pose, command.wrench)
    return {
        "stop": stop,
        "retries": int(executor.retries_),
        "decisions": int(executor.decisions_),
        "trace": [[round(t, 3), int(c), int(n), o] for t, c, n, o in executor.trace_],
    }


def _run_offline(env, pose: np.ndarray, force: np.ndarray | None) -> dict:
    obs = env.reset()
    stop = "timeout"
    held = 0.0
    k = 0
    while not env.timed_out():
        if k >= len(pose):
            v = obs.tcp_velocity
            still = np.linalg.norm(v[:3]) < STILL_SPEED and np.linalg.norm(v[3:]) < STILL_ANGULAR_SPEED
            held = held + env.decision_dt if still else 0.0
            if held >= HOLD_TIME:
                stop = "end"
                break
        i = min(k, len(pose) - 1)
        obs = env.step(pose[i], None if force is None else -force[i])
        k += 1
    return {"stop": stop, "retries": 0, "decisions": 0}


def run_trial(unit: dict, out: str) -> dict:
    """One work unit: a trial of ``unit["method"]`` on ``unit["task"]`` at pose ``unit["pose_seed"]``.

    Parameters
    ----------
    unit : dict
        ``task``, ``method``, ``seed`` (of the demonstrations and models), ``pose_seed``, ``time_limit_s``
        (None: the task's), ``coarse``.
    out : str
        The results folder holding the trained models.

    Returns
    -------
    dict
        ``success`` (0/1, the world's verdict when the robot stopped), ``stop`` ("done", "end" or
        "timeout"), ``false_done``, ``duration_s`` (of the fine phase), ``retries``, ``decisions``, the
        world's ``progress``, for oHMM-PA its decision ``trace``, and the bottleneck's ``coarse_error``
        [dx m, dy m, dyaw rad] (the Gaussian draw, or where the visual coarse stage stopped, with its
        ``coarse_*`` facts of :func:`~netlfd.studies.insertion.coarse.run_visual_coarse_stage`).
    """
    out = Path(out)
    task, method, seed = unit["task"], unit["method"], unit["seed"]
    env = _make_env(unit)
    if unit.get("coarse") == "vision":
        from netlfd.studies.insertion.coarse import run_visual_coarse_stage

        coarse = run_visual_coarse_stage(env, str(out), task, seed)
    else:
        coarse = {"coarse_error": env.coarse_error.tolist()}
    base = base_method(method)
    if base in ("ohmm-pa", "ohmm-pa-exact"):
        model = load_keypoint_model(out, task, seed)
        result = _run_online(env, model, base.endswith("exact"), commands_wrench(task, method))
    elif base in ("gmm10", "gmm49", "hsmm10"):
        result = _run_offline(env, *load_baseline(out, task, seed, method))
    else:
        raise ValueError(f"unknown method {method!r}")
    success = bool(env.success())
    result.update(
        success=int(success),
        false_done=int(result["stop"] == "done" and not success),
        duration_s=float(env.time),
        progress={k: float(v) for k, v in env.progress().items()},
        **coarse,
    )
    return result
