"""The native module of safeplan, compiled from Rust (crates/safeplan-py).

Import the classes from :mod:`safeplan`, which re-exports them. Conventions shared by
every class:

* Array-like inputs (lists, tuples, NumPy arrays of any dtype and layout) are converted
  once to float64. Every value must be finite: NaN or infinity raises
  :class:`~safeplan.exceptions.InvalidParameterError`; a wrong shape raises
  :class:`~safeplan.exceptions.DimensionError`, and the message gives the expected and
  the received shape.
* Outputs are new arrays (float64 or bool) that the caller owns; properties return a new
  array on every access.
* Lengths are in the world's unit (metres, say), times in seconds, angles in radians.
* World, shapes and dynamics are immutable. They and :class:`Planner` pickle (through
  ``__reduce__``); :class:`SolveReport` does not. No class can be subclassed.
"""

from collections.abc import Callable, Iterable, Sequence
from typing import Any, ClassVar, Literal, TypedDict, final, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Self, TypeAlias, Unpack

__all__ = [
    "__version__",
    "World",
    "Box",
    "Ball",
    "Polygon",
    "Polyhedron",
    "SingleIntegrator",
    "LinearDynamics",
    "Unicycle",
    "DoubleIntegrator",
    "ControlAffineDynamics",
    "Planner",
    "SolveReport",
    "Rollout",
    "HoldRule",
    "SafetyFilter",
    "GameSet",
    "Bank",
    "UniformField",
    "VortexField",
    "GridField",
    "Adversary",
    "DisturbanceBoxes",
    "Lssvm",
    "adversaries",
    "rollouts",
    "simulate",
    "_adversary_from_bytes",
    "_bank_from_bytes",
    "_dynamics_from_bytes",
    "_field_from_bytes",
    "_lssvm_from_bytes",
    "_planner_from_bytes",
    "_rollout_from_bytes",
    "_solve_report_from_bytes",
]

__version__: str
"""Version of the native module (the Rust crate's version)."""

_Shape: TypeAlias = Box | Ball | Polygon | Polyhedron
_Dynamics: TypeAlias = (
    SingleIntegrator | LinearDynamics | Unicycle | DoubleIntegrator | ControlAffineDynamics
)
_Field: TypeAlias = UniformField | VortexField | GridField
_Disturbance: TypeAlias = _Field | Adversary | Literal["adversarial"] | None

# ---------------------------------------------------------------------------------------
# Shapes
# ---------------------------------------------------------------------------------------

@final
class Box:
    """Axis-aligned box ``lower <= x <= upper``: an obstacle, a goal or a control set.

    The box is closed. As an obstacle or a goal it must have the world's dimension (2
    or 3); as the control set of :class:`LinearDynamics` it may have any dimension
    (the number of columns of ``B``).

    Parameters
    ----------
    lower : array_like, shape (k,)
        Lower corner, ``k >= 1``.
    upper : array_like, shape (k,)
        Upper corner; ``lower[i] <= upper[i]`` for every ``i`` (a flat box, with
        ``lower[i] == upper[i]``, is allowed).

    Raises
    ------
    DimensionError
        ``lower`` is not one-dimensional or empty, or ``upper`` has another length.
    InvalidParameterError
        A value is not a finite number, or ``lower[i] > upper[i]``.

    Examples
    --------
    >>> import safeplan as sp
    >>> wall = sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])
    >>> wall.contains([[0.5, 0.0], [0.0, 0.0]])
    array([ True, False])
    """

    def __new__(cls, lower: ArrayLike, upper: ArrayLike) -> Self: ...
    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower corner, shape ``(k,)`` (a new array)."""
    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper corner, shape ``(k,)`` (a new array)."""
    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the closed box.

        Parameters
        ----------
        points : array_like, shape (m, k)
            Points, one per row; ``k`` is the box's dimension, which must be 2 or 3.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            ``True`` where the point is inside or on the boundary.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, k)``, or the box is not 2- or 3-D.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    def __eq__(self, value: object, /) -> bool:
        """``True`` if ``value`` is a :class:`Box` with exactly the same corners."""
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(
        self,
    ) -> tuple[type[Box], tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Pickle support: ``(Box, (lower, upper))``."""

@final
class Ball:
    """Euclidean ball ``|x - center| <= radius``: an obstacle, a goal or a control set.

    The ball is closed. As an obstacle or a goal it must have the world's dimension (2
    or 3); a goal needs ``radius > 0``. As the control set of :class:`LinearDynamics` it
    may have any dimension and needs ``radius > 0``.

    Parameters
    ----------
    center : array_like, shape (k,)
        Centre, ``k >= 1``.
    radius : float
        Radius, finite and ``>= 0``.

    Raises
    ------
    DimensionError
        ``center`` is not one-dimensional or is empty.
    InvalidParameterError
        A value is not a finite number, or ``radius < 0``.

    Examples
    --------
    >>> import safeplan as sp
    >>> goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    >>> goal.contains([[0.8, 0.85], [0.5, 0.5]])
    array([ True, False])
    """

    def __new__(cls, center: ArrayLike, radius: float) -> Self: ...
    @property
    def center(self) -> NDArray[np.float64]:
        """Centre, shape ``(k,)`` (a new array)."""
    @property
    def radius(self) -> float:
        """Radius, ``>= 0``."""
    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the closed ball.

        Parameters
        ----------
        points : array_like, shape (m, k)
            Points, one per row; ``k`` is the ball's dimension, which must be 2 or 3.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            ``True`` where ``|point - center| <= radius``.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, k)``, or the ball is not 2- or 3-D.
        InvalidParameterError
            ``points`` holds a value that is not a finite number, or the radius is 0.
        """
    def __eq__(self, value: object, /) -> bool:
        """``True`` if ``value`` is a :class:`Ball` with exactly the same centre and radius."""
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> tuple[type[Ball], tuple[NDArray[np.float64], float]]:
        """Pickle support: ``(Ball, (center, radius))``."""

@final
class Polygon:
    """Convex polygon in the plane: an obstacle or a goal in a 2-D world.

    A non-convex obstacle is given as several convex polygons.

    Parameters
    ----------
    vertices : array_like, shape (k, 2)
        The ``k >= 3`` corners in order around the polygon, clockwise or
        counter-clockwise, without repeating the first at the end.

    Raises
    ------
    DimensionError
        ``vertices`` is not of shape ``(k, 2)``, or ``k < 3``.
    InvalidParameterError
        A value is not a finite number, two consecutive vertices coincide, the polygon
        has zero area, or the vertex order is not convex.

    Examples
    --------
    >>> import safeplan as sp
    >>> tri = sp.Polygon(vertices=[[0.2, 0.2], [0.4, 0.2], [0.3, 0.4]])
    >>> tri.contains([[0.3, 0.25], [0.1, 0.1]])
    array([ True, False])
    """

    def __new__(cls, vertices: ArrayLike) -> Self: ...
    @property
    def vertices(self) -> NDArray[np.float64]:
        """The vertices as given, shape ``(k, 2)`` (a new array)."""
    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the closed polygon.

        Parameters
        ----------
        points : array_like, shape (m, 2)
            Points, one per row.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            ``True`` where the point is inside or on the boundary.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, 2)``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    def __eq__(self, value: object, /) -> bool:
        """``True`` if ``value`` is a :class:`Polygon` with exactly the same vertex list."""
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> tuple[type[Polygon], tuple[NDArray[np.float64]]]:
        """Pickle support: ``(Polygon, (vertices,))``."""

@final
class Polyhedron:
    """Convex polyhedron in 3-D, the convex hull of the given points: an obstacle or a goal.

    Parameters
    ----------
    vertices : array_like, shape (k, 3)
        ``k >= 4`` points whose convex hull is the polyhedron; points inside the hull
        are allowed and ignored by the geometry (but kept in :attr:`vertices`).

    Raises
    ------
    DimensionError
        ``vertices`` is not of shape ``(k, 3)``, or ``k < 4``.
    InvalidParameterError
        A value is not a finite number, or the hull of the points cannot be built.

    Examples
    --------
    >>> import safeplan as sp
    >>> tet = sp.Polyhedron(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> tet.contains([[0.1, 0.1, 0.1], [1.0, 1.0, 1.0]])
    array([ True, False])
    """

    def __new__(cls, vertices: ArrayLike) -> Self: ...
    @property
    def vertices(self) -> NDArray[np.float64]:
        """The points as given, shape ``(k, 3)`` (a new array)."""
    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point lies in the closed polyhedron.

        Parameters
        ----------
        points : array_like, shape (m, 3)
            Points, one per row.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            ``True`` where the point is inside or on the boundary.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, 3)``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    def __eq__(self, value: object, /) -> bool:
        """``True`` if ``value`` is a :class:`Polyhedron` with exactly the same points."""
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> tuple[type[Polyhedron], tuple[NDArray[np.float64]]]:
        """Pickle support: ``(Polyhedron, (vertices,))``."""

# ---------------------------------------------------------------------------------------
# World
# ---------------------------------------------------------------------------------------

@final
class World:
    """A 2-D or 3-D workspace: a box, convex obstacles and a round robot.

    The free set is the set of robot centres inside the closed workspace box whose
    distance to every closed obstacle exceeds ``robot_radius`` (for a point robot,
    ``robot_radius = 0``: the centres outside every obstacle). Only the centre must stay
    in the box; the robot's radius is applied to obstacles, not to the walls. Motions
    are straight segments, checked exactly: the robot's disc or sphere swept along the
    segment must not touch an obstacle.

    Parameters
    ----------
    lower : array_like, shape (dim,)
        Lower corner of the workspace, ``dim`` 2 or 3.
    upper : array_like, shape (dim,)
        Upper corner; ``lower[i] < upper[i]`` for every ``i``.
    obstacles : iterable of Box, Ball, Polygon or Polyhedron, optional
        Closed convex obstacles of dimension ``dim`` (polygons in 2-D, polyhedra in
        3-D; boxes and balls in both). They may overlap each other and the workspace
        boundary. ``None`` (the default) means no obstacles.
    robot_radius : float, default 0.0
        Radius of the robot's disc or sphere, finite and ``>= 0``.

    Raises
    ------
    DimensionError
        ``lower`` has a length other than 2 or 3, ``upper`` has another length, or an
        obstacle has another dimension than the world.
    InvalidParameterError
        A value is not a finite real number, ``lower[i] >= upper[i]``,
        ``robot_radius < 0``, or an obstacle is not a shape object; a number of the
        workspace, an obstacle or the robot radius beyond ``±1e150`` (squared distances
        would overflow), or a side of the workspace below ``1e-9`` times its corners'
        largest magnitude (positions would lose their precision).
    InvalidProblemError
        The obstacles, grown by the robot radius, leave no free space (checked at the
        cell centres of a grid of 200 cells per axis in 2-D, 40 in 3-D).
    TypeError
        ``obstacles`` is not iterable.

    Examples
    --------
    >>> import safeplan as sp
    >>> world = sp.World(lower=[0, 0], upper=[1, 1],
    ...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])],
    ...                  robot_radius=0.05)
    >>> world.dim
    2
    >>> world.is_free([[0.1, 0.1], [0.5, 0.5], [0.37, 0.5]])
    array([ True, False, False])
    >>> world.motion_free([[0.3, 0.3], [0.3, 0.9]], [[0.7, 0.3], [0.7, 0.9]])
    array([False,  True])
    >>> world.clearance([[0.2, 0.5]]).round(6)
    array([0.15])
    >>> world.first_entry(sp.Ball(center=[0.8, 0.8], radius=0.1), [[0.8, 0.5]], [[0.8, 0.9]])
    array([0.5])
    >>> import pickle
    >>> repr(pickle.loads(pickle.dumps(world))) == repr(world)
    True
    >>> sp.World(lower=[0, 0], upper=[1, 1])
    World(lower=[0.0, 0.0], upper=[1.0, 1.0], obstacles=[], robot_radius=0.0)
    """

    def __new__(
        cls,
        lower: ArrayLike,
        upper: ArrayLike,
        obstacles: Iterable[_Shape] | None = None,
        robot_radius: float = 0.0,
    ) -> Self: ...
    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower corner of the workspace, shape ``(dim,)`` (a new array)."""
    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper corner of the workspace, shape ``(dim,)`` (a new array)."""
    @property
    def dim(self) -> int:
        """Workspace dimension, 2 or 3."""
    @property
    def robot_radius(self) -> float:
        """Radius of the robot's disc or sphere (0 for a point robot)."""
    @property
    def obstacles(self) -> list[Box | Ball | Polygon | Polyhedron]:
        """The obstacles in the order given, as new shape objects (a new list)."""
    def is_free(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether a robot centred at each point is in the workspace and touches no obstacle.

        Parameters
        ----------
        points : array_like, shape (m, dim)
            Robot centres, one per row.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            ``True`` where the centre lies in the closed workspace box and its distance
            to every obstacle exceeds the robot radius (for a point robot: lies outside
            every closed obstacle).

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, dim)``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance from each point to the nearest obstacle, minus the robot radius.

        The workspace boundary is not an obstacle and does not count.

        Parameters
        ----------
        points : array_like, shape (m, dim)
            Robot centres, one per row.

        Returns
        -------
        numpy.ndarray of float64, shape (m,)
            ``min over obstacles of sdist(point, obstacle) - robot_radius``, where the
            signed distance is negative inside an obstacle (minus the depth): positive
            where the robot fits, and ``inf`` in a world without obstacles.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, dim)``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    def motion_free(self, starts: ArrayLike, ends: ArrayLike) -> NDArray[np.bool_]:
        """Whether each straight motion ``starts[i] -> ends[i]`` stays free (exact swept test).

        Parameters
        ----------
        starts : array_like, shape (m, dim)
            Start points of the motions.
        ends : array_like, shape (m, dim)
            End points, as many as ``starts``.

        Returns
        -------
        numpy.ndarray of bool, shape (m,)
            ``True`` where both ends lie in the workspace box and the robot's disc or
            sphere swept along the segment touches no obstacle.

        Raises
        ------
        DimensionError
            ``starts`` or ``ends`` is not of shape ``(m, dim)``, or they differ in ``m``.
        InvalidParameterError
            A value is not a finite number.
        """
    def first_entry(
        self, region: _Shape, starts: ArrayLike, ends: ArrayLike
    ) -> NDArray[np.float64]:
        """First fraction of each straight motion that lies inside ``region``.

        The motion is ``starts[i] + s * (ends[i] - starts[i])`` for ``s`` in ``[0, 1]``;
        obstacles are ignored (use :meth:`motion_free` for them).

        Parameters
        ----------
        region : Box, Ball, Polygon or Polyhedron
            A closed region of the world's dimension (a goal, say); a ball needs a
            positive radius.
        starts : array_like, shape (m, dim)
            Start points of the motions.
        ends : array_like, shape (m, dim)
            End points, as many as ``starts``.

        Returns
        -------
        numpy.ndarray of float64, shape (m,)
            The least ``s`` in ``[0, 1]`` with the point inside ``region`` (0 where the
            start is inside), NaN where the segment never enters it.

        Raises
        ------
        DimensionError
            ``starts`` or ``ends`` is not of shape ``(m, dim)``, they have different
            numbers of rows, or ``region`` is not of the world's dimension.
        InvalidParameterError
            ``region`` is not a shape object or is a ball of radius 0, or a value is not
            a finite number.
        """
    def __reduce__(
        self,
    ) -> tuple[
        type[World],
        tuple[
            NDArray[np.float64],
            NDArray[np.float64],
            list[Box | Ball | Polygon | Polyhedron],
            float,
        ],
    ]:
        """Pickle support: ``(World, (lower, upper, obstacles, robot_radius))``."""

# ---------------------------------------------------------------------------------------
# Dynamics
# ---------------------------------------------------------------------------------------

@final
class SingleIntegrator:
    """Single integrator ``x' = u + d`` with ``|u| <= max_speed``, in 2-D or 3-D.

    The state is the position (``state_dim = dim``), the control the velocity
    (``control_dim = dim``, the ball ``|u| <= max_speed``) and the disturbance a velocity
    added to it (``disturbance_dim = dim``, ``E`` the identity).

    Parameters
    ----------
    dim : int, default 2
        Dimension of the position, 2 or 3 (the world's).
    max_speed : float, default 1.0
        Bound on the control's Euclidean norm, finite and ``> 0`` (length/s). A
        planner's ``disturbance_bound`` must be below it.

    Raises
    ------
    InvalidParameterError
        ``dim`` is not 2 or 3, or ``max_speed`` is not finite and positive.
    OverflowError
        ``dim`` is negative.

    Examples
    --------
    >>> import safeplan as sp
    >>> dyn = sp.SingleIntegrator(dim=2, max_speed=1.0)
    >>> dyn.rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
    array([[ 1. , -0.3]])
    """

    def __new__(cls, dim: int = 2, max_speed: float = 1.0) -> Self: ...
    @property
    def control_set(self) -> Ball | Box:
        """The control set, as a new :class:`Ball` or :class:`Box` of dimension ``control_dim``.

        The ball ``|u| <= max_speed`` (``max_accel``) of the integrators, the interval
        ``[-max_turn_rate, max_turn_rate]`` (a :class:`Box`) of :class:`Unicycle`, the given
        set of :class:`LinearDynamics`.
        """
    @property
    def state_dim(self) -> int:
        """Dimension of the state ``x``.

        ``dim`` for :class:`SingleIntegrator`, ``n`` for :class:`LinearDynamics`, 3 for
        :class:`Unicycle` ``(x, y, theta)`` and ``2 dim`` for :class:`DoubleIntegrator`
        (positions first).
        """
    @property
    def control_dim(self) -> int:
        """Dimension of a control ``u``.

        ``dim`` for the integrators, ``m`` (the columns of ``B``) for :class:`LinearDynamics`
        and 1 (the turn rate) for :class:`Unicycle`.
        """
    @property
    def disturbance_dim(self) -> int:
        """Dimension of the disturbance ``d`` (the columns of ``E``).

        ``dim`` for the integrators, ``p`` for :class:`LinearDynamics` and 2 (a planar
        velocity) for :class:`Unicycle`.
        """
    @property
    def periods(self) -> list[float | None]:
        """The period of each state coordinate, ``None`` where it is not periodic.

        A unicycle's heading has the period ``2 pi``; the other coordinates of the built-in dynamics
        are not periodic."""
    @property
    def control_authority(self) -> float | None:
        """The largest disturbance norm the controls can always overcome.

        ``None`` where it is not known in closed form (linear dynamics). A disturbance bound at or
        above it makes the goal unreachable from every state outside it."""
    @property
    def control_authority_parameter(self) -> str | None:
        """The name of the parameter that sets :attr:`control_authority`.

        For example ``"max_speed"`` for a single integrator; ``None`` where the control authority is
        ``None``."""
    @property
    def disturbance_matrix(self) -> NDArray[np.float64]:
        """``E``, through which the disturbance enters, shape ``(state_dim, disturbance_dim)``.

        The identity for :class:`SingleIntegrator`, the given ``E`` (default the identity) for
        :class:`LinearDynamics`, ``[[1, 0], [0, 1], [0, 0]]`` for :class:`Unicycle` and
        ``[[0], [I]]`` for :class:`DoubleIntegrator`. A new array on every access.
        """
    def rate(
        self, states: ArrayLike, controls: ArrayLike, disturbances: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rate ``x' = g(x, u) + E d`` at a batch of states, controls and disturbances.

        Parameters
        ----------
        states : array_like, shape (m, state_dim)
            States, one per row.
        controls : array_like, shape (m, control_dim)
            One control per state. Controls are not clipped to the control set.
        disturbances : array_like, shape (m, disturbance_dim), optional
            One disturbance per state; ``d = 0`` when omitted.

        Returns
        -------
        numpy.ndarray of float64, shape (m, state_dim)
            The time derivative of each state.

        Raises
        ------
        DimensionError
            An argument is not of its two-dimensional shape (a single state must be
            passed as ``(1, state_dim)``), or the row counts differ.
        InvalidParameterError
            A value is not a finite number.

        Examples
        --------
        >>> import safeplan as sp
        >>> sp.SingleIntegrator(dim=2).rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
        array([[ 1. , -0.3]])
        """
    def __reduce__(self) -> tuple[Callable[[bytes], _Dynamics], tuple[bytes]]:
        """Pickle support: ``(_dynamics_from_bytes, (saved bytes,))``."""

@final
class LinearDynamics:
    """Linear dynamics ``x' = A x + B u + offset + E d``, ``u`` in ``control_set``.

    The state is the position, of dimension ``n`` (2 or 3, the world's).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix, ``n`` 2 or 3.
    B : array_like, shape (n, m)
        Input matrix, ``m >= 1``.
    offset : array_like, shape (n,), optional
        Constant known drift (a current, say); zeros when omitted.
    control_set : Ball or Box
        The controls, of dimension ``m``; a ball needs a positive radius. Required,
        although it is a keyword with a ``None`` default.
    E : array_like, shape (n, p), optional
        How the disturbance enters, ``p >= 1``; the identity (``p = n``) when omitted.

    Raises
    ------
    DimensionError
        ``A`` is not square or not 2x2 or 3x3; ``B``, ``offset`` or ``E`` do not have
        ``n`` rows; ``control_set`` does not have ``m`` coordinates.
    InvalidParameterError
        A value is not a finite number; ``control_set`` is missing, not a Ball or Box,
        or a ball of radius 0.

    Notes
    -----
    Unlike the other dynamics, these have no closed-form bound of the control
    authority, so :class:`Planner` does not reject a disturbance bound too large to
    overcome; the solution then shows how little, if anything, can be guaranteed.

    Examples
    --------
    >>> import numpy as np
    >>> import safeplan as sp
    >>> current = sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.2, 0.0],
    ...                             control_set=sp.Ball(center=[0, 0], radius=1.0))
    >>> current.rate([[0.5, 0.5]], [[0.0, 1.0]])
    array([[0.2, 1. ]])
    """

    def __new__(
        cls,
        A: ArrayLike,
        B: ArrayLike,
        offset: ArrayLike | None = None,
        control_set: Ball | Box | None = None,
        E: ArrayLike | None = None,
    ) -> Self: ...
    @property
    def control_set(self) -> Ball | Box:
        """The control set, as a new :class:`Ball` or :class:`Box` of dimension ``control_dim``.

        The ball ``|u| <= max_speed`` (``max_accel``) of the integrators, the interval
        ``[-max_turn_rate, max_turn_rate]`` (a :class:`Box`) of :class:`Unicycle`, the given
        set of :class:`LinearDynamics`.
        """
    @property
    def state_dim(self) -> int:
        """Dimension of the state ``x``.

        ``dim`` for :class:`SingleIntegrator`, ``n`` for :class:`LinearDynamics`, 3 for
        :class:`Unicycle` ``(x, y, theta)`` and ``2 dim`` for :class:`DoubleIntegrator`
        (positions first).
        """
    @property
    def control_dim(self) -> int:
        """Dimension of a control ``u``.

        ``dim`` for the integrators, ``m`` (the columns of ``B``) for :class:`LinearDynamics`
        and 1 (the turn rate) for :class:`Unicycle`.
        """
    @property
    def disturbance_dim(self) -> int:
        """Dimension of the disturbance ``d`` (the columns of ``E``).

        ``dim`` for the integrators, ``p`` for :class:`LinearDynamics` and 2 (a planar
        velocity) for :class:`Unicycle`.
        """
    @property
    def periods(self) -> list[float | None]:
        """The period of each state coordinate, ``None`` where it is not periodic.

        A unicycle's heading has the period ``2 pi``; the other coordinates of the built-in dynamics
        are not periodic."""
    @property
    def control_authority(self) -> float | None:
        """The largest disturbance norm the controls can always overcome.

        ``None`` where it is not known in closed form (linear dynamics). A disturbance bound at or
        above it makes the goal unreachable from every state outside it."""
    @property
    def control_authority_parameter(self) -> str | None:
        """The name of the parameter that sets :attr:`control_authority`.

        For example ``"max_speed"`` for a single integrator; ``None`` where the control authority is
        ``None``."""
    @property
    def disturbance_matrix(self) -> NDArray[np.float64]:
        """``E``, through which the disturbance enters, shape ``(state_dim, disturbance_dim)``.

        The identity for :class:`SingleIntegrator`, the given ``E`` (default the identity) for
        :class:`LinearDynamics`, ``[[1, 0], [0, 1], [0, 0]]`` for :class:`Unicycle` and
        ``[[0], [I]]`` for :class:`DoubleIntegrator`. A new array on every access.
        """
    def rate(
        self, states: ArrayLike, controls: ArrayLike, disturbances: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rate ``x' = g(x, u) + E d`` at a batch of states, controls and disturbances.

        Parameters
        ----------
        states : array_like, shape (m, state_dim)
            States, one per row.
        controls : array_like, shape (m, control_dim)
            One control per state. Controls are not clipped to the control set.
        disturbances : array_like, shape (m, disturbance_dim), optional
            One disturbance per state; ``d = 0`` when omitted.

        Returns
        -------
        numpy.ndarray of float64, shape (m, state_dim)
            The time derivative of each state.

        Raises
        ------
        DimensionError
            An argument is not of its two-dimensional shape (a single state must be
            passed as ``(1, state_dim)``), or the row counts differ.
        InvalidParameterError
            A value is not a finite number.

        Examples
        --------
        >>> import safeplan as sp
        >>> sp.SingleIntegrator(dim=2).rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
        array([[ 1. , -0.3]])
        """
    def __reduce__(self) -> tuple[Callable[[bytes], _Dynamics], tuple[bytes]]:
        """Pickle support: ``(_dynamics_from_bytes, (saved bytes,))``."""

@final
class Unicycle:
    """Planar unicycle at constant forward speed, steered by its turn rate.

    The state is ``(x, y, theta)``, with ``x' = speed cos(theta) + d_x``,
    ``y' = speed sin(theta) + d_y`` and ``theta' = omega``, ``|omega| <= max_turn_rate``.
    The control is ``(omega,)`` (``control_dim = 1``), the disturbance a planar
    velocity (``disturbance_dim = 2``). The heading is periodic: planners wrap it into
    ``[-pi, pi)``. Needs a 2-D world.

    Parameters
    ----------
    speed : float, default 1.0
        Forward speed, finite and ``> 0`` (length/s). A planner's
        ``disturbance_bound`` must be below it.
    max_turn_rate : float, default 2.0
        Bound on ``|omega|``, finite and ``> 0`` (rad/s).

    Raises
    ------
    InvalidParameterError
        ``speed`` or ``max_turn_rate`` is not finite and positive.

    Examples
    --------
    >>> import safeplan as sp
    >>> car = sp.Unicycle(speed=1.0, max_turn_rate=2.0)
    >>> car.rate([[0.0, 0.0, 0.0]], [[0.5]])
    array([[1. , 0. , 0.5]])
    """

    def __new__(cls, speed: float = 1.0, max_turn_rate: float = 2.0) -> Self: ...
    @property
    def control_set(self) -> Ball | Box:
        """The control set, as a new :class:`Ball` or :class:`Box` of dimension ``control_dim``.

        The ball ``|u| <= max_speed`` (``max_accel``) of the integrators, the interval
        ``[-max_turn_rate, max_turn_rate]`` (a :class:`Box`) of :class:`Unicycle`, the given
        set of :class:`LinearDynamics`.
        """
    @property
    def state_dim(self) -> int:
        """Dimension of the state ``x``.

        ``dim`` for :class:`SingleIntegrator`, ``n`` for :class:`LinearDynamics`, 3 for
        :class:`Unicycle` ``(x, y, theta)`` and ``2 dim`` for :class:`DoubleIntegrator`
        (positions first).
        """
    @property
    def control_dim(self) -> int:
        """Dimension of a control ``u``.

        ``dim`` for the integrators, ``m`` (the columns of ``B``) for :class:`LinearDynamics`
        and 1 (the turn rate) for :class:`Unicycle`.
        """
    @property
    def disturbance_dim(self) -> int:
        """Dimension of the disturbance ``d`` (the columns of ``E``).

        ``dim`` for the integrators, ``p`` for :class:`LinearDynamics` and 2 (a planar
        velocity) for :class:`Unicycle`.
        """
    @property
    def periods(self) -> list[float | None]:
        """The period of each state coordinate, ``None`` where it is not periodic.

        A unicycle's heading has the period ``2 pi``; the other coordinates of the built-in dynamics
        are not periodic."""
    @property
    def control_authority(self) -> float | None:
        """The largest disturbance norm the controls can always overcome.

        ``None`` where it is not known in closed form (linear dynamics). A disturbance bound at or
        above it makes the goal unreachable from every state outside it."""
    @property
    def control_authority_parameter(self) -> str | None:
        """The name of the parameter that sets :attr:`control_authority`.

        For example ``"max_speed"`` for a single integrator; ``None`` where the control authority is
        ``None``."""
    @property
    def disturbance_matrix(self) -> NDArray[np.float64]:
        """``E``, through which the disturbance enters, shape ``(state_dim, disturbance_dim)``.

        The identity for :class:`SingleIntegrator`, the given ``E`` (default the identity) for
        :class:`LinearDynamics`, ``[[1, 0], [0, 1], [0, 0]]`` for :class:`Unicycle` and
        ``[[0], [I]]`` for :class:`DoubleIntegrator`. A new array on every access.
        """
    def rate(
        self, states: ArrayLike, controls: ArrayLike, disturbances: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rate ``x' = g(x, u) + E d`` at a batch of states, controls and disturbances.

        Parameters
        ----------
        states : array_like, shape (m, state_dim)
            States, one per row.
        controls : array_like, shape (m, control_dim)
            One control per state. Controls are not clipped to the control set.
        disturbances : array_like, shape (m, disturbance_dim), optional
            One disturbance per state; ``d = 0`` when omitted.

        Returns
        -------
        numpy.ndarray of float64, shape (m, state_dim)
            The time derivative of each state.

        Raises
        ------
        DimensionError
            An argument is not of its two-dimensional shape (a single state must be
            passed as ``(1, state_dim)``), or the row counts differ.
        InvalidParameterError
            A value is not a finite number.

        Examples
        --------
        >>> import safeplan as sp
        >>> sp.SingleIntegrator(dim=2).rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
        array([[ 1. , -0.3]])
        """
    def __reduce__(self) -> tuple[Callable[[bytes], _Dynamics], tuple[bytes]]:
        """Pickle support: ``(_dynamics_from_bytes, (saved bytes,))``."""

@final
class DoubleIntegrator:
    """Double integrator ``p' = v``, ``v' = u + d``, ``|u| <= max_accel``, in 2-D or 3-D.

    The state is ``(p, v)`` (``state_dim = 2 dim``), the control the acceleration
    (``control_dim = dim``, the ball ``|u| <= max_accel``) and the disturbance an
    acceleration added to it (``disturbance_dim = dim``). Each velocity component is
    bounded by ``max_speed``: states with ``|v_i| > max_speed`` lie outside the state
    box, which a planner treats like a collision.

    Parameters
    ----------
    dim : int, default 2
        Dimension of the position, 2 or 3 (the world's).
    max_accel : float, default 1.0
        Bound on the control's Euclidean norm, finite and ``> 0`` (length/s²). A
        planner's ``disturbance_bound`` must be below it.
    max_speed : float, default 1.0
        Bound on each velocity component, finite and ``> 0`` (length/s).

    Raises
    ------
    InvalidParameterError
        ``dim`` is not 2 or 3, or a bound is not finite and positive.
    OverflowError
        ``dim`` is negative.

    Examples
    --------
    >>> import safeplan as sp
    >>> dyn = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0)
    >>> dyn.rate([[0.0, 0.0, 0.5, 0.0]], [[0.0, 1.0]])
    array([[0.5, 0. , 0. , 1. ]])
    """

    def __new__(cls, dim: int = 2, max_accel: float = 1.0, max_speed: float = 1.0) -> Self: ...
    @property
    def control_set(self) -> Ball | Box:
        """The control set, as a new :class:`Ball` or :class:`Box` of dimension ``control_dim``.

        The ball ``|u| <= max_speed`` (``max_accel``) of the integrators, the interval
        ``[-max_turn_rate, max_turn_rate]`` (a :class:`Box`) of :class:`Unicycle`, the given
        set of :class:`LinearDynamics`.
        """
    @property
    def state_dim(self) -> int:
        """Dimension of the state ``x``.

        ``dim`` for :class:`SingleIntegrator`, ``n`` for :class:`LinearDynamics`, 3 for
        :class:`Unicycle` ``(x, y, theta)`` and ``2 dim`` for :class:`DoubleIntegrator`
        (positions first).
        """
    @property
    def control_dim(self) -> int:
        """Dimension of a control ``u``.

        ``dim`` for the integrators, ``m`` (the columns of ``B``) for :class:`LinearDynamics`
        and 1 (the turn rate) for :class:`Unicycle`.
        """
    @property
    def disturbance_dim(self) -> int:
        """Dimension of the disturbance ``d`` (the columns of ``E``).

        ``dim`` for the integrators, ``p`` for :class:`LinearDynamics` and 2 (a planar
        velocity) for :class:`Unicycle`.
        """
    @property
    def periods(self) -> list[float | None]:
        """The period of each state coordinate, ``None`` where it is not periodic.

        A unicycle's heading has the period ``2 pi``; the other coordinates of the built-in dynamics
        are not periodic."""
    @property
    def control_authority(self) -> float | None:
        """The largest disturbance norm the controls can always overcome.

        ``None`` where it is not known in closed form (linear dynamics). A disturbance bound at or
        above it makes the goal unreachable from every state outside it."""
    @property
    def control_authority_parameter(self) -> str | None:
        """The name of the parameter that sets :attr:`control_authority`.

        For example ``"max_speed"`` for a single integrator; ``None`` where the control authority is
        ``None``."""
    @property
    def disturbance_matrix(self) -> NDArray[np.float64]:
        """``E``, through which the disturbance enters, shape ``(state_dim, disturbance_dim)``.

        The identity for :class:`SingleIntegrator`, the given ``E`` (default the identity) for
        :class:`LinearDynamics`, ``[[1, 0], [0, 1], [0, 0]]`` for :class:`Unicycle` and
        ``[[0], [I]]`` for :class:`DoubleIntegrator`. A new array on every access.
        """
    def rate(
        self, states: ArrayLike, controls: ArrayLike, disturbances: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rate ``x' = g(x, u) + E d`` at a batch of states, controls and disturbances.

        Parameters
        ----------
        states : array_like, shape (m, state_dim)
            States, one per row.
        controls : array_like, shape (m, control_dim)
            One control per state. Controls are not clipped to the control set.
        disturbances : array_like, shape (m, disturbance_dim), optional
            One disturbance per state; ``d = 0`` when omitted.

        Returns
        -------
        numpy.ndarray of float64, shape (m, state_dim)
            The time derivative of each state.

        Raises
        ------
        DimensionError
            An argument is not of its two-dimensional shape (a single state must be
            passed as ``(1, state_dim)``), or the row counts differ.
        InvalidParameterError
            A value is not a finite number.

        Examples
        --------
        >>> import safeplan as sp
        >>> sp.SingleIntegrator(dim=2).rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
        array([[ 1. , -0.3]])
        """
    def __reduce__(self) -> tuple[Callable[[bytes], _Dynamics], tuple[bytes]]:
        """Pickle support: ``(_dynamics_from_bytes, (saved bytes,))``."""

@final
class ControlAffineDynamics:
    """Control-affine dynamics ``x' = f(x) + G(x) u + E d`` given as tables of ``f`` and ``G``.

    Build one from functions with :func:`safeplan.control_affine`, which evaluates them in one
    batch on the grid and checks the table against them; this class holds the table. ``f`` and
    ``G`` are interpolated multilinearly between the nodes of a regular grid over the state box
    (clamped outside it; angles wrapped first), ``E`` is constant, and the planner steps the
    interpolant with the midpoint rule. Every constant the planner needs (the
    bound on ``|x'|``, the Lipschitz constant, the metric weights) is computed exactly for the
    interpolant from its nodes; a declared ``max_speed`` or ``lipschitz`` below the table's own
    is an error, above it is used.

    Parameters
    ----------
    position_dim : int
        The first ``position_dim`` coordinates are the position, 2 or 3 (the world's).
    state_lower, state_upper : array_like, shape (n,)
        The table's box over the whole state, ``n <= 6``; its positions must cover the
        world's box, and its other coordinates are the planner's state box. An angle's box is
        ``[-pi, pi]``.
    f_values : array_like, shape (k_1, ..., k_n, n)
        ``f`` at the grid nodes ``np.linspace(state_lower[i], state_upper[i], k_i)``,
        ``k_i >= 2``, in NumPy's C order (``np.meshgrid(..., indexing="ij")``).
    G_values : array_like, shape (k_1, ..., k_n, n, m)
        ``G`` at the same nodes, ``m <= 6``.
    E : array_like, shape (n, p) or (k_1, ..., k_n, n, p)
        How the disturbance enters: constant, or its values at the nodes (then
        :attr:`disturbance_matrix` is ``E`` at the box's centre, and residuals need
        ``method="flow"``).
    control_set : Ball or Box
        The controls, of dimension ``m``.
    angles : sequence of int, optional
        Indices of the coordinates that are angles (period ``2 pi``, wrapped into
        ``[-pi, pi)``); not positions.
    max_speed, lipschitz : float, optional
        Declared bounds on ``|f + G u|`` and on its Lipschitz constant in ``x``.

    Raises
    ------
    DimensionError
        The arrays' shapes do not agree.
    InvalidParameterError
        Non-finite values, an empty box, fewer than two nodes on an axis, more than
        4 000 000 nodes, an angle whose box is not ``[-pi, pi]``, or a declared constant
        below the table's own.

    Examples
    --------
    >>> import numpy as np
    >>> import safeplan as sp
    >>> th = np.linspace(-np.pi, np.pi, 65)
    >>> f = np.zeros((2, 2, 65, 3)); f[..., 0] = np.cos(th); f[..., 1] = np.sin(th)
    >>> G = np.zeros((2, 2, 65, 3, 1)); G[..., 2, 0] = 1.0
    >>> car = sp.ControlAffineDynamics(2, [0, 0, -np.pi], [1, 1, np.pi], f, G,
    ...                                E=np.eye(3)[:, :2], control_set=sp.Box([-2.0], [2.0]),
    ...                                angles=[2])
    >>> car.rate([[0.0, 0.0, 0.0]], [[0.5]])
    array([[1. , 0. , 0.5]])
    """

    def __new__(
        cls,
        position_dim: int,
        state_lower: ArrayLike,
        state_upper: ArrayLike,
        f_values: ArrayLike,
        G_values: ArrayLike,
        E: ArrayLike,
        control_set: Ball | Box,
        angles: Sequence[int] | None = None,
        max_speed: float | None = None,
        lipschitz: float | None = None,
    ) -> Self: ...
    @property
    def control_set(self) -> Ball | Box:
        """The control set, as a new :class:`Ball` or :class:`Box` of dimension ``control_dim``.

        The ball ``|u| <= max_speed`` (``max_accel``) of the integrators, the interval
        ``[-max_turn_rate, max_turn_rate]`` (a :class:`Box`) of :class:`Unicycle`, the given
        set of :class:`LinearDynamics`.
        """
    @property
    def state_dim(self) -> int:
        """Dimension of the state ``x``.

        ``dim`` for :class:`SingleIntegrator`, ``n`` for :class:`LinearDynamics`, 3 for
        :class:`Unicycle` ``(x, y, theta)`` and ``2 dim`` for :class:`DoubleIntegrator`
        (positions first).
        """
    @property
    def control_dim(self) -> int:
        """Dimension of a control ``u``.

        ``dim`` for the integrators, ``m`` (the columns of ``B``) for :class:`LinearDynamics`
        and 1 (the turn rate) for :class:`Unicycle`.
        """
    @property
    def disturbance_dim(self) -> int:
        """Dimension of the disturbance ``d`` (the columns of ``E``).

        ``dim`` for the integrators, ``p`` for :class:`LinearDynamics` and 2 (a planar
        velocity) for :class:`Unicycle`.
        """
    @property
    def periods(self) -> list[float | None]:
        """The period of each state coordinate, ``None`` where it is not periodic.

        A unicycle's heading has the period ``2 pi``; the other coordinates of the built-in dynamics
        are not periodic."""
    @property
    def control_authority(self) -> float | None:
        """The largest disturbance norm the controls can always overcome.

        ``None`` where it is not known in closed form (linear dynamics). A disturbance bound at or
        above it makes the goal unreachable from every state outside it."""
    @property
    def control_authority_parameter(self) -> str | None:
        """The name of the parameter that sets :attr:`control_authority`.

        For example ``"max_speed"`` for a single integrator; ``None`` where the control authority is
        ``None``."""
    @property
    def disturbance_matrix(self) -> NDArray[np.float64]:
        """``E``, through which the disturbance enters, shape ``(state_dim, disturbance_dim)``.

        The identity for :class:`SingleIntegrator`, the given ``E`` (default the identity) for
        :class:`LinearDynamics`, ``[[1, 0], [0, 1], [0, 0]]`` for :class:`Unicycle` and
        ``[[0], [I]]`` for :class:`DoubleIntegrator`. A new array on every access.
        """
    def rate(
        self, states: ArrayLike, controls: ArrayLike, disturbances: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rate ``x' = g(x, u) + E d`` at a batch of states, controls and disturbances.

        Parameters
        ----------
        states : array_like, shape (m, state_dim)
            States, one per row.
        controls : array_like, shape (m, control_dim)
            One control per state. Controls are not clipped to the control set.
        disturbances : array_like, shape (m, disturbance_dim), optional
            One disturbance per state; ``d = 0`` when omitted.

        Returns
        -------
        numpy.ndarray of float64, shape (m, state_dim)
            The time derivative of each state.

        Raises
        ------
        DimensionError
            An argument is not of its two-dimensional shape (a single state must be
            passed as ``(1, state_dim)``), or the row counts differ.
        InvalidParameterError
            A value is not a finite number.

        Examples
        --------
        >>> import safeplan as sp
        >>> sp.SingleIntegrator(dim=2).rate([[0.0, 0.0]], [[1.0, 0.0]], [[0.0, -0.3]])
        array([[ 1. , -0.3]])
        """
    @property
    def nodes(self) -> list[int]:
        """Grid nodes per state coordinate."""
    @property
    def state_box(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The table's box, ``(state_lower, state_upper)``, new arrays."""
    @property
    def disturbance_varies(self) -> bool:
        """Whether ``E`` depends on the state (given as a table)."""
    @property
    def constants(self) -> dict[str, Any]:
        """The constants the planner uses: ``max_speed`` (``sup |f + G u|``), ``lipschitz``
        and ``metric_weights``, each the declared value where larger than the table's own.
        """
    def __reduce__(self) -> tuple[Callable[[bytes], _Dynamics], tuple[bytes]]:
        """Pickle support: ``(_dynamics_from_bytes, (saved bytes,))``."""

# ---------------------------------------------------------------------------------------
# Planner
# ---------------------------------------------------------------------------------------

class _PlannerOptions(TypedDict, total=False):
    """The keyword options of :class:`Planner` (fields of the core's ``PlannerSettings``)."""

    scheme: Literal["igame", "nearest", "barycentric"]
    solver: Literal["auto", "knuth", "sweeps"]
    sampler: Literal["halton", "uniform"]
    theta: float
    initial_samples: int
    epoch_growth: float
    rebuild_growth: float
    nearest_candidates: int | None
    guard_veto: Literal["nearest", "any"]
    cell_radius: float | None
    steering: bool | None
    step_levels: int | None
    min_inputs: int
    max_inputs: int
    disturbance_directions: int
    probes_per_sample: float
    max_probes: int
    max_sweeps: int

@final
class SolveReport:
    """What a call to :meth:`Planner.solve` achieved (also :attr:`Planner.report`).

    Reports are returned by the planner and passed to ``solve``'s callback; they
    cannot be constructed from Python. Counters are totals over the planner's life,
    across calls to ``solve`` (and across pickling).
    """

    @property
    def status(self) -> Literal["converged", "time_limit", "unreachable"]:
        """How the call ended (``"time_limit"`` in the progress reports of a callback:
        the work so far stopped at the end of a slice).

        ``"converged"``
            All requested samples are in and their fixed point is solved.
        ``"time_limit"``
            The time budget ran out first; calling ``solve`` again continues.
        ``"unreachable"``
            Solved, but no sample outside the goal is guaranteed to reach it (the
            capture basin holds only the goal).

        Running out of time is a status, not an error.
        """
    @property
    def samples(self) -> int:
        """Samples of the solution that queries read (the last completed epoch; 0 before)."""
    @property
    def epochs(self) -> int:
        """Epochs completed so far, over all calls to ``solve``."""
    @property
    def sweeps(self) -> int:
        """Value-iteration sweeps over all epochs (a one-pass Knuth solve counts as one)."""
    @property
    def residual(self) -> float:
        """Bellman residual ``max_i |B(T)_i - T_i|`` of the current solution, in seconds.

        0 at the exact fixed point, which ``solver="knuth"`` reaches, and ``"sweeps"``
        too unless ``max_sweeps`` stops it; ``inf`` before the first epoch or if a
        sample's time would change between finite and infinite.
        """
    @property
    def seconds(self) -> float:
        """Wall-clock seconds spent solving, over all calls."""
    @property
    def graph_bytes(self) -> int:
        """Bytes of the last completed epoch's successor graph (0 before the first)."""
    def __reduce__(self) -> tuple[Callable[[bytes], SolveReport], tuple[bytes]]:
        """Pickle support: ``(_solve_report_from_bytes, (saved bytes,))``."""
    @property
    def bytes_per_sample(self) -> float:
        """``graph_bytes / samples``, the graph's memory per sample (0.0 before the first epoch).

        Bounded by the shape of the game: with ``B = |U_n| * |D_n|`` branches per sample
        (inputs times disturbance extreme points), an unguarded ``"nearest"`` graph holds at
        most ``17 B + 5`` bytes per sample (``B + 1`` 4-byte offsets, at most one 4-byte
        candidate and one 8-byte goal-hit cost per branch, a bit per branch when patching,
        and the goal flag): 4.9 kB with the defaults' 32 inputs and 9 disturbance points,
        measured 2.9 kB on the default world; a guard of ``k`` (``nearest_candidates``)
        stores up to ``k`` candidates per branch. ``"igame"`` keeps every visible ball
        member, about 15 times more; ``"barycentric"`` up to ``d + 1`` weighted vertices
        per branch for a ``d``-dimensional state.
        """

@final
class Planner:
    """The anytime solver of the time-optimal approach–evasion game.

    The robot, driven by ``dynamics`` in ``world``, must reach ``goal`` in minimum time
    while an unknown disturbance ``|d| <= disturbance_bound`` does its worst. The
    planner samples free states in epochs of growing size (``initial_samples``, then
    ``epoch_growth`` times more each epoch); for each epoch it bounds the samples'
    dispersion ``zeta``, chooses the time step ``h`` (see ``theta``) and the
    input set ``U_n``, builds the sampled game graph and solves its fixed point. The
    queries (:meth:`time_to_goal`, :meth:`value`, :meth:`in_kernel`, :meth:`control`)
    evaluate a one-step lookahead on the last *completed* epoch at any state, so they
    are consistent at every moment.

    Construction only validates; no work is done until :meth:`solve`.

    Parameters
    ----------
    world : World
        The workspace; its dimension must be the dynamics' position dimension.
    dynamics : SingleIntegrator, LinearDynamics, Unicycle or DoubleIntegrator
        The known part of the dynamics.
    goal : Box, Ball, Polygon or Polyhedron
        The goal region on the position coordinates, of the world's dimension; it must
        have a free point. A ball goal needs a positive radius.
    disturbance_bound : float, default 0.0, keyword-only
        The bound ``r`` on the Euclidean norm of the disturbance ``d``, finite and
        ``>= 0`` (length/s for the velocity disturbances of SingleIntegrator and
        Unicycle, length/s² for DoubleIntegrator). It must be below the control
        authority (``max_speed``, ``speed`` or ``max_accel``). ``None`` means 0 unless
        ``disturbance`` is given.
    disturbance : DisturbanceBoxes, optional, keyword-only
        A state-dependent disturbance set ``D(x)`` (boxes on a grid of positions, e.g.
        from :meth:`Estimator.disturbance_field`) in place of the ball
        ``|d| <= disturbance_bound``; give one or the other. The robust maximum is taken
        over the corners of the box at each sample's position.
    seed : int, default 0, keyword-only
        Seed of every random choice (sampler shift or draws): a seed reproduces a run
        exactly. ``0 <= seed < 2**64``.
    goal_lower, goal_upper : array_like, shape (state_dim - position_dim,), optional, keyword-only
        Bounds the goal also puts on the state coordinates beyond the position (``inf`` /
        ``-inf`` leave one free): a double integrator asked to arrive at rest gives
        ``goal_lower=[-0.05, -0.05], goal_upper=[0.05, 0.05]`` on its velocity, a unicycle a
        heading interval in ``[-π, π]``. The goal is then the region times this box. Give both
        or neither.
    **options
        Settings of the algorithm, keyword-only, each with its default:

        scheme : {"nearest", "igame", "barycentric"}, default "nearest"
            The successor rule of the Bellman step; with both, a step that collides or
            leaves the state box is worth ``inf``. ``"igame"`` is the paper's scheme:
            the successor value is the minimum over the values of the samples in the
            ball ``B(x + h f, ball_radius)`` around the step's end point that are
            visible from it (a free straight line), states within ``M h + zeta`` of the
            goal count as arrived (goal dilation, ``M`` the speed bound), the step
            costs ``kappa = h - zeta`` (at least ``0.1 h``), and the value is the lower
            value ``max_d min_u`` (the disturbance moves first). It is optimistic at practical
            sample counts and kept to reproduce the paper. ``"nearest"`` takes the value
            of the nearest visible sample (of the 4 nearest, the first the robot can
            move to in a straight line), hits the goal exactly (a motion entering it at
            fraction ``s`` costs ``s h``), costs ``kappa = h`` per step, and uses the
            controller's order ``min_u max_d``, which the feedback actually guarantees;
            it is the default, chosen by measurement (BENCHMARKS.md). With every scheme
            an input whose motion could collide under *any* disturbance of the bound
            (the convex hull the vertex motions sweep, not only the vertices) is
            excluded. ``"barycentric"`` interpolates linearly on a simplex of samples
            containing the successor (for 2-D states a triangle of the samples' Delaunay
            triangulation; in other dimensions the Delaunay simplex of the successor's
            ``8 d`` nearest samples, found by a small linear program), a successor being
            unreachable if any stencil vertex is (a sound but conservative rule: its
            capture basin can be much smaller than ``"nearest"``'s); where no simplex
            contains the successor, or a vertex is out of sight, as ``"nearest"``.
        solver : {"auto", "knuth", "sweeps"}, default "auto"
            How each epoch's fixed point is computed: ``"knuth"``, Knuth's
            generalisation of Dijkstra's algorithm (exact, one pass, the guarded
            ``"nearest"`` included; not for ``"barycentric"``); ``"sweeps"``, parallel
            Jacobi value-iteration sweeps from ``T = inf`` until nothing changes or
            ``max_sweeps`` is reached (for interpolation: from the max-vertex rule's
            exact solution, down to the fixed point);
            ``"auto"``, Knuth where it applies, else sweeps. They reach the same fixed
            point.
        sampler : {"halton", "uniform"}, default "halton"
            How states are drawn: a randomly shifted Halton sequence (low dispersion)
            or independent uniform draws (the paper's). Draws in collision are
            rejected.
        theta : float, default 0.5
            Time-step exponent ``theta > 0`` in ``h = (L / v) (zeta / L) ** (1 / (1 + theta))``,
            with ``L`` the workspace's largest side and ``v`` the position's speed under
            full control: the paper's ``h = zeta ** (1 / (1 + theta))`` made independent of
            the unit of length (the two agree on a unit workspace at unit speed). The
            paper's 1 gives a square root; 0.5, measured more accurate on B2 and B3, the
            power 2/3.
        initial_samples : int, default 1000
            Samples of the first epoch, ``>= 10``.
        epoch_growth : float, default 1.5
            Factor by which each epoch grows the sample set, finite and ``>= 1.001``.
        rebuild_growth : float, default 1.0
            With ``"nearest"``, rebuild the successor graph (new dispersion bound, time
            step and inputs) only when the samples have grown by this factor since the last
            rebuild, and patch the previous graph in the epochs between (only the branches
            a new sample may have become the nearest of are re-targeted). ``1.0`` rebuilds
            every epoch: patched epochs are 2–3 times cheaper but keep the time step, and at
            equal solve time rebuilding was measured more accurate (BENCHMARKS.md).
        nearest_candidates : int or None, default None
            With ``"nearest"``, how many nearest samples visible from a successor point guard
            its value: the successor is worth the largest value of these samples (of those in
            the capture basin, see ``guard_veto``). ``None`` picks by the state's dimension: 1
            (the nearest alone) for 2-D states, 2 above (1 with ``rebuild_growth > 1``, which
            patches the nearest sample alone). The largest value, not the nearest sample's:
            with the nearest's the 3-D unicycle's values were optimistic and stopped improving
            with more samples; with the largest they are conservative, and 2 guards were twice
            as accurate as 3. In 2-D the nearest sample's value is already conservative, and a
            guard only adds to its error (BENCHMARKS.md). In
            ``[1, 64]``; above 1 it needs ``rebuild_growth = 1``.
        guard_veto : {"nearest", "any"}, default "nearest"
            With a guard (``nearest_candidates > 1``), which guards make a successor
            unreachable: ``"nearest"``, the nearest visible sample alone (the guards outside
            the capture basin are then left out of the max), or ``"any"``, any of them. A veto
            by any guard erodes the capture basin by a guard's radius on every step: it called
            16–20 % of the 3-D unicycle's and 19–20 % of the 4-D double integrator's reachable
            states unreachable at every sample count. Certificates are checked one step
            further at every query, and with the nearest's veto the adversary suite found no
            failure (10 400 certified runs per system), the double integrator's kernels grew
            from 0.60 and 0.42 to 0.74 and 0.69 of the free states, and the false negatives
            fell to 7–9 % (3-D) and 14 % (4-D) (BENCHMARKS.md, "The nearest guard's veto").
            Solved by two of Knuth's passes (the basin, then the values inside it), so not
            with ``solver="sweeps"``.
        cell_radius : float or None, default None
            With ``"nearest"`` or ``"barycentric"`` (and ``rebuild_growth = 1``), the radius
            of each sample's cell probes, in dispersion bounds, in ``[0, 1]``: a sample's
            input must be certified not only from the sample but from the ``2 N`` states this
            far from it along each axis of the state metric (``N`` the state's dimension), the
            same input from all of them, so that a sample's time holds for the states around
            it that queries and closed loops reach. ``0`` turns the probes off. ``None`` picks
            by the state's dimension: 0.15 for 3-D states, 0 otherwise (and 0 with ``steering``).
            Without probes a slow unicycle between a wall and the goal lost 85 of 5 200
            certified runs to the
            adversaries (the capture basin was a sliver there, thinner than the sample spacing);
            with them none, for a kernel 12 % smaller and a solve about twice as long. In 2-D
            and 4-D no certified run has failed without them, and on the 4-D double integrator
            they cut the kernel from 0.74 to 0.29 of the free states (BENCHMARKS.md, "Cell
            probes").
        steering : bool or None, default None
            With ``"nearest"`` (no guard, no cell probes, ``rebuild_growth = 1``): whether a
            successor is worth, instead of its nearest visible sample's time, the larger of that
            time and the least over its 4 nearest visible samples of the sample's time plus the
            time to steer to it in a straight line against every disturbance of the set. The
            capture basin is the nearest rule's. Only for a control that sets the state's
            velocity and can hold the robot still (:class:`SingleIntegrator`,
            :class:`LinearDynamics` with ``A = 0``, ``B`` of full row rank and a drift the
            control can stem); ``None`` turns it on there. With the nearest sample's time alone
            the minimum over the inputs seeks the successors whose nearest sample lies a little
            nearer the goal, and where the disturbance set is small nothing offsets it:
            certified times came out below the true minimum and were exceeded by up to 12 % in
            closed loop; the margins raise them (BENCHMARKS.md, "Steering margins"). They never
            lower the nearest sample's time: taking the least alone let samples behind the
            nearest one lend times the robot could not reach near obstacles, and flights took up
            to 13.8 times their claim (``benches/steering_claims.py``).
        step_levels : int or None, default None
            With ``"nearest"`` (no steering, ``rebuild_growth = 1``): how many step lengths
            ``h, 2h, ..., 2**(step_levels - 1) h`` a branch may hold its input for, in
            ``[1, 4]``. Each input of ``U_n`` is tried at each length, its step cost the
            length held; :meth:`control_steps` says how long the feedback holds the input
            it chose. ``None`` picks by the state's dimension: 3 for 3-D states, 1 otherwise.
            Beyond 2-D the error is mostly the successor rule's conservative bias, paid once
            per step, and the capture basin erodes by about a sample spacing per step near
            barriers: longer steps pay both less often, and the short step remains where long
            ones die near walls. On the 3-D unicycle three levels cut the mean error against
            hj-reachability from 0.034 to 0.009 s at 16 000 samples; in 4-D the double
            integrator's long holds die against its speed box (BENCHMARKS.md, "Step levels").
        min_inputs : int, default 8
            Fewest inputs in ``U_n``, ``>= 2``.
        max_inputs : int, default 32
            Most inputs in ``U_n``, ``min_inputs <= max_inputs <= 4096``. In between,
            ``|U_n|`` is ``4 ln n`` rounded down to a power of two (evenly spread nested
            directions) at ``n`` samples.
        disturbance_directions : int, default 8
            Vertices of the regular polygon circumscribing the disturbance disc over
            which the robust maximum is taken (2-D disturbances; in other dimensions
            the bounding cube's corners are used), in ``[3, 256]``.
        probes_per_sample : float, default 16.0
            Dispersion probes per sample for the bound ``zeta``, finite and ``> 0``.
        max_probes : int, default 2_000_000
            Cap on the dispersion probes, in ``[100, 100_000_000]`` (the probes of an
            epoch are one piece of work, which Ctrl-C does not interrupt).
        max_sweeps : int, default 100_000
            Sweeps per epoch before ``solver="sweeps"`` stops short of convergence,
            ``>= 1``.

    Raises
    ------
    InvalidParameterError
        An unknown option name (the message lists the known ones); an option of the
        wrong type or out of its range; an unknown scheme, solver or sampler name;
        ``disturbance_bound`` negative or not finite; ``dynamics`` or ``goal`` not of
        the classes above; a ball goal of radius 0.
    DimensionError
        The dynamics' position dimension or the goal's dimension differs from the
        world's.
    InvalidProblemError
        The goal lies outside the workspace or has no free point (it is inside
        obstacles grown by the robot radius), or ``disturbance_bound`` is at least the
        control authority, so that the goal cannot be guaranteed from anywhere.
    TypeError
        ``world`` is not a :class:`World`.
    OverflowError
        ``seed`` is negative or ``>= 2**64``.

    Notes
    -----
    The long calls release the GIL and check for Ctrl-C between pieces of work of about
    50 ms (``solve``) or 4096 states (the queries); the queries use every core.

    The planner can be read at any moment, from any thread: while ``solve`` runs (in
    another thread, or from its callback), every query, property, :meth:`rollout`,
    :meth:`derive` and pickling reads the last completed epoch, as they do between
    solves, and answers without waiting for the solve (the solve publishes each epoch as
    it completes; a query already running finishes on the epoch it began with). Before
    the first epoch completes, the queries raise ``NotFittedError`` as on a planner never
    solved. One solve at a time: ``solve`` while another ``solve`` of the same planner
    runs (in another thread, or from the callback) raises :class:`PlannerBusyError`.

    Pickling saves the problem, the settings, the seed, the samples and the last
    completed solution; an epoch in progress is redone after loading, with the same
    result (pickled during a solve, the planner is saved as it was when its epoch in
    progress began).

    Examples
    --------
    >>> import numpy as np
    >>> import safeplan as sp
    >>> world = sp.World(lower=[0, 0], upper=[1, 1],
    ...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    >>> goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
    >>> planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal,
    ...                      disturbance_bound=0.3, seed=0, scheme="nearest")
    >>> planner.solve(max_samples=2000, time_limit_secs=30.0).status
    'converged'
    >>> planner.solve(max_samples=4000, time_limit_secs=30.0).samples  # continues
    4000
    >>> t = planner.time_to_goal([0.1, 0.1])  # one state: a float, in seconds
    >>> bool(1.4 < t < 3.0)
    True
    >>> planner.in_kernel(np.array([[0.1, 0.1], [0.5, 0.5]]))  # (0.5, 0.5) is in the wall
    array([ True, False])
    >>> planner.control([0.1, 0.1]).shape
    (2,)
    >>> import pickle
    >>> pickle.loads(pickle.dumps(planner)).time_to_goal([0.1, 0.1]) == t
    True
    """

    def __new__(
        cls,
        world: World,
        dynamics: _Dynamics,
        goal: _Shape,
        *,
        disturbance_bound: float | None = None,
        disturbance: DisturbanceBoxes | None = None,
        seed: int = 0,
        goal_lower: ArrayLike | None = None,
        goal_upper: ArrayLike | None = None,
        **options: Unpack[_PlannerOptions],
    ) -> Self: ...
    @property
    def goal_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The goal's bounds on the state coordinates beyond the position, ``(lower, upper)``, or
        ``None`` when the goal is a region of positions only."""
    def solve(
        self,
        max_samples: int | None = None,
        time_limit_secs: float | None = None,
        callback: Callable[[SolveReport], object] | None = None,
        progress: bool = False,
        until: Callable[[SolveReport], object] | None = None,
    ) -> SolveReport:
        """Grow the samples in epochs and solve each epoch's game, within the budgets.

        Resumable (anytime): a later call continues where the last stopped, keeping the
        samples and the work of an unfinished epoch, so two calls give the same result
        as one longer call. The queries read the last completed epoch throughout.

        Parameters
        ----------
        max_samples : int, optional
            Total sample budget, ``> 0``: epochs stop growing at this size. An epoch
            left unfinished by an earlier call is finished first, even if it is larger
            than the budget; otherwise a budget at or below the current solution's size
            returns at once. Samples are never removed. Without a budget the samples
            grow until the time runs out (up to ``2**26``), and the status is
            ``"time_limit"``.
        time_limit_secs : float, optional
            Wall-clock budget of this call in seconds, finite and ``>= 0``; a budget
            longer than the system clock can count (about ``9e18`` s) is no limit.
        callback : callable, optional
            Called as ``callback(report)`` with a :class:`SolveReport` about every
            0.2 s (between pieces of work of about 50 ms, once at least 0.2 s have
            passed since the call began or since the last callback) and once at the end
            with the returned report, in the calling thread with the GIL held. It may
            query the planner (which reads the last completed epoch, as queries from
            other threads do) but not solve it (:class:`PlannerBusyError`); an exception
            it raises stops the solve and propagates, keeping the work done.
        progress : bool, default False
            Show a tqdm bar of the samples solved, with the epoch and the status.
            Independently, each completed epoch is logged at ``INFO`` on the
            ``logging.getLogger("safeplan")`` logger (samples, seconds, status).
        until : callable, optional
            A termination condition, as in OMPL: called as ``until(report)`` after each
            epoch that completes before the budgets are spent (in the calling thread, with
            the GIL held; it may query the planner, which then reads that epoch); a true
            result ends the call there, with that report (``status`` ``"time_limit"`` while
            samples remain). For example ``until=lambda r: planner.in_kernel(start)``
            stops once ``start`` is certified. An exception it raises stops the solve and
            propagates, keeping the work done.

        Returns
        -------
        SolveReport
            The state after the call; ``status`` is ``"time_limit"`` when the time ran
            out before ``max_samples`` were solved.

        Raises
        ------
        InvalidParameterError
            Neither ``max_samples`` nor ``time_limit_secs`` is given, ``max_samples``
            is 0, ``time_limit_secs`` is negative or not finite, or ``callback`` or
            ``until`` is not callable.
        InvalidProblemError
            The free space is too small to sample (almost every state collides).
        PlannerBusyError
            This planner is already solving, in another thread or in the call whose
            callback this is: one solve at a time (queries may run meanwhile).
        MemoryError
            An epoch's successor graph exceeds ``2**31`` entries.
        KeyboardInterrupt
            Ctrl-C, within about 50 ms. The work done so far is kept: the planner
            stays usable and a new call continues.
        OverflowError
            ``max_samples`` is negative.

        Examples
        --------
        >>> import safeplan as sp
        >>> world = sp.World(lower=[0, 0], upper=[1, 1])
        >>> planner = sp.Planner(world, sp.SingleIntegrator(), sp.Ball([0.8, 0.8], 0.1))
        >>> seen = []
        >>> report = planner.solve(max_samples=1500, callback=seen.append)
        >>> report.status, report.samples, report.epochs
        ('converged', 1500, 2)
        >>> seen[-1].samples
        1500
        """
    @overload
    def time_to_goal(self, states: Sequence[float]) -> float:
        """Guaranteed time to reach the goal from each state, in seconds.

        The one-step lookahead on the last completed epoch, with the scheme's successor
        rule and order (``max_d min_u`` for ``"igame"``, ``min_u max_d`` for
        ``"nearest"``): 0 in the goal (for ``"igame"``, within the goal dilation
        ``M h + zeta``), ``inf`` outside the capture basin, in collision or outside the
        state box. Periodic coordinates (a unicycle's heading) are wrapped first.

        Parameters
        ----------
        states : array_like, shape (m, state_dim) or (state_dim,)
            States, one per row, or one state.

        Returns
        -------
        numpy.ndarray of float64, shape (m,), or float
            The times; a Python ``float`` for a single state of shape ``(state_dim,)``.

        Raises
        ------
        NotFittedError
            No epoch has completed yet: call :meth:`solve` first.
        DimensionError
            ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
        InvalidParameterError
            ``states`` holds a value that is not a finite number.
        KeyboardInterrupt
            Ctrl-C, checked every 4096 states.

        Notes
        -----
        What a finite time certifies: from ``x``, the robust feedback (:meth:`control`, applied
        with the held-input rule of :class:`HoldRule` at a control period of at most
        :attr:`step_secs`, as :meth:`rollout` does) reaches the goal within about ``T`` seconds
        without touching an obstacle (with the world's robot radius) or leaving the state box,
        whatever the disturbance does inside the planner's set, if the model ``g`` is exact. It is
        the value of the sampled game, not a proof: between samples the values of the nearest
        samples stand in (guarded beyond 2-D), and the robust input is checked one step further
        (each end state of its motion under the set's extreme points and edge midpoints that does
        not reach the goal must certify an input of its own, else the next input is tried), so
        the claim converges with the samples; flown times can exceed ``T`` by some percent. The
        measured evidence (certified starts flown
        against constant, switching, obstacle-seeking and gradient adversaries; accuracy against
        grid solvers) is in the README's "What a certificate means" and BENCHMARKS.md. Cell
        probes (``cell_radius``, on by default for 3-D states) removed the one failure found,
        a slower unicycle at the basin's edge; check a new system against :func:`adversaries`
        with :func:`monte_carlo` before relying on it.
        """
    @overload
    def time_to_goal(self, states: Sequence[Sequence[float]]) -> NDArray[np.float64]: ...
    @overload
    def time_to_goal(self, states: ArrayLike) -> Any: ...
    @overload
    def value(self, states: Sequence[float]) -> float:
        """Kruzkov value ``1 - exp(-T)`` of the time to goal ``T`` at each state.

        A bounded form of :meth:`time_to_goal`: 0 in the goal, 1 outside the capture
        basin.

        Parameters
        ----------
        states : array_like, shape (m, state_dim) or (state_dim,)
            States, one per row, or one state.

        Returns
        -------
        numpy.ndarray of float64, shape (m,), or float
            Values in ``[0, 1]``; a Python ``float`` for a single state of shape
            ``(state_dim,)``.

        Raises
        ------
        NotFittedError
            No epoch has completed yet: call :meth:`solve` first.
        DimensionError
            ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
        InvalidParameterError
            ``states`` holds a value that is not a finite number.
        KeyboardInterrupt
            Ctrl-C, checked every 4096 states.
        """
    @overload
    def value(self, states: Sequence[Sequence[float]]) -> NDArray[np.float64]: ...
    @overload
    def value(self, states: ArrayLike) -> Any: ...
    @overload
    def in_kernel(self, states: Sequence[float]) -> bool:
        """Whether each state lies in the capture basin (a finite guaranteed time to goal).

        Parameters
        ----------
        states : array_like, shape (m, state_dim) or (state_dim,)
            States, one per row, or one state.

        Returns
        -------
        numpy.ndarray of bool, shape (m,), or bool
            ``isfinite(time_to_goal(states))``; a Python ``bool`` for a single state of
            shape ``(state_dim,)``.

        Raises
        ------
        NotFittedError
            No epoch has completed yet: call :meth:`solve` first.
        DimensionError
            ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
        InvalidParameterError
            ``states`` holds a value that is not a finite number.
        KeyboardInterrupt
            Ctrl-C, checked every 4096 states.

        Notes
        -----
        The capture basin is the set of states with a finite :meth:`time_to_goal`; see there for
        what that certifies and how far the claim was measured to hold.
        """
    @overload
    def in_kernel(self, states: Sequence[Sequence[float]]) -> NDArray[np.bool_]: ...
    @overload
    def in_kernel(self, states: ArrayLike) -> Any: ...
    def why_uncertified(self, state: ArrayLike) -> str | None:
        """Why ``state`` is not certified, in one sentence, or ``None`` if it is.

        Not a free state; no input of :attr:`inputs` whose every branch (under the extreme
        points of the disturbance set) stays free and ends at a certified state, with how many
        inputs have a motion that collides or leaves the state box, end where the robot cannot
        stop or turn away before a barrier, or lead outside the capture basin; or inputs that the
        one-step lookahead certifies but the check one step further refuses (the capture basin's
        edge).

        Parameters
        ----------
        state : array_like, shape (state_dim,)

        Returns
        -------
        str or None

        Raises
        ------
        NotFittedError
            No epoch has completed yet.
        DimensionError
            ``state`` is not of shape ``(state_dim,)``.
        InvalidParameterError
            ``state`` holds a value that is not a finite number.
        """
    def control(self, states: ArrayLike) -> NDArray[np.float64]:
        """The robust feedback control at each state.

        The input of ``U_n`` (:attr:`inputs`) minimising the worst case over the
        disturbances of the one-step lookahead (``min_u max_d``, for both schemes);
        ties go to fewer unreachable branches, then the lower mean, then the lower value
        without disturbance. For ``"nearest"`` and ``"barycentric"`` it is the first input in
        that order whose certificate passes the check one step further (see
        :meth:`time_to_goal`). Hold it for at most its step (:meth:`control_steps`).
        Outside the capture basin the control is a best effort, not a guarantee.

        Parameters
        ----------
        states : array_like, shape (m, state_dim) or (state_dim,)
            States, one per row, or one state.

        Returns
        -------
        numpy.ndarray of float64, shape (m, control_dim) or (control_dim,)
            One control per state; shape ``(control_dim,)`` for a single state of shape
            ``(state_dim,)``.

        Raises
        ------
        NotFittedError
            No epoch has completed yet: call :meth:`solve` first.
        DimensionError
            ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
        InvalidParameterError
            ``states`` holds a value that is not a finite number.
        KeyboardInterrupt
            Ctrl-C, checked every 4096 states.

        Notes
        -----
        The input is certified for its step (:meth:`control_steps`) from ``x`` (against every
        disturbance of the set) only where :meth:`time_to_goal` is finite; elsewhere it is the
        input with the fewest unreachable outcomes, with no guarantee. Applied more often than
        once per step, hold the last certified input where a state certifies none
        (:class:`HoldRule`).
        """
    @overload
    def control_steps(self, states: Sequence[float]) -> float:
        """How long :meth:`control` holds its input at each state, seconds.

        The step of the chosen input's level: :attr:`step_secs` with one step level, one of
        ``step_secs * 2**k`` with ``step_levels`` (an input is certified for its own step). A
        closed loop driven from Python passes it to :meth:`HoldRule.apply`.

        Parameters
        ----------
        states : array_like, shape (m, state_dim) or (state_dim,)
            States, one per row, or one state.

        Returns
        -------
        numpy.ndarray of float64, shape (m,), or float
            One step per state; a float for a single state of shape ``(state_dim,)``.

        Raises
        ------
        NotFittedError
            No epoch has completed yet: call :meth:`solve` first.
        DimensionError
            ``states`` is not of shape ``(m, state_dim)`` or ``(state_dim,)``.
        InvalidParameterError
            ``states`` holds a value that is not a finite number.
        KeyboardInterrupt
            Ctrl-C, checked every 4096 states.
        """
    @overload
    def control_steps(self, states: Sequence[Sequence[float]]) -> NDArray[np.float64]: ...
    @overload
    def control_steps(self, states: ArrayLike) -> Any: ...
    @property
    def samples(self) -> NDArray[np.float64]:
        """Samples of the current solution, shape ``(n, state_dim)``; ``n = 0`` before."""
    @property
    def sample_times(self) -> NDArray[np.float64]:
        """Times to goal at the :attr:`samples` in seconds, shape ``(n,)``.

        ``inf`` at the samples outside the capture basin; empty before the first epoch.
        """
    @property
    def inputs(self) -> NDArray[np.float64]:
        """The current input set ``U_n``, shape ``(k, control_dim)``; ``k = 0`` before."""
    @property
    def step_secs(self) -> float | None:
        """Time step ``h`` of the current solution in seconds; ``None`` before."""
    @property
    def dispersion(self) -> float | None:
        """Dispersion upper bound ``zeta`` of the current samples; ``None`` before.

        An upper bound on ``max over free states x of min over samples s of |x - s|``,
        measured in the state coordinates.
        """
    @property
    def ball_radius(self) -> float | None:
        """Ball radius ``epsilon`` of the iGame successor rule; ``None`` before.

        ``2 zeta + l h zeta + M l h**2`` with ``l`` the Lipschitz constant and ``M`` the
        speed bound of the dynamics; computed for both schemes, used by ``"igame"``.
        """
    @property
    def kappa(self) -> float | None:
        """The cost ``kappa`` of a step to a sampled successor, seconds; ``None`` before.

        ``h`` for ``scheme="nearest"``, ``max(h - zeta, 0.1 h)`` for ``"igame"``.
        """
    @property
    def scheme(self) -> Literal["igame", "nearest", "barycentric"]:
        """The successor scheme, ``"nearest"``, ``"igame"`` or ``"barycentric"``."""
    @property
    def nearest_candidates(self) -> int:
        """The nearest rule's guard in use: the option, or the default for this state's
        dimension (1 in 2-D, 2 above); 1 for the other schemes."""
    @property
    def guard_veto(self) -> Literal["nearest", "any"]:
        """Which guards make a successor unreachable, ``"nearest"`` or ``"any"`` (no effect
        without a guard)."""
    @property
    def cell_radius(self) -> float:
        """The radius of the cell probes in use, in dispersion bounds: the option, or the
        default for this state's dimension (0.15 in 3-D, 0 otherwise); 0 without probes."""
    @property
    def step_levels(self) -> int:
        """The step levels in use: the option, or the default for this state's dimension (3 in
        3-D, 1 otherwise); 1 where the rule does not mix them."""
    @property
    def steering(self) -> bool:
        """Whether successors carry steering margins (the option, or its default: on for a
        control that sets the state's velocity, with the plain nearest rule)."""
    @property
    def seed(self) -> int:
        """The seed of every random choice (sampler shift or draws), as given."""
    @property
    def disturbance_bound(self) -> float:
        """The disturbance bound ``r`` (for a :class:`DisturbanceBoxes` set, its ``sup_norm``)."""
    @property
    def state_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The state box, ``(lower, upper)``, each of shape ``(state_dim,)``: the workspace for the
        positions, then ``[-pi, pi)`` for a unicycle's heading (periodic: never left) or
        ``[-max_speed, max_speed]`` for a double integrator's velocities. A state outside it is
        not free. New arrays on every access.
        """
    @property
    def state_dim(self) -> int:
        """Dimension of the state."""
    @property
    def control_dim(self) -> int:
        """Dimension of a control."""
    @property
    def world(self) -> World:
        """The world (a new, equal object)."""
    @property
    def goal(self) -> Box | Ball | Polygon | Polyhedron:
        """The goal region (a new, equal shape object)."""
    @property
    def dynamics(self) -> _Dynamics:
        """The dynamics (a new, equal object)."""
    @property
    def report(self) -> SolveReport:
        """A report of the planner as it is, without solving.

        Its ``status`` is the one the last :meth:`solve` returned (``"time_limit"`` before any
        solve). During a solve, the report of its latest piece of work (about 50 ms old at
        most), whose ``samples`` are those of the last completed epoch, which queries read."""
    def derive(
        self,
        *,
        disturbance_bound: float | None = None,
        disturbance: DisturbanceBoxes | None = None,
    ) -> Planner:
        """A planner for the same problem and samples against another disturbance set.

        Same world, dynamics, goal, options and seed; the new planner takes over every
        sample drawn so far (no re-sampling, no repeated collision checks), so the two
        games are solved on the same states (during a solve, the samples of the last
        completed epoch). With a nested set (a smaller ball, or boxes
        inside this planner's set) its time to goal is at most this one's at every shared
        sample once both are solved at the same size. The new planner starts unsolved.

        Parameters
        ----------
        disturbance_bound : float, optional
            A ball ``|d| <= disturbance_bound``.
        disturbance : DisturbanceBoxes, optional
            A state-dependent set. Give exactly one of the two.

        Returns
        -------
        Planner

        Raises
        ------
        InvalidParameterError
            Neither or both given, or an invalid bound.
        InvalidProblemError
            A bound at least the control authority.
        """
    def rollout(
        self,
        start: ArrayLike,
        disturbance: _Disturbance = None,
        *,
        dt_secs: float | None = None,
        control_period_secs: float | None = None,
        sensor_period_secs: float | None = None,
        max_time_secs: float | None = None,
        allow_uncertified: bool = False,
    ) -> Rollout:
        """Drive the robust feedback from ``start`` in closed loop.

        The dynamics ``g(x, u) + E d_true(x)`` are integrated with RK4 at ``dt_secs``;
        :meth:`control` is evaluated every ``control_period_secs`` and held in between,
        except where it certifies no input (``time_to_goal`` is ``inf`` at the state,
        which can happen between certified states: a finite value certifies its input for
        a whole step ``h`` from where it was chosen); there the last certified input is
        held until its step has elapsed. The state is recorded every
        ``sensor_period_secs``. Every RK4 step is checked
        for collision (exact swept test) and for leaving the state box; the run stops at
        goal entry, collision, exit or ``max_time_secs``.

        Parameters
        ----------
        start : array_like, shape (state_dim,)
            A free start state.
        disturbance : UniformField, VortexField, GridField, Adversary, "adversarial" or None
            The true disturbance. An :class:`Adversary` is a member of the suite of
            :func:`adversaries`. ``"adversarial"`` pushes with the set's full extent
            (norm :attr:`disturbance_bound` for a ball) against the steepest descent of
            the planner's own time to goal (``E^T grad T``, central differences),
            re-aimed every control period. ``None``: no disturbance.
        dt_secs : float, optional
            RK4 step; default a tenth of the control period.
        control_period_secs : float, optional
            How long a control is held; default ``step_secs / 2``.
        sensor_period_secs : float, optional
            Recording period; default the control period. Rounded to a divisor of the
            control period when finer, to a multiple when coarser, so that no recorded
            interval straddles a control update (what :func:`residuals` needs).
        max_time_secs : float, optional
            Time-out; default 20 s.
        allow_uncertified : bool, default False
            Fly a start the planner does not certify (``time_to_goal(start)`` is ``inf``)
            instead of raising; the result's :attr:`Rollout.certified` is then ``False``.

        Returns
        -------
        Rollout
            With :attr:`Rollout.certified` and :attr:`Rollout.certified_time` of the start.

        Raises
        ------
        NotFittedError
            No epoch has completed yet.
        InvalidProblemError
            ``start`` is in collision or outside the state box.
        UncertifiedStartError
            The planner does not certify ``start`` and ``allow_uncertified`` is false.
        DimensionError
            ``start`` has the wrong length, or the field the wrong dimension.
        InvalidParameterError
            Non-finite values, non-positive periods, or an unknown ``disturbance``.
        """
    def __reduce__(self) -> tuple[Callable[[bytes], Planner], tuple[bytes]]:
        """Pickle support: ``(_planner_from_bytes, (saved bytes,))``."""

# ---------------------------------------------------------------------------------------
# Disturbance fields and rollouts
# ---------------------------------------------------------------------------------------

@final
class UniformField:
    """A constant disturbance ``d(x) = value``, for simulation.

    Parameters
    ----------
    value : array_like, shape (p,)
        The disturbance, ``p`` the dynamics' ``disturbance_dim``.

    Raises
    ------
    DimensionError
        ``value`` is not one-dimensional.
    InvalidParameterError
        A value is not a finite number.

    Examples
    --------
    >>> import safeplan as sp
    >>> sp.UniformField([0.1, 0.0])([[0.5, 0.5]])
    array([[0.1, 0. ]])
    """

    def __new__(cls, value: ArrayLike) -> Self: ...
    def __call__(self, points: ArrayLike) -> NDArray[np.float64]:
        """The disturbance at each position.

        Parameters
        ----------
        points : array_like, shape (m, k)
            Positions, one per row, ``k >= 2``; the first two coordinates are used.

        Returns
        -------
        numpy.ndarray of float64, shape (m, dim)
            ``d`` at each position.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, k)`` with ``k >= 2``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    @property
    def sup_norm(self) -> float:
        """``sup |d|`` over the plane.

        Exact for :class:`UniformField` and :class:`VortexField` (the strength); for
        :class:`GridField` the largest norm at the grid nodes, which bounds the bilinear
        interpolant.
        """
    @property
    def dim(self) -> int:
        """Dimension ``p`` of the disturbance (2 for :class:`VortexField`)."""
    def __reduce__(self) -> tuple[Callable[[bytes], _Field], tuple[bytes]]:
        """Pickle support: ``(_field_from_bytes, (saved bytes,))``."""

@final
class VortexField:
    """A counter-clockwise vortex ``d(x) = strength R90 (x - c) / max(|x - c|, core_radius)``.

    ``|d| <= strength`` everywhere; inside ``core_radius`` the speed falls off linearly to
    zero at the centre.

    Parameters
    ----------
    center : array_like, shape (2,)
    strength : float
        Peak speed, ``>= 0``.
    core_radius : float, default 0.1
        ``> 0``.

    Raises
    ------
    InvalidParameterError
        Non-finite values, a negative strength or a non-positive core radius.
    """

    def __new__(cls, center: ArrayLike, strength: float, core_radius: float = 0.1) -> Self: ...
    def __call__(self, points: ArrayLike) -> NDArray[np.float64]:
        """The disturbance at each position.

        Parameters
        ----------
        points : array_like, shape (m, k)
            Positions, one per row, ``k >= 2``; the first two coordinates are used.

        Returns
        -------
        numpy.ndarray of float64, shape (m, dim)
            ``d`` at each position.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, k)`` with ``k >= 2``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    @property
    def sup_norm(self) -> float:
        """``sup |d|`` over the plane.

        Exact for :class:`UniformField` and :class:`VortexField` (the strength); for
        :class:`GridField` the largest norm at the grid nodes, which bounds the bilinear
        interpolant.
        """
    @property
    def dim(self) -> int:
        """Dimension ``p`` of the disturbance (2 for :class:`VortexField`)."""
    def __reduce__(self) -> tuple[Callable[[bytes], _Field], tuple[bytes]]:
        """Pickle support: ``(_field_from_bytes, (saved bytes,))``."""

@final
class GridField:
    """Disturbance values on a regular grid over ``[lower, upper]``.

    Bilinear inside the grid, clamped to the nearest edge value outside it.

    Parameters
    ----------
    lower, upper : array_like, shape (2,)
        Corners of the grid.
    values : array_like, shape (nx, ny, p)
        ``values[i, j]`` is the disturbance at ``lower + (i, j) * (upper - lower) /
        (nx - 1, ny - 1)``; ``nx, ny >= 2``.

    Raises
    ------
    DimensionError
        ``values`` is not 3-D or has fewer than two points along an axis.
    InvalidParameterError
        Non-finite values or ``lower >= upper`` on an axis.
    """

    def __new__(cls, lower: ArrayLike, upper: ArrayLike, values: ArrayLike) -> Self: ...
    def __call__(self, points: ArrayLike) -> NDArray[np.float64]:
        """The disturbance at each position.

        Parameters
        ----------
        points : array_like, shape (m, k)
            Positions, one per row, ``k >= 2``; the first two coordinates are used.

        Returns
        -------
        numpy.ndarray of float64, shape (m, dim)
            ``d`` at each position.

        Raises
        ------
        DimensionError
            ``points`` is not of shape ``(m, k)`` with ``k >= 2``.
        InvalidParameterError
            ``points`` holds a value that is not a finite number.
        """
    @property
    def sup_norm(self) -> float:
        """``sup |d|`` over the plane.

        Exact for :class:`UniformField` and :class:`VortexField` (the strength); for
        :class:`GridField` the largest norm at the grid nodes, which bounds the bilinear
        interpolant.
        """
    @property
    def dim(self) -> int:
        """Dimension ``p`` of the disturbance (2 for :class:`VortexField`)."""
    def __reduce__(self) -> tuple[Callable[[bytes], _Field], tuple[bytes]]:
        """Pickle support: ``(_field_from_bytes, (saved bytes,))``."""

@final
class DisturbanceBoxes:
    """A state-dependent disturbance set ``D(x) = [low(x), high(x)] ∩ {|d| <= R}``.

    Boxes are given at the nodes of a regular grid over ``[lower, upper]`` (the position
    coordinates), interpolated multilinearly in between and clamped outside the grid, and,
    with ``prior_bound=R``, intersected with the prior ball at every position: the set is
    then never looser than the prior, and the planner's robust max runs over the vertices of
    the intersection (in the plane, the box clipped by the polygon that stands for the ball
    in the prior's game), not over the box's corners. Pass it to :class:`Planner` as
    ``disturbance=``; :meth:`Estimator.disturbance_field` builds one from learned sets.

    Parameters
    ----------
    lower, upper : array_like, shape (k,)
        Corners of the grid, ``k`` the world's dimension.
    low, high : array_like, shape (n_1, ..., n_k, p)
        The box at each grid node, ``low <= high``; ``n_i >= 2``; ``p`` the dynamics'
        ``disturbance_dim``.
    prior_bound : float, optional
        The prior ``R``: intersect every box with ``|d| <= R``.

    Raises
    ------
    DimensionError
        Shapes that do not match or fewer than two nodes along an axis.
    InvalidParameterError
        Non-finite values, ``low > high``, ``lower >= upper`` on an axis, a negative
        ``prior_bound``, or a node box that misses the prior ball.
    """

    def __new__(
        cls,
        lower: ArrayLike,
        upper: ArrayLike,
        low: ArrayLike,
        high: ArrayLike,
        prior_bound: float | None = None,
    ) -> Self: ...
    def bounds(self, position: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The box ``(low, high)`` at one position.

        Multilinear interpolation of the node boxes, clamped outside the grid.

        Parameters
        ----------
        position : array_like, shape (k,)
            A position, ``k`` the grid's dimension.

        Returns
        -------
        low, high : numpy.ndarray of float64, shape (p,)

        Raises
        ------
        DimensionError
            ``position`` does not have ``k`` coordinates.
        InvalidParameterError
            ``position`` holds a value that is not a finite number.
        """
    def contains(self, position: ArrayLike, d: ArrayLike) -> bool:
        """Whether ``d`` lies in the set at ``position`` (box and ball, relative slack 1e-9).

        Parameters
        ----------
        position : array_like, shape (k,)
            A position, ``k`` the grid's dimension.
        d : array_like, shape (p,)
            A disturbance.

        Returns
        -------
        bool

        Raises
        ------
        DimensionError
            ``position`` or ``d`` of the wrong length.
        InvalidParameterError
            A value that is not a finite number.
        """
    @property
    def sup_norm(self) -> float:
        """``sup_x max_{d in D(x)} |d|``: the largest corner norm over the grid nodes, at most
        :attr:`prior_bound`.
        """
    @property
    def prior_bound(self) -> float | None:
        """The prior ``R`` the boxes are intersected with (``None``: the boxes alone)."""
    @property
    def shape(self) -> list[int]:
        """Grid nodes per axis."""
    @property
    def dim(self) -> int:
        """Dimension ``p`` of the disturbance."""
    def __reduce__(self) -> tuple[type[DisturbanceBoxes], tuple[Any, ...]]:
        """Pickle support: ``(DisturbanceBoxes, (lower, upper, low, high, prior_bound))``."""

@final
class Lssvm:
    """The native LS-SVM fit behind :class:`safeplan.Estimator` (use that instead).

    All arrays are 2-D: points ``(m, p)`` in, values ``(m, q)`` out. The work runs with
    the GIL released and answers Ctrl-C between chunks of 2048 points; ``fit`` runs on a
    worker thread and answers Ctrl-C within about 50 ms, the worker stopping at its next
    check (within one eigendecomposition) and its result dropped.
    """

    @staticmethod
    def fit(
        x: ArrayLike,
        y: ArrayLike,
        *,
        regularization: float | None = None,
        bandwidth: float | None = None,
        heteroscedastic: bool | None = None,
        share_hyperparameters: bool | None = None,
        interval_variance: str | None = None,
        pilot: str | None = None,
        regularization_range: tuple[float, float] | None = None,
        bandwidth_range: tuple[float, float] | None = None,
    ) -> Lssvm:
        """Fit; see :meth:`safeplan.Estimator.fit` for the parameters and errors."""
    @staticmethod
    def defaults() -> dict[str, Any]:
        """The defaults of the fit's options, by the name :class:`safeplan.Estimator` gives them.

        Returns
        -------
        dict
            ``heteroscedastic``, ``share_hyperparameters``, ``interval_variance``, ``pilot``,
            ``regularization_range`` and ``bandwidth_range`` (``None``: from the data).
        """
    def predict(self, x: ArrayLike) -> NDArray[np.float64]:
        """``d̂(x)``, shape ``(m, q)``."""
    def bias_correction(self, x: ArrayLike) -> NDArray[np.float64]:
        """The estimated smoothing bias, shape ``(m, q)``."""
    def noise_variance(self, x: ArrayLike) -> NDArray[np.float64]:
        """The noise variance ``σ̂²(x)``, shape ``(m, q)``."""
    def standard_error(self, x: ArrayLike) -> NDArray[np.float64]:
        """The standard error of the interval centre, shape ``(m, q)``."""
    def nearest_data_distance(self, x: ArrayLike) -> NDArray[np.float64]:
        """Distance to the nearest training input, shape ``(m, 1)``."""
    def confidence_interval(
        self, x: ArrayLike, alpha: float, simultaneous: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bias-corrected confidence band ``(lower, upper)``, each ``(m, q)``."""
    def prediction_interval(
        self, x: ArrayLike, alpha: float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Prediction band ``(lower, upper)``, each ``(m, q)``."""
    def smoother_rows(self, x: ArrayLike, output: int) -> NDArray[np.float64]:
        """Smoother rows ``l(x)`` of one output, shape ``(m, n)``."""
    def set_calibration(
        self,
        *,
        alpha: float,
        coverage_radius: float | None = None,
        lipschitz: list[float] | None = None,
        calibrate: bool = True,
        min_samples: int = 30,
    ) -> dict[str, Any]:
        """The learned-set rule's calibration (see :meth:`safeplan.Estimator.set_calibration`)."""
    def learned_sets(
        self,
        x: ArrayLike,
        prior_bound: float,
        *,
        alpha: float,
        coverage_radius: float | None = None,
        lipschitz: list[float] | None = None,
        calibrate: bool = True,
        min_samples: int = 30,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], list[bool], dict[str, Any]]:
        """Learned sets at points: ``(low, high, covered, calibration)`` (see
        :meth:`safeplan.Estimator.disturbance_boxes`).
        """
    def learned_field(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        shape: list[int],
        prior_bound: float,
        *,
        alpha: float,
        coverage_radius: float | None = None,
        lipschitz: list[float] | None = None,
        calibrate: bool = True,
        min_samples: int = 30,
    ) -> tuple[DisturbanceBoxes, list[bool], dict[str, Any]]:
        """The learned set on a grid: ``(boxes, covered, calibration)`` (see
        :meth:`safeplan.Estimator.disturbance_field`).
        """
    def loo_residuals(self) -> NDArray[np.float64]:
        """Closed-form leave-one-out residuals, shape ``(n, q)``."""
    def fitted_values(self) -> NDArray[np.float64]:
        """The fit at the training inputs, shape ``(n, q)``."""
    def dual_coef(self) -> NDArray[np.float64]:
        """Support values ``α``, shape ``(n, q)``."""
    def intercept(self) -> list[float]:
        """Intercept ``b`` of each output."""
    def regularization(self) -> list[float]:
        """``γ`` of each output."""
    def bandwidth(self) -> list[float]:
        """``σ`` of each output."""
    def hyperparameters(self) -> list[dict[str, Any]]:
        """Per output: ``main``, ``pilot``, ``variance`` (``(γ, σ)`` or None), ``loo_score``."""
    def training_inputs(self) -> NDArray[np.float64]:
        """Training inputs, shape ``(n, p)``."""
    @property
    def shape(self) -> tuple[int, int, int]:
        """The fit's dimensions ``(n, p, q)``: samples, inputs, outputs."""
    def __reduce__(self) -> tuple[Callable[[bytes], Lssvm], tuple[bytes]]:
        """Pickle support: ``(_lssvm_from_bytes, (saved bytes,))``."""

@final
class HoldRule:
    """The rule of a closed loop applied more often than its game's step.

    A finite time to goal at the state where an input was chosen certifies that input for a
    whole step ``h`` against every disturbance of the set; the states in between need not be
    certified themselves, or only for more time than the held input has left. The rule: apply
    the feedback's input where its time to goal is within the held input's budget (its own time
    less the time since it was chosen) or the held input's step has elapsed, and remember it;
    else hold the last certified input until its step has elapsed. So the guaranteed time never
    rises along a run. A budget is a time of the game that certified the input: values of
    another game (``game``) drop the held input. It is the rule :meth:`Planner.rollout` and
    :func:`safeplan.monte_carlo` apply, for controllers driven from Python
    (:meth:`safeplan.AnytimeController.drive` uses it).

    Examples
    --------
    >>> import safeplan as sp
    >>> rule = sp.HoldRule()
    >>> rule.apply(0.0, 1.2, [1.0, 0.0], 0.3)
    array([1., 0.])
    >>> rule.apply(0.1, float("inf"), [0.0, 1.0], 0.3)
    array([1., 0.])
    >>> rule.apply(0.2, 1.1, [0.0, 1.0], 0.3)
    array([1., 0.])
    >>> rule.apply(0.2, 0.9, [0.0, 1.0], 0.3)
    array([0., 1.])"""

    def __init__(self) -> None: ...
    def apply(
        self, t: float, value: float, control: ArrayLike, step_secs: float, game: int = 0
    ) -> NDArray[np.float64]:
        """The input to apply at time ``t``.

        Parameters
        ----------
        t : float
            The time, s.
        value : float
            The guaranteed time to goal of ``control`` at the state (``inf`` where no input is
            certified there).
        control : array_like, shape (control_dim,)
            The feedback's input at the state.
        step_secs : float
            The step ``h`` of the game that certified the inputs.
        game : int, default 0
            Which game ``value`` and ``control`` come from, for a controller that switches
            games: an input held for another game is dropped.

        Returns
        -------
        numpy.ndarray of float64, shape (control_dim,)
            ``control`` where ``value`` is finite and at most the held input's budget, or the held
            input's step has elapsed, or it was held for another game (then remembered); else the
            held input while its step has not elapsed; else ``control``.

        Raises
        ------
        DimensionError
            ``control`` is not a vector.
        InvalidParameterError
            ``control`` holds a non-finite value."""
    def reset(self) -> None:
        """Forget the held input (before a new run)."""

@final
class Rollout:
    """One closed-loop run, from :meth:`Planner.rollout`."""

    @property
    def times(self) -> NDArray[np.float64]:
        """Times of the recorded states, shape ``(k,)``; the last is the end of the run."""
    @property
    def states(self) -> NDArray[np.float64]:
        """Recorded states, shape ``(k, state_dim)``."""
    @property
    def controls(self) -> NDArray[np.float64]:
        """The control held from each recorded state on, shape ``(k, control_dim)``."""
    @property
    def reached(self) -> bool:
        """Whether the goal was reached."""
    @property
    def collided(self) -> bool:
        """Whether the robot touched an obstacle."""
    @property
    def exited(self) -> bool:
        """Whether the state left the state box (workspace or speed bounds)."""
    @property
    def time_to_goal(self) -> float:
        """Time of goal entry in seconds; ``inf`` if not reached."""
    @property
    def min_clearance(self) -> float:
        """Least clearance to the obstacles along the run (every RK4 step)."""
    @property
    def certified(self) -> bool:
        """Whether the planner certified the start (a finite ``time_to_goal`` there).

        ``False`` only for runs flown with ``allow_uncertified=True``, or of a controller
        other than the planner's feedback from an uncertified start.
        """
    @property
    def certified_time(self) -> float:
        """The planner's ``time_to_goal`` at the start in seconds; ``inf`` if it certifies none.

        For a run of :meth:`AnytimeController.drive`, the time it guaranteed under
        :attr:`guarantee`. A reached run with ``time_to_goal`` above it is a failed claim.
        """
    @property
    def guarantee(self) -> Literal["prior", "confidence"] | None:
        """The guarantee the run flew under: ``"prior"`` or ``"confidence"`` for runs of
        :meth:`AnytimeController.drive`, ``None`` for runs of a planner's own feedback
        (whose certificate is the planner's)."""
    def _flown_under(self, guarantee: str, guaranteed_time: float) -> Rollout:
        """A copy recording the guarantee it flew under and the time that guarantee claimed
        (what :meth:`AnytimeController.drive` returns).

        Parameters
        ----------
        guarantee : {"prior", "confidence"}
        guaranteed_time : float
            Seconds (``inf`` for an uncertified start).

        Returns
        -------
        Rollout
            With :attr:`certified` ``guaranteed_time < inf``.

        Raises
        ------
        InvalidParameterError
            An unknown guarantee, or a time that is NaN or negative."""
    def __reduce__(self) -> tuple[Callable[[bytes], Rollout], tuple[bytes]]:
        """Pickle support: ``(_rollout_from_bytes, (saved bytes,))``."""

@final
class SafetyFilter:
    """The least-restrictive safety filter over a prior game (Fisac et al. 2018).

    A proposed input (a learned game's, a learning agent's) is applied only where, for every
    extreme point of the prior's disturbance polytope (and, for a planar ball, the midpoints
    of its sides), the motion under the input held for one control period stays free and
    inside the state box over its whole swept hull, and ends in the goal or at a state the
    prior certifies (a finite :meth:`Planner.time_to_goal`). Otherwise the prior's own
    feedback is applied, with the held-input rule of :meth:`Planner.rollout`
    (:class:`HoldRule`). So the state stays where the prior's certificate holds at every
    control period, as far as the prior's own feedback does: safety rests on the prior's
    bound ``|d| ≤ R`` alone, whatever the proposals.

    After :meth:`reset` with a start, a proposal is also refused unless every end state's
    prior time to goal fits in what is left of the prior's guaranteed time at the start
    (``t + period + T(x') ≤ T(start)``): the run's guaranteed time is then the prior's.

    Parameters
    ----------
    planner : Planner
        The prior game (solved); the filter reads its last completed solution at each call.
    control_period_secs : float, optional
        How long each filtered input is held (default half the planner's step).

    Raises
    ------
    NotFittedError
        The planner has no solution yet.
    InvalidParameterError
        A period that is not finite and positive.

    Examples
    --------
    >>> import safeplan as sp
    >>> world = sp.World(lower=[0, 0], upper=[1, 1],
    ...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    >>> prior = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
    ...                    sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3)
    >>> _ = prior.solve(max_samples=2000)
    >>> f = sp.SafetyFilter(prior)
    >>> u, intervened = f.filter([0.37, 0.3], [1.0, 0.0])   # into the wall: replaced
    >>> bool(intervened)
    True"""

    def __new__(cls, planner: Planner, *, control_period_secs: float | None = None) -> Self: ...
    def filter(
        self, state: ArrayLike, proposed_input: ArrayLike, t: float | None = None
    ) -> tuple[NDArray[np.float64], bool]:
        """The input to apply, and whether the filter replaced the proposal.

        Parameters
        ----------
        state : array_like, shape (state_dim,)
        proposed_input : array_like, shape (control_dim,)
            Clipped to the control set first (as an actuator saturates).
        t : float, optional
            The time, seconds (default: the last call's plus the period; 0 at the first).
            Times must not decrease.

        Returns
        -------
        input : numpy.ndarray of float64, shape (control_dim,)
            The (clipped) proposal where it is admissible, else the prior's held feedback.
        intervened : bool
            Whether ``input`` differs from the clipped proposal.

        Raises
        ------
        DimensionError
            Wrong lengths.
        InvalidParameterError
            Non-finite values, or ``t`` before the last call's."""
    def admissible(self, state: ArrayLike, input: ArrayLike, t: float = 0.0) -> bool:
        """Whether ``input`` would be applied at ``state`` and time ``t`` (no change to the filter).

        Parameters
        ----------
        state : array_like, shape (state_dim,)
        input : array_like, shape (control_dim,)
        t : float, default 0.0
            The time, for the budget set by :meth:`reset`.

        Returns
        -------
        bool

        Raises
        ------
        DimensionError, InvalidParameterError
            As :meth:`filter`."""
    def reset(self, start: ArrayLike | None = None) -> float:
        """Starts a run: forgets the held input, the time and the counters; with a ``start``,
        sets the time budget to the prior's guaranteed time there.

        Parameters
        ----------
        start : array_like, shape (state_dim,), optional

        Returns
        -------
        float
            The budget: the prior's time to goal at ``start`` (``inf`` without a start, or
            where the prior certifies none: then only safety is filtered for).

        Raises
        ------
        DimensionError, InvalidParameterError
            A start of the wrong length or not finite."""
    @property
    def planner(self) -> Planner:
        """The prior game."""
    @property
    def control_period_secs(self) -> float:
        """How long each filtered input is held, seconds."""
    @property
    def guaranteed_time(self) -> float:
        """The time budget set by :meth:`reset` (``inf`` without one), seconds."""
    @property
    def calls(self) -> int:
        """Calls of :meth:`filter` since the last :meth:`reset`."""
    @property
    def interventions(self) -> int:
        """Calls since the last :meth:`reset` at which the proposal was replaced."""

@final
class GameSet:
    """The disturbance set of a game, queryable (read-only).

    A ball ``|d| ≤ r`` (the prior's, or the paper's learned ball) or learned sets (a box per
    position intersected with the prior ball, :class:`DisturbanceBoxes`)."""

    @property
    def kind(self) -> Literal["ball", "boxes"]:
        """``"ball"`` or ``"boxes"``."""
    @property
    def bound(self) -> float:
        """``sup_x max_{d ∈ D(x)} |d|``: a ball's radius; for learned sets at most the
        prior ``R``."""
    @property
    def dim(self) -> int:
        """Dimension ``p`` of the disturbance."""
    def bounds(self, positions: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The smallest box holding the set at each position.

        Parameters
        ----------
        positions : array_like, shape (m, position_dim) or (position_dim,)

        Returns
        -------
        lo, hi : numpy.ndarray of float64, shape (m, p) or (p,)
            ``[-r, r]`` per component for a ball; the learned box clipped to ``[-R, R]`` for
            learned sets (the set itself is that box intersected with the ball ``|d| ≤ R``).

        Raises
        ------
        DimensionError, InvalidParameterError
            Positions of the wrong shape or not finite."""
    def contains(self, positions: ArrayLike, d: ArrayLike) -> Any:
        """Whether each disturbance lies in the set at its position (relative slack 1e-9).

        Parameters
        ----------
        positions : array_like, shape (m, position_dim) or (position_dim,)
        d : array_like, shape (m, p) or (p,)
            One disturbance per position, or one for all.

        Returns
        -------
        numpy.ndarray of bool, shape (m,), or bool for one position

        Raises
        ------
        DimensionError
            Shapes that do not match.
        InvalidParameterError
            Values that are not finite."""

@final
class Bank:
    """The bank of games of :class:`~safeplan.AnytimeController`, with the core's decisions:
    admissibility of observations, falsification, the switching rule, the fallback, the
    guarantees and the filtered closed loop. Used by the controller; not needed otherwise.

    Parameters
    ----------
    prior : Planner
        The prior game (a ball ``|d| ≤ R``), game 0.
    max_samples : int
        The sample budget at which a game has converged.
    violation_tolerance : float
        Slack on observations before a game counts as falsified.

    Raises
    ------
    InvalidParameterError
        A prior that is not a ball, a negative tolerance, ``max_samples`` of 0."""

    def __new__(cls, prior: Planner, *, max_samples: int, violation_tolerance: float) -> Self: ...
    def add(self, kind: str, planner: Planner) -> int:
        """Adds a game; returns its index.

        Parameters
        ----------
        kind : {"prior", "ball", "boxes"}
        planner : Planner
            Its planner (derived from a game of the bank); the game's set is the planner's.

        Returns
        -------
        int

        Raises
        ------
        InvalidParameterError
            An unknown kind, a set of another kind, or looser than the prior."""
    def solved(self, i: int, status: str, samples: int) -> None:
        """Records a solve of game ``i``: its status and completed samples.

        Raises
        ------
        InvalidParameterError
            An index out of range or an unknown status."""
    def retire(self, i: int) -> None:
        """Retires game ``i`` (a coarse plan superseded by a refined copy).

        Raises
        ------
        InvalidParameterError
            An index out of range."""
    def planner(self, i: int) -> Planner:
        """Game ``i``'s planner.

        Raises
        ------
        InvalidParameterError
            An index out of range."""
    def game_set(self, i: int) -> GameSet:
        """Game ``i``'s disturbance set.

        Raises
        ------
        InvalidParameterError
            An index out of range."""
    @property
    def games(self) -> list[dict[str, Any]]:
        """The games in insertion order, as dicts: ``kind``, ``bound``, ``samples``, ``status``
        (``"pending"`` before the first solve), ``converged``, ``falsified``, ``retired``,
        ``active``."""
    @property
    def active(self) -> int:
        """The index of the game in use."""
    def select(self, state: ArrayLike) -> list[dict[str, Any]]:
        """Applies the switching rule at ``state``; returns its events (a switch, or none).

        Raises
        ------
        DimensionError
            A state of the wrong length."""
    def activate(self, i: int) -> list[dict[str, Any]]:
        """Uses game ``i`` from now on; returns its events.

        Raises
        ------
        InvalidParameterError
            An index out of range or a game that is not usable."""
    def certifying(self, state: ArrayLike, guarantee: str) -> list[tuple[int, float]]:
        """The usable games certifying ``state`` under ``guarantee``: ``(index, time_to_goal)``.

        Raises
        ------
        DimensionError, InvalidParameterError, RuntimeError
            A bad state or guarantee."""
    def guaranteed_time(self, state: ArrayLike, guarantee: str) -> float:
        """The time the bank guarantees from ``state`` under ``guarantee``, seconds.

        Raises
        ------
        DimensionError, InvalidParameterError, RuntimeError
            A bad state or guarantee."""
    def observe(self, state: ArrayLike, position: ArrayLike, d: ArrayLike) -> list[dict[str, Any]]:
        """Checks an observed disturbance ``d`` at ``position`` (the robot at ``state``) against
        the bank; returns the events (falsified games, a fallback).

        Raises
        ------
        DimensionError, InvalidParameterError, RuntimeError
            Wrong lengths; values not finite."""
    def start_run(
        self, start: ArrayLike, guarantee: str, control_period_secs: float | None = None
    ) -> float:
        """Starts a closed-loop run from ``start`` under ``guarantee``; returns the time guaranteed.

        Raises
        ------
        UncertifiedStartError
            No usable game certifies ``start`` under ``guarantee``.
        DimensionError, InvalidParameterError, RuntimeError
            As :meth:`certifying`; a bad period."""
    def run_control(self, t: float, state: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        """The input of the run at time ``t`` and ``state``, and whether the filter intervened.

        Raises
        ------
        NotFittedError
            No run started.
        DimensionError, RuntimeError
            A state of the wrong length."""
    def run_events(self) -> list[dict[str, Any]]:
        """The run's events since the last call (switches and the fallbacks of observations)."""
    @property
    def run_interventions(self) -> int:
        """The run's control periods at which the filter replaced the game's input."""
    @property
    def run_basis(self) -> int | None:
        """The prior game the run's filter rests on (``None`` under ``"confidence"`` or
        before a run)."""
    def __reduce__(self) -> tuple[Any, tuple[bytes, list[Planner]]]:
        """Pickle support: ``(_bank_from_bytes, (saved bytes, planners))``. The games' sets are
        their planners'; a run in progress (``start_run``) is not kept."""

@final
class Adversary:
    """One admissible disturbance of a planner's disturbance set, from :func:`adversaries`.

    Every value it takes lies in the set it was built for: ``|d| <= scale * r`` for a ball
    ``|d| <= r``; inside the box ``D(x)`` at the position (shrunk by ``scale`` about its
    centre) for a :class:`DisturbanceBoxes` set. Pass it as the disturbance of
    :meth:`Planner.rollout`, :func:`safeplan.simulate` or :func:`safeplan.monte_carlo`. It
    pickles; the gradient member pickles its planner along.

    Kinds (:attr:`kind`):

    * ``"constant"``: one extreme direction everywhere (a ball's circumscribed-polygon vertex
      or edge-midpoint direction, ``vertex-j`` / ``edge-j``; in other dimensions cube corners
      and axes; a box's vertex ``j``, bit ``i`` of ``j`` picking the upper bound of
      component ``i``).
    * ``"obstacle_seeking"``: full extent toward the nearest point of the obstacles or of the
      workspace boundary.
    * ``"bang_bang"``: switching between two extreme directions (opposite, or perpendicular)
      every period.
    * ``"random"``: a fresh seeded value every period, uniform in the set or on its boundary.
    * ``"gradient"``: full extent along ``E^T grad T`` of the planner's own time to goal,
      re-aimed every control period (the ``"adversarial"`` disturbance, at ``scale``); in a
      rollout it follows the planner being flown.
    """

    @property
    def name(self) -> str:
        """The member's name, unique within a suite (``"vertex-0"``, ``"gradient"``, ...)."""
    @property
    def kind(self) -> Literal["constant", "obstacle_seeking", "bang_bang", "random", "gradient"]:
        """The kind: ``"constant"``, ``"obstacle_seeking"``, ``"bang_bang"``, ``"random"`` or
        ``"gradient"``.
        """
    @property
    def scale(self) -> float:
        """Fraction of the set's extent used, in ``(0, 1]``."""
    @property
    def dim(self) -> int:
        """Dimension ``p`` of the disturbance."""
    def __call__(self, t: float, positions: ArrayLike) -> NDArray[np.float64]:
        """Call self as a function."""
    def __reduce__(
        self,
    ) -> tuple[Callable[[bytes, Planner | None], Adversary], tuple[bytes, Planner | None]]:
        """Pickle support: ``(_adversary_from_bytes, (saved bytes, planner or None))``."""

def adversaries(
    planner: Planner,
    *,
    scale: float = 0.99,
    period_secs: float | None = None,
    seeds: Sequence[int] = (0, 1, 2),
) -> list[Adversary]:
    """The adversary suite against a planner's disturbance set.

    Every member is admissible for the planner's set (see :class:`Adversary`); together they
    are what a certificate (a finite :meth:`Planner.time_to_goal`) is judged against: from a
    certified start the feedback must reach the goal without collision under each of them.
    The list is deterministic, in this order with unique names: the constant extreme
    directions (``vertex-j`` and ``edge-j`` for a ball in the plane, ``corner-j`` and
    ``axis-j`` in other dimensions, ``vertex-j`` of a box set), ``obstacle-seeking`` (only when
    the disturbance has the position's dimension), ``bang-bang`` (opposite directions) and
    ``bang-bang-perpendicular``, ``random-s`` and ``random-boundary-s`` for each seed ``s``,
    and ``gradient``.

    Parameters
    ----------
    planner : Planner
        A solved planner.
    scale : float, default 0.99, keyword-only
        Fraction of the set's extent used, in ``(0, 1]``.
    period_secs : float, optional, keyword-only
        Period of the switching and random members; default the planner's step ``h`` for
        bang-bang and ``h / 2`` for the random members.
    seeds : sequence of int, default (0, 1, 2), keyword-only
        Seeds of the random members, distinct.

    Returns
    -------
    list of Adversary

    Raises
    ------
    NotFittedError
        The planner has not been solved.
    InvalidParameterError
        ``scale`` outside ``(0, 1]``, a non-positive period, or repeated seeds.

    Examples
    --------
    >>> import safeplan as sp
    >>> suite = sp.adversaries(planner)  # doctest: +SKIP
    >>> [a.name for a in suite][:2]  # doctest: +SKIP
    ['vertex-0', 'vertex-1']
    """

def simulate(
    planner: Planner,
    start: ArrayLike,
    disturbance: Any = None,
    *,
    controller: Callable[[float, NDArray[np.float64]], ArrayLike] | None = None,
    dt_secs: float | None = None,
    control_period_secs: float | None = None,
    sensor_period_secs: float | None = None,
    max_time_secs: float | None = None,
    allow_uncertified: bool = False,
) -> Rollout:
    """One closed-loop run in ``planner``'s problem (the engine of :func:`safeplan.simulate`).

    ``controller(t, state)`` replaces the planner's feedback when given. Native runs
    release the GIL; Python callbacks hold it, and the first exception one raises ends the
    run at once and propagates (no later callback is made).

    Parameters
    ----------
    planner : Planner
        Its problem (world, dynamics, goal), and its feedback unless ``controller`` is
        given. Solved, except for a ``controller`` at a given ``control_period_secs`` (the
        default period is half the planner's step; the run is then uncertified).
    start : array_like, shape (state_dim,)
        A free start state.
    disturbance : None, str, Adversary, UniformField, VortexField, GridField or callable
        The true disturbance: ``None`` is zero; ``"adversarial"`` and the gradient
        :class:`Adversary` as in :meth:`Planner.rollout`, aimed at every control period
        against ``planner``'s value whoever chooses the inputs; a callable
        ``d(t, position)`` returning ``(disturbance_dim,)`` values is the slow path.
    controller : callable, optional
        ``controller(t, state) -> control`` of shape ``(control_dim,)``, called once per
        control period; a control outside the dynamics' control set is clipped to it (the
        nearest point of a ball, each coordinate clamped into a box), as an actuator
        saturates, and the run records the clipped control. Without it the planner's
        feedback is driven with the held-input rule of :meth:`Planner.rollout`, whatever
        the disturbance.
    dt_secs, control_period_secs, sensor_period_secs : float, optional
        As in :meth:`Planner.rollout`.
    max_time_secs : float, default 20.0
        Time-out.
    allow_uncertified : bool, default False
        Drive the planner's feedback from a start it does not certify instead of raising
        (no effect with ``controller``, which is never refused).

    Returns
    -------
    Rollout
        With the start's :attr:`Rollout.certified` and :attr:`Rollout.certified_time`.

    Raises
    ------
    InvalidProblemError
        The start is in collision or outside the state box.
    UncertifiedStartError
        The planner's feedback is driven from a start it does not certify and
        ``allow_uncertified`` is false.
    InvalidParameterError
        Invalid periods or an unknown kind of disturbance or controller.
    DimensionError
        A start, control or disturbance of the wrong length.
    NotFittedError
        The planner has not been solved (a callable controller needs only its problem: the
        run is then uncertified).
    """

def rollouts(
    planner: Planner,
    starts: ArrayLike,
    disturbance: Any = None,
    *,
    dt_secs: float | None = None,
    control_period_secs: float | None = None,
    sensor_period_secs: float | None = None,
    max_time_secs: float | None = None,
    allow_uncertified: bool = False,
) -> list[Rollout]:
    """Runs of the planner's feedback from many starts, in parallel on all cores.

    The GIL is released and Ctrl-C answered between slices of about 0.05 s of work (at most
    32 starts each); the result is in the order of the starts and does not depend on the
    number of threads.

    Parameters
    ----------
    planner : Planner
        A solved planner.
    starts : array_like, shape (m, state_dim)
        Free start states, one per row.
    disturbance : None, "adversarial", Adversary, UniformField, VortexField or GridField
        The true disturbance, native only (see :meth:`Planner.rollout`).
    dt_secs, control_period_secs, sensor_period_secs : float, optional
        As in :meth:`Planner.rollout`.
    max_time_secs : float, default 20.0
        Time-out of each run.
    allow_uncertified : bool, default False
        Fly starts the planner does not certify instead of raising.

    Returns
    -------
    list of Rollout

    Raises
    ------
    InvalidProblemError
        A start is in collision or outside the state box.
    UncertifiedStartError
        A start is not certified and ``allow_uncertified`` is false; the message names the
        first such row. Every start is checked before any is flown.
    InvalidParameterError
        Invalid periods or a disturbance that is not native.
    DimensionError
        ``starts`` is not of shape ``(m, state_dim)``.
    NotFittedError
        The planner has not been solved.
    """

# ---------------------------------------------------------------------------------------
# Unpickling helpers (private)
# ---------------------------------------------------------------------------------------

def _dynamics_from_bytes(data: bytes) -> _Dynamics:
    """Rebuild a dynamics object from the bytes of its ``__reduce__`` (unpickling).

    Raises
    ------
    InvalidParameterError, DimensionError
        ``data`` is not a dynamics object saved by this version of safeplan, is damaged
        (its checksum does not match), or decodes to numbers its constructor refuses.
    """

def _rollout_from_bytes(data: bytes) -> Rollout:
    """Rebuild a :class:`Rollout` from the bytes of its ``__reduce__`` (unpickling).

    Raises
    ------
    InvalidParameterError
        ``data`` is not a rollout saved by this version of safeplan, is damaged (its
        checksum does not match), or decodes to arrays of inconsistent shapes or an unknown
        guarantee.
    """

def _solve_report_from_bytes(data: bytes) -> SolveReport:
    """Rebuild a :class:`SolveReport` from the bytes of its ``__reduce__`` (unpickling).

    Raises
    ------
    InvalidParameterError
        ``data`` is not a report saved by this version of safeplan, or is damaged (its
        checksum does not match).
    """

def _planner_from_bytes(data: bytes) -> Planner:
    """Rebuild a planner from the bytes of its ``__reduce__`` (unpickling).

    Raises
    ------
    InvalidParameterError
        ``data`` is not a planner saved by this version of safeplan, is damaged (its
        checksum does not match) or is inconsistent (a problem, samples, parameters or
        times that a solve cannot have produced).
    """

def _lssvm_from_bytes(bytes: bytes) -> Lssvm:
    """Rebuild an LS-SVM from the bytes of its ``__reduce__`` (unpickling). The bytes leave out
    the smoother matrices, which are refactored here from the training inputs (the two
    factorisations of a fit at fixed hyperparameters), with the GIL released.

    Raises
    ------
    InvalidParameterError
        ``bytes`` is not an estimator saved by this version of safeplan, is damaged (its
        checksum does not match) or is inconsistent (arrays, numbers or a fit that a fit
        cannot have produced).
    """

def _adversary_from_bytes(data: bytes, planner: Planner | None = None) -> Adversary:
    """Rebuild an adversary from the bytes of its ``__reduce__`` (unpickling).

    Raises
    ------
    InvalidParameterError
        ``data`` is not an adversary saved by this version of safeplan, or is damaged (its
        checksum does not match).
    """

def _bank_from_bytes(data: bytes, planners: list[Planner]) -> Bank:
    """Rebuild a bank from the bytes of its ``__reduce__`` and its games' planners (unpickling).

    Raises
    ------
    InvalidParameterError
        ``data`` is not a bank saved by this version of safeplan, is damaged (its checksum
        does not match), or describes a bank its planners cannot form (a set looser than the
        prior, not one planner per game, an active game that is falsified or unsolved).
    """

def _field_from_bytes(data: bytes) -> _Field:
    """Rebuild a field from the bytes of its ``__reduce__`` (unpickling).

    Raises
    ------
    InvalidParameterError, DimensionError
        ``data`` is not a field saved by this version of safeplan, is damaged (its checksum
        does not match), or decodes to numbers its constructor refuses.
    """
