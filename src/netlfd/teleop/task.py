"""What a world hands the teleoperation loop: the outline the operator follows, its force goal, the contact.

The simulator knows no particular world. A world in :mod:`netlfd.envs` builds a :class:`TeleopTask` of
plain arrays (``WritingTask.teleop_task()`` for the letter); the 1 kHz kernel computes the environment force
from :attr:`TeleopTask.environment` (layout :data:`ENV_PARAMS`), and the operator follows
:attr:`TeleopTask.outline` with the force goal :attr:`TeleopTask.force`, both tabulated at uniform progress
``s`` in [0, 1].
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TeleopTask", "ENV_PARAMS", "ENV_KINDS"]

#: Environment kinds the kernel computes: 0 = a penalty plane ``z = z_s`` with smoothed Coulomb friction.
ENV_KINDS = {"plane": 0}
#: Layout of :attr:`TeleopTask.environment`.
ENV_PARAMS = ("kind", "z_s", "k_env", "b_env", "mu", "v_s", "f_sat", "f_deposit")


@dataclass(frozen=True)
class TeleopTask:
    """A world as the teleoperation loop and its operator see it.

    Parameters
    ----------
    outline : ndarray, shape (N, 2)
        The outline shown to the operator (the path in the contact plane), m, at uniform progress s.
    force : ndarray, shape (N,)
        Force goal along the outline, N (the operator remembers it imperfectly).
    environment : ndarray, shape (len(ENV_PARAMS),)
        Contact model, layout :data:`ENV_PARAMS`: kind, surface height z_s (m), stiffness k_env (N/m),
        damping b_env (N s/m), friction mu, its smoothing speed v_s (m/s), the force f_sat (N) at which the
        stroke's grey saturates, and the deposit force f_deposit (N).
    start : ndarray, shape (3,)
        Start position of both devices, m.
    kind : str
        Name of the world (stored in the recording's metadata).
    params : dict
        The world's parameters (JSON-compatible), stored in the recording's metadata under ``task``.
    success : callable, optional
        ``success(recording) -> bool``: the world's success rule for a demonstration (default: the operator
        completed the path).
    """

    outline: np.ndarray
    force: np.ndarray
    environment: np.ndarray
    start: np.ndarray
    kind: str = "custom"
    params: dict[str, Any] = field(default_factory=dict)
    success: Callable[[Any], bool] | None = None

    def __post_init__(self) -> None:
        outline = np.ascontiguousarray(self.outline, dtype=float)
        force = np.ascontiguousarray(self.force, dtype=float)
        env = np.ascontiguousarray(self.environment, dtype=float)
        start = np.ascontiguousarray(self.start, dtype=float)
        if outline.ndim != 2 or outline.shape[1] != 2 or outline.shape[0] < 3:
            raise ValueError(f"TeleopTask.outline must have shape (N >= 3, 2), got {outline.shape}")
        if force.shape != (outline.shape[0],):
            raise ValueError(f"TeleopTask.force must have shape ({outline.shape[0]},), got {force.shape}")
        if env.shape != (len(ENV_PARAMS),):
            raise ValueError(f"TeleopTask.environment must have shape ({len(ENV_PARAMS)},), got {env.shape}")
        if int(env[0]) not in ENV_KINDS.values():
            raise ValueError(f"TeleopTask.environment: unknown kind {env[0]} (known: {ENV_KINDS})")
        if start.shape != (3,):
            raise ValueError(f"TeleopTask.start must have shape (3,), got {start.shape}")
        for name, arr in (("outline", outline), ("force", force), ("environment", env), ("start", start)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"TeleopTask.{name} must be finite")
        if np.any(np.linalg.norm(np.diff(outline, axis=0), axis=1) <= 0):
            raise ValueError("TeleopTask.outline has repeated consecutive points (no direction)")
        object.__setattr__(self, "outline", outline)
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "environment", env)
        object.__setattr__(self, "start", start)

    def env(self, name: str) -> float:
        """One entry of :attr:`environment` by name."""
        return float(self.environment[ENV_PARAMS.index(name)])

    def normals(self) -> np.ndarray:
        """Unit normals of the outline, shape (N, 2): the tangent turned by -90 deg (right of travel)."""
        tangent = np.gradient(self.outline, axis=0)
        tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
        return np.column_stack([tangent[:, 1], -tangent[:, 0]])
