"""Fuzz tests (hypothesis) of everything that reads bytes or text.

Each reader must either load a valid object or raise its documented exception, never panic,
hang or raise anything else:

- saved planners and estimators (``_planner_from_bytes``, ``_lssvm_from_bytes``, what
  unpickling calls): random byte mutations are refused by the checksum; mutations of the
  payload *resealed with a valid checksum* (a forger's bytes) reach the decoder and the
  structural checks, which must refuse them with ``InvalidParameterError`` or load a planner
  whose queries still answer;
- saved dynamics and fields, damaged (refused by their checksum) or forged (validated as
  their constructors would); pickled rollouts and solve reports likewise;
- scenario files: mutated TOML text raises ``ScenarioError`` or gives a scenario.

The examples per test come from the hypothesis profile (``tests/conftest.py``): ``ci`` by
default, a few seconds each; the longer run is::

    python -m pytest tests/test_fuzz.py --hypothesis-profile=long
"""

from __future__ import annotations

import functools
import pickle
import zlib

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import safeplan as sp
from safeplan import _core
from safeplan.app import scenario as scenario_module

# --- byte mutations -------------------------------------------------------------------------------


@st.composite
def mutations(draw, data: bytes, keep: int = 0):
    """``data`` with 1 to 4 random edits (flips, overwrites, deletions, insertions, a cut),
    leaving the first ``keep`` bytes alone."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        size = len(out)
        if size <= keep:
            break
        op = draw(st.sampled_from(["flip", "set", "delete", "insert", "truncate", "swap"]))
        i = draw(st.integers(keep, size - 1))
        if op == "flip":
            out[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "set":
            out[i] = draw(st.sampled_from([0x00, 0x01, 0x7F, 0x80, 0xFF]))
        elif op == "delete":
            del out[i:i + draw(st.integers(1, 16))]
        elif op == "insert":
            out[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif op == "truncate":
            del out[i:]
        else:
            j = draw(st.integers(keep, size - 1))
            out[i], out[j] = out[j], out[i]
    return bytes(out)


def seal(tag: bytes, payload: bytes) -> bytes:
    """The envelope of a saved object: tag, payload, CRC-32 of both (little-endian)."""
    body = tag + payload
    return body + zlib.crc32(body).to_bytes(4, "little")


def payload(data: bytes) -> tuple[bytes, bytes]:
    tag, body, crc = data[:8], data[8:-4], data[-4:]
    assert seal(tag, body)[-4:] == crc  # the envelope is the one this test forges
    return tag, body


@functools.lru_cache(maxsize=1)
def saved_planner() -> bytes:
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                         sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3,
                         initial_samples=300)
    planner.solve(max_samples=300)
    return planner.__reduce__()[1][0]


@functools.lru_cache(maxsize=1)
def saved_lssvm() -> bytes:
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, size=(20, 2))
    fit = _core.Lssvm.fit(x, np.sin(3 * x), regularization=10.0, bandwidth=0.5,
                          heteroscedastic=False)
    return fit.__reduce__()[1][0]


def _load_or_refuse(load, data):
    try:
        return load(data)
    except (sp.InvalidParameterError, sp.DimensionError):
        return None


def _forge(load, original, data):
    """``original``'s payload mutated and resealed with a valid checksum (a forger's bytes),
    loaded, or ``None`` where the reader refuses it."""
    tag, body = payload(original)
    forged = data.draw(mutations(body))
    assume(forged != body)
    return _load_or_refuse(load, seal(tag, forged))


def _planner_answers(planner):
    states = np.array([[0.1, 0.1], [0.9, 0.9], [0.5, 0.5]])
    try:
        t = planner.time_to_goal(states)
    except (sp.NotFittedError, sp.DimensionError):
        return
    assert t.shape == (3,) and not np.any(np.isnan(t)) and np.all(t >= 0)


@given(st.data())
def test_damaged_saved_planners_are_refused(data):
    original = saved_planner()
    damaged = data.draw(mutations(original))
    assume(damaged != original)
    try:
        _core._planner_from_bytes(damaged)
    except sp.InvalidParameterError:
        return
    raise AssertionError("a damaged planner loaded")


@given(st.data())
def test_forged_saved_planners_are_refused_or_load_valid(data):
    tag, body = payload(saved_planner())
    forged = data.draw(mutations(body))
    assume(forged != body)
    planner = _load_or_refuse(_core._planner_from_bytes, seal(tag, forged))
    if planner is not None:
        _planner_answers(planner)


@given(st.data())
def test_damaged_saved_estimators_are_refused(data):
    original = saved_lssvm()
    damaged = data.draw(mutations(original))
    assume(damaged != original)
    try:
        _core._lssvm_from_bytes(damaged)
    except sp.InvalidParameterError:
        return
    raise AssertionError("a damaged estimator loaded")


@given(st.data())
def test_forged_saved_estimators_are_refused_or_load_valid(data):
    tag, body = payload(saved_lssvm())
    forged = data.draw(mutations(body))
    assume(forged != body)
    fit = _load_or_refuse(_core._lssvm_from_bytes, seal(tag, forged))
    if fit is not None:
        n, p, q = fit.shape
        out = fit.predict(np.zeros((2, p)))
        assert out.shape == (2, q)


_OBJECTS = {
    "dynamics": [
        sp.SingleIntegrator(dim=2, max_speed=1.0),
        sp.DoubleIntegrator(dim=2, max_accel=1.0, max_speed=1.0),
        sp.Unicycle(speed=1.0, max_turn_rate=2.0),
        sp.LinearDynamics(A=np.eye(2), B=np.eye(2), offset=[0.1, 0.0],
                          control_set=sp.Ball(center=[0, 0], radius=1.0)),
    ],
    "fields": [
        sp.UniformField(value=[0.1, -0.2]),
        sp.VortexField(center=[0.5, 0.5], strength=0.2),
        sp.GridField(lower=[0, 0], upper=[1, 1], values=np.zeros((3, 3, 2))),
    ],
}


@functools.cache
def _records():
    """A solve report and two rollouts (a planner's own, and one under a guarantee)."""
    world = sp.World(lower=[0, 0], upper=[1, 1])
    planner = sp.Planner(world, sp.SingleIntegrator(), sp.Ball([0.8, 0.8], 0.1), seed=0)
    report = planner.solve(max_samples=600)
    run = planner.rollout([0.1, 0.1])
    return [report, run, run._flown_under("prior", 1.5)]


@given(st.integers(0, 2), st.data())
def test_damaged_and_forged_records_are_refused_or_load_valid(which, data):
    obj = _records()[which]
    load, (original,) = obj.__reduce__()
    damaged = data.draw(mutations(original))
    assume(damaged != original)
    try:
        load(damaged)
        raise AssertionError(f"damaged bytes of {obj!r} loaded")
    except sp.InvalidParameterError:
        pass
    back = _forge(load, original, data)
    if back is None:
        return
    assert repr(pickle.loads(pickle.dumps(back))) == repr(back)
    if isinstance(back, sp.Rollout):
        k = len(back.times)
        assert back.states.shape[0] == k and back.controls.shape[0] == k
        assert back.guarantee in (None, "prior", "confidence")


@given(st.sampled_from(_OBJECTS["dynamics"] + _OBJECTS["fields"]), st.data())
def test_damaged_dynamics_and_fields_are_refused(obj, data):
    load, (original,) = obj.__reduce__()
    damaged = data.draw(mutations(original))
    assume(damaged != original)
    try:
        load(damaged)
    except sp.InvalidParameterError:
        return
    raise AssertionError(f"damaged bytes of {obj!r} loaded")


@given(st.sampled_from(_OBJECTS["dynamics"] + _OBJECTS["fields"]), st.data())
def test_forged_dynamics_and_fields_load_valid_or_are_refused(obj, data):
    load, (original,) = obj.__reduce__()
    back = _forge(load, original, data)
    if back is None:
        return
    # Loaded (a forger may write any valid object, of another class too): it works and
    # pickles again to itself.
    again = pickle.loads(pickle.dumps(back))
    assert repr(again) == repr(back)
    if isinstance(back, tuple(type(d) for d in _OBJECTS["dynamics"])):
        x = np.zeros((1, back.state_dim))
        assert back.rate(x, np.zeros((1, back.control_dim))).shape == (1, back.state_dim)
    else:
        assert back(np.full((1, 2), 0.5)).shape == (1, back.dim)


# --- scenario text --------------------------------------------------------------------------------

_TOKENS = ["-1", "0", "1e309", "nan", "inf", "-inf", "1e300", '"x"', "[]", "[1, 2, 3]", "{}",
           "true", "-0.0", "1e-320", "18446744073709551616", '"ball"', '"box"', "[[0, 0]]"]


@st.composite
def scenario_texts(draw):
    lines = scenario_module.DEFAULT_SCENARIO.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["value", "delete", "duplicate", "insert", "chars"]))
        if op == "value" and "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {draw(st.sampled_from(_TOKENS))}"
        elif op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "insert":
            lines.insert(i, draw(st.sampled_from(["[world]", "[extra]", "x = 1", "=", "[[goal]]"])))
        else:
            j = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:j] + draw(st.text(max_size=4)) + lines[i][j:]
        if not lines:
            break
    return "\n".join(lines)


@given(scenario_texts())
def test_mutated_scenarios_parse_or_raise_scenario_error(text):
    try:
        scenario = sp.parse_scenario(text)
    except sp.ScenarioError as err:
        assert "\n" not in str(err)  # one line naming the key
        return
    assert isinstance(scenario, sp.Scenario)


def test_pickled_planner_is_the_saved_planner():
    # The readers fuzzed above are what unpickling calls.
    loads = pickle.loads(pickle.dumps(_core._planner_from_bytes(saved_planner())))
    assert loads.__reduce__()[1][0] == saved_planner()


@functools.cache
def _bank():
    """A bank of a prior game and a learned ball, with its planners."""
    world = sp.World(lower=[0, 0], upper=[1, 1])
    prior = sp.Planner(world, sp.SingleIntegrator(), sp.Ball([0.8, 0.8], 0.1),
                       disturbance_bound=0.3, seed=0)
    prior.solve(max_samples=400)
    bank = _core.Bank(prior, max_samples=400, violation_tolerance=0.01)
    bank.solved(0, "converged", 400)
    learned = prior.derive(disturbance_bound=0.1)
    learned.solve(max_samples=400)
    bank.solved(bank.add("ball", learned), "converged", 400)
    return bank


@given(st.data())
def test_damaged_and_forged_banks_are_refused_or_load_valid(data):
    load, (original, planners) = _bank().__reduce__()
    damaged = data.draw(mutations(original))
    assume(damaged != original)
    with pytest.raises(sp.InvalidParameterError):
        load(damaged, planners)
    tag, body = payload(original)
    forged = data.draw(mutations(body))
    assume(forged != body)
    try:
        back = load(seal(tag, forged), planners)
    except (sp.InvalidParameterError, sp.DimensionError):
        return
    # What loads is a bank its planners can form: every game's set inside the prior's.
    for game in back.games:
        assert game["bound"] <= 0.3 + 1e-12
    assert 0 <= back.active < len(back.games)
