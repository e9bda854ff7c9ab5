"""TP-GMM / TP-HSMM: per-frame M-step, weights, generalisation to new frames, persistence."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from netlfd.models import GMR, load, save
from netlfd.models.frames import Frame
from netlfd.models.taskparam import TPHSMM, TPGaussianMixture


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def reach(start, goal, T, rng, noise=0.002):
    """Minimum-jerk reach with a sideways bump of 8 cm (a shape tied to the start-goal axis)."""
    tau = np.linspace(0.0, 1.0, T)
    phi = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    u = goal - start
    n = np.array([-u[1], u[0]]) / np.linalg.norm(u)
    x = start + np.outer(phi, u) + np.outer(0.08 * np.sin(np.pi * phi), n)
    return x + rng.normal(scale=noise, size=x.shape)


def frames_for(start, goal):
    R = _rot(np.arctan2(goal[1] - start[1], goal[0] - start[0]))
    return [Frame(R, start), Frame(R, goal)]


def reach_data(seed=0, n_demos=6, T=100):
    rng = np.random.default_rng(seed)
    X, F = [], []
    for _ in range(n_demos):
        s = rng.uniform(-0.2, 0.2, 2)
        a, length = rng.uniform(-0.6, 0.6), rng.uniform(0.4, 0.7)
        g = s + length * np.array([np.cos(a), np.sin(a)])
        X.append(reach(s, g, T, rng))
        F.append(frames_for(s, g))
    return X, F


def test_emission_is_product_of_frame_densities():
    X, F = reach_data()
    model = TPHSMM(n_states=4, n_iter=5, random_state=0).fit(X, F)
    log_em = model.log_emission(X[2], F[2])
    ref = np.zeros_like(log_em)
    for i in range(4):
        for j, frame in enumerate(F[2]):
            ref[:, i] += multivariate_normal(model.frame_means_[i, j], model.frame_covariances_[i, j]).logpdf(
                frame.to_local(X[2])
            )
    np.testing.assert_allclose(log_em, ref, rtol=1e-10, atol=1e-8)
    off = model.covariances_[:, :2, 2:]
    assert np.all(off == 0.0)


def test_weighted_m_step_is_per_frame_fixed_point():
    """At convergence each frame's mean/covariance are the w*gamma-weighted moments of its coordinates."""
    X, F = reach_data(seed=1, n_demos=4, T=60)
    rng = np.random.default_rng(5)
    w = [rng.uniform(0.1, 1.0, size=len(x)) for x in X]
    model = TPGaussianMixture(n_states=3, n_iter=2000, tol=1e-12, reg_covar=0.0).fit(X, F, w)
    resp = np.concatenate([model.predict_proba(x, f) for x, f in zip(X, F, strict=True)])
    rw = resp * np.concatenate(w)[:, None]
    for j in range(2):
        local = np.concatenate([f[j].to_local(x) for x, f in zip(X, F, strict=True)])
        for i in range(3):
            mu = rw[:, i] @ local / rw[:, i].sum()
            diff = local - mu
            cov = (diff * rw[:, i : i + 1]).T @ diff / rw[:, i].sum()
            np.testing.assert_allclose(model.frame_means_[i, j], mu, atol=1e-6)
            np.testing.assert_allclose(model.frame_covariances_[i, j], cov, atol=1e-6)


@pytest.mark.parametrize("cls", [TPGaussianMixture, TPHSMM])
def test_uniform_weights_equal_unweighted(cls):
    X, F = reach_data(seed=2, n_demos=4, T=50)
    ref = cls(n_states=4, n_iter=20, random_state=0).fit(X, F)
    for c in (1.0, 0.37):
        model = cls(n_states=4, n_iter=20, random_state=0).fit(X, F, [c] * len(X))
        np.testing.assert_allclose(model.means_, ref.means_, atol=1e-9)
        np.testing.assert_allclose(model.covariances_, ref.covariances_, atol=1e-9)


@pytest.mark.parametrize(
    ("cls", "kwargs"),
    [(TPGaussianMixture, {}), (TPHSMM, {"topology": "full"}), (TPHSMM, {"topology": "left-right"})],
)
def test_zero_weight_demonstration_equals_removal(cls, kwargs):
    X, F = reach_data(seed=3, n_demos=5, T=50)
    X[1] = X[1][:35] + 0.3  # an odd demonstration (other length, offset) that must not matter
    F[1] = frames_for(X[1][0], X[1][-1])
    weights = [1.0, 0.0, 0.5, 1.0, 0.8]
    a = cls(n_states=4, n_iter=15, random_state=0, **kwargs).fit(X, F, weights)
    keep = [m for m in range(5) if m != 1]
    b = cls(n_states=4, n_iter=15, random_state=0, **kwargs).fit(
        [X[m] for m in keep], [F[m] for m in keep], [weights[m] for m in keep]
    )
    np.testing.assert_allclose(a.means_, b.means_, atol=1e-9)
    np.testing.assert_allclose(a.covariances_, b.covariances_, atol=1e-9)
    if cls is TPHSMM:
        np.testing.assert_allclose(a.transmat_, b.transmat_, atol=1e-9)
        np.testing.assert_allclose(a.duration_means_, b.duration_means_, atol=1e-9)


def test_tp_gmm_generalises_to_new_frames():
    """TP-GMM on (time, x, y): the first / last components sit at the new start / goal."""
    X, F = reach_data(seed=4)
    T = len(X[0])
    t = np.linspace(0.0, 1.0, T)[:, None]
    Xt = [np.hstack([t, x]) for x in X]

    def with_time(frames):
        out = []
        for f in frames:
            A = np.eye(3)
            A[1:, 1:] = f.A
            out.append(Frame(A, np.concatenate([[0.0], f.b])))
        return out

    model = TPGaussianMixture(n_states=6, random_state=0).fit(Xt, [with_time(f) for f in F])
    for s, g in [
        (np.array([0.5, 0.3]), np.array([0.1, -0.4])),
        (np.array([-1.0, 1.0]), np.array([-0.3, 1.6])),
    ]:
        mean, _ = model.to_global(with_time(frames_for(s, g)))
        order = np.argsort(mean[:, 0])
        assert np.linalg.norm(mean[order[0], 1:] - s) < 0.02
        assert np.linalg.norm(mean[order[-1], 1:] - g) < 0.02


def test_global_model_feeds_gmr_and_reproduction():
    """TP-GMM + GMR on time: the regressed path for new frames starts and ends at the new points."""
    X, F = reach_data(seed=10)
    t = np.linspace(0.0, 1.0, len(X[0]))[:, None]

    def with_time(frames):
        out = []
        for f in frames:
            A = np.eye(3)
            A[1:, 1:] = f.A
            out.append(Frame(A, np.concatenate([[0.0], f.b])))
        return out

    model = TPGaussianMixture(n_states=6, random_state=0).fit(
        [np.hstack([t, x]) for x in X], [with_time(f) for f in F]
    )
    s, g = np.array([0.4, -0.6]), np.array([1.0, -0.1])
    glob = model.global_model(with_time(frames_for(s, g)))
    assert type(glob).__name__ == "GaussianMixture"
    np.testing.assert_allclose(glob.weights_, model.weights_)
    mu, _ = GMR(glob, in_dims=[0], out_dims=[1, 2]).predict(np.array([[0.0], [1.0]]))
    assert np.linalg.norm(mu[0] - s) < 0.02 and np.linalg.norm(mu[1] - g) < 0.02
    hsmm = TPHSMM(n_states=4, n_iter=10, random_state=0).fit(X, F).global_model(frames_for(s, g))
    assert type(hsmm).__name__ == "HSMM" and hsmm.forward_variable(n_steps=20).shape == (20, 4)


def test_time_varying_constant_frames_equal_static_frames():
    X, F = reach_data(seed=5, n_demos=3, T=40)
    F_tv = [[Frame(np.tile(f.A, (40, 1, 1)), np.tile(f.b, (40, 1))) for f in row] for row in F]
    a = TPHSMM(n_states=3, n_iter=10).fit(X, F)
    b = TPHSMM(n_states=3, n_iter=10).fit(X, F_tv)
    np.testing.assert_allclose(a.means_, b.means_, atol=1e-10)
    mean_tv, _ = b.to_global(F_tv[0])
    mean_st, _ = a.to_global(F[0])
    assert mean_tv.shape == (40, 3, 2)
    np.testing.assert_allclose(mean_tv[17], mean_st, atol=1e-10)


def test_restarts_keep_the_best_run():
    X, F = reach_data(seed=6, n_demos=4, T=50)
    best = TPGaussianMixture(n_states=5, init="random", n_init=4, random_state=3).fit(X, F)
    seeds = np.random.default_rng(3).integers(2**31 - 1, size=4)
    finals = [
        TPGaussianMixture(n_states=5, init="random", random_state=int(s)).fit(X, F).monitor_.history[-1]
        for s in seeds
    ]
    assert best.monitor_.history[-1] == pytest.approx(max(finals))
    assert best.n_init == 4 and best.random_state == 3


def test_save_load_round_trip(tmp_path):
    X, F = reach_data(seed=7, n_demos=3, T=40)
    model = TPHSMM(n_states=3, n_iter=10, random_state=0).fit(X, F)
    loaded = load(save(model, tmp_path / "tphsmm"))
    assert isinstance(loaded, TPHSMM) and loaded.n_frames_ == 2 and loaded.frame_dim_ == 2
    new = frames_for(np.array([0.3, 0.3]), np.array([0.9, 0.1]))
    for got, ref in zip(loaded.to_global(new), model.to_global(new), strict=True):
        np.testing.assert_allclose(got, ref)
    assert loaded.score(X, F) == pytest.approx(model.score(X, F))
    np.testing.assert_array_equal(loaded.predict(X[0], F[0]), model.predict(X[0], F[0]))


def test_sampling_follows_the_global_product():
    X, F = reach_data(seed=9, n_demos=4, T=60)
    model = TPHSMM(n_states=3, n_iter=10, random_state=0).fit(X, F)
    new = frames_for(np.array([1.0, 1.0]), np.array([1.5, 0.5]))
    mean, cov = model.to_global(new)
    Y, states = model.sample(4000, new, random_state=1)
    for i in range(3):
        np.testing.assert_allclose(
            Y[states == i].mean(axis=0),
            mean[i],
            atol=5 * np.sqrt(cov[i].max()) / np.sqrt((states == i).sum()) + 1e-4,
        )
    gmm = TPGaussianMixture(n_states=3, random_state=0).fit(X, F)
    Z, labels = gmm.sample(3000, new, random_state=2)
    g_mean, _ = gmm.to_global(new)
    i = np.bincount(labels).argmax()
    assert np.linalg.norm(Z[labels == i].mean(axis=0) - g_mean[i]) < 0.01


def test_bad_input_names_demonstration_and_frame():
    X, F = reach_data(seed=8, n_demos=3, T=30)
    bad = [list(f) for f in F]
    bad[2][1] = (np.zeros((2, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="demonstration 2, frame 1: A is singular"):
        TPHSMM(n_states=2).fit(X, bad)
    with pytest.raises(ValueError, match="demonstration 1 has 1 frames"):
        TPHSMM(n_states=2).fit(X, [F[0], F[1][:1], F[2]])
    Xn = [x.copy() for x in X]
    Xn[1][4, 0] = np.nan
    with pytest.raises(ValueError, match="demonstration 1 has a non-finite value"):
        TPHSMM(n_states=2).fit(Xn, F)
    model = TPHSMM(n_states=2, n_iter=3).fit(X, F)
    with pytest.raises(ValueError, match="got 1 frames, the model has 2"):
        model.to_global(F[0][:1])


def test_missing_frames_are_named():
    from netlfd.models import TPHSMM

    with pytest.raises(ValueError, match="frames must be one list of frames per demonstration"):
        TPHSMM(2).fit([np.zeros((10, 2))], None)
