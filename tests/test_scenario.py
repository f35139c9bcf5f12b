"""Scenario files: the embedded default, round trips, and one test per malformed case."""

import numpy as np
import pytest

import safeplan as sp
from checks import raises_documented
from safeplan.app.scenario import (
    DEFAULT_SCENARIO,
    DEMO_SCENARIO,
    Scenario,
    default_scenario,
    demo_scenario,
    load_scenario,
    parse_scenario,
)


def edit(*pairs):
    """The default scenario with each ``old`` replaced by ``new`` (each must occur once)."""
    text = DEFAULT_SCENARIO
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def write(tmp_path, text, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def rejected(tmp_path, text, *fragments):
    """Loading ``text`` from a file fails with a one-line message naming the file and keys."""
    path = write(tmp_path, text)
    with pytest.raises(sp.ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: "), message
    for fragment in fragments:
        assert fragment in message, message
    return info.value


# ---------------------------------------------------------------------------------------
# Valid scenarios
# ---------------------------------------------------------------------------------------


def test_default_scenario_matches_design():
    sc = default_scenario()
    assert isinstance(sc, Scenario)
    assert sc.source == "<default>"
    np.testing.assert_array_equal(sc.world.lower, [0.0, 0.0])
    np.testing.assert_array_equal(sc.world.upper, [1.0, 1.0])
    assert sc.world.robot_radius == 0.0
    assert sc.world.obstacles == [sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])]
    assert sc.goal == sp.Ball(center=[0.8, 0.8], radius=0.1)
    assert isinstance(sc.dynamics, sp.SingleIntegrator)
    assert sc.dynamics.state_dim == 2
    np.testing.assert_allclose(sc.dynamics.rate([[0.0, 0.0]], [[1.0, 0.0]]), [[1.0, 0.0]])
    assert isinstance(sc.field, sp.VortexField)
    assert sc.field.sup_norm == pytest.approx(0.2)
    # Counter-clockwise quarter turn of (x - centre), full strength outside the core.
    np.testing.assert_allclose(sc.field([[0.8, 0.5]]), [[0.0, 0.2]], atol=1e-12)
    np.testing.assert_allclose(sc.field([[0.55, 0.5]]), [[0.0, 0.1]], atol=1e-12)
    assert sc.conservative_bound == 0.5
    np.testing.assert_array_equal(sc.start, [0.1, 0.1])
    assert sc.start.dtype == np.float64
    assert not sc.start.flags.writeable
    assert (sc.episodes, sc.alpha, sc.seed) == (8, 0.05, 0)
    # The default scenario flies the paper's mode (files default to the sound one).
    assert (sc.guarantee, sc.sets) == ("confidence", "ball")
    assert (sc.max_samples, sc.first_episode_samples) == (16000, 2000)
    assert sc.planner_options == {"scheme": "nearest"}
    assert set(sc.raw) == {"world", "goal", "dynamics", "disturbance", "start", "run", "planner"}
    assert sc.raw["disturbance"]["type"] == "vortex"


def test_default_scenario_builds_a_planner():
    sc = default_scenario()
    planner = sp.Planner(sc.world, sc.dynamics, sc.goal, disturbance_bound=sc.conservative_bound,
                         seed=sc.seed, **sc.planner_options)
    assert planner.disturbance_bound == sc.conservative_bound


def test_round_trip_through_a_file(tmp_path):
    path = write(tmp_path, DEFAULT_SCENARIO)
    loaded = load_scenario(path)
    assert loaded.source == str(path)
    default = default_scenario()
    assert loaded.raw == default.raw
    assert loaded.world.obstacles == default.world.obstacles
    np.testing.assert_array_equal(loaded.world.lower, default.world.lower)
    np.testing.assert_array_equal(loaded.world.upper, default.world.upper)
    assert loaded.goal == default.goal
    points = np.random.default_rng(0).uniform(0, 1, size=(50, 2))
    np.testing.assert_array_equal(loaded.field(points), default.field(points))
    np.testing.assert_array_equal(loaded.start, default.start)
    for name in ("conservative_bound", "episodes", "alpha", "seed", "max_samples",
                 "first_episode_samples", "planner_options"):
        assert getattr(loaded, name) == getattr(default, name), name


def test_parse_scenario_names_its_source():
    assert parse_scenario(DEFAULT_SCENARIO).source == "<string>"
    with pytest.raises(sp.ScenarioError, match=r"^mine\.toml: \[run\] alpha"):
        parse_scenario(edit(("alpha = 0.05", "alpha = 2.0")), "mine.toml")


def test_optional_sections_and_keys_take_their_defaults():
    text = edit(
        ("robot_radius = 0.0            # a point robot\n", ""),
        ("core_radius = 0.1\n", ""),
    )
    text = text[: text.index("[run]")]
    sc = parse_scenario(text)
    assert sc.world.robot_radius == 0.0
    assert (sc.episodes, sc.alpha, sc.seed) == (8, 0.05, 0)
    assert (sc.guarantee, sc.sets) == ("prior", "boxes")
    assert (sc.max_samples, sc.first_episode_samples) == (16000, 2000)
    assert sc.planner_options == {}
    assert sc.sensor_period_secs is None
    np.testing.assert_allclose(sc.field([[0.55, 0.5]]), [[0.0, 0.1]], atol=1e-12)


def test_goal_state_bounds_reach_the_planner(tmp_path):
    text = edit(('type = "single_integrator"    # x\' = u + d, |u| <= max_speed\nmax_speed = 1.0',
                 'type = "double_integrator"\nmax_accel = 1.0\nmax_speed = 0.6'),
                ("state = [0.1, 0.1]", "state = [0.1, 0.1, 0.0, 0.0]"),
                ("center = [0.8, 0.8]\nradius = 0.1\n",
                 "center = [0.8, 0.8]\nradius = 0.1\nstate_lower = [-0.1, -inf]\n"
                 "state_upper = [0.1, inf]\n"),
                ("conservative_bound = 0.5", "conservative_bound = 0.3"))
    sc = parse_scenario(text)
    assert sc.planner_options["goal_lower"] == [-0.1, float("-inf")]
    planner = sp.Planner(sc.world, sc.dynamics, sc.goal, disturbance_bound=0.3,
                         **sc.planner_options)
    assert planner.goal_bounds[1].tolist() == [0.1, float("inf")]
    rejected(tmp_path, text.replace("state_upper = [0.1, inf]\n", ""), "[goal] give state_lower")
    rejected(tmp_path, text.replace("state_upper = [0.1, inf]", "state_upper = [0.1]"),
             "[goal] state_upper must be a list of 2 numbers")


def test_guarantee_and_sets_are_checked(tmp_path):
    rejected(tmp_path, edit(('guarantee = "confidence"', 'guarantee = "confident"')),
             "[run] guarantee must be 'prior' or 'confidence'", "did you mean 'confidence'?")
    rejected(tmp_path, edit(('sets = "ball"', "sets = 3")), "[run] sets must be a string")


def test_the_sensor_period_is_checked(tmp_path):
    assert parse_scenario(edit(("seed = 0 ", "sensor_period_secs = 0.02\nseed = 0 "))
                          ).sensor_period_secs == 0.02
    for bad, fragment in (("0", "> 0, got 0"), ("-1", "> 0, got -1"), ('"fast"', "a number")):
        rejected(tmp_path, edit(("seed = 0 ", f"sensor_period_secs = {bad}\nseed = 0 ")),
                 "[run] sensor_period_secs", fragment)


def test_the_demo_scenario_is_a_double_integrator_learning_under_the_prior():
    sc = demo_scenario()
    assert sc.source == "<demo>" and sc.dynamics.state_dim == 4
    assert (sc.guarantee, sc.sets, sc.sensor_period_secs) == ("prior", "boxes", 0.025)
    assert sc.field.sup_norm <= sc.conservative_bound
    assert parse_scenario(DEMO_SCENARIO).raw == sc.raw


def test_every_obstacle_type_is_accepted():
    sc = parse_scenario(edit((
        '  { type = "box", lower = [0.4, -0.1], upper = [0.6, 0.7] },   # the wall\n',
        '  { type = "box", lower = [0.4, -0.1], upper = [0.6, 0.7] },\n'
        '  { type = "ball", center = [0.2, 0.8], radius = 0.05 },\n'
        '  { type = "polygon", vertices = [[0.1, 0.3], [0.2, 0.3], [0.15, 0.4]] },\n',
    )))
    box, ball, polygon = sc.world.obstacles
    assert ball == sp.Ball(center=[0.2, 0.8], radius=0.05)
    assert polygon == sp.Polygon(vertices=[[0.1, 0.3], [0.2, 0.3], [0.15, 0.4]])
    assert sc.world.is_free([[0.2, 0.8], [0.15, 0.33], [0.3, 0.3]]).tolist() == [
        False, False, True]


def test_goal_types_box_and_polygon():
    goal = 'type = "ball"\ncenter = [0.8, 0.8]\nradius = 0.1\n'
    sc = parse_scenario(edit((goal, 'type = "box"\nlower = [0.7, 0.7]\nupper = [0.9, 0.9]\n')))
    assert sc.goal == sp.Box(lower=[0.7, 0.7], upper=[0.9, 0.9])
    sc = parse_scenario(edit((goal, 'type = "polygon"\n'
                                    'vertices = [[0.7, 0.7], [0.9, 0.7], [0.8, 0.9]]\n')))
    assert isinstance(sc.goal, sp.Polygon)


def test_three_dimensional_world_with_a_polyhedron():
    text = f"""
[world]
lower = [0, 0, 0]
upper = [1, 1, 1]
obstacles = [
  {{ type = "polyhedron", vertices = [[0.4, 0.4, 0.4], [0.6, 0.4, 0.4], [0.5, 0.6, 0.4],
                                      [0.5, 0.5, 0.6]] }},
]
[goal]
type = "ball"
center = [0.8, 0.8, 0.8]
radius = 0.1
[dynamics]
type = "single_integrator"
max_speed = 1.0
dim = 3
[disturbance]
conservative_bound = 0.3
type = "uniform"
value = [0.0, 0.0, 0.1]
[start]
state = [0.1, 0.1, 0.1]
{DEFAULT_SCENARIO[DEFAULT_SCENARIO.index("[run]"):]}"""
    sc = parse_scenario(text)
    assert sc.world.dim == 3
    assert isinstance(sc.world.obstacles[0], sp.Polyhedron)
    assert sc.field.dim == 3


@pytest.mark.parametrize(
    ("dynamics", "state", "cls", "state_dim"),
    [
        ('type = "unicycle"\nspeed = 1.0\nmax_turn_rate = 2.0\n', "[0.1, 0.1, 0.5]",
         sp.Unicycle, 3),
        ('type = "double_integrator"\nmax_accel = 1.0\nmax_speed = 0.8\n',
         "[0.1, 0.1, 0.0, 0.5]", sp.DoubleIntegrator, 4),
        ('type = "linear"\nA = [[0.0, 0.0], [0.0, 0.0]]\nB = [[1.0, 0.0], [0.0, 1.0]]\n'
         'offset = [0.1, 0.0]\ncontrol_set = { type = "ball", center = [0, 0], radius = 1.0 }\n',
         "[0.1, 0.1]", sp.LinearDynamics, 2),
        ('type = "linear"\nA = [[0.0, 0.0], [0.0, 0.0]]\nB = [[1.0], [0.5]]\n'
         'control_set = { type = "box", lower = [-1], upper = [1] }\n',
         "[0.1, 0.1]", sp.LinearDynamics, 2),
    ],
)
def test_other_dynamics(dynamics, state, cls, state_dim):
    sc = parse_scenario(edit(
        ('type = "single_integrator"    # x\' = u + d, |u| <= max_speed\nmax_speed = 1.0\n',
         dynamics),
        ("state = [0.1, 0.1]", f"state = {state}"),
    ))
    assert isinstance(sc.dynamics, cls)
    assert sc.dynamics.state_dim == state_dim
    assert sc.start.shape == (state_dim,)


def test_uniform_and_grid_fields():
    vortex = ('type = "vortex"               # d(x) = strength R90 (x - center) / '
              'max(|x - center|, core_radius)\ncenter = [0.5, 0.5]\n'
              'strength = 0.2                # |d| <= strength everywhere\ncore_radius = 0.1\n')
    sc = parse_scenario(edit((vortex, 'type = "uniform"\nvalue = [0.0, -0.3]\n')))
    np.testing.assert_array_equal(sc.field([[0.3, 0.3]]), [[0.0, -0.3]])
    sc = parse_scenario(edit((vortex, 'type = "grid"\nlower = [0.0, 0.0]\nupper = [1.0, 1.0]\n'
                                      'values = [[[0.1, 0.0], [0.1, 0.0]], '
                                      '[[0.0, 0.1], [0.0, 0.1]]]\n')))
    assert isinstance(sc.field, sp.GridField)
    np.testing.assert_allclose(sc.field([[0.5, 0.5]]), [[0.05, 0.05]])


# ---------------------------------------------------------------------------------------
# Malformed scenarios: one per case
# ---------------------------------------------------------------------------------------


def test_error_type_is_documented(tmp_path):
    path = write(tmp_path, edit(("strength = 0.2", "strenth = 0.2")))
    raises_documented(lambda: load_scenario(path), sp.ScenarioError, "scenario.toml")


def test_missing_key_disturbance(tmp_path):
    rejected(tmp_path, edit(("strength = 0.2                # |d| <= strength everywhere\n", "")),
             "[disturbance] missing key 'strength'")


def test_missing_key_world(tmp_path):
    rejected(tmp_path, edit(("upper = [1.0, 1.0]            # workspace box, upper corner\n", "")),
             "[world] missing key 'upper'")


def test_missing_key_dynamics(tmp_path):
    rejected(tmp_path, edit(("max_speed = 1.0\n", "")), "[dynamics] missing key 'max_speed'")


def test_missing_key_goal(tmp_path):
    rejected(tmp_path, edit(("\nradius = 0.1\n", "\n")), "[goal] missing key 'radius'")


def test_missing_key_obstacle(tmp_path):
    rejected(tmp_path, edit((", upper = [0.6, 0.7]", "")),
             "[world] missing key 'obstacles[0].upper'")


def test_missing_key_start(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "")), "[start] missing key 'state'")


def test_missing_key_conservative_bound(tmp_path):
    rejected(tmp_path, edit(("conservative_bound = 0.5 ", "")),
             "[disturbance] missing key 'conservative_bound'")


def test_missing_section(tmp_path):
    text = edit(("[goal]                        # in workspace (position) coordinates\n"
                 'type = "ball"\ncenter = [0.8, 0.8]\nradius = 0.1\n', ""))
    rejected(tmp_path, text, "[goal] missing section")


def test_string_for_a_number(tmp_path):
    text = edit(("  { type = \"box\", lower = [0.4, -0.1], upper = [0.6, 0.7] },   # the wall\n",
                 "  { type = \"box\", lower = [0.4, -0.1], upper = [0.6, 0.7] },\n"
                 "  { type = \"ball\", center = [0.2, 0.8], radius = 'big' },\n"))
    rejected(tmp_path, text, "[world] obstacles[1].radius must be a number, got 'big'")


def test_bool_is_not_a_number(tmp_path):
    rejected(tmp_path, edit(("max_speed = 1.0", "max_speed = true")),
             "[dynamics] max_speed must be a number, got True")


def test_bool_in_a_list_is_not_a_number(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "state = [0.1, false]")),
             "[start] state[1] must be a number, got False")


def test_nan_is_rejected(tmp_path):
    rejected(tmp_path, edit(("max_speed = 1.0", "max_speed = nan")),
             "[dynamics] max_speed must be a finite number")


def test_wrong_list_length(tmp_path):
    rejected(tmp_path, edit(("center = [0.8, 0.8]", "center = [0.8]")),
             "[goal] center must be a list of numbers of length 2, got length 1")


def test_wrong_start_length(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "state = [0.1, 0.1, 0.0]")),
             "[start] state must be a list of numbers of length 2, got length 3")


def test_float_for_an_integer(tmp_path):
    rejected(tmp_path, edit(("episodes = 8", "episodes = 8.5")),
             "[run] episodes must be an integer, got 8.5")


def test_non_string_type(tmp_path):
    rejected(tmp_path, edit(('type = "ball"\n', "type = 3\n")),
             "[goal] type must be a string, got 3")


GRID = ('type = "grid"\nlower = [0.0, 0.0]\nupper = [1.0, 1.0]\nvalues = {}\n')
VORTEX = ('type = "vortex"               # d(x) = strength R90 (x - center) / '
          'max(|x - center|, core_radius)\ncenter = [0.5, 0.5]\n'
          'strength = 0.2                # |d| <= strength everywhere\ncore_radius = 0.1\n')


def test_grid_values_not_nested_deep_enough(tmp_path):
    text = edit((VORTEX, GRID.format("[[0.1, 0.0], [0.0, 0.1]]")))
    rejected(tmp_path, text, "[disturbance] values[0][0] must be a list of numbers, got 0.1")


def test_grid_values_ragged(tmp_path):
    text = edit((VORTEX, GRID.format("[[[0.1, 0.0], [0.1, 0.0]], [[0.0, 0.1]]]")))
    rejected(tmp_path, text, "[disturbance] values[1] must have 2 entries", "not rectangular")


def test_grid_values_wrong_disturbance_dimension(tmp_path):
    text = edit((VORTEX, GRID.format("[[[0.1], [0.1]], [[0.0], [0.0]]]")))
    rejected(tmp_path, text, "[disturbance] values must have shape (nx, ny, 2)", "(2, 2, 1)")


def test_grid_values_too_few_nodes(tmp_path):
    text = edit((VORTEX, GRID.format("[[[0.1, 0.0]], [[0.0, 0.1]]]")))
    rejected(tmp_path, text, "[disturbance] values must have shape (nx, ny, p) with nx, ny >= 2")


def test_start_in_collision(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "state = [0.5, 0.3]")),
             "[start] state [0.5, 0.3] is in collision with an obstacle")


def test_start_on_an_obstacle_boundary_is_in_collision(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "state = [0.4, 0.3]")),
             "[start] state [0.4, 0.3] is in collision with an obstacle")


def test_start_outside_the_workspace(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "state = [1.5, 0.5]")),
             "[start] state [1.5, 0.5] lies outside the workspace")


def test_start_inside_the_goal(tmp_path):
    rejected(tmp_path, edit(("state = [0.1, 0.1]", "state = [0.8, 0.85]")),
             "[start] state [0.8, 0.85] lies inside the goal")


def test_start_too_fast_for_a_double_integrator(tmp_path):
    text = edit(
        ('type = "single_integrator"    # x\' = u + d, |u| <= max_speed\nmax_speed = 1.0\n',
         'type = "double_integrator"\nmax_accel = 1.0\nmax_speed = 0.8\n'),
        ("state = [0.1, 0.1]", "state = [0.1, 0.1, 0.0, 0.9]"),
    )
    rejected(tmp_path, text, "[start] state [0.1, 0.1, 0, 0.9] has a velocity component 0.9",
             "[dynamics] max_speed = 0.8")


def test_start_length_must_match_the_state_dimension(tmp_path):
    text = edit(
        ('type = "single_integrator"    # x\' = u + d, |u| <= max_speed\nmax_speed = 1.0\n',
         'type = "unicycle"\nspeed = 1.0\nmax_turn_rate = 2.0\n'),
    )
    rejected(tmp_path, text, "[start] state must be a list of numbers of length 3, got length 2")


def test_unknown_field_type(tmp_path):
    rejected(tmp_path, edit(('type = "vortex"', 'type = "tornado"')),
             "[disturbance] type 'tornado' is unknown (expected 'uniform', 'vortex' or 'grid')")


def test_unknown_dynamics_type(tmp_path):
    rejected(tmp_path, edit(('type = "single_integrator"', 'type = "hovercraft"')),
             "[dynamics] type 'hovercraft' is unknown (expected 'single_integrator'")


def test_unknown_obstacle_type(tmp_path):
    rejected(tmp_path, edit(('{ type = "box"', '{ type = "cylinder"')),
             "[world] obstacles[0].type 'cylinder' is unknown (expected 'box', 'ball'")


def test_unknown_key_in_world(tmp_path):
    rejected(tmp_path, edit(("robot_radius = 0.0", "robot_raduis = 0.0")),
             "[world] unknown key 'robot_raduis'; did you mean 'robot_radius'? (expected")


def test_a_mistyped_name_gets_the_closest_valid_one(tmp_path):
    rejected(tmp_path, edit(('type = "vortex"', 'type = "vortx"')),
             "[disturbance] type 'vortx' is unknown; did you mean 'vortex'?")
    rejected(tmp_path, DEFAULT_SCENARIO.replace("[run]", "[runs]"),
             "[runs] unknown section; did you mean [run]? (expected [world]")
    # Nothing close: no guess.
    rejected(tmp_path, edit(("robot_radius = 0.0", "colour = 0.0")),
             "[world] unknown key 'colour' (")


def test_unknown_key_in_an_obstacle(tmp_path):
    rejected(tmp_path, edit(("upper = [0.6, 0.7] }", "upper = [0.6, 0.7], radius = 1 }")),
             "[world] unknown key 'obstacles[0].radius'")


def test_key_of_another_field_type(tmp_path):
    rejected(tmp_path, edit(("core_radius = 0.1\n", "core_radius = 0.1\nvalue = [0.1, 0.0]\n")),
             "[disturbance] unknown key 'value'")


def test_unknown_planner_option_is_the_native_error(tmp_path):
    error = rejected(tmp_path, edit(('scheme = "nearest"', 'schem = "nearest"')),
                     "[planner] unknown option \"schem\"")
    assert isinstance(error.__cause__, sp.InvalidParameterError)


def test_invalid_planner_option_value(tmp_path):
    error = rejected(tmp_path, edit(('scheme = "nearest"', 'scheme = "fastest"')),
                     "[planner] invalid scheme")
    assert isinstance(error.__cause__, sp.InvalidParameterError)


def test_run_key_in_planner(tmp_path):
    rejected(tmp_path, edit(('scheme = "nearest"', "seed = 3")),
             "[planner] key 'seed' is not a planner option", "[run] seed")


def test_unknown_section(tmp_path):
    rejected(tmp_path, DEFAULT_SCENARIO + "\n[wrold]\nlower = [0, 0]\n",
             "[wrold] unknown section; did you mean [world]?")


def test_invalid_toml(tmp_path):
    line = DEFAULT_SCENARIO[: DEFAULT_SCENARIO.index("episodes = 8")].count("\n") + 1
    error = rejected(tmp_path, edit(("episodes = 8", "episodes 8")), "invalid TOML",
                     f"line {line}")
    assert error.__cause__ is not None


def test_not_utf8(tmp_path):
    path = tmp_path / "scenario.toml"
    path.write_bytes(b"[world]\nlower = [0, 0] # \xff\n")
    with pytest.raises(sp.ScenarioError, match="scenario.toml: invalid TOML: .*not UTF-8"):
        load_scenario(path)


@pytest.mark.parametrize("bound", ["1.0", "1.5"])
def test_conservative_bound_at_least_max_speed(tmp_path, bound):
    rejected(tmp_path, edit(("conservative_bound = 0.5", f"conservative_bound = {bound}")),
             f"[disturbance] conservative_bound {float(bound):g} must be below the control "
             "authority [dynamics] max_speed = 1")


def test_conservative_bound_must_be_positive(tmp_path):
    rejected(tmp_path, edit(("conservative_bound = 0.5", "conservative_bound = 0.0")),
             "[disturbance] conservative_bound must be > 0, got 0")


def test_conservative_bound_must_bound_the_field(tmp_path):
    rejected(tmp_path, edit(("strength = 0.2", "strength = 0.6")),
             "[disturbance] the field's largest |d| = 0.6 exceeds conservative_bound 0.5")


def test_alpha_out_of_range(tmp_path):
    rejected(tmp_path, edit(("alpha = 0.05", "alpha = 1.5")),
             "[run] alpha must lie in (0, 1), got 1.5")


def test_episodes_zero(tmp_path):
    rejected(tmp_path, edit(("episodes = 8", "episodes = 0")),
             "[run] episodes must be at least 1, got 0")


def test_first_episode_samples_above_max_samples(tmp_path):
    rejected(tmp_path, edit(("first_episode_samples = 2000", "first_episode_samples = 20000")),
             "[planner] first_episode_samples 20000 must not exceed max_samples 16000")


OBSTACLE = '  { type = "box", lower = [0.4, -0.1], upper = [0.6, 0.7] },   # the wall\n'


def with_obstacle(line):
    return edit((OBSTACLE, OBSTACLE + "  " + line + ",\n"))


def test_negative_ball_radius(tmp_path):
    rejected(tmp_path, with_obstacle('{ type = "ball", center = [0.2, 0.8], radius = -0.05 }'),
             "[world] obstacles[1].radius must be >= 0, got -0.05")


def test_inverted_box_is_the_native_error(tmp_path):
    error = rejected(tmp_path,
                     with_obstacle('{ type = "box", lower = [0.3, 0.3], upper = [0.2, 0.4] }'),
                     "[world] obstacles[1]: ")
    assert isinstance(error.__cause__, sp.InvalidParameterError)


def test_polygon_non_convex_is_the_native_error(tmp_path):
    error = rejected(
        tmp_path,
        with_obstacle('{ type = "polygon", vertices = [[0.1, 0.3], [0.3, 0.3], [0.15, 0.35], '
                      "[0.1, 0.5]] }"),
        "[world] obstacles[1].vertices: ", "not convex",
    )
    assert isinstance(error.__cause__, sp.InvalidParameterError)


def test_polygon_too_few_vertices_is_the_native_error(tmp_path):
    error = rejected(
        tmp_path, with_obstacle('{ type = "polygon", vertices = [[0.1, 0.3], [0.3, 0.3]] }'),
        "[world] obstacles[1].vertices: ", "k ≥ 3",
    )
    assert isinstance(error.__cause__, sp.DimensionError)


def test_polygon_vertex_of_wrong_length(tmp_path):
    rejected(
        tmp_path,
        with_obstacle('{ type = "polygon", vertices = [[0.1, 0.3], [0.3, 0.3, 0.0], [0.2, 0.4]] }'),
        "[world] obstacles[1].vertices[1] must be a list of numbers of length 2, got length 3",
    )


def test_polyhedron_in_a_plane(tmp_path):
    rejected(tmp_path, with_obstacle('{ type = "polyhedron", vertices = [[0, 0, 0]] }'),
             "[world] obstacles[1].type 'polyhedron' needs a 3-D world")


def test_obstacles_covering_everything_is_the_native_error(tmp_path):
    error = rejected(tmp_path, with_obstacle('{ type = "box", lower = [-1, -1], upper = [2, 2] }'),
                     "[world] the free space is empty")
    assert isinstance(error.__cause__, sp.InvalidProblemError)


def test_goal_outside_the_workspace_is_the_native_error(tmp_path):
    error = rejected(tmp_path, edit(("center = [0.8, 0.8]", "center = [1.8, 0.8]")),
                     "[goal] the goal", "outside the workspace")
    assert isinstance(error.__cause__, sp.InvalidProblemError)


def test_goal_ball_of_radius_zero(tmp_path):
    rejected(tmp_path, edit(("\nradius = 0.1\n", "\nradius = 0.0\n")),
             "[goal] radius must be > 0, got 0")


def test_linear_dynamics_control_set_of_wrong_dimension(tmp_path):
    text = edit((
        'type = "single_integrator"    # x\' = u + d, |u| <= max_speed\nmax_speed = 1.0\n',
        'type = "linear"\nA = [[0.0, 0.0], [0.0, 0.0]]\nB = [[1.0], [0.5]]\n'
        'control_set = { type = "ball", center = [0, 0], radius = 1.0 }\n',
    ))
    rejected(tmp_path, text,
             "[dynamics] control_set.center must be a list of numbers of length 1, got length 2")


def test_unicycle_needs_a_vortex_of_two_components(tmp_path):
    text = edit((VORTEX, 'type = "uniform"\nvalue = [0.1, 0.0, 0.0]\n'))
    rejected(tmp_path, text, "[disturbance] value must be a list of numbers of length 2")


def test_single_integrator_dim_must_match_the_world(tmp_path):
    rejected(tmp_path, edit(("max_speed = 1.0\n", "max_speed = 1.0\ndim = 3\n")),
             "[dynamics] dim must be the world's dimension 2, got 3")
