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
    """Recorded steps of a run at which the feedback's input is not taken while the last taken
    one's step ``h`` has not elapsed: no input is certified there, or only for more than the
    budget the taken one left (its time to goal less the time since).
    ``(k, the held input, the stateless feedback's input there)``."""
    times = planner.time_to_goal(run.states[:-1])
    last, held = None, []
    for k, (t, x) in enumerate(zip(run.times[:-1], run.states[:-1])):
        running = last is not None and t - last[0] < planner.step_secs - 1e-9
        if running and not times[k] <= last[1] - (t - last[0]) + 1e-9:
            held.append((k, last[2], planner.control(x)))
        elif np.isfinite(times[k]):
            last = (t, times[k], run.controls[k])
    return held
