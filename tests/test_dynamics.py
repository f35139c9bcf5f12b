"""Dynamics classes: dimensions, the rate against its closed form, E, bad input, pickling."""

import pickle

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented

RNG_SEED = 11


def linear():
    return sp.LinearDynamics(A=[[-0.5, 1.0], [-1.0, -0.2]], B=[[1.0, 0.0], [0.0, 2.0]],
                             offset=[0.9, 0.0], control_set=sp.Ball(center=[0, 0], radius=1.0))


def linear_with_e():
    return sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2), offset=[0.1, -0.1],
                             control_set=sp.Box(lower=[-1, -1], upper=[1, 1]),
                             E=[[1.0], [0.5]])


def closed_form_linear(A, B, offset, E):
    A, B, offset, E = map(np.asarray, (A, B, offset, E))
    return lambda x, u, d: x @ A.T + u @ B.T + offset + d @ E.T


def unicycle_rate(speed):
    def rate(x, u, d):
        return np.column_stack([speed * np.cos(x[:, 2]) + d[:, 0],
                                speed * np.sin(x[:, 2]) + d[:, 1], u[:, 0]])
    return rate


def double_integrator_rate(dim):
    return lambda x, u, d: np.hstack([x[:, dim:], u + d])


# (id, factory, state_dim, control_dim, disturbance_dim, E, closed-form rate)
CASES = [
    ("single-2d", lambda: sp.SingleIntegrator(dim=2, max_speed=1.0), 2, 2, 2,
     np.eye(2), lambda x, u, d: u + d),
    ("single-3d", lambda: sp.SingleIntegrator(dim=3, max_speed=2.0), 3, 3, 3,
     np.eye(3), lambda x, u, d: u + d),
    ("linear", linear, 2, 2, 2, np.eye(2),
     closed_form_linear([[-0.5, 1.0], [-1.0, -0.2]], [[1.0, 0.0], [0.0, 2.0]], [0.9, 0.0],
                        np.eye(2))),
    ("linear-E", linear_with_e, 2, 2, 1, np.array([[1.0], [0.5]]),
     closed_form_linear(np.zeros((2, 2)), np.eye(2), [0.1, -0.1], [[1.0], [0.5]])),
    ("unicycle", lambda: sp.Unicycle(speed=1.5, max_turn_rate=2.0), 3, 1, 2,
     np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), unicycle_rate(1.5)),
    ("double-2d", lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0), 4, 2, 2,
     np.vstack([np.zeros((2, 2)), np.eye(2)]), double_integrator_rate(2)),
    ("double-3d", lambda: sp.DoubleIntegrator(dim=3, max_accel=2.0, max_speed=0.5), 6, 3, 3,
     np.vstack([np.zeros((3, 3)), np.eye(3)]), double_integrator_rate(3)),
]
IDS = [c[0] for c in CASES]


def _random_arguments(dyn, m=200):
    rng = np.random.default_rng(RNG_SEED)
    x = rng.uniform(-1, 1, (m, dyn.state_dim)) * 3.0
    u = rng.uniform(-1, 1, (m, dyn.control_dim))
    d = rng.uniform(-0.5, 0.5, (m, dyn.disturbance_dim))
    return x, u, d


@pytest.mark.parametrize(("factory", "n", "m", "p", "e", "_rate"), [c[1:] for c in CASES], ids=IDS)
def test_dimensions_and_disturbance_matrix(factory, n, m, p, e, _rate):
    dyn = factory()
    assert (dyn.state_dim, dyn.control_dim, dyn.disturbance_dim) == (n, m, p)
    np.testing.assert_array_equal(dyn.disturbance_matrix, e)
    assert dyn.disturbance_matrix.shape == (n, p)


@pytest.mark.parametrize(("factory", "_n", "_m", "_p", "e", "rate"), [c[1:] for c in CASES],
                         ids=IDS)
def test_rate_matches_the_closed_form(factory, _n, _m, _p, e, rate):
    dyn = factory()
    x, u, d = _random_arguments(dyn)
    # Plain floating-point arithmetic on both sides: measured max difference 0 (8.9e-16 for
    # the linear system, a different summation order).
    np.testing.assert_allclose(dyn.rate(x, u, d), rate(x, u, d), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(dyn.rate(x, u), rate(x, u, np.zeros_like(d)), rtol=1e-13,
                               atol=1e-13)
    # The disturbance enters through E: rate(x, u, d) - rate(x, u, 0) = E d.
    np.testing.assert_allclose(dyn.rate(x, u, d) - dyn.rate(x, u), d @ e.T, atol=1e-12)


def test_double_integrator_disturbance_enters_the_acceleration_rows():
    dyn = sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0)
    out = dyn.rate([[0.0, 0.0, 0.5, 0.0]], [[0.0, 0.0]], [[0.1, 0.2]])
    np.testing.assert_array_equal(out, [[0.5, 0.0, 0.1, 0.2]])


def test_linear_control_set_round_trips():
    assert linear().control_set == sp.Ball(center=[0, 0], radius=1.0)
    assert linear_with_e().control_set == sp.Box(lower=[-1, -1], upper=[1, 1])


@pytest.mark.parametrize("factory", [c[1] for c in CASES], ids=IDS)
def test_pickle_round_trip(factory):
    dyn = factory()
    back = pickle.loads(pickle.dumps(dyn))
    assert type(back) is type(dyn)
    assert repr(back) == repr(dyn)
    x, u, d = _random_arguments(dyn)
    np.testing.assert_array_equal(back.rate(x, u, d), dyn.rate(x, u, d))
    np.testing.assert_array_equal(back.disturbance_matrix, dyn.disturbance_matrix)


def test_repr_names_the_parameters():
    single = "SingleIntegrator(dim=3, max_speed=2.0)"
    assert repr(sp.SingleIntegrator(dim=3, max_speed=2.0)) == single
    unicycle = "Unicycle(speed=1.0, max_turn_rate=2.0)"
    assert repr(sp.Unicycle(speed=1.0, max_turn_rate=2.0)) == unicycle
    assert "max_accel=1.0" in repr(sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0))


NAN, INF = float("nan"), float("inf")
BALL = sp.Ball(center=[0, 0], radius=1.0)

BAD_PARAMETERS = [
    ("single-negative-speed", lambda: sp.SingleIntegrator(dim=2, max_speed=-1.0),
     sp.InvalidParameterError, "max_speed: must be finite and positive, got -1"),
    ("single-zero-speed", lambda: sp.SingleIntegrator(dim=2, max_speed=0.0),
     sp.InvalidParameterError, "max_speed: must be finite and positive, got 0"),
    ("single-nan-speed", lambda: sp.SingleIntegrator(dim=2, max_speed=NAN),
     sp.InvalidParameterError, "got NaN"),
    ("single-dim-4", lambda: sp.SingleIntegrator(dim=4, max_speed=1.0),
     sp.InvalidParameterError, "dim: must be 2 or 3, got 4"),
    ("single-dim-1", lambda: sp.SingleIntegrator(dim=1, max_speed=1.0),
     sp.InvalidParameterError, "dim: must be 2 or 3, got 1"),
    ("unicycle-zero-speed", lambda: sp.Unicycle(speed=0.0, max_turn_rate=1.0),
     sp.InvalidParameterError, "speed: must be finite and positive, got 0"),
    ("unicycle-inf-turn", lambda: sp.Unicycle(speed=1.0, max_turn_rate=INF),
     sp.InvalidParameterError, "max_turn_rate: must be finite and positive, got inf"),
    ("double-negative-accel", lambda: sp.DoubleIntegrator(dim=2, max_accel=-1.0, max_speed=1.0),
     sp.InvalidParameterError, "max_accel: must be finite and positive, got -1"),
    ("double-zero-speed", lambda: sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.0),
     sp.InvalidParameterError, "max_speed: must be finite and positive, got 0"),
    ("double-dim-5", lambda: sp.DoubleIntegrator(dim=5, max_accel=1.0, max_speed=1.0),
     sp.InvalidParameterError, "dim: must be 2 or 3, got 5"),
    ("linear-A-not-square", lambda: sp.LinearDynamics(A=np.zeros((2, 3)), B=np.eye(2),
                                                      control_set=BALL),
     sp.DimensionError, r"A must be square, got \(2, 3\)"),
    ("linear-A-4x4", lambda: sp.LinearDynamics(A=np.zeros((4, 4)), B=np.eye(4),
                                               control_set=sp.Ball(center=[0] * 4, radius=1)),
     sp.DimensionError, r"A must have shape \(2, 2\) or \(3, 3\), got \(4, 4\)"),
    ("linear-B-rows", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(3),
                                                control_set=BALL),
     sp.DimensionError, "B must have 2 rows like A, got 3"),
    ("linear-no-B-columns", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=np.zeros((2, 0)),
                                                      control_set=BALL),
     sp.DimensionError, "B must have shape"),
    ("linear-offset-length", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2),
                                                       offset=[1, 2, 3], control_set=BALL),
     sp.DimensionError, r"offset must have shape \(2,\), got \(3,\)"),
    ("linear-offset-nan", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2),
                                                    offset=[1, NAN], control_set=BALL),
     sp.InvalidParameterError, "offset must be finite, got NaN"),
    ("linear-A-nan", lambda: sp.LinearDynamics(A=[[NAN, 0], [0, 0]], B=np.eye(2),
                                               control_set=BALL),
     sp.InvalidParameterError, "A must be finite, got NaN"),
    ("linear-B-inf", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=[[INF, 0], [0, 1]],
                                               control_set=BALL),
     sp.InvalidParameterError, "B must be finite, got inf"),
    ("linear-no-control-set", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2)),
     sp.InvalidParameterError, "control_set is required"),
    ("linear-control-set-dim", lambda: sp.LinearDynamics(
        A=np.zeros((2, 2)), B=np.eye(2), control_set=sp.Ball(center=[0, 0, 0], radius=1)),
     sp.DimensionError, "control_set must have 2 coordinates"),
    ("linear-control-set-empty-ball", lambda: sp.LinearDynamics(
        A=np.zeros((2, 2)), B=np.eye(2), control_set=sp.Ball(center=[0, 0], radius=0)),
     sp.InvalidParameterError, "positive radius"),
    ("linear-control-set-polygon", lambda: sp.LinearDynamics(
        A=np.zeros((2, 2)), B=np.eye(2), control_set=sp.Polygon([[0, 0], [1, 0], [0, 1]])),
     sp.InvalidParameterError, "must be a Ball or a Box, got a polygon"),
    ("linear-E-rows", lambda: sp.LinearDynamics(A=np.zeros((2, 2)), B=np.eye(2),
                                                control_set=BALL, E=np.ones((3, 1))),
     sp.DimensionError, "E must have 2 rows like A, got 3"),
    ("rate-control-rows", lambda: sp.SingleIntegrator().rate(np.zeros((3, 2)), np.zeros((2, 2))),
     sp.DimensionError, r"controls must have shape \(3, 2\), got \(2, 2\)"),
    ("rate-control-columns", lambda: sp.SingleIntegrator().rate(np.zeros((3, 2)),
                                                                np.zeros((3, 3))),
     sp.DimensionError, r"controls must have shape \(m, 2\), got \(3, 3\)"),
    ("rate-disturbance-columns", lambda: sp.Unicycle().rate(np.zeros((3, 3)), np.zeros((3, 1)),
                                                            np.zeros((3, 3))),
     sp.DimensionError, r"disturbances must have shape \(m, 2\), got \(3, 3\)"),
    ("rate-state-columns", lambda: sp.DoubleIntegrator().rate(np.zeros((3, 2)),
                                                              np.zeros((3, 2))),
     sp.DimensionError, r"states must have shape \(m, 4\), got \(3, 2\)"),
    ("rate-state-nan", lambda: sp.SingleIntegrator().rate([[NAN, 0]], [[0, 0]]),
     sp.InvalidParameterError, "states must be finite, got NaN"),
    ("rate-control-inf", lambda: sp.SingleIntegrator().rate([[0, 0]], [[INF, 0]]),
     sp.InvalidParameterError, "controls must be finite, got inf"),
    ("unpickle-garbage", lambda: sp._core._dynamics_from_bytes(b"garbage"),
     sp.InvalidParameterError, "not a dynamics object saved"),
]


@pytest.mark.parametrize(("call", "cls", "fragment"), [b[1:] for b in BAD_PARAMETERS],
                         ids=[b[0] for b in BAD_PARAMETERS])
def test_bad_parameters_raise_the_documented_class(call, cls, fragment):
    raises_documented(call, cls, fragment)


def test_a_huge_turn_rate_solves_within_its_time_limit():
    # A turn rate of 1e300 once asked for 2**64 pieces per step and never returned.
    world = sp.World(lower=[0, 0], upper=[1, 1])
    planner = sp.Planner(world, sp.Unicycle(speed=0.5, max_turn_rate=1e300),
                         sp.Ball(center=[0.8, 0.8], radius=0.1), seed=0)
    report = planner.solve(max_samples=1000, time_limit_secs=30.0)
    # The arcs' padding (their deviation from the checked chords) blocks every motion: the
    # planner finishes and certifies the goal alone, conservatively.
    assert report.samples == 1000 and report.status == "unreachable"
    times = planner.time_to_goal([[0.8, 0.8, 0.0], [0.1, 0.1, 0.0]])
    assert times[0] == 0.0 and times[1] == np.inf


@pytest.mark.parametrize("obj", [
    sp.Unicycle(speed=0.5, max_turn_rate=2.0),
    sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=0.6),
    sp.GridField(lower=[0, 0], upper=[1, 1], values=np.arange(18.0).reshape(3, 3, 2)),
    sp.VortexField(center=[0.5, 0.5], strength=0.2, core_radius=0.1),
], ids=["unicycle", "double-integrator", "grid-field", "vortex-field"])
def test_damaged_pickles_of_dynamics_and_fields_are_refused(obj):
    # Without a checksum, a damaged grid once held fewer values than its shape (a panic on
    # evaluation), a damaged unicycle a negative speed, and 107 of 298 random changes loaded
    # as other valid objects (benches/reliability.py). The bytes are now sealed with a CRC-32;
    # decoded contents are still validated as the constructors would (tests/test_fuzz.py).
    loader, (data,) = obj.__reduce__()
    assert loader(data).__reduce__()[1][0] == data
    rng = np.random.default_rng(3)
    for i, mask in zip(rng.integers(0, len(data), 300), rng.integers(1, 256, 300)):
        bad = data[:i] + bytes([data[i] ^ int(mask)]) + data[i + 1:]
        with pytest.raises(sp.InvalidParameterError, match="damaged|not a"):
            loader(bad)


def test_every_dynamics_names_its_control_set():
    ball = sp.SingleIntegrator(dim=3, max_speed=2.0).control_set
    assert isinstance(ball, sp.Ball) and ball.radius == 2.0 and list(ball.center) == [0, 0, 0]
    turn = sp.Unicycle(speed=1.0, max_turn_rate=1.5).control_set
    assert isinstance(turn, sp.Box) and list(turn.lower) == [-1.5] and list(turn.upper) == [1.5]
    accel = sp.DoubleIntegrator(dim=2, max_accel=0.7, max_speed=1.0).control_set
    assert isinstance(accel, sp.Ball) and accel.radius == 0.7
