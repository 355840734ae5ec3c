"""Several seeds of the protocol, one folder each, run side by side (thesis section 7.1.1).

One seed's training kitchens are one draw of what the memory learns from,
and its 200 test objects give a completion share a 95 % interval of about
±7 points, so ``robot-memory sim run`` repeats the whole protocol -- kitchens, training, tests -- with the seeds
``seed``, ``seed + 1``, ... in ``OUT/seed-<n>/`` (each a complete run that
:func:`sim_eval.protocol.run` can resume) and :mod:`sim_eval.report`
summarises them.  Seeds run in worker processes, one per core by default,
each seed as two jobs that need nothing of each other (:data:`JOBS`); each
seed's results do not depend on how many run at once.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from sim_eval.protocol import PHASES, Config, prepare, run

SEED_FOLDER = re.compile(r"seed-(\d+)")
#: What one finished seed reports back: per phase, (successes, objects).
Tally = dict[str, tuple[int, int]]
#: The column counted per phase where it is not ``success`` (``None``: a phase with no outcome to count).
SUCCESS_COLUMN: dict[str, str | None] = {"theory": "mln_success", "estimate": None}
#: A seed's phases as two jobs of about equal cost: the informed test runs plans
#: and needs no memory; the others learn the training kitchens and ask the memory.
JOBS = (tuple(p for p in PHASES if p != "informed"), ("informed",))


def seed_folder(out: Path, seed: int) -> Path:
    """Return the folder of seed ``seed`` in the run folder ``out``."""
    return out / f"seed-{seed}"


def seed_folders(out: Path) -> list[Path]:
    """Return the seed folders of a run, by seed.

    A run of the single-seed layout (phase CSVs directly in ``out``) is its
    own one folder.
    """
    found = sorted(
        (int(m.group(1)), p) for p in out.glob("seed-*") if (m := SEED_FOLDER.fullmatch(p.name)) and p.is_dir()
    )
    if found:
        return [p for _, p in found]
    return [out] if (out / "informed.csv").exists() else []


def _run_seed(out: Path, config: Config, phases: Sequence[str] = PHASES, progress: bool = False) -> Tally:
    tally = {}
    for phase, rows in run(out, config, phases, progress=progress).items():
        column = SUCCESS_COLUMN.get(phase, "success")
        if column is not None:
            tally[phase] = (sum(int(r[column]) for r in rows), len(rows))
    return tally


def run_seeds(
    out: Path, config: Config, seeds: int, workers: int | None = None, progress: bool = False
) -> dict[int, Tally]:
    """Run (or resume) ``seeds`` seeds from ``config.seed`` on, ``workers`` jobs at a time.

    ``workers`` defaults to one per core; a seed is two jobs (:data:`JOBS`).
    Returns each seed's successes per phase that has an outcome.
    """
    if seeds < 1:
        raise ValueError(f"seeds must be at least 1, not {seeds}")
    numbers = [config.seed + i for i in range(seeds)]
    workers = max(1, min(workers or os.cpu_count() or 1, len(JOBS) * seeds))
    out.mkdir(parents=True, exist_ok=True)
    if workers == 1:
        return {s: _run_seed(seed_folder(out, s), replace(config, seed=s), progress=progress) for s in numbers}
    found: dict[int, Tally] = {s: {} for s in numbers}
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
        # every seed's kitchens first (side by side), so that a seed's two jobs never sample them at once
        list(pool.map(prepare, [seed_folder(out, s) for s in numbers], [replace(config, seed=s) for s in numbers]))
        futures = {
            pool.submit(_run_seed, seed_folder(out, s), replace(config, seed=s), job): s
            for s in numbers
            for job in JOBS
        }
        for future in tqdm(as_completed(futures), total=len(futures), desc="seeds", unit="job", disable=not progress):
            found[futures[future]].update(future.result())
    return {s: {phase: found[s][phase] for phase in PHASES if phase in found[s]} for s in numbers}


def format_tallies(tallies: dict[int, Tally], phases: Sequence[str] = PHASES) -> str:
    """One line per seed: successes per phase."""
    lines = []
    for seed, tally in tallies.items():
        parts = [f"{phase} {tally[phase][0]}/{tally[phase][1]}" for phase in phases if phase in tally]
        lines.append(f"seed {seed}: " + ", ".join(parts))
    return "\n".join(lines)
