"""Transparency metrics on the simulated loop: they degrade with delay, and the small-delay oscillation of
the P-Fc architecture that TDPA-ER damps (Sec. 4 of the specification; not in NetLfD)."""

import numpy as np
import pytest
from scipy import signal

from netlfd.envs.writing import WritingTask
from netlfd.quality import demonstration_metrics
from netlfd.teleop import PassivityConfig, simulate

LETTER = WritingTask()
N_PARTICIPANTS = 6


@pytest.fixture(scope="module")
def metrics():
    out = {}
    for p in range(N_PARTICIPANTS):
        for d in (0.0, 0.2, 0.5):
            vals, _ = demonstration_metrics(simulate(LETTER, p, d, belief=0.5 * d, seed=10 + p))
            out[(p, d)] = {k: float(v[0]) for k, v in vals.items()}
    return out


def test_transparency_metrics_degrade_with_delay(metrics):
    def mean(key):
        return [np.mean([metrics[(p, d)][key] for p in range(N_PARTICIPANTS)]) for d in (0.0, 0.2, 0.5)]

    h, f, r = mean("hssim"), mean("force_rmse_lf"), mean("one_minus_rate")
    assert h[0] > h[1] > h[2]
    assert f[0] < f[1] < f[2]
    assert r[0] > r[1] > r[2]
    for key in ("hssim", "one_minus_rate"):
        assert all(0 <= v[key] <= 1 for v in metrics.values())


def _band_rms(rec, lo=3.0, hi=8.0) -> float:
    """rms (N) of the normal force in the lo-hi Hz band while in contact."""
    a, b = rec.contact_range()
    f = rec["f_n"][a:b]
    freq, pxx = signal.welch(f - f.mean(), fs=1.0 / rec.dt, nperseg=2048)
    band = (freq >= lo) & (freq <= hi)
    return float(np.sqrt(pxx[band].sum() * (freq[1] - freq[0])))


def test_small_delay_oscillation():
    """A real property of the P-Fc architecture, not a modelling error (see README, 'small-delay force hump').

    With the passivity controllers off, a 20-30 ms delay makes the hand-leader-follower-surface loop
    oscillate at 3-8 Hz: the delayed PD force lags the contact mode by about a quarter period, which acts
    as negative damping. Longer delays put the lag past that and excite it less; TDPA-ER dissipates the
    energy the delayed coupling creates, so with it on the oscillation is several times smaller.
    """
    off = PassivityConfig(mode="off")
    band = {}
    for d in (0.0, 0.025, 0.2):
        band[("off", d)] = np.mean(
            [_band_rms(simulate(LETTER, p, d, passivity=off, seed=p)) for p in range(4)]
        )
    band[("er", 0.025)] = np.mean([_band_rms(simulate(LETTER, p, 0.025, seed=p)) for p in range(4)])
    assert band[("off", 0.025)] > 5 * band[("off", 0.0)]
    assert band[("off", 0.025)] > 2 * band[("off", 0.2)]
    assert band[("off", 0.025)] > 4 * band[("er", 0.025)]
