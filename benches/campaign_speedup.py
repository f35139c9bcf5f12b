"""Speed-up of a campaign on this machine's cores against a plain loop, in one run.

A 200-task rollout campaign (the default scenario, 200 seeds; per task a solve to
``--samples`` samples and ``--starts`` rollouts against the true field and the obstacle-seeking
adversary) is run three times into fresh folders: ``serial`` (a plain loop in this process,
the solver using all cores itself), ``processes`` and ``ray`` (one single-threaded task per
core). Prints the wall time of each and its ratio to the loop, and checks that the three
tables agree row for row.

    python benches/campaign_speedup.py [--tasks 200] [--samples 2000] [--starts 4]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import safeplan as sp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=200)
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--starts", type=int, default=4)
    args = parser.parse_args()
    spec = sp.parse_campaign(f"""
[campaign]
task = "rollouts"
seeds = {args.tasks}
starts = {args.starts}
max_samples = {args.samples}
adversaries = ["field", "obstacle-seeking"]
""")
    print(f"{args.tasks} tasks, {os.cpu_count()} cores")
    tables = {}
    base = None
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("serial", "processes", "ray"):
            began = time.perf_counter()
            result = sp.campaign(spec, Path(tmp) / backend, backend=backend, progress=False,
                                 figures=False)
            wall = time.perf_counter() - began
            base = base or wall
            tables[backend] = {(r["task_id"], r["adversary"], r["start_index"]):
                               (r["time_to_goal"], r["reached"]) for r in result.rows}
            print(f"{backend:>10}: {wall:7.1f} s  speed-up {base / wall:4.2f}x  "
                  f"({len(result.rows)} rows, {result.failed} failed tasks)")
    same = tables["serial"] == tables["processes"] == tables["ray"]
    print(f"tables agree row for row: {same}")


if __name__ == "__main__":
    main()
