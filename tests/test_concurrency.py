"""Reading a planner while it solves: the anytime contract across threads and callbacks.

A solve publishes each epoch as it completes; every query, from another thread or from the
solve's own progress callback, reads the last completed epoch and must equal what a planner
solved to exactly that epoch answers. One solve at a time: a second is refused with
``PlannerBusyError``. The reference for an epoch of ``n`` samples is a fresh planner of the
same seed solved to ``max_samples=n`` (epochs of 1000, 1500, 2250, ... samples), which reaches
the same samples and times (``test_planner.test_two_solves_equal_one``).
"""

import _thread
import pickle
import threading
import time

import numpy as np
import pytest

import safeplan as sp

#: The epoch sizes up to the budget of these tests (initial_samples=1000, epoch_growth=1.5).
BUDGET = 5063
POINTS = np.array([[0.1, 0.1], [0.3, 0.8], [0.9, 0.2], [0.7, 0.5], [0.5, 0.9], [0.5, 0.5]])


def new_planner(seed=0):
    world = sp.World(lower=[0, 0], upper=[1, 1],
                     obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
    return sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0),
                      sp.Ball(center=[0.8, 0.8], radius=0.1), disturbance_bound=0.3, seed=seed)


_REFERENCES = {}


def reference(n):
    """A planner solved to exactly the epoch of ``n`` samples, cached."""
    if n not in _REFERENCES:
        planner = new_planner()
        assert planner.solve(max_samples=n).samples == n
        _REFERENCES[n] = planner
    return _REFERENCES[n]


def read(planner):
    """One consistent reading: the epoch's size, its sample times and the queries on it.

    The queries are separate calls, each on the epoch published when it began; a reading is
    kept only if the epoch did not change across them (epochs only grow), else ``None``.
    """
    before = len(planner.sample_times)
    times = planner.time_to_goal(POINTS)
    controls = planner.control(POINTS)
    kernel = planner.in_kernel(POINTS)
    report = planner.report
    sample_times = planner.sample_times
    after = len(planner.sample_times)
    if before != after or len(sample_times) != before or report.samples != before:
        return None
    return before, times, controls, kernel, sample_times


def check_reading(reading):
    n, times, controls, kernel, sample_times = reading
    ref = reference(n)
    np.testing.assert_array_equal(times, ref.time_to_goal(POINTS))
    np.testing.assert_array_equal(controls, ref.control(POINTS))
    np.testing.assert_array_equal(kernel, ref.in_kernel(POINTS))
    np.testing.assert_array_equal(sample_times, ref.sample_times)


def test_a_thread_reads_the_last_completed_epoch_while_another_solves():
    planner = new_planner()
    with pytest.raises(sp.NotFittedError):
        planner.time_to_goal(POINTS)
    errors, readings, pickles = [], [], []
    done = threading.Event()

    def solve():
        try:
            planner.solve(max_samples=BUDGET)
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)
        finally:
            done.set()

    solver = threading.Thread(target=solve)
    solver.start()
    unsolved = 0
    while not done.is_set():
        try:
            reading = read(planner)
        except sp.NotFittedError:
            unsolved += 1  # before the first epoch completes, as on a planner never solved
            time.sleep(0.005)
            continue
        if reading is not None and not done.is_set():
            readings.append(reading)
            if len(pickles) < 2 and reading[0] not in {p[0] for p in pickles}:
                pickles.append((reading[0], pickle.dumps(planner)))
        time.sleep(0.02)
    solver.join()
    assert not errors, errors
    sizes = sorted({r[0] for r in readings})
    # Epochs 1000 to 3375 complete while the solve still runs; measured 3 to 4 sizes read.
    assert len(sizes) >= 3, f"epochs read during the solve: {sizes}"
    assert set(sizes) <= {1000, 1500, 2250, 3375, 5063}
    for size in sizes:
        check_reading(next(r for r in readings if r[0] == size))
    assert planner.report.samples == BUDGET
    # Pickled during the solve, a planner loads as of its last completed epoch and solves on
    # to what one uninterrupted solve gives.
    assert pickles
    for n, data in pickles:
        back = pickle.loads(data)
        assert back.report.samples >= n
        back.solve(max_samples=BUDGET)
        np.testing.assert_array_equal(back.sample_times, planner.sample_times)


def test_the_progress_callback_may_query_the_planner():
    planner = new_planner()
    readings, refusals = [], []

    def callback(report):
        if report.samples == 0:
            # A progress report before the first epoch completed (a loaded machine): there is
            # nothing to query yet, and the queries say so.
            with pytest.raises(sp.NotFittedError):
                planner.time_to_goal(POINTS)
            return
        reading = read(planner)
        assert reading is not None  # nothing publishes while the callback runs
        assert reading[0] == report.samples
        readings.append(reading)
        planner.derive(disturbance_bound=0.2)
        pickle.dumps(planner)
        with pytest.raises(sp.PlannerBusyError, match="already solving"):
            planner.solve(max_samples=100)
        refusals.append(report.samples)

    report = planner.solve(max_samples=BUDGET, callback=callback)
    assert report.samples == BUDGET
    assert readings and len(refusals) == len(readings)
    for reading in readings:
        if reading[0] > 0:
            check_reading(reading)
    assert readings[-1][0] == BUDGET
    # The refused solves changed nothing.
    np.testing.assert_array_equal(planner.sample_times, reference(BUDGET).sample_times)


def test_a_second_solve_while_one_runs_is_refused_and_the_planner_stays_usable():
    planner = new_planner()
    started, errors = threading.Event(), []

    def solve():
        try:
            planner.solve(max_samples=10**6, time_limit_secs=1.0,
                          callback=lambda report: started.set())
        except BaseException as e:  # pragma: no cover - reported below
            errors.append(e)
        finally:
            started.set()

    solver = threading.Thread(target=solve)
    solver.start()
    assert started.wait(30)
    if solver.is_alive():
        with pytest.raises(sp.PlannerBusyError):
            planner.solve(max_samples=2000)
        with pytest.raises(RuntimeError):  # PlannerBusyError is a RuntimeError
            planner.solve(max_samples=2000)
    solver.join()
    assert not errors, errors
    n = planner.report.samples
    assert planner.solve(max_samples=n + 1).samples >= n + 1


def test_ctrl_c_stops_a_solve_promptly_while_another_thread_reads():
    planner = new_planner()
    stop, errors, reads = threading.Event(), [], []

    def reader():
        while not stop.is_set():
            try:
                planner.time_to_goal(POINTS)
                reads.append(planner.report.samples)
            except sp.NotFittedError:
                pass
            except BaseException as e:  # pragma: no cover - reported below
                errors.append(e)
                return
            time.sleep(0.002)

    thread = threading.Thread(target=reader)
    thread.start()
    fired = []

    def interrupt():
        fired.append(time.perf_counter())
        _thread.interrupt_main()

    timer = threading.Timer(1.0, interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            planner.solve(max_samples=10**6)
        latency = time.perf_counter() - fired[0]
    finally:
        timer.cancel()
        timer.join()
        stop.set()
        thread.join()
    assert not errors, errors
    assert reads and max(reads) > 0
    # Measured 0.01-0.2 s on two busy cores (the solve answers Ctrl-C between ~50 ms slices).
    assert latency < 0.75
    # Usable at once: queries answer, and the interrupted solve continues to what one
    # uninterrupted solve gives.
    n = planner.report.samples
    assert np.isfinite(planner.time_to_goal([0.1, 0.1]))
    sizes = [1000, 1500, 2250, 3375, 5063, 7594, 11391, 17086, 25629]
    target = next(s for s in sizes if s > n)
    assert planner.solve(max_samples=target).samples == target
    np.testing.assert_array_equal(planner.sample_times, reference(target).sample_times)
