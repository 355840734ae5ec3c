"""Fleet learning speed; run on demand:

    .venv/bin/python benchmarks/fleet.py [--episodes 10000] [--tasks-per-episode 60] [--workers 2]

Generates ``--episodes`` episodes of about ``--tasks-per-episode`` OWL tasks
each (``benchmarks/learning.py``'s generator: 10,000 x 60 = 600,000 tasks),
once, into ``out/bench-fleet/episodes-N``, and learns them into a new memory
three ways, each in its own process: one process (the baseline), the local
process pool (``--jobs``, one worker per core), and a Dask ``LocalCluster`` of
``--workers`` single-threaded worker processes (``learn(..., client=...)``).
Per way: seconds, OWL tasks per second and the ratio to the baseline, the
peak resident memory of the learning (client) process, and the memory's
formulas and size on disk; the three memories must be byte-identical.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

WAYS = ("one process", "process pool", "Dask LocalCluster")


def generate(folder: Path, episodes: int, tasks: int) -> list[Path]:
    """The episodes' OWL files, written unless a previous run left them all."""
    from learning import make_episode

    done = folder / "complete"
    owls = [folder / f"episode-{i:05d}" / "log.owl" for i in range(episodes)]
    if done.exists() and done.read_text() == f"{episodes} {tasks}":
        return owls
    start = time.perf_counter()
    for i, owl in enumerate(owls):
        make_episode(i, tasks).write(owl.parent, json_file=False)
        if i % 1000 == 999:
            print(f"  generated {i + 1} episodes ({time.perf_counter() - start:.0f} s)", flush=True)
    done.write_text(f"{episodes} {tasks}")
    return owls


def worker(way: str, episodes_dir: Path, memory: Path, workers: int) -> None:
    """Child process: learn every episode of ``episodes_dir`` the given way; print JSON."""
    from memory_builder import fleet, learn

    start = time.perf_counter()
    if way == "Dask LocalCluster":
        with fleet.connect("local", workers) as client:
            start = time.perf_counter()  # the cluster's start is not learning
            summary = learn([episodes_dir], memory, client=client)
    else:
        summary = learn([episodes_dir], memory, jobs=1 if way == "one process" else None)
    seconds = time.perf_counter() - start
    files = sorted(p for p in memory.rglob("*") if p.is_file() and not p.is_symlink())
    print(
        json.dumps(
            {
                "seconds": seconds,
                "tasks": summary.tasks,
                "episodes": len(summary.learned),
                "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                "formulas": summary.stats["formulas"],
                "bytes": sum(p.stat().st_size for p in files if "generations" in p.parts),
                "digest": hashlib.sha256((memory / "memory.json").read_bytes()).hexdigest(),
            }
        )
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10_000)
    parser.add_argument("--tasks-per-episode", type=int, default=60)
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (default 2)")
    parser.add_argument("--worker", choices=WAYS, help=argparse.SUPPRESS)
    parser.add_argument("--episodes-dir", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--memory", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.worker, args.episodes_dir, args.memory, args.workers)
        return 0
    folder = ROOT / "out" / "bench-fleet" / f"episodes-{args.episodes}"
    folder.mkdir(parents=True, exist_ok=True)
    print(f"{args.episodes} episodes of about {args.tasks_per_episode} OWL tasks in {folder}")
    owls = generate(folder, args.episodes, args.tasks_per_episode)
    owl_tasks = len(owls) * args.tasks_per_episode
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for way in WAYS:
            command = [sys.executable, __file__, "--worker", way, "--episodes-dir", str(folder)]
            command += ["--memory", str(Path(tmp) / way.replace(" ", "-")), "--workers", str(args.workers)]
            done = subprocess.run(command, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"  {way}: failed\n{done.stderr[-2000:]}")
                return 1
            results[way] = json.loads(done.stdout.strip().splitlines()[-1])
    base = results["one process"]["seconds"]
    print(
        f"{'way':20s} {'seconds':>9s} {'OWL tasks/s':>12s} {'ratio':>6s} {'client peak MB':>15s} "
        f"{'formulas':>9s} {'memory MB':>10s}"
    )
    for way, r in results.items():
        print(
            f"{way:20s} {r['seconds']:9.1f} {owl_tasks / r['seconds']:12,.0f} {base / r['seconds']:6.2f} "
            f"{r['peak_mb']:15.0f} {r['formulas']:9,d} {r['bytes'] / 1e6:10.1f}"
        )
    same = len({r["digest"] for r in results.values()}) == 1
    print(f"memories byte-identical: {'yes' if same else 'NO'}; {results['one process']['tasks']:,} tasks kept")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
