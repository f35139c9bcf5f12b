"""Reliability probes: what a careless user, a damaged file, a signal or a thread throws at it.

Every probe runs in its own child process (a crash, a panic or a hang ends the child, not this
script) and counts its cases as *handled* (the documented exception, or the documented result)
or *not* (a crash, a ``PanicException``, an undocumented exception, a warning instead of a
refusal, a silent misread, a hang past the child's time-out, or a documented bound missed).
The probes are grouped:

* ``inputs``: bad arguments to every public constructor and query (NaN, shapes, complex
  numbers, ranges, types, problems that cannot be solved);
* ``files``: saved planners and estimators with random byte changes, or with payload changes
  resealed with a valid checksum (forged), mutated dynamics and field bytes, mutated scenario
  files;
* ``signals``: SIGINT during ``solve``, ``Estimator.fit``, a large query and ``monte_carlo``
  (answered within 0.5 s, and the object usable afterwards);
* ``threads``: queries from other threads and from the progress callback while a solve runs
  (equal to the last completed epoch), two solves at once;
* ``magnitudes``: budgets beyond the clock, huge sample budgets, coordinates near the limits of
  the geometry, extreme seeds and option values.

Usage: ``python benches/reliability.py [--seed S] [--scale K] [--only GROUP]`` prints the table
(about 3 minutes on two cores; ``--scale`` multiplies the mutated files per probe).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
import time

PRELUDE = textwrap.dedent("""
    import json, os, pickle, signal, sys, threading, time, warnings, zlib
    import numpy as np
    import safeplan as sp
    from safeplan import _core
    warnings.simplefilter("error")
    SEED = {seed}
    SCALE = {scale}

    def b2():
        return sp.World(lower=[0, 0], upper=[1, 1],
                        obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])

    def goal():
        return sp.Ball(center=[0.8, 0.8], radius=0.1)

    def planner(**options):
        return sp.Planner(b2(), sp.SingleIntegrator(dim=2, max_speed=1.0), goal(),
                          disturbance_bound=0.3, **options)

    def solved(n=1000, **options):
        p = planner(**options)
        p.solve(max_samples=n)
        return p

    REPORTED = []

    def report(handled, total, note=""):
        REPORTED.append(total)
        print(json.dumps({{"handled": handled, "total": total, "note": note}}))

    def interrupt_after(delay):
        t = threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT))
        t.start()
        return t

    def seal(tag, payload):
        body = tag + payload
        return body + zlib.crc32(body).to_bytes(4, "little")

    def mutate(data, rng, keep=0):
        out = bytearray(data)
        for _ in range(int(rng.integers(1, 4))):
            if len(out) <= keep:
                break
            i = int(rng.integers(keep, len(out)))
            op = rng.integers(0, 4)
            if op == 0:
                out[i] ^= 1 << int(rng.integers(0, 8))
            elif op == 1:
                out[i] = int(rng.choice([0, 1, 0x7F, 0x80, 0xFF]))
            elif op == 2:
                del out[i:i + int(rng.integers(1, 16))]
            else:
                out[i:i] = rng.bytes(int(rng.integers(1, 16)))
        return bytes(out)
""")

#: (group, name, expected exception or None, code). With an exception name, the code must raise
#: that ``safeplan`` (or built-in) class; with None it must finish, its assertions holding, or
#: print its own counts with ``report``.
PROBES: list[tuple[str, str, str | None, str]] = []


def probe(group, name, expect=None):
    """Registers a probe: code as a string, or a function whose docstring is the code."""
    def add(code):
        text = code.__doc__ if callable(code) else code
        PROBES.append((group, name, expect, textwrap.dedent(text)))
    return add


# --- inputs -------------------------------------------------------------------------------------

for name, expect, code in [
    ("NaN state", "InvalidParameterError", "solved().time_to_goal([np.nan, 0.1])"),
    ("inf state", "InvalidParameterError", "solved().control([[np.inf, 0.1]])"),
    ("states of the wrong width", "DimensionError", "solved().time_to_goal(np.zeros((4, 3)))"),
    ("states of three axes", "DimensionError", "solved().time_to_goal(np.zeros((2, 2, 2)))"),
    ("complex state array", "InvalidParameterError",
     "solved().time_to_goal(np.array([[0.1 + 1j, 0.1]]))"),
    ("complex NumPy scalar", "InvalidParameterError",
     "sp.Ball(center=[0.5, 0.5], radius=np.complex128(0.1 + 1j))"),
    ("complex world corner", "InvalidParameterError",
     "sp.World(lower=np.array([0, 0j]), upper=[1, 1])"),
    ("string state", "InvalidParameterError", "solved().time_to_goal([['a', 'b']])"),
    ("ragged states", "InvalidParameterError", "solved().time_to_goal([[0.1], [0.1, 0.2]])"),
    ("query before solve", "NotFittedError", "planner().time_to_goal([0.1, 0.1])"),
    ("negative radius", "InvalidParameterError", "sp.Ball(center=[0, 0], radius=-1)"),
    ("inverted box", "InvalidParameterError", "sp.Box(lower=[1, 1], upper=[0, 0])"),
    ("NaN world corner", "InvalidParameterError", "sp.World(lower=[0, np.nan], upper=[1, 1])"),
    ("polygon of two vertices", "DimensionError",
     "sp.Polygon(vertices=[[0, 0], [1, 1]])"),
    ("unknown option", "InvalidParameterError", "planner(schema='nearest')"),
    ("unknown scheme", "InvalidParameterError", "planner(scheme='dijkstra')"),
    ("option of the wrong type", "InvalidParameterError", "planner(theta='big')"),
    ("goal in the wall", "InvalidProblemError",
     "sp.Planner(b2(), sp.SingleIntegrator(), sp.Ball([0.5, 0.3], 0.05))"),
    ("goal of another dimension", "DimensionError",
     "sp.Planner(b2(), sp.SingleIntegrator(), sp.Ball([0.5, 0.3, 0.1], 0.05))"),
    ("disturbance above the controls", "InvalidProblemError",
     "sp.Planner(b2(), sp.SingleIntegrator(), goal(), disturbance_bound=1.5)"),
    ("negative disturbance bound", "InvalidParameterError",
     "sp.Planner(b2(), sp.SingleIntegrator(), goal(), disturbance_bound=-0.1)"),
    ("negative seed", "OverflowError", "planner(seed=-1)"),
    ("max_samples=0", "InvalidParameterError", "planner().solve(max_samples=0)"),
    ("no budget", "InvalidParameterError", "planner().solve()"),
    ("negative time limit", "InvalidParameterError", "planner().solve(time_limit_secs=-1)"),
    ("NaN time limit", "InvalidParameterError", "planner().solve(time_limit_secs=float('nan'))"),
    ("callback not callable", "InvalidParameterError",
     "planner().solve(max_samples=1000, callback=3)"),
    ("rollout from the wall", "InvalidProblemError", "solved().rollout([0.5, 0.3])"),
    ("rollout from an uncertified start", "UncertifiedStartError",
     "p = sp.Planner(b2(), sp.SingleIntegrator(), goal(), disturbance_bound=0.95)\n"
     "p.solve(max_samples=1000)\n"
     "p.rollout([0.1, 0.1])"),
    ("unknown disturbance name", "InvalidParameterError", "solved().rollout([0.1, 0.1], 'wind')"),
    ("fit with NaN", "InvalidParameterError",
     "sp.Estimator().fit(np.array([[0.0], [np.nan], [1.0]]), [1.0, 2.0, 3.0])"),
    ("fit with mismatched lengths", "DimensionError",
     "sp.Estimator().fit(np.zeros((5, 2)), np.zeros(4))"),
    ("predict before fit", "NotFittedError", "sp.Estimator().predict(np.zeros((2, 1)))"),
    ("alpha out of range", "InvalidParameterError",
     "e = sp.Estimator().fit(np.linspace(0, 1, 20)[:, None], np.linspace(0, 1, 20))\n"
     "e.confidence_interval(np.zeros((1, 1)), alpha=1.5)"),
    ("boxes with low > high", "InvalidParameterError",
     "sp.DisturbanceBoxes([0, 0], [1, 1], np.ones((2, 2, 2)), np.zeros((2, 2, 2)))"),
    ("grid field of the wrong shape", "DimensionError",
     "sp.GridField(lower=[0, 0], upper=[1, 1], values=np.zeros((3, 3)))"),
    ("monte carlo from bad starts", "DimensionError",
     "sp.monte_carlo(solved(), np.zeros((3, 3)), None)"),
]:
    probe("inputs", name, expect)(code)


# --- files --------------------------------------------------------------------------------------


@probe("files", "saved planner, random byte changes")
def _():
    """
    rng = np.random.default_rng(SEED)
    data = solved(1000).__reduce__()[1][0]
    handled = total = 0
    for _ in range(200 * SCALE):
        bad = mutate(data, rng)
        if bad == data:
            continue
        total += 1
        try:
            _core._planner_from_bytes(bad)
        except sp.InvalidParameterError:
            handled += 1
    report(handled, total)
    """


@probe("files", "saved planner, forged (valid checksum)")
def _():
    """
    rng = np.random.default_rng(SEED + 1)
    data = solved(1000).__reduce__()[1][0]
    tag, body = data[:8], data[8:-4]
    handled = total = loaded = 0
    points = np.array([[0.1, 0.1], [0.9, 0.9]])
    for _ in range(200 * SCALE):
        bad = mutate(body, rng)
        if bad == body:
            continue
        total += 1
        try:
            p = _core._planner_from_bytes(seal(tag, bad))
        except sp.InvalidParameterError:
            handled += 1
            continue
        # Loaded: it must be a consistent planner whose queries answer.
        t = p.time_to_goal(points)
        if t.shape == (2,) and not np.isnan(t).any():
            handled += 1
            loaded += 1
    report(handled, total, f"{loaded} loaded as consistent planners")
    """


@probe("files", "saved estimator, random byte changes")
def _():
    """
    rng = np.random.default_rng(SEED + 2)
    x = np.linspace(0, 1, 40)[:, None]
    data = sp.Estimator().fit(x, np.sin(3 * x[:, 0]))._model.__reduce__()[1][0]
    handled = total = 0
    for _ in range(200 * SCALE):
        bad = mutate(data, rng)
        if bad == data:
            continue
        total += 1
        try:
            _core._lssvm_from_bytes(bad)
        except sp.InvalidParameterError:
            handled += 1
    report(handled, total)
    """


@probe("files", "saved estimator, forged (valid checksum)")
def _():
    """
    rng = np.random.default_rng(SEED + 3)
    x = np.linspace(0, 1, 40)[:, None]
    data = sp.Estimator().fit(x, np.sin(3 * x[:, 0]))._model.__reduce__()[1][0]
    tag, body = data[:8], data[8:-4]
    handled = total = 0
    for _ in range(200 * SCALE):
        bad = mutate(body, rng)
        if bad == body:
            continue
        total += 1
        try:
            m = _core._lssvm_from_bytes(seal(tag, bad))
        except sp.InvalidParameterError:
            handled += 1
            continue
        y = m.predict(np.zeros((2, m.shape[1])))
        handled += int(y.shape == (2, m.shape[2]))
    report(handled, total)
    """


@probe("files", "dynamics and field bytes, changed")
def _():
    """
    # No checksum: a change that decodes to numbers the constructor accepts loads as another
    # object, which counts as a silent misread (not handled).
    rng = np.random.default_rng(SEED + 4)
    objects = [sp.SingleIntegrator(dim=2, max_speed=1.0), sp.Unicycle(speed=1.0),
               sp.DoubleIntegrator(dim=2), sp.UniformField(value=[0.1, 0.2]),
               sp.VortexField(center=[0.5, 0.5], strength=0.2),
               sp.GridField(lower=[0, 0], upper=[1, 1], values=np.zeros((3, 3, 2)))]
    handled = total = silent = 0
    for _ in range(50 * SCALE):
        for obj in objects:
            load, (data,) = obj.__reduce__()
            bad = mutate(data, rng)
            if bad == data:
                continue
            total += 1
            try:
                back = load(bad)
            except (sp.InvalidParameterError, sp.DimensionError):
                handled += 1
                continue
            silent += 1
    report(handled, total, f"{silent} loaded as other valid objects")
    """


@probe("files", "scenario files, mutated")
def _():
    """
    import tempfile
    from safeplan.app import scenario
    rng = np.random.default_rng(SEED + 5)
    tokens = ["-1", "0", "1e309", "nan", "inf", "1e300", '"x"', "[]", "[1, 2, 3]", "{}",
              "true", "-0.0", "18446744073709551616", '"ball"', "[[0, 0]]", "=", "[["]
    lines0 = scenario.DEFAULT_SCENARIO.splitlines()
    handled = total = 0
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "s.toml")
        for _ in range(500 * SCALE):
            lines = list(lines0)
            for _ in range(int(rng.integers(1, 4))):
                i = int(rng.integers(0, len(lines)))
                op = int(rng.integers(0, 4))
                if op == 0 and "=" in lines[i]:
                    lines[i] = lines[i].split("=", 1)[0] + "= " + str(rng.choice(tokens))
                elif op == 1:
                    del lines[i]
                elif op == 2:
                    lines.insert(i, lines[i])
                else:
                    j = int(rng.integers(0, len(lines[i]) + 1))
                    lines[i] = lines[i][:j] + str(rng.choice(tokens)) + lines[i][j:]
                if not lines:
                    break
            with open(path, "w", encoding="utf-8") as f:
                f.write("\\n".join(lines))
            total += 1
            try:
                s = sp.load_scenario(path)
                handled += int(isinstance(s, sp.Scenario))
            except sp.ScenarioError as err:
                handled += int("\\n" not in str(err))
    report(handled, total)
    """


# --- signals ------------------------------------------------------------------------------------

_SIGNAL = """
    obj = {setup}
    has_solution = isinstance(obj, sp.Planner) and obj.report.samples > 0
    starts = sp.sample_starts(obj, 4000, seed=0) if has_solution else None
    t = interrupt_after({delay})
    start = time.perf_counter()
    try:
        {call}
        raise SystemExit("not interrupted")
    except KeyboardInterrupt:
        latency = time.perf_counter() - start - {delay}
    t.join()
    {after}
    assert latency < 0.5, f"latency {{latency:.2f}} s"
"""

for name, setup, call, after, delay in [
    ("SIGINT in solve", "planner()", "obj.solve(max_samples=10**6)",
     "assert obj.solve(max_samples=obj.report.samples + 1).samples > 0", 0.5),
    ("SIGINT in Estimator.fit (n = 1500)", "sp.Estimator()",
     "x = np.random.default_rng(0).uniform(0, 1, (1500, 2)); obj.fit(x, np.sin(x[:, 0]))",
     "obj.fit(np.linspace(0, 1, 30)[:, None], np.linspace(0, 1, 30))", 0.3),
    ("SIGINT in a query of 4e6 states", "solved(3000)",
     "obj.time_to_goal(np.random.default_rng(0).uniform(0, 1, (4_000_000, 2)))",
     "assert np.isfinite(obj.time_to_goal([0.1, 0.1]))", 0.3),
    ("SIGINT in monte_carlo", "solved(3000)",
     "sp.monte_carlo(obj, starts, 'adversarial')",
     "assert np.isfinite(obj.time_to_goal([0.1, 0.1]))", 0.3),
]:
    probe("signals", name)(_SIGNAL.format(setup=setup, call=call, after=after, delay=delay))


# --- threads ------------------------------------------------------------------------------------


@probe("threads", "queries from another thread during a solve")
def _():
    """
    p = planner()
    out, errors = [], []
    solver = threading.Thread(target=lambda: p.solve(max_samples=7594))
    solver.start()
    while solver.is_alive():
        try:
            n = len(p.sample_times)
            t = p.time_to_goal([[0.1, 0.1], [0.9, 0.2]])
            if len(p.sample_times) == n and n:
                out.append((n, t))
        except sp.NotFittedError:
            pass
        except BaseException as e:
            errors.append(repr(e))
        time.sleep(0.01)
    solver.join()
    handled = total = 0
    for n in sorted({n for n, _ in out}):
        total += 1
        ref = planner()
        ref.solve(max_samples=n)
        t = next(t for m, t in out if m == n)
        handled += int(np.array_equal(t, ref.time_to_goal([[0.1, 0.1], [0.9, 0.2]])))
    report(handled, total + len(errors), "; ".join(errors[:2]))
    """


@probe("threads", "the progress callback queries")
def _():
    """
    p = planner()
    seen = []
    p.solve(max_samples=5063, callback=lambda r: seen.append(
        (r.samples, p.time_to_goal([0.1, 0.1]) if r.samples else None)))
    handled = 0
    for n, t in seen:
        if not n:
            handled += 1
            continue
        ref = planner()
        ref.solve(max_samples=n)
        handled += int(t == ref.time_to_goal([0.1, 0.1]))
    report(handled, len(seen))
    """


@probe("threads", "four threads query while one solves")
def _():
    """
    p = planner()
    p.solve(max_samples=1000)
    errors, reads = [], []
    stop = threading.Event()
    def reader():
        pts = np.random.default_rng(0).uniform(0, 1, (200, 2))
        while not stop.is_set():
            try:
                p.time_to_goal(pts); p.control(pts); p.report; pickle.dumps(p)
                reads.append(1)
            except BaseException as e:
                errors.append(repr(e))
            time.sleep(0.01)
    threads = [threading.Thread(target=reader) for _ in range(4)]
    [t.start() for t in threads]
    p.solve(max_samples=5063)
    stop.set()
    [t.join() for t in threads]
    assert reads and not errors, errors[:2]
    """


@probe("threads", "a second solve during a solve", "PlannerBusyError")
def _():
    """
    p = planner()
    started = threading.Event()
    t = threading.Thread(target=lambda: p.solve(time_limit_secs=2.0,
                                                callback=lambda r: started.set()))
    t.start()
    started.wait(30)
    try:
        p.solve(max_samples=2000)
    finally:
        t.join()
    """


# --- magnitudes ---------------------------------------------------------------------------------

for name, expect, code in [
    ("time_limit_secs=1e20", None, "assert planner().solve(max_samples=1000, "
                                   "time_limit_secs=1e20).status == 'converged'"),
    ("time_limit_secs=1e300", None, "planner().solve(max_samples=1000, time_limit_secs=1e300)"),
    ("max_samples=10**9 within 1 s", None,
     "t = time.perf_counter(); planner().solve(max_samples=10**9, time_limit_secs=1.0)\n"
     "assert time.perf_counter() - t < 3.0"),
    ("max_samples=2**70", "OverflowError", "planner().solve(max_samples=2**70)"),
    ("seed 2**64 - 1", None, "planner(seed=2**64 - 1).solve(max_samples=1000)"),
    ("seed 2**64", "OverflowError", "planner(seed=2**64)"),
    ("coordinates 1e300", "InvalidParameterError", "sp.World(lower=[0, 0], upper=[1e300, 1e300])"),
    ("a 1e-12 wide workspace at 1", "InvalidParameterError",
     "sp.World(lower=[1, 1], upper=[1 + 1e-12, 2])"),
    ("a world scaled by 1e6", None,
     "w = sp.World(lower=[0, 0], upper=[1e6, 1e6])\n"
     "p = sp.Planner(w, sp.SingleIntegrator(max_speed=1e6), sp.Ball([8e5, 8e5], 1e5))\n"
     "p.solve(max_samples=1000); assert np.isfinite(p.time_to_goal([1e5, 1e5]))"),
    ("query at 1e308", None, "assert solved().time_to_goal([1e308, 1e308]) == float('inf')"),
    ("initial_samples=10**12 within 1 s", None,
     "t = time.perf_counter()\n"
     "r = planner(initial_samples=10**12).solve(max_samples=10**12, time_limit_secs=1.0)\n"
     "assert r.status == 'time_limit' and time.perf_counter() - t < 3.0"),
    ("disturbance_directions=10**6", "InvalidParameterError",
     "planner(disturbance_directions=10**6)"),
    ("max_probes=10**12", "InvalidParameterError", "planner(max_probes=10**12)"),
    ("estimator data of 1e200", None,
     "x = np.linspace(0, 1, 30)[:, None]\n"
     "try:\n"
     "    e = sp.Estimator().fit(x, 1e200 * np.sin(3 * x[:, 0]))\n"
     "    assert np.isfinite(e.predict(x)).all()\n"
     "except (sp.InvalidParameterError, sp.SingularDataError):\n"
     "    pass"),
]:
    probe("magnitudes", name, expect)(code)


# --- the runner ---------------------------------------------------------------------------------

WRAP = """
{prelude}
try:
{code}
    outcome = None
except BaseException as err:
    outcome = err
expect = {expect!r}
if expect is None:
    if outcome is None or isinstance(outcome, SystemExit) and outcome.code in (None, 0):
        pass
    else:
        report(0, 1, f"{{type(outcome).__name__}}: {{outcome}}"[:160])
        sys.exit(0)
    if not REPORTED:
        report(1, 1)
else:
    cls = getattr(sp, expect, None) or getattr(__builtins__, expect)
    if isinstance(outcome, cls) and type(outcome).__name__ != "PanicException":
        report(1, 1)
    else:
        got = "no exception" if outcome is None else f"{{type(outcome).__name__}}: {{outcome}}"
        report(0, 1, f"expected {{expect}}, got {{got}}"[:160])
"""


def run(group, name, expect, code, seed, scale, timeout):
    body = textwrap.indent(code.strip() or "pass", "    ")
    source = WRAP.format(prelude=PRELUDE.format(seed=seed, scale=scale), code=body, expect=expect)
    try:
        done = subprocess.run([sys.executable, "-c", source], capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return 0, 1, f"hung past {timeout} s"
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        tail = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return 0, 1, f"exit {done.returncode}: {tail}"[:160]
    counts = [json.loads(line) for line in lines]
    handled = sum(c["handled"] for c in counts)
    total = sum(c["total"] for c in counts)
    return handled, total, "; ".join(c["note"] for c in counts if c["note"])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scale", type=int, default=1, help="multiplies the mutated files")
    parser.add_argument("--only", choices=["inputs", "files", "signals", "threads",
                                           "magnitudes"])
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per probe")
    args = parser.parse_args()
    rows = {}
    started = time.perf_counter()
    for group, name, expect, code in PROBES:
        if args.only and group != args.only:
            continue
        handled, total, note = run(group, name, expect, code, args.seed, args.scale, args.timeout)
        rows.setdefault(group, []).append((name, handled, total, note))
        flag = "" if handled == total else "  <-- NOT HANDLED"
        print(f"  {group:<10} {name:<45} {handled:>5}/{total:<5}{flag} {note}", flush=True)
    print()
    print("| group | probes | cases | handled | not handled |")
    print("|---|---:|---:|---:|---:|")
    for group, items in rows.items():
        cases = sum(t for _, _, t, _ in items)
        handled = sum(h for _, h, _, _ in items)
        print(f"| {group} | {len(items)} | {cases} | {handled} | {cases - handled} |")
    bad = [(g, n, note) for g, items in rows.items() for n, h, t, note in items if h != t]
    for group, name, note in bad:
        print(f"\nnot handled ({group}): {name}: {note}")
    print(f"\n{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
