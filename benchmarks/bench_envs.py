"""Simulation speed of the insertion tasks.

For each task one scripted demonstration runs through the full stack (1 kHz impedance controller, sensor,
100 Hz decisions). Its real-time factor (simulated s per wall s) is compared with bare ``mj_step`` of the same
model replaying the same joint torques open-loop from the same start, i.e. the same contacts without the
controller and the Python loop. ``ratio`` = how many times faster bare MuJoCo is.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from netlfd.envs import HumanGuide, make_insertion_task, run_script

from benchmarks._timing import report


def _task_rtf(name: str) -> tuple[float, float]:
    env = make_insertion_task(name, pose_seed=0)
    env.reset()
    start_qpos, start_qvel = env.data.qpos.copy(), env.data.qvel.copy()
    start_ctrl = env.data.ctrl.copy()
    torques = []
    tick = env._tick

    def recording_tick() -> None:
        tick()
        torques.append(env.data.ctrl.copy())

    env._tick = recording_tick
    script = env.demo_script(HumanGuide(env, np.random.default_rng(0)))
    t0 = time.perf_counter()
    run_script(env, script)
    wall = time.perf_counter() - t0
    sim = env.time

    m = env.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = start_qpos, start_qvel, start_ctrl
    mujoco.mj_forward(m, d)
    t0 = time.perf_counter()
    for u in torques:
        d.ctrl[:] = u
        mujoco.mj_step(m, d)
    wall_ref = time.perf_counter() - t0
    return sim / wall, d.time / wall_ref


def main() -> None:
    make_insertion_task("gear").reset()  # compile the controller kernels outside the timing
    for name in ("plug", "gear", "key", "screw"):
        ours, ref = _task_rtf(name)
        report(f"envs.{name}.real_time_factor", ours, ref, unit="x")


if __name__ == "__main__":
    main()
