"""netlfd.online: oHMM-PA, the online HMM path algorithm (key points, key-point HMM, planner, executor)."""

from netlfd.online.executor import ExecutorCommand, OnlineExecutor
from netlfd.online.keypoint_hmm import KeyPointHMM
from netlfd.online.keypoints import KeyPoints, extract_keypoints
from netlfd.online.pathplan import PathPlanner, PlanDecision, history_size, path_consideration_size

__all__ = [
    "ExecutorCommand",
    "KeyPointHMM",
    "KeyPoints",
    "OnlineExecutor",
    "PathPlanner",
    "PlanDecision",
    "extract_keypoints",
    "history_size",
    "path_consideration_size",
]
