"""The NetLfD letter-writing study (Sec. V-A): weighted learning of the letter "C" from teleoperated
demonstrations, reproduction on the simulated follower, and the statistics of Fig. 7 and Fig. 11.

Per participant (a seeded operator of :class:`netlfd.teleop.Participant`) and experiment:

``constant``
    One demonstration per constant delay 0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5 s (all of them for the Fig. 4
    scatter of demonstration error against metric); the four of 0.2-0.5 s are learned, with one weight
    per demonstration.
``time_varying``
    Three demonstrations under the sinusoidal delay 0.15-0.45 s (period 15 s, phase 0.7 pi apart),
    weighted per 1 s block.

Learning (one model pair per participant, experiment and method): a WHSMM of ``(x, y, x', y')`` for
``P(x'; x)`` and one of ``(x, y, F_z)`` for ``P(F_z; x)``, on the contact phase of each demonstration at
``rate_hz`` (standardised per dimension with weighted statistics, covariance floor relative to the
spread), the number of states chosen by a weighted BIC (the log-likelihood of each demonstration counted
with its mean weight, the sample count the weighted one, so that a zero-weighted demonstration is exactly
absent). The GMR uses the states' weighted occupancies as priors; the HSMM durations are not used by the
reproduction. Methods: ``no_weight`` (classic HSMM), ``hssim``, ``force_rmse_lf``, ``one_minus_rate``,
``delay_w``, ``oracle`` (position-RMSE weights for the motion model, force-RMSE weights for the force
model) and, for constant delay, ``lowest_delay_demo``: the demonstration with the lowest delay itself,
scored as it was recorded (the paper's "lowest delay demo error").

Reproduction: the velocity field ``E[x' | x]`` (GMR) is integrated (RK4) from the weighted mean start point
until the weighted mean end point is reached (or 1.5 times the weighted mean duration), the desired force
is ``E[F_z | x_d]``; the simulated follower (:class:`netlfd.envs.follower.WritingFollower`) tracks it at
1 kHz with position control in X-Y and direct force control in Z (Eq. 11,
:class:`netlfd.control.force.DirectForceController`, gains :class:`ReproductionGains`), starting at rest at
the learned first contact point. Scores: closest-point position RMSE (cm) and force
RMSE (N) against the reference letter (:func:`netlfd.quality.evaluate_trajectory`).
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import h5py
import numpy as np

from netlfd.studies.runner import prepare_folder, run_units

__all__ = [
    "METHODS",
    "METHOD_TITLES",
    "EXPERIMENTS",
    "LetterStudyConfig",
    "LetterSkill",
    "ReproductionGains",
    "fit_skill",
    "reproduce",
    "run_unit",
    "run_letter_study",
]

METHODS = (
    "no_weight",
    "lowest_delay_demo",
    "hssim",
    "force_rmse_lf",
    "one_minus_rate",
    "delay_w",
    "oracle",
)
METHOD_TITLES = {
    "no_weight": "No-Weight",
    "lowest_delay_demo": "Lowest-delay demo",
    "hssim": "HSSIM",
    "force_rmse_lf": "ForceRMSE_LF",
    "one_minus_rate": "1-RATE",
    "delay_w": "Delay_w",
    "oracle": "Oracle",
}
#: The proposed weight metrics (the paper's "weighted methods"; Oracle is a benchmark).
WEIGHT_METRICS = ("hssim", "force_rmse_lf", "one_minus_rate", "delay_w")
EXPERIMENTS = ("constant", "time_varying")
#: Methods that need one constant delay per demonstration.
CONSTANT_ONLY = ("lowest_delay_demo",)

# -- the paper's numbers, for comparison in the report only ----------------------------------------------
#: Table II (one participant, constant delay): position RMSE (cm), force RMSE (N).
PAPER_TABLE_II = {
    "no_weight": (0.33, 1.97),
    "lowest_delay_demo": (0.30, 1.92),
    "hssim": (0.11, 1.43),
    "force_rmse_lf": (0.15, 1.40),
    "one_minus_rate": (0.13, 1.45),
    "delay_w": (0.26, 1.51),
    "oracle": (0.10, 1.35),
}
#: Table III (one participant, time-varying delay).
PAPER_TABLE_III = {
    "no_weight": (0.42, 0.97),
    "hssim": (0.28, 0.55),
    "force_rmse_lf": (0.29, 0.48),
    "one_minus_rate": (0.28, 0.61),
    "delay_w": (0.30, 0.85),
    "oracle": (0.21, 0.44),
}
#: Largest mean improvement of a weighted method over No-Weight, % (position, force).
PAPER_IMPROVEMENT = {"constant": (34.0, 42.0), "time_varying": (30.0, 41.0)}
#: ANOVA over methods: (df_between, df_within, F) for position and force.
PAPER_ANOVA = {
    "constant": {"position": (6, 119, 6.78), "force": (6, 119, 6.0)},
    "time_varying": {"position": (5, 102, 8.05), "force": (5, 102, 5.54)},
}
#: Correlation of demonstration error with each metric, constant delay (Sec. V-A): force; position
#: magnitudes lie in [0.5, 0.55] for all metrics.
PAPER_CORRELATION_FORCE = {"hssim": -0.67, "force_rmse_lf": 0.80, "one_minus_rate": -0.52, "delay_w": 0.47}

_MOTION = [0, 1, 3, 4]  # x, y, vx, vy of Recording.demonstration
_FORCE = [0, 1, 6]  # x, y, f_n


@dataclass(frozen=True)
class ReproductionGains:
    """Gains of Eq. 11 on the follower (chosen within the Touch's renderable limits).

    Attributes
    ----------
    kp : float
        ``K^P`` in X-Y, N/m (the CHAI3D Touch stiffness limit).
    kv : float
        ``K^V`` in X-Y, N s/m (the CHAI3D Touch damping limit).
    kv_z : float
        ``K^V`` in Z (damping of the force loop), N s/m.
    kpf : float
        ``K^PF`` in Z (dimensionless).
    kif : float
        ``K^IF`` in Z, 1/s.
    integral_limit : float
        Anti-windup bound of the force-error integral, N s.
    hold_s : float
        Time the last desired sample is held after the end of the trajectory, s.
    """

    kp: float = 400.0
    kv: float = 4.0
    kv_z: float = 3.0
    kpf: float = 0.5
    kif: float = 20.0
    integral_limit: float = 0.2
    hold_s: float = 0.2


@dataclass
class LetterStudyConfig:
    """Everything that determines the study's results (stored in the results folder).

    Attributes
    ----------
    participants : int
        Number of participants (indices 0..participants-1 of the population ``seed``).
    seed : int
        Population and demonstration seed.
    methods : list of str
        Subset of :data:`METHODS`.
    experiments : list of str
        Subset of :data:`EXPERIMENTS`.
    learn_delays : list of float
        Constant delays of the learned demonstrations, s.
    scatter_delays : list of float
        Further constant delays recorded only for the Fig. 4 scatter, s.
    n_time_varying : int
        Demonstrations under the time-varying delay.
    block_s : float
        Block length of the time-varying weights, s.
    rate_hz : float
        Sample rate of the learning data, Hz.
    n_states : list of int
        BIC candidates for the number of HSMM states.
    n_iter : int
        EM iterations cap.
    example_participant : int
        Participant shown in the example figures and tables.
    gains : dict
        :class:`ReproductionGains` fields.
    """

    participants: int = 18
    seed: int = 0
    methods: list[str] = field(default_factory=lambda: list(METHODS))
    experiments: list[str] = field(default_factory=lambda: list(EXPERIMENTS))
    learn_delays: list[float] = field(default_factory=lambda: [0.2, 0.3, 0.4, 0.5])
    scatter_delays: list[float] = field(default_factory=lambda: [0.0, 0.05, 0.1])
    n_time_varying: int = 3
    block_s: float = 1.0
    rate_hz: float = 20.0
    n_states: list[int] = field(default_factory=lambda: [4, 6, 8, 10, 12])
    n_iter: int = 50
    example_participant: int = 0
    gains: dict = field(default_factory=lambda: asdict(ReproductionGains()))

    def check(self) -> None:
        """Refuse an unknown method or experiment, or an empty study."""
        for m in self.methods:
            if m not in METHODS:
                raise ValueError(f"unknown method {m!r}; choose from {METHODS}")
        for e in self.experiments:
            if e not in EXPERIMENTS:
                raise ValueError(f"unknown experiment {e!r}; choose from {EXPERIMENTS}")
        if self.participants < 1:
            raise ValueError(f"participants must be at least 1, got {self.participants}")
        if not self.methods or not self.experiments:
            raise ValueError("the study needs at least one method and one experiment")
        if len(self.learn_delays) < 2:
            raise ValueError(f"learn_delays needs at least 2 delays, got {self.learn_delays}")
        if not 0 <= self.example_participant < self.participants:
            raise ValueError(
                f"example_participant {self.example_participant} is not one of the "
                f"{self.participants} participants"
            )
        ReproductionGains(**self.gains)


# -- learning ------------------------------------------------------------------------------------------
class _ConditionalMean:
    """``E[x_out | x_in]`` of a fitted Gaussian-state model, precomputed for fast single-point queries.

    The same conditional mean as :meth:`netlfd.models.GMR.predict` (responsibilities normalised in log
    space), with the per-state regressions and Cholesky factors computed once.
    """

    def __init__(self, model, in_dims: list[int], out_dims: list[int]) -> None:
        mu, cov = model.means_, model.covariances_
        self.mu_in = mu[:, in_dims]
        s_ii = cov[:, in_dims][:, :, in_dims]
        s_oi = cov[:, out_dims][:, :, in_dims]
        self.gain = np.linalg.solve(s_ii, s_oi.transpose(0, 2, 1)).transpose(0, 2, 1)
        self.offset = mu[:, out_dims] - np.einsum("koi,ki->ko", self.gain, self.mu_in)
        chol = np.linalg.cholesky(s_ii)
        self.chol_inv = np.linalg.inv(chol)
        log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
        self.log_prior = np.log(np.maximum(model.mixture_weights_, 1e-300)) - 0.5 * log_det

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Conditional means (N, n_out) for inputs (N, n_in)."""
        z = np.einsum("kij,nkj->nki", self.chol_inv, x[:, None, :] - self.mu_in[None])
        log_h = self.log_prior[None] - 0.5 * np.einsum("nki,nki->nk", z, z)
        log_h -= log_h.max(axis=1, keepdims=True)
        h = np.exp(log_h)
        h /= h.sum(axis=1, keepdims=True)
        out = np.einsum("koi,ni->nko", self.gain, x) + self.offset[None]
        return np.einsum("nk,nko->no", h, out)


def _weighted_bic(model, seqs: list[np.ndarray], weights: list[np.ndarray]) -> float:
    """BIC with each demonstration's log-likelihood counted with its mean weight (max weight 1)."""
    top = max(float(w.max()) for w in weights)
    log_lik, n_eff = 0.0, 0.0
    for x, w in zip(seqs, weights, strict=True):
        wbar = float(w.mean()) / top
        if wbar > 0:
            log_lik += wbar * model.score([x])
            n_eff += float(w.sum()) / top
    return -2.0 * log_lik + model.n_parameters() * np.log(n_eff)


def fit_whsmm(
    seqs: list[np.ndarray],
    weights: list[np.ndarray],
    candidates,
    n_iter: int,
    random_state: int,
    reg_covar: float = 1e-3,
):
    """WHSMM with the number of states of lowest weighted BIC.

    The data are standardised per dimension (weighted mean and standard deviation) before fitting, so that
    ``reg_covar`` is relative to each dimension's spread (positions in m, velocities in m/s and forces in N
    differ by orders of magnitude; an absolute floor either swamps positions or leaves a state whose pen
    stood still with a near-singular position covariance, whose GMR regression then has huge gains). The
    returned model is mapped back to SI units.

    Parameters
    ----------
    seqs : list of ndarray, shape (T_m, D)
    weights : list of ndarray, shape (T_m,)
    candidates : iterable of int
    n_iter : int
    random_state : int
    reg_covar : float
        Covariance floor in standardised units (variance relative to the data's).

    Returns
    -------
    model : netlfd.models.HSMM
    scores : dict of int to float
        Weighted BIC per candidate (standardised data).
    """
    from netlfd.models import HSMM

    stacked, w = np.concatenate(seqs), np.concatenate(weights)
    if not w.any():
        raise ValueError("fit_whsmm: every sample has weight 0")
    centre = np.average(stacked, axis=0, weights=w)
    scale = np.sqrt(np.average((stacked - centre) ** 2, axis=0, weights=w))
    scale = np.where(scale > 0, scale, 1.0)
    z = [(x - centre) / scale for x in seqs]
    best, best_score, scores = None, np.inf, {}
    n_weighted = sum(int(np.count_nonzero(w)) for w in weights)
    for k in candidates:
        if int(k) > n_weighted:
            continue
        model = HSMM(n_states=int(k), reg_covar=reg_covar, n_iter=n_iter, random_state=random_state)
        model.fit(z, sample_weight=weights)
        scores[int(k)] = _weighted_bic(model, z, weights)
        if scores[int(k)] < best_score:
            best, best_score = model, scores[int(k)]
    if best is None:
        raise ValueError(f"fit_whsmm: no candidate number of states fits {n_weighted} weighted samples")
    best.means_ = centre + best.means_ * scale
    best.covariances_ = best.covariances_ * np.outer(scale, scale)
    return best, scores


@dataclass
class LetterSkill:
    """The learned letter: models of ``P(x'; x)`` and ``P(F_z; x)`` and where the letter starts and ends.

    Attributes
    ----------
    motion, force : netlfd.models.HSMM
        Over ``(x, y, x', y')`` (m, m/s) and ``(x, y, F_z)`` (m, N).
    start : ndarray, shape (3,)
        Weighted mean first contact sample (x, y, z), m.
    goal : ndarray, shape (2,)
        Weighted mean last contact sample (x, y), m.
    n_steps : int
        Weighted mean contact duration in samples at ``rate_hz``.
    rate_hz : float
    bic_motion, bic_force : dict of int to float
    """

    motion: object
    force: object
    start: np.ndarray
    goal: np.ndarray
    n_steps: int
    rate_hz: float
    bic_motion: dict
    bic_force: dict


def _weighted_mean(values: list[np.ndarray], weights: list[np.ndarray]) -> np.ndarray:
    w = np.array([float(np.mean(x)) for x in weights])
    return np.average(np.asarray(values, dtype=float), axis=0, weights=w)


def fit_skill(
    demos: list[np.ndarray],
    motion_weights: list[np.ndarray] | None = None,
    force_weights: list[np.ndarray] | None = None,
    *,
    rate_hz: float,
    n_states=(4, 6, 8, 10, 12),
    n_iter: int = 50,
    random_state: int = 0,
) -> LetterSkill:
    """Learn the letter from demonstrations with per-sample weights.

    Parameters
    ----------
    demos : list of ndarray, shape (T_m, 7)
        Contact phase of each demonstration at ``rate_hz``, columns of
        :data:`netlfd.teleop.DEMONSTRATION_COLUMNS` (x y z vx vy vz f_n; m, m/s, N).
    motion_weights, force_weights : list of ndarray, shape (T_m,), optional
        Weights of the motion and of the force model (default: all ones).
    rate_hz : float
    n_states : iterable of int
        BIC candidates.
    n_iter : int
    random_state : int
    """
    if not demos:
        raise ValueError("fit_skill: no demonstrations")
    for m, d in enumerate(demos):
        d = np.asarray(d)
        if d.ndim != 2 or d.shape[1] != 7 or len(d) < 2:
            raise ValueError(f"fit_skill: demonstration {m} has shape {d.shape}, expected (T >= 2, 7)")
        bad = np.flatnonzero(~np.isfinite(d).all(axis=1))
        if bad.size:
            raise ValueError(f"fit_skill: demonstration {m} has a non-finite value at sample {bad[0]}")
    ones = [np.ones(len(d)) for d in demos]
    wm = ones if motion_weights is None else [np.asarray(w, dtype=float) for w in motion_weights]
    wf = ones if force_weights is None else [np.asarray(w, dtype=float) for w in force_weights]
    for name, ws in (("motion_weights", wm), ("force_weights", wf)):
        if len(ws) != len(demos) or any(w.shape != (len(d),) for w, d in zip(ws, demos, strict=True)):
            raise ValueError(f"fit_skill: {name} must hold one (T_m,) array per demonstration")
    motion, bic_m = fit_whsmm([d[:, _MOTION] for d in demos], wm, n_states, n_iter, random_state)
    force, bic_f = fit_whsmm([d[:, _FORCE] for d in demos], wf, n_states, n_iter, random_state)
    return LetterSkill(
        motion=motion,
        force=force,
        start=_weighted_mean([d[0, :3] for d in demos], wm),
        goal=_weighted_mean([d[-1, :2] for d in demos], wm),
        n_steps=int(round(float(_weighted_mean([float(len(d)) for d in demos], wm)))),
        rate_hz=float(rate_hz),
        bic_motion=bic_m,
        bic_force=bic_f,
    )


# -- reproduction --------------------------------------------------------------------------------------
def desired_trajectory(
    skill: LetterSkill, goal_tolerance: float = 1e-3, max_factor: float = 1.5, substeps: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate the learned velocity field from the start; the desired force along the way.

    Integration (classical Runge-Kutta, ``substeps`` steps per sample at ``skill.rate_hz``) stops once
    the path has come within 1 cm of the goal and either reaches ``goal_tolerance`` or starts moving away
    from it, or after ``max_factor`` times the demonstrated duration.

    Returns
    -------
    positions : ndarray, shape (N, 2)
        Desired x, y, m.
    velocities : ndarray, shape (N, 2)
        Desired x', y', m/s.
    forces : ndarray, shape (N,)
        Desired normal force, N.
    """
    field_v = _ConditionalMean(skill.motion, [0, 1], [2, 3])
    field_f = _ConditionalMean(skill.force, [0, 1], [2])
    dt = 1.0 / (skill.rate_hz * substeps)
    x = skill.start[:2].copy()
    xs, vs = [], []
    best = np.inf
    for _ in range(int(np.ceil(max_factor * skill.n_steps))):
        v = field_v(x[None])[0]
        xs.append(x.copy())
        vs.append(v)
        dist = float(np.linalg.norm(x - skill.goal))
        if best < 0.01 and (dist <= goal_tolerance or dist > best):
            break
        best = min(best, dist)
        for _ in range(substeps):
            # classical Runge-Kutta: explicit Euler spirals outwards on the curved letter by ~mm
            k1 = field_v(x[None])[0]
            k2 = field_v((x + 0.5 * dt * k1)[None])[0]
            k3 = field_v((x + 0.5 * dt * k2)[None])[0]
            k4 = field_v((x + dt * k3)[None])[0]
            x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    pos = np.asarray(xs)
    return pos, np.asarray(vs), np.maximum(field_f(pos)[:, 0], 0.0)


def reproduce(skill: LetterSkill, task=None, gains: ReproductionGains | None = None) -> dict[str, np.ndarray]:
    """Execute the skill on the simulated follower at 1 kHz (Eq. 11: X-Y position, Z direct force).

    Returns
    -------
    dict
        ``positions`` (T, 3) m and ``forces`` (T,) N of the follower (normal force), ``desired_positions``
        (N, 2) m and ``desired_forces`` (N,) N at ``skill.rate_hz``.
    """
    from netlfd.control.force import DirectForceController
    from netlfd.envs.follower import WritingFollower
    from netlfd.envs.writing import WritingTask

    task = WritingTask() if task is None else task
    gains = ReproductionGains() if gains is None else gains
    pos, vel, frc = desired_trajectory(skill)
    follower = WritingFollower(task)
    dt = follower.dt
    t_in = np.arange(len(pos)) / skill.rate_hz
    n = int(round(t_in[-1] / dt)) + 1
    t = np.arange(n) * dt
    xd = np.column_stack([np.interp(t, t_in, pos[:, i]) for i in range(2)] + [np.full(n, skill.start[2])])
    vd = np.column_stack([np.interp(t, t_in, vel[:, i]) for i in range(2)] + [np.zeros(n)])
    fd = np.zeros((n, 3))
    fd[:, 2] = -np.interp(t, t_in, frc)  # pressing on the surface is a force along -z
    controller = DirectForceController(
        dt,
        stiffness=[gains.kp, gains.kp, 0.0],
        damping=[gains.kv, gains.kv, gains.kv_z],
        force_gain=[0.0, 0.0, gains.kpf],
        force_integral_gain=[0.0, 0.0, gains.kif],
        integral_limit=gains.integral_limit,
    )
    controller.reset(xd, fd, vd)
    obs = follower.reset(skill.start)
    n_total = n + int(round(gains.hold_s / dt))
    xs = np.empty((n_total, 3))
    fs = np.empty(n_total)
    for k in range(n_total):
        xs[k], fs[k] = follower.x_, obs.normal_force
        obs = follower.step(controller.step(obs))
    return {"positions": xs, "forces": fs, "desired_positions": pos, "desired_forces": frc}


# -- one work unit -------------------------------------------------------------------------------------
def simulate_demonstrations(cfg: LetterStudyConfig, participant: int, experiment: str) -> tuple[list, list]:
    """The teleoperated demonstrations of one participant in one experiment.

    The participant performs its whole session (warm-up, the constant-delay block, then the time-varying
    block, each in its own random order, the delay belief carried from trial to trial); the experiment's
    block is returned.

    Returns
    -------
    learned : list of Recording
        The demonstrations that are learned (constant: ``learn_delays``, in delay order; time-varying: all).
    scored : list of Recording
        Every demonstration of the block (constant: also ``scatter_delays``), for the demonstration scatter.
    """
    from netlfd.envs.writing import WritingTask
    from netlfd.teleop import simulate_protocol

    delays = tuple(float(d) for d in (*cfg.learn_delays, *cfg.scatter_delays))
    recs = simulate_protocol(
        WritingTask(),
        participant,
        delays=delays,
        n_time_varying=cfg.n_time_varying,
        seed=cfg.seed * 1000 + participant,
        population_seed=cfg.seed,
        experiments=(experiment,),
    )
    if experiment == "constant":
        by_delay = {float(r.label[1:]): r for r in recs}
        learned = [by_delay[float(d)] for d in cfg.learn_delays]
        return learned, learned + [by_delay[float(d)] for d in cfg.scatter_delays]
    recs = sorted(recs, key=lambda r: r.label)
    return recs, recs


def method_weights(table, method: str, recordings: list, rate_hz: float):
    """Motion and force per-sample weights of ``method`` (None: unweighted), aligned with the contact
    phase of each ``Recording.demonstration(rate_hz, "contact")``."""
    if method == "no_weight":
        return None, None
    if method == "oracle":
        return (
            table.per_sample("oracle_position", recordings, rate_hz, "contact"),
            table.per_sample("oracle_force", recordings, rate_hz, "contact"),
        )
    w = table.per_sample(method, recordings, rate_hz, "contact")
    return w, w


def _errors(task, positions: np.ndarray, forces: np.ndarray) -> dict[str, float]:
    from netlfd.quality import evaluate_trajectory

    pos, frc = evaluate_trajectory(task, positions, forces)
    return {"position_rmse_cm": 100.0 * pos, "force_rmse_n": frc}


def _write_trajectories(path: Path, demos: dict, reproductions: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".h5.tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["columns"] = "x (m), y (m), f_n (N); 100 Hz"
        g = f.create_group("demos")
        for label, arr in demos.items():
            g.create_dataset(label, data=arr)
        g = f.create_group("reproductions")
        for method, arr in reproductions.items():
            g.create_dataset(method, data=arr)
    tmp.replace(path)


def trajectory_path(out: Path, participant: int, experiment: str) -> Path:
    """HDF5 file of a unit's demonstrations and reproductions."""
    return Path(out) / "trajectories" / f"p{participant:02d}_{experiment}.h5"


def run_unit(unit: dict, out: str, config: dict) -> dict:
    """One participant in one experiment: demonstrations, weights, every method's model and reproduction.

    Parameters
    ----------
    unit : dict
        ``{"participant": int, "experiment": "constant" | "time_varying"}``.
    out : str
        Results folder (the unit's trajectories are written to :func:`trajectory_path`).
    config : dict
        :class:`LetterStudyConfig` fields.

    Returns
    -------
    dict
        ``methods``: per method position RMSE (cm), force RMSE (N) and the chosen numbers of states;
        ``demos``: per recorded demonstration its delay, errors and raw metric values; ``weights``: per
        metric the demonstration weights of the learned demonstrations.
    """
    from threadpoolctl import threadpool_limits

    # k-means and BLAS on a few hundred samples gain nothing from threads; under joblib's process workers
    # their thread pools would only oversubscribe the cores
    with threadpool_limits(limits=1):
        return _run_unit(unit, Path(out), LetterStudyConfig(**config))


def _run_unit(unit: dict, out: Path, cfg: LetterStudyConfig) -> dict:
    from netlfd.envs.writing import WritingTask
    from netlfd.quality import weight_table

    p, experiment = int(unit["participant"]), unit["experiment"]
    task = WritingTask()
    gains = ReproductionGains(**cfg.gains)
    learned, scored = simulate_demonstrations(cfg, p, experiment)
    block = None if experiment == "constant" else cfg.block_s
    table = weight_table(learned, block_s=block)
    raw = weight_table(scored, block_s=None).raw if experiment == "constant" else table.raw
    demos_out = []
    for i, rec in enumerate(scored):
        entry = {"label": rec.label, "delay_s": rec.mean_delay(), "learned": i < len(learned)}
        entry.update(_errors(task, rec["x_f"], rec["f_n"]))
        entry["raw"] = {
            m: float(np.nanmean(v[i])) if np.isfinite(v[i]).any() else None for m, v in raw.items()
        }
        demos_out.append(entry)
    data = [rec.demonstration(cfg.rate_hz, "contact") for rec in learned]
    results, reproductions = {}, {}
    for method in cfg.methods:
        if method in CONSTANT_ONLY:
            if experiment != "constant":
                continue
            best = int(np.argmin([rec.mean_delay() for rec in learned]))
            results[method] = _errors(task, learned[best]["x_f"], learned[best]["f_n"])
            continue
        wm, wf = method_weights(table, method, learned, cfg.rate_hz)
        skill = fit_skill(
            data, wm, wf, rate_hz=cfg.rate_hz, n_states=cfg.n_states, n_iter=cfg.n_iter, random_state=cfg.seed
        )
        rep = reproduce(skill, task, gains)
        results[method] = {
            **_errors(task, rep["positions"], rep["forces"]),
            "n_states_motion": int(skill.motion.n_states),
            "n_states_force": int(skill.force.n_states),
        }
        step = max(1, int(round(0.01 / 1e-3)))
        reproductions[method] = np.column_stack([rep["positions"][::step, :2], rep["forces"][::step]])
    demos_h5 = {rec.label: rec.demonstration(100.0, "contact")[:, _FORCE] for rec in scored}
    _write_trajectories(trajectory_path(out, p, experiment), demos_h5, reproductions)
    weights = {m: [float(x) for x in table.demonstration_weights(m)] for m in table.weights}
    return {"methods": results, "demos": demos_out, "weights": weights}


# -- the study -----------------------------------------------------------------------------------------
def study_units(cfg: LetterStudyConfig) -> list[dict]:
    """The work units: one per experiment and participant."""
    return [{"participant": p, "experiment": e} for e in cfg.experiments for p in range(cfg.participants)]


def result_rows(records: list[dict]) -> list[dict]:
    """One row per experiment, participant and method (the contents of ``results.csv``)."""
    rows = []
    for rec in records:
        unit = rec["unit"]
        for method, res in rec["result"]["methods"].items():
            rows.append(
                {
                    "experiment": unit["experiment"],
                    "participant": unit["participant"],
                    "method": method,
                    "position_rmse_cm": res["position_rmse_cm"],
                    "force_rmse_n": res["force_rmse_n"],
                    "n_states_motion": res.get("n_states_motion", ""),
                    "n_states_force": res.get("n_states_force", ""),
                }
            )
    return rows


def run_letter_study(
    cfg: LetterStudyConfig,
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> Path:
    """Run (or resume) the study; write ``results.csv``, ``stats.csv``, ``report.md`` and figures.

    Returns
    -------
    Path
        The report.
    """
    from netlfd.plots.letter import write_figures

    cfg.check()
    out = Path(out)
    config = asdict(cfg)
    prepare_folder(out, config)  # refuse another configuration before any work
    records = run_units(
        partial(run_unit, out=str(out.resolve()), config=config),
        study_units(cfg),
        out,
        config,
        workers=workers,
        scheduler=scheduler,
        description="letter participants",
        progress=progress,
    )
    rows = result_rows(records)
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    analysis = analyse(cfg, records, rows)
    write_stats(out, analysis)
    (out / "analysis.json").write_text(json.dumps(analysis, indent=1))
    figures = write_figures(out, cfg, records, rows)
    return write_report(out, cfg, records, rows, analysis, figures)


# -- statistics and report -----------------------------------------------------------------------------
MEASURES = {"position_rmse_cm": "position RMSE (cm)", "force_rmse_n": "force RMSE (N)"}


def _methods_of(rows: list[dict], experiment: str) -> list[str]:
    present = {r["method"] for r in rows if r["experiment"] == experiment}
    return [m for m in METHODS if m in present]


def analyse(cfg: LetterStudyConfig, records: list[dict], rows: list[dict]) -> dict:
    """Per experiment and measure: method means and standard deviations, ANOVA, Tukey pairs, the largest
    improvement of a weight metric over No-Weight; for constant delay, the correlation of demonstration
    errors with the raw metrics (Fig. 4)."""
    from scipy.stats import pearsonr

    from netlfd.studies.stats import one_way_anova, tukey_hsd

    result: dict = {}
    for experiment in cfg.experiments:
        methods = _methods_of(rows, experiment)
        exp: dict = {"methods": methods}
        for measure in MEASURES:
            groups = {
                m: [r[measure] for r in rows if r["experiment"] == experiment and r["method"] == m]
                for m in methods
            }
            entry: dict = {
                "summary": {
                    m: {
                        "mean": float(np.mean(v)),
                        "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
                        "n": len(v),
                    }
                    for m, v in groups.items()
                }
            }
            testable = {m: v for m, v in groups.items() if len(v) >= 2}
            if len(testable) >= 2:
                entry["anova"] = asdict(one_way_anova(testable))
                entry["tukey"] = [asdict(p) | {"significant": p.significant} for p in tukey_hsd(testable)]
            if "no_weight" in groups:
                entry["paired"] = _paired_against_no_weight(rows, experiment, measure, methods)
                base = entry["summary"]["no_weight"]["mean"]
                entry["improvement_pct"] = {
                    m: 100.0 * (base - entry["summary"][m]["mean"]) / base
                    for m in methods
                    if m != "no_weight" and m != "lowest_delay_demo"
                }
            exp[measure] = entry
        if experiment == "constant":
            demos = [
                d
                for rec in records
                if rec["unit"]["experiment"] == "constant"
                for d in rec["result"]["demos"]
            ]
            corr = {}
            for measure in MEASURES:
                corr[measure] = {}
                for metric in WEIGHT_METRICS:
                    pairs = [(d["raw"][metric], d[measure]) for d in demos if d["raw"][metric] is not None]
                    x, y = np.array(pairs, dtype=float).T if pairs else (np.array([]), np.array([]))
                    ok = len(x) > 2 and np.ptp(x) > 0 and np.ptp(y) > 0
                    corr[measure][metric] = float(pearsonr(x, y).statistic) if ok else None
            exp["demo_correlation"] = corr
            exp["demo_error_by_delay"] = {
                f"{d:g}": {
                    measure: float(np.mean([x[measure] for x in demos if abs(x["delay_s"] - d) < 1e-9]))
                    for measure in MEASURES
                }
                for d in sorted({round(x["delay_s"], 6) for x in demos})
            }
        result[experiment] = exp
    return result


def _paired_against_no_weight(rows: list[dict], experiment: str, measure: str, methods: list[str]) -> dict:
    """Wilcoxon signed-rank test of each method against No-Weight, paired by participant."""
    from netlfd.studies.stats import paired_wilcoxon

    def by_participant(method: str) -> dict[int, float]:
        return {
            r["participant"]: r[measure]
            for r in rows
            if r["experiment"] == experiment and r["method"] == method
        }

    base = by_participant("no_weight")
    out = {}
    for m in methods:
        if m == "no_weight":
            continue
        other = by_participant(m)
        common = sorted(set(base) & set(other))
        if len(common) >= 5:
            res = paired_wilcoxon([other[p] for p in common], [base[p] for p in common])
            out[m] = asdict(res)
    return out


def write_stats(out: Path, analysis: dict) -> Path:
    """``stats.csv``: one row per method summary, ANOVA and Tukey pair."""
    rows = []
    for experiment, exp in analysis.items():
        for measure in MEASURES:
            entry = exp[measure]
            for m, s in entry["summary"].items():
                rows.append(
                    {
                        "experiment": experiment,
                        "measure": measure,
                        "test": "summary",
                        "a": m,
                        "b": "",
                        "statistic": s["mean"],
                        "std": s["std"],
                        "n": s["n"],
                        "pvalue": "",
                        "df": "",
                    }
                )
            if "anova" in entry:
                a = entry["anova"]
                rows.append(
                    {
                        "experiment": experiment,
                        "measure": measure,
                        "test": "anova",
                        "a": "",
                        "b": "",
                        "statistic": a["statistic"],
                        "std": "",
                        "n": "",
                        "pvalue": a["pvalue"],
                        "df": f"{a['df_between']},{a['df_within']}",
                    }
                )
                for p in entry["tukey"]:
                    rows.append(
                        {
                            "experiment": experiment,
                            "measure": measure,
                            "test": "tukey",
                            "a": p["a"],
                            "b": p["b"],
                            "statistic": p["diff"],
                            "std": "",
                            "n": "",
                            "pvalue": p["pvalue"],
                            "df": "",
                        }
                    )
    path = out / "stats.csv"
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def _fmt_p(p: float) -> str:
    return "< 0.001" if p < 1e-3 else f"{p:.3f}"


def write_report(
    out: Path,
    cfg: LetterStudyConfig,
    records: list[dict],
    rows: list[dict],
    analysis: dict,
    figures: list[Path],
) -> Path:
    """Write ``report.md``: the paper's Tables II/III and Fig. 7/11 statistics beside ours."""
    lines = [
        "# NetLfD letter-writing study (simulated)",
        "",
        f"{cfg.participants} simulated participants (population seed {cfg.seed}), teleoperated "
        "demonstrations "
        "from the 1 kHz simulator (deadband 15 %, TDPA-ER), WHSMM of P(x'; x) and P(F_z; x) at "
        f"{cfg.rate_hz:g} Hz with the number of states from a weighted BIC over {cfg.n_states}, GMR "
        "reproduction on the simulated follower (Eq. 11: X-Y position, Z direct force control). Errors: "
        "closest-point position RMSE (cm) and force RMSE (N) against the reference letter. Paper values "
        "(18 human participants, real Touch devices) are shown for comparison only; nothing below is fitted "
        "to them. Lowest-delay demo: the demonstration with the lowest delay itself, scored as recorded "
        "(no learning), as the paper's 'lowest delay demo error'.",
        "",
    ]
    paper_tables = {"constant": ("Table II", PAPER_TABLE_II), "time_varying": ("Table III", PAPER_TABLE_III)}
    for experiment, exp in analysis.items():
        title = "Constant delay" if experiment == "constant" else "Time-varying delay"
        methods = exp["methods"]
        lines += [f"## {title}", "", "### All participants: mean (std) per method", ""]
        lines += [
            "| method | position RMSE (cm) | force RMSE (N) | improvement pos. / force vs No-Weight |",
            "|---|---|---|---|",
        ]
        for m in methods:
            cells = []
            for measure in MEASURES:
                s = exp[measure]["summary"][m]
                cells.append(f"{s['mean']:.3f} ({s['std']:.3f})")
            imp = [exp[measure].get("improvement_pct", {}).get(m) for measure in MEASURES]
            imp_s = " / ".join("-" if v is None else f"{v:+.0f} %" for v in imp)
            lines.append(f"| {METHOD_TITLES[m]} | {cells[0]} | {cells[1]} | {imp_s} |")
        paper_pos, paper_force = PAPER_IMPROVEMENT[experiment]
        best = {}
        for measure in MEASURES:
            imps = {m: v for m, v in exp[measure].get("improvement_pct", {}).items() if m in WEIGHT_METRICS}
            best[measure] = max(imps.items(), key=lambda kv: kv[1]) if imps else None
        lines += [""]
        paper_text = f"paper: up to {paper_pos:.0f} % (position) and {paper_force:.0f} % (force)."
        if best["position_rmse_cm"] and best["force_rmse_n"]:
            bp, bf = best["position_rmse_cm"], best["force_rmse_n"]
            lines.append(
                f"Largest improvement of a weight metric over No-Weight: position {bp[1]:+.0f} % "
                f"({METHOD_TITLES[bp[0]]}), force {bf[1]:+.0f} % ({METHOD_TITLES[bf[0]]}); {paper_text}"
            )
        else:
            lines.append(f"No weight metric and No-Weight both in this run; {paper_text}")
        lines.append("")
        lines += ["### ANOVA and Tukey HSD", ""]
        for measure, label in MEASURES.items():
            entry = exp[measure]
            paper = PAPER_ANOVA[experiment]["position" if measure.startswith("position") else "force"]
            if "anova" not in entry:
                lines.append(f"- {label}: too few participants for ANOVA.")
                continue
            a = entry["anova"]
            lines.append(
                f"- {label}: ours F({a['df_between']}, {a['df_within']}) = {a['statistic']:.2f}, "
                f"p {_fmt_p(a['pvalue'])}; paper F({paper[0]}, {paper[1]}) = {paper[2]}, p < 0.001."
            )
            sig = [p for p in entry["tukey"] if p["significant"]]
            nw = [p for p in entry["tukey"] if "no_weight" in (p["a"], p["b"])]
            lines.append(
                f"  Tukey HSD: {len(sig)} of {len(entry['tukey'])} pairs differ at the 5 % level"
                + (
                    ": "
                    + ", ".join(
                        f"{METHOD_TITLES[p['a']]} vs {METHOD_TITLES[p['b']]} "
                        f"(diff {p['diff']:+.3f}, p {_fmt_p(p['pvalue'])})"
                        for p in sig
                    )
                    if sig
                    else ""
                )
                + "."
            )
            if nw:
                lines.append(
                    "  No-Weight against each method: "
                    + ", ".join(
                        f"{METHOD_TITLES[p['b'] if p['a'] == 'no_weight' else p['a']]} "
                        f"p {_fmt_p(p['pvalue'])}"
                        for p in nw
                    )
                    + "."
                )
        lines += [
            "",
            "Paired by participant (Wilcoxon signed-rank against No-Weight; not in the paper): median "
            "difference method - No-Weight, p.",
            "",
        ]
        for measure, label in MEASURES.items():
            paired = exp[measure].get("paired", {})
            if paired:
                lines.append(
                    f"- {label}: "
                    + ", ".join(
                        f"{METHOD_TITLES[m]} {v['median_diff']:+.3f} (p {_fmt_p(v['pvalue'])})"
                        for m, v in paired.items()
                    )
                    + "."
                )
            else:
                lines.append(f"- {label}: fewer than 5 participants, no paired test.")
        name, paper_table = paper_tables[experiment]
        ex = next(
            (
                r
                for r in records
                if r["unit"]["experiment"] == experiment
                and r["unit"]["participant"] == cfg.example_participant
            ),
            None,
        )
        if ex is not None:
            lines += [
                "",
                f"### Example participant {cfg.example_participant}: ours [paper's {name}]",
                "",
                "| | " + " | ".join(METHOD_TITLES[m] for m in methods) + " |",
                "|---|" + "---|" * len(methods),
            ]
            for measure, label in MEASURES.items():
                k = 0 if measure.startswith("position") else 1
                cells = []
                for m in methods:
                    ours = ex["result"]["methods"][m][measure]
                    ref = paper_table.get(m)
                    cells.append(f"{ours:.2f} [{ref[k]:.2f}]" if ref else f"{ours:.2f} [-]")
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
            if experiment == "constant":
                lines += [
                    "",
                    f"Weights of participant {cfg.example_participant} (Table I layout):",
                    "",
                    "| demo | delay (s) | HSSIM | ForceRMSE_LF | 1-RATE | Delay_w | Oracle force\\pos. |",
                    "|---|---|---|---|---|---|---|",
                ]
                w = ex["result"]["weights"]
                for i, d in enumerate(ex["result"]["demos"][: len(cfg.learn_delays)]):
                    lines.append(
                        f"| {d['label']} | {d['delay_s']:.2f} | {w['hssim'][i]:.2f} | "
                        f"{w['force_rmse_lf'][i]:.2f} | "
                        f"{w['one_minus_rate'][i]:.2f} | {w['delay_w'][i]:.2f} | "
                        f"{w['oracle_force'][i]:.2f}\\{w['oracle_position'][i]:.2f} |"
                    )
        if experiment == "constant" and "demo_correlation" in exp:
            lines += [
                "",
                "### Demonstrations: error against metric (Fig. 4)",
                "",
                "Pearson r over all participants' demonstrations (all recorded delays) of the raw metric "
                "(HSSIM, ForceRMSE_LF in N, 1-RATE, delay in s) and the demonstration's error.",
                "",
                "| metric | r with force RMSE (paper) | r with position RMSE (paper: magnitude 0.50-0.55) |",
                "|---|---|---|",
            ]
            for metric in WEIGHT_METRICS:
                rf = exp["demo_correlation"]["force_rmse_n"][metric]
                rp = exp["demo_correlation"]["position_rmse_cm"][metric]
                f = lambda v: "-" if v is None else f"{v:+.2f}"  # noqa: E731
                lines.append(
                    f"| {METHOD_TITLES[metric]} | {f(rf)} ({PAPER_CORRELATION_FORCE[metric]:+.2f}) | "
                    f"{f(rp)} |"
                )
            lines += [
                "",
                "Mean demonstration error per delay:",
                "",
                "| delay (s) | position RMSE (cm) | force RMSE (N) |",
                "|---|---|---|",
            ]
            for d, v in exp["demo_error_by_delay"].items():
                lines.append(f"| {d} | {v['position_rmse_cm']:.3f} | {v['force_rmse_n']:.3f} |")
        lines.append("")
    lines += ["## Numbers of states chosen by the weighted BIC", ""]
    for experiment in analysis:
        for kind in ("n_states_motion", "n_states_force"):
            chosen = [r[kind] for r in rows if r["experiment"] == experiment and r[kind] != ""]
            counts = {int(k): chosen.count(k) for k in sorted(set(chosen))}
            lines.append(
                f"- {experiment}, {kind.removeprefix('n_states_')} model: "
                + ", ".join(f"{k} states x{n}" for k, n in counts.items())
                + f" (candidates {cfg.n_states})"
            )
    lines += ["", "## Where the simulation does and does not reproduce the paper", ""]
    lines += _verdict(analysis)
    lines += ["", "## Figures", ""]
    lines += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in figures]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _verdict(analysis: dict) -> list[str]:
    """Plain statements, computed from the results, of which of the paper's effects appear."""
    lines = []
    for experiment, exp in analysis.items():
        title = "constant delay" if experiment == "constant" else "time-varying delay"
        for measure, label in MEASURES.items():
            entry = exp[measure]
            imps = {m: v for m, v in entry.get("improvement_pct", {}).items() if m in WEIGHT_METRICS}
            if not imps:
                continue
            best_m, best_v = max(imps.items(), key=lambda kv: kv[1])
            paper = PAPER_IMPROVEMENT[experiment][0 if measure.startswith("position") else 1]
            sig_nw = [
                p
                for p in entry.get("tukey", [])
                if "no_weight" in (p["a"], p["b"])
                and p["significant"]
                and ({p["a"], p["b"]} - {"no_weight"}) <= set(WEIGHT_METRICS)
                and (p["diff"] > 0) == (p["a"] == "no_weight")  # the weighted method has the lower error
            ]
            paired_better = [
                m
                for m, v in entry.get("paired", {}).items()
                if m in WEIGHT_METRICS and v["pvalue"] < 0.05 and v["median_diff"] < 0
            ]
            anova_sig = entry.get("anova", {}).get("pvalue", 1.0) < 0.05
            if best_v <= 0:
                verdict = "not reproduced: no weight metric beats No-Weight on average"
            elif not sig_nw:
                verdict = (
                    f"same direction, {best_v / paper:.0%} of the paper's size, but no weight metric is "
                    "significantly better than No-Weight in Tukey's HSD: not reproduced as a significant "
                    "effect"
                )
            else:
                verdict = (
                    f"reproduced in direction and significance, at {best_v / paper:.0%} of the paper's size"
                )
            lines.append(
                f"- {title}, {label}: best weight metric {METHOD_TITLES[best_m]} {best_v:+.0f} % vs "
                f"No-Weight (paper up to {paper:.0f} %); ANOVA "
                f"{'significant' if anova_sig else 'not significant'} at 5 %; "
                f"{len(sig_nw)} weight metric(s) significantly better than No-Weight (Tukey) -> {verdict}. "
                f"Paired by participant (Wilcoxon), {len(paired_better)} of {len(imps)} weight metrics are "
                "significantly better than No-Weight"
                + (f" ({', '.join(METHOD_TITLES[m] for m in paired_better)})." if paired_better else ".")
            )
    return lines
