"""Skills from data sets: learn a weighted HSMM / TP-HSMM, save it with its model card, reproduce it.

Composes :mod:`netlfd.data`, :mod:`netlfd.models` and :mod:`netlfd.control`; the ``netlfd learn``,
``reproduce`` and ``inspect`` commands are thin wrappers around it.
"""

from netlfd.skill.card import card_path, read_card
from netlfd.skill.learn import MODELS, Skill, learn, skill_model, task_frames
from netlfd.skill.reproduce import METHODS, Trajectory, reproduce_skill

__all__ = [
    "METHODS",
    "MODELS",
    "Skill",
    "Trajectory",
    "card_path",
    "learn",
    "read_card",
    "reproduce_skill",
    "skill_model",
    "task_frames",
]
