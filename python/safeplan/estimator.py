"""The disturbance estimator: LS-SVM regression with bias-corrected intervals.

:class:`Estimator` follows scikit-learn's conventions (it passes
``sklearn.utils.estimator_checks.check_estimator``) without depending on
scikit-learn: the numerical work is the native ``Lssvm`` of ``safeplan._core``,
run with the GIL released.

The learned-set rule
--------------------
The intervals are only meaningful at the data: they bound the error of the
estimate where it was fitted, not the change of the disturbance between data
points, and where the model is wrong (steps, spikes, outliers, heavy tails)
they under-cover even there. So the disturbance sets handed to the planner are
built by a rule that lives in the native core (``learned_set`` in
docs/design.md), sound by construction and never looser than the prior
``|d| ≤ R``:

* A point ``x`` is *covered* when its distance ``δ(x)`` to the nearest
  training input is at most the coverage radius
  ``min(σ/4, 3 s̄)``: a quarter of the smallest fitted bandwidth ``σ``, but
  at most three median data spacings ``s̄``, so that a wide bandwidth the
  data cannot confirm does not spread the coverage over the workspace.
* At a covered point, per component, the set is the simultaneous confidence
  band, widened to the conformal quantile of the closed-form leave-one-out
  residuals (validated on data the fit did not see) and to the worst
  leave-one-out error of the data within the coverage radius, widened by
  ``L_j δ(x)`` (``L_j`` a Lipschitz constant, by default twice the fit's
  largest gradient at the data), *intersected with the prior ball*.
* Elsewhere the set is the prior ball ``|d| ≤ R`` itself (not its box).
* With fewer than ``MIN_SAMPLES`` (30) samples no point is covered.

The Lipschitz margin is a modelling assumption (the disturbance varies no
faster than ``L``), not a theorem.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._real import real, real_array
from .exceptions import DimensionError, InvalidParameterError, NotFittedError

__all__ = ["Estimator"]

_PARAMS = (
    "regularization",
    "bandwidth",
    "heteroscedastic",
    "share_hyperparameters",
    "interval_variance",
    "pilot",
    "regularization_range",
    "bandwidth_range",
)

#: Fewest samples from which a learned set is built (the native rule's default).
MIN_SAMPLES = 30

#: The native defaults of the fit's options (the one place they are set is the core).
_DEFAULTS = _core.Lssvm.defaults()


def _as_float_array(value: Any, name: str) -> NDArray[np.float64]:
    """Converts input data the way scikit-learn does, with safeplan's exception types."""
    if hasattr(value, "toarray") or type(value).__module__.startswith("scipy.sparse"):
        raise TypeError(
            f"{name}: sparse input is not supported; pass a dense array (e.g. {name}.toarray())"
        )
    raw = np.asarray(value)
    if np.iscomplexobj(raw):
        raise InvalidParameterError(f"{name}: Complex data not supported")
    arr = np.asarray(raw, dtype=np.float64)
    if np.isnan(arr).any():
        raise InvalidParameterError(f"Input {name} contains NaN.")
    if np.isinf(arr).any():
        raise InvalidParameterError(
            f"Input {name} contains infinity or a value too large for dtype('float64')."
        )
    return arr


def _not_fitted_error() -> type[NotFittedError]:
    """safeplan's NotFittedError, also scikit-learn's when scikit-learn is loaded.

    scikit-learn's tools (``check_is_fitted``, ``check_estimator``) recognise only
    their own class; safeplan does not import scikit-learn itself.
    """
    sklearn_exceptions = sys.modules.get("sklearn.exceptions")
    if sklearn_exceptions is None:
        return NotFittedError
    if "sklearn" not in _NOT_FITTED:
        _NOT_FITTED["sklearn"] = type(
            "NotFittedError",
            (NotFittedError, sklearn_exceptions.NotFittedError),
            {"__module__": NotFittedError.__module__, "__doc__": NotFittedError.__doc__},
        )
    return _NOT_FITTED["sklearn"]


_NOT_FITTED: dict[str, type[NotFittedError]] = {}


def _check_alpha(alpha: float) -> float:
    if not (isinstance(alpha, (int, float, np.floating)) and 0.0 < real(alpha, "alpha") < 1.0):
        raise InvalidParameterError(
            f"alpha is a significance level and must lie in (0, 1), got {alpha!r}"
        )
    return float(alpha)


class Estimator:
    """LS-SVM regression of a disturbance with bias-corrected confidence intervals.

    Fits ``d̂(x) = Σ α_i K(x, X_i) + b`` with the RBF kernel
    ``K(x, z) = exp(-‖x - z‖² / σ²)`` (``σ`` the *bandwidth*; LS-SVMlab writes
    ``2·sig2`` for ``σ²``) and regularisation ``γ``, one model per output
    column, and estimates its smoothing bias (double smoothing with a
    fourth-order-kernel pilot) and noise variance (a second LS-SVM on the
    squared residuals), following De Brabanter et al., IEEE TNN 22(1), 2011.

    Parameters
    ----------
    regularization : float or None, default None
        ``γ > 0``. ``None``: chosen at ``fit`` by closed-form leave-one-out
        over ``regularization_range``.
    bandwidth : float or None, default None
        ``σ > 0``. ``None``: chosen at ``fit`` by closed-form leave-one-out.
        Inputs enter the kernel unscaled: give coordinates of comparable range.
    heteroscedastic : bool, default True
        Estimate a state-dependent noise variance; ``False`` uses one constant
        variance per output.
    share_hyperparameters : bool, default True
        All outputs share ``(γ, σ)`` and one factorisation (faster, and the
        usual case for the components of one disturbance).
    interval_variance : {"corrected", "smoother"}, default "corrected"
        ``"corrected"``: the variance of the bias-corrected centre (covers at
        the nominal level); ``"smoother"``: the paper's variance, which
        under-covers by 1-2 points.
    pilot : {"tuned", "match"}, default "tuned"
        How the bias pilot's hyper-parameters are chosen: by its own
        leave-one-out error, or equal to the main fit's.
    regularization_range : tuple of float, default (1e-3, 1e10)
        Search range of ``γ``.
    bandwidth_range : tuple of float or None, default None
        Search range of ``σ``; ``None``: from the median nearest-neighbour
        distance of the inputs to ``√10`` times their diameter.

    Attributes
    ----------
    regularization_ : float or ndarray of shape (n_outputs,)
        The ``γ`` used (an array when outputs were tuned separately).
    bandwidth_ : float or ndarray of shape (n_outputs,)
        The ``σ`` used.
    intercept_ : float or ndarray of shape (n_outputs,)
        The bias term ``b``.
    dual_coef_ : ndarray of shape (n_samples,) or (n_samples, n_outputs)
        The support values ``α`` (they sum to zero).
    hyperparameters_ : list of dict
        Per output, ``(γ, σ)`` of the main fit, the pilot and the variance model,
        and the leave-one-out score.
    n_features_in_ : int
        Number of input columns seen at ``fit``.
    n_outputs_ : int
        Number of output columns.

    Notes
    -----
    Cost and accuracy. Memory is ``O(n²)`` (at most 10 000 samples). When a
    kernel matrix has a small numerical rank (wide kernels: a pivoted Cholesky
    factor of rank at most ``n/2`` reaches a residual of ``1e-6/γ``), the fit
    runs in ``O(n r²)``: its coefficients (``dual_coef_``, ``intercept_``,
    ``predict``) are refined to those of the exact system, and the smoother
    behind the intervals, the leave-one-out residuals and the noise variances
    is the low-rank one, within about ``1e-5`` relative of the exact one, far
    inside the intervals' statistical error. Otherwise the exact ``O(n³)`` path
    is taken. Tuning runs one eigendecomposition per bandwidth tried (a
    low-rank one for wide kernels). Measured figures: ``BENCHMARKS.md``.

    Examples
    --------
    >>> import numpy as np, safeplan as sp
    >>> x = np.linspace(-3, 3, 101)[:, None]
    >>> y = np.sinc(x[:, 0]) + 0.1 * np.random.default_rng(0).standard_normal(101)
    >>> est = sp.Estimator().fit(x, y)
    >>> lo, hi = est.confidence_interval([[0.0], [1.0]], alpha=0.05)
    >>> bool((lo < hi).all())
    True
    """

    def __init__(
        self,
        regularization: float | None = None,
        bandwidth: float | None = None,
        *,
        heteroscedastic: bool = _DEFAULTS["heteroscedastic"],
        share_hyperparameters: bool = _DEFAULTS["share_hyperparameters"],
        interval_variance: str = _DEFAULTS["interval_variance"],
        pilot: str = _DEFAULTS["pilot"],
        regularization_range: tuple[float, float] = _DEFAULTS["regularization_range"],
        bandwidth_range: tuple[float, float] | None = _DEFAULTS["bandwidth_range"],
    ) -> None:
        self.regularization = regularization
        self.bandwidth = bandwidth
        self.heteroscedastic = heteroscedastic
        self.share_hyperparameters = share_hyperparameters
        self.interval_variance = interval_variance
        self.pilot = pilot
        self.regularization_range = regularization_range
        self.bandwidth_range = bandwidth_range

    # -- scikit-learn protocol -------------------------------------------------

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor parameters, by name (scikit-learn's protocol).

        Parameters
        ----------
        deep : bool, default True
            Ignored: the estimator holds no sub-estimators.

        Returns
        -------
        dict
        """
        return {name: getattr(self, name) for name in _PARAMS}

    def set_params(self, **params: Any) -> Estimator:
        """Sets constructor parameters; unknown names raise ``InvalidParameterError``.

        Parameters
        ----------
        **params
            Constructor parameters by name.

        Returns
        -------
        Estimator
            ``self``.
        """
        for name, value in params.items():
            if name not in _PARAMS:
                raise InvalidParameterError(
                    f"invalid parameter {name!r} for Estimator; valid parameters: "
                    + ", ".join(_PARAMS)
                )
            setattr(self, name, value)
        return self

    def __sklearn_is_fitted__(self) -> bool:
        return hasattr(self, "_model")

    def __sklearn_tags__(self) -> Any:
        from sklearn.utils import (  # type: ignore[import-untyped]
            InputTags,
            RegressorTags,
            Tags,
            TargetTags,
        )

        return Tags(
            estimator_type="regressor",
            target_tags=TargetTags(required=True, multi_output=True, single_output=True),
            regressor_tags=RegressorTags(),
            input_tags=InputTags(),
        )

    def __repr__(self) -> str:
        defaults = Estimator()
        changed = [
            f"{name}={getattr(self, name)!r}"
            for name in _PARAMS
            if getattr(self, name) != getattr(defaults, name)
        ]
        return f"Estimator({', '.join(changed)})"

    # -- fitting -----------------------------------------------------------------

    def fit(self, X: ArrayLike, y: ArrayLike) -> Estimator:
        """Fits the estimator; tunes ``γ`` and ``σ`` when they are ``None``.

        Parameters
        ----------
        X : array_like, shape (n_samples, n_features)
            Inputs (states, or the coordinates the disturbance depends on).
        y : array_like, shape (n_samples,) or (n_samples, n_outputs)
            Observed disturbance samples, e.g. from :func:`safeplan.residuals`.

        Returns
        -------
        Estimator
            ``self``.

        Raises
        ------
        DimensionError
            ``X`` not 2-D, ``y`` not 1-D or 2-D, different numbers of rows, or
            fewer than 3 samples.
        InvalidParameterError
            NaN or infinite values, or invalid parameters.
        SingularDataError
            The kernel system is numerically singular (duplicated inputs with a
            tiny bandwidth, or a huge ``γ``).
        MemoryError
            More than 10 000 samples (the fit needs ``O(n²)`` memory).
        KeyboardInterrupt
            Ctrl-C, within about 50 ms; the estimator is left as it was (the
            work in progress stops at its next check, within one
            eigendecomposition of the tuning, and is dropped).
        """
        if y is None:
            raise InvalidParameterError(
                "Estimator requires y to be passed, but the target y is None"
            )
        x = _as_float_array(X, "X")
        t = _as_float_array(y, "y")
        if x.ndim != 2:
            raise DimensionError(
                f"X must be 2-D of shape (n_samples, n_features), got shape {x.shape}; "
                "reshape a single feature with X.reshape(-1, 1)"
            )
        if t.ndim not in (1, 2):
            raise DimensionError(f"y must be 1-D or 2-D, got shape {t.shape}")
        if t.shape[0] != x.shape[0]:
            raise DimensionError(
                f"X and y have inconsistent numbers of samples: {x.shape[0]} and {t.shape[0]}"
            )
        if x.shape[0] < 3:
            raise DimensionError(
                f"n_samples = {x.shape[0]}: the estimator needs at least 3 samples"
            )
        if x.shape[1] == 0:
            raise DimensionError(
                f"Found array with 0 feature(s) (shape={x.shape}) while a minimum of 1 is required."
            )
        if t.ndim == 2 and t.shape[1] == 0:
            raise DimensionError("y has 0 outputs; at least one is required")
        g_lo, g_hi = self.regularization_range
        bandwidth_range = None
        if self.bandwidth_range is not None:
            s_lo, s_hi = self.bandwidth_range
            bandwidth_range = (float(s_lo), float(s_hi))
        model = _core.Lssvm.fit(
            x,
            t.reshape(t.shape[0], -1),
            regularization=None if self.regularization is None else float(self.regularization),
            bandwidth=None if self.bandwidth is None else float(self.bandwidth),
            heteroscedastic=bool(self.heteroscedastic),
            share_hyperparameters=bool(self.share_hyperparameters),
            interval_variance=self.interval_variance,
            pilot=self.pilot,
            regularization_range=(float(g_lo), float(g_hi)),
            bandwidth_range=bandwidth_range,
        )
        self._set_fitted(model, t.ndim == 1)
        return self

    def _set_fitted(self, model: Any, one_output: bool) -> None:
        self._model = model
        self._one_output = one_output
        n, p, q = model.shape
        self.n_features_in_ = p
        self.n_outputs_ = q
        gamma = np.asarray(model.regularization())
        sigma = np.asarray(model.bandwidth())
        shared = bool(np.all(gamma == gamma[0]) and np.all(sigma == sigma[0]))
        self.regularization_ = float(gamma[0]) if shared else gamma
        self.bandwidth_ = float(sigma[0]) if shared else sigma
        intercept = np.asarray(model.intercept())
        self.intercept_ = float(intercept[0]) if one_output else intercept
        self.dual_coef_ = self._shape_out(model.dual_coef())
        self.hyperparameters_ = model.hyperparameters()

    # -- queries -----------------------------------------------------------------

    def _fitted_model(self) -> Any:
        if not hasattr(self, "_model"):
            raise _not_fitted_error()(
                "This Estimator instance is not fitted yet. Call 'fit' with appropriate "
                "arguments before using this estimator."
            )
        return self._model

    def _points(self, X: ArrayLike) -> NDArray[np.float64]:
        self._fitted_model()
        x = _as_float_array(X, "X")
        if x.ndim != 2:
            raise DimensionError(
                f"X must be 2-D of shape (m, {self.n_features_in_}), got shape {x.shape}. "
                "Reshape your data: X.reshape(1, -1) for a single point"
            )
        if x.shape[1] != self.n_features_in_:
            raise DimensionError(
                f"X has {x.shape[1]} features, but Estimator is expecting "
                f"{self.n_features_in_} features as input"
            )
        return x

    def _shape_out(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        return values[:, 0] if self._one_output else values

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        """The LS-SVM prediction ``d̂(x)`` (without bias correction).

        Parameters
        ----------
        X : array_like, shape (m, n_features)

        Returns
        -------
        ndarray of shape (m,) or (m, n_outputs)
            One column per output; 1-D when ``y`` was 1-D at ``fit``.
        """
        x = self._points(X)
        return self._shape_out(self._model.predict(x))

    def confidence_interval(
        self, X: ArrayLike, alpha: float = 0.05, simultaneous: bool = False
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bias-corrected confidence interval of the disturbance ``d(x)``.

        ``d̂(x) − bias(x) ± z √Var(x)``: pointwise with ``z = z_{1−α/2}``, or
        simultaneous over all the given points and outputs (Šidák). Use the
        simultaneous band when taking a supremum over points.

        Parameters
        ----------
        X : array_like, shape (m, n_features)
        alpha : float, default 0.05
            Significance level in (0, 1): 0.05 gives 95 % intervals.
        simultaneous : bool, default False

        Returns
        -------
        lower, upper : ndarray of shape (m,) or (m, n_outputs)

        Raises
        ------
        InvalidParameterError
            ``alpha`` outside (0, 1), or non-finite points.
        NotFittedError
            Before ``fit``.
        """
        alpha = _check_alpha(alpha)
        x = self._points(X)
        lo, hi = self._model.confidence_interval(x, alpha, bool(simultaneous))
        return self._shape_out(lo), self._shape_out(hi)

    def prediction_interval(
        self, X: ArrayLike, alpha: float = 0.05
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pointwise prediction interval of a new observation at ``x``.

        ``d̂(x) − bias(x) ± z_{1−α/2} √(σ̂²(x) + Var(x))``.

        Parameters
        ----------
        X : array_like, shape (m, n_features)
        alpha : float, default 0.05
            Significance level in (0, 1).

        Returns
        -------
        lower, upper : ndarray of shape (m,) or (m, n_outputs)
        """
        alpha = _check_alpha(alpha)
        x = self._points(X)
        lo, hi = self._model.prediction_interval(x, alpha)
        return self._shape_out(lo), self._shape_out(hi)

    def standard_error(self, X: ArrayLike) -> NDArray[np.float64]:
        """Standard error ``√Var(x)`` of the interval centre.

        Parameters
        ----------
        X : array_like, shape (m, n_features)

        Returns
        -------
        ndarray of shape (m,) or (m, n_outputs)
        """
        return self._shape_out(self._model.standard_error(self._points(X)))

    def bias_correction(self, X: ArrayLike) -> NDArray[np.float64]:
        """Estimated smoothing bias; the interval centre is ``predict(X) − bias_correction(X)``.

        Double smoothing with the fourth-order-kernel pilot ``m̃``:
        ``bias(x) = l(x)ᵀ m̃ − m̃(x)``.

        Parameters
        ----------
        X : array_like, shape (m, n_features)

        Returns
        -------
        ndarray of shape (m,) or (m, n_outputs)
        """
        return self._shape_out(self._model.bias_correction(self._points(X)))

    def noise_variance(self, X: ArrayLike) -> NDArray[np.float64]:
        """Estimated observation-noise variance ``σ̂²(x)`` (constant when homoscedastic).

        Parameters
        ----------
        X : array_like, shape (m, n_features)

        Returns
        -------
        ndarray of shape (m,) or (m, n_outputs)
        """
        return self._shape_out(self._model.noise_variance(self._points(X)))

    def smoother_rows(self, X: ArrayLike, output: int = 0) -> NDArray[np.float64]:
        """Smoother weights ``l(x)`` of one output: ``predict(X) = l(x)ᵀ y``.

        Parameters
        ----------
        X : array_like, shape (m, n_features)
        output : int, default 0
            The output column.

        Returns
        -------
        ndarray of shape (m, n_samples)
            Row ``j`` is ``l(X[j])``; rows sum to one.
        """
        return self._model.smoother_rows(self._points(X), int(output))

    def loo_residuals(self) -> NDArray[np.float64]:
        """Closed-form leave-one-out residuals ``y_i − d̂_{−i}(X_i)`` of the training data.

        Returns
        -------
        ndarray of shape (n_samples,) or (n_samples, n_outputs)
            ``α_i / P_ii``, the tuning criterion.
        """
        return self._shape_out(self._fitted_model().loo_residuals())

    def score(self, X: ArrayLike, y: ArrayLike) -> float:
        """Coefficient of determination R² of ``predict(X)`` (averaged over outputs).

        Parameters
        ----------
        X : array_like, shape (m, n_features)
        y : array_like, shape (m,) or (m, n_outputs)
            The true values.

        Returns
        -------
        float
        """
        pred = self.predict(X)
        t = _as_float_array(y, "y").reshape(pred.shape)
        resid = ((t - pred) ** 2).sum(axis=0)
        total = ((t - t.mean(axis=0)) ** 2).sum(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            r2 = np.where(total > 0, 1.0 - resid / np.where(total > 0, total, 1.0), 0.0)
            r2 = np.where((total == 0) & (resid == 0), 1.0, r2)
        return float(np.mean(r2))

    # -- disturbance sets for the planner ------------------------------------------

    def set_calibration(
        self,
        alpha: float = 0.05,
        coverage_radius: float | None = None,
        lipschitz: ArrayLike | None = None,
        calibrate: bool = True,
    ) -> dict[str, Any]:
        """The learned-set rule's per-fit quantities (the module's rule).

        Parameters
        ----------
        alpha : float, default 0.05
            Significance level of the conformal quantile.
        coverage_radius : float, optional
            Overrides the rule's radius.
        lipschitz : float or array_like of shape (n_outputs,), optional
            Overrides the rule's Lipschitz constants.
        calibrate : bool, default True
            ``False``: no conformal calibration (the paper's band; for comparison).

        Returns
        -------
        dict
            ``coverage_radius`` (0 when refused), ``lipschitz`` (per output),
            ``conformal`` (the conformal factors per output, ``None`` uncalibrated),
            ``samples`` and ``refused`` (why no point is covered, or ``None``).
        """
        model = self._fitted_model()
        return dict(model.set_calibration(**self._set_options(alpha, coverage_radius,
                                                               lipschitz, calibrate)))

    def _set_options(
        self, alpha: float, coverage_radius: float | None, lipschitz: ArrayLike | None,
        calibrate: bool,
    ) -> dict[str, Any]:
        alpha = _check_alpha(alpha)
        radius = None
        if coverage_radius is not None:
            radius = real(coverage_radius, "coverage_radius")
            if not (np.isfinite(radius) and radius >= 0):
                raise InvalidParameterError(
                    f"coverage_radius must be finite and ≥ 0, got {coverage_radius}"
                )
        slope = None
        if lipschitz is not None:
            arr = np.broadcast_to(real_array(lipschitz, "lipschitz"), (self.n_outputs_,))
            if not (np.isfinite(arr).all() and (arr >= 0).all()):
                raise InvalidParameterError(f"lipschitz must be finite and ≥ 0, got {lipschitz}")
            slope = [float(v) for v in arr]
        return {"alpha": alpha, "coverage_radius": radius, "lipschitz": slope,
                "calibrate": bool(calibrate)}

    def coverage_radius(self) -> float:
        """The data-coverage radius of the learned-set rule.

        ``min(σ/4, 3 s̄)`` with ``σ`` the smallest fitted bandwidth and ``s̄`` the
        median distance between a training input and its nearest other one; 0 with
        fewer than ``MIN_SAMPLES`` samples.

        Returns
        -------
        float
        """
        return float(self.set_calibration()["coverage_radius"])

    def covered(self, X: ArrayLike, coverage_radius: float | None = None) -> NDArray[np.bool_]:
        """Whether each point lies within ``coverage_radius`` of a training input.

        Parameters
        ----------
        X : array_like, shape (m, n_features)
        coverage_radius : float, optional
            Default :meth:`coverage_radius`.

        Returns
        -------
        ndarray of bool, shape (m,)
        """
        x = self._points(X)
        radius = float(self.set_calibration(coverage_radius=coverage_radius)["coverage_radius"])
        return self._model.nearest_data_distance(x)[:, 0] <= radius

    def lipschitz(self) -> NDArray[np.float64]:
        """The default Lipschitz constants ``L_j`` of the sets, shape (n_outputs,).

        Twice the largest gradient norm of each output's fit over the training inputs
        (central differences).
        """
        return np.asarray(self.set_calibration()["lipschitz"], dtype=np.float64)

    def disturbance_boxes(
        self,
        X: ArrayLike,
        prior_bound: float,
        alpha: float = 0.05,
        coverage_radius: float | None = None,
        lipschitz: ArrayLike | None = None,
        calibrate: bool = True,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """Per-point learned sets, by the module's rule, as boxes to intersect with the ball.

        Where ``x`` is covered the box is the simultaneous confidence band over the
        covered points among ``X``, widened by the leave-one-out calibration and by
        ``L_j δ(x)`` and clipped to ``[-R, R]``; elsewhere (and where the data
        contradict the prior) it is ``[-R, R]``. The set is the box intersected with
        the ball ``|d| ≤ R`` (see :meth:`disturbance_field`).

        Parameters
        ----------
        X : array_like, shape (m, n_features)
        prior_bound : float
            The conservative prior ``R ≥ 0`` with ``|d| ≤ R``.
        alpha : float, default 0.05
            Significance level of the simultaneous band and the calibration.
        coverage_radius : float, optional
            Default :meth:`coverage_radius`.
        lipschitz : float or array_like of shape (n_outputs,), optional
            ``L_j``; default :meth:`lipschitz`.
        calibrate : bool, default True
            ``False``: the uncalibrated band (the paper's; for comparison only).

        Returns
        -------
        lower, upper : ndarray of shape (m, n_outputs)
        covered : ndarray of bool, shape (m,)
        """
        r = real(prior_bound, "prior_bound")
        if not (np.isfinite(r) and r >= 0):
            raise InvalidParameterError(f"prior_bound must be finite and ≥ 0, got {prior_bound}")
        x = self._points(X)
        lo, hi, covered, _ = self._model.learned_sets(
            x, r, **self._set_options(alpha, coverage_radius, lipschitz, calibrate)
        )
        return lo, hi, np.asarray(covered, dtype=bool)

    def disturbance_bound(
        self,
        X: ArrayLike,
        prior_bound: float,
        alpha: float = 0.05,
        coverage_radius: float | None = None,
        lipschitz: ArrayLike | None = None,
    ) -> float:
        """The scalar bound ``r = sup max |d|`` over the covered points among ``X``.

        The largest Euclidean norm of a corner of :meth:`disturbance_boxes` over
        the covered points, at most ``prior_bound``; ``prior_bound`` when no point
        is covered. It certifies ``|d| ≤ r`` only at the covered points: a ball
        game planned with it everywhere (the paper's mode) is conditional on the
        data covering the space.

        Parameters
        ----------
        X : array_like, shape (m, n_features)
            The points over which the bound is taken (e.g. the visited states).
        prior_bound, alpha, coverage_radius, lipschitz
            As in :meth:`disturbance_boxes`.

        Returns
        -------
        float
        """
        lo, hi, covered = self.disturbance_boxes(X, prior_bound, alpha, coverage_radius, lipschitz)
        if not covered.any():
            return float(prior_bound)
        corner = np.maximum(np.abs(lo[covered]), np.abs(hi[covered]))
        return float(min(prior_bound, np.sqrt((corner**2).sum(axis=1)).max()))

    def disturbance_field(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        shape: tuple[int, ...],
        prior_bound: float,
        alpha: float = 0.05,
        coverage_radius: float | None = None,
        lipschitz: ArrayLike | None = None,
        calibrate: bool = True,
    ) -> _core.DisturbanceBoxes:
        """The learned set for :class:`safeplan.Planner`, on a grid, inside the prior ball.

        Evaluates :meth:`disturbance_boxes` at the nodes of a regular grid over
        ``[lower, upper]`` (the estimator's inputs must be these position
        coordinates), widens each node's box to the hull of its own and its grid
        neighbours' boxes, so that the multilinear interpolation the planner uses
        contains the box of every node of the cell, and intersects the field with
        the prior ball: its ``sup_norm`` never exceeds ``prior_bound``, beyond the
        data the set is the ball, and the planner's robust max runs over the
        vertices of box ∩ ball. Choose the grid step well below the coverage radius.

        Parameters
        ----------
        lower, upper : array_like, shape (n_features,)
        shape : tuple of int
            Grid points per axis (at least 2 each).
        prior_bound, alpha, coverage_radius, lipschitz, calibrate
            As in :meth:`disturbance_boxes`.

        Returns
        -------
        DisturbanceBoxes
            Pass it as ``Planner(..., disturbance=...)``.
        """
        model = self._fitted_model()
        lo_c = real_array(lower, "lower").ravel()
        hi_c = real_array(upper, "upper").ravel()
        shape = tuple(int(s) for s in shape)
        k = self.n_features_in_
        if lo_c.shape != (k,) or hi_c.shape != (k,) or len(shape) != k:
            raise DimensionError(
                f"lower, upper and shape must have {k} entries (the estimator's inputs), "
                f"got {lo_c.shape[0]}, {hi_c.shape[0]} and {len(shape)}"
            )
        if any(s < 2 for s in shape):
            raise InvalidParameterError(f"shape needs at least 2 points per axis, got {shape}")
        r = real(prior_bound, "prior_bound")
        if not (np.isfinite(r) and r >= 0):
            raise InvalidParameterError(f"prior_bound must be finite and ≥ 0, got {prior_bound}")
        boxes, _, _ = model.learned_field(
            lo_c, hi_c, list(shape), r,
            **self._set_options(alpha, coverage_radius, lipschitz, calibrate),
        )
        return boxes
