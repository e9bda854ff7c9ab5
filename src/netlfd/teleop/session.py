"""``simulate(task, participant, delay, ...) -> Recording``: one teleoperated letter-writing demonstration.

The operator (a seeded :class:`~netlfd.teleop.operator.Participant`) holds the leader Touch; the follower
Touch writes on the :class:`~netlfd.envs.writing.WritingTask` surface; leader and follower exchange
deadband-coded packets over a delayed :class:`~netlfd.teleop.channel.Channel`, stabilised by TDPA-ER
(or standard TDPA). The loop runs at 1 kHz in :func:`netlfd.teleop._loop.run_session`.
"""

from __future__ import annotations

import math

import numpy as np

from netlfd import __version__
from netlfd.data.recording import Recording
from netlfd.envs.writing import WritingTask
from netlfd.teleop import _loop
from netlfd.teleop.channel import Channel, ConstantDelay, SinusoidalDelay, TraceDelay
from netlfd.teleop.config import ControllerParams, DeadbandConfig, DeviceParams, PassivityConfig
from netlfd.teleop.operator import Participant, operator_noise

__all__ = ["simulate", "simulate_protocol", "build_inputs", "CONSTANT_DELAYS"]

DT = 1e-3
_PC_MODES = {"off": 0, "tdpa": 1, "tdpa_er": 2}


def _as_channel(delay) -> Channel:
    if isinstance(delay, Channel):
        return delay
    if isinstance(delay, ConstantDelay | SinusoidalDelay | TraceDelay):
        return Channel(forward=delay)
    try:
        value = float(delay)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"simulate: delay must be a number, a delay profile or a Channel, got {delay!r}"
        ) from err
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"simulate: the delay must be finite and >= 0 s, got {value}")
    return Channel(forward=ConstantDelay(value))


def build_inputs(
    task: WritingTask | None = None,
    participant: Participant | int = 0,
    delay=0.0,
    *,
    deadband: DeadbandConfig | None = None,
    passivity: PassivityConfig | None = None,
    device: DeviceParams | None = None,
    controller: ControllerParams | None = None,
    seed: int = 0,
    visual_delay: bool = True,
    max_duration: float | None = None,
    hold_end: float = 1.0,
    population_seed: int = 0,
) -> tuple[tuple, dict]:
    """Arguments of :func:`netlfd.teleop._loop.run_session` and the metadata of the recording.

    Parameters are those of :func:`simulate`. Returns ``(kernel_args, meta)``; ``kernel_args[-1]`` is the
    log array to fill.
    """
    task = WritingTask() if task is None else task
    if not isinstance(task, WritingTask):
        raise ValueError(f"simulate: task must be a WritingTask, got {type(task).__name__}")
    index = None
    if not isinstance(participant, Participant):
        index = int(participant)
        participant = Participant.sample(index, population_seed)
    deadband = DeadbandConfig() if deadband is None else deadband
    passivity = PassivityConfig() if passivity is None else passivity
    device = DeviceParams() if device is None else device
    controller = ControllerParams() if controller is None else controller
    for name, value, kind in (
        ("deadband", deadband, DeadbandConfig),
        ("passivity", passivity, PassivityConfig),
        ("device", device, DeviceParams),
        ("controller", controller, ControllerParams),
    ):
        if not isinstance(value, kind):
            raise ValueError(f"simulate: {name} must be a {kind.__name__}, got {type(value).__name__}")
    channel = _as_channel(delay)
    if channel.max_delay >= participant.t_nom:
        raise ValueError(
            f"simulate: the delay ({channel.max_delay} s) is longer than the demonstration "
            f"(nominal duration {participant.t_nom} s)"
        )
    if max_duration is None:
        max_duration = 5.0 * participant.t_nom + 5.0
    if not max_duration > 2 * participant.t_nom:
        raise ValueError(f"simulate: max_duration ({max_duration} s) must exceed twice t_nom")
    n = int(round(max_duration / DT))
    rng = np.random.default_rng([int(seed), 0x5EED])
    b_ff = float(1.0 + participant.b_ff_sd * rng.standard_normal())
    noise = operator_noise(n, participant, rng, DT)
    sched = channel.schedule(n, DT, np.random.default_rng([int(seed), 0x10551]))
    arr_l2r = np.where(sched["lost_l2r"], -1, sched["arrival_l2r"]).astype(np.int64)
    arr_r2l = np.where(sched["lost_r2l"], -1, sched["arrival_r2l"]).astype(np.int64)

    values = {
        "dt": DT,
        "substeps": device.substeps,
        "kp": controller.kp,
        "kd": controller.kd,
        "f_max": device.f_max,
        "m_dev": device.mass,
        "b_dev": device.damping,
        "f_coul": device.coulomb,
        "v_coul": device.coulomb_velocity,
        "quant": device.quantization,
        "vel_window": 0 if device.velocity == "true" else max(1, round(device.velocity_window / DT)),
        "dbp": deadband.dbp,
        "floors": float(deadband.floors),
        "x_floor": deadband.x_floor,
        "v_floor": deadband.v_floor,
        "f_floor": deadband.f_floor,
        "de_th": deadband.energy_threshold,
        "pc_mode": _PC_MODES[passivity.mode],
        "gamma": passivity.gamma,
        "v_eps": passivity.v_eps,
        "per_axis": float(passivity.per_axis),
        "damp_max": passivity.damping_max,
        "z_s": task.surface_z,
        "k_env": task.k_env,
        "b_env": task.b_env,
        "mu": task.mu,
        "v_s": task.v_s,
        "f_sat": task.f_sat,
        "f_deposit": task.f_deposit,
        "b_ff": b_ff,
        "visual_delay": float(visual_delay),
        "hold_end": hold_end,
        "db_position": float(deadband.l2r_signals == "position_velocity"),
    }
    pdict = participant.to_dict()
    for name in _loop.PARAMS:
        if name not in values:
            values[name] = pdict[name]
    par = np.array([float(values[name]) for name in _loop.PARAMS])
    x0 = task.start_position()
    log = np.empty((n, _loop.N_COLS))
    args = (
        par,
        task.path_table(),
        sched["delay_l2r"],
        sched["delay_r2l"],
        arr_l2r,
        arr_r2l,
        noise,
        x0,
        log,
    )
    meta = {
        "netlfd_version": __version__,
        "task_kind": "writing",
        "task": task.to_dict(),
        "participant": pdict,
        "participant_index": index,
        "population_seed": int(population_seed),
        "channel": channel.to_dict(),
        "deadband": deadband.to_dict(),
        "passivity": passivity.to_dict(),
        "device": device.to_dict(),
        "controller": controller.to_dict(),
        "seed": int(seed),
        "b_ff": b_ff,
        "visual_delay": bool(visual_delay),
        "max_duration": float(max_duration),
        "hold_end": float(hold_end),
    }
    return args, {"meta": meta, "schedule": sched}


def simulate(
    task: WritingTask | None = None,
    participant: Participant | int = 0,
    delay=0.0,
    *,
    deadband: DeadbandConfig | None = None,
    passivity: PassivityConfig | None = None,
    device: DeviceParams | None = None,
    controller: ControllerParams | None = None,
    seed: int = 0,
    visual_delay: bool = True,
    max_duration: float | None = None,
    hold_end: float = 1.0,
    population_seed: int = 0,
    label: str | None = None,
) -> Recording:
    """Simulate one teleoperated demonstration at 1 kHz.

    Parameters
    ----------
    task : WritingTask, optional
        The letter-writing world (default parameters if omitted).
    participant : Participant or int
        The operator, or the index of a participant of the seeded population ``population_seed``.
    delay : float, delay profile or Channel
        One-way delay in s applied to each direction, a delay profile (constant, sinusoidal, trace) for
        both directions, or a full :class:`Channel` (per-direction delays, loss, interruptions).
    deadband, passivity, device, controller : optional
        Codec, TDPA(-ER), Touch model and follower PD settings (specification defaults).
    seed : int
        Seed of this demonstration (operator noise, calibration bias, packet loss).
    visual_delay : bool
        Whether the operator's view of the remote VE suffers the R2L delay (default) or is local.
    max_duration : float, optional
        Upper bound of the demonstration length, s (default ``5 t_nom + 5``); the demonstration normally
        ends ``hold_end`` s after the operator reaches the end of the letter and starts lifting the pencil
        (``meta['completed']`` tells whether it did).
    hold_end : float
        Time recorded after the start of the lift-off, s.
    population_seed : int
        Seed of the participant population (used when ``participant`` is an int).
    label : str, optional
        Name stored in the metadata.

    Returns
    -------
    Recording
        Every signal of Sec. 9, the channel schedule and the metadata.
    """
    args, extra = build_inputs(
        task,
        participant,
        delay,
        deadband=deadband,
        passivity=passivity,
        device=device,
        controller=controller,
        seed=seed,
        visual_delay=visual_delay,
        max_duration=max_duration,
        hold_end=hold_end,
        population_seed=population_seed,
    )
    n_used = int(_loop.run_session(*args))
    meta = extra["meta"]
    meta["completed"] = bool(n_used < args[-1].shape[0])
    meta["label"] = label if label is not None else f"p{meta['participant_index']}-s{seed}"
    return recording_from_log(args[-1][:n_used], extra["schedule"], meta)


CHANNEL_SIGNALS: dict[str, tuple[str, str]] = {
    "delay_l2r": ("s", "one-way L2R delay of a packet sent at this tick"),
    "delay_r2l": ("s", "one-way R2L delay of a packet sent at this tick"),
    "arrival_l2r": ("tick", "tick at which an L2R packet sent now is processed (loss ignored)"),
    "arrival_r2l": ("tick", "tick at which an R2L packet sent now is processed (loss ignored)"),
    "lost_l2r": ("1", "an L2R packet sent at this tick is lost"),
    "lost_r2l": ("1", "an R2L packet sent at this tick is lost"),
}
_FLAGS = ("sent_l2r", "sent_r2l")


def recording_from_log(log: np.ndarray, schedule: dict[str, np.ndarray], meta: dict) -> Recording:
    """Split the kernel log (T, N_COLS) and the channel schedule into a :class:`Recording`."""
    n = log.shape[0]
    sig: dict[str, np.ndarray] = {}
    info: dict[str, tuple[str, str]] = {}
    for name, w, unit, desc in _loop.SIGNALS:
        o = _loop.OFFSET[name]
        col = log[:, o] if w == 1 else log[:, o : o + w]
        sig[name] = np.ascontiguousarray(col) > 0.5 if name in _FLAGS else np.ascontiguousarray(col)
        info[name] = (unit, desc)
    for name, arr in schedule.items():
        sig[name] = np.ascontiguousarray(arr[:n])
        info[name] = CHANNEL_SIGNALS.get(name, ("", ""))
    return Recording(sig, DT, meta, info)


CONSTANT_DELAYS = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5)


def simulate_protocol(
    participant: Participant | int,
    condition: str = "constant",
    *,
    delays: tuple[float, ...] = CONSTANT_DELAYS,
    n_time_varying: int = 3,
    seed: int = 0,
    **kwargs,
) -> list[Recording]:
    """The NetLfD letter-writing protocol for one participant.

    Parameters
    ----------
    participant : Participant or int
    condition : {"constant", "time_varying"}
        One demonstration per constant delay of ``delays`` (NetLfD: 0-0.5 s), or ``n_time_varying``
        demonstrations under the sinusoidal delay 0.15-0.45 s, period 15 s, phase ``0.7 pi j``.
    seed : int
        Base seed; demonstration ``j`` uses ``seed * 1000 + j``.
    **kwargs
        Passed to :func:`simulate`.

    Returns
    -------
    list of Recording
        Labelled ``d<delay>`` or ``tv<j>``.
    """
    if condition == "constant":
        specs = [(f"d{d:g}", d) for d in delays]
    elif condition == "time_varying":
        specs = [(f"tv{j}", SinusoidalDelay.netlfd(j)) for j in range(int(n_time_varying))]
    else:
        raise ValueError(
            f"simulate_protocol: condition must be 'constant' or 'time_varying', got {condition!r}"
        )
    return [
        simulate(participant=participant, delay=d, seed=seed * 1000 + j, label=label, **kwargs)
        for j, (label, d) in enumerate(specs)
    ]
