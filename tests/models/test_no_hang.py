"""Issue 8, item 1: degenerate models and overflowing observations give a ValueError, never a hang or NaN."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from netlfd.models import HSMM, TPHSMM, GaussianHMM, GaussianMixture, _inference


def _demos(n=3, T=60, seed=0):
    rng = np.random.default_rng(seed)
    return [np.cumsum(rng.normal(size=(T, 2)), axis=0) for _ in range(n)]


@pytest.fixture(scope="module")
def hsmm():
    return HSMM(3, random_state=0).fit(_demos())


@pytest.fixture(scope="module")
def hmm():
    return GaussianHMM(3, random_state=0).fit(_demos())


def test_hsmm_viterbi_kernel_stops_when_no_score_beats_minus_infinity():
    # All start probabilities zero: no segment ever gets a finite score. The kernel used to trace back
    # durations of 0 forever; now it reports -inf and a path of -1.
    K, T, D = 3, 20, 10
    log_pmf = np.log(np.full((K, D), 1.0 / D))
    log_surv = np.log(np.linspace(1.0, 0.1, D))[None].repeat(K, 0)
    log_prob, path = _inference.hsmm_viterbi(
        np.full(K, -np.inf), np.log(np.full((K, K), 0.5)), log_pmf, log_surv, np.zeros((T, K))
    )
    assert log_prob == -np.inf
    assert (path == -1).all()
    log_prob, path = _inference.hsmm_viterbi(
        np.full(K, np.nan), np.log(np.full((K, K), 0.5)), log_pmf, log_surv, np.zeros((T, K))
    )
    assert not np.isfinite(log_prob)


def test_predict_of_degenerate_models_ends_in_a_subprocess():
    # Guard against the hang itself: a regression must fail this test, not freeze the suite.
    script = textwrap.dedent(
        """
        import numpy as np
        from netlfd.models import HSMM
        rng = np.random.default_rng(0)
        X = [np.cumsum(rng.normal(size=(60, 2)), axis=0) for _ in range(3)]
        model = HSMM(3, random_state=0).fit(X)
        for name, value in [("startprob_", np.zeros(3)), ("startprob_", np.full(3, np.nan)),
                            ("covariances_", np.zeros((3, 2, 2))), ("means_", np.full((3, 2), np.nan))]:
            broken = HSMM(3, random_state=0).fit(X)
            setattr(broken, name, value)
            for x in (X[0], X[0] + 1e154):
                try:
                    broken.predict(x)
                except ValueError:
                    pass
        try:
            model.predict(X[0] + 1e154)
        except ValueError:
            print("refused")
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "refused" in done.stdout


@pytest.mark.parametrize("value", [0.0, np.nan])
def test_hsmm_predict_refuses_zero_or_nan_start_probabilities(hsmm, value):
    broken = HSMM(3, random_state=0).fit(_demos())
    broken.startprob_ = np.full(3, value)
    with pytest.raises(ValueError, match="demonstration 0"):
        broken.predict(_demos()[0])
    with pytest.raises(ValueError, match="demonstration 0"):
        broken.forward_variable(_demos()[0])


def test_hmm_predict_with_nan_means_names_the_sample(hmm):
    broken = GaussianHMM(3, random_state=0).fit(_demos())
    broken.means_ = np.full_like(broken.means_, np.nan)
    with pytest.raises(ValueError, match=r"demonstration 0, sample 0.*nan"):
        broken.predict(_demos()[0])
    with pytest.raises(ValueError, match=r"demonstration 0, sample 0"):
        broken.predict_proba(_demos()[0])


def test_hmm_predict_with_zero_transitions_is_refused(hmm):
    broken = GaussianHMM(3, random_state=0).fit(_demos())
    broken.transmat_ = np.zeros((3, 3))
    with pytest.raises(ValueError, match="no state path"):
        broken.predict(_demos()[0])
    with pytest.raises(ValueError, match="zero likelihood"):
        broken.score(_demos())


@pytest.mark.parametrize("offset", [1e154, 1e160])
def test_overflowing_observations_are_refused_not_nan(hsmm, hmm, offset):
    x = _demos()[1].copy()
    x[7:] += offset  # samples 0..6 are fine: the message names the first bad one
    with pytest.raises(ValueError, match=r"demonstration 0, sample 7"):
        hsmm.forward_variable(x)
    with pytest.raises(ValueError, match=r"demonstration 0, sample 7"):
        hmm.predict_proba(x)
    with pytest.raises(ValueError, match=r"demonstration 1, sample 7"):
        hmm.score([_demos()[0], x])
    gmm = GaussianMixture(2, random_state=0).fit(_demos())
    with pytest.raises(ValueError, match=r"demonstration 0, sample 7"):
        gmm.predict_proba(x)


def test_fit_names_the_demonstration_that_overflows():
    demos = _demos()
    demos[2] = demos[2].copy()
    demos[2][30] = 1e200  # finite, but its square overflows
    with pytest.raises(ValueError, match=r"demonstration 2 has a value of 1e\+200 at sample 30"):
        GaussianHMM(2, init="kbins", n_iter=3, random_state=0).fit(demos)


def test_task_parameterized_forward_variable_refuses_overflow():
    demos = _demos()
    frames = [[(np.eye(2), np.zeros(2))] for _ in demos]
    model = TPHSMM(2, n_iter=5, random_state=0).fit(demos, frames)
    with pytest.raises(ValueError, match="sample 0"):
        model.forward_variable(demos[0] + 1e160, frames[0])
