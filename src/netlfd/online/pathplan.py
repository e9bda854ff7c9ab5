"""The online HMM path algorithm of oHMM-PA (Sec. III-E, criteria 1-5, Eq. 5-9).

One decision: find the current state s_c (Eq. 5), search paths from s_c to any final state through
the transition matrix (criteria 1-5) and return the first state of the path with the lowest score
(Eq. 9). The state history (criterion 4) keeps the last H distinct current and next states, final states
excluded.

Two searches are available:

``"greedy"``
    The paper's: for each of the M candidates of s_c, follow the most probable candidate at every
    state, backing up depth-first at dead ends, until a final state is reached. Bounded by
    ``max_expansions`` per first candidate (the search can take exponential time).
``"exact"``
    The best score for each first candidate c is (1 + d(c)) / a_{s_c c} with d(c) the shortest number of
    transitions from c to a final state in the candidate graph (every state's candidates with the history and
    s_c excluded), found by one breadth-first search: O(N^2) per decision.

"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from math import ceil
from typing import Any, Literal

import numpy as np

from netlfd.online import _kernels

__all__ = ["PathPlanner", "PlanDecision", "path_consideration_size", "history_size"]


def path_consideration_size(n_states: int, n_demos: int, offset: int = 3) -> int:
    """M = max(1, ceil(N / L) - offset) (Eq. 6, clamped so that at least one path is considered)."""
    if n_states < 1 or n_demos < 1:
        raise ValueError(f"need n_states >= 1 and n_demos >= 1, got N={n_states}, L={n_demos}")
    return max(1, ceil(n_states / n_demos) - offset)


def history_size(n_states: int, n_demos: int) -> int:
    """H = ceil(N / L) (Eq. 7)."""
    if n_states < 1 or n_demos < 1:
        raise ValueError(f"need n_states >= 1 and n_demos >= 1, got N={n_states}, L={n_demos}")
    return ceil(n_states / n_demos)


@dataclass(frozen=True)
class PlanDecision:
    """One decision of the planner.

    Attributes
    ----------
    current : int
        s_c, the current state.
    next : int
        s_n, the first state of the best path (``current`` when s_c is final or no path exists).
    score : float
        Eq. 9 score of the chosen path (inf when no path exists, 0 when s_c is final).
    length : int
        Transitions of the chosen path from s_c.
    first_probability : float
        Probability of the path's first transition as the search used it (Eq. 9's denominator): the learned
        a_{s_c s_n}, or the Eq. 8 value 0.001 (M - k) of a criterion-5 replacement; nan without a path.
    replaced : bool
        The first transition is a criterion-5 replacement (a nearest state, a_{s_c s_n} below the
        threshold), not a learned one: a diagnostic of why s_n was chosen.
    """

    current: int
    next: int
    score: float
    length: int
    first_probability: float = float("nan")
    replaced: bool = False


class PathPlanner:
    """oHMM-PA path planner over a fitted HMM.

    Parameters
    ----------
    model : object
        Anything with ``transmat_`` (N, N), ``means_`` (N, D) and ``covariances_`` (N, D, D) full
        covariances, e.g. the key-point :class:`~netlfd.models.GaussianHMM`.
    final_states : sequence of int
        The L final states (criterion 1).
    n_demos : int
        L, the number of demonstrations (Eq. 6-7).
    method : {"greedy", "exact"}
        The paper's depth-first search or the breadth-first shortest-path variant.
    threshold : float
        Transitions below this probability are ignored and replaced by nearest states (criterion 5).
    m_offset : int
        The "-3" of Eq. 6.
    n_candidates, n_history : int or None
        Override M and H of Eq. 6-7 (None: from Eq. 6-7).
    distance_scale : ndarray of shape (D,) or None
        Means are divided by this before the Euclidean distances of criterion 5; None takes the largest
        absolute value of each variable over the means (the normalisation of Eq. 1 applied to the states).
    max_expansions : int
        Bound of the greedy depth-first search per first candidate.
    fill : {"always", "dead_end"}
        Criterion 5 as the paper states it (fill every state's candidates up to M with nearest states,
        Eq. 8), or only where no transition above the threshold is left (beyond the paper: with many
        states, M is large and fillers of probability 0.001 (M - k) outbid the learned transitions).
    coarse_covariance : ndarray of shape (D, D) or None
        Beyond the paper: a covariance added to every state's in Eq. 5 only
        (s_c = argmax_i N(d | mu_i, Sigma_i + Sigma_coarse)), e.g. the known demonstration-to-trial spread
        of the coarse stage's bottleneck error, so that states narrower than the offset between a
        demonstration and the trial cannot leave one broad state the most likely everywhere. None: the
        paper's Eq. 5.
    """

    def __init__(
        self,
        model: Any,
        final_states: Sequence[int],
        n_demos: int,
        method: Literal["greedy", "exact"] = "greedy",
        threshold: float = 1e-3,
        m_offset: int = 3,
        n_candidates: int | None = None,
        n_history: int | None = None,
        distance_scale: np.ndarray | None = None,
        max_expansions: int = 2_000,
        fill: Literal["always", "dead_end"] = "always",
        coarse_covariance: np.ndarray | None = None,
    ) -> None:
        if method not in ("greedy", "exact"):
            raise ValueError(f"method must be 'greedy' or 'exact', got {method!r}")
        if fill not in ("always", "dead_end"):
            raise ValueError(f"fill must be 'always' or 'dead_end', got {fill!r}")
        if not (isinstance(threshold, (int, float, np.number)) and 0.0 <= threshold < 1.0):
            raise ValueError(f"threshold must be a transition probability in [0, 1), got {threshold!r}")
        for name, value, low in (
            ("n_demos", n_demos, 1),
            ("m_offset", m_offset, 0),
            ("max_expansions", max_expansions, 1),
            ("n_candidates", n_candidates, 1),
            ("n_history", n_history, 0),
        ):
            if value is None and name in ("n_candidates", "n_history"):
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} must be an integer of at least {low}, got {value!r}")
        for name in ("transmat_", "means_", "covariances_"):
            if not hasattr(model, name):
                raise ValueError(f"model has no {name}: fit it first")
        self.fill = fill
        self._fill_code = 0 if fill == "always" else 1
        transmat = np.ascontiguousarray(model.transmat_, dtype=np.float64)
        means = np.ascontiguousarray(model.means_, dtype=np.float64)
        covs = np.asarray(model.covariances_, dtype=np.float64)
        n_states = transmat.shape[0]
        if transmat.shape != (n_states, n_states):
            raise ValueError(f"transmat_ must be square, got shape {transmat.shape}")
        if means.shape[0] != n_states or covs.shape != (n_states, means.shape[1], means.shape[1]):
            raise ValueError(
                f"means_ {means.shape} and covariances_ {covs.shape} do not match {n_states} states"
            )
        for name, arr in (("transmat_", transmat), ("means_", means), ("covariances_", covs)):
            if not np.isfinite(arr).all():
                raise ValueError(f"model {name} has non-finite values")
        if (transmat < 0).any():
            raise ValueError("model transmat_ must hold non-negative transition probabilities")
        raw = np.asarray(final_states)
        if raw.dtype.kind not in "iu" and not (raw.dtype.kind == "f" and np.all(raw == np.round(raw))):
            raise ValueError(f"final_states must be state indices (integers), got {final_states!r}")
        finals = raw.astype(np.intp).ravel()
        if finals.size == 0 or finals.min() < 0 or finals.max() >= n_states:
            raise ValueError(f"final_states must be non-empty indices below {n_states}, got {finals}")
        self.method = method
        self.threshold = float(threshold)
        self.n_demos = int(n_demos)
        self.n_states = n_states
        self.m = (
            path_consideration_size(n_states, n_demos, m_offset)
            if n_candidates is None
            else int(n_candidates)
        )
        self.h = history_size(n_states, n_demos) if n_history is None else int(n_history)
        if self.m < 1 or self.h < 0:
            raise ValueError(f"need M >= 1 and H >= 0, got M={self.m}, H={self.h}")
        self.max_expansions = int(max_expansions)
        self.transmat = transmat
        self.means = means
        self.is_final = np.zeros(n_states, dtype=np.bool_)
        self.is_final[finals] = True
        self.final_states = finals
        if distance_scale is None:
            distance_scale = np.max(np.abs(means), axis=0)
        scale = np.where(np.asarray(distance_scale, dtype=np.float64) > 0, distance_scale, 1.0)
        z = means / scale
        dist = np.linalg.norm(z[:, None, :] - z[None, :, :], axis=-1)
        self._order_dist = np.ascontiguousarray(np.argsort(dist, axis=1, kind="stable"))
        self._order_prob = np.ascontiguousarray(np.argsort(-transmat, axis=1, kind="stable"))
        if coarse_covariance is not None:
            extra = np.asarray(coarse_covariance, dtype=np.float64)
            if extra.shape != covs.shape[1:] or not np.isfinite(extra).all():
                raise ValueError(
                    f"coarse_covariance must be a finite {covs.shape[1:]} matrix, got shape {extra.shape}"
                )
            if not np.allclose(extra, extra.T) or np.linalg.eigvalsh(extra).min() < -1e-12:
                raise ValueError("coarse_covariance must be symmetric positive semi-definite")
            covs = covs + extra
        #: The covariances Eq. 5 uses (the model's, plus ``coarse_covariance`` if given), (N, D, D).
        self.eq5_covariances = covs
        chol = np.linalg.cholesky(covs)
        eye = np.broadcast_to(np.eye(means.shape[1]), covs.shape)
        self._prec_chol = np.ascontiguousarray(np.linalg.solve(chol, eye))
        logdet = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
        self._log_norm = -0.5 * (means.shape[1] * np.log(2.0 * np.pi) + logdet)
        self._history: deque[int] = deque(maxlen=self.h) if self.h > 0 else deque(maxlen=0)
        self.reset()

    @property
    def history(self) -> list[int]:
        """The state history, oldest first."""
        return list(self._history)

    def reset(self, history: Sequence[int] = ()) -> None:
        """Forget the state history (optionally start from a given one, oldest first)."""
        self._history.clear()
        for s in history:
            self._push(int(s))
        self.last_decision_: PlanDecision | None = None

    def remember(self, state: int) -> None:
        """Put a state in the history even if it is final (a target found unreachable)."""
        self._append(int(state))

    def forget_finals(self) -> None:
        """Take remembered final states out of the history again."""
        kept = [s for s in self._history if not self.is_final[s]]
        self._history.clear()
        self._history.extend(kept)

    def _append(self, state: int) -> None:
        # the history holds H distinct states, the most recently seen last
        if self.h == 0:
            return
        if state in self._history:
            self._history.remove(state)
        self._history.append(state)

    def _push(self, state: int) -> None:
        if not self.is_final[state]:
            self._append(state)

    def current_state(self, observation: np.ndarray) -> int:
        """s_c = argmax_i N(d | mu_i, Sigma_i) (Eq. 5), in log space.

        Parameters
        ----------
        observation : ndarray, shape (D,)
            d_t in the bottleneck frame.
        """
        x = np.asarray(observation, dtype=np.float64)
        if x.shape != (self.means.shape[1],) or not np.all(np.isfinite(x)):
            raise ValueError(
                f"observation must be a finite ({self.means.shape[1]},) vector, got {x.shape}: {x}"
            )
        return int(_kernels.current_state(x, self.means, self._prec_chol, self._log_norm))

    def plan(self, current: int, leave_final: bool = False) -> PlanDecision:
        """Best next state from ``current`` under the present history, without updating it.

        A final ``current`` state is kept (the goal is reached) unless ``leave_final``: then paths to
        the other final states are searched as from any state (the executor's way out when the
        robot is stuck in a final state's region without reaching its pose).
        """
        if (
            isinstance(current, bool)
            or not isinstance(current, (int, np.integer))
            or not (0 <= current < self.n_states)
        ):
            raise ValueError(f"current must be a state index in [0, {self.n_states}), got {current!r}")
        if self.is_final[current] and not leave_final:
            return PlanDecision(current=current, next=current, score=0.0, length=0)
        excluded = np.zeros(self.n_states, dtype=np.bool_)
        if self._history:
            excluded[np.fromiter(self._history, dtype=np.intp)] = True
        graph = (
            current,
            self.transmat,
            self._order_prob,
            self._order_dist,
            self.is_final,
            excluded,
            self.m,
            self.threshold,
            self._fill_code,
        )
        if self.method == "greedy":
            best, score, length = _kernels.greedy_plan(*graph, self.max_expansions)
        else:
            best, score, length = _kernels.exact_plan(*graph)
        if best < 0:
            return PlanDecision(current=current, next=current, score=np.inf, length=0)
        return PlanDecision(
            current=current,
            next=int(best),
            score=float(score),
            length=int(length),
            first_probability=float(length / score),
            replaced=bool(self.transmat[current, best] < self.threshold),
        )

    def decide(self, current: int, leave_final: bool = False) -> int:
        """One decision from a known current state: plan, then record s_c and s_n in the history."""
        return self.commit(self.plan(current, leave_final))

    def commit(self, decision: PlanDecision) -> int:
        """Record a decision of :meth:`plan` made under the present history: s_c and s_n go into the
        history, the decision becomes ``last_decision_``; returns s_n.

        For a caller that has already planned to look at the score (the executor tests whether any path is
        left): committing that plan is :meth:`decide` without searching the same graph a second time.
        """
        self._push(decision.current)
        self._push(decision.next)
        self.last_decision_ = decision
        return decision.next

    def next_state(self, observation: np.ndarray) -> int:
        """One decision from an observation: s_c by Eq. 5, then :meth:`decide`."""
        return self.decide(self.current_state(observation))
