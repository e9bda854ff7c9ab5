"""The oHMM-PA insertion study (Table I of the paper): oHMM-PA against offline GMM/HSMM trajectories.

Modules, one stage each: :mod:`~.config` (methods, tasks, the paper's figures, the configuration),
:mod:`~.baselines` (GMR and HSMM + LQT trajectories), :mod:`~.models` (demonstrations and trained models on
disk), :mod:`~.trials` (one trial, stopped by the robot's senses, judged by the world), :mod:`~.report`
(tables), :mod:`~.study` (the whole run).
"""

from netlfd.studies.insertion.config import (
    ABLATION_METHODS,
    ALL_TASKS,
    DEFAULT_METHODS,
    METHODS,
    PAPER_METHODS,
    PAPER_STATES,
    PAPER_TABLE,
    InsertionStudyConfig,
    pose_seed,
)
from netlfd.studies.insertion.models import load_keypoint_model
from netlfd.studies.insertion.study import plan_units, run_insertion_study
from netlfd.studies.insertion.trials import run_trial

__all__ = [
    "ABLATION_METHODS",
    "ALL_TASKS",
    "DEFAULT_METHODS",
    "METHODS",
    "PAPER_METHODS",
    "PAPER_STATES",
    "PAPER_TABLE",
    "InsertionStudyConfig",
    "load_keypoint_model",
    "plan_units",
    "pose_seed",
    "run_insertion_study",
    "run_trial",
]
