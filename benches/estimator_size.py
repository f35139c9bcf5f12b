"""Size and load time of a pickled, fitted :class:`safeplan.Estimator`.

A fit keeps two smoother matrices per group of outputs (up to ``n(n + 1)/2`` numbers each);
the pickle leaves them out and refactors them on load from the training inputs and the fitted
hyperparameters. This prints, per training size, the pickle's size, the time to dump and to
load it, the time of the fit itself, and the largest difference of the intervals after the
round trip (0: bit for bit). Two fits per size: tuned (the default) on a smooth field, and a
rough one at a fixed small bandwidth (dense smoothers: a high numerical rank).

    python benches/estimator_size.py [--sizes 500 1500 3000]
"""

from __future__ import annotations

import argparse
import pickle
import time

import numpy as np

import safeplan as sp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 1500, 3000])
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'n':>6} {'fit':>7} {'MB':>8} {'dump s':>7} {'load s':>7} {'fit s':>7} {'max diff':>9}")
    for n in args.sizes:
        X = rng.uniform(0.0, 1.0, (n, 2))
        noise = 0.05 * rng.standard_normal((n, 2))
        for name, options, truth in [
            ("tuned", {}, np.c_[np.sin(3 * X[:, 0]) * X[:, 1], np.cos(2 * X[:, 1])]),
            ("rough", {"bandwidth": 0.01, "regularization": 10.0},
             np.c_[np.sin(30 * X[:, 0]), np.sign(X[:, 1] - 0.5)]),
        ]:
            t0 = time.perf_counter()
            est = sp.Estimator(**options).fit(X, truth + noise)
            t1 = time.perf_counter()
            data = pickle.dumps(est)
            t2 = time.perf_counter()
            again = pickle.loads(data)
            t3 = time.perf_counter()
            Q = rng.uniform(0.0, 1.0, (500, 2))
            diff = max(float(np.abs(np.asarray(a) - np.asarray(b)).max()) for a, b in [
                (again.predict(Q), est.predict(Q)),
                (again.confidence_interval(Q), est.confidence_interval(Q)),
                (again.prediction_interval(Q), est.prediction_interval(Q))])
            print(f"{n:>6} {name:>7} {len(data) / 1e6:>8.3f} {t2 - t1:>7.3f} {t3 - t2:>7.3f} "
                  f"{t1 - t0:>7.2f} {diff:>9.1e}")


if __name__ == "__main__":
    main()
