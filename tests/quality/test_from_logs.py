"""Weights from imported logs: the same as the simulator's weights on its own recordings, per-metric refusals
naming the missing channels, the packet-delay alignment, and the ranking of degraded demonstrations."""

import numpy as np
import pytest

from netlfd.data import Dataset, Demonstration, Recording, save_recordings
from netlfd.data.examples import example_demos, write_bag
from netlfd.data.importers import import_source
from netlfd.data.importers.channels import Packets, channel_recording
from netlfd.data.importers.resampling import Series
from netlfd.envs.writing import WritingTask
from netlfd.quality import demonstration_metrics, sample_weights
from netlfd.quality.from_logs import LOG_METRICS, dataset_weights, log_weight_table
from netlfd.teleop import simulate

from helpers.importer_fixtures import tiny_demos


@pytest.fixture(scope="module")
def recs():
    # the task positionally: the simulator's first argument (required once the worlds hand it a task)
    return [simulate(WritingTask(), participant=2, delay=d, seed=i) for i, d in enumerate((0.1, 0.4))]


@pytest.mark.parametrize("block", [None, 1.0])
def test_imported_simulator_recordings_get_the_simulators_weights(recs, tmp_path, block):
    save_recordings(tmp_path / "sim.h5", recs)
    imported = import_source(tmp_path / "sim.h5")
    for metric in LOG_METRICS:
        got, _ = dataset_weights(imported.dataset, imported.channels, metric, block)
        want = sample_weights(recs, metric, rate_hz=100.0, segment="all", block_s=block)
        for g, w in zip(got, want):
            np.testing.assert_array_equal(g, w)


def test_one_metric_alone_equals_its_value_among_all(recs):
    full, starts = demonstration_metrics(recs[1], 1.0)
    for m in full:
        alone, s = demonstration_metrics(recs[1], 1.0, metrics=(m,))
        assert list(alone) == [m] and np.array_equal(s, starts)
        np.testing.assert_array_equal(alone[m], full[m])


def test_a_metric_needs_only_its_signals(recs):
    r = recs[0]
    no_energy = Recording(
        {k: v for k, v in r.signals.items() if k not in ("w1", "e2_des")}, r.dt, r.meta, r.info
    )
    vals, _ = demonstration_metrics(no_energy, None, metrics=("hssim", "delay_w"))
    assert set(vals) == {"hssim", "delay_w"}
    with pytest.raises(ValueError, match=r"1-RATE needs the signals \['w1', 'e2_des'\]"):
        demonstration_metrics(no_energy, None, metrics=("one_minus_rate",))


def _aligned_log(delay: float, gain: float = 1.0):
    t = np.arange(300) / 100.0
    f = np.column_stack([np.sin(3 * t), np.cos(2 * t), -2.0 - np.sin(5 * t)])
    lag = int(round(delay * 100))
    shown = -gain * np.vstack([np.repeat(f[:1], lag, axis=0), f[:-lag]])
    follower = Packets(Series(t, f, ("fx", "fy", "fz"), "N", "ff", "d"), t + delay)
    return channel_recording(f"d{delay}-{gain}", follower, Series(t, shown, ("a", "b", "c"), "N", "fl", "d"))


def test_alignment_by_packet_delay_removes_the_delay_only():
    perfect, damped = _aligned_log(0.2), _aligned_log(0.2, gain=0.6)
    table = log_weight_table([perfect, damped], "force_rmse_lf", None)
    ok, bad = (float(v[0]) for v in table.raw["force_rmse_lf"])
    assert ok < 0.02 < 0.5 < bad  # a delayed but faithful display is transparent, a damped one is not
    hs = log_weight_table([perfect, damped], "hssim", None).raw["hssim"]
    assert hs[0][0] > 0.99 > hs[1][0]


def test_each_metric_refuses_without_its_channels():
    rec = _aligned_log(0.1)  # forces and r2l stamps only
    log_weight_table([rec], "hssim")
    with pytest.raises(ValueError, match=r"Delay_w needs the log channels \['delay_l2r'\].*'d0.1-1.0'"):
        log_weight_table([rec], "delay_w")
    with pytest.raises(ValueError, match=r"1-RATE needs .*'e_dissipated', 'e_output'"):
        log_weight_table([rec], "one_minus_rate")
    with pytest.raises(ValueError, match="unknown metric"):
        log_weight_table([rec], "oracle_force")
    d = tiny_demos(1)[0]
    ds = Dataset([Demonstration(d.position, ("x", "y", "z"), d.t, meta={"label": "csv-demo"})])
    with pytest.raises(ValueError, match=r"\['csv-demo'\] have no leader/follower log channels"):
        dataset_weights(ds, [rec], "hssim")


def test_longer_delay_lower_weight_for_every_metric(tmp_path):
    for m, demo in enumerate(example_demos(delays=(0.05, 0.25, 0.45), duration=2.0)):
        write_bag(tmp_path / f"b{m}", demo, "mcap")
    imported = import_source(tmp_path)
    for metric in LOG_METRICS:
        w, _ = dataset_weights(imported.dataset, imported.channels, metric, None)
        means = [float(x.mean()) for x in w]
        assert means[0] == 1.0 and means[0] > means[1] > means[2] > 0, (metric, means)
