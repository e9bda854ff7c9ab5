"""HSMM: durations, the explicit-duration forward variable and Viterbi against enumeration and sampling."""

import itertools

import numpy as np
import pytest
from scipy.special import logsumexp

from netlfd.models import HSMM, _inference

from helpers.enumeration import log_emissions

TRUE_MEANS = np.array([20.0, 35.0, 15.0, 30.0])
TRUE_STDS = np.array([2.0, 3.0, 1.5, 2.5])
CENTRES = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]])


def _left_right_demos(rng, n_demos=12):
    demos = []
    for _ in range(n_demos):
        durations = np.maximum(1, np.round(rng.normal(TRUE_MEANS, TRUE_STDS))).astype(int)
        states = np.repeat(np.arange(4), durations)
        demos.append(CENTRES[states] + 0.3 * rng.normal(size=(len(states), 2)))
    return demos


def test_recovers_known_durations():
    demos = _left_right_demos(np.random.default_rng(0))
    model = HSMM(4, topology="left-right", init="kbins", random_state=0).fit(demos)
    order = np.argsort([np.linalg.norm(model.means_ - c, axis=1).argmin() for c in CENTRES])
    assert np.allclose(model.means_[order], CENTRES, atol=0.2)
    np.testing.assert_allclose(model.duration_means_[order], TRUE_MEANS, atol=2.5)
    np.testing.assert_allclose(model.duration_stds_[order], TRUE_STDS, rtol=0.6)
    # No self-loops; the last left-right state is absorbing.
    assert np.allclose(np.diag(model.transmat_)[:-1], 0.0)
    assert model.transmat_[3, 3] == 1.0
    assert model.max_duration_ == int(np.ceil((model.duration_means_ + 4 * model.duration_stds_).max()))


def test_weighted_durations_follow_the_weights():
    rng = np.random.default_rng(1)
    short = _left_right_demos(rng, 6)
    long = [np.repeat(x, 2, axis=0) for x in _left_right_demos(rng, 6)]  # every state lasts twice as long
    model = HSMM(4, topology="left-right", init="kbins", random_state=0)
    only_short = model.fit(short + long, sample_weight=[1.0] * 6 + [0.0] * 6).duration_means_.copy()
    mostly_long = model.fit(short + long, sample_weight=[0.1] * 6 + [1.0] * 6).duration_means_
    np.testing.assert_allclose(only_short, TRUE_MEANS, atol=2.5)
    assert np.all(mostly_long > 1.6 * TRUE_MEANS)


def test_sampled_states_reproduce_learned_mean_durations():
    model = HSMM(4, topology="left-right", init="kbins", random_state=0).fit(
        _left_right_demos(np.random.default_rng(2))
    )
    rng = np.random.default_rng(3)
    runs = [[] for _ in range(4)]
    for _ in range(400):
        path = model.sample_states(200, rng)
        change = np.flatnonzero(np.diff(path)) + 1
        bounds = np.concatenate([[0], change, [len(path)]])
        for a, b in zip(bounds[:-1], bounds[1:]):
            if b < len(path):  # the run cut by the horizon is not a full duration
                runs[path[a]].append(b - a)
    for k in range(3):  # the last state is absorbing
        assert abs(np.mean(runs[k]) - model.duration_means_[k]) < 0.05 * model.duration_means_[k] + 0.3


def test_forward_variable_without_observations_matches_monte_carlo():
    demos = [x[:60] for x in _left_right_demos(np.random.default_rng(4))]
    model = HSMM(3, random_state=0, init="kbins").fit(demos)
    model.startprob_ = np.array([0.6, 0.3, 0.1])
    model.transmat_ = np.array([[0.0, 0.7, 0.3], [0.5, 0.0, 0.5], [0.8, 0.2, 0.0]])
    h = model.forward_variable(n_steps=120)
    rng = np.random.default_rng(5)
    paths = np.array([model.sample_states(120, rng) for _ in range(4000)])
    freq = np.stack([(paths == k).mean(axis=0) for k in range(3)], axis=1)
    assert np.abs(h - freq).max() < 0.035
    np.testing.assert_allclose(h.sum(axis=1), 1.0)


def _tiny_hsmm(rng):
    model = HSMM(3, n_iter=0, init_params="")
    model.startprob_ = rng.dirichlet(np.ones(3))
    model.transmat_ = np.array([[0.0, 0.6, 0.4], [0.3, 0.0, 0.7], [0.5, 0.5, 0.0]])
    model.means_ = rng.normal(size=(3, 2))
    model.covariances_ = np.array([np.eye(2) * s for s in (0.5, 1.0, 2.0)])
    model.duration_means_ = np.array([1.5, 2.5, 2.0])
    model.duration_stds_ = np.array([0.7, 1.0, 0.8])
    model.max_duration_ = 4
    return model


def _enumerate(model, log_b, t_end):
    """log P(z_1..t_end, x_1..t_end) for every path; the last segment is censored (survival)."""
    log_pmf, log_surv = model.duration_log_pmf()
    out = {}
    for path in itertools.product(range(3), repeat=t_end):
        change = np.flatnonzero(np.diff(path)) + 1
        starts = np.concatenate([[0], change])
        lengths = np.diff(np.concatenate([starts, [t_end]]))
        if lengths.max() > model.max_duration_:
            continue
        lp = np.log(model.startprob_[path[0]]) + sum(log_b[t, path[t]] for t in range(t_end))
        for r, (s, d) in enumerate(zip(starts, lengths)):
            last = r == len(starts) - 1
            lp += log_surv[path[s], d - 1] if last else log_pmf[path[s], d - 1]
            if not last:
                lp += np.log(model.transmat_[path[s], path[s + d]])
        out[path] = lp
    return out


def test_forward_variable_and_viterbi_equal_enumeration():
    rng = np.random.default_rng(6)
    model = _tiny_hsmm(rng)
    X = rng.normal(size=(7, 2))
    log_b = log_emissions(X, model.means_, model.covariances_)
    log_pmf, log_surv = model.duration_log_pmf()
    _, log_occ = _inference.hsmm_forward(
        np.log(model.startprob_), np.log(model.transmat_ + 1e-300), log_pmf, log_surv, log_b
    )
    for t_end in range(1, 8):
        paths = _enumerate(model, log_b, t_end)
        for k in range(3):
            expected = logsumexp([lp for p, lp in paths.items() if p[-1] == k])
            assert np.isclose(log_occ[t_end - 1, k], expected, rtol=1e-10)
    assert np.isclose(model.score(X), logsumexp(list(paths.values())), rtol=1e-10)
    best = max(paths, key=paths.get)
    assert tuple(model.predict(X)) == best


def test_long_horizon_does_not_underflow():
    model = HSMM(4, topology="left-right", init="kbins", random_state=0).fit(
        _left_right_demos(np.random.default_rng(7))
    )
    X = np.concatenate(_left_right_demos(np.random.default_rng(8), 40))  # 40 demos back to back
    h = model.forward_variable(X)
    assert np.all(np.isfinite(h)) and np.isfinite(model.score(X))
    assert np.all(np.isfinite(model.forward_variable(n_steps=20000)))


@pytest.mark.parametrize("bad", [None, 0])
def test_forward_variable_needs_a_horizon(bad):
    model = HSMM(2, random_state=0).fit(_left_right_demos(np.random.default_rng(9))[:3])
    with pytest.raises(ValueError, match="n_steps"):
        model.forward_variable(n_steps=bad)


def test_durations_are_exact_run_lengths():
    # Fixed runs on well separated states: every run, first and last included, counts with its exact length.
    rng = np.random.default_rng(10)
    runs = [(10, 20, 30), (12, 18, 30), (8, 22, 30)]
    demos = [CENTRES[np.repeat([0, 1, 2], r)][:, :2] * 10 + 0.1 * rng.normal(size=(sum(r), 2)) for r in runs]
    model = HSMM(3, topology="left-right", init="kbins", random_state=0).fit(demos)
    d = np.array(runs, dtype=float)
    np.testing.assert_allclose(model.duration_means_, d.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(model.duration_stds_, np.maximum(d.std(axis=0), 1.0), rtol=1e-12)
    weighted = HSMM(3, topology="left-right", init="kbins", random_state=0).fit(
        demos, sample_weight=[3, 1, 0]
    )
    np.testing.assert_allclose(weighted.duration_means_, np.average(d, axis=0, weights=[3, 1, 0]), rtol=1e-12)


def test_duration_pmf_is_the_discretised_gaussian_on_one_to_max():
    from scipy.stats import norm

    model = _tiny_hsmm(np.random.default_rng(11))
    log_pmf, log_surv = model.duration_log_pmf()
    d = np.arange(1, model.max_duration_ + 1)
    pdf = norm.pdf(d[None], model.duration_means_[:, None], model.duration_stds_[:, None])
    np.testing.assert_allclose(np.exp(log_pmf), pdf / pdf.sum(axis=1, keepdims=True), rtol=1e-12)
    np.testing.assert_allclose(np.exp(log_surv), np.cumsum(np.exp(log_pmf)[:, ::-1], axis=1)[:, ::-1])


@pytest.mark.parametrize("seed", [12, 13, 14])
def test_viterbi_log_probability_equals_enumeration(seed):
    rng = np.random.default_rng(seed)
    model = _tiny_hsmm(rng)
    X = rng.normal(size=(6, 2))
    log_b = log_emissions(X, model.means_, model.covariances_)
    log_pmf, log_surv = model.duration_log_pmf()
    paths = _enumerate(model, log_b, 6)
    log_prob, path = _inference.hsmm_viterbi(
        np.log(model.startprob_), np.log(model.transmat_ + 1e-300), log_pmf, log_surv, log_b
    )
    assert np.isclose(log_prob, max(paths.values()), rtol=1e-12)
    assert tuple(path) == max(paths, key=paths.get)


def test_warm_start_from_a_fitted_hsmm_keeps_its_durations():
    demos = _left_right_demos(np.random.default_rng(15))
    model = HSMM(4, topology="left-right", init="kbins", random_state=0).fit(demos)
    first = model.duration_means_.copy()
    model.set_params(init_params="mc").fit(demos)  # start from the learned priors and transitions
    np.testing.assert_allclose(model.duration_means_, first, rtol=0.1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"min_duration_std": 0.0}, "min_duration_std"), ({"max_duration": 0}, "max_duration")],
)
def test_bad_duration_hyper_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        HSMM(2, **kwargs).fit(_left_right_demos(np.random.default_rng(16))[:3])
