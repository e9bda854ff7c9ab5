"""Seeded population of simulated participants: errors and metrics against delay (NetLfD Table I, Fig. 4).

Every assertion is a statistic over many seeded participants, never one run. What the simulator does
differently from the paper is asserted as such (see ``test_small_delay_oscillation``).
"""

import numpy as np
import pytest
from scipy.stats import pearsonr, spearmanr

from netlfd.quality import demonstration_metrics
from netlfd.teleop import SinusoidalDelay, simulate

DELAYS = (0.0, 0.05, 0.2, 0.5)
N_PARTICIPANTS = 8


@pytest.fixture(scope="module")
def population():
    out = {}
    for p in range(N_PARTICIPANTS):
        for i, d in enumerate(DELAYS):
            rec = simulate(participant=p, delay=d, seed=1000 + 10 * p + i)
            vals, _ = demonstration_metrics(rec)
            out[(p, d)] = {k: float(v[0]) for k, v in vals.items()} | {"completed": rec.meta["completed"]}
    return out


def _table(pop, key):
    """(participants, delays) array of one quantity."""
    return np.array([[pop[(p, d)][key] for d in DELAYS] for p in range(N_PARTICIPANTS)])


def test_every_demonstration_completes(population):
    assert all(v["completed"] for v in population.values())


def test_position_error_grows_with_delay(population):
    err = _table(population, "oracle_position")
    mean = err.mean(axis=0)
    assert mean[0] < mean[2] and mean[0] < mean[3]
    assert np.mean(err[:, 3] > err[:, 0]) >= 0.75
    rho = spearmanr(np.tile(DELAYS, N_PARTICIPANTS), err.ravel())[0]
    assert rho > 0.3
    # NetLfD order of magnitude: demonstration errors of a few millimetres
    assert 3e-4 < mean.min() and mean.max() < 6e-3


def test_force_error_is_largest_at_the_largest_delay(population):
    err = _table(population, "oracle_force")
    mean = err.mean(axis=0)
    assert mean[3] > mean[2] and mean[3] > mean[0]
    assert np.mean(err[:, 3] > err[:, 2]) >= 0.75


def test_small_delay_oscillation(population):
    """Not in NetLfD: a 50 ms delay excites a 4-5 Hz oscillation of the hand-leader-follower loop that
    TDPA-ER damps, so force errors at 0.05 s exceed those at 0 s (and are not smaller than at 0.2 s)."""
    err = _table(population, "oracle_force").mean(axis=0)
    assert err[1] > err[0]


def test_transparency_metrics_degrade_with_delay(population):
    h = _table(population, "hssim").mean(axis=0)
    f = _table(population, "force_rmse_lf").mean(axis=0)
    r = _table(population, "one_minus_rate").mean(axis=0)
    assert h[0] > h[2] > h[3]
    assert f[0] < f[2] < f[3]
    assert r[0] > r[2] > r[3]
    assert np.all((_table(population, "hssim") >= 0) & (_table(population, "hssim") <= 1))
    assert np.all((_table(population, "one_minus_rate") >= 0) & (_table(population, "one_minus_rate") <= 1))


def test_metrics_correlate_with_demonstration_errors(population):
    """Fig. 4: every weight metric correlates with the force error in the expected direction."""
    force = _table(population, "oracle_force").ravel()
    pos = _table(population, "oracle_position").ravel()
    sign = {"hssim": -1, "force_rmse_lf": +1, "one_minus_rate": -1}
    for m, s in sign.items():
        x = _table(population, m).ravel()
        assert s * pearsonr(x, force)[0] > 0.3, m
        assert s * pearsonr(x, pos)[0] > 0.0, m


def test_block_metrics_track_block_errors_under_time_varying_delay():
    """Time-varying delay: block HSSIM / ForceRMSE_LF follow the block force error more closely than
    the block delay does (NetLfD: transparency metrics beat Delay_w)."""
    vals = {}
    for p in range(4):
        for j in range(3):
            rec = simulate(participant=p, delay=SinusoidalDelay.netlfd(j), seed=50 + 10 * p + j)
            v, _ = demonstration_metrics(rec, block_s=1.0)
            for k, x in v.items():
                vals.setdefault(k, []).append(x)
    vals = {k: np.concatenate(x) for k, x in vals.items()}
    ok = np.all([np.isfinite(x) for x in vals.values()], axis=0)
    force = vals["oracle_force"][ok]
    c_delay = pearsonr(vals["delay_w"][ok], force)[0]
    assert -pearsonr(vals["hssim"][ok], force)[0] > c_delay
    assert pearsonr(vals["force_rmse_lf"][ok], force)[0] > c_delay
    assert c_delay > 0


def test_hssim_trend_is_robust_to_the_stevens_exponent():
    """Spec 5.3 sensitivity check: the delay trend of HSSIM holds for the Stevens-table exponents, for
    the 3-D force and for its normal component."""
    recs = {d: [simulate(participant=p, delay=d, seed=p) for p in range(4)] for d in (0.0, 0.5)}
    for exponent in (1.1, 1.45, 1.7):
        for component in ("vector", "z"):
            kw = {"component": component, "hssim_kwargs": {"exponent": exponent}}
            means = [np.mean([demonstration_metrics(r, **kw)[0]["hssim"][0] for r in recs[d]]) for d in recs]
            assert means[0] > means[1], (exponent, component, means)
