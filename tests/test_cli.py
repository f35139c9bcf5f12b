"""The command line, run in-process as ``safeplan.cli.main``."""

import json

import numpy as np
import pytest
from matplotlib.image import imread

from safeplan.cli import main

SUMMARY_KEYS = {
    "status", "samples", "sweeps", "epochs", "residual", "solve_secs", "value_at_start",
    "time_to_goal_at_start", "true_time_to_goal_at_start", "episodes", "bank", "collisions",
    "true_bound",
}
EPISODE_KEYS = {"disturbance_bound", "reached", "collided", "time_to_goal", "min_clearance"}


def test_demo_writes_figure_and_summary(tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(["demo", "--out", str(out), "--max-samples", "4000", "--time-limit", "60"])
    assert code == 0

    png = out / "value.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000
    image = imread(png)
    assert image.shape[0] > 300 and image.shape[1] > 300
    assert float(np.std(image[..., :3])) > 0.05  # not a blank canvas

    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["samples"] > 0
    assert len(summary["episodes"]) == 1 and EPISODE_KEYS <= summary["episodes"][0].keys()
    assert summary["true_time_to_goal_at_start"] == pytest.approx(1.40447)

    printed = capsys.readouterr().out
    assert "time to goal at start" in printed and "closed loop" in printed


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().err


def test_unknown_option_exits_with_usage_error():
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--no-such-option"])
    assert exc.value.code == 2
