"""What a Panda records: TCP pose from the joint encoders, wrench from a model-based external-wrench estimate.

An insertion world's :class:`~netlfd.envs.insertion.Observation` is built in one of two ways
(``InsertionParams.recording``, :data:`RECORDINGS`):

``"ideal"``
    The project's earlier signals: the TCP pose read off the simulator exactly, and the force of a wrist
    F/T sensor averaged over the 10 ms decision period.
``"panda"`` (default)
    The signals a Panda gives at 1 kHz (libfranka's ``RobotState``), taken at the last 1 ms tick of each
    10 ms decision step: plain decimation to the 100 Hz of oHMM-PA's recordings ("calculated using the
    robot model and its seven built-in torque sensors ... sampled with a frequency of 100 Hz",
    001_05be0cc6dd00f896 Sec. III-A). No source says how the paper brought 1 kHz to 100 Hz, so the latest
    state at each 10 ms tick is taken (what a 100 Hz subscriber of the 1 kHz state receives), not an average.

    * Pose (``O_T_EE``): the joint angles quantised to the encoders' resolution
      (:data:`ENCODER_STEP`), through the arm model's forward kinematics to the TCP.
    * Wrench (``O_F_ext_hat_K``): the external joint torques (measured joint torques minus the model's
      torques; the model here is exact, so they are the constraint and applied forces MuJoCo puts on the
      arm's joints) mapped to a wrench at the TCP through the pseudo-inverse of the TCP Jacobian's transpose,
      plus white noise per 1 kHz sample (:data:`WRENCH_FORCE_NOISE_STD`, :data:`WRENCH_TORQUE_NOISE_STD`).

Sources and assumptions
-----------------------
Encoder resolution: NOT published by Franka (franka_ros issue 112, "what's the joint_pos and joint_vel
noise in feedback robot state?", has no answer; the datasheet and the FCI documentation give none).
Assumption: an 18-bit single-turn absolute encoder on every joint, 2 pi / 2**18 = 24 microrad per count,
the resolution stated for a comparable torque-sensing cobot joint module (ROKAE's HSA joints, "18-bit dual
absolute encoders"). At the Panda's 0.855 m reach one count moves the TCP by about 20 micrometres, inside
the Panda's stated +-0.1 mm repeatability (ISO 9283).

Wrench noise: Franka's Panda datasheet (as quoted in a public research note that cites
download.franka.de/Datasheet-EN.pdf) gives force noise 0.035 N RMS, force resolution < 0.05 N, torque
resolution 0.02 N m, force repeatability 0.15 N and relative force accuracy 0.8 N. No paper that measured
``O_F_ext_hat_K``'s noise against a reference sensor was found. Taken: 0.035 N per force axis and per 1 kHz
sample (the datasheet does not say at which rate; 1 kHz is the rate the estimate is published at). The
datasheet gives no torque noise: ASSUMED 0.014 N m per axis, the force's noise-to-resolution ratio
(0.035 / 0.05) applied to the torque resolution (0.02 N m). The pose-dependent systematic error of the
estimate (the relative accuracy of 0.8 N; franka_ros issue 404 shows 1-2 N at rest) and the low-pass
filter libfranka applies to ``tau_ext_hat_filtered`` (documented as "filtered", no cut-off given) are not
modelled: the estimate here uses the exact model, so at rest without contact it reads noise only.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = [
    "ENCODER_BITS",
    "ENCODER_STEP",
    "RECORDINGS",
    "WRENCH_FORCE_NOISE_STD",
    "WRENCH_TORQUE_NOISE_STD",
    "PandaRecorder",
    "check_recording",
    "external_wrench",
    "quantise_angles",
]

#: How an insertion world records its observations (``InsertionParams.recording``).
RECORDINGS = ("panda", "ideal")
#: Bits per turn of the assumed joint encoders (see the module docstring: an assumption, not a Franka value).
ENCODER_BITS = 18
#: One encoder count, rad.
ENCODER_STEP = 2.0 * np.pi / 2**ENCODER_BITS
#: White noise of the external force estimate per axis and 1 kHz sample, N (Franka's Panda datasheet).
WRENCH_FORCE_NOISE_STD = 0.035
#: White noise of the external torque estimate per axis and 1 kHz sample, N m (an assumption, see above).
WRENCH_TORQUE_NOISE_STD = 0.014


def check_recording(recording: str) -> None:
    """Refuse an unknown recording with a ValueError naming the choices."""
    if recording not in RECORDINGS:
        raise ValueError(f"unknown recording {recording!r}; choose one of {RECORDINGS}")


def quantise_angles(q: np.ndarray, step: float) -> np.ndarray:
    """Joint angles as an encoder of ``step`` rad per count reports them (the nearest count), shape of
    ``q``; ``step`` <= 0 returns them unchanged."""
    q = np.asarray(q, dtype=float)
    if step <= 0:
        return q.copy()
    return np.round(q / step) * step


def external_wrench(jacobian: np.ndarray, tau_ext: np.ndarray) -> np.ndarray:
    """The wrench at a frame that explains external joint torques: the least-squares solution of
    ``J^T w = tau_ext``, ``w = pinv(J^T) tau_ext``.

    Parameters
    ----------
    jacobian : ndarray, shape (6, n)
        The frame's geometric Jacobian (linear rows first, world axes).
    tau_ext : ndarray, shape (n,)
        External joint torques, N m.

    Returns
    -------
    ndarray, shape (6,)
        Force (N) and torque about the frame's origin (N m), world axes.
    """
    # numpy.linalg.pinv's own steps (its default cut-off, the same products in the same order, so the same
    # bits) without its wrappers' checks: this runs at every 10 ms decision of an insertion trial
    u, s, vt = np.linalg.svd(np.asarray(jacobian, dtype=float).T, full_matrices=False)
    # The singular values come in descending order, so s[0] is pinv's s.max(), and when the smallest passes
    # the cut-off every one does and pinv's masked division is a plain 1 / s (a well-conditioned Jacobian,
    # every call of a trial): the same values without building the mask and the zeroed output.
    cutoff = 1e-15 * s[0]
    if s[-1] > cutoff:
        inverse = 1.0 / s
    else:
        inverse = np.zeros_like(s)
        np.divide(1.0, s, where=s > cutoff, out=inverse)
    return (vt.T @ (inverse[:, None] * u.T)) @ np.asarray(tau_ext, dtype=float)


class PandaRecorder:
    """The Panda's state as a robot reports it, read from a world's simulation state after a tick.

    Parameters
    ----------
    model : mujoco.MjModel
        The world (its first 7 joints are the arm's).
    tcp_site, ft_site : int
        Ids of the TCP site (the frame ``O_T_EE`` and the wrench refer to) and of the flange site (the
        wrist sensor's origin, about which :class:`~netlfd.envs.insertion.Observation` gives torques).
    rng : numpy.random.Generator
        The estimate's noise stream.
    encoder_step : float
        One encoder count, rad (<= 0: exact angles).
    force_noise_std, torque_noise_std : float
        White noise of the wrench estimate per axis and sample, N and N m.
    """

    def __init__(
        self,
        model,
        tcp_site: int,
        ft_site: int,
        rng: np.random.Generator,
        encoder_step: float = ENCODER_STEP,
        force_noise_std: float = WRENCH_FORCE_NOISE_STD,
        torque_noise_std: float = WRENCH_TORQUE_NOISE_STD,
    ):
        for name, value in (
            ("encoder_step", encoder_step),
            ("force_noise_std", force_noise_std),
            ("torque_noise_std", torque_noise_std),
        ):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        self.model = model
        self.tcp_site = tcp_site
        self.ft_site = ft_site
        self.rng = rng
        self.encoder_step = float(encoder_step)
        self.noise = np.repeat([float(force_noise_std), float(torque_noise_std)], 3)
        # A scratch state for the forward kinematics of the encoders' angles (the world's own state stays).
        self._fk = mujoco.MjData(model)
        self._jac = np.zeros((6, model.nv))

    def joint_angles(self, data) -> np.ndarray:
        """The arm's joint angles as the encoders report them, rad, shape (7,)."""
        return quantise_angles(data.qpos[:7], self.encoder_step)

    def tcp_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics of the arm model: the TCP position (3,) m and orientation (3, 3) at joint
        angles ``q`` (7,) rad."""
        fk = self._fk
        fk.qpos[:] = self.model.qpos0
        fk.qpos[:7] = q
        mujoco.mj_kinematics(self.model, fk)
        return fk.site_xpos[self.tcp_site].copy(), fk.site_xmat[self.tcp_site].reshape(3, 3).copy()

    @staticmethod
    def external_torques(data) -> np.ndarray:
        """The arm's external joint torques of the last physics step, N m, shape (7,): what the joint
        torque sensors measure minus what the (here exact) model explains, i.e. every generalised force
        on the arm's joints but the motors' (``qfrc_actuator``), the joints' own damping (``qfrc_passive``)
        and gravity and Coriolis (``qfrc_bias``): the constraint forces (contacts, joint limits) and any
        applied force (``qfrc_applied``, ``xfrc_applied``), from MuJoCo's
        ``qfrc_smooth = qfrc_passive - qfrc_bias + qfrc_applied + J^T xfrc_applied + qfrc_actuator``."""
        applied = data.qfrc_smooth[:7] - data.qfrc_passive[:7] + data.qfrc_bias[:7] - data.qfrc_actuator[:7]
        return data.qfrc_constraint[:7] + applied

    def wrench(self, data) -> np.ndarray:
        """The external-wrench estimate at the TCP at the last tick, world axes, shape (6,): force (N) and
        torque about the TCP (N m) of the environment on the tool, with the estimate's noise.

        The external joint torques (:meth:`external_torques`) are mapped at the TCP Jacobian of the same
        state (MuJoCo's kinematics after a step are those the step's forces were computed at).
        """
        jacp, jacr = self._jac[:3], self._jac[3:]
        mujoco.mj_jacSite(self.model, data, jacp, jacr, self.tcp_site)
        w = external_wrench(self._jac[:, :7], self.external_torques(data))
        return w + self.rng.normal(0.0, 1.0, 6) * self.noise

    @property
    def jacobian(self) -> np.ndarray:
        """The TCP Jacobian (6, nv) of the state the last :meth:`wrench` read (linear rows first, world
        axes): a world that needs it at the same state (the TCP's velocity) takes it from here instead of
        computing it again. Overwritten by the next :meth:`wrench`."""
        return self._jac

    def wrench_about_flange(self, data) -> np.ndarray:
        """:meth:`wrench` with the torque moved to the flange site (the origin the ideal recording's
        torque is about), world axes, shape (6,)."""
        w = self.wrench(data)
        ax, ay, az = (data.site_xpos[self.tcp_site] - data.site_xpos[self.ft_site]).tolist()
        fx, fy, fz = w[:3].tolist()
        # arm x force as numpy.cross computes it for 3-vectors (the same bits, without its axis handling)
        w[3:] = w[3:] + np.array([ay * fz - az * fy, az * fx - ax * fz, ax * fy - ay * fx])
        return w
