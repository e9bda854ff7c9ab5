"""netlfd: learning in-contact skills from network-degraded demonstrations with weighted HSMMs."""

import os

# MuJoCo chooses its OpenGL backend at its first import, so the wrist camera's offscreen rendering (EGL, no
# display needed) must be chosen before any netlfd module imports mujoco, here and in every worker process
# (they import netlfd to unpickle their work); a user's own choice is kept.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
