"""Probabilistic models with reliability weights: GMM, HMM, HSMM and GMR (no robotics knowledge here).

``sample_weight`` enters every M-step as in NetLfD Eq. 4-7; see :class:`GaussianHMM`.
"""

from netlfd.models.gmm import GaussianMixture
from netlfd.models.gmr import GMR
from netlfd.models.hmm import GaussianHMM
from netlfd.models.hsmm import HSMM
from netlfd.models.persistence import load, register, save
from netlfd.models.selection import select_n_states

for _cls in (GaussianMixture, GaussianHMM, HSMM):
    register(_cls)

__all__ = ["GMR", "HSMM", "GaussianHMM", "GaussianMixture", "load", "save", "select_n_states"]
