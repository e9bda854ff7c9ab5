"""Human operator model: participant parameters and their seeded population, and the operator's noise.

The closed-loop operator dynamics (perception delays, crossover-regressed visual correction, equilibrium-point
arm, force regulation, speed-accuracy progress) run inside the 1 kHz kernel (:mod:`netlfd.teleop._loop`);
this module holds what a participant *is* (Sec. 6.4 of the specification) and draws the noise sequences that
the kernel consumes. Noise parameters do not depend on the delay: degradation must come from the loop.

Choices the specification leaves open (all [P]):

* the path progress ``s`` stays at 0 during the approach and starts when contact is perceived;
* the proprioceptive delay ``tau_p`` enters only the crossover regression of the visual gain; the arm
  impedance acts on the stylus without delay;
* the perception noise acts on the haptic force cue; the visual colour cue ``F_sat I_pen`` is noise-free;
* the operator's view shows the pencil (position, intensity and progress) delayed by ``T_vis + tau_v`` with
  ``T_vis`` the current R2L delay (``visual_delay=True``) or 0 (local screen).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from scipy import signal

__all__ = ["Participant", "NOISE_COLUMNS", "operator_noise"]

# Admissible ranges of Sec. 6.4; a drawn participant is clipped into them.
_RANGES: dict[str, tuple[float, float]] = {
    "tau_v": (0.15, 0.25),
    "tau_h": (0.08, 0.15),
    "tau_p": (0.03, 0.08),
    "t_n": (0.08, 0.15),
    "m_h": (0.05, 0.3),
    "k_h": (50.0, 400.0),
    "b_h": (1.0, 6.0),
    "k_hz": (50.0, 400.0),
    "b_hz": (1.0, 6.0),
    "k_c0": (2.0, 5.0),
    "k_z0": (0.005, 0.02),
    "phi_m": (0.6, 1.0),
    "w_h": (0.5, 0.9),
    "sigma_sdn": (0.03, 0.1),
    "sigma_sin": (0.005, 0.02),
    "sigma_w": (0.03, 0.07),
    "t_nom": (4.0, 8.0),
}


@dataclass(frozen=True)
class Participant:
    """Parameters of one simulated operator (defaults of Sec. 6.4; SI units).

    Parameters
    ----------
    tau_v, tau_h, tau_p : float
        Visual, haptic and proprioceptive reaction delays, s.
    t_n : float
        Neuromuscular lag, s.
    m_h : float
        Hand mass added to the leader stylus, kg.
    k_h, b_h : float
        Arm stiffness (N/m) and damping (N s/m) in x, y.
    k_hz, b_hz : float
        Arm stiffness and damping in z.
    k_c0, lam_c : float
        Visual correction gain and leak, 1/s.
    k_z0 : float
        Force-regulation gain, m/(N s).
    phi_m : float
        Phase margin kept by the crossover regression, rad.
    w_h : float
        Weight of the haptic cue against the visual (colour) force cue.
    sigma_sdn, sigma_sin : float
        Signal-dependent (relative) and signal-independent (N) motor noise.
    sigma_w : float
        Weber-type relative force-perception noise.
    sigma_0f, sigma_0x : float
        Absolute perception noise of force (N) and of the visual pencil position (m).
    t_nom : float
        Nominal letter duration, s.
    e_0, f_0 : float
        Speed-accuracy scales: position (m) and force (N) errors that halve the progress rate.
    v_app : float
        Approach speed towards the surface, m/s.
    f_contact : float
        Perceived force taken as contact, N.
    tau_lift : float
        Time constant of the final lift-off, s.
    b_ff_sd : float
        Standard deviation of the per-demonstration force calibration bias ``b_ff ~ N(1, b_ff_sd^2)``.
    tremor_rms : float
        Optional 8-12 Hz physiological tremor, N rms (0 = off).
    """

    tau_v: float = 0.20
    tau_h: float = 0.12
    tau_p: float = 0.05
    t_n: float = 0.10
    m_h: float = 0.10
    k_h: float = 200.0
    b_h: float = 2.0
    k_hz: float = 200.0
    b_hz: float = 2.0
    k_c0: float = 3.0
    lam_c: float = 0.5
    k_z0: float = 0.01
    phi_m: float = 0.8
    w_h: float = 0.7
    sigma_sdn: float = 0.05
    sigma_sin: float = 0.01
    sigma_w: float = 0.05
    sigma_0f: float = 0.01
    sigma_0x: float = 0.3e-3
    t_nom: float = 6.0
    e_0: float = 3e-3
    f_0: float = 0.4
    v_app: float = 0.02
    f_contact: float = 0.2
    tau_lift: float = 0.3
    b_ff_sd: float = 0.15
    tremor_rms: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"Participant.{f.name} must be finite and >= 0, got {v}")
        for name in ("tau_v", "tau_h", "t_n", "m_h", "k_h", "k_hz", "t_nom", "e_0", "f_0", "v_app"):
            if getattr(self, name) <= 0:
                raise ValueError(f"Participant.{name} must be > 0, got {getattr(self, name)}")
        if not 0 <= self.w_h <= 1:
            raise ValueError(f"Participant.w_h must lie in [0, 1], got {self.w_h}")

    @classmethod
    def sample(cls, index: int, population_seed: int = 0, spread: float = 0.2) -> Participant:
        """Participant ``index`` of a seeded population.

        Each parameter with an admissible range in Sec. 6.4 is the default times a log-normal factor
        ``exp(log(1 + spread) z)``, ``z ~ N(0, 1)``, clipped into that range. The same ``(index,
        population_seed)`` always gives the same participant.

        Parameters
        ----------
        index : int
            Participant number (>= 0).
        population_seed : int
            Seed of the population.
        spread : float
            Relative spread (0.2 = "+-20 %").
        """
        if int(index) < 0:
            raise ValueError(f"Participant.sample: index must be >= 0, got {index}")
        rng = np.random.default_rng([int(population_seed), int(index), 0x7E1E])
        base = cls()
        sigma = float(np.log1p(spread))
        values: dict[str, float] = {}
        for name in sorted(_RANGES):
            lo, hi = _RANGES[name]
            values[name] = float(np.clip(getattr(base, name) * np.exp(sigma * rng.standard_normal()), lo, hi))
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


NOISE_COLUMNS = (
    "perc_force_rel",  # xi_1 of the haptic force estimate (relative, Weber)
    "perc_force_abs",  # xi_2 (absolute)
    "perc_pos_x",  # visual pencil position noise
    "perc_pos_y",
    "motor_sdn_x",  # eta_1, signal-dependent motor noise
    "motor_sdn_y",
    "motor_sdn_z",
    "motor_sin_x",  # eta_2, signal-independent motor noise
    "motor_sin_y",
    "motor_sin_z",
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
    """Noise sequences consumed by the operator model.

    Perception noise is white noise low-passed at 10 Hz (2nd-order Butterworth), motor noise is white
    noise through the neuromuscular lag ``t_n``; both are scaled to unit standard deviation (the
    participant's sigmas multiply them in the kernel). Tremor is 8-12 Hz band-limited noise scaled to
    ``tremor_rms`` N.

    Returns
    -------
    noise : ndarray, shape (len(NOISE_COLUMNS), n_ticks)
    """
    fs = 1.0 / dt
    out = np.zeros((len(NOISE_COLUMNS), n_ticks))
    b, a = signal.butter(2, 10.0, fs=fs)
    out[0:4] = _unit_lowpass(rng.standard_normal((4, n_ticks)), b, a)
    alpha = dt / participant.t_n
    lag_b, lag_a = np.array([alpha]), np.array([1.0, alpha - 1.0])
    out[4:10] = _unit_lowpass(rng.standard_normal((6, n_ticks)), lag_b, lag_a)
    if participant.tremor_rms > 0:
        bb, ab = signal.butter(2, [8.0, 12.0], btype="bandpass", fs=fs)
        out[10:13] = participant.tremor_rms * _unit_lowpass(rng.standard_normal((3, n_ticks)), bb, ab)
    return out
