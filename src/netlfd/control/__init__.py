"""netlfd.control: LQT, attractor model, stiffness estimation, force/impedance step controllers."""

from netlfd.control.attractor import (
    derivatives,
    estimate_state_stiffness,
    estimate_stiffness,
    virtual_attractor,
)
from netlfd.control.force import DirectForceController
from netlfd.control.lqt import LQT, LQTTracker, integrator_chain
from netlfd.control.observer import MomentumObserver
from netlfd.control.reproduction import Reproduction, reproduce
from netlfd.control.variable_impedance import VariableImpedanceController

__all__ = [
    "LQT",
    "DirectForceController",
    "LQTTracker",
    "MomentumObserver",
    "Reproduction",
    "VariableImpedanceController",
    "derivatives",
    "estimate_state_stiffness",
    "estimate_stiffness",
    "integrator_chain",
    "reproduce",
    "virtual_attractor",
]
