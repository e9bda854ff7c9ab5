"""Offscreen rendering of the insertion scenes' wrist camera (MuJoCo, CPU-only through EGL + Mesa llvmpipe).

MuJoCo picks its OpenGL backend once, from ``MUJOCO_GL``, when it is first imported; ``import netlfd``
sets ``MUJOCO_GL=egl`` (unless the user chose another backend) so that every process that runs netlfd code,
joblib and Dask workers included, renders offscreen without a display. :class:`WristRenderer` turns every way
in which that fails into one :class:`RenderingError` that says what is missing.

Camera conventions: intrinsics ``K`` (3, 3) of a pinhole with square pixels, the principal point at the
image centre, pixel (u, v) = (column, row) from the top-left corner; extrinsics are the camera pose in the
world as a (4, 4) transform with OpenCV axes (x right, y down, z along the optical axis), i.e. MuJoCo's
camera frame (looking along -z, y up) turned by pi about its x axis.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["OPENCV_FROM_MUJOCO", "RenderingError", "WristRenderer", "camera_intrinsics"]

#: Right-multiplying a MuJoCo camera frame by this gives the OpenCV camera frame (x right, y down, z ahead).
OPENCV_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0, 1.0])

_HOW_TO = (
    "offscreen rendering needs MUJOCO_GL=egl set before mujoco is first imported (importing netlfd first "
    "sets it) and an EGL driver: libEGL.so.1 with Mesa (Debian: apt-get install libegl1 libgl1-mesa-dri) "
    "and PyOpenGL (installed with mujoco)"
)


class RenderingError(RuntimeError):
    """Offscreen rendering is not available; the message names what is missing."""


def camera_intrinsics(width: int, height: int, fovy_deg: float) -> np.ndarray:
    """Pinhole intrinsics of a MuJoCo camera with vertical field of view ``fovy_deg``.

    Parameters
    ----------
    width, height : int
        Image size, pixels.
    fovy_deg : float
        Vertical field of view, deg (MuJoCo's ``fovy``; pixels are square).

    Returns
    -------
    ndarray, shape (3, 3)
        ``[[f, 0, c_u], [0, f, c_v], [0, 0, 1]]`` with ``f = (height / 2) / tan(fovy / 2)`` in pixels and
        the principal point ``(width / 2, height / 2)`` (pixel centres at half-integers).
    """
    if width < 1 or height < 1 or not 0.0 < fovy_deg < 180.0:
        raise ValueError(
            f"camera needs a positive size and 0 < fovy < 180 deg, got {width}x{height}, {fovy_deg}"
        )
    f = 0.5 * height / np.tan(np.deg2rad(fovy_deg) / 2)
    return np.array([[f, 0.0, width / 2], [0.0, f, height / 2], [0.0, 0.0, 1.0]])


def _backend_problem() -> str | None:
    """Why rendering cannot work in this process, or None if the backend looks usable."""
    import mujoco.rendering.classic.gl_context as gl

    chosen = os.environ.get("MUJOCO_GL", "")
    picked = getattr(gl, "_MUJOCO_GL", chosen)
    if picked != chosen.lower().strip():
        return (
            f"mujoco was imported with MUJOCO_GL={picked!r} before it was set to {chosen!r}; "
            "the backend is chosen at mujoco's first import"
        )
    if picked in ("disable", "disabled", "off", "false", "0"):
        return f"rendering is switched off (MUJOCO_GL={picked!r})"
    error = getattr(gl, "_import_error", None)
    if error is not None:
        return f"the {picked or 'default'} OpenGL backend did not load ({error})"
    return None


class WristRenderer:
    """Renders one camera of a MuJoCo model offscreen into RGB arrays.

    Parameters
    ----------
    model : mujoco.MjModel
    camera : str
        Name of the camera in the model.
    width, height : int
        Image size, pixels.

    Raises
    ------
    RenderingError
        If no offscreen OpenGL context can be made; the message says what is missing.
    """

    def __init__(self, model, camera: str, width: int, height: int):
        import mujoco

        try:
            self.camera_id = model.camera(camera).id
        except KeyError:
            raise ValueError(f"the model has no camera named {camera!r}") from None
        problem = _backend_problem()
        if problem is None:
            try:
                self._renderer = mujoco.Renderer(model, height=height, width=width)
            except Exception as exc:  # any backend failure means the same thing to the caller
                problem = f"{type(exc).__name__}: {exc}"
        if problem is not None:
            raise RenderingError(f"cannot render the {camera!r} camera: {problem}; {_HOW_TO}")
        self.width, self.height = width, height

    def render(self, data) -> np.ndarray:
        """The camera's image of the current state of ``data``.

        Returns
        -------
        ndarray, shape (height, width, 3), uint8
            RGB.
        """
        self._renderer.update_scene(data, camera=self.camera_id)
        return self._renderer.render().copy()

    def close(self) -> None:
        """Free the OpenGL context."""
        self._renderer.close()
