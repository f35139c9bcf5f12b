"""safeplan: safe, time-optimal feedback controllers from sampling-based games.

The classes are native (compiled from Rust); this package re-exports them and
adds what belongs to Python: exceptions, plotting and the command line.

Examples
--------
>>> import safeplan as sp
>>> world = sp.World(lower=[0, 0], upper=[1, 1],
...                  obstacles=[sp.Box(lower=[0.4, -0.1], upper=[0.6, 0.7])])
>>> goal = sp.Ball(center=[0.8, 0.8], radius=0.1)
>>> planner = sp.Planner(world, sp.SingleIntegrator(dim=2, max_speed=1.0), goal,
...                      disturbance_bound=0.3, seed=0)
>>> report = planner.solve(max_samples=4000, time_limit_secs=10.0)  # doctest: +SKIP
"""

from ._core import (
    Adversary,
    Ball,
    Box,
    ControlAffineDynamics,
    DisturbanceBoxes,
    DoubleIntegrator,
    GameSet,
    GridField,
    HoldRule,
    LinearDynamics,
    Planner,
    Polygon,
    Polyhedron,
    Rollout,
    SafetyFilter,
    SingleIntegrator,
    SolveReport,
    Unicycle,
    UniformField,
    VortexField,
    World,
    __version__,
    adversaries,
)
from .app.campaign import CampaignResult, campaign
from .app.campaign_spec import Campaign, load_campaign, parse_campaign
from .app.scenario import Scenario, default_scenario, demo_scenario, load_scenario, parse_scenario
from .control_affine import control_affine
from .controller import ActiveGame, AnytimeController, Game
from .estimator import Estimator
from .exceptions import (
    DimensionError,
    InvalidParameterError,
    InvalidProblemError,
    NotFittedError,
    PlannerBusyError,
    SafeplanError,
    ScenarioError,
    SingularDataError,
    UncertifiedStartError,
)
from .residuals import residuals
from .simulation import MonteCarloResult, monte_carlo, sample_starts, simulate

__all__ = [
    "ActiveGame",
    "Adversary",
    "AnytimeController",
    "Ball",
    "Box",
    "Campaign",
    "CampaignResult",
    "ControlAffineDynamics",
    "DimensionError",
    "DisturbanceBoxes",
    "DoubleIntegrator",
    "Estimator",
    "Game",
    "GameSet",
    "GridField",
    "HoldRule",
    "InvalidParameterError",
    "InvalidProblemError",
    "LinearDynamics",
    "MonteCarloResult",
    "NotFittedError",
    "Planner",
    "PlannerBusyError",
    "Polygon",
    "Polyhedron",
    "Rollout",
    "SafeplanError",
    "SafetyFilter",
    "Scenario",
    "ScenarioError",
    "SingleIntegrator",
    "SingularDataError",
    "SolveReport",
    "UncertifiedStartError",
    "Unicycle",
    "UniformField",
    "VortexField",
    "World",
    "__version__",
    "adversaries",
    "campaign",
    "control_affine",
    "default_scenario",
    "demo_scenario",
    "load_campaign",
    "load_scenario",
    "monte_carlo",
    "parse_campaign",
    "parse_scenario",
    "residuals",
    "sample_starts",
    "simulate",
]
