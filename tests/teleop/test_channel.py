"""Channel: delay profiles, arrival ticks, loss and interruptions (checked against closed forms)."""

import math

import numpy as np
import pytest

from netlfd.teleop.channel import (
    Channel,
    ConstantDelay,
    SinusoidalDelay,
    TraceDelay,
    arrival_ticks,
    delay_from_dict,
)

DT = 1e-3


def test_constant_arrival_is_delay_in_ticks_with_one_tick_minimum():
    k = np.arange(1000)
    for d, lag in [(0.0, 1), (0.0004, 1), (0.05, 50), (0.3, 300), (0.5, 500)]:
        arr = arrival_ticks(ConstantDelay(d)(k * DT), DT)
        np.testing.assert_array_equal(arr, k + lag)


def test_sinusoid_matches_netlfd_range_period_and_phase_step():
    t = np.arange(0, 45, DT)
    for j in range(3):
        prof = SinusoidalDelay.netlfd(j)
        d = prof(t)
        assert d.min() == pytest.approx(0.15, abs=1e-6) and d.max() == pytest.approx(0.45, abs=1e-6)
        np.testing.assert_allclose(prof(t + 15.0), d, atol=1e-12)
        assert prof.phase == pytest.approx(0.7 * math.pi * j)
    # arrival times are monotone: no reordering for the NetLfD sinusoid
    arr = arrival_ticks(SinusoidalDelay.netlfd(1)(t), DT)
    assert np.all(np.diff(arr) >= 0)


def test_trace_interpolates_and_holds():
    prof = TraceDelay((0.0, 1.0, 2.0), (0.1, 0.3, 0.2))
    np.testing.assert_allclose(prof(np.array([-1.0, 0.5, 1.5, 5.0])), [0.1, 0.2, 0.25, 0.2])
    assert delay_from_dict(prof.to_dict()) == prof


def test_loss_rate_and_interruptions():
    ch = Channel(0.1, loss_l2r=0.2, interruptions=((1.0, 2.0),))
    sched = ch.schedule(100_000, DT, np.random.default_rng(1))
    t = np.arange(100_000) * DT
    outside = (t < 1.0) | (t >= 2.0)
    p_hat = sched["lost_l2r"][outside].mean()
    # binomial 5-sigma band around 0.2
    assert abs(p_hat - 0.2) < 5 * math.sqrt(0.2 * 0.8 / outside.sum())
    assert sched["lost_l2r"][~outside].all() and sched["lost_r2l"][~outside].all()
    assert not sched["lost_r2l"][outside].any()
    assert Channel.from_dict(ch.to_dict()) == ch


@pytest.mark.parametrize(
    "make",
    [
        lambda: ConstantDelay(-0.1),
        lambda: SinusoidalDelay(mean=0.1, amplitude=0.2),
        lambda: TraceDelay((0.0, 1.0), (0.1, -0.1)),
        lambda: TraceDelay((0.0, 0.0), (0.1, 0.1)),
        lambda: Channel(-0.2),
        lambda: Channel(0.1, loss_r2l=1.0),
        lambda: Channel(0.1, interruptions=((2.0, 1.0),)),
    ],
)
def test_bad_channels_raise(make):
    with pytest.raises(ValueError):
        make()
