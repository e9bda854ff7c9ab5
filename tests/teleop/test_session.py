"""The 1 kHz loop: one-tick display at zero delay, exact delay lines, kernel = its Python source, errors."""

import numpy as np
import pytest

from netlfd.envs.writing import WritingTask
from netlfd.teleop import (
    CONSTANT_DELAYS,
    DEMONSTRATION_COLUMNS,
    Channel,
    DeadbandConfig,
    Participant,
    PassivityConfig,
    SinusoidalDelay,
    _loop,
    simulate,
    simulate_protocol,
)
from netlfd.teleop.operator import PARTICIPANT_SPREAD
from netlfd.teleop.session import build_inputs, trial_sequence

LETTER = WritingTask()

NO_DB = DeadbandConfig(dbp=0.0, floors=False)
OFF = PassivityConfig(mode="off")


def test_zero_delay_leader_displays_follower_force_one_tick_later():
    rec = simulate(LETTER, participant=0, delay=0.0, deadband=NO_DB, passivity=OFF, seed=2)
    ff, fl = rec["f_f"], rec["f_l"]
    ok = np.linalg.norm(ff[:-1], axis=1) < 3.3  # no saturation
    assert ok.mean() > 0.99
    np.testing.assert_array_equal(fl[1:][ok], -ff[:-1][ok])
    assert np.all(fl[0] == 0.0)


@pytest.mark.parametrize("d", [0.05, 0.3])
def test_constant_delay_line_is_exact(d):
    lag = round(d / 1e-3)
    rec = simulate(LETTER, participant=0, delay=d, deadband=NO_DB, seed=0)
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
    rec = simulate(LETTER, participant=1, delay=ch, seed=4)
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
    args, _ = build_inputs(LETTER, participant=3, delay=0.05, seed=7, max_duration=13.0)
    short = list(args)
    short[-1] = np.zeros((400, _loop.N_COLS))
    ref = list(short)
    ref[-1] = np.zeros((400, _loop.N_COLS))
    n1 = _loop.run_session(*short)
    n2 = _loop.run_session.py_func(*ref)
    assert n1 == n2 == 400
    np.testing.assert_allclose(short[-1], ref[-1], rtol=1e-9, atol=1e-12)


def test_demonstration_columns_rate_and_content():
    rec = simulate(LETTER, participant=0, delay=0.1, seed=1)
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
    assert Participant.sample(4, population_seed=1) != a
    pop = [Participant.sample(i) for i in range(200)]
    for name, (kind, lo, hi, _stated) in PARTICIPANT_SPREAD.items():
        v = np.array([getattr(p, name) for p in pop])
        assert v.min() >= lo and v.max() <= hi, name
        if kind == "uniform":  # spread over the whole range, not clustered at its middle
            assert np.quantile(v, 0.1) < lo + 0.2 * (hi - lo) and np.quantile(v, 0.9) > hi - 0.2 * (hi - lo)
        else:  # a log-normal +-20 % spread about the default
            default = getattr(Participant(), name)
            assert 0.08 < np.std(np.log(v / default)) < 0.25, name
    assert Participant.from_dict(a.to_dict()) == a
    wide = [Participant.sample(i, mode="range") for i in range(200)]
    k_h = np.array([p.k_h for p in wide])  # stated range 50-400 N/m, now drawn over all of it
    assert k_h.min() < 80 and k_h.max() > 370 and abs(np.median(k_h) - 225) < 40
    assert np.array([p.e_th for p in wide]).std() == pytest.approx(
        np.array([p.e_th for p in pop]).std(), rel=0.3
    )
    with pytest.raises(ValueError, match="mode"):
        Participant.sample(0, mode="wide")
    with pytest.raises(ValueError, match="index"):
        Participant.sample(2.5)
    with pytest.raises(ValueError, match="e_stop"):
        Participant(e_stop=0.5e-3)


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
        {"participant": 2.5},
        {"seed": -1},
        {"belief": float("nan")},
    ],
)
def test_bad_simulate_inputs(kw):
    kw = {"task": LETTER} | kw
    with pytest.raises(ValueError):
        simulate(**kw)


def test_recording_rejects_mismatched_signals():
    from netlfd.data import Recording

    rec = simulate(LETTER, participant=0, delay=0.0, seed=0)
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


def test_trial_sequence_is_blocked_and_randomised():
    seqs = [trial_sequence(seed) for seed in range(40)]
    for seq in seqs:
        assert [t["order"] for t in seq] == list(range(1, 11))
        assert [t["experiment"] for t in seq] == ["constant"] * 7 + ["time_varying"] * 3
        assert sorted(t["delay"] for t in seq[:7]) == sorted(CONSTANT_DELAYS)
        assert sorted(t["label"] for t in seq[7:]) == ["tv0", "tv1", "tv2"]
    firsts = {seq[0]["label"] for seq in seqs}
    assert len(firsts) >= 5  # the order really varies between participants
    assert trial_sequence(3) == trial_sequence(3)
    for bad in ({"delays": ()} | {"n_time_varying": 0}, {"delays": (0.1, 0.1)}, {"n_time_varying": 1.5}):
        with pytest.raises(ValueError):
            trial_sequence(0, **bad)


def test_protocol_carries_the_belief_in_trial_order():
    recs = simulate_protocol(LETTER, 2, delays=(0.0, 0.3, 0.5), n_time_varying=2, seed=1)
    assert [r.meta["order"] for r in recs] == [1, 2, 3, 4, 5]
    assert [r.meta["experiment"] for r in recs] == ["constant"] * 3 + ["time_varying"] * 2
    expected = [t["label"] for t in trial_sequence(1, delays=(0.0, 0.3, 0.5), n_time_varying=2)]
    assert [r.label for r in recs] == expected
    assert all(r.meta["trial_sequence"] == expected for r in recs)
    assert recs[0].meta["belief_start"] == 0.0  # the warm-up at d = 0 leaves no belief
    for prev, nxt in zip(recs, recs[1:], strict=False):
        assert nxt.meta["belief_start"] == prev.meta["belief_end"]
        assert nxt["delay_belief"][0] == pytest.approx(prev.meta["belief_end"], abs=1e-4)  # one tick on
    phases = sorted(r.meta["channel"]["forward"]["phase"] for r in recs[3:])
    np.testing.assert_allclose(phases, [0.0, 0.7 * np.pi])
    only_tv = simulate_protocol(LETTER, 2, delays=(0.0, 0.3, 0.5), n_time_varying=2, seed=1,
                                experiments=("time_varying",))  # fmt: skip
    np.testing.assert_array_equal(only_tv[0]["x_f"], recs[3]["x_f"])
    with pytest.raises(ValueError):
        simulate_protocol(LETTER, 2, experiments=("other",))
    with pytest.raises(ValueError, match="belief"):
        simulate_protocol(LETTER, 2, belief=0.3)


def test_a_recording_does_not_depend_on_its_time_limit():
    lossy = Channel(SinusoidalDelay.netlfd(1), loss_r2l=0.1)
    a = simulate(LETTER, 1, lossy, seed=3, max_duration=40)
    b = simulate(LETTER, 1, lossy, seed=3, max_duration=70)
    assert a.meta["completed"] and a.n_ticks == b.n_ticks
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # a slow demonstration outlasts the first, shorter attempt: the retry gives the same recording
    p = Participant(tau_adapt=1e6)
    slow = simulate(LETTER, p, 0.0, belief=1.2, seed=0, max_duration=60)  # pace 1 / (1 + 1.2 / 0.3)
    assert slow.meta["completed"] and slow.duration > 2.5 * p.t_plan + 8.0
    longer = simulate(LETTER, p, 0.0, belief=1.2, seed=0, max_duration=90)
    np.testing.assert_array_equal(slow["x_f"], longer["x_f"])
    cut = simulate(LETTER, p, 0.0, belief=1.2, seed=0, max_duration=20)
    assert not cut.meta["completed"] and cut.n_ticks == 20_000
    np.testing.assert_array_equal(cut["x_f"], slow["x_f"][:20_000])
