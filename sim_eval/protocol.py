"""The protocol of the evaluation (thesis section 7.1.1): training and tests, one CSV each.

* **training** -- in every training kitchen the robot displaces each object
  to the ``pancake_table`` with its training object designator, the log is
  written and learned into the memory right away (one :func:`memory_builder.learn`
  call per kitchen log: lifelong, incremental learning);
* **informed** test -- in every test kitchen the same with the training
  object designators (which carry the dummy property there);
* **naive** completion test -- the test object designator (no location) is
  completed with the rows of table 7.2 in table order until a displacement
  succeeds; the CSV has the number of tries;
* **mln** completion test and **theory** (the theoretical test) -- they ask
  the learned memory; the theoretical test runs no plans, so its kitchens
  have no world and no log;
* **estimate** -- the memory's success estimate alone, for the test kitchens
  beyond the first ``n_test``.

The completion tests (naive, mln, theory) run in the first ``n_test`` test
kitchens.  The informed test runs in those and in ``n_estimate`` more, whose
objects only the success estimate asks about: a success estimate costs a
displacement and one inference, a completion several of each, so the success
lines get the test objects their intervals need (a paired Brier difference
varies by 0.08 to 0.09 an object: about 7,000 objects for an interval of
+-0.002) at about a quarter of the cost of as many whole test kitchens.

The strategies are :mod:`sim_eval.strategies`; this module runs them.

Every phase writes ``OUT/<phase>/<kitchen>/`` (the episode's ``log.owl`` and
designator files, then ``results.csv``) and finally ``OUT/<phase>.csv``.  A
kitchen whose ``results.csv`` exists is finished and is not run again, so an
interrupted run resumes where it stopped; the run is deterministic, and the
learner recognises an episode it has learned already, so redoing a kitchen
that was interrupted after learning changes nothing.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

from memory_builder.log_writer import Episode
from sim_eval.csv_files import read_csv, write_csv
from sim_eval.plans import Plans, SimClock
from sim_eval.sampling import Kitchen, SampledObject, load_kitchens, sample_kitchens, save_kitchens
from sim_eval.strategies import Strategy, strategy_for
from sim_eval.tables import THESIS_TABLES, Tables

RESULTS = "results.csv"
PHASES = ("training", "informed", "naive", "mln", "theory", "estimate")
#: Phases that only infer: their strategies get no :class:`Plans` (``None``).
INFERENCE_PHASES = frozenset({"theory", "estimate"})
#: Phases of the first ``n_test`` test kitchens only (the informed test has them all).
COMPLETION_PHASES = frozenset({"naive", "mln", "theory"})
MEMORY = "memory"

#: Learn episode folders into a memory directory (``memory_builder.learn``).
Learner = Callable[[Sequence[Path], Path], Any]


@dataclass(frozen=True)
class Config:
    """What a run is; stored as ``OUT/config.json`` so that a resumed run cannot differ."""

    n_train: int = 20
    #: 20 test kitchens of 10 objects: 1,000 test objects for the completions over the five default seeds
    n_test: int = 20
    n_objects: int = 10
    seed: int = 0
    #: the memory's weight mode (``robot-memory learn --weights``)
    weights: str = "backoff"
    #: more test kitchens for the success estimates alone: 7,500 test objects in all over the five default seeds
    n_estimate: int = 130

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Config:
        """Read a stored ``config.json``; one written before ``n_estimate`` existed had none."""
        return cls(**{"n_estimate": 0, **data})


def _object_columns(kitchen: Kitchen, obj: SampledObject) -> dict[str, Any]:
    return {
        "kitchen": kitchen.name,
        "object": obj.index,
        "type": obj.type,
        "location": obj.location,
        "x": obj.position[0],
        "y": obj.position[1],
        "z": obj.position[2],
    }


def run_kitchen(
    kitchen: Kitchen, strategy: Strategy, episode: Episode | None, tables: Tables = THESIS_TABLES
) -> list[dict[str, Any]]:
    """Spawn the kitchen in a fresh world and run ``strategy`` for each object in turn.

    Without an ``episode`` no world is spawned and the strategy gets no plans.
    """
    from sim_eval.robot import Robot  # pybullet, only where a kitchen is simulated
    from sim_eval.world import KitchenWorld

    world = KitchenWorld() if episode is not None else None
    try:
        plans = None
        if world is not None:
            assert episode is not None  # a world is made only for an episode (above)
            world.spawn(kitchen.objects)
            plans = Plans(Robot(world), episode, SimClock(), tables)
        return [{**_object_columns(kitchen, obj), **strategy(plans, obj, tables)} for obj in kitchen.objects]
    finally:
        if world is not None:
            world.close()


def episode_seed(config: Config, phase: str, index: int) -> int:
    """Return the seed of a kitchen's episode writer, distinct per phase and kitchen.

    That way designator IDs never repeat across the episodes of one experiment
    (log format Q2).
    """
    return config.seed * 100_000 + PHASES.index(phase) * 1_000 + index


def run_phase(
    out: Path,
    phase: str,
    kitchens: Sequence[Kitchen],
    config: Config,
    strategy: Strategy,
    learner: Learner | None = None,
    tables: Tables = THESIS_TABLES,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Run one phase over ``kitchens``, skipping finished ones; return all rows.

    Phases in :data:`INFERENCE_PHASES` run no plans and write no log.
    """
    rows: list[dict[str, Any]] = []
    for index, kitchen in enumerate(tqdm(kitchens, desc=phase, unit="kitchen", disable=not progress)):
        folder = out / phase / kitchen.name
        if (folder / RESULTS).exists():
            rows += read_csv(folder / RESULTS)
            continue
        episode = (
            None
            if phase in INFERENCE_PHASES
            else Episode(seed=episode_seed(config, phase, index), experiment=f"sim_eval {phase} {kitchen.name}")
        )
        kitchen_rows = run_kitchen(kitchen, strategy, episode, tables)
        if episode is not None:
            episode.write(folder)
        if learner is not None:
            learner([folder], out / MEMORY)
        write_csv(folder / RESULTS, kitchen_rows)
        rows += kitchen_rows
    write_csv(out / f"{phase}.csv", rows)
    return rows


def prepare(out: Path, config: Config, tables: Tables = THESIS_TABLES) -> list[Kitchen]:
    """Create ``out`` with its config and kitchens, or check a run being resumed."""
    out.mkdir(parents=True, exist_ok=True)
    config_path = out / "config.json"
    if config_path.exists():
        stored = Config.from_json(json.loads(config_path.read_text()))
        if stored != config:
            hint = ""
            if replace(stored, n_estimate=config.n_estimate) == config:
                n = stored.n_estimate
                hint = f" (it has {n} estimate kitchens: resume it with `sim run --estimate {n}`)"
            raise ValueError(f"{out} holds a run with {stored}; it cannot be resumed with {config}{hint}")
        return load_kitchens(out / "kitchens.json")
    kitchens = sample_kitchens(config.n_train, config.n_test + config.n_estimate, config.n_objects, config.seed, tables)
    save_kitchens(kitchens, out / "kitchens.json")
    config_path.write_text(json.dumps(asdict(config), indent=1) + "\n")
    return kitchens


def phase_kitchens(phase: str, kitchens: Sequence[Kitchen], config: Config) -> list[Kitchen]:
    """Return the kitchens ``phase`` runs in, in order (module docstring).

    Training has the training kitchens and the informed test every test
    kitchen.  The completion tests have the first ``config.n_test`` test
    kitchens and the estimate phase the others.
    """
    if phase == "training":
        return [k for k in kitchens if not k.test]
    tests = [k for k in kitchens if k.test]
    if phase in COMPLETION_PHASES:
        return tests[: config.n_test]
    return tests[config.n_test :] if phase == "estimate" else tests


def default_learner(folders: Sequence[Path], memory_dir: Path, weights: str = "backoff") -> Any:
    """Learn the episodes in ``folders`` into the memory ``memory_dir`` with weight mode ``weights``."""
    from memory_builder import learn

    return learn(folders, memory_dir, weights=weights)


def run(
    out: Path,
    config: Config = Config(),
    phases: Sequence[str] = PHASES,
    learner: Learner | None = None,
    tables: Tables = THESIS_TABLES,
    progress: bool = False,
) -> dict[str, list[dict[str, Any]]]:
    """Run (or resume) the phases of the protocol in ``out``; return each phase's rows.

    The default learner learns each training kitchen's episode with the
    configuration's weight mode.
    """
    kitchens = prepare(out, config, tables)
    learner = learner or functools.partial(default_learner, weights=config.weights)
    results = {}
    for phase in phases:
        results[phase] = run_phase(
            out,
            phase,
            phase_kitchens(phase, kitchens, config),
            config,
            strategy_for(phase, out / MEMORY),
            learner if phase == "training" else None,
            tables,
            progress,
        )
    return results
