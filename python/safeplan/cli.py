"""The ``safeplan`` command line.

``safeplan demo`` runs the embedded default scenario end to end;
``safeplan run SCENARIO.toml`` will run a scenario file.
"""

from __future__ import annotations

import argparse
import sys

DEFAULT_OUT = "safeplan-demo"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="safeplan",
        description="Safe time-optimal feedback controllers from sampling-based games.",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = commands.add_parser(
        "demo", help="plan in the default world and fly one episode",
        description="Solve the default problem (a wall between start and goal, disturbance "
                    "bound 0.3), fly one closed-loop episode, and write value.png and "
                    "summary.json.")
    demo.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                      help=f"output folder (default: ./{DEFAULT_OUT})")
    demo.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default: 0)")
    demo.add_argument("--max-samples", type=int, default=20000, metavar="N",
                      help="sample budget of the solve (default: 20000)")
    demo.add_argument("--time-limit", type=float, default=60.0, metavar="SECS",
                      help="time budget of the solve in seconds (default: 60)")
    demo.add_argument("--scheme", default=None,
                      help="successor scheme of the planner (default: the planner's default)")

    run = commands.add_parser("run", help="run a scenario file (not implemented yet)")
    run.add_argument("scenario", metavar="SCENARIO.toml", help="scenario file")
    run.add_argument("--out", default=None, metavar="DIR", help="output folder")
    return parser


def main(argv=None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when ``None``.

    Returns
    -------
    int
        Exit code: 0 on success, 1 when safeplan rejects the input, 2 for a
        usage error or a command that is not available yet.
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    if args.command == "run":
        print("safeplan run: not implemented yet", file=sys.stderr)
        return 2

    from .demo import run_demo
    from .exceptions import SafeplanError

    try:
        run_demo(args.out, seed=args.seed, max_samples=args.max_samples,
                 time_limit_secs=args.time_limit, scheme=args.scheme)
    except SafeplanError as err:
        print(f"safeplan demo: error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
