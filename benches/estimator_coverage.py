"""Monte Carlo coverage of ``sp.Estimator``'s 95 % intervals (docs/design.md, "Estimator").

Usage::

    python benches/estimator_coverage.py                        # 200 reps, corrected variance
    python benches/estimator_coverage.py --reps 20              # quick timing check
    python benches/estimator_coverage.py --interval-variance corrected smoother --json cov.json

Every replication ``rep`` draws its data from ``numpy.random.default_rng(seed + rep)`` and
fits ``sp.Estimator(interval_variance=v)`` with the defaults otherwise (``(γ, σ)`` tuned by
closed-form leave-one-out on the same data, tuned pilot, heteroscedastic noise model). With
several ``--interval-variance`` values each is fitted on the same data of the replication.

Problems (the LS-SVMlab demo problems of the estimator issue, plus a 2-D field):

* ``sinc``: ``x = linspace(-3, 3, 301)``, ``y = sinc(x) + 0.1 ε`` with NumPy's normalised
  ``np.sinc(x) = sin(πx)/(πx)``, the convention of the core's tests
  (``crates/safeplan-core/src/estimator/tests.rs``, which also evaluate at 101 points of
  ``[-2.5, 2.5]``, exactly this script's evaluation set for sinc).
* ``hetsin``: ``x = linspace(-5, 5, 200)`` (a fixed design, like sinc),
  ``y = sin(x) + sqrt(0.05 x² + 0.01) ε``.
* ``field2d``: ``d(x) = sin(2 x₁) cos(2 x₂)`` on ``[0, π]²``, ``n = 400`` inputs on a jittered
  20 × 20 grid (one uniform point in each cell, redrawn per replication),
  ``y = d(x) + 0.1 ε``.

Evaluation points, away from the domain edges: each axis loses ``--margin`` (default 1/12) of
its range at both ends, i.e. the inner 5/6 (sinc: ``[-2.5, 2.5]``, as in the core's tests;
hetsin: ``[-4.17, 4.17]``; field2d: ``[π/12, 11π/12]²``); 101 equispaced points in 1-D,
a 21 × 21 grid in 2-D.

Measured per problem and interval variance, at nominal 95 %:

* ``CI``: mean pointwise coverage of the true function by ``confidence_interval`` (fraction
  over points and replications);
* ``sim``: fraction of replications whose simultaneous band (``simultaneous=True``, Šidák over
  the evaluation points) covers the true function at every evaluation point;
* ``PI``: mean pointwise coverage, by ``prediction_interval``, of one fresh observation
  ``d(x) + s(x) ε'`` per evaluation point and replication;
* mean widths of the three intervals, mean wall time of ``fit`` (tuning included), and the
  medians of the tuned ``σ`` (``bandwidth_``, kernel ``exp(-|x-z|²/σ²)``) and ``γ``;
* Monte Carlo standard errors: for CI and PI the standard deviation of the per-replication
  coverages over ``sqrt(reps)`` (the points of one replication are strongly correlated),
  for sim the binomial ``sqrt(p (1 - p) / reps)``.

The issue's targets are CI in [0.90, 0.99] and PI in [0.92, 0.98]; rows outside are flagged.
A diagnosis block (the worst evaluation points, and the bias and spread of the interval centre
against the reported standard error) is printed after the table to tell bias from variance.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time

import numpy as np

import safeplan as sp

ALPHA = 0.05
Z = 1.959963984540054  # standard normal quantile at 0.975
CI_TARGET = (0.90, 0.99)
PI_TARGET = (0.92, 0.98)
PROBLEMS = ("sinc", "hetsin", "field2d")
#: Just below the default upper end of ``regularization_range`` (1e10).
GAMMA_MAX = 0.99e10


# ---------------------------------------------------------------------------------------
# Problems
# ---------------------------------------------------------------------------------------


def truth(problem: str, x: np.ndarray) -> np.ndarray:
    """The true function at the rows of ``x``."""
    if problem == "sinc":
        return np.sinc(x[:, 0])
    if problem == "hetsin":
        return np.sin(x[:, 0])
    return np.sin(2.0 * x[:, 0]) * np.cos(2.0 * x[:, 1])


def noise_sd(problem: str, x: np.ndarray) -> np.ndarray:
    """The noise standard deviation at the rows of ``x``."""
    if problem == "hetsin":
        return np.sqrt(0.05 * x[:, 0] ** 2 + 0.01)
    return np.full(x.shape[0], 0.1)


def domain(problem: str) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners of the input domain."""
    if problem == "sinc":
        return np.array([-3.0]), np.array([3.0])
    if problem == "hetsin":
        return np.array([-5.0]), np.array([5.0])
    return np.zeros(2), np.full(2, math.pi)


def design(problem: str, rng: np.random.Generator) -> np.ndarray:
    """The training inputs of one replication."""
    if problem == "sinc":
        return np.linspace(-3.0, 3.0, 301)[:, None]
    if problem == "hetsin":
        return np.linspace(-5.0, 5.0, 200)[:, None]
    cells = 20
    h = math.pi / cells
    i, j = np.meshgrid(np.arange(cells), np.arange(cells), indexing="ij")
    corner = np.stack([i.ravel(), j.ravel()], axis=1) * h
    return corner + h * rng.uniform(size=corner.shape)


def evaluation_points(problem: str, margin: float) -> np.ndarray:
    """Equispaced points of the inner part of the domain (``margin`` of each axis cut per end)."""
    lo, hi = domain(problem)
    a, b = lo + margin * (hi - lo), hi - margin * (hi - lo)
    if lo.size == 1:
        return np.linspace(a[0], b[0], 101)[:, None]
    axes = [np.linspace(a[k], b[k], 21) for k in range(lo.size)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, lo.size)


# ---------------------------------------------------------------------------------------
# Monte Carlo
# ---------------------------------------------------------------------------------------


def run_problem(
    problem: str, variances: list[str], reps: int, seed: int, margin: float, progress: bool
) -> dict:
    """All replications of one problem; per variance the summaries and per-point arrays."""
    xq = evaluation_points(problem, margin)
    fq = truth(problem, xq)
    sq = noise_sd(problem, xq)
    m = xq.shape[0]
    keys = ("ci", "sim", "pi", "ci_w", "sim_w", "pi_w", "fit_secs", "gamma", "sigma")
    per = {v: {k: np.empty(reps) for k in keys} for v in variances}
    hits = {v: np.zeros(m) for v in variances}  # pointwise CI hits over replications
    pi_hits = {v: np.zeros(m) for v in variances}
    centre = {v: np.empty((reps, m)) for v in variances}
    se = {v: np.empty((reps, m)) for v in variances}
    raw = {v: np.empty((reps, m)) for v in variances}  # predict(), without bias correction
    t_start = time.perf_counter()
    for rep in range(reps):
        rng = np.random.default_rng(seed + rep)
        x = design(problem, rng)
        y = truth(problem, x) + noise_sd(problem, x) * rng.standard_normal(x.shape[0])
        fresh = fq + sq * rng.standard_normal(m)
        for v in variances:
            t0 = time.perf_counter()
            est = sp.Estimator(interval_variance=v).fit(x, y)
            fit_secs = time.perf_counter() - t0
            lo, hi = est.confidence_interval(xq, alpha=ALPHA)
            ls, hs = est.confidence_interval(xq, alpha=ALPHA, simultaneous=True)
            lp, hp = est.prediction_interval(xq, alpha=ALPHA)
            inside = (lo <= fq) & (fq <= hi)
            inside_pi = (lp <= fresh) & (fresh <= hp)
            r = per[v]
            r["ci"][rep] = inside.mean()
            r["sim"][rep] = float(np.all((ls <= fq) & (fq <= hs)))
            r["pi"][rep] = inside_pi.mean()
            r["ci_w"][rep] = (hi - lo).mean()
            r["sim_w"][rep] = (hs - ls).mean()
            r["pi_w"][rep] = (hp - lp).mean()
            r["fit_secs"][rep] = fit_secs
            r["gamma"][rep] = float(np.min(est.regularization_))
            r["sigma"][rep] = float(np.min(est.bandwidth_))
            hits[v] += inside
            pi_hits[v] += inside_pi
            centre[v][rep] = 0.5 * (lo + hi)
            se[v][rep] = (hi - lo) / (2.0 * Z)
            raw[v][rep] = est.predict(xq)
        if progress and (rep + 1) % max(1, reps // 10) == 0:
            elapsed = time.perf_counter() - t_start
            print(
                f"  {problem}: {rep + 1}/{reps} reps, {elapsed:.0f} s", file=sys.stderr, flush=True
            )
    out = {}
    for v in variances:
        r = per[v]
        summary = {
            "ci": float(r["ci"].mean()),
            "ci_se": float(r["ci"].std(ddof=1) / math.sqrt(reps)) if reps > 1 else math.nan,
            "sim": float(r["sim"].mean()),
            "sim_se": float(math.sqrt(r["sim"].mean() * (1 - r["sim"].mean()) / reps)),
            "pi": float(r["pi"].mean()),
            "pi_se": float(r["pi"].std(ddof=1) / math.sqrt(reps)) if reps > 1 else math.nan,
            "ci_width": float(r["ci_w"].mean()),
            "sim_width": float(r["sim_w"].mean()),
            "pi_width": float(r["pi_w"].mean()),
            "fit_secs": float(r["fit_secs"].mean()),
            "sigma_median": float(np.median(r["sigma"])),
            "gamma_median": float(np.median(r["gamma"])),
            "ci_rep_min": float(r["ci"].min()),
        }
        err = centre[v] - fq  # (reps, m)
        out[v] = {
            "summary": summary,
            "per_rep": {k: r[k].tolist() for k in keys},
            "points": xq.tolist(),
            "ci_hit_rate": (hits[v] / reps).tolist(),
            "pi_hit_rate": (pi_hits[v] / reps).tolist(),
            "centre_bias": err.mean(axis=0).tolist(),
            "centre_sd": err.std(axis=0, ddof=1).tolist() if reps > 1 else [math.nan] * m,
            "raw_bias": (raw[v] - fq).mean(axis=0).tolist(),
            "mean_se": se[v].mean(axis=0).tolist(),
        }
    return out


# ---------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------


def flag(value: float, target: tuple[float, float]) -> str:
    return " " if target[0] <= value <= target[1] else "!"


def print_table(results: dict, reps: int) -> None:
    head = (
        f"{'problem':<8} {'variance':<9} {'CI':>13} {'sim':>13} {'PI':>13} "
        f"{'w CI':>6} {'w sim':>6} {'w PI':>6} {'fit s':>6} {'σ med':>7} {'γ med':>8}"
    )
    print(
        f"Nominal 0.95, {reps} replications; '!' = outside the target (CI {CI_TARGET}, "
        f"PI {PI_TARGET}); ± is the Monte Carlo standard error"
    )
    print(head)
    print("-" * len(head))
    for problem, by_var in results.items():
        for v, res in by_var.items():
            s = res["summary"]
            print(
                f"{problem:<8} {v:<9} "
                f"{s['ci']:.3f}±{s['ci_se']:.3f}{flag(s['ci'], CI_TARGET)} "
                f"{s['sim']:.3f}±{s['sim_se']:.3f}  "
                f"{s['pi']:.3f}±{s['pi_se']:.3f}{flag(s['pi'], PI_TARGET)} "
                f"{s['ci_width']:6.3f} {s['sim_width']:6.3f} {s['pi_width']:6.3f} "
                f"{s['fit_secs']:6.2f} {s['sigma_median']:7.3f} {s['gamma_median']:8.2e}"
            )


def print_diagnosis(results: dict) -> None:
    """Where the pointwise CI coverage is lowest, and whether bias or variance is to blame.

    Per evaluation point over the replications: the mean error of the interval centre
    (``bias``), its spread (``sd``) and the mean reported standard error (``se``). A centre
    that is unbiased with ``sd ≈ se`` covers at the nominal level; ``|bias|/se`` large means
    residual bias, ``sd/se > 1`` an underestimated variance.
    """
    print()
    print("Diagnosis per problem and variance: coverage over the evaluation points, and the")
    print("interval centre's error against the reported standard error (means over points)")
    for problem, by_var in results.items():
        for v, res in by_var.items():
            hit = np.asarray(res["ci_hit_rate"])
            pts = np.asarray(res["points"])
            bias = np.asarray(res["centre_bias"])
            sd = np.asarray(res["centre_sd"])
            se = np.asarray(res["mean_se"])
            raw = np.asarray(res["raw_bias"])
            worst = np.argsort(hit)[:3]
            where = ", ".join(
                f"x={np.array2string(pts[i], precision=2, separator=',')}: {hit[i]:.2f}"
                for i in worst
            )
            print(
                f"  {problem:<8} {v:<9} pointwise CI min {hit.min():.3f} / median "
                f"{np.median(hit):.3f}; per-rep CI min {res['summary']['ci_rep_min']:.2f}; "
                f"mean |bias|/se {np.mean(np.abs(bias) / se):.2f} (uncorrected fit "
                f"{np.mean(np.abs(raw) / se):.2f}); mean sd/se {np.mean(sd / se):.2f}"
            )
            print(f"           worst points {where}")
            rep_ci = np.asarray(res["per_rep"]["ci"])
            sigma = np.asarray(res["per_rep"]["sigma"])
            gamma = np.asarray(res["per_rep"]["gamma"])
            low = sigma <= np.quantile(sigma, 0.25)
            print(
                f"           CI in reps with tuned σ in the lowest quartile (≤ "
                f"{np.quantile(sigma, 0.25):.3g}) {rep_ci[low].mean():.3f}, others "
                f"{rep_ci[~low].mean():.3f}; reps with CI < 0.8: {int((rep_ci < 0.8).sum())}; "
                f"γ at the range's upper end (≥ {GAMMA_MAX:.0e}): {int((gamma >= GAMMA_MAX).sum())}"
            )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=200, help="replications (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="base seed (rep r uses seed + r)")
    parser.add_argument(
        "--problems", nargs="+", choices=PROBLEMS, default=list(PROBLEMS), help="problems to run"
    )
    parser.add_argument(
        "--interval-variance",
        nargs="+",
        choices=("corrected", "smoother"),
        default=["corrected"],
        help="interval variance(s) to compare, each fitted on the same data",
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=1.0 / 12.0,
        help="fraction of each axis dropped at both ends for evaluation (default 1/12)",
    )
    parser.add_argument("--json", metavar="PATH", help="also write every number to PATH")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)
    if args.reps < 2:
        parser.error("--reps must be at least 2")

    t0 = time.perf_counter()
    results = {}
    for problem in args.problems:
        results[problem] = run_problem(
            problem, args.interval_variance, args.reps, args.seed, args.margin, not args.quiet
        )
    wall = time.perf_counter() - t0
    print_table(results, args.reps)
    print_diagnosis(results)
    print(
        f"\nwall time {wall:.0f} s; {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}"
    )
    if args.json:
        meta = {
            "command": " ".join([os.path.basename(sys.argv[0]), *sys.argv[1:]]),
            "reps": args.reps,
            "seed": args.seed,
            "margin": args.margin,
            "wall_secs": wall,
            "safeplan": getattr(sp, "__version__", "unknown"),
            "numpy": np.__version__,
            "python": platform.python_version(),
            "extension_built": time.strftime(
                "%Y-%m-%dT%H:%M:%S", time.gmtime(os.path.getmtime(sp._core.__file__))
            ),
            "cpus": os.cpu_count(),
        }
        with open(args.json, "w") as fh:
            json.dump({"meta": meta, "results": results}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
