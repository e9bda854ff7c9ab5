"""Issue 8, item 7: wrong arguments to the public API give a ValueError that names them; EM and duration
problems are not silent."""

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from sklearn.exceptions import ConvergenceWarning

from netlfd.control import LQT
from netlfd.control.reproduction import reproduce, state_sequence
from netlfd.models import GMR, HSMM, TPHSMM, GaussianHMM, GaussianMixture
from netlfd.online.pathplan import PathPlanner


def _demos(n=3, T=60):
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]])
    return [centres[np.repeat(np.arange(4), T // 4)] + 0.2 * rng.normal(size=(T, 2)) for _ in range(n)]


def _frames(demos):
    return [[(np.eye(2), np.zeros(2)), (np.eye(2), np.ones(2))] for _ in demos]


def test_gmr_on_an_unfitted_model():
    with pytest.raises(ValueError, match="GMR needs a fitted model: GaussianMixture has no means_"):
        GMR(GaussianMixture(2), [0], [1])


def test_task_parameterized_without_frames():
    demos = _demos()
    with pytest.raises(ValueError, match="frames must be one list of frames per demonstration, got NoneType"):
        TPHSMM(2).fit(demos)
    model = TPHSMM(2, n_iter=3, tol=-np.inf, random_state=0).fit(demos, _frames(demos))
    for bad in (None, 5, "ab"):
        with pytest.raises(ValueError, match="to_global needs the 2 frames"):
            model.to_global(bad)
    with pytest.raises(ValueError, match="demonstration 1: frames must be a non-empty list"):
        TPHSMM(2).fit(demos, [_frames(demos)[0], None, _frames(demos)[0]])


@pytest.mark.parametrize("cls", [GaussianMixture, GaussianHMM, HSMM])
@pytest.mark.parametrize("name", ["params", "init_params"])
def test_params_letters_are_checked(cls, name):
    with pytest.raises(ValueError, match=f"{name} must be a string of the letters"):
        cls(2, **{name: "xyz"}).fit(_demos())
    with pytest.raises(ValueError, match=name):
        cls(2, **{name: 3}).fit(_demos())


def test_em_that_stops_at_n_iter_warns():
    for cls in (GaussianMixture, GaussianHMM, HSMM):
        with pytest.warns(ConvergenceWarning, match="n_iter=1 without converging"):
            cls(3, n_iter=1, init="kbins", random_state=0).fit(_demos())
        with warnings.catch_warnings():
            warnings.simplefilter("error", ConvergenceWarning)
            cls(3, n_iter=2, tol=-np.inf, init="kbins", random_state=0).fit(_demos())  # asked for
            cls(3, n_iter=200, init="kbins", random_state=0).fit(_demos())  # converges


def test_max_duration_far_below_the_learned_durations_warns():
    with pytest.warns(UserWarning, match="max_duration=5 truncates the learned durations"):
        HSMM(4, topology="left-right", init="kbins", max_duration=5, random_state=0).fit(_demos())
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        HSMM(4, topology="left-right", init="kbins", max_duration=40, random_state=0).fit(_demos())
    with pytest.raises(ValueError, match="max_duration must be an integer"):
        HSMM(2, max_duration=2.5).fit(_demos())


def _jumping_hsmm():
    # A full-topology HSMM whose last state leads back to the first: past the demonstrations' length the
    # forward variable starts the skill over.
    model = HSMM(4, init="kbins", random_state=0).fit(_demos())
    model.transmat_ = np.roll(np.eye(4), 1, axis=1)
    return model


def test_reproduction_state_sequence_does_not_jump_back_by_default():
    model = _jumping_hsmm()
    h = model.forward_variable(n_steps=200)
    plain = h.argmax(axis=1)
    assert (np.diff(plain) < 0).any()  # the model alone does go back
    guarded = state_sequence(h)
    assert (np.diff(guarded) >= 0).all()
    assert guarded[-1] == 3
    np.testing.assert_array_equal(state_sequence(h, revisit=True), plain)
    rep = reproduce(model, LQT(dt=0.01, n_dims=2), 200)
    assert (np.diff(rep.states) >= 0).all() and rep.states[-1] == 3
    assert (np.diff(reproduce(model, LQT(dt=0.01, n_dims=2), 200, revisit=True).states) < 0).any()


def test_state_sequence_guard_by_hand():
    h = np.array([[0.9, 0.1, 0.0], [0.2, 0.8, 0.0], [0.7, 0.2, 0.1], [0.5, 0.1, 0.4], [0.9, 0.0, 0.1]])
    np.testing.assert_array_equal(state_sequence(h), [0, 1, 1, 2, 2])


def test_reproduce_arguments():
    with pytest.raises(ValueError, match="n_steps must be an integer"):
        reproduce(_jumping_hsmm(), LQT(dt=0.01, n_dims=2), 2.5)
    with pytest.raises(ValueError, match="not fitted"):
        reproduce(HSMM(2), LQT(dt=0.01, n_dims=2), 10)


def _planner_model():
    A = np.array([[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 0.0, 1.0]])
    return SimpleNamespace(
        transmat_=A, means_=np.eye(3), covariances_=np.broadcast_to(np.eye(3), (3, 3, 3)).copy()
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"threshold": np.nan}, "threshold must be a transition probability"),
        ({"threshold": 2.0}, "threshold must be a transition probability"),
        ({"threshold": -0.1}, "threshold"),
        ({"max_expansions": 0}, "max_expansions must be an integer of at least 1"),
        ({"max_expansions": 2.5}, "max_expansions"),
        ({"n_demos": 0}, "n_demos"),
        ({"n_candidates": 0}, "n_candidates"),
        ({"n_history": -1}, "n_history"),
    ],
)
def test_path_planner_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PathPlanner(_planner_model(), [2], **{"n_demos": 1, **kwargs})


def test_path_planner_model_and_states():
    with pytest.raises(ValueError, match="final_states must be state indices"):
        PathPlanner(_planner_model(), [1.5], 1)
    broken = _planner_model()
    broken.transmat_ = broken.transmat_ * np.nan
    with pytest.raises(ValueError, match="non-finite"):
        PathPlanner(broken, [2], 1)
    with pytest.raises(ValueError, match="no transmat_"):
        PathPlanner(SimpleNamespace(), [2], 1)
    planner = PathPlanner(_planner_model(), [2], 1)
    for bad in (3, -1, 0.5):
        with pytest.raises(ValueError, match="current must be a state index"):
            planner.plan(bad)
    assert planner.decide(0) in (1, 2)


@pytest.mark.parametrize("bad", [0, -1, 2.5, "3", None, True])
def test_sample_sizes_are_checked(bad):
    demos = _demos()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        models = [
            cls(2, init="kbins", random_state=0).fit(demos) for cls in (GaussianMixture, GaussianHMM, HSMM)
        ]
    for model in models:
        with pytest.raises(ValueError, match="n_s"):
            model.sample(bad)
    with pytest.raises(ValueError, match="n_steps"):
        models[2].forward_variable(n_steps=bad if bad is not None else 0)
    with pytest.raises(ValueError, match="not fitted"):
        HSMM(2).sample(5)


def test_warnings_point_at_the_callers_fit():
    with pytest.warns(ConvergenceWarning) as caught:
        HSMM(3, n_iter=1, init="kbins", random_state=0).fit(_demos())
    assert caught[0].filename == __file__
    demos = _demos()
    with pytest.warns(ConvergenceWarning) as caught:
        TPHSMM(2, n_iter=1, n_init=2, random_state=0).fit(demos, _frames(demos))
    assert all(w.filename == __file__ for w in caught)
