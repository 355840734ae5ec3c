"""``robot-memory sim run``: the simulated evaluation of thesis section 7.1 (see :mod:`sim_eval.protocol`)."""
from __future__ import annotations

import argparse
from pathlib import Path

from sim_eval.protocol import PHASES, Config, run


def run_command(args: argparse.Namespace) -> int:
    config = Config(n_train=args.train, n_test=args.test, n_objects=args.objects, seed=args.seed)
    results = run(Path(args.out), config, progress=not args.quiet)
    for phase in PHASES:
        rows = results[phase]
        ok = sum(int(r["success"]) for r in rows)
        share = f"{100 * ok / len(rows):.0f}%" if rows else "-"
        print(f"{phase:<9} {ok:>4}/{len(rows):<4} displacements succeeded ({share})  -> {Path(args.out) / (phase + '.csv')}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    sim = subparsers.add_parser("sim", help="the simulated kitchen evaluation (thesis 7.1)")
    commands = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND")
    parser = commands.add_parser("run", help="run or resume training and tests in a pybullet kitchen")
    parser.add_argument("--out", required=True, help="output folder (resumed if it holds a run)")
    parser.add_argument("--train", type=int, default=20, help="training kitchens (default 20)")
    parser.add_argument("--test", type=int, default=5, help="test kitchens (default 5)")
    parser.add_argument("--objects", type=int, default=10, help="objects per kitchen (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kitchen sampler (default 0)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run_command)
    sim.set_defaults(handler=lambda args: sim.print_help() or 0)
