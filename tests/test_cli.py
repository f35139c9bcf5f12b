"""The command line, run in-process as ``safeplan.app.cli.main``: the main job end to end."""

import json

import numpy as np
import pytest
from matplotlib.image import imread

from safeplan.app.cli import main
from safeplan.app.scenario import DEFAULT_SCENARIO, DEMO_SCENARIO

EPISODE_KEYS = {"disturbance_bound", "reached", "collided", "time_to_goal", "min_clearance"}
FIGURES = ("value.png", "disturbance.png", "episodes.png")


def check_figure(path):
    """A real PNG of a readable size that is not a blank canvas."""
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 20_000
    image = imread(path)
    assert image.shape[0] > 400 and image.shape[1] > 600
    assert float(np.std(image[..., :3])) > 0.05


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    code = main(["demo", "--out", str(out)])
    assert code == 0
    return out, json.loads((out / "summary.json").read_text())


def test_demo_learns_gets_faster_and_stays_safe(demo):
    _, summary = demo
    episodes = summary["episodes"]
    assert len(episodes) == 8 and all(EPISODE_KEYS <= e.keys() for e in episodes)
    assert {"bank", "collisions", "true_bound"} <= summary.keys()
    assert summary["collisions"] == 0 and not any(e["collided"] for e in episodes)
    assert all(e["reached"] for e in episodes)
    assert summary["true_bound"] == pytest.approx(0.1, abs=1e-3)
    # The first episode flies the prior game; learned games follow, every flight under the
    # prior's guarantee and within the time it claimed.
    assert episodes[0]["game"] == "prior" and episodes[-1]["game"] == "boxes"
    assert all(e["guarantee"] == "prior" for e in episodes)
    assert all(e["time_to_goal"] <= e["guaranteed_time"] for e in episodes)
    # The gain from learning itself: the last flight against the prior game refined to the
    # same samples (measured: 1.921 s against 2.131 s, 9.9 % faster; 1.949 against 2.423 s
    # before the swept check's goal cut fell within a step's pieces, which sped the prior up).
    refined = summary["prior_refined_time_to_goal"]
    assert episodes[-1]["samples"] == 16000
    assert episodes[-1]["time_to_goal"] <= 0.95 * refined
    # Learning keeps helping after the first learned game (measured: 2.360 s, then 1.84 s at best).
    learned = [e["time_to_goal"] for e in episodes if e["game"] == "boxes"]
    assert min(learned[1:]) < learned[0]


def test_demo_monte_carlo_of_the_final_controller(demo):
    _, summary = demo
    mc = summary["monte_carlo"]
    assert mc["final"]["runs"] == 200
    assert mc["final"]["collisions"] == 0 and mc["final"]["reached"] == 200
    # Within 12 % of a game planned with the true bound (measured: 1.080).
    assert abs(mc["mean_time_ratio"] - 1.0) <= 0.12
    # The reference game is flown from every start, certified by it or not; the count of the
    # ones it certifies is its own query's.
    assert 0 <= mc["true_bound_game_certified"] <= mc["true_bound_game"]["runs"]


def test_demo_figures_and_report(demo, capsys):
    out, summary = demo
    for name in FIGURES:
        check_figure(out / name)
    report = (out / "report.md").read_text()
    for name in FIGURES:
        assert f"]({name})" in report
    assert "| episode | game | guarantee | bound in use |" in report
    # Each episode says the game it flew and the guarantee it claimed.
    for e in summary["episodes"]:
        assert f"| {e['episode']} | {e['game']} | {e['guarantee']} |" in report
        assert e["game"] in ("prior", "boxes") and e["guarantee"] == "prior"
    assert "faster than the prior game's at equal samples" in report
    assert summary["figures"] == [*FIGURES, "report.md"]


def test_run_a_scenario_file(tmp_path, capsys):
    text = DEFAULT_SCENARIO.replace("episodes = 8", "episodes = 2")
    path = tmp_path / "short.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--monte-carlo", "0"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["episodes"]) == 2 and summary["scenario"] == str(path)
    printed = capsys.readouterr().out
    assert "episode" in printed and "bound" in printed


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda t: t.replace("strength = 0.2", ""), "strength"),
        (lambda t: t.replace("strength = 0.2", 'strength = "strong"'), "strength"),
        (lambda t: t.replace('type = "vortex"', 'type = "tornado"'), "tornado"),
        (lambda t: t.replace("state = [0.1, 0.1]", "state = [0.5, 0.3]"), "collision"),
        (lambda t: t.replace("[goal]", "[gaol]"), "gaol"),
        (lambda t: t + "\n[run\n", "TOML"),
    ],
)
def test_run_rejects_malformed_scenarios_with_one_line(tmp_path, capsys, edit, fragment):
    path = tmp_path / "bad.toml"
    bad = edit(DEFAULT_SCENARIO)
    assert bad != DEFAULT_SCENARIO
    path.write_text(bad)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and fragment in err and "bad.toml" in err
    assert not (tmp_path / "out").exists()


def test_run_missing_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nowhere.toml")]) == 1
    assert "nowhere.toml" in capsys.readouterr().err


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().err


def test_unknown_option_exits_with_usage_error():
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--no-such-option"])
    assert exc.value.code == 2


def gap_scenario(max_samples):
    """The default scenario behind a wall with a 0.12 gap, started in front of the gap."""
    text = DEFAULT_SCENARIO.replace(
        '{ type = "box", lower = [0.4, -0.1], upper = [0.6, 0.7] },   # the wall',
        '{ type = "box", lower = [0.45, -0.1], upper = [0.55, 0.44] },\n'
        '  { type = "box", lower = [0.45, 0.56], upper = [0.55, 1.1] },',
    )
    text = text.replace("center = [0.8, 0.8]\nradius = 0.1", "center = [0.85, 0.5]\nradius = 0.08")
    text = text.replace("state = [0.1, 0.1]", "state = [0.1, 0.5]")
    text = text.replace("episodes = 8", "episodes = 1")
    text = text.replace("max_samples = ", f"max_samples = {max_samples} #")
    assert "0.56" in text and f"max_samples = {max_samples}" in text
    return text


def test_run_says_why_a_start_is_not_certified(tmp_path, capsys):
    """2000 samples do not certify the start in front of the gap: the run stops with the reason
    rather than fly it; with a budget of 4000 it refines, says so, and flies certified."""
    path = tmp_path / "gap.toml"
    path.write_text(gap_scenario(2000))
    assert main(["run", str(path), "--out", str(tmp_path / "a"), "--monte-carlo", "0"]) == 1
    err = capsys.readouterr().err
    assert "capture basin" in err and "2000 samples" in err and "gap.toml" in err
    path.write_text(gap_scenario(4000))
    assert main(["run", str(path), "--out", str(tmp_path / "b"), "--monte-carlo", "0"]) == 0
    printed = capsys.readouterr().out
    assert "capture basin" in printed and "refining" in printed
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    episode = summary["episodes"][0]
    assert episode["refined_to_certify"] and episode["reached"] and not episode["collided"]


@pytest.mark.parametrize(
    ("argv", "flag", "message"),
    [
        (["demo", "--episodes", "0"], "--episodes", "must be at least 1, got 0"),
        (["demo", "--episodes", "-3"], "--episodes", "must be at least 1, got -3"),
        (["demo", "--episodes", "2.5"], "--episodes", "must be an integer, got '2.5'"),
        (["demo", "--monte-carlo", "-5"], "--monte-carlo", "must be at least 0, got -5"),
        (["demo", "--max-samples", "9"], "--max-samples", "must be at least 10, got 9"),
        (["demo", "--max-samples", "1e4"], "--max-samples", "must be an integer, got '1e4'"),
        (["demo", "--seed", "-1"], "--seed", "must be at least 0, got -1"),
        (["demo", "--seed", str(2**64)], "--seed", f"must be at most {2**64 - 1}, got {2**64}"),
        (["run", "x.toml", "--monte-carlo", "-1"], "--monte-carlo", "must be at least 0, got -1"),
        (["run", "x.toml", "--monte-carlo", "many"], "--monte-carlo",
         "must be an integer, got 'many'"),
    ],
)
def test_numeric_flags_out_of_range_are_one_line_usage_errors(argv, flag, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if "error:" in line]
    assert lines == [f"safeplan {argv[0]}: error: argument {flag}: {message}"]


def test_numeric_flags_at_their_limits_are_accepted():
    from safeplan.app.cli import _parser

    args = _parser().parse_args(["demo", "--episodes", "1", "--monte-carlo", "0",
                                 "--max-samples", "10", "--seed", str(2**64 - 1)])
    assert (args.episodes, args.monte_carlo, args.max_samples, args.seed) == (1, 0, 10, 2**64 - 1)


def test_version(capsys):
    import safeplan

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"safeplan {safeplan.__version__}"


def test_scenario_writes_the_demos_to_edit(tmp_path, capsys):
    from safeplan.app.scenario import demo_scenario, load_scenario

    path = tmp_path / "mine.toml"
    assert main(["scenario", str(path)]) == 0
    assert path.read_text() == DEMO_SCENARIO
    assert f"safeplan run {path}" in capsys.readouterr().out
    written, default = load_scenario(path), demo_scenario()
    assert written.raw == default.raw and np.array_equal(written.start, default.start)
    # An existing file is kept unless --force.
    path.write_text("# mine\n")
    assert main(["scenario", str(path)]) == 1
    assert "exists; pass --force" in capsys.readouterr().err and path.read_text() == "# mine\n"
    assert main(["scenario", str(path), "--force"]) == 0 and path.read_text() == DEMO_SCENARIO
    # Without a file, to standard output.
    capsys.readouterr()
    assert main(["scenario"]) == 0
    assert capsys.readouterr().out == DEMO_SCENARIO
