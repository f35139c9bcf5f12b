"""Campaigns: the file format, the table, restarts, failing tasks, and each backend."""

import math

import numpy as np
import pytest

import safeplan as sp
from safeplan.app import campaign_tasks
from safeplan.app.campaign import read_results
from safeplan.app.cli import main

SMALL = """
[campaign]
task = "rollouts"
seeds = 2
starts = 3
max_samples = 1000
adversaries = ["field", "vertex-0", "obstacle-seeking"]
[options]
scheme = ["nearest", "barycentric"]
"""


def small():
    return sp.parse_campaign(SMALL)


@pytest.mark.parametrize("text, fragment", [
    ("[campaign]\nstart = 3\n", "unknown key 'start'; did you mean 'starts'?"),
    ("[campaign]\ntask = 'fly'\n", "task must be 'rollouts' or 'learning'"),
    ("[campaign]\nseeds = 0\n", "seeds must be at least 1"),
    ("[campaign]\nseeds = [1, 1]\n", "distinct"),
    ("[campaign]\nscenarios = ['missing.toml']\n", "cannot read"),
    ("[campaign]\nadversaries = ['vertx']\n", "did you mean 'vertex'?"),
    ("[campaign]\n[options]\nschem = ['nearest']\n", 'unknown option "schem"'),
    ("[campaign]\n[options]\nguarantee = ['prior']\n", "learning tasks only"),
    ("[campaign]\ntask = 'learning'\n[options]\nsets = ['balls']\n", "sets must be one of"),
    ("[campaing]\n", "unknown section"),
])
def test_malformed_campaigns_name_the_key(text, fragment):
    with pytest.raises(sp.ScenarioError) as info:
        sp.parse_campaign(text, "c.toml")
    assert fragment in str(info.value) and str(info.value).startswith("c.toml: ")


def test_scenario_paths_are_relative_to_the_campaign_file(tmp_path):
    (tmp_path / "sc.toml").write_text(sp.app.scenario.DEFAULT_SCENARIO, encoding="utf-8")
    (tmp_path / "c.toml").write_text("[campaign]\nscenarios = ['sc.toml', 'default']\n",
                                     encoding="utf-8")
    c = sp.load_campaign(tmp_path / "c.toml")
    assert [name for name, _ in c.scenarios] == ["sc.toml", "default"]
    # Task ids are stable (a restart finds its tasks) and distinct per task.
    ids = [t["task_id"] for t in c.tasks()]
    assert ids == [t["task_id"] for t in sp.load_campaign(tmp_path / "c.toml").tasks()]
    assert len(set(ids)) == 2


def test_a_campaign_writes_one_row_per_rollout_and_a_restart_skips_done_tasks(tmp_path):
    c = small()
    first = sp.campaign(c, tmp_path, backend="serial", progress=False)
    assert (first.tasks, first.ran, first.skipped, first.failed) == (4, 4, 0, 0)
    # 4 tasks x 3 adversaries x 3 starts, with the task's parameters on each row.
    assert len(first.rows) == 36
    assert {r["scheme"] for r in first.rows} == {"nearest", "barycentric"}
    assert {r["adversary"] for r in first.rows} == {"field", "vertex-0", "obstacle-seeking"}
    for r in first.rows:
        assert isinstance(r["reached"], bool) and isinstance(r["seed"], int)
        assert r["error"] == "" and math.isfinite(r["certified_time"])
    # Every certified start reaches the goal (a certificate), and the summary counts them.
    assert all(r["reached"] and not r["collided"] for r in first.rows)
    assert sum(s["runs"] for s in first.summary) == 36
    for name in ("results.csv", "summary.csv", "summary.png", "report.md"):
        assert (tmp_path / name).stat().st_size > 0
    again = sp.campaign(c, tmp_path, backend="serial", progress=False)
    assert (again.ran, again.skipped) == (0, 4)
    assert len(read_results(again.table)) == 36
    # A campaign of other columns refuses the table instead of mixing it.
    other = sp.parse_campaign(SMALL.replace("scheme", "theta").replace(
        '["nearest", "barycentric"]', "[0.5]"))
    with pytest.raises(sp.InvalidParameterError, match="another campaign"):
        sp.campaign(other, tmp_path, backend="serial", progress=False)


def test_a_failing_task_is_recorded_and_the_campaign_goes_on(tmp_path, monkeypatch):
    real = campaign_tasks._rollouts

    def flaky(task):
        if task["seed"] == 1 and task["options"]["scheme"] == "nearest":
            raise RuntimeError("boom")
        return real(task)

    monkeypatch.setattr(campaign_tasks, "_rollouts", flaky)
    result = sp.campaign(small(), tmp_path, backend="serial", progress=False)
    errors = [r for r in result.rows if r["error"]]
    assert result.failed == 1 and len(errors) == 1
    assert errors[0]["seed"] == 1 and "RuntimeError: boom" in errors[0]["error"]
    assert errors[0]["reached"] is None
    assert len(result.rows) == 1 + 27


def test_processes_and_ray_give_the_serial_rows(tmp_path):
    serial = sp.campaign(small(), tmp_path / "serial", backend="serial", progress=False)
    key = lambda r: (r["task_id"], r["adversary"], r["start_index"])  # noqa: E731
    want = {key(r): (r["time_to_goal"], r["certified_time"], r["reached"]) for r in serial.rows}
    for backend in ("processes", "ray"):
        got = sp.campaign(small(), tmp_path / backend, backend=backend, workers=2,
                          progress=False)
        assert got.backend == backend and got.ran == 4
        assert {key(r): (r["time_to_goal"], r["certified_time"], r["reached"])
                for r in got.rows} == want


def test_a_learning_campaign_has_one_row_per_episode(tmp_path):
    c = sp.parse_campaign("""
[campaign]
task = "learning"
episodes = 2
max_samples = 2000
[options]
guarantee = ["prior", "confidence"]
""")
    result = sp.campaign(c, tmp_path, backend="serial", progress=False)
    assert len(result.rows) == 4 and result.failed == 0
    assert {(r["guarantee"], r["episode"]) for r in result.rows} == {
        (g, e) for g in ("prior", "confidence") for e in (1, 2)}
    assert not any(r["collided"] for r in result.rows)
    assert all(r["time_to_goal"] <= r["guaranteed_time"] for r in result.rows)


def test_bad_backend_and_workers(tmp_path):
    with pytest.raises(sp.InvalidParameterError, match="backend"):
        sp.campaign(small(), tmp_path, backend="mpi")
    with pytest.raises(sp.InvalidParameterError, match="workers"):
        sp.campaign(small(), tmp_path, workers=0)


def test_the_command_line_runs_a_campaign(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text(SMALL.replace("seeds = 2", "seeds = 1"), encoding="utf-8")
    assert main(["campaign", str(path), "--out", str(tmp_path / "out"),
                 "--backend", "serial"]) == 0
    assert "2 tasks (2 run on serial" in capsys.readouterr().out
    assert main(["campaign", str(tmp_path / "missing.toml")]) == 1


def test_plot_campaign_draws_both_kinds():
    from safeplan.plotting import plot_campaign

    rows = [{"scenario": "a", "adversary": "field", "runs": 4, "errors": 0, "collisions": 1,
             "exits": 0, "mean_time": 1.0, "reached": 3, "failures": 1, "over_time": 0,
             "max_time_ratio": 0.9}]
    fig = plot_campaign(rows)
    assert len(fig.axes) == 2
    learning = [{"scenario": "a", "episode": e, "runs": 1, "errors": 0, "collisions": 0,
                 "exits": 0, "mean_time": t, "failed_claims": 0, "mean_guaranteed_time": 2.0}
                for e, t in ((1, 1.5), (2, 1.2))]
    fig = plot_campaign(learning, task="learning")
    assert np.allclose(fig.axes[0].lines[0].get_ydata(), [1.5, 1.2])
    with pytest.raises(ValueError):
        plot_campaign([], task="rollouts")
