"""The visual coarse stage: wrist-camera frame time and the coarse error of a fully trained network.

``vision.render_64px``: one 64x64 wrist-camera frame of the gear scene (offscreen, EGL + Mesa llvmpipe on the
CPU) as the scenes set it up (no shadow map, no multisampling), against MuJoCo's default visual quality
(4096 shadow map, 4x multisampling) of the same scene.

``vision.<task>.coarse_error``: the study's teaching (5 worlds, 1000 views, 20 epochs, seed 0) and the coarse
stage from the nominal object's bottleneck on 20 evaluation poses; ours = mean position error where it stopped
(mm), reference = the mean position error of the documented 1 mm Gaussian model (sqrt(pi / 2) mm), so a
ratio above 1 is a visual stage more accurate than the Gaussian it replaces. Needs the ``vision`` extra.
"""

from __future__ import annotations

import numpy as np

from netlfd.envs import make_insertion_task

from benchmarks._timing import best_time, report


def _frame_time(env) -> float:
    env.render()  # make the context outside the timing
    return best_time(env.render, repeat=5, number=20)


def _coarse_error(task: str) -> float:
    import torch

    from netlfd.envs import TASKS
    from netlfd.studies.insertion import InsertionStudyConfig
    from netlfd.studies.insertion.coarse import (
        STREAM_TRAINING,
        STREAM_VIEWS,
        _sub_seed,
        _teaching_worlds,
    )
    from netlfd.vision.coarse import CoarseServo, run_coarse_stage
    from netlfd.vision.network import BottleneckPredictor, train_network
    from netlfd.vision.views import collect_views

    torch.set_num_threads(1)
    cfg = InsertionStudyConfig()
    views = collect_views(
        _teaching_worlds(task, 0, cfg.coarse_worlds), cfg.coarse_views, _sub_seed(task, 0, STREAM_VIEWS)
    )
    net, _ = train_network(
        views.images, views.labels, epochs=cfg.coarse_epochs, seed=_sub_seed(task, 0, STREAM_TRAINING)
    )
    predictor = BottleneckPredictor(net)
    params = TASKS[task].params_class(coarse="vision")
    errors = []
    for pose in range(20):
        env = make_insertion_task(task, pose_seed=pose, params=params)
        errors.append(run_coarse_stage(env, CoarseServo(predictor)).error)
        env.close()
    errors = np.array(errors)
    return 1e3 * float(np.mean(np.hypot(errors[:, 0], errors[:, 1])))


def main() -> None:
    env = make_insertion_task("gear", pose_seed=0)
    env.reset()
    ours = _frame_time(env)
    env.close()
    env.model.vis.quality.shadowsize = 4096
    env.model.vis.quality.offsamples = 4
    report("vision.render_64px", ours, _frame_time(env))
    try:
        import torch  # noqa: F401
    except ImportError:
        print("vision.coarse_error: skipped (pip install -e '.[vision]')")
        return
    for task in ("gear", "plug", "key", "screw"):
        report(f"vision.{task}.coarse_error", _coarse_error(task), np.sqrt(np.pi / 2), unit="mm")


if __name__ == "__main__":
    main()
