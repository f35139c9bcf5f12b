"""Coverage of the learned disturbance sets under well- and misspecified truths.

For each truth and data design, fits ``safeplan.Estimator`` to noisy samples and checks the
sets ``Estimator.disturbance_boxes`` (intersected with the prior ball ``|d| ≤ R``) at the
covered nodes of a 41 x 41 grid against the true disturbance, for two rules:

* ``before``: the uncalibrated rule the library shipped first (``calibrate=False`` and a
  coverage radius of a quarter of the bandwidth): the simultaneous band widened by ``L δ``;
* ``after``: the default rule (coverage radius capped at three data spacings, conformal factor
  from the leave-one-out residuals, local leave-one-out widening).

Reported per truth: ``miss`` the fraction of covered nodes where the truth is outside the set,
``any`` the fraction of replications with at least one such node (the simultaneous claim is
``any ≤ α``), ``covered`` the fraction of nodes covered, ``width`` the mean box width there.
A second table gives, for the smooth truth, ``any`` against the number of samples.

Usage: ``python benches/learned_sets.py [--reps 20]`` (about 5 minutes on two cores).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import safeplan as sp

R = 0.5
ALPHA = 0.05
GRID = np.stack(np.meshgrid(np.linspace(0, 1, 41), np.linspace(0, 1, 41), indexing="ij"),
                axis=-1).reshape(-1, 2)


def smooth(x):
    return 0.2 * np.column_stack([np.sin(2 * np.pi * x[:, 0]), np.cos(2 * np.pi * x[:, 1])])


def step(x):
    return np.column_stack([np.where(x[:, 0] > 0.5, 0.3, 0.0), np.zeros(len(x))])


def spike(x):
    r2 = ((x - [0.5, 0.5]) ** 2).sum(axis=1)
    return np.column_stack([0.35 * np.exp(-r2 / 0.03**2), np.zeros(len(x))])


TRUTHS = {
    # name: (mean, noise(rng, x) -> (n, 2))
    "smooth": (smooth, lambda rng, x: 0.01 * rng.standard_normal((len(x), 2))),
    "step": (step, lambda rng, x: 0.005 * rng.standard_normal((len(x), 2))),
    "spike": (spike, lambda rng, x: 0.005 * rng.standard_normal((len(x), 2))),
    "outliers": (smooth, lambda rng, x: 0.01 * rng.standard_normal((len(x), 2))
                 + np.where(rng.random((len(x), 1)) < 0.05, 0.3, 0.0)
                 * rng.choice([-1.0, 1.0], (len(x), 2))),
    "heavy tails": (smooth, lambda rng, x: 0.01 * rng.standard_t(2, (len(x), 2))),
    "heteroscedastic": (smooth, lambda rng, x: (0.002 + 0.05 * x[:, :1])
                        * rng.standard_normal((len(x), 2))),
}


def design(name, rng, n):
    if name == "uniform":
        return rng.random((n, 2))
    # A robot's path: a wavy line across the square, sampled at equal times.
    t = np.sort(rng.random(n))
    return np.column_stack([0.05 + 0.9 * t, 0.5 + 0.25 * np.sin(5 * t + rng.random() * 6)])


def check(est, truth, rule):
    if rule == "before":
        lo, hi, cov = est.disturbance_boxes(GRID, R, ALPHA, calibrate=False,
                                            coverage_radius=0.25 * float(np.min(est.bandwidth_)))
    elif rule == "after":
        lo, hi, cov = est.disturbance_boxes(GRID, R, ALPHA)
    else:  # the default rule without the minimum sample count (19: the conformal minimum)
        lo, hi, cov, _ = est._model.learned_sets(GRID, R, alpha=ALPHA, min_samples=19)
        cov = np.asarray(cov)
    d = truth(GRID)
    inside = ((lo - 1e-12 <= d) & (d <= hi + 1e-12)).all(axis=1) & (
        np.linalg.norm(d, axis=1) <= R + 1e-12)
    miss = (~inside & cov)
    return miss.sum(), cov.sum(), float((hi - lo)[cov].mean()) if cov.any() else float("nan")


def campaign(truth_name, design_name, n, seed, rules=("before", "after")):
    rng = np.random.default_rng(seed)
    mean, noise = TRUTHS[truth_name]
    x = design(design_name, rng, n)
    y = mean(x) + noise(rng, x)
    est = sp.Estimator().fit(x, y)
    return {rule: check(est, mean, rule) for rule in rules}


def summary(rows, rule):
    miss = sum(r[rule][0] for r in rows)
    cov = sum(r[rule][1] for r in rows)
    anymiss = np.mean([r[rule][0] > 0 for r in rows])
    width = np.nanmean([r[rule][2] for r in rows])
    return miss / max(cov, 1), anymiss, cov / (len(rows) * len(GRID)), width


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--reps", type=int, default=20)
    args = parser.parse_args()
    started = time.monotonic()
    print(f"R = {R}, alpha = {ALPHA}, {args.reps} replications, 41 x 41 nodes")
    print("| design | truth | n | before: miss / any / covered / width "
          "| after: miss / any / covered / width |")
    print("| --- | --- | --- | --- | --- |")
    for design_name, n in (("uniform", 200), ("path", 60)):
        for truth_name in TRUTHS:
            rows = [campaign(truth_name, design_name, n, seed) for seed in range(args.reps)]
            cells = []
            for rule in ("before", "after"):
                miss, anymiss, cov, width = summary(rows, rule)
                cells.append(f"{100 * miss:.2f} % / {100 * anymiss:.0f} % / "
                             f"{100 * cov:.1f} % / {width:.3f}")
            print(f"| {design_name} | {truth_name} | {n} | {cells[0]} | {cells[1]} |", flush=True)
    print()
    print("| design | n | after, no minimum: miss / any / covered |")
    print("| --- | --- | --- |")
    for design_name in ("path", "uniform"):
        for n in (20, 25, 30, 40, 60):
            rows = [campaign("smooth", design_name, n, 1000 + seed, ("unlimited",))
                    for seed in range(args.reps)]
            miss, anymiss, cov, _ = summary(rows, "unlimited")
            print(f"| {design_name} | {n} | {100 * miss:.2f} % / {100 * anymiss:.0f} % / "
                  f"{100 * cov:.1f} % |", flush=True)
    print(f"\n{time.monotonic() - started:.0f} s")


if __name__ == "__main__":
    main()
