"""The 1 kHz loop: one-tick display at zero delay, exact delay lines, kernel = its Python source, errors."""

import numpy as np
import pytest

from netlfd.envs.writing import WritingTask
from netlfd.teleop import (
    DEMONSTRATION_COLUMNS,
    Channel,
    DeadbandConfig,
    Participant,
    PassivityConfig,
    SinusoidalDelay,
    _loop,
    simulate,
)
from netlfd.teleop.session import build_inputs

NO_DB = DeadbandConfig(dbp=0.0, floors=False)
OFF = PassivityConfig(mode="off")


def test_zero_delay_leader_displays_follower_force_one_tick_later():
    rec = simulate(participant=0, delay=0.0, deadband=NO_DB, passivity=OFF, seed=2)
    ff, fl = rec["f_f"], rec["f_l"]
    ok = np.linalg.norm(ff[:-1], axis=1) < 3.3  # no saturation
    assert ok.mean() > 0.99
    np.testing.assert_array_equal(fl[1:][ok], -ff[:-1][ok])
    assert np.all(fl[0] == 0.0)


@pytest.mark.parametrize("d", [0.05, 0.3])
def test_constant_delay_line_is_exact(d):
    lag = round(d / 1e-3)
    rec = simulate(participant=0, delay=d, deadband=NO_DB, seed=0)
    q = rec.meta["device"]["quantization"]
    xl_sent = np.round(rec["x_l"] / q) * q
    np.testing.assert_array_equal(rec["x_l_hat"][lag:], xl_sent[:-lag])
    for direction in ("l2r", "r2l"):
        # the held packet is the last one sent at least `lag` ticks ago
        idx = np.arange(rec.n_ticks)
        last_sent = np.maximum.accumulate(np.where(rec[f"sent_{direction}"], idx, -1))
        expect = last_sent[:-lag] * rec.dt
        np.testing.assert_allclose(rec[f"held_{direction}_tsend"][lag:], expect, atol=1e-12)
        assert np.all(rec[f"held_{direction}_tsend"][:lag] == -1.0)


def test_time_varying_delay_and_loss_never_deliver_early():
    ch = Channel(SinusoidalDelay.netlfd(1), loss_l2r=0.3, loss_r2l=0.3, interruptions=((2.0, 3.0),))
    rec = simulate(participant=1, delay=ch, seed=4)
    for held, delay in (("held_l2r_tsend", "delay_l2r"), ("held_r2l_tsend", "delay_r2l")):
        ts = rec[held]
        got = ts >= 0
        src = np.round(ts[got] / rec.dt).astype(int)
        # held packet was sent by the peer and its delay has elapsed
        assert np.all(rec.t[got] - ts[got] >= rec[delay][src] - 1e-9)
        assert np.all(rec[f"sent_{held[5:8]}"][src])
        assert not np.any(rec[f"lost_{held[5:8]}"][src])
        # nothing sent during the outage is ever received
        assert not np.any((ts >= 2.0) & (ts < 3.0))


def test_kernel_equals_its_python_source():
    args, _ = build_inputs(participant=3, delay=0.05, seed=7, max_duration=13.0)
    short = list(args)
    short[-1] = np.zeros((400, _loop.N_COLS))
    ref = list(short)
    ref[-1] = np.zeros((400, _loop.N_COLS))
    n1 = _loop.run_session(*short)
    n2 = _loop.run_session.py_func(*ref)
    assert n1 == n2 == 400
    np.testing.assert_allclose(short[-1], ref[-1], rtol=1e-9, atol=1e-12)


def test_demonstration_columns_rate_and_content():
    rec = simulate(participant=0, delay=0.1, seed=1)
    X = rec.demonstration(rate_hz=100)
    ticks = rec.demonstration_ticks(100)
    assert X.shape == (len(ticks), len(DEMONSTRATION_COLUMNS)) == (int(np.ceil(rec.n_ticks / 10)), 7)
    np.testing.assert_array_equal(ticks, np.arange(0, rec.n_ticks, 10))
    # anti-aliasing must not move the slow follower motion
    np.testing.assert_allclose(X[:, :3], rec["x_f"][ticks], atol=2e-4)
    assert np.all(X[:, 6] >= 0)
    Xc = rec.demonstration(rate_hz=100, segment="contact")
    assert Xc.shape[0] < X.shape[0] and np.median(Xc[:, 6]) > 0.5
    with pytest.raises(ValueError):
        rec.demonstration(rate_hz=300)


def test_participant_population_is_seeded_and_in_range():
    a, b = Participant.sample(4), Participant.sample(4)
    assert a == b and Participant.sample(5) != a
    pop = [Participant.sample(i) for i in range(50)]
    tv = np.array([p.tau_v for p in pop])
    assert tv.min() >= 0.15 and tv.max() <= 0.25 and tv.std() > 0.01
    assert Participant.from_dict(a.to_dict()) == a


def test_simulated_demonstration_is_a_letter_c():
    task = WritingTask()
    rec = simulate(task, participant=0, delay=0.0, seed=0)
    assert rec.meta["completed"]
    lo, hi = rec.contact_range()
    xy = rec["x_f"][lo:hi, :2]
    r = np.linalg.norm(xy - np.array(task.center), axis=1)
    assert abs(np.median(r) - task.radius) < 0.003
    fn = rec["f_n"][lo:hi]
    assert 0.6 < np.median(fn) < 2.2


@pytest.mark.parametrize(
    "kw",
    [
        {"delay": -0.1},
        {"delay": 7.0},
        {"delay": float("nan")},
        {"delay": "x"},
        {"deadband": "bad"},
        {"passivity": PassivityConfig},
        {"task": "C"},
        {"participant": -1},
    ],
)
def test_bad_simulate_inputs(kw):
    with pytest.raises(ValueError):
        simulate(**kw)


def test_recording_rejects_mismatched_signals():
    from netlfd.data import Recording

    rec = simulate(participant=0, delay=0.0, seed=0)
    sig = dict(rec.signals)
    sig["f_l"] = sig["f_l"][:-3]
    with pytest.raises(ValueError, match="f_l"):
        Recording(sig, rec.dt, rec.meta)
    sig = dict(rec.signals)
    sig["delay_l2r"] = sig["delay_l2r"].copy()
    sig["delay_l2r"][17] = np.nan
    with pytest.raises(ValueError, match="'delay_l2r' is not finite at sample 17"):
        Recording(sig, rec.dt, rec.meta)
    sig = dict(rec.signals)
    del sig["x_f"]
    with pytest.raises(ValueError, match=r"needs the signals \['x_f'\]"):
        Recording(sig, rec.dt, rec.meta).demonstration()


def test_protocol_sets():
    from netlfd.teleop import CONSTANT_DELAYS, simulate_protocol

    const = simulate_protocol(2, "constant", delays=(0.0, 0.3), seed=1)
    assert [r.label for r in const] == ["d0", "d0.3"]
    assert [r.mean_delay() for r in const] == pytest.approx([0.0, 0.3])
    assert CONSTANT_DELAYS == (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5)
    tv = simulate_protocol(2, "time_varying", seed=1)
    phases = [r.meta["channel"]["forward"]["phase"] for r in tv]
    np.testing.assert_allclose(phases, [0.0, 0.7 * np.pi, 1.4 * np.pi])
    with pytest.raises(ValueError):
        simulate_protocol(2, "other")
