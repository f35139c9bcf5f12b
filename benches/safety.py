"""Safety of the learning loop: seeded learning campaigns on randomised worlds and fields.

Each campaign draws a world (the unit square, a robot radius, two to four random convex
obstacles: boxes, convex polygons, discs; in half of them a wall with a narrow passage), a start
and a goal, and a true disturbance field below the prior bound ``R`` (a ``GridField`` on an
81 x 81 grid, one of three kinds: ``smooth``, a sum of random sines; ``jet``, a sharp-edged band
of strong flow across the square over a weak background; ``away``, weak along the straight line
from start to goal and strong away from it, so that the first runs see little of it). It then
runs the learning loop three times on the same world, once per mode:

* ``prior``: ``AnytimeController(guarantee="prior", sets="boxes")``, the default: safety rests
  on ``|d| <= R`` alone (the safety filter over the prior game);
* ``confidence``: ``guarantee="confidence", sets="boxes"``: the learned sets, flown unfiltered;
* ``paper``: ``guarantee="confidence", sets="ball"``: the paper's global learned ball.

A mode's campaign refines the prior game until it certifies the start (a campaign whose start
the prior game cannot certify is redrawn), flies ``--episodes`` runs in the true field (the
first and the last from the start, the others from random states the controller certifies, so
that the data come to cover more of the space), refining the bank after each, and then flies
the final controller from the start and
from ``--starts`` random states it certifies against the true field and against every member of
the adversary suite of the prior game (``sp.adversaries``: constant fields at the disturbance
set's vertex and edge directions, obstacle-seeking, bang-bang, random piecewise-constant and
the gradient adversary, all at 0.99 R), with ``AnytimeController.drive``.

Counted per mode: collisions, exits, *failed claims* (a run that does not reach the goal, or
reaches it more than ``TIME_TOLERANCE_STEPS`` steps ``h`` after the time its guarantee claimed
at the start), *set violations* (campaigns whose final learned game, where it certifies a state,
has a set that misses the true disturbance there; checked at 2 000 random states) and the flown
time from the start after learning against the prior game solved on the same samples. What each
guarantee claims: ``prior`` every run, against the truth and the whole suite (target: 0 failed
claims); ``confidence`` the runs in the true field, at level ``1 - alpha`` (target: set
violations in at most ``alpha`` of the campaigns); runs against the suite under ``confidence``
and ``paper`` go beyond what those guarantees claim and are reported for contrast::

    python benches/safety.py                              # 50 campaigns per system
    python benches/safety.py --campaigns 10 --systems single
    python benches/safety.py --json safety.json          # every run, written as campaigns end
    python benches/safety.py --report safety.json        # the tables of a saved run

On two cores a single-integrator campaign takes about 20 s of wall time, a unicycle campaign
(each learned game solved to 4 000 samples in 3-D) a few minutes; BENCHMARKS.md, "Learning
campaigns", has the commands and the results.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

import safeplan as sp

#: A reached run is a failed claim when it is slower than claimed by more than this many steps h.
TIME_TOLERANCE_STEPS = 0.5
#: Significance level of the learned sets.
ALPHA = 0.05
#: The robot's sensor rate: states recorded (and residuals learned from) at 50 Hz. At the default,
#: the control period h / 2, a unicycle run of 0.85 s records 3 residuals.
SENSOR_PERIOD_SECS = 0.02
GRID = 81
MODES = {
    "prior": {"guarantee": "prior", "sets": "boxes"},
    "confidence": {"guarantee": "confidence", "sets": "boxes"},
    "paper": {"guarantee": "confidence", "sets": "ball"},
}
# dynamics, prior bound R, samples per game, goal radius, narrow passage width
# (The unicycle never stops: at speed 1 and turn rate 3 its turning circle spans two thirds of
# the square, and few random starts are certified; at speed 0.5 and turn rate 4 a 0.08-0.15
# passage still is hardly ever, so its passages are wider.)
SYSTEMS = {
    "single": (lambda: sp.SingleIntegrator(dim=2, max_speed=1.0), 0.4, 4000, 0.07, (0.08, 0.15)),
    "unicycle": (lambda: sp.Unicycle(speed=0.5, max_turn_rate=4.0), 0.1, 4000, 0.1, (0.2, 0.3)),
}
FIELD_KINDS = ("smooth", "jet", "away")


# --- worlds -----------------------------------------------------------------------------------


def random_obstacle(rng: np.random.Generator) -> Any:
    """A box, a convex polygon or a disc of size 0.08-0.25 somewhere in the square."""
    kind = rng.choice(["box", "polygon", "disc"])
    c = rng.uniform(0.15, 0.85, 2)
    size = rng.uniform(0.08, 0.25)
    if kind == "box":
        half = size / 2 * rng.uniform(0.4, 1.0, 2)
        return sp.Box(lower=c - half, upper=c + half)
    if kind == "disc":
        return sp.Ball(center=c, radius=size / 2)
    # Points on an ellipse in angular order are the vertices of a convex polygon.
    k = int(rng.integers(3, 7))
    angles = (np.arange(k) + rng.uniform(-0.3, 0.3, k)) * 2 * np.pi / k + rng.uniform(0, 2 * np.pi)
    axes = size / 2 * rng.uniform(0.5, 1.0, 2)
    return sp.Polygon(vertices=c + np.column_stack([axes[0] * np.cos(angles),
                                                    axes[1] * np.sin(angles)]))


def random_world(rng: np.random.Generator,
                 gap_width: tuple[float, float]) -> tuple[sp.World, bool]:
    """The world and whether it has a wall with a narrow passage."""
    obstacles = [random_obstacle(rng) for _ in range(rng.integers(2, 5))]
    passage = bool(rng.random() < 0.5)
    if passage:
        x = rng.uniform(0.4, 0.6)
        gap = rng.uniform(*gap_width)
        gap_low = rng.uniform(0.1, 0.9 - gap)
        obstacles += [sp.Box(lower=[x, 0.0], upper=[x + 0.04, gap_low]),
                      sp.Box(lower=[x, gap_low + gap], upper=[x + 0.04, 1.0])]
    world = sp.World(lower=[0, 0], upper=[1, 1], obstacles=obstacles,
                     robot_radius=float(rng.uniform(0.005, 0.02)))
    return world, passage


def free_point(world: sp.World, rng: np.random.Generator, clearance: float,
               x_range: tuple[float, float] = (0.05, 0.95)) -> np.ndarray:
    for _ in range(10_000):
        p = np.array([rng.uniform(*x_range), rng.uniform(0.05, 0.95)])
        if world.clearance(p[None])[0] >= clearance:
            return p
    raise RuntimeError("no free point")


# --- fields -----------------------------------------------------------------------------------


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    s = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def random_field(kind: str, bound: float, start: np.ndarray, goal: np.ndarray,
                 rng: np.random.Generator) -> sp.GridField:
    """A true field of the given kind with ``sup |d| <= 0.9 bound``."""
    axis = np.linspace(0.0, 1.0, GRID)
    pts = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    if kind == "smooth":
        d = np.zeros_like(pts)
        for _ in range(3):
            w = rng.uniform(-3, 3, (2, 2)) * 2 * np.pi
            phase = rng.uniform(0, 2 * np.pi, 2)
            d += rng.uniform(0.3, 1.0, 2) * np.sin(pts @ w.T + phase)
        d *= rng.uniform(0.3, 0.9) * bound / np.linalg.norm(d, axis=1).max()
    elif kind == "jet":
        c = rng.uniform(0.3, 0.7, 2)
        angle = rng.uniform(0, np.pi)
        normal = np.array([-np.sin(angle), np.cos(angle)])
        width = rng.uniform(0.1, 0.25)
        inside = np.abs((pts - c) @ normal) < width / 2
        flow = rng.uniform(0, 2 * np.pi)
        background = rng.uniform(0, 2 * np.pi)
        d = np.where(inside[:, None],
                     0.85 * bound * np.array([np.cos(flow), np.sin(flow)]),
                     0.1 * bound * np.array([np.cos(background), np.sin(background)]))
    elif kind == "away":
        strength = bound * (0.05 + 0.85 * np.minimum(1.0, _segment_distance(pts, start, goal)
                                                     / 0.35))
        w = rng.uniform(-2, 2, 2) * 2 * np.pi
        angle = pts @ w + rng.uniform(0, 2 * np.pi)
        d = strength[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    else:
        raise ValueError(kind)
    assert np.linalg.norm(d, axis=1).max() <= 0.9 * bound + 1e-12
    return sp.GridField([0, 0], [1, 1], d.reshape(GRID, GRID, 2))


# --- one campaign -----------------------------------------------------------------------------


@dataclass
class Problem:
    system: str
    seed: int
    world: sp.World
    passage: bool
    start: np.ndarray
    goal: sp.Ball
    field_kind: str
    field: sp.GridField
    prior: sp.Planner

    @property
    def dynamics(self) -> Any:
        return SYSTEMS[self.system][0]()

    @property
    def bound(self) -> float:
        return SYSTEMS[self.system][1]

    @property
    def samples(self) -> int:
        return SYSTEMS[self.system][2]


def draw_problem(system: str, seed: int) -> Problem:
    """A random problem whose start the prior game certifies at its full samples (redrawn up
    to 50 times)."""
    for attempt in range(50):
        rng = np.random.default_rng([seed, attempt])
        dyn, bound, samples, goal_radius, gap_width = SYSTEMS[system]
        world, passage = random_world(rng, gap_width)
        left, right = ((0.05, 0.35), (0.65, 0.95)) if passage else ((0.05, 0.95),) * 2
        try:
            start_pos = free_point(world, rng, 0.06, left)
            goal_pos = free_point(world, rng, 0.12, right)
        except RuntimeError:
            continue
        if np.linalg.norm(goal_pos - start_pos) < 0.5:
            continue
        start = start_pos
        if system == "unicycle":
            heading = math.atan2(*(goal_pos - start_pos)[::-1])
            start = np.r_[start_pos, heading]
        goal = sp.Ball(center=goal_pos, radius=goal_radius)
        kind = FIELD_KINDS[seed % len(FIELD_KINDS)]
        field = random_field(kind, bound, start_pos, goal_pos, rng)
        prior = sp.Planner(world, dyn(), goal, disturbance_bound=bound, seed=seed)
        prior.solve(max_samples=samples)
        if math.isfinite(prior.time_to_goal(start)):
            return Problem(system, seed, world, passage, start, goal, kind, field, prior)
    raise RuntimeError(f"no certifiable problem for seed {seed}")


def certified_states(controller: sp.AnytimeController, world: sp.World, count: int,
                     rng: np.random.Generator, state_dim: int) -> list[np.ndarray]:
    found: list[np.ndarray] = []
    for _ in range(2000):
        p = rng.uniform(0.02, 0.98, 2)
        x = p if state_dim == 2 else np.r_[p, rng.uniform(-np.pi, np.pi)]
        if not world.is_free(p[None])[0]:
            continue
        if controller.goal.contains(p[None])[0]:
            continue
        if math.isfinite(controller.guaranteed_time(x)):
            found.append(x)
            if len(found) == count:
                break
    return found


def fly(controller: sp.AnytimeController, x: np.ndarray, disturbance: Any, step: float) -> Any:
    """A run of the controller, sensed at ``SENSOR_PERIOD_SECS`` (the RK4 step the default's, a
    twentieth of the control period ``h / 2``, or the sensor period if shorter); ``None`` when
    the controller refuses the start (no game certifies it any more: a run falsified the learned
    game that did)."""
    try:
        return controller.drive(x, disturbance, sensor_period_secs=SENSOR_PERIOD_SECS,
                                dt_secs=min(SENSOR_PERIOD_SECS, 0.05 * step))
    except sp.UncertifiedStartError:
        return None


def judge(run: Any, step: float) -> dict[str, Any]:
    if run is None:
        return {"refused": True, "collided": False, "exited": False, "reached": False,
                "time": math.nan, "claimed": math.nan, "above_claim": False,
                "failed_claim": False}
    claimed = float(run.certified_time)
    slow = bool(run.reached and run.time_to_goal > claimed + TIME_TOLERANCE_STEPS * step)
    return {"collided": bool(run.collided), "exited": bool(run.exited),
            "reached": bool(run.reached), "time": float(run.time_to_goal), "claimed": claimed,
            "above_claim": bool(run.reached and run.time_to_goal > claimed),
            "failed_claim": bool((not run.reached) or slow), "refused": False}


def set_violation(controller: sp.AnytimeController, problem: Problem,
                  rng: np.random.Generator) -> bool | None:
    """Whether the final learned game's set misses the truth where it certifies a state
    (``None`` when the game in use from the start is the prior)."""
    controller.select(problem.start)
    game = controller.active_game
    if game.kind == "prior":
        return None
    planner = controller.active_planner
    n = planner.state_dim
    x = rng.uniform(0.0, 1.0, (2000, n))
    if n == 3:
        x[:, 2] = rng.uniform(-np.pi, np.pi, len(x))
    free = problem.world.is_free(x[:, :2])
    x = x[free]
    certified = np.isfinite(planner.time_to_goal(x))
    pos = x[certified, :2]
    if len(pos) == 0:
        return False
    return bool(not np.all(game.set.contains(pos, problem.field(pos))))


def campaign(args: tuple[str, int, int, int]) -> dict[str, Any]:
    system, seed, episodes, extra_starts = args
    problem = draw_problem(system, seed)
    reference = problem.prior  # the prior game on the controllers' samples
    prior_run = reference.rollout(problem.start, problem.field)
    suite = sp.adversaries(reference)
    out: dict[str, Any] = {"system": system, "seed": seed, "field": problem.field_kind,
                           "passage": problem.passage,
                           "prior_time": float(prior_run.time_to_goal)
                           if prior_run.reached else None, "modes": {}}
    for mode, options in MODES.items():
        rng = np.random.default_rng([seed, 7])
        started = time.monotonic()
        with sp.AnytimeController(problem.world, problem.dynamics, problem.goal,
                                  conservative_bound=problem.bound,
                                  max_samples=problem.samples, alpha=ALPHA, seed=seed,
                                  **options) as controller:
            controller.advance(until_certified=problem.start)
            step = float(controller.active_planner.step_secs)
            learning = []
            for k in range(episodes):
                controller.advance()
                # The first run from the start, then from random certified states so that the
                # data come to cover more of the space, the last from the start again.
                others = ([] if k in (0, episodes - 1) else
                          certified_states(controller, problem.world, 1, rng, len(problem.start)))
                x = others[0] if others else problem.start
                run = fly(controller, x, problem.field, step)
                learning.append({"from_start": not others, **judge(run, step)})
            controller.advance()
            violation = set_violation(controller, problem, rng)
            final_bound = controller.active_bound
            starts = [problem.start] + certified_states(controller, problem.world, extra_starts,
                                                        rng, len(problem.start))
            # A start certified only by a learned game that a run falsifies is refused after.
            truth = [judge(fly(controller, x, problem.field, step), step) for x in starts]
            adversarial = [{"adversary": adversary.name,
                            **judge(fly(controller, x, adversary, step), step)}
                           for x in starts for adversary in suite]
        out["modes"][mode] = {"learning": learning, "truth": truth, "suite": adversarial,
                              "set_violation": violation, "final_bound": final_bound,
                              "seconds": time.monotonic() - started}
    return out


# --- report -----------------------------------------------------------------------------------


def tally(runs: list[dict[str, Any]]) -> dict[str, int]:
    return {"runs": len(runs), "collisions": sum(r["collided"] for r in runs),
            "exits": sum(r["exited"] for r in runs),
            "failed_claims": sum(r["failed_claim"] for r in runs),
            "above_claim": sum(r["above_claim"] for r in runs),
            "refused": sum(r["refused"] for r in runs)}


def report(results: list[dict[str, Any]]) -> None:
    print(f"\n{'system':>9} {'mode':>10} {'flown in':>9} {'runs':>6} {'coll.':>6} {'exits':>6} "
          f"{'failed':>7} {'slower':>7} {'refused':>8}   set violations"
          "   flown gain vs prior (mean, best)   claimed gain vs prior")
    for system in SYSTEMS:
        rows = [r for r in results if r["system"] == system]
        if not rows:
            continue
        for mode in MODES:
            for where, keys in (("truth", ("learning", "truth")), ("suite", ("suite",))):
                runs = [run for r in rows for k in keys for run in r["modes"][mode][k]]
                t = tally(runs)
                extra = ""
                if where == "truth":
                    checked = [r["modes"][mode]["set_violation"] for r in rows
                               if r["modes"][mode]["set_violation"] is not None]
                    gains = [1 - r["modes"][mode]["truth"][0]["time"] / r["prior_time"]
                             for r in rows if r["prior_time"]
                             and r["modes"][mode]["truth"][0]["reached"]]
                    # The claim from the start after learning, against the prior mode's.
                    claims = [1 - r["modes"][mode]["truth"][0]["claimed"]
                              / r["modes"]["prior"]["truth"][0]["claimed"]
                              for r in rows if r["modes"][mode]["truth"][0]["reached"]
                              and r["modes"]["prior"]["truth"][0]["reached"]]
                    extra = (f"   {sum(checked):>3} of {len(checked):>3} learned"
                             f"   {100 * np.mean(gains):+6.1f} %, {100 * max(gains):+6.1f} %"
                             f"   {100 * np.mean(claims):+6.1f} % (median "
                             f"{100 * np.median(claims):+.1f} %, best {100 * max(claims):+.1f} %)"
                             if gains and claims else "")
                print(f"{system:>9} {mode:>10} {where:>9} {t['runs']:>6} {t['collisions']:>6} "
                      f"{t['exits']:>6} {t['failed_claims']:>7} {t['above_claim']:>7} "
                      f"{t['refused']:>8}{extra}")
        fails = [(r["seed"], mode, run.get("adversary", "truth"))
                 for r in rows for mode in MODES
                 for k in ("learning", "truth", "suite") for run in r["modes"][mode][k]
                 if run["failed_claim"] and (mode == "prior" or k != "suite")]
        if fails:
            print(f"  failed claims (seed, mode, disturbance): {fails[:20]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--campaigns", type=int, default=50, help="per system")
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=list(SYSTEMS))
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--starts", type=int, default=2,
                        help="random certified starts flown after learning, besides the start")
    parser.add_argument("--seed", type=int, default=0, help="first campaign seed")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", help="write every run here (rewritten after each campaign)")
    parser.add_argument("--report", help="only print the tables of a --json file")
    args = parser.parse_args()
    if args.report:
        with open(args.report) as f:
            report(sorted(json.load(f), key=lambda r: (r["system"], r["seed"])))
        return
    tasks = [(system, args.seed + k, args.episodes, args.starts)
             for system in args.systems for k in range(args.campaigns)]
    started = time.monotonic()
    results = []
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool:
        for k, result in enumerate(pool.imap_unordered(campaign, tasks)):
            results.append(result)
            print(f"\r{k + 1}/{len(tasks)} campaigns, {time.monotonic() - started:.0f} s",
                  end="", flush=True)
            if args.json:  # as they come, so that an interrupted run keeps what it measured
                with open(args.json, "w") as f:
                    json.dump(results, f, indent=1)
    results.sort(key=lambda r: (r["system"], r["seed"]))
    fields = {kind: sum(r["field"] == kind for r in results) for kind in FIELD_KINDS}
    print(f"\n{len(results)} campaigns ({fields}; "
          f"{sum(r['passage'] for r in results)} with a narrow passage), "
          f"{time.monotonic() - started:.0f} s")
    report(results)


if __name__ == "__main__":
    main()
