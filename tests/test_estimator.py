"""The disturbance estimator: identities, scikit-learn's conventions, coverage and errors.

Coverage tolerances come from measurements with the same seeds (values next to them); the
full-size Monte Carlo is ``benches/estimator_coverage.py``.
"""

import pickle

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented


def sinc_data(seed, n=301, noise=0.1):
    rng = np.random.default_rng(seed)
    x = np.linspace(-3.0, 3.0, n)[:, None]
    return x, np.sinc(x[:, 0]) + noise * rng.standard_normal(n)


@pytest.fixture(scope="module")
def sinc_fit():
    x, y = sinc_data(0)
    return sp.Estimator().fit(x, y), x, y


def rbf(a, b, sigma):
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
    return np.exp(-d2 / sigma**2)


# -- scikit-learn's conventions ---------------------------------------------------------------


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning")
def test_check_estimator_passes():
    pytest.importorskip("sklearn")
    from sklearn.utils.estimator_checks import check_estimator

    results = check_estimator(sp.Estimator(), on_fail=None)
    failed = [
        (r["check_name"], repr(r["exception"])) for r in results if r["status"] == "failed"
    ]
    assert not failed
    assert sum(r["status"] == "passed" for r in results) >= 45


def test_params_repr_and_fitted_attributes(sinc_fit):
    est, x, y = sinc_fit
    assert repr(sp.Estimator()) == "Estimator()"
    shown = repr(sp.Estimator(bandwidth=0.5, pilot="match"))
    assert shown == "Estimator(bandwidth=0.5, pilot='match')"
    params = sp.Estimator(regularization=3.0).get_params()
    assert params["regularization"] == 3.0 and params["bandwidth"] is None
    e = sp.Estimator().set_params(bandwidth=0.7)
    assert e.bandwidth == 0.7 and not hasattr(e, "bandwidth_")
    bad = sp.InvalidParameterError
    raises_documented(lambda: e.set_params(width=1.0), bad, "invalid parameter")
    # Tuned values exposed; the optimum of smooth low-noise sinc sits at large γ.
    assert est.regularization_ > 1e3 and 0.2 < est.bandwidth_ < 5
    assert est.n_features_in_ == 1 and est.n_outputs_ == 1
    assert est.dual_coef_.shape == (301,)
    assert est.hyperparameters_[0]["main"] == (est.regularization_, est.bandwidth_)


def test_not_fitted_is_documented_and_hasattr_false():
    est = sp.Estimator()
    assert not hasattr(est, "bandwidth_")
    for call in (lambda: est.predict([[0.0]]), lambda: est.confidence_interval([[0.0]])):
        with pytest.raises(sp.NotFittedError, match="not fitted"):
            call()


def test_pickle_round_trips_exactly(sinc_fit):
    est, x, _ = sinc_fit
    again = pickle.loads(pickle.dumps(est))
    xt = np.linspace(-2.9, 2.9, 57)[:, None]
    assert np.array_equal(again.predict(xt), est.predict(xt))
    for a, b in zip(again.confidence_interval(xt), est.confidence_interval(xt)):
        assert np.array_equal(a, b)
    assert again.get_params() == est.get_params()
    assert again.bandwidth_ == est.bandwidth_


@pytest.mark.parametrize("options", [{}, {"bandwidth": 0.02, "regularization": 100.0}],
                         ids=["tuned", "rough"])
def test_pickle_grows_linearly_and_keeps_intervals(options):
    # The smoother matrices (n² numbers) are refactored on load, not pickled: measured 0.12 MB
    # for the rough fit at n = 800 (dense smoothers; 5.1 MB before) and 0.06 MB tuned at 400.
    rng = np.random.default_rng(31)
    n = 800
    X = rng.uniform(0.0, 1.0, (n, 2))
    y = np.c_[np.sign(X[:, 0] - 0.5), np.cos(2 * X[:, 1])] + 0.05 * rng.standard_normal((n, 2))
    est = sp.Estimator(**options).fit(X, y)
    data = pickle.dumps(est)
    assert len(data) <= 8 * n * (2 + 10 * 2) + 8192, len(data)
    again = pickle.loads(data)
    Q = rng.uniform(0.0, 1.0, (200, 2))
    for a, b in [(again.predict(Q), est.predict(Q)),
                 (again.confidence_interval(Q), est.confidence_interval(Q)),
                 (again.prediction_interval(Q), est.prediction_interval(Q)),
                 (again.disturbance_boxes(Q, 0.5)[:2], est.disturbance_boxes(Q, 0.5)[:2]),
                 (again.loo_residuals(), est.loo_residuals())]:
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_every_byte_flip_of_a_saved_estimator_is_refused(sinc_fit):
    est, x, _ = sinc_fit
    loader, (data,) = est._model.__reduce__()
    assert np.array_equal(loader(data).predict(x), est._model.predict(x))
    rng = np.random.default_rng(29)
    accepted = []
    for i, mask in zip(rng.integers(0, len(data), 200), rng.integers(1, 256, 200)):
        bad = data[:i] + bytes([data[i] ^ int(mask)]) + data[i + 1:]
        try:
            loader(bad)
        except sp.InvalidParameterError as err:
            assert "could not restore saved state" in str(err)
        else:
            accepted.append(int(i))
    assert accepted == []
    with pytest.raises(sp.InvalidParameterError, match="checksum does not match"):
        loader(data[:30] + bytes([data[30] ^ 0x40]) + data[31:])


_INTERRUPTED_FIT = """
import pickle, sys, time
import numpy as np
import safeplan as sp

rng = np.random.default_rng(0)
small = sp.Estimator().fit(rng.uniform(-1, 1, (40, 2)), rng.standard_normal(40))
before = pickle.dumps(small)
x = rng.uniform(-1, 1, ({n}, 2))
y = np.sin(3 * x[:, 0]) * x[:, 1] + 0.1 * rng.standard_normal({n})
print("fitting", flush=True)
try:
    small.fit(x, y)
except KeyboardInterrupt:
    print("interrupted", flush=True)
else:
    print("finished", flush=True)
assert pickle.dumps(small) == before, "the estimator changed"
assert small.n_features_in_ == 2 and small.dual_coef_.shape == (40,)
print("unchanged", flush=True)
"""


def test_ctrl_c_interrupts_a_long_fit_and_leaves_the_estimator_as_it_was():
    # Before: 10.8 s from Ctrl-C to the exception at n = 1500 (none within 90 s at n = 4000).
    import signal
    import subprocess
    import sys
    import time

    with subprocess.Popen([sys.executable, "-c", _INTERRUPTED_FIT.format(n=1500)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as child:
        try:
            assert child.stdout.readline().strip() == "fitting"
            time.sleep(1.0)  # well inside the tuning (the whole fit takes seconds)
            sent = time.perf_counter()
            child.send_signal(signal.SIGINT)
            assert child.stdout.readline().strip() == "interrupted"
            latency = time.perf_counter() - sent
            assert child.stdout.readline().strip() == "unchanged", child.stderr.read()
        finally:
            child.kill()
    # Measured 0.05-0.06 s (the wait for the fit checks for Ctrl-C every 50 ms).
    assert latency < 0.5


def test_shapes_one_and_many_outputs():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (120, 2))
    y = np.column_stack([np.sin(3 * x[:, 0]), np.cos(2 * x[:, 1]), x[:, 0] * x[:, 1]])
    y += 0.05 * rng.standard_normal(y.shape)
    est = sp.Estimator().fit(x, y)
    xt = rng.uniform(0.1, 0.9, (9, 2))
    assert est.predict(xt).shape == (9, 3)
    lo, hi = est.confidence_interval(xt, simultaneous=True)
    assert lo.shape == hi.shape == (9, 3) and (lo < hi).all()
    lo1, hi1 = sp.Estimator().fit(x, y[:, 0]).prediction_interval(xt)
    assert lo1.shape == (9,)
    # An (n, 1) target keeps its column.
    column = sp.Estimator(regularization=10.0, bandwidth=0.5).fit(x, y[:, :1])
    assert column.predict(xt).shape == (9, 1)
    # One model per output when hyper-parameters are not shared.
    sep = sp.Estimator(share_hyperparameters=False).fit(x, y)
    assert np.shape(sep.bandwidth_) == (3,)


# -- identities ---------------------------------------------------------------------------------


def test_identities_on_the_training_points():
    x, y = sinc_data(2, n=80)
    est = sp.Estimator(regularization=50.0, bandwidth=0.8).fit(x, y)
    assert abs(est.dual_coef_.sum()) < 1e-9 * np.abs(est.dual_coef_).sum()  # 1ᵀα = 0
    L = est.smoother_rows(x)
    assert np.allclose(L.sum(axis=1), 1.0, atol=1e-10)  # rows of L sum to one
    assert np.allclose(L @ y, est.predict(x), atol=1e-10)  # L Y = the fit
    # At new points too: predict = l(x)ᵀ Y.
    xt = np.linspace(-2.5, 2.5, 11)[:, None]
    assert np.allclose(est.smoother_rows(xt) @ y, est.predict(xt), atol=1e-10)


def test_closed_form_loo_equals_brute_force():
    x, y = sinc_data(3, n=40)
    params = dict(regularization=20.0, bandwidth=0.9)
    loo = sp.Estimator(**params).fit(x, y).loo_residuals()
    for i in range(0, 40, 7):
        keep = np.arange(40) != i
        refit = sp.Estimator(**params).fit(x[keep], y[keep])
        assert loo[i] == pytest.approx(y[i] - refit.predict(x[i : i + 1])[0], rel=1e-7, abs=1e-10)


def test_kernel_ridge_matches_with_an_unpenalised_intercept():
    """LS-SVM = kernel ridge regression whose kernel gains a constant c → ∞ (a free intercept)."""
    pytest.importorskip("sklearn")
    from sklearn.kernel_ridge import KernelRidge

    x, y = sinc_data(4, n=60)
    gamma, sigma = 30.0, 0.7
    est = sp.Estimator(regularization=gamma, bandwidth=sigma).fit(x, y)
    xt = np.linspace(-2.8, 2.8, 25)[:, None]
    c = 1e5
    krr = KernelRidge(alpha=1.0 / gamma, kernel="precomputed").fit(rbf(x, x, sigma) + c, y)
    assert np.allclose(krr.predict(rbf(xt, x, sigma) + c), est.predict(xt), atol=1e-6)
    # And without the intercept (data centred, c = 0) they differ by the bias term only.
    plain = KernelRidge(alpha=1.0 / gamma, kernel="rbf", gamma=1.0 / sigma**2).fit(x, y)
    assert np.abs(plain.predict(xt) - est.predict(xt)).max() < 0.05


# -- coverage (small Monte Carlo; full size in benches/estimator_coverage.py) ----------------


def test_confidence_and_prediction_coverage_small_monte_carlo():
    xt = np.linspace(-2.5, 2.5, 41)[:, None]
    truth = np.sinc(xt[:, 0])
    ci, pi = [], []
    for rep in range(12):
        x, y = sinc_data(100 + rep)
        est = sp.Estimator().fit(x, y)
        lo, hi = est.confidence_interval(xt)
        ci.append(((lo <= truth) & (truth <= hi)).mean())
        new = truth + 0.1 * np.random.default_rng(1000 + rep).standard_normal(truth.shape)
        plo, phi = est.prediction_interval(xt)
        pi.append(((plo <= new) & (new <= phi)).mean())
    # Measured with these seeds: CI 0.953, PI 0.957 (nominal 0.95; MC error about ±0.02).
    assert 0.88 <= np.mean(ci) <= 0.99
    assert 0.90 <= np.mean(pi) <= 0.99


# -- disturbance sets for the planner ------------------------------------------------------------


@pytest.fixture(scope="module")
def field_fit():
    """Samples of a constant disturbance (0.1, -0.05) along the line y = 0.5 of the plane."""
    rng = np.random.default_rng(5)
    x = np.column_stack([np.linspace(0.05, 0.95, 200), np.full(200, 0.5)])
    y = np.array([0.1, -0.05]) + 0.02 * rng.standard_normal((200, 2))
    return sp.Estimator(bandwidth=0.2, regularization=100.0).fit(x, y)


def test_disturbance_boxes_use_the_prior_away_from_data(field_fit):
    est = field_fit
    # A quarter of the bandwidth (0.05), capped at three median data spacings (0.9 / 199).
    assert est.coverage_radius() == pytest.approx(3 * 0.9 / 199)
    pts = np.array([[0.5, 0.5], [0.5, 0.51], [0.5, 0.53], [0.5, 0.9], [0.05, 0.05]])
    lo, hi, covered = est.disturbance_boxes(pts, prior_bound=0.5)
    assert covered.tolist() == [True, True, False, False, False]
    lo, hi, covered = est.disturbance_boxes(pts[[0, 2, 3, 4]], prior_bound=0.5,
                                            coverage_radius=0.05)
    pts = pts[[0, 2, 3, 4]]
    assert covered.tolist() == [True, True, False, False]
    assert (lo[2:] == -0.5).all() and (hi[2:] == 0.5).all()
    # Near the data the box holds the true value and is much tighter than the prior (1.0 wide);
    # calibrated on leave-one-out residuals it covers observations, not only the mean: about
    # ±3 noise sd (0.02) here, measured 0.13 wide.
    truth = np.array([0.1, -0.05])
    assert ((lo[:2] <= truth) & (truth <= hi[:2])).all()
    assert (hi[:2] - lo[:2]).max() < 0.15
    # Off the data the box widens by L·δ (the Lipschitz margin), L from the fit's slope.
    slope = est.lipschitz()
    assert slope.shape == (2,) and (slope >= 0).all()
    wide_lo, wide_hi, _ = est.disturbance_boxes(pts[:2], prior_bound=0.5, lipschitz=1.0,
                                                coverage_radius=0.05)
    band_lo, band_hi, _ = est.disturbance_boxes(pts[:2], prior_bound=0.5, lipschitz=0.0,
                                                coverage_radius=0.05)
    data = np.column_stack([np.linspace(0.05, 0.95, 200), np.full(200, 0.5)])
    delta = np.linalg.norm(pts[:2, None, :] - data[None], axis=2).min(axis=1)
    assert delta[1] == pytest.approx(0.03, abs=1e-3)
    assert np.allclose(band_lo - wide_lo, delta[:, None]) and np.allclose(wide_hi - band_hi,
                                                                          delta[:, None])
    r = est.disturbance_bound(pts, prior_bound=0.5, coverage_radius=0.05)
    assert np.hypot(0.1, 0.05) < r < 0.2
    assert est.disturbance_bound(pts[2:], prior_bound=0.5) == 0.5  # nothing covered


def test_disturbance_field_is_conservative_and_drives_a_planner(
    field_fit, default_world, default_goal
):
    est = field_fit
    boxes = est.disturbance_field([0, 0], [1, 1], (21, 21), prior_bound=0.3)
    assert boxes.shape == [21, 21] and boxes.dim == 2
    # At any point the interpolated box contains the boxes of the four corners of its cell.
    for p in np.array([[0.52, 0.51], [0.31, 0.47], [0.13, 0.56], [0.9, 0.9]]):
        base = np.floor(p * 20)
        corners = np.array([base + [a, b] for a in (0, 1) for b in (0, 1)]) / 20
        nlo, nhi, _ = est.disturbance_boxes(corners, 0.3)
        blo, bhi = boxes.bounds(p)
        assert (blo <= nlo.min(axis=0) + 1e-12).all() and (bhi >= nhi.max(axis=0) - 1e-12).all()
    assert boxes.bounds([0.9, 0.9])[1].tolist() == [0.3, 0.3]  # the prior away from the data
    planner = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                         disturbance=boxes, seed=0)
    planner.solve(max_samples=2000)
    assert planner.disturbance_bound == pytest.approx(boxes.sup_norm)
    # Far from the data the set is the prior box, so the start (0.1, 0.1) is no faster than
    # under the prior box everywhere.
    prior = sp.DisturbanceBoxes([0, 0], [1, 1], np.full((2, 2, 2), -0.3), np.full((2, 2, 2), 0.3))
    wide = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                      disturbance=prior, seed=0)
    wide.solve(max_samples=2000)
    t, t_prior = planner.time_to_goal([0.1, 0.1]), wide.time_to_goal([0.1, 0.1])
    assert np.isfinite(t) and t <= t_prior + 1e-12
    # The learned set lies in the prior ball (box ∩ ball, the ball beyond the data): its bound
    # is at most R. Its discrete values are not ordered below the prior ball's game (the robust
    # max runs over other vertices near the data): measured 1.6085 s against 1.5820 s at 2000
    # samples, equal (1.4776 s) at 8000; the controller picks the lower certified time.
    assert boxes.prior_bound == 0.3 and boxes.sup_norm <= 0.3
    assert not boxes.contains([0.9, 0.9], [0.25, 0.25]) and boxes.contains([0.9, 0.9], [0.2, 0.2])
    ball = sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                      disturbance_bound=0.3, seed=0)
    ball.solve(max_samples=2000)
    assert t <= 1.03 * ball.time_to_goal([0.1, 0.1])
    assert pickle.loads(pickle.dumps(boxes)).bounds([0.4, 0.5])[0].tolist() == boxes.bounds(
        [0.4, 0.5])[0].tolist()
    raises_documented(
        lambda: sp.Planner(default_world, sp.SingleIntegrator(dim=2, max_speed=1.0), default_goal,
                           disturbance=boxes, disturbance_bound=0.3),
        sp.InvalidParameterError, "not both")


# -- errors -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "cls", "fragment"),
    [
        (lambda e: e.fit([[0.0], [np.nan], [1.0]], [0, 1, 2]), sp.InvalidParameterError, "NaN"),
        (lambda e: e.fit([[0.0], [1.0], [2.0]], [0, np.inf, 2]), sp.InvalidParameterError,
         "infinity"),
        (lambda e: e.fit([[0.0], [1.0], [2.0]], [0, 1]), sp.DimensionError, "inconsistent"),
        (lambda e: e.fit(np.zeros((0, 2)), np.zeros(0)), sp.DimensionError, "n_samples = 0"),
        (lambda e: e.fit([0.0, 1.0, 2.0], [0, 1, 2]), sp.DimensionError, "2-D"),
        (lambda e: e.fit([[0.0], [1.0], [2.0]], None), sp.InvalidParameterError, "requires y"),
        (lambda e: e.set_params(bandwidth=-1.0).fit([[0.0], [1.0], [2.0]], [0, 1, 2]),
         sp.InvalidParameterError, "bandwidth"),
        (lambda e: e.set_params(pilot="best").fit([[0.0], [1.0], [2.0]], [0, 1, 2]),
         sp.InvalidParameterError, "pilot"),
        (lambda e: e.fit([[0.0], [1.0], [2.0]], [0, 1j, 2]), sp.InvalidParameterError,
         "Complex data not supported"),
    ],
)
def test_bad_fit_input(call, cls, fragment):
    raises_documented(lambda: call(sp.Estimator()), cls, fragment)


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_alpha_outside_unit_interval(sinc_fit, alpha):
    est = sinc_fit[0]
    bad = sp.InvalidParameterError
    raises_documented(lambda: est.confidence_interval([[0.0]], alpha), bad, "significance level")
    raises_documented(lambda: est.prediction_interval([[0.0]], alpha), bad, "significance level")


@pytest.mark.parametrize("options", [{"lipschitz": 1 + 0j}, {"coverage_radius": np.complex128(0.1)},
                                     {"alpha": np.complex128(0.05)}])
def test_complex_set_options_are_refused(sinc_fit, options):
    # NumPy once read them as their real part, with a mere warning.
    est = sinc_fit[0]
    raises_documented(lambda: est.disturbance_boxes([[0.0]], 0.5, **options),
                      sp.InvalidParameterError, "complex|real")


def test_wrong_query_width_and_nan(sinc_fit):
    est = sinc_fit[0]
    raises_documented(lambda: est.predict([[0.0, 1.0]]), sp.DimensionError, "features")
    raises_documented(lambda: est.predict([[np.nan]]), sp.InvalidParameterError, "NaN")


def test_singular_system_is_reported():
    # Duplicated inputs with an enormous γ and a tiny bandwidth: Ω + I/γ is numerically singular.
    x = np.repeat([[0.0], [1.0], [2.0]], 2, axis=0)
    y = [0.0, 0.1, 1.0, 0.9, 0.0, 0.1]
    raises_documented(lambda: sp.Estimator(regularization=1e14, bandwidth=1e-3).fit(x, y),
                      sp.SingularDataError, "ill-conditioned")


def test_python_defaults_are_the_native_ones_and_documented():
    """The constructor's defaults come from the core, and the docstring states the same values."""
    import ast
    import inspect
    import re

    native = sp._core.Lssvm.defaults()
    sig = inspect.signature(sp.Estimator)
    doc = sp.Estimator.__doc__
    for name, value in native.items():
        assert sig.parameters[name].default == value, name
        stated = re.search(rf"^\s*{name} : .*, default (.+)$", doc, re.M)
        assert stated is not None, name
        assert ast.literal_eval(stated.group(1).strip()) == value, name
