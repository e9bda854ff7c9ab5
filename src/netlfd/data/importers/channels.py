"""Leader and follower channels of an imported demonstration, kept beside its learner's view.

Transparency weights compare what the operator felt with what the follower measured, and need the packet
time stamps to align the two. When a source has them, the importer keeps them as a
:class:`~netlfd.data.Recording` on a uniform tick clock (default 1 kHz) with these signals (the *log
channels*; :mod:`netlfd.quality.from_logs` maps them onto the metrics):

``f_leader`` (T, 3), N
    Force displayed to the operator at the leader, held between its samples.
``f_follower`` (T, 3), N
    Force measured at the follower, held between samples, on the follower's clock (send stamps). Sign
    convention of the simulator: a transparent system displays ``-f_follower``.
``delay_r2l`` (T,), s
    One-way delay of the follower-to-leader packet sent at each tick (receive minus send stamp).
``held_tsend_r2l`` (T,), s
    Send time (from the first tick) of the newest follower-to-leader packet received by each tick; -1
    before the first one arrives.
``delay_l2r`` (T,), s, when a leader command stream is logged
    One-way delay of the leader-to-follower packet sent at each tick.
``e_dissipated``, ``e_output`` (T,), J, when logged
    Cumulative energy dissipated by the passivity controllers and cumulative desired output energy.

The recording's ``t`` is on the demonstration's clock (the learner's view has the same origin), so a block
of ticks maps onto the learner's samples by time. The file ``NAME.channels.h5`` beside ``NAME.h5`` holds
one such recording per demonstration with the same label (schema ``netlfd.recordings``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from netlfd.data.importers.resampling import Series, zero_order_hold
from netlfd.data.recording import Recording

__all__ = ["LOG_CHANNELS", "Packets", "channel_recording", "channels_path"]

LOG_CHANNELS = {
    "f_leader": ("N", "force displayed at the leader"),
    "f_follower": ("N", "force measured at the follower (send clock)"),
    "delay_r2l": ("s", "one-way delay of the follower-to-leader packet sent at this tick"),
    "held_tsend_r2l": ("s", "send time of the newest follower-to-leader packet received (-1: none)"),
    "delay_l2r": ("s", "one-way delay of the leader-to-follower packet sent at this tick"),
    "e_dissipated": ("J", "cumulative energy dissipated by the passivity controllers"),
    "e_output": ("J", "cumulative desired output energy"),
}


@dataclass
class Packets:
    """A packet stream: samples with the stamp they were sent at and the stamp they were received at.

    Parameters
    ----------
    series : Series
        Values at their send stamps (s, demonstration clock).
    received : ndarray, shape (N,)
        Receive stamps, s, same clock; ``>= series.t`` (up to clock jitter, clipped to a zero delay).
    """

    series: Series
    received: np.ndarray

    def __post_init__(self) -> None:
        self.received = np.asarray(self.received, dtype=np.float64)
        if self.received.shape != self.series.t.shape:
            raise ValueError(
                f"{self.series.source}: {len(self.received)} receive stamps for {len(self.series.t)}"
            )

    @property
    def delay(self) -> np.ndarray:
        """One-way delay of each packet, s, shape (N,)."""
        return np.maximum(self.received - self.series.t, 0.0)


def channel_recording(
    label: str,
    follower_force: Packets,
    leader_force: Series,
    leader_command: Packets | None = None,
    energies: tuple[Series, Series] | None = None,
    tick_hz: float = 1000.0,
    meta: dict | None = None,
) -> Recording:
    """The log channels (module docstring) of one demonstration on a uniform tick clock.

    Parameters
    ----------
    label : str
        Demonstration name.
    follower_force : Packets
        Follower force, (N, 3) N, with send and receive stamps.
    leader_force : Series
        Displayed leader force, (N, 3) N, at its own stamps.
    leader_command : Packets, optional
        Any leader-to-follower stream (its values are not used, only its stamps).
    energies : (Series, Series), optional
        Cumulative dissipated and desired output energy, J.
    tick_hz : float
        Tick rate of the recording, Hz.
    meta : dict, optional

    Returns
    -------
    Recording
        Ticks span the time both forces are logged.
    """
    ff, fl = follower_force.series, leader_force
    for s in (ff, fl):
        if s.values.shape[1] != 3:
            raise ValueError(
                f"demonstration {label!r}: {s.source} has {s.values.shape[1]} force components, not 3"
            )
    t0, t1 = max(ff.t[0], fl.t[0]), min(ff.t[-1], fl.t[-1])
    dt = 1.0 / float(tick_hz)
    n = int(np.floor((t1 - t0) / dt + 1e-9)) + 1 if t1 > t0 else 0
    if n < 2:
        raise ValueError(f"demonstration {label!r}: the leader and follower forces do not overlap in time")
    t = t0 + np.arange(n) * dt
    sig = {
        "t": t,
        "f_leader": zero_order_hold(fl.t, fl.values, t),
        "f_follower": zero_order_hold(ff.t, ff.values, t),
        "delay_r2l": zero_order_hold(ff.t, follower_force.delay, t),
    }
    order = np.argsort(follower_force.received, kind="stable")
    got = np.searchsorted(follower_force.received[order], t, side="right") - 1
    # newest send stamp among the packets received so far
    newest = np.maximum.accumulate(ff.t[order])
    sig["held_tsend_r2l"] = np.where(got >= 0, newest[np.maximum(got, 0)] - t0, -1.0)
    if leader_command is not None:
        sig["delay_l2r"] = zero_order_hold(leader_command.series.t, leader_command.delay, t)
    if energies is not None:
        for name, s in zip(("e_dissipated", "e_output"), energies, strict=True):
            sig[name] = np.interp(t, s.t, s.values[:, 0])
    info = {k: LOG_CHANNELS[k] for k in sig if k in LOG_CHANNELS}
    info["t"] = ("s", "tick time on the demonstration's clock")
    return Recording(sig, dt, {"label": label, "kind": "log channels", **(meta or {})}, info)


def channels_path(dataset_path: str | Path) -> Path:
    """``NAME.channels.h5`` beside the data set ``NAME.h5``."""
    p = Path(dataset_path)
    return p.with_name(p.stem + ".channels.h5")
