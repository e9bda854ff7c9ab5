"""Simulated bilateral haptic teleoperation (NetLfD setting).

Channel (delays, loss, interruptions), perceptual-deadband codec with ZOH, energy observers with standard
TDPA and TDPA-ER passivity controllers, Touch-like leader and follower, a seeded human-operator model and
the 1 kHz loop ``simulate(...) -> Recording``. Imports nothing of learning (``netlfd.models``).
"""

from netlfd.data.recording import DEMONSTRATION_COLUMNS, Recording
from netlfd.teleop.channel import Channel, ConstantDelay, SinusoidalDelay, TraceDelay
from netlfd.teleop.config import ControllerParams, DeadbandConfig, DeviceParams, PassivityConfig
from netlfd.teleop.deadband import deadband_encode
from netlfd.teleop.operator import Participant
from netlfd.teleop.passivity import block_dissipation_ratio, dissipation_ratio, energy_margin
from netlfd.teleop.session import CONSTANT_DELAYS, simulate, simulate_protocol

__all__ = [
    "Channel",
    "ConstantDelay",
    "SinusoidalDelay",
    "TraceDelay",
    "ControllerParams",
    "DeadbandConfig",
    "DeviceParams",
    "PassivityConfig",
    "Participant",
    "Recording",
    "DEMONSTRATION_COLUMNS",
    "deadband_encode",
    "dissipation_ratio",
    "block_dissipation_ratio",
    "energy_margin",
    "simulate",
    "simulate_protocol",
    "CONSTANT_DELAYS",
]
