"""
A campaign: two schemes against the adversary suite
===================================================

:func:`safeplan.campaign` runs a grid of scenarios × seeds × planner options, each task a solve
and rollouts from random certified starts against the adversaries named, and writes one table
with a row per rollout. Here: the default scenario, two seeds, the nearest-sample and the
barycentric successor rules, against the constant fields at the disturbance set's vertices and
the obstacle-seeking push, run serially (``backend="ray"`` spreads the tasks over a Ray
cluster).
"""

import tempfile

import safeplan as sp
from safeplan.plotting import plot_campaign

spec = sp.parse_campaign("""
[campaign]
task = "rollouts"
seeds = 2
starts = 10
max_samples = 3000
adversaries = ["vertex", "obstacle-seeking"]
[options]
scheme = ["nearest", "barycentric"]
""")
with tempfile.TemporaryDirectory() as out:
    result = sp.campaign(spec, out, backend="serial", progress=False, figures=False)
print(f"{result.tasks} tasks, {len(result.rows)} rollouts, "
      f"{sum(r['collided'] for r in result.rows)} collisions")
fig = plot_campaign(result.summary)
