"""Human operator, version 2.1 of the specification (Sec. 6): who a participant is, what it brings to a trial.

The closed loop (perception through delayed video and haptics, move-and-wait sub-movements, the force loop,
co-contraction, the equilibrium-point arm) runs inside the 1 kHz kernel (:mod:`netlfd.teleop._loop`). This
module holds the three things the kernel is given:

* :class:`Participant`: the parameters of Sec. 6.5, fixed for a person, drawn for a seeded population;
* :class:`TrialState` (:func:`draw_trial`): what the operator brings to one demonstration, drawn at its start
  (Sec. 6.3): an imperfect remembered plan of the outline and of the force profile, the force calibration
  learned at the warm-up, and the delay belief carried over from the previous trial;
* :func:`operator_noise`: perception, remnant and motor noise sequences (delay-independent).

The operator never reads the simulator's delay or the true letter during a trial: the kernel sees the delay
only through what reaches the operator (delayed video and force, the lag between its own hand-motion onset
and the seen pen-motion onset times a perception error), and the letter only as the outline drawn on the
screen.

Choices the specification leaves open (all [P]):

* the plan deformation uses the modes ``sin(n pi s)`` and ``cos(n pi s)``, ``n = 1..3``, in x and y, each
  with variance ``sigma_plan^2 / n``; the remembered force profile ``F_d(s) (1 + eps(s))`` uses the same modes
  with ``sigma_force``;
* the force feed-forward follows the remembered profile, ``-F_d(s) / k_loop_hat`` (a step at contact);
* the arm has one stiffness and damping for x, y and z; co-contraction rises to its gain in 0.2 s and
  relaxes linearly over 2 s;
* execution noise: the equilibrium point moves at the commanded velocity times ``1 + sigma_sdn xi``
  (signal-dependent), plus an independent ``sigma_ind`` displacement, both low-passed through ``t_n``;
* remnant: each perceived error gets noise with ``remnant_ratio`` times the error's running rms (1 s).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from scipy import signal

__all__ = [
    "Participant",
    "TrialState",
    "draw_trial",
    "loop_stiffness",
    "NOISE_COLUMNS",
    "N_LAG_DRAWS",
    "operator_noise",
    "PARTICIPANT_SPREAD",
    "SPREAD_MODES",
]

#: Per-participant spread of Sec. 6.5: ``(kind, lo, hi, stated)``. ``"lognormal"``: the default times
#: ``exp(log(1.2) z)`` clipped into ``[lo, hi]``; ``"uniform"``: drawn uniformly over ``[lo, hi]`` (the
#: table says so for kappa and rho). ``stated`` marks a range the specification gives (the others are
#: admissible bounds of ours). Fields not listed are the same for every participant.
PARTICIPANT_SPREAD: dict[str, tuple[str, float, float, bool]] = {
    "tau_v": ("lognormal", 0.10, 0.30, False),
    "tau_h": ("lognormal", 0.08, 0.20, False),
    "tau_p": ("lognormal", 0.03, 0.08, False),
    "t_n": ("lognormal", 0.08, 0.15, True),
    "t_plan": ("lognormal", 4.0, 8.0, True),
    "sigma_plan": ("lognormal", 0.5e-3, 1.5e-3, True),
    "sigma_force": ("lognormal", 0.10, 0.20, True),
    "e_th": ("lognormal", 0.6e-3, 1.6e-3, False),
    "e_stop": ("lognormal", 2e-3, 4.5e-3, False),
    "t_sub": ("lognormal", 0.15, 0.30, True),
    "t_r": ("uniform", 0.25, 0.35, True),
    "patience": ("uniform", 0.5, 1.5, True),
    "tau_adapt": ("lognormal", 20.0, 60.0, True),
    "belief_share": ("uniform", 0.4, 0.8, True),
    "d_0": ("lognormal", 0.2, 0.45, False),
    "k_h": ("lognormal", 50.0, 400.0, True),
    "b_h": ("lognormal", 1.0, 4.0, False),
    "w_h": ("lognormal", 0.5, 0.9, True),
    "m_h": ("lognormal", 0.05, 0.3, False),
    "sigma_sdn": ("lognormal", 0.03, 0.05, True),
}
#: How a participant's parameters are drawn (:meth:`Participant.sample`).
SPREAD_MODES = ("lognormal", "range")


@dataclass(frozen=True)
class Participant:
    """Parameters of one simulated operator (defaults of Sec. 6.5 of the specification; SI units).

    Parameters
    ----------
    tau_v, tau_h, tau_p : float
        Visual, haptic and proprioceptive reaction delays, s (0.20, 0.12, 0.05; McRuer tau_e 0.1-0.2 s).
    t_n : float
        Neuromuscular lag through which the arm's equilibrium point follows the intention, s (0.08-0.15).
    t_plan : float
        Planned letter duration at a believed delay of 0, s (4-8).
    sigma_plan : float
        Scale of the remembered outline's smooth deformation, m (0.5-1.5 mm).
    sigma_force : float
        Relative error of the remembered force profile (10-20 %; the operator remembers the grey).
    calibration_sd : float
        Per-demonstration relative error of the loop stiffness learned at the warm-up (``N(1, 0.15^2)``).
    e_th, e_stop : float
        Perceived cross-track error that starts a correction, and that stops the pace, m (1 mm, 3 mm).
    t_sub : float
        Duration of a minimum-jerk corrective sub-movement, s (0.15-0.3).
    t_r : float
        Refractory time after a sub-movement, s (250-350 ms, van de Kamp 2013).
    patience : float
        kappa: wait after a sub-movement in units of the believed round trip (0.5-1.5, uniform).
    stall_timeout : float
        A stalled pace moves on regardless after this long, s.
    tau_adapt : float
        Time constant of the delay belief, s (20-60 s: adaptation takes minutes and stays incomplete).
    belief_share : float
        rho: share of the observed one-way lag the belief adopts (U(0.4, 0.8)).
    lag_perception_sd : float
        Relative error of each observed lag (30 %).
    d_0 : float
        Pace slow-down scale of the believed delay, s (0.3).
    d_g : float
        Crossover regression of the correction gain ``g = 1 / (1 + d_hat / d_g)``, s (0.3, McRuer & Jex).
    k_h, b_h : float
        Arm stiffness (N/m) and damping (N s/m) about the equilibrium point (50-400 N/m with grip).
    cocontraction_gain : float
        Factor on ``k_h`` and ``b_h`` when oscillation is perceived (up to 2; Burdet 2001).
    osc_force, osc_position : float
        2-8 Hz rms of the perceived force (N) or cross-track error (m) taken as oscillation (0.15 N, 0.5 mm).
    w_h : float
        Haptic share of the fused force estimate (0.5-0.9); the rest is the stroke's grey on the video.
    weber : float
        Weber noise of felt and seen force (5 %; JND 7 %, Pang 1991).
    remnant_ratio : float
        Remnant noise over signal (about -20 dB, Levison 1969).
    sigma_sdn : float
        Signal-dependent execution noise, relative to the commanded velocity (3-5 %, Harris & Wolpert).
    sigma_ind : float
        Independent execution noise of the equilibrium point, m (0.2 mm).
    tremor_rms : float
        Optional 8-12 Hz physiological tremor, N rms (0 = off).
    m_h : float
        Hand mass added to the leader stylus, kg.
    v_app : float
        Approach speed towards the surface, m/s.
    f_contact : float
        Perceived force taken as contact, N (0.2).
    tau_lift : float
        Time constant of the final lift-off, s.
    crossover : float
        Numerator of the force-loop crossover ``omega_c = crossover / (tau_h + 2 d_hat + t_n)`` (0.54: 45 deg
        phase margin including the PI lag).
    integral_limit : float
        Clamp of the force-error integral, N s (2).
    """

    tau_v: float = 0.20
    tau_h: float = 0.12
    tau_p: float = 0.05
    t_n: float = 0.10
    t_plan: float = 6.0
    sigma_plan: float = 1e-3
    sigma_force: float = 0.15
    calibration_sd: float = 0.15
    e_th: float = 1e-3
    e_stop: float = 3e-3
    t_sub: float = 0.2
    t_r: float = 0.25
    patience: float = 1.0
    stall_timeout: float = 1.5
    tau_adapt: float = 30.0
    belief_share: float = 0.6
    lag_perception_sd: float = 0.3
    d_0: float = 0.3
    d_g: float = 0.3
    k_h: float = 200.0
    b_h: float = 2.0
    cocontraction_gain: float = 2.0
    osc_force: float = 0.15
    osc_position: float = 0.5e-3
    w_h: float = 0.7
    weber: float = 0.05
    remnant_ratio: float = 0.1
    sigma_sdn: float = 0.04
    sigma_ind: float = 0.2e-3
    tremor_rms: float = 0.0
    m_h: float = 0.10
    v_app: float = 0.02
    f_contact: float = 0.2
    tau_lift: float = 0.3
    crossover: float = 0.54
    integral_limit: float = 2.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, int | float) or not np.isfinite(v) or v < 0:
                raise ValueError(f"Participant.{f.name} must be a finite number >= 0, got {v!r}")
        positive = (
            "tau_v",
            "tau_h",
            "t_n",
            "t_plan",
            "e_th",
            "e_stop",
            "t_sub",
            "stall_timeout",
            "tau_adapt",
            "d_0",
            "d_g",
            "k_h",
            "m_h",
            "v_app",
            "f_contact",
            "tau_lift",
            "crossover",
            "integral_limit",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"Participant.{name} must be > 0, got {getattr(self, name)}")
        for name in ("w_h", "belief_share"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"Participant.{name} must lie in [0, 1], got {getattr(self, name)}")
        if self.cocontraction_gain < 1:
            raise ValueError(f"Participant.cocontraction_gain must be >= 1, got {self.cocontraction_gain}")
        if self.e_stop <= self.e_th:
            raise ValueError(f"Participant: e_stop ({self.e_stop}) must exceed e_th ({self.e_th})")

    @classmethod
    def noise_free(cls, **overrides: float) -> Participant:
        """The default operator without noise or memory errors: an exact plan and force memory, exact
        calibration and lag perception, no Weber, remnant, execution noise or tremor (its delays, pace,
        move-and-wait and force loop stay); ``overrides`` set other fields."""
        quiet = dict(
            sigma_plan=0.0,
            sigma_force=0.0,
            calibration_sd=0.0,
            lag_perception_sd=0.0,
            weber=0.0,
            remnant_ratio=0.0,
            sigma_sdn=0.0,
            sigma_ind=0.0,
            tremor_rms=0.0,
        )
        return replace(cls(), **{**quiet, **overrides})

    @classmethod
    def sample(
        cls, index: int, population_seed: int = 0, spread: float = 0.2, mode: str = "lognormal"
    ) -> Participant:
        """Participant ``index`` of a seeded population (spreads of :data:`PARTICIPANT_SPREAD`).

        Parameters
        ----------
        index : int
            Participant number (>= 0).
        population_seed : int
            Seed of the population (>= 0).
        spread : float
            Relative log-normal spread (0.2 = "+-20 %").
        mode : {"lognormal", "range"}
            Sec. 6.5 reads "per participant log-normal spread +-20 % unless a range is given".
            ``"lognormal"`` (default): every parameter spreads +-20 % about its default, clipped into its
            range (uniform where the table says so); ``"range"``: a parameter whose range the specification
            states is drawn uniformly over that range, the others spread +-20 %.
        """
        if mode not in SPREAD_MODES:
            raise ValueError(f"Participant.sample: mode must be one of {SPREAD_MODES}, got {mode!r}")
        if isinstance(index, bool) or not float(index).is_integer() or int(index) < 0:
            raise ValueError(f"Participant.sample: index must be an integer >= 0, got {index!r}")
        if int(population_seed) < 0:
            raise ValueError(f"Participant.sample: population_seed must be >= 0, got {population_seed}")
        rng = np.random.default_rng([int(population_seed), int(index), 0x0BE2])
        base = cls()
        sigma = float(np.log1p(spread))
        values: dict[str, float] = {}
        for name in sorted(PARTICIPANT_SPREAD):
            kind, lo, hi, stated = PARTICIPANT_SPREAD[name]
            if kind == "uniform" or (mode == "range" and stated):
                values[name] = float(rng.uniform(lo, hi))
            else:
                z = rng.standard_normal()
                values[name] = float(np.clip(getattr(base, name) * np.exp(sigma * z), lo, hi))
        return replace(base, **values)

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Participant:
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"Participant.from_dict: unknown fields {sorted(unknown)}")
        return cls(**{k: float(v) for k, v in d.items()})


N_MODES = 3
#: Lag observations pre-drawn per demonstration (one per sub-movement onset, plus the approach).
N_LAG_DRAWS = 4096


@dataclass(frozen=True)
class TrialState:
    """What the operator brings to one demonstration (Sec. 6.3), drawn at its start.

    Parameters
    ----------
    plan_modes : ndarray, shape (2, 2, N_MODES)
        Amplitudes (m) of the outline deformation: ``[axis x|y, sin|cos, mode n-1]``.
    force_modes : ndarray, shape (2, N_MODES)
        Relative amplitudes of the remembered force-profile error: ``[sin|cos, mode n-1]``.
    calibration : float
        Factor of the loop stiffness the operator learned at the warm-up (``N(1, calibration_sd^2)``).
    belief : float
        Delay belief (one-way, s) at the start of the demonstration.
    """

    plan_modes: np.ndarray
    force_modes: np.ndarray
    calibration: float
    belief: float

    def plan_offset(self, s: np.ndarray) -> np.ndarray:
        """Deformation ``Delta(s)`` of the remembered outline, shape (len(s), 2), m."""
        basis = _mode_basis(s)  # (2, N_MODES, len(s))
        return np.einsum("akn,knt->ta", self.plan_modes, basis)

    def force_error(self, s: np.ndarray) -> np.ndarray:
        """Relative error ``eps(s)`` of the remembered force profile, shape (len(s),)."""
        return np.einsum("kn,knt->t", self.force_modes, _mode_basis(s))

    def to_dict(self) -> dict[str, Any]:
        return {
            "plan_modes": np.asarray(self.plan_modes).tolist(),
            "force_modes": np.asarray(self.force_modes).tolist(),
            "calibration": float(self.calibration),
            "belief": float(self.belief),
        }


def _mode_basis(s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=float)
    n = np.arange(1, N_MODES + 1)[:, None]
    return np.stack([np.sin(n * np.pi * s), np.cos(n * np.pi * s)])


def draw_trial(participant: Participant, belief: float, rng: np.random.Generator) -> TrialState:
    """Draw the operator's state for one demonstration.

    Parameters
    ----------
    participant : Participant
    belief : float
        Delay belief carried over from the previous trial (0 after the warm-up), s.
    rng : numpy.random.Generator
        The demonstration's stream for the operator's state.
    """
    if not (np.isfinite(belief) and belief >= 0):
        raise ValueError(f"draw_trial: the delay belief must be finite and >= 0 s, got {belief}")
    scale = 1.0 / np.sqrt(np.arange(1, N_MODES + 1))
    plan = participant.sigma_plan * scale * rng.standard_normal((2, 2, N_MODES))
    force = participant.sigma_force * scale * rng.standard_normal((2, N_MODES))
    calibration = float(max(0.3, 1.0 + participant.calibration_sd * rng.standard_normal()))
    return TrialState(plan, force, calibration, float(belief))


def loop_stiffness(participant: Participant, kp: float, k_env: float) -> float:
    """Stiffness from intended hand height to normal force: hand, follower PD and surface in series, N/m.

    This is what the operator learns at the warm-up (d = 0); a demonstration uses it times its
    :attr:`TrialState.calibration` error.
    """
    return 1.0 / (1.0 / participant.k_h + 1.0 / kp + 1.0 / k_env)


NOISE_COLUMNS = (
    "weber_haptic",  # relative noise of the felt force (10 Hz low-pass)
    "weber_visual",  # relative noise of the grey read off the video
    "remnant_position",  # remnant of the perceived cross-track error
    "remnant_force",  # remnant of the perceived force error
    "motor_sdn_x",  # signal-dependent execution noise (through t_n)
    "motor_sdn_y",
    "motor_sdn_z",
    "motor_ind_x",  # independent execution noise (through t_n)
    "motor_ind_y",
    "motor_ind_z",
    "tremor_x",  # already scaled to N
    "tremor_y",
    "tremor_z",
)


def _unit_lowpass(white: np.ndarray, b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Filter unit white noise and rescale to unit stationary standard deviation."""
    impulse = np.zeros(20000)
    impulse[0] = 1.0
    gain = float(np.sqrt(np.sum(signal.lfilter(b, a, impulse) ** 2)))
    return signal.lfilter(b, a, white, axis=-1) / gain


def operator_noise(
    n_ticks: int, participant: Participant, rng: np.random.Generator, dt: float = 1e-3
) -> np.ndarray:
    """Noise sequences consumed by the operator in the kernel, unit standard deviation.

    Perception and remnant noise is white noise low-passed at 10 Hz (2nd-order Butterworth), execution noise
    white noise through the neuromuscular lag ``t_n``; the participant's sigmas multiply them in the kernel.
    Tremor is 8-12 Hz band-limited noise already scaled to ``tremor_rms`` N. The white noise is drawn tick
    by tick and the filters are causal, so ``n`` ticks are the first ``n`` of any longer draw.

    Returns
    -------
    noise : ndarray, shape (len(NOISE_COLUMNS), n_ticks)
    """
    fs = 1.0 / dt
    out = np.zeros((len(NOISE_COLUMNS), n_ticks))
    white = rng.standard_normal((n_ticks, 13)).T
    b, a = signal.butter(2, 10.0, fs=fs)
    out[0:4] = _unit_lowpass(white[0:4], b, a)
    alpha = dt / participant.t_n
    lag_b, lag_a = np.array([alpha]), np.array([1.0, alpha - 1.0])
    out[4:10] = _unit_lowpass(white[4:10], lag_b, lag_a)
    if participant.tremor_rms > 0:
        bb, ab = signal.butter(2, [8.0, 12.0], btype="bandpass", fs=fs)
        out[10:13] = participant.tremor_rms * _unit_lowpass(white[10:13], bb, ab)
    return out
