"""``robot-memory learn`` and ``robot-memory info``."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import warnings
from pathlib import Path

from .designator_reader import DESIGNATOR_COLLECTION, MONGODB_TIMEOUT
from .errors import LogError, MemoryFormatError, NotAMemoryError
from .escaping import lines_for_terminal
from .memory_schema import DEFAULT_PRIOR_VARIANCE, WEIGHT_MODES
from .storage import LOCK_TIMEOUT, StorageError, check_timeout


def print_text(text: str, file=None) -> None:
    """Print a message for people, every line escaped for the terminal.

    A file name or a value from a log may hold control characters.
    """
    print(lines_for_terminal(text), file=file)


def _learn(args: argparse.Namespace) -> int:
    from . import fleet
    from .episode_readers import EpisodeSkipped
    from .learning import UnresolvedDesignators, learn

    if args.neem_collection and not args.mongodb:
        print_text(
            "robot-memory learn: error: --neem-collection needs --mongodb URI naming the NEEM's database",
            file=sys.stderr,
        )
        return 2
    if not args.episodes and not args.neem_collection and not (Path(args.memory) / "memory.json").exists():
        print_text(
            f"robot-memory learn: error: no episodes given, and {args.memory} holds no memory to check", file=sys.stderr
        )
        return 2
    with warnings.catch_warnings(), contextlib.ExitStack() as stack:
        warnings.simplefilter("ignore", EpisodeSkipped)  # reported below, once each
        warnings.simplefilter("ignore", UnresolvedDesignators)
        try:
            client = stack.enter_context(fleet.connect(args.dask, args.jobs)) if args.dask else None
            summary = learn(
                args.episodes,
                args.memory,
                mongodb=args.mongodb,
                mongodb_collection=args.mongodb_collection,
                mongodb_timeout=args.mongodb_timeout,
                neem_collection=args.neem_collection,
                client=client,
                partitions=args.partitions,
                constant=args.constant,
                weights=args.weights,
                prior_variance=args.prior_variance,
                keep_goal_perform=args.keep_goal_perform,
                on_error="abort" if args.abort_on_error else "skip",
                progress=sys.stderr.isatty(),
                jobs=args.jobs,
                strict=args.strict,
                lock_timeout=args.lock_timeout,
            )
        except (LogError, NotAMemoryError, MemoryFormatError, StorageError, ValueError, ConnectionError) as exc:
            print_text(f"robot-memory learn: error: {exc}", file=sys.stderr)
            return 2
    for _, problem in summary.failed:
        print_text(f"warning: skipped {problem}", file=sys.stderr)
    for notice in summary.notices:
        print_text(f"note: {notice}", file=sys.stderr)
    if args.verbose:
        for warning in summary.warnings:
            print_text(f"warning: {warning}", file=sys.stderr)
    if args.json:
        print(json.dumps(summary.to_json(), sort_keys=True))
    else:
        print_text(summary.line())
    return 1 if summary.failed else 0


def _info(args: argparse.Namespace) -> int:
    from .memory import Memory

    try:
        memory = Memory.open(args.memory)
        stats = memory.stats()
    except (NotAMemoryError, MemoryFormatError) as exc:
        print_text(f"robot-memory info: error: {exc}", file=sys.stderr)
        return 2
    stats["damaged_files"] = memory.damaged()
    if args.json:
        print(json.dumps(stats, sort_keys=True))
    else:
        largest = "-" if stats["largest_weight"] is None else f"{stats['largest_weight']:.3f}"
        print_text(
            f"{args.memory}: {stats['episodes']} episodes, {stats['tasks']} tasks, "
            f"{stats['designators']} designators ({stats['unresolved_designators']} links "
            f"unresolved), {stats['formulas']} formulas "
            f"({stats['taskless_formulas']} task-less), c = {stats['constant']:g}"
            f"{' (user set)' if stats['constant_user_set'] else ''}, largest weight {largest}, "
            f"{stats['weights']} weights"
            + (f" (prior variance {stats['prior_variance']:g})" if stats["prior_variance"] is not None else "")
            + (f", {stats['numeric_keys']} numeric keys binned" if stats.get("numeric_keys") else "")
        )
        if stats["damaged_files"]:
            print_text(
                f"warning: {', '.join(stats['damaged_files'])} do not match memory.json; "
                f"run 'robot-memory learn --memory {args.memory}' to regenerate them",
                file=sys.stderr,
            )
    return 0


def _seconds(text: str) -> float:
    """Parse a lock timeout from the command line: finite seconds, 0 or more."""
    try:
        return check_timeout(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``learn`` and ``info`` to the ``robot-memory`` command line."""
    p = subparsers.add_parser(
        "learn",
        help="learn CRAM plan logs and NEEMs into a memory",
        description="Learn episodes (semrec OWL files with designators next to each, NEEMs as "
        ".owl/.jsonld/.ttl files or triples.bson dumps, episode folders or directories of them) into a memory.",
    )
    p.add_argument(
        "episodes",
        nargs="*",
        metavar="EPISODE_OR_DIR",
        help="episodes to learn; none: only check the memory and regenerate damaged files",
    )
    p.add_argument("--memory", required=True, metavar="DIR", help="the memory directory (created if needed)")
    p.add_argument("--constant", type=float, metavar="C", help="the c of w = c + ln(count) (default: chosen)")
    p.add_argument(
        "--weights",
        choices=WEIGHT_MODES,
        help="backoff (a new memory's default): success estimates from every level of the designator, "
        "numbers binned (docs/success-estimates.md); closed-form: the thesis's c + ln(count); calibrated: "
        "a regression on property pairs (docs/calibrated-weights.md); default: keep the memory's",
    )
    p.add_argument(
        "--prior-variance",
        type=float,
        metavar="S2",
        help=f"variance of the calibrated weights' Gaussian prior (default {DEFAULT_PRIOR_VARIANCE:g}; "
        "implies --weights calibrated)",
    )
    p.add_argument("--keep-goal-perform", action="store_true", help="keep GOAL-PERFORM tasks (thesis table 7.4)")
    p.add_argument(
        "--abort-on-error", action="store_true", help="abort (memory unchanged) instead of skipping unreadable episodes"
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="treat an episode with an unresolved designator link (no or conflicting "
        "documents) as unreadable instead of learning it without that designator",
    )
    p.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="worker processes reading episodes (default: one per core; --dask local: workers)",
    )
    p.add_argument(
        "--mongodb",
        metavar="URI",
        help="read designators from this MongoDB (mongodb://host:port/database, database roslog if none) "
        "instead of the files next to each OWL file",
    )
    p.add_argument("--mongodb-collection", default=DESIGNATOR_COLLECTION, metavar="NAME", help="(default %(default)s)")
    p.add_argument(
        "--neem-collection",
        metavar="NAME",
        help="learn the KnowRob 2 NEEM whose triples are in this collection (usually 'triples') of the "
        "--mongodb database, as one episode",
    )
    p.add_argument(
        "--mongodb-timeout",
        type=float,
        default=MONGODB_TIMEOUT,
        metavar="SECONDS",
        help="give an episode up when no server answers within this (default %(default)g)",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="read and count the episodes on a Dask cluster: a scheduler address (tcp://host:8786), "
        "or 'local' for a local cluster of --jobs workers (docs/fleet.md)",
    )
    p.add_argument(
        "--partitions", type=int, metavar="N", help="chunks of episodes on the cluster (default: 4 per worker thread)"
    )
    p.add_argument(
        "--lock-timeout",
        type=_seconds,
        default=LOCK_TIMEOUT,
        metavar="SECONDS",
        help=f"how long to wait for another writer of the memory (default {LOCK_TIMEOUT:g})",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="print every reader warning")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(handler=_learn)
    p = subparsers.add_parser("info", help="summarise a memory")
    p.add_argument("--memory", required=True, metavar="DIR")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_info)
