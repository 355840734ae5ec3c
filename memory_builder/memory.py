"""The on-disk memory.

A memory is a directory::

    memory.json            source of truth: format version, constant c (and
                           whether the user set it), learned episodes (content
                           hash, robot run, source, sizes), counts per formula key of the
                           task MLN and of the task-less MLN, every task as an
                           example (goal, outcome, features), the weight mode
                           and, when calibrated, its fitted parameters, stats
    memory.mln             task MLN (listing 4.25 declarations, w = c + ln(count),
                           or calibrated weights: memory_builder.calibration)
    memory-taskless.mln    task-less MLN (thesis 6.2 footnote 4)
    training.db            one training database per distinct formula key,
    training-taskless.db   preceded by a "// count: N" comment, separated by ---
    memory.pracmln         ZIP project: mlns/, dbs/, learn.conf, query.conf
    formulas.sqlite        both MLNs' formulas, weights and counts, looked up by
                           task and property, for opening without memory.json
                           (memory_builder.formula_store)
    .lock                  filelock serialising writers

The pracmln files are regenerated from the counts on every save, and each
save is one atomic step: all files go into a new generation directory that
then becomes current (:mod:`memory_builder.storage`; the names above are
links into it).  ``memory.json`` is validated on open
(:mod:`memory_builder.memory_schema`) and holds the SHA-256 of every derived
file, so a damaged or edited derived file is detected: ``learn`` regenerates
it, queries say how to.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from pathlib import Path
from typing import Any

from . import backoff, binning, calibration, formula_store, memory_codec, memory_schema, storage
from .errors import MemoryFormatError, NotAMemoryError
from .files import read_regular
from .formula_store import FORMULA_STORE_FILE
from .memory_codec import FORMAT, FORMAT_VERSION, EpisodeRecord
from .mln_design import GoalFormula, TaskFormula
from .mln_views import (
    DB_FILE,
    MEMORY_FILE,
    MLN_FILE,
    TASKLESS_DB_FILE,
    TASKLESS_MLN_FILE,
    MLNView,
    TasklessMLN,
    TaskMLN,
)
from .novelty import Known
from .project import project_bytes
from .training import EpisodeCounts
from .weight_modes import STRATEGIES
from .weights import ConstantCheck, choose_constant, log_world_count, log_world_count_taskless

#: The weight modes: the thesis's closed form, :mod:`calibration`'s and
#: :mod:`backoff`'s (a new memory's default); :mod:`weight_modes` has their strategies.
WEIGHT_MODES = memory_schema.WEIGHT_MODES
CLOSED_FORM, CALIBRATED, BACKOFF = WEIGHT_MODES
#: the modes whose weights are fitted to the task examples
FITTED = tuple(mode for mode in WEIGHT_MODES if STRATEGIES[mode].fitted)
PROJECT_FILE = "memory.pracmln"
#: the largest memory.json read (a memory of a million formulas writes about 300 MB)
MAX_MEMORY_BYTES = 4 * 2**30
#: the files derived from memory.json, in the order a save writes them (memory.json last)
DERIVED_FILES = (MLN_FILE, TASKLESS_MLN_FILE, DB_FILE, TASKLESS_DB_FILE, PROJECT_FILE, FORMULA_STORE_FILE)


class Memory:
    """A lifelong-learned memory: counts per formula, files derived from them."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        #: where the files are read from: the current generation (:mod:`storage`)
        self.generation = storage.generation(self.directory)
        #: SHA-256 of each derived file as memory.json records it (empty in older memories)
        self.digests: dict[str, str] = {}
        self.user_constant: float | None = None
        #: task contexts dropped by normalisation (log format §5.7); fixed per memory
        self.dropped_contexts: tuple[str, ...] | None = None
        self.episodes: dict[str, EpisodeRecord] = {}
        self.task_counts: Counter = Counter()
        self.taskless_counts: Counter = Counter()
        #: every learned task as an example (:class:`~memory_builder.training.Example`) -> count
        self.examples: Counter = Counter()
        #: False for a memory learned before examples were kept: it cannot be calibrated
        self.examples_complete = True
        self.weight_mode = BACKOFF
        self.prior_variance = memory_schema.DEFAULT_PRIOR_VARIANCE
        #: theta and intercepts of the calibrated weights (:mod:`calibration`), fitted on save
        self.parameters: dict[TaskFormula | GoalFormula, float] = {}
        #: the back-off weights' parameters and numeric bins (:mod:`backoff`, :mod:`binning`), fitted on save
        self.backoff = backoff.Parameters()
        self.bins = binning.Bins()
        #: the goals to refit on the next fit; None: all
        self.stale: set[calibration.Goal] | None = None
        self._ln_worlds: tuple[tuple, float, float] = ((), 0.0, 0.0)  # (what they were counted of, ln |X| twice)
        #: the memory's two MLNs (:mod:`mln_views`)
        self.task_mln: MLNView = TaskMLN(self)
        self.taskless_mln: MLNView = TasklessMLN(self)

    @property
    def views(self) -> tuple[MLNView, MLNView]:
        """The task MLN and the task-less MLN."""
        return (self.task_mln, self.taskless_mln)

    def forget_derived(self) -> None:
        """Drop what the views computed: the counts, the bins or the weights changed."""
        for view in self.views:
            view.forget()

    # -- paths (in the current generation) -------------------------------------
    memory_path = property(lambda self: self.generation / MEMORY_FILE)
    project_path = property(lambda self: self.generation / PROJECT_FILE)

    @staticmethod
    def lock(directory: str | Path, timeout: float = storage.LOCK_TIMEOUT):
        """Return the lock serialising writers of the memory in ``directory``.

        It is a context manager; :class:`~memory_builder.storage.StorageError` if it cannot be had.
        """
        return storage.lock(Path(directory), timeout)

    # -- loading -------------------------------------------------------------
    @classmethod
    def open(cls, directory: str | Path, generation: Path | None = None) -> Memory:
        """Open the memory in ``directory``, at its current generation or at ``generation``.

        :class:`NotAMemoryError` if there is none, :class:`MemoryFormatError`
        naming the field if ``memory.json`` is damaged, or if ``generation`` is
        gone (saves remove old generations).
        """
        directory = Path(directory)
        memory = cls(directory)
        if generation is not None and generation != memory.generation:
            if not (generation / MEMORY_FILE).is_file():
                raise MemoryFormatError(
                    f"{directory}: the generation {generation.name} opened before is gone (later saves removed it); "
                    f"open the memory again"
                )
            memory.generation = generation
        path = memory.memory_path
        if not path.is_file():
            if (directory / storage.CURRENT).is_symlink():
                raise MemoryFormatError(
                    f"{directory}: {storage.CURRENT} names {memory.generation}, which holds no "
                    f"{MEMORY_FILE}; the memory is damaged"
                )
            raise NotAMemoryError(f"{directory}: not a robot memory (no {MEMORY_FILE})")
        try:
            text = read_regular(path, MAX_MEMORY_BYTES).decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise MemoryFormatError(f"{path}: unreadable ({exc})") from exc
        data = memory_schema.loads(text, str(path))
        if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("version") != FORMAT_VERSION:
            raise MemoryFormatError(f"{path}: not a {FORMAT} file of version {FORMAT_VERSION}")
        memory_schema.validate(data, str(path))
        memory_codec.decode(memory, data, str(path))
        return memory

    @classmethod
    def open_or_create(cls, directory: str | Path) -> Memory:
        """Open the memory in ``directory``, or a new empty one if there is none yet.

        A directory with memory files but no ``memory.json`` is refused, never
        overwritten.
        """
        directory = Path(directory)
        if directory.exists() and not directory.is_dir():
            raise NotAMemoryError(f"{directory}: not a directory")
        if (storage.generation(directory) / MEMORY_FILE).exists() or (directory / storage.CURRENT).is_symlink():
            return cls.open(directory)
        traces = [name for name in DERIVED_FILES if (directory / name).exists()]
        if storage.has_generations(directory):
            traces.append(storage.GENERATIONS)
        if traces:
            raise MemoryFormatError(
                f"{directory}: holds {', '.join(traces)} but no {MEMORY_FILE}: a damaged memory; "
                f"restore {MEMORY_FILE} or learn into a new directory (nothing was changed)"
            )
        return cls(directory)

    # -- learning ------------------------------------------------------------
    def add_episode(self, record: EpisodeRecord, counts: EpisodeCounts) -> bool:
        """Add one episode's counts (O(size of the episode)); False if it repeats a learned one."""
        known = self.known()
        if known.repeat_of(record) is not None:
            return False
        self.add_episodes([record], counts, known)
        return True

    def known(self) -> Known:
        """Return the learned episodes, for :mod:`novelty`'s rule."""
        return Known.of(self.episodes.values())

    def add_episodes(self, records: list[EpisodeRecord], counts: EpisodeCounts, known: Known | None = None) -> None:
        """Add new episodes and their summed counts (none repeating a learned one or another).

        ``known``: :meth:`known`, if the caller has it already.
        """
        known = self.known() if known is None else known
        for record in records:
            repeated = known.repeat_of(record)
            if repeated is not None:
                raise ValueError(f"episode {record.source} learned already or given twice (as {repeated})")
            known.add(record)
        self.episodes.update((r.hash, r) for r in records)
        self.task_counts.update(counts.task)
        self.taskless_counts.update(counts.taskless)
        self.examples.update(counts.examples)
        if self.stale is not None:
            self.stale.update(map(calibration.goal_of, counts.examples))
        self.forget_derived()

    def set_weights(self, mode: str, prior_variance: float | None = None) -> bool:
        """Use the weight mode ``mode`` (:data:`WEIGHT_MODES`) from now on; True if that changes the memory.

        ValueError if it cannot be calibrated.
        """
        if mode not in WEIGHT_MODES:
            raise ValueError(f"the weights must be one of {', '.join(WEIGHT_MODES)}, not {mode!r}")
        variance = self.prior_variance if prior_variance is None else calibration.check_prior_variance(prior_variance)
        if mode in FITTED and not self.examples_complete:
            raise ValueError(
                f"{self.directory}: learned before task examples were kept, so its weights cannot be "
                f"fitted; learn its episodes into a new memory with --weights {mode}"
            )
        if (mode, variance) == (self.weight_mode, self.prior_variance):
            return False
        self.weight_mode, self.prior_variance = mode, variance
        self.stale = None  # refit every goal (warm-started from the current parameters)
        STRATEGIES[mode].forget(self)
        self.forget_derived()
        return True

    # -- derived values --------------------------------------------------------
    def constant_checks(self) -> tuple[ConstantCheck, ConstantCheck]:
        """Appendix A condition 1 for the task and the task-less MLN."""
        # the domains only grow, and only with new formula keys: recount when the number of keys changes
        key = (id(self.task_counts), len(self.task_counts), id(self.taskless_counts), len(self.taskless_counts))
        if self._ln_worlds[0] != key:
            self._ln_worlds = (key, log_world_count(self.task_counts), log_world_count_taskless(self.taskless_counts))
        _, ln_task, ln_taskless = self._ln_worlds
        c = self.user_constant if self.user_constant is not None else choose_constant(max(ln_task, ln_taskless))
        return ConstantCheck(c, ln_task), ConstantCheck(c, ln_taskless)

    @property
    def constant(self) -> float:
        """The c of ``w = c + ln(count)``: the user's, else chosen from the domains."""
        return self.constant_checks()[0].constant

    @property
    def formula_count(self) -> int:
        """The number of formulas of the task MLN.

        With calibrated weights these include those of outcomes never seen with a
        feature (:mod:`calibration`).
        """
        return len(self.task_mln.formula_weights())

    @property
    def taskless_formula_count(self) -> int:
        """The number of formulas of the task-less MLN."""
        return len(self.taskless_counts)

    def fit(self) -> None:
        """Fit the parameters of the weight mode for the goals with new tasks.

        No-op with closed-form weights or when nothing changed (:mod:`weight_modes`).
        """
        strategy = STRATEGIES[self.weight_mode]
        if not strategy.fitted or self.stale == set():
            return
        strategy.fit(self, self.stale)
        self.stale = set()
        for view in self.views:
            view.forget_weights()

    def stats(self) -> dict[str, Any]:
        """Return the summary kept in memory.json and printed by ``robot-memory info``."""
        task_check, taskless_check = self.constant_checks()
        weights = self.task_mln.formula_weights()
        calibrated = self.weight_mode == CALIBRATED
        return {
            "episodes": len(self.episodes),
            "tasks": sum(e.tasks for e in self.episodes.values()),
            "designators": sum(e.designators for e in self.episodes.values()),
            "unresolved_designators": sum(e.unresolved for e in self.episodes.values()),
            "training_databases": sum(self.task_counts.values()),
            "formulas": len(weights),
            "taskless_formulas": len(self.taskless_counts),
            "constant": task_check.constant,
            "constant_user_set": self.user_constant is not None,
            "largest_weight": round(max(weights.values()), 6) if weights else None,
            "weights": self.weight_mode,
            "prior_variance": self.prior_variance if calibrated else None,
            "numeric_keys": len(self.bins.cuts),
            "ln_worlds": round(task_check.ln_worlds, 6),
            "ln_worlds_taskless": round(taskless_check.ln_worlds, 6),
            "constant_condition_holds": task_check.ok and taskless_check.ok,
        }

    # -- files -----------------------------------------------------------------
    def store_meta(self) -> dict:
        """Return what ``formulas.sqlite`` holds besides the formulas (:mod:`formula_store`)."""
        return {
            "weight_mode": self.weight_mode,
            "formulas": self.formula_count,
            "taskless_formulas": self.taskless_formula_count,
            "episodes": len(self.episodes),
            "bins": self.bins.rows(),
        }

    def damaged(self, names: tuple[str, ...] = DERIVED_FILES) -> list[str]:
        """Return the derived files (of ``names``) that are missing or do not match the digest memory.json holds.

        For memories saved before digests: none.
        """
        out = []
        for name in names:
            if name not in self.digests:
                continue
            try:
                digest = hashlib.sha256((self.generation / name).read_bytes()).hexdigest()
            except OSError:
                digest = None
            if digest != self.digests[name]:
                out.append(name)
        return out

    def save(self) -> None:
        """Regenerate every file from the counts as a new generation, in one atomic step.

        The caller holds :meth:`lock`; raises
        :class:`~memory_builder.storage.StorageError` with the memory unchanged.
        """
        texts = {
            **{view.mln_file: view.mln_text() for view in self.views},
            **{view.db_file: view.db_text() for view in self.views},
        }
        files = {name: text.encode("utf-8") for name, text in texts.items()}
        files[PROJECT_FILE] = project_bytes(self, texts, MLN_FILE, DB_FILE)
        files[FORMULA_STORE_FILE] = formula_store.store_bytes(
            [(view.formula_weights(), view.counts()) for view in self.views], self.store_meta()
        )
        digests = {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}
        manifest = dict(memory_codec.encode(self), files=digests)
        files[MEMORY_FILE] = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode("utf-8")
        self.generation = storage.write_generation(self.directory, files)
        self.digests = digests


def merge(memory_a_dir: str | Path, memory_b_dir: str | Path, out_dir: str | Path) -> Memory:
    """Return a memory with the episodes and summed counts of two memories (thesis 6.2).

    Adding counts is ``w = c + ln(exp(w1 - c) + exp(w2 - c))``.  Episodes or
    robot runs in both (:mod:`novelty`) are refused; a user-set constant
    is kept (the larger of two), and the first memory's weight mode (calibrated
    weights are refitted on all tasks).
    """
    a, b = Memory.open(memory_a_dir), Memory.open(memory_b_dir)
    with Memory.lock(out_dir):
        out = Memory(out_dir)
        if out.memory_path.exists() or (Path(out_dir) / storage.GENERATIONS).exists():
            raise FileExistsError(f"{out_dir}: already holds a memory; merge into a new directory")
        known_b = b.known()
        shared = sorted(r.source for r in a.episodes.values() if known_b.repeat_of(r) is not None)
        if shared:
            raise ValueError(
                f"{memory_a_dir} and {memory_b_dir} share {len(shared)} episodes or robot runs "
                f"(first: {shared[0]}); adding their counts would count them twice"
            )
        if a.dropped_contexts != b.dropped_contexts:
            raise ValueError(f"{memory_a_dir} and {memory_b_dir} were learned with different task filters")
        out.dropped_contexts = a.dropped_contexts
        out.episodes = {**a.episodes, **b.episodes}
        out.task_counts = a.task_counts + b.task_counts
        out.taskless_counts = a.taskless_counts + b.taskless_counts
        out.examples = a.examples + b.examples
        out.examples_complete = a.examples_complete and b.examples_complete
        if a.weight_mode == CALIBRATED:  # refit every goal, warm-started from the first memory's
            out.parameters = dict(a.parameters)
        out.weight_mode = CLOSED_FORM
        out.set_weights(a.weight_mode, a.prior_variance)
        constants = [m.user_constant for m in (a, b) if m.user_constant is not None]
        out.user_constant = max(constants) if constants else None
        out.save()
    return out
