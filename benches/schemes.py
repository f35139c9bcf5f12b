"""Accuracy and safety of the successor schemes on B2 (box world) and B3 (Zermelo current).

For each scheme: mean |dT| and bias against independent ground truth (tests/groundtruth.py),
the fraction of truly reachable points claimed unreachable (FN) and, on B3, of truly
unreachable points claimed reachable (FP: the safety metric), and the solve time.

    python benches/schemes.py --n 16000 --schemes nearest igame barycentric
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

from hjpeers import parse_options  # noqa: E402

import groundtruth as gt  # noqa: E402
import safeplan as sp  # noqa: E402

GOAL = ((0.8, 0.8), 0.1)


def b2_points(rng: np.random.Generator, m: int = 3000) -> np.ndarray:
    p = rng.uniform(0, 1, (m * 3, 2))
    box = np.maximum(
        np.maximum(0.4 - p[:, 0], p[:, 0] - 0.6), np.maximum(-0.1 - p[:, 1], p[:, 1] - 0.7)
    )
    ok = (box > 0.02) & (np.abs(np.hypot(p[:, 0] - 0.8, p[:, 1] - 0.8) - 0.1) > 0.05)
    return p[ok][:m]


def b3_points(
    rng: np.random.Generator, w: tuple[float, float], r: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points at least 0.02 from the true kernel boundary and 0.05 from the goal circle."""
    q = rng.uniform(0, 1, (4000, 2))
    truth = gt.b3_time(q, center=GOAL[0], radius=GOAL[1], w=w, r=r)
    stable = np.ones(len(q), bool)
    for a in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        moved = gt.b3_time(
            q + 0.02 * np.array([np.cos(a), np.sin(a)]), center=GOAL[0], radius=GOAL[1], w=w, r=r
        )
        stable &= np.isfinite(moved) == np.isfinite(truth)
    keep = stable & (np.abs(np.hypot(q[:, 0] - 0.8, q[:, 1] - 0.8) - 0.1) > 0.05)
    return q[keep], truth[keep]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16000)
    ap.add_argument("--schemes", nargs="+", default=["nearest", "igame", "barycentric"])
    ap.add_argument("--r", type=float, default=0.3)
    ap.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a Planner keyword option, e.g. --option theta=1.0 --option max_inputs=16",
    )
    args = ap.parse_args()
    options = parse_options(args.option)
    rng = np.random.default_rng(1)
    p2 = b2_points(rng)
    t2 = gt.b2_time(p2, r=args.r)
    w = (0.9, 0.0)
    p3, t3 = b3_points(rng, w, args.r)
    goal = sp.Ball(center=GOAL[0], radius=GOAL[1])
    b2 = sp.World([0, 0], [1, 1], [sp.Box([0.4, -0.1], [0.6, 0.7])])
    b3 = sp.World([0, 0], [1, 1])
    zermelo = sp.LinearDynamics(
        A=np.zeros((2, 2)), B=np.eye(2), offset=list(w), control_set=sp.Ball([0, 0], 1.0)
    )
    print(
        f"n = {args.n}, r = {args.r}; B2: {len(p2)} points, "
        f"B3: {len(p3)} points ({np.isinf(t3).sum()} unreachable)"
    )
    print(
        f"{'scheme':12} {'world':5} {'solve s':>8} {'mean|dT|':>9} {'bias':>8} {'FN':>7} {'FP':>7}"
    )
    for scheme in args.schemes:
        for name, world, dyn, pts, truth in [
            ("B2", b2, sp.SingleIntegrator(2, 1.0), p2, t2),
            ("B3", b3, zermelo, p3, t3),
        ]:
            planner = sp.Planner(
                world,
                dyn,
                goal,
                disturbance_bound=args.r,
                scheme=scheme,
                initial_samples=args.n,
                **options,
            )
            report = planner.solve(max_samples=args.n)
            t = planner.time_to_goal(pts)
            reach = np.isfinite(truth)
            both = np.isfinite(t) & reach
            err = t[both] - truth[both]
            fn = np.mean(~np.isfinite(t[reach]))
            fp = np.mean(np.isfinite(t[~reach])) if (~reach).any() else float("nan")
            print(
                f"{scheme:12} {name:5} {report.seconds:8.2f} {np.abs(err).mean():9.4f} "
                f"{err.mean():+8.4f} {fn:7.2%} {fp:7.2%}"
            )


if __name__ == "__main__":
    main()
