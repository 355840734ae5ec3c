"""``robot-memory sim run`` and ``sim report``: the simulated evaluation of thesis section 7.1.

See :mod:`sim_eval.protocol` and :mod:`sim_eval.report`.  The simulation (pybullet) is
imported when a subcommand runs, not when the command line is built.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

#: seconds one table 7.4 completion may take (:func:`sim_eval.timing.table_7_4`)
TIMING_TIMEOUT = 120.0


def run_command(args: argparse.Namespace) -> int:
    """Run ``robot-memory sim run``: run or resume the seeds, time table 7.4, print the report; return the exit code."""
    from sim_eval.experiment import format_tallies, run_seeds, seed_folder
    from sim_eval.protocol import Config
    from sim_eval.report import report
    from sim_eval.timing import table_7_4

    out = Path(args.out)
    config = Config(
        n_train=args.train,
        n_test=args.test,
        n_objects=args.objects,
        seed=args.seed,
        weights=args.weights,
        n_estimate=args.estimate,
    )
    try:
        tallies = run_seeds(out, config, args.seeds, args.workers, progress=not args.quiet)
    except ValueError as exc:  # a folder holding a run with another configuration
        print(f"robot-memory sim run: {exc}", file=sys.stderr)
        return 1
    print(format_tallies(tallies))
    table_7_4(seed_folder(out, args.seed), args.timeout, progress=not args.quiet)
    print("\n" + report(out))
    return 0


def report_command(args: argparse.Namespace) -> int:
    """Run ``robot-memory sim report``: print the report of a run's folder; return the exit status."""
    from sim_eval.report import report

    try:
        print(report(Path(args.out)))
    except FileNotFoundError as exc:
        print(f"robot-memory sim report: {exc.filename} is missing; run `robot-memory sim run` first", file=sys.stderr)
        return 1
    return 0


def _at_least(minimum: int) -> Callable[[str], int]:
    """Return an argparse type: an integer of at least ``minimum``."""

    def number(text: str) -> int:
        value = int(text)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, not {value}")
        return value

    return number


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sim`` command with its ``run`` and ``report`` subcommands to ``subparsers``."""
    sim = subparsers.add_parser("sim", help="the simulated kitchen evaluation (thesis 7.1)")
    commands = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND")
    parser = commands.add_parser("run", help="run or resume training, tests, statistics and timing")
    parser.add_argument("--out", required=True, help="output folder (resumed if it holds a run)")
    parser.add_argument("--train", type=int, default=20, help="training kitchens (default 20)")
    parser.add_argument(
        "--test",
        type=int,
        default=20,
        help="test kitchens of every test (default 20: 1,000 test objects over the default seeds)",
    )
    parser.add_argument(
        "--estimate",
        type=_at_least(0),
        default=130,
        help="more test kitchens for the success estimates alone: informed test and estimate, no completion "
        "(default 130: 7,500 test objects for the success lines over the default seeds)",
    )
    parser.add_argument("--objects", type=int, default=10, help="objects per kitchen (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="first seed of the kitchen sampler (default 0)")
    parser.add_argument(
        "--seeds", type=_at_least(1), default=5, help="seeds run, from --seed on, each in OUT/seed-N (default 5)"
    )
    parser.add_argument(
        "--weights",
        choices=("closed-form", "calibrated", "backoff"),
        default="backoff",
        help="the memory's weights (robot-memory learn --weights; default backoff; closed-form is the thesis's)",
    )
    parser.add_argument("--workers", type=_at_least(1), default=None, help="seeds run at once (default: one per core)")
    parser.add_argument(
        "--timeout",
        type=float,
        default=TIMING_TIMEOUT,
        help=f"seconds one table 7.4 completion may take, measured on the first seed (default {TIMING_TIMEOUT:g})",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run_command)
    parser = commands.add_parser("report", help="print table 7.3 (and 7.4) of a run from its CSVs")
    parser.add_argument("out", metavar="DIR", help="the folder of a run")
    parser.set_defaults(handler=report_command)
    sim.set_defaults(handler=lambda args: sim.print_help() or 0)
