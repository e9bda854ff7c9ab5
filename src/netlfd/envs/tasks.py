"""Registry of the insertion tasks."""

from __future__ import annotations

from netlfd.envs.gear import GearEnv, GearParams
from netlfd.envs.insertion import InsertionEnv, InsertionParams
from netlfd.envs.key import KeyEnv, KeyParams
from netlfd.envs.plug import PlugEnv, PlugParams
from netlfd.envs.screw import ScrewEnv, ScrewParams

TASKS: dict[str, type[InsertionEnv]] = {"plug": PlugEnv, "gear": GearEnv, "key": KeyEnv, "screw": ScrewEnv}


def make_insertion_task(
    name: str,
    pose_seed: int | None = None,
    params: InsertionParams | None = None,
    variation: float | None = None,
) -> InsertionEnv:
    """Build one insertion task at one object pose.

    Parameters
    ----------
    name : {"plug", "gear", "key", "screw"}
        Task name.
    pose_seed : int or None
        Seed of the object pose, the task's variation and the bottleneck error; ``None`` = nominal, no error.
    params : the task's parameter dataclass, optional
        Defaults to the dataclass's defaults.
    variation : float or None
        The task's variation (gear or screw phase, slot angle) as a fraction in [-1, 1] of its range; None
        draws it from the pose seed.

    Returns
    -------
    InsertionEnv
        Call ``reset()`` before ``step``.
    """
    if name not in TASKS:
        raise ValueError(f"unknown insertion task {name!r}; choose one of {sorted(TASKS)}")
    return TASKS[name](params=params, pose_seed=pose_seed, variation=variation)


__all__ = ["TASKS", "GearParams", "KeyParams", "PlugParams", "ScrewParams", "make_insertion_task"]
