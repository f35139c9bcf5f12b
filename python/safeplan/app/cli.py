"""The ``safeplan`` command line.

``safeplan demo`` runs the embedded demo scenario end to end;
``safeplan run SCENARIO.toml`` runs a scenario file (the format is the docstring of
:mod:`safeplan.app.scenario`; docs/design.md, "Python API and scenario files");
``safeplan scenario [FILE]`` writes the demo's scenario, to edit;
``safeplan campaign CAMPAIGN.toml`` runs a campaign (the format is the docstring of
:mod:`safeplan.app.campaign_spec`) on Ray, a process pool or serially; ``safeplan --version``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..controller import MAX_SAMPLES

__all__ = ["main"]

DEFAULT_OUT = "safeplan-demo"

#: Largest ``--seed``: the planners' seeds are unsigned 64-bit integers.
MAX_SEED = 2**64 - 1


def _count(minimum: int, maximum: int | None = None):
    """An argparse ``type=``: an integer in ``[minimum, maximum]``, else a one-line usage error."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum}, got {value}")
        return value

    parse.__name__ = "integer"
    return parse


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="safeplan",
        description="Safe time-optimal feedback controllers from sampling-based games.",
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"safeplan {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = commands.add_parser(
        "demo", help="run the embedded demo scenario end to end",
        description="A double integrator in the default world with a vortex current of "
                    "strength 0.1 and the prior bound R = 0.3: plan, drive, learn the "
                    "current, re-plan, for 8 episodes, safe under the prior bound throughout; "
                    "then a Monte Carlo evaluation. Writes summary.json, value.png, "
                    "disturbance.png, episodes.png and report.md.")
    demo.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                      help=f"output folder (default: ./{DEFAULT_OUT})")
    demo.add_argument("--seed", type=_count(0, MAX_SEED), default=0, metavar="S",
                      help="random seed, 0 to 2**64 - 1 (default: 0)")
    demo.add_argument("--episodes", type=_count(1), default=None, metavar="K",
                      help="number of episodes, at least 1 (default: the scenario's, 8)")
    demo.add_argument("--max-samples", type=_count(10), default=None, metavar="N",
                      help=f"sample budget of every game, at least 10 (default: the scenario's, "
                           f"{MAX_SAMPLES})")
    demo.add_argument("--monte-carlo", type=_count(0), default=None, metavar="M",
                      help="random starts of the final evaluation (default: 200; 0 skips it)")

    run = commands.add_parser("run", help="run a scenario file",
                              description="Run the episodes of a scenario file (TOML, the "
                                          "format of help(safeplan.app.scenario)).")
    run.add_argument("scenario", metavar="SCENARIO.toml", help="scenario file")
    run.add_argument("--out", default=None, metavar="DIR",
                     help="output folder (default: ./<scenario name>-out)")
    run.add_argument("--monte-carlo", type=_count(0), default=None, metavar="M",
                     help="random starts of the final evaluation (default: 200; 0 skips it)")

    camp = commands.add_parser(
        "campaign", help="run a campaign file: scenarios x seeds x options x adversaries",
        description="Run the tasks of a campaign file (TOML, the format of "
                    "help(safeplan.app.campaign_spec)) on a local Ray instance (or the cluster "
                    "at --address / RAY_ADDRESS), a process pool without Ray, or serially. "
                    "Writes results.csv (one row per rollout or episode), summary.csv, "
                    "summary.png and report.md; a results.csv already in DIR is continued.")
    camp.add_argument("campaign", metavar="CAMPAIGN.toml", help="campaign file")
    camp.add_argument("--out", default=None, metavar="DIR",
                      help="output folder (default: ./<campaign name>-out)")
    camp.add_argument("--backend", choices=("auto", "ray", "processes", "serial"),
                      default="auto", help="how to run the tasks (default: auto, Ray if "
                                           "installed, else processes)")
    camp.add_argument("--address", default=None, metavar="ADDR",
                      help="a Ray cluster's address (default: RAY_ADDRESS, else a local one)")
    camp.add_argument("--workers", type=_count(1), default=None, metavar="W",
                      help="parallel tasks on this machine (default: its cores)")

    scenario = commands.add_parser(
        "scenario", help="write the demo's scenario to a file, to edit",
        description="Write the demo's scenario (TOML, commented) to FILE, or to standard "
                    "output without FILE; an existing FILE is kept unless --force.")
    scenario.add_argument("file", nargs="?", default=None, metavar="FILE",
                          help="where to write it (default: standard output)")
    scenario.add_argument("--force", action="store_true", help="overwrite an existing FILE")
    return parser


def _write_scenario(file: str | None, force: bool) -> None:
    from .scenario import DEMO_SCENARIO

    if file is None:
        sys.stdout.write(DEMO_SCENARIO)
        return
    path = Path(file)
    if path.exists() and not force:
        raise FileExistsError(f"{path} exists; pass --force to overwrite it")
    path.write_text(DEMO_SCENARIO, encoding="utf-8")
    print(f"wrote {path}; run it with: safeplan run {path}")


def main(argv=None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when ``None``.

    Returns
    -------
    int
        Exit code: 0 on success, 1 when safeplan rejects the input (a
        malformed scenario, an unreadable file), 2 for a usage error. An
        unknown flag or a number out of its range (``--episodes`` at least 1,
        ``--max-samples`` at least 10, ``--monte-carlo`` at least 0, ``--seed``
        in ``[0, 2**64 - 1]``) is a usage error that argparse reports on one
        line after the usage, exiting with ``SystemExit(2)``.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    from ..exceptions import SafeplanError

    try:
        if args.command == "scenario":
            _write_scenario(args.file, args.force)
        elif args.command == "campaign":
            from .campaign import campaign

            out = args.out or f"{Path(args.campaign).stem}-out"
            result = campaign(args.campaign, out, backend=args.backend, address=args.address,
                              workers=args.workers)
            print(f"{result.tasks} tasks ({result.ran} run on {result.backend}, "
                  f"{result.skipped} already done, {result.failed} with an error); "
                  f"{len(result.rows)} rows in {result.table}; {result.seconds:.1f} s")
        elif args.command == "run":
            from .episodes import MONTE_CARLO_STARTS, run_scenario
            from .scenario import load_scenario

            scenario = load_scenario(args.scenario)
            out = args.out or f"{Path(args.scenario).stem}-out"
            starts = MONTE_CARLO_STARTS if args.monte_carlo is None else args.monte_carlo
            run_scenario(scenario, out, monte_carlo_starts=starts)
        else:
            from .demo import run_demo

            run_demo(args.out, seed=args.seed, episodes=args.episodes,
                     max_samples=args.max_samples, monte_carlo_starts=args.monte_carlo)
    except SafeplanError as err:
        print(f"safeplan {args.command}: error: {err}", file=sys.stderr)
        return 1
    except OSError as err:
        print(f"safeplan {args.command}: error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
