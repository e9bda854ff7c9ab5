"""Probabilistic models with reliability weights: GMM, HMM, HSMM, their task-parameterized versions and GMR.

No robotics knowledge here. ``sample_weight`` enters every M-step as in NetLfD Eq. 4-7; see
:class:`GaussianHMM`.
"""

from netlfd.models.frames import Frame
from netlfd.models.gmm import GaussianMixture
from netlfd.models.gmr import GMR
from netlfd.models.hmm import GaussianHMM
from netlfd.models.hsmm import HSMM
from netlfd.models.persistence import load, register, save
from netlfd.models.selection import select_n_states
from netlfd.models.taskparam import TPHSMM, TPGaussianMixture

for _cls in (GaussianMixture, GaussianHMM, HSMM):
    register(_cls)

__all__ = [
    "GMR",
    "HSMM",
    "TPHSMM",
    "Frame",
    "GaussianHMM",
    "GaussianMixture",
    "TPGaussianMixture",
    "load",
    "save",
    "select_n_states",
]
