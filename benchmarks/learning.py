"""Learning speed of memory_builder; run on demand:

    .venv/bin/python benchmarks/learning.py [--episodes 100] [--tasks-per-episode 60] [--sizes 10,100,1000]
    .venv/bin/python benchmarks/learning.py --real [DIR]     # the public real logs (default ../shared/reallogs/semrec)

1. Tasks learned per second: ``learn()`` of generated episodes (log_writer)
   into a new memory -- OWL parse, task tree, join, normalisation, counting,
   writing the memory -- with one process (the baseline) and with one worker
   per core; target >= 2,000 tasks/s.  rdflib's RDF/XML parser is most of
   a task's time; its share is printed.
2. The cost of adding one episode to memories of 10, 100 and 1,000 episodes,
   split into the in-memory update (``Memory.add_episode``; target:
   independent of the memory size) and regenerating the files (``save``).

With ``--real`` it learns the public semrec runs instead:
per run the OWL tasks, the tasks learned, their formulas and unresolved
designator links, then all runs together with one process and one per core.

With ``--baseline REV`` the throughput is measured for the git revision REV
too, in the same run and on the same episode files: each version learns them
in its own process (a ``git worktree`` of REV, with this checkout's venv),
alternately, three times; the best of each counts and their ratio is
printed.  Learning must be no slower than before the restructuring of December 2026:
``--baseline caf6937``.

With ``--neems`` it learns the public NEEMs: per NEEM its
actions, the tasks learned, those dropped by reason, the failures and the
seconds (target: the 2020 JSON-LD NEEM in <= 5 s), then tasks per second
beside the same figure for the semrec runs, measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import random
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


from memory_builder import owl_reader  # noqa: E402
from memory_builder.designator import Designator  # noqa: E402
from memory_builder.episodes import DocumentCache, EpisodeSource, read_episode  # noqa: E402
from memory_builder.learning import learn  # noqa: E402
from memory_builder.log_writer import Episode, PoseStamped  # noqa: E402
from memory_builder.machine import usable_cores  # noqa: E402
from memory_builder.memory import EpisodeRecord, Memory  # noqa: E402
from memory_builder.mln_design import NO_FAILURE  # noqa: E402

OBJECTS = ["MUG", "CUP", "PLATE", "BOWL", "SPOON", "FORK", "KNIFE", "PANCAKE-MAKER"]
PLACES = ["Cupboard", "CounterTop", "Table", "Sink", "Fridge", "Drawer"]
NAMES = ["kitchen_sink_block", "pancake_table", "kitchen_island", "fridge_area"]
COLORS = ["RED", "BLUE", "WHITE", "GREEN"]


def make_episode(seed: int, tasks: int) -> Episode:
    """An episode of about ``tasks`` tasks: ACHIEVE goals with object and
    location parameters, perceptions, performs (some failing) and bookkeeping."""
    rng = random.Random(seed)
    ep = Episode(seed=seed)
    t = 0.0
    root = ep.begin_task("ANONYMOUS-TOP-LEVEL", t)
    while len(ep.tasks) < tasks:
        t += 1.0
        obj = Designator(
            "object",
            (
                ("TYPE", rng.choice(OBJECTS)),
                ("COLOR", rng.choice(COLORS)),
                ("AT", Designator("location", (("ON", rng.choice(PLACES)), ("NAME", rng.choice(NAMES))))),
            ),
        )
        loc = Designator("location", (("ON", rng.choice(PLACES)), ("NAME", rng.choice(NAMES))))
        goal = ep.begin_task(
            "GOAL-ACHIEVE",
            t,
            parent=root,
            goal_pattern=[["LOC", "?OBJ", "?LOC"]],
            parameters={"?OBJ": obj, "?LOC": loc},
        )
        handler = ep.begin_task("WITH-FAILURE-HANDLING", t + 0.1, parent=goal)
        perceive = ep.begin_task(
            "GOAL-PERCEIVE-OBJECT",
            t + 0.2,
            parent=handler,
            goal_pattern=["A", "?OBJ-DESIG"],
            parameters={"?OBJ-DESIG": obj},
        )
        uima = ep.begin_task("UIMA-PERCEIVE", t + 0.3, parent=perceive)
        ep.attach(uima, obj, role="perceptionRequest")
        ep.end_task(uima, t + 0.4)
        ep.end_task(perceive, t + 0.5)
        perform = ep.begin_task("GOAL-PERFORM", t + 0.6, parent=handler)
        ep.attach(
            perform,
            Designator("action", (("TO", "GRASP"), ("OBJ", obj))),
            poses={"POSE": PoseStamped("map", (rng.random(), rng.random(), 0.9))},
        )
        if rng.random() < 0.3:
            ep.fail(perform, "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE", t + 0.7)
            ep.catch(handler, perform)
        ep.end_task(perform, t + 0.8)
        park = ep.begin_task("PARK-ARMS", t + 0.85, parent=goal)
        ep.end_task(park, t + 0.9)
        ep.end_task(handler, t + 0.9)
        ep.end_task(goal, t + 0.95)
    ep.end_task(root, t + 1.0)
    return ep


def real_logs(folder: Path) -> None:
    """What each real run gives, and tasks per second for all of them."""
    owls = sorted(folder.glob("*/*.owl"))
    if not owls:
        raise SystemExit(f"no */*.owl under {folder}")
    owl_tasks = {owl: len(owl_reader.read_owl(owl).tasks) for owl in owls}
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'run':32} {'OWL tasks':>9} {'learned':>8} {'formulas':>8} {'unresolved links':>16}")
        for owl in owls:
            summary = learn([owl], Path(tmp) / owl.parent.name, jobs=1)
            print(
                f"{owl.parent.name:32} {owl_tasks[owl]:9d} {summary.tasks:8d} "
                f"{summary.stats['formulas']:8d} {summary.unresolved_designators:16d}"
            )
        total = sum(owl_tasks.values())
        print(f"all {len(owls)} runs, {total} OWL tasks, into a new memory:")
        rates = {}
        for jobs in (1, usable_cores()):
            start = time.perf_counter()
            summary = learn(owls, Path(tmp) / f"all-{jobs}", jobs=jobs)
            elapsed = time.perf_counter() - start
            rates[jobs] = total / elapsed
            print(
                f"  {jobs} process(es): {elapsed:.2f} s = {rates[jobs]:,.0f} OWL tasks/s, "
                f"{summary.tasks / elapsed:,.0f} learned tasks/s ({summary.tasks} tasks, "
                f"{summary.stats['formulas']} formulas, {summary.unresolved_designators} unresolved links)"
                + (f", {rates[jobs] / rates[1]:.2f}x the single process" if jobs > 1 else "")
            )


def _learned_per_second(paths: list[Path], memory: Path) -> tuple[float, int, float]:
    start = time.perf_counter()
    summary = learn(paths, memory, jobs=1)
    elapsed = time.perf_counter() - start
    return elapsed, summary.tasks, summary.tasks / elapsed


def neems(folder: Path, semrec: Path) -> None:
    """Each public NEEM learned alone, then learned tasks per
    second of all NEEMs and of all semrec runs (one process each)."""
    warnings.simplefilter("ignore")  # the semrec runs have no designator dumps: one warning each
    paths = sorted(p for p in folder.iterdir() if p.is_dir())
    if not paths:
        raise SystemExit(f"no NEEM folders under {folder}")
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'NEEM':34} {'actions':>7} {'learned':>7} {'failed':>6} {'seconds':>7}  dropped (reason: actions)")
        for path in paths:
            start = time.perf_counter()
            summary = learn([path], Path(tmp) / path.name, jobs=1)
            elapsed = time.perf_counter() - start
            failed = sum(n for e, n in Memory.open(Path(tmp) / path.name).examples.items() if e.failure != NO_FAILURE)
            reasons: dict[str, int] = {}
            for d in summary.dropped_actions:
                reasons[d["reason"]] = reasons.get(d["reason"], 0) + d["actions"]
            actions = summary.tasks + sum(reasons.values())
            print(
                f"{path.name:34} {actions:7d} {summary.tasks:7d} {failed:6d} {elapsed:7.2f}  "
                + ", ".join(f"{r}: {n}" for r, n in sorted(reasons.items()))
            )
            if path.name.startswith("soma-"):
                print(f"{'':34} target <= 5 s for the 2020 JSON-LD NEEM: {'met' if elapsed <= 5 else 'MISSED'}")
        neem_time, neem_tasks, neem_rate = _learned_per_second(paths, Path(tmp) / "all-neems")
        print(f"all {len(paths)} NEEMs, one process: {neem_time:.2f} s, {neem_tasks} tasks = {neem_rate:,.0f} tasks/s")
        owls = sorted(semrec.glob("*/*.owl"))
        if owls:
            cram_time, cram_tasks, cram_rate = _learned_per_second(owls, Path(tmp) / "all-semrec")
            print(
                f"all {len(owls)} semrec runs, one process: {cram_time:.2f} s, {cram_tasks} tasks = "
                f"{cram_rate:,.0f} tasks/s; NEEMs {neem_rate / cram_rate:.2f}x the semrec rate"
            )


#: one timed learn() in a fresh process, importing memory_builder from argv[1]
THROUGHPUT = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from memory_builder import learn
owls, target, jobs = json.loads(sys.argv[2]), sys.argv[3], int(sys.argv[4])
start = time.perf_counter()
learn(owls, target, jobs=jobs)
print(time.perf_counter() - start)
"""


def compare_with(revision: str, owls: list[Path], root: Path, tasks: int, jobs: int) -> None:
    """Learn ``owls`` with this checkout and with ``revision`` alternately, each in a fresh process.

    The best of three runs of each counts.
    """
    checkout = Path(__file__).resolve().parents[1]
    worktree = root / "baseline"
    subprocess.run(
        ["git", "-C", str(checkout), "worktree", "add", "-q", "--detach", str(worktree), revision], check=True
    )
    try:
        best = {"this checkout": float("inf"), revision: float("inf")}
        for round_ in range(3):
            for name, code in (("this checkout", checkout), (revision, worktree)):
                target = root / f"compare-{round_}-{name.replace(' ', '-')}"
                done = subprocess.run(
                    [
                        sys.executable,
                        "-c",
                        THROUGHPUT,
                        str(code),
                        json.dumps([str(o) for o in owls]),
                        str(target),
                        str(jobs),
                    ],
                    capture_output=True,
                    text=True,
                    check=True,
                    cwd=root,
                )
                best[name] = min(best[name], float(done.stdout.strip().splitlines()[-1]))
        print(f"  same episodes, {jobs} process(es), best of 3 alternating runs:")
        for name, seconds in best.items():
            print(f"    {name:>14}: {seconds:.2f} s = {tasks / seconds:,.0f} OWL tasks/s")
        ratio = best[revision] / best["this checkout"]
        print(f"    this checkout is {ratio:.2f}x {revision}'s rate ({'no slower' if ratio >= 0.95 else 'SLOWER'})")
    finally:
        subprocess.run(["git", "-C", str(checkout), "worktree", "remove", "--force", str(worktree)], check=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    reallogs = Path(__file__).resolve().parents[2] / "shared" / "reallogs"
    for flag, folder, what in (("--real", "semrec", "real logs"), ("--neems", "neems", "NEEMs")):
        parser.add_argument(
            flag,
            nargs="?",
            const=str(reallogs / folder),
            metavar="DIR",
            help=f"learn the public {what} in DIR instead (default ../shared/reallogs/{folder})",
        )
    parser.add_argument("--tasks-per-episode", type=int, default=60)
    parser.add_argument(
        "--episodes",
        type=int,
        default=100,
        help="episodes for the throughput run (100: a few seconds, so that starting "
        "the worker processes and writing the memory are amortised)",
    )
    parser.add_argument("--sizes", default="10,100,1000")
    parser.add_argument("--baseline", metavar="REV", help="also measure git revision REV's throughput, in this run")
    args = parser.parse_args()
    if args.real:
        real_logs(Path(args.real))
        return
    if args.neems:
        neems(Path(args.neems), Path(args.neems).parent / "semrec")
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        owls = [
            make_episode(i, args.tasks_per_episode).write(root / f"episode-{i}", json_file=False)
            for i in range(args.episodes)
        ]
        owl_tasks = args.episodes * args.tasks_per_episode
        print(f"throughput: learn() of {args.episodes} episodes, {owl_tasks} OWL tasks, into a new memory")
        rates = {}
        for jobs in (1, usable_cores()):
            start = time.perf_counter()
            summary = learn(owls, root / f"throughput-{jobs}", jobs=jobs)
            elapsed = time.perf_counter() - start
            rates[jobs] = owl_tasks / elapsed
            print(
                f"  {jobs} process(es): {elapsed:.2f} s = {rates[jobs]:,.0f} OWL tasks/s "
                f"({summary.tasks / elapsed:,.0f} kept tasks/s; {summary.tasks} kept after the filter)"
                + (f", {rates[jobs] / rates[1]:.2f}x the single process" if jobs > 1 else "")
            )
        best = max(rates.values())
        print(f"  target >= 2,000 OWL tasks/s: {'met' if best >= 2000 else 'MISSED'} ({best:,.0f})")
        if args.baseline:
            for jobs in (1, usable_cores()):
                compare_with(args.baseline, owls, root, owl_tasks, jobs)
        cache = DocumentCache()
        results = [
            read_episode(EpisodeSource(owl, owl.parent / "logged_designators.bson"), cache=cache) for owl in owls
        ]

        start = time.perf_counter()
        for owl in owls:
            owl_reader._parse(owl)
        parse = time.perf_counter() - start
        print(
            f"  rdflib's RDF/XML parser alone, one process: {parse:.2f} s "
            f"(ceiling {owl_tasks / parse:,.0f} OWL tasks/s per process)"
        )

        print("adding one episode to a memory of N episodes (median of 5):")
        for size in sizes:
            memory = Memory(root / f"memory-{size}")
            for i in range(size):  # distinct episodes: vary the content hash of the read results
                r = results[i % len(results)]
                record = EpisodeRecord(
                    f"{i:064x}", f"{r.record.source}#{i}", r.record.tasks, r.record.designators, r.record.databases, 0
                )
                memory.add_episode(record, r.counts)
            extra = make_episode(10_000 + size, args.tasks_per_episode).write(root / f"extra-{size}", json_file=False)
            new = read_episode(EpisodeSource(extra, extra.parent / "logged_designators.bson"))
            add_times, save_times = [], []
            for repeat in range(5):
                record = EpisodeRecord(f"new{size}-{repeat}", "extra", 1, 1, 1, 0)
                t0 = time.perf_counter()
                memory.add_episode(record, new.counts)
                t1 = time.perf_counter()
                memory.save()
                t2 = time.perf_counter()
                add_times.append(t1 - t0)
                save_times.append(t2 - t1)
            add, save = sorted(add_times)[2], sorted(save_times)[2]
            print(
                f"  N = {size:5d}: update {add * 1e3:8.3f} ms, writing files {save * 1e3:8.1f} ms "
                f"({memory.formula_count} formulas)"
            )


if __name__ == "__main__":
    main()
