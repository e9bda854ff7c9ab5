"""Perceptual deadband: DBP 0 sends every change, the Weber rule on a ramp, ZOH error bound, packet rate."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from netlfd.teleop import DeadbandConfig, PassivityConfig, deadband_encode, simulate


def test_dbp_zero_sends_exactly_the_changed_samples():
    rng = np.random.default_rng(0)
    x = np.repeat(rng.normal(size=(60, 3)), rng.integers(1, 4, size=60), axis=0)
    sent, held = deadband_encode(x, dbp=0.0)
    changed = np.r_[True, np.any(x[1:] != x[:-1], axis=1)]
    np.testing.assert_array_equal(sent, changed)
    np.testing.assert_array_equal(held, x)


def test_ramp_send_times_follow_weber_rule():
    k = np.arange(5000)
    x = 1.0 + 0.001 * k
    sent, held = deadband_encode(x, dbp=0.15)
    values = x[sent]
    # every transmitted value is the first one that exceeds the last by 15 % (of |s_tx| + 1e-5)
    assert len(values) > 5
    thr = 0.15 * (values[:-1] + 1e-5)
    assert np.all(values[1:] - values[:-1] >= thr)
    before = x[np.flatnonzero(sent)[1:] - 1]
    assert np.all(before - values[:-1] < thr)
    # hence s_{n+1} ~ 1.15 s_n up to one ramp step
    np.testing.assert_allclose(values[1:] / values[:-1], 1.15, atol=0.0011)


@settings(max_examples=60, deadline=None)
@given(
    x=arrays(np.float64, (40, 3), elements=st.floats(-5, 5)),
    dbp=st.floats(0.0, 0.9),
    floor=st.floats(0.0, 0.5),
)
def test_zoh_error_stays_inside_the_deadband(x, dbp, floor):
    sent, held = deadband_encode(x, dbp=dbp, floor=floor)
    assert sent[0]
    err = np.linalg.norm(x - held, axis=1)
    bound = np.maximum(dbp * np.linalg.norm(held, axis=1), floor)
    assert np.all(err[~sent] < bound[~sent] + 1e-12)
    np.testing.assert_array_equal(held[sent], x[sent])


def test_bad_deadband_inputs():
    with pytest.raises(ValueError):
        DeadbandConfig(dbp=1.0)
    with pytest.raises(ValueError):
        DeadbandConfig(dbp=-0.1)
    with pytest.raises(ValueError):
        deadband_encode(np.array([0.0, np.nan]))


def test_packet_rate_falls_as_dbp_rises():
    rates = []
    for dbp in (0.02, 0.1, 0.3):
        r = [
            simulate(participant=1, delay=0.1, deadband=DeadbandConfig(dbp=dbp), seed=s).packet_rates()
            for s in range(3)
        ]
        rates.append([np.mean([x["l2r"] for x in r]), np.mean([x["r2l"] for x in r])])
    rates = np.array(rates)
    assert np.all(np.diff(rates, axis=0) < 0)
    full = simulate(
        participant=1,
        delay=0.1,
        deadband=DeadbandConfig(dbp=0.0, floors=False),
        passivity=PassivityConfig(mode="off"),
    ).packet_rates()
    assert full["l2r"] > 900 and full["r2l"] > 900


def test_velocity_only_l2r_deadband_sends_fewer_packets():
    both = simulate(participant=0, delay=0.1, seed=0).packet_rates()["l2r"]
    vel = simulate(
        participant=0, delay=0.1, seed=0, deadband=DeadbandConfig(l2r_signals="velocity")
    ).packet_rates()["l2r"]
    assert vel <= both
    with pytest.raises(ValueError):
        DeadbandConfig(l2r_signals="force")
