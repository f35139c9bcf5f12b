"""Exceptions raised by safeplan.

Every error derives from :class:`SafeplanError`, and each also derives from the
built-in exception a caller would catch without knowing safeplan (mostly
:class:`ValueError`). The native module raises these classes by their import
path ``safeplan.exceptions.<Name>``, so their names are part of the API.

Running out of time or samples is not an error: ``Planner.solve`` reports it as
a status in its ``SolveReport``.
"""

__all__ = [
    "DimensionError",
    "InvalidParameterError",
    "InvalidProblemError",
    "NotFittedError",
    "PlannerBusyError",
    "SafeplanError",
    "ScenarioError",
    "SingularDataError",
    "UncertifiedStartError",
]


class SafeplanError(Exception):
    """Base class of every exception raised by safeplan.

    Catch it to handle any safeplan failure at once; it is never raised itself.
    """


class DimensionError(SafeplanError, ValueError):
    """An array or list has the wrong shape or length.

    Raised, for example, when states of shape ``(m, 2)`` are passed to a planner
    whose state dimension is 3, when ``lower`` and ``upper`` differ in length,
    or when polygon vertices are not an ``(k, 2)`` array. The message gives the
    expected and the received shape.
    """


class InvalidParameterError(SafeplanError, ValueError):
    """A parameter has a value outside its domain.

    Raised for NaN or infinite numbers, complex numbers where real ones are
    expected, negative radii, speeds or bounds, inverted boxes
    (``lower > upper``), unknown option names or scheme names, numbers out of
    their documented range (e.g. ``alpha`` outside ``(0, 1)``, world
    coordinates beyond ``±1e150``), and saved planners or estimators that are
    damaged (their checksum does not match) or inconsistent.
    """


class InvalidProblemError(SafeplanError, ValueError):
    """The parameters are valid one by one, but the problem they pose is not.

    Raised when the goal lies inside an obstacle or outside the workspace, the
    start state is in collision, the free space is empty, or the disturbance
    bound is so large that the controls cannot overcome it and the goal can
    never be reached.
    """


class NotFittedError(SafeplanError, ValueError, AttributeError):
    """An estimator is used before ``fit`` has been called.

    Derives from :class:`AttributeError` as well, following scikit-learn, so
    that ``hasattr(est, "bandwidth_")`` is ``False`` on an unfitted estimator.
    """


class PlannerBusyError(SafeplanError, RuntimeError):
    """``Planner.solve`` was called on a planner that is already solving.

    One solve at a time: a second ``solve`` of the same planner, from another
    thread or from the first solve's progress callback, raises this error at
    once (the running solve goes on). Queries are never refused: during a solve
    they read the last completed epoch. Derives from :class:`RuntimeError`.
    """


class SingularDataError(SafeplanError, ValueError):
    """The data make a linear system singular or too ill-conditioned to solve.

    Raised, for example, when an estimator's kernel matrix is not positive
    definite (duplicated inputs with a tiny regularisation) or when there are
    too few distinct data points to fit.
    """


class ScenarioError(SafeplanError, ValueError):
    """A scenario file is malformed.

    Raised for TOML syntax errors, missing or unknown sections and keys, and
    values of the wrong type. The message names the file and the offending key.
    """


class UncertifiedStartError(SafeplanError, ValueError):
    """A closed loop of a planner's feedback was asked to start where the planner certifies nothing.

    A finite ``Planner.time_to_goal(start)`` is the planner's certificate that its
    feedback reaches the goal from ``start`` without collision under every
    disturbance of its set; a run from a start without one (``inf``) tests nothing
    the planner claims. ``Planner.rollout``, ``simulate`` and ``monte_carlo`` raise
    this error for such a start (the message names the row among several starts)
    unless called with ``allow_uncertified=True``; the run's ``certified`` then
    says which it was.
    """
