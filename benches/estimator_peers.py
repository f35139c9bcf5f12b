"""Speed of ``sp.Estimator`` against scikit-learn at fixed hyper-parameters.

The estimator is described in docs/design.md, "Estimator".

Usage::

    python benches/estimator_peers.py                          # n = 2000
    python benches/estimator_peers.py --n 500 1000 2000 --json peers.json
    python benches/estimator_peers.py --n 500 --no-tuning      # skip the tuning rows

Data: ``n`` training inputs uniform in ``[0, 1]²`` and ``--m`` (default 2000) new points, both
from ``numpy.random.default_rng(--seed)``; ``y = sin(2π x₁) cos(π x₂) + 0.05 ε``. Fixed
hyper-parameters ``σ = --sigma`` (0.2) and ``γ = --gamma`` (100), the same model in every
library: the kernel ``exp(-|x-z|²/σ²) = exp(-|x-z|²/(2ℓ²))`` with ``ℓ = σ/√2``, and LS-SVM's
``γ`` is the inverse of the Gaussian process's noise variance and of kernel ridge's ``alpha``.

Timed (median wall time of ``--repeat`` runs, default 3, after one untimed warm-up run), each
from scratch:

* ``sp``: ``sp.Estimator(regularization=γ, bandwidth=σ).fit(X, y)`` then
  ``confidence_interval(Xt)``; also the two parts alone (``sp fit``, and ``sp CI`` on the
  fitted model). With ``(γ, σ)`` both given the bias pilot reuses them (``pilot="tuned"`` does
  so by design, see ``PilotBandwidth::Tuned``), but the heteroscedastic variance model is
  still tuned by leave-one-out inside ``fit``, as in normal use; ``sp homo``
  (``heteroscedastic=False``, one constant noise variance, fit + CI) leaves that out;
* ``GPR``: ``GaussianProcessRegressor(kernel=RBF(ℓ, "fixed") + WhiteKernel(1/γ, "fixed"),
  optimizer=None).fit(X, y)`` then ``predict(Xt, return_std=True)``;
* ``KRR``: ``KernelRidge(alpha=1/γ, kernel="rbf", gamma=1/σ²).fit(X, y)`` then
  ``predict(Xt)`` (no intervals).

Printed per ``n``: the times, the ratio to GPR, and two sanity checks: the largest
``|sp.predict - GPR mean|`` over ``Xt`` (the same kernel system except for LS-SVM's bias
term ``b``, also printed) and the mean 95 % half-widths of sp's confidence interval and of
GPR's band for the latent function, ``1.96 sqrt(std² - 1/γ)`` (``return_std`` includes the
WhiteKernel noise). Then, unless ``--no-tuning``, the cost of ``sp.Estimator().fit`` with
``(γ, σ)`` tuned by closed-form leave-one-out at ``--tune-n`` (300, 1000, 2000) points, with
the chosen ``σ`` and ``γ``.

Threads: every library uses its default (safeplan: rayon and faer; scikit-learn: OpenBLAS).
On a loaded machine oversubscribed BLAS threads distort the times badly; for a like-for-like
single-thread comparison run with
``OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 RAYON_NUM_THREADS=1`` (printed in the footer).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from typing import Any, Callable

import numpy as np

import safeplan as sp

NOISE = 0.05
Z = 1.959963984540054


def field(x: np.ndarray) -> np.ndarray:
    """The smooth test function on ``[0, 1]²``."""
    return np.sin(2.0 * math.pi * x[:, 0]) * np.cos(math.pi * x[:, 1])


def data(n: int, m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(size=(n, 2))
    y = field(x) + NOISE * rng.standard_normal(n)
    xt = rng.uniform(size=(m, 2))
    return x, y, xt


def timed(run: Callable[[], Any], repeat: int, warm_up: bool = True) -> tuple[float, Any]:
    """Median wall time of ``repeat`` calls after one untimed warm-up call, and the last result.

    The warm-up keeps one-time costs out of every library's figure alike: thread pools starting,
    the allocator growing, and the previous library's BLAS threads still spinning.
    """
    times = []
    out = run() if warm_up else None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def run_n(n: int, m: int, sigma: float, gamma: float, repeat: int, seed: int) -> dict:
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, WhiteKernel
    from sklearn.kernel_ridge import KernelRidge

    x, y, xt = data(n, m, seed)

    def sp_run(**options: Any) -> Callable[[], Any]:
        def run() -> Any:
            est = sp.Estimator(regularization=gamma, bandwidth=sigma, **options).fit(x, y)
            lo, hi = est.confidence_interval(xt)
            return est, lo, hi

        return run

    def gpr_run() -> Any:
        kernel = RBF(length_scale=sigma / math.sqrt(2.0), length_scale_bounds="fixed")
        kernel = kernel + WhiteKernel(noise_level=1.0 / gamma, noise_level_bounds="fixed")
        gpr = GaussianProcessRegressor(kernel=kernel, optimizer=None).fit(x, y)
        return gpr.predict(xt, return_std=True)

    def krr_run() -> Any:
        krr = KernelRidge(alpha=1.0 / gamma, kernel="rbf", gamma=1.0 / sigma**2).fit(x, y)
        return krr.predict(xt)

    t_sp, (est, lo, hi) = timed(sp_run(), repeat)
    t_fit, _ = timed(lambda: sp.Estimator(regularization=gamma, bandwidth=sigma).fit(x, y), repeat)
    t_ci, _ = timed(lambda: est.confidence_interval(xt), repeat)
    t_homo, _ = timed(sp_run(heteroscedastic=False), repeat)
    t_gpr, (g_mean, g_std) = timed(gpr_run, repeat)
    t_krr, k_mean = timed(krr_run, repeat)
    pred = est.predict(xt)
    latent = Z * np.sqrt(np.maximum(g_std**2 - 1.0 / gamma, 0.0))
    return {
        "n": n,
        "m": m,
        "secs": {
            "sp": t_sp,
            "sp_fit": t_fit,
            "sp_ci": t_ci,
            "sp_homoscedastic": t_homo,
            "gpr": t_gpr,
            "krr": t_krr,
        },
        "max_abs_diff_sp_gpr": float(np.max(np.abs(pred - g_mean))),
        "max_abs_diff_sp_krr": float(np.max(np.abs(pred - k_mean))),
        "max_abs_diff_gpr_krr": float(np.max(np.abs(g_mean - k_mean))),
        "intercept": float(est.intercept_),
        "sp_ci_halfwidth": float(np.mean(hi - lo) / 2.0),
        "gpr_latent_halfwidth": float(np.mean(latent)),
        "rmse_sp_centre": float(np.sqrt(np.mean((0.5 * (lo + hi) - field(xt)) ** 2))),
        "rmse_gpr": float(np.sqrt(np.mean((g_mean - field(xt)) ** 2))),
        "hyperparameters": est.hyperparameters_,
    }


def run_tuning(n: int, m: int, repeat: int, seed: int) -> dict:
    x, y, _ = data(n, m, seed)
    secs, est = timed(lambda: sp.Estimator().fit(x, y), repeat, warm_up=False)
    return {
        "n": n,
        "secs": secs,
        "sigma": float(est.bandwidth_),
        "gamma": float(est.regularization_),
        "hyperparameters": est.hyperparameters_,
    }


def thread_info() -> str:
    try:
        from threadpoolctl import threadpool_info

        pools = {f"{p['internal_api']}:{p['num_threads']}" for p in threadpool_info()}
        return ", ".join(sorted(pools))
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        return "unknown"


def env_threads() -> str:
    names = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "RAYON_NUM_THREADS")
    return " ".join(f"{k}={os.environ.get(k, 'unset')}" for k in names)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[2000], help="training sizes")
    parser.add_argument("--m", type=int, default=2000, help="new points (default 2000)")
    parser.add_argument("--sigma", type=float, default=0.2, help="bandwidth σ (default 0.2)")
    parser.add_argument("--gamma", type=float, default=100.0, help="regularisation γ (100)")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs, median (default 3)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tune-n", type=int, nargs="+", default=[300, 1000, 2000])
    parser.add_argument("--tune-repeat", type=int, default=1, help="timed tuning runs (1)")
    parser.add_argument("--no-tuning", action="store_true", help="skip the tuning rows")
    parser.add_argument("--json", metavar="PATH", help="also write every number to PATH")
    args = parser.parse_args(argv)

    import sklearn

    rows = []
    for n in args.n:
        rows.append(run_n(n, args.m, args.sigma, args.gamma, args.repeat, args.seed))
        print(f"  n = {n} done", file=sys.stderr, flush=True)
    tuning = []
    if not args.no_tuning:
        for n in args.tune_n:
            tuning.append(run_tuning(n, args.m, args.tune_repeat, args.seed))
            print(f"  tuning n = {n} done", file=sys.stderr, flush=True)

    print(
        f"Fixed σ = {args.sigma}, γ = {args.gamma}; fit + intervals at m = {args.m} new points; "
        f"median of {args.repeat} runs (seconds)"
    )
    head = (
        f"{'n':>6} {'sp':>8} {'sp fit':>8} {'sp CI':>8} {'sp homo':>8} {'GPR':>8} {'KRR':>8} "
        f"{'sp/GPR':>7} {'max|sp-GPR|':>12} {'b':>8} {'hw sp':>7} {'hw GPR':>7}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        s = r["secs"]
        print(
            f"{r['n']:>6} {s['sp']:8.3f} {s['sp_fit']:8.3f} {s['sp_ci']:8.3f} "
            f"{s['sp_homoscedastic']:8.3f} {s['gpr']:8.3f} {s['krr']:8.3f} "
            f"{s['sp'] / s['gpr']:7.2f} {r['max_abs_diff_sp_gpr']:12.2e} {r['intercept']:8.4f} "
            f"{r['sp_ci_halfwidth']:7.4f} {r['gpr_latent_halfwidth']:7.4f}"
        )
    print(
        "sp = sp fit + sp CI; sp homo: heteroscedastic=False; b: LS-SVM bias term; "
        "hw: mean 95 % half-width (sp CI; GPR latent band)"
    )
    if tuning:
        print()
        print("Tuning: sp.Estimator().fit with (γ, σ) chosen by closed-form leave-one-out")
        head = f"{'n':>6} {'fit s':>8} {'σ':>8} {'γ':>10}"
        print(head)
        print("-" * len(head))
        for t in tuning:
            print(f"{t['n']:>6} {t['secs']:8.2f} {t['sigma']:8.4f} {t['gamma']:10.3e}")
    print(
        f"\n{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average "
        f"{os.getloadavg()[0]:.1f}; scikit-learn {sklearn.__version__}, NumPy {np.__version__}; "
        f"threads {thread_info()}; {env_threads()}"
    )
    if args.json:
        meta = {
            "command": " ".join([os.path.basename(sys.argv[0]), *sys.argv[1:]]),
            "sigma": args.sigma,
            "gamma": args.gamma,
            "m": args.m,
            "repeat": args.repeat,
            "seed": args.seed,
            "sklearn": sklearn.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
            "extension_built": time.strftime(
                "%Y-%m-%dT%H:%M:%S", time.gmtime(os.path.getmtime(sp._core.__file__))
            ),
            "cpus": os.cpu_count(),
            "threads": thread_info(),
            "env_threads": env_threads(),
        }
        with open(args.json, "w") as fh:
            json.dump({"meta": meta, "fixed": rows, "tuning": tuning}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
