"""Assertions shared by the test files."""

import numpy as np
import pytest

import safeplan as sp


def raises_documented(call, cls, fragment):
    """``call()`` raises ``cls`` (a SafeplanError, a ValueError) with ``fragment`` in it."""
    with pytest.raises(cls, match=fragment) as info:
        call()
    assert isinstance(info.value, sp.SafeplanError)
    assert isinstance(info.value, ValueError)


def held_steps(planner, run):
    """Recorded steps of a run at which no input is certified while the last certified one's
    step ``h`` has not elapsed: ``(k, the stateless feedback's input there)``."""
    times = planner.time_to_goal(run.states[:-1])
    last, held = None, []
    for k, (t, x) in enumerate(zip(run.times[:-1], run.states[:-1])):
        if np.isfinite(times[k]):
            last = (t, run.controls[k])
        elif last is not None and t - last[0] < planner.step_secs - 1e-9:
            held.append((k, last[1], planner.control(x)))
    return held
