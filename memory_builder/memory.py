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
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from . import backoff, binning, calibration, memory_schema, storage
from .errors import MemoryFormatError, NotAMemoryError
from .files import read_regular
from .mln_design import (
    PREDICATES,
    TASKLESS_PREDICATES,
    GoalFormula,
    SingleFormula,
    TaskFormula,
    TasklessFormula,
    formula_order,
    task_database,
    task_formula,
    taskless_database,
    taskless_formula,
)
from .novelty import Known
from .project import project_bytes
from .training import EpisodeCounts, Example
from .weights import ClosedFormWeights, ConstantCheck, choose_constant, log_world_count, log_world_count_taskless

FORMAT = "robot-memory"
FORMAT_VERSION = 1
#: The weight modes: the thesis's closed form, :mod:`calibration`'s and
#: :mod:`backoff`'s (a new memory's default).
WEIGHT_MODES = memory_schema.WEIGHT_MODES
CLOSED_FORM, CALIBRATED, BACKOFF = WEIGHT_MODES
#: the modes whose weights are fitted to the task examples
FITTED = (CALIBRATED, BACKOFF)
MEMORY_FILE = "memory.json"
MLN_FILE, TASKLESS_MLN_FILE = "memory.mln", "memory-taskless.mln"
DB_FILE, TASKLESS_DB_FILE = "training.db", "training-taskless.db"
PROJECT_FILE = "memory.pracmln"
#: the largest memory.json read (a memory of a million formulas writes about 300 MB)
MAX_MEMORY_BYTES = 4 * 2**30
#: the files derived from memory.json, in the order a save writes them (memory.json last)
DERIVED_FILES = (MLN_FILE, TASKLESS_MLN_FILE, DB_FILE, TASKLESS_DB_FILE, PROJECT_FILE)


@dataclass(frozen=True)
class EpisodeRecord:
    """What the memory keeps about one learned episode."""

    hash: str
    source: str
    tasks: int
    designators: int
    databases: int
    warnings: int
    #: designator links learned without their document; 0 in memories before it
    unresolved: int = 0
    #: the robot run the log records (:mod:`run_identity`); "" in memories before it
    run: str = ""


def _task_key(row: list) -> TaskFormula:
    name, failure, pattern, parameter, k0, v0, k1, v1 = row
    # _make: a memory of 100,000 formulas opens 0.15 s faster than with the keyword constructor
    return TaskFormula._make((name, failure, pattern, parameter, TasklessFormula._make(((k0, v0), (k1, v1)))))


def _row_key(row: list) -> tuple:
    """A stored row without its count or value: what makes it unique."""
    return tuple(row[:-1])


def _task_row(f: TaskFormula) -> list[str]:
    return [f.name, f.failure, f.goal_pattern, f.parameter, *f.properties.first, *f.properties.second]


def _pair_row(f: TasklessFormula) -> list[str]:
    return [*f.first, *f.second]


def _single_row(f: SingleFormula) -> list[str]:
    return [f.name, f.failure, f.goal_pattern, f.parameter, *f.property]


def _example_row(e: Example, n: int) -> list:
    return [e.name, e.goal_pattern, e.failure, [[key, *_pair_row(pair)] for key, pair in e.features], n]


def _example_key(row: list) -> Example:
    name, pattern, failure, features, _ = row
    return Example(
        name, pattern, failure, tuple((k, TasklessFormula((k0, v0), (k1, v1))) for k, k0, v0, k1, v1 in features)
    )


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
        self._stale: set[calibration.Goal] | None = None  # goals to refit; None: all
        self._weights: dict[bool, tuple[float, Mapping]] = {}  # (c, weights) by taskless
        self._counts: dict[bool, Mapping] = {}  # binned counts by taskless
        self._ln_worlds: tuple[tuple, float, float] = ((), 0.0, 0.0)  # (what they were counted of, ln |X| twice)

    # -- paths (in the current generation) -------------------------------------
    memory_path = property(lambda self: self.generation / MEMORY_FILE)
    mln_path = property(lambda self: self.generation / MLN_FILE)
    taskless_mln_path = property(lambda self: self.generation / TASKLESS_MLN_FILE)
    db_path = property(lambda self: self.generation / DB_FILE)
    taskless_db_path = property(lambda self: self.generation / TASKLESS_DB_FILE)
    project_path = property(lambda self: self.generation / PROJECT_FILE)

    @staticmethod
    def lock(directory: str | Path, timeout: float = storage.LOCK_TIMEOUT):
        """The lock serialising writers of the memory in ``directory`` (a context
        manager; :class:`~memory_builder.storage.StorageError` if it cannot be had)."""
        return storage.lock(Path(directory), timeout)

    # -- loading -------------------------------------------------------------
    @classmethod
    def open(cls, directory: str | Path) -> Memory:
        """The memory in ``directory``; :class:`NotAMemoryError` if there is none,
        :class:`MemoryFormatError` naming the field if ``memory.json`` is damaged."""
        directory = Path(directory)
        memory = cls(directory)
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
        memory.digests = dict(data.get("files", {}))
        memory.user_constant = data["constant"] if data["constant_user_set"] else None
        memory.dropped_contexts = tuple(data["dropped_contexts"])
        where = str(path)
        memory.episodes = {e["hash"]: EpisodeRecord(**e) for e in data["episodes"]}
        memory_schema.refuse_duplicates(where, "episodes", data["episodes"], memory.episodes, lambda e: e["hash"])
        memory.task_counts = Counter({_task_key(r[:-1]): r[-1] for r in data["task_formulas"]})
        memory_schema.refuse_duplicates(where, "task_formulas", data["task_formulas"], memory.task_counts, _row_key)
        memory.taskless_counts = Counter(
            {TasklessFormula((r[0], r[1]), (r[2], r[3])): r[4] for r in data["taskless_formulas"]}
        )
        memory_schema.refuse_duplicates(
            where, "taskless_formulas", data["taskless_formulas"], memory.taskless_counts, _row_key
        )
        if "task_examples" in data:
            memory.examples = Counter({_example_key(r): r[-1] for r in data["task_examples"]})
            memory_schema.refuse_duplicates(
                where, "task_examples", data["task_examples"], memory.examples, _example_key
            )
        else:  # learned before examples were kept
            memory.examples_complete = not memory.episodes
        memory.weight_mode = data.get("weights", CLOSED_FORM)
        memory.prior_variance = data.get("prior_variance", memory_schema.DEFAULT_PRIOR_VARIANCE)
        memory.parameters = {_task_key(r[:-1]): r[-1] for r in data.get("calibration", ())}
        memory_schema.refuse_duplicates(where, "calibration", data.get("calibration", ()), memory.parameters, _row_key)
        goals: dict[TaskFormula | GoalFormula, float] = {
            GoalFormula(*r[:3]): r[3] for r in data.get("calibration_goals", ())
        }
        memory_schema.refuse_duplicates(where, "calibration_goals", data.get("calibration_goals", ()), goals, _row_key)
        memory.parameters.update(goals)
        memory._open_backoff(data, where)
        memory._stale = set() if memory.weight_mode in FITTED else None
        known = calibration.feature_counts(memory.task_counts) if memory.parameters else {}
        for i, f in enumerate(k for k in memory.parameters if isinstance(k, TaskFormula)):
            if (f.name, f.goal_pattern, f.parameter, f.properties) not in known:
                raise MemoryFormatError(
                    f"{path}: field $.calibration[{i}]: a parameter of a property pair the memory never "
                    "learned; the memory is damaged"
                )
        return memory

    def _open_backoff(self, data: dict, where: str) -> None:
        """The back-off parameters and bins of ``memory.json`` (none in other modes)."""
        try:
            self.bins = binning.Bins.from_rows(data.get("bins", ()))
        except ValueError as exc:
            raise MemoryFormatError(f"{where}: field $.bins: {exc}; the memory is damaged") from None
        found = backoff.Parameters()
        pairs: dict[TaskFormula | SingleFormula, float] = {
            _task_key(r[:-1]): r[-1] for r in data.get("backoff_pairs", ())
        }
        memory_schema.refuse_duplicates(where, "backoff_pairs", data.get("backoff_pairs", ()), pairs, _row_key)
        found.slopes.update(pairs)
        singles: dict[TaskFormula | SingleFormula, float] = {
            SingleFormula(r[0], r[1], r[2], r[3], (r[4], r[5])): r[6] for r in data.get("backoff_singles", ())
        }
        memory_schema.refuse_duplicates(where, "backoff_singles", data.get("backoff_singles", ()), singles, _row_key)
        found.slopes.update(singles)
        found.intercepts = {GoalFormula(*r[:3]): r[3] for r in data.get("backoff_goals", ())}
        memory_schema.refuse_duplicates(
            where, "backoff_goals", data.get("backoff_goals", ()), found.intercepts, _row_key
        )
        found.variances = {((r[0], r[1]), (r[2], r[3], *r[4])): r[5] for r in data.get("backoff_variances", ())}
        self.backoff = found
        if not (found.slopes or found.intercepts):
            return
        learned_pairs = {
            (f.name, f.goal_pattern, f.parameter, f.properties) for f in self.bins.counts(self.task_counts)
        }
        learned_singles = {(k[0], k[1], k[2], p) for k in learned_pairs for p in k[3]}
        for i, pair in enumerate(f for f in found.slopes if isinstance(f, TaskFormula)):
            if (pair.name, pair.goal_pattern, pair.parameter, pair.properties) not in learned_pairs:
                raise MemoryFormatError(
                    f"{where}: field $.backoff_pairs[{i}]: a parameter of a property pair the memory never learned; "
                    "the memory is damaged"
                )
        for i, single in enumerate(f for f in found.slopes if isinstance(f, SingleFormula)):
            if (single.name, single.goal_pattern, single.parameter, single.property) not in learned_singles:
                raise MemoryFormatError(
                    f"{where}: field $.backoff_singles[{i}]: a parameter of a property the memory never learned; "
                    "the memory is damaged"
                )

    @classmethod
    def open_or_create(cls, directory: str | Path) -> Memory:
        """The memory in ``directory``, or a new empty one if there is none yet;
        a directory with memory files but no ``memory.json`` is refused, never
        overwritten."""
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
        """The learned episodes, for :mod:`novelty`'s rule."""
        return Known.of(self.episodes.values())

    def add_episodes(self, records: list[EpisodeRecord], counts: EpisodeCounts, known: Known | None = None) -> None:
        """Add new episodes and their summed counts (none repeating a learned one or
        another); ``known``: :meth:`known`, if the caller has it already."""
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
        if self._stale is not None:
            self._stale.update(map(calibration.goal_of, counts.examples))
        self._counts.clear()
        self._weights.clear()

    def set_weights(self, mode: str, prior_variance: float | None = None) -> bool:
        """Use the weight mode ``mode`` (:data:`WEIGHT_MODES`) from now on; True
        if that changes the memory.  ValueError if it cannot be calibrated."""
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
        self._stale = None  # refit every goal (warm-started from the current parameters)
        if mode != CALIBRATED:
            self.parameters = {}
        if mode != BACKOFF:
            self.backoff, self.bins = backoff.Parameters(), binning.Bins()
        self._weights.clear()
        self._counts.clear()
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
        """The formulas of the task MLN (with calibrated weights also those of
        outcomes never seen with a feature, :mod:`calibration`)."""
        return len(self.formula_weights())

    @property
    def taskless_formula_count(self) -> int:
        return len(self.taskless_counts)

    def fit(self) -> None:
        """Fit the calibrated or back-off parameters of the goals with new tasks
        (no-op with closed-form weights or when nothing changed).  Back-off
        weights first re-derive the numeric bins from all task examples; goals
        with a key whose bins moved are refitted too."""
        if self.weight_mode not in FITTED or self._stale == set():
            return
        if self.weight_mode == CALIBRATED:
            self.parameters = calibration.fit(self.examples, self.prior_variance, self.parameters, self._stale)
        else:
            bins = binning.derive(backoff.observations(self.examples))
            stale = self._stale
            if bins != self.bins:
                moved = {k for k in {*bins.cuts, *self.bins.cuts} if bins.cuts.get(k) != self.bins.cuts.get(k)}
                stale = None if stale is None else stale | backoff.goals_with_keys(self.examples, moved)
                self.bins = bins
                self._counts.clear()
            self.backoff = backoff.fit(self.examples, self.bins, self.backoff, stale)
        self._stale = set()
        self._weights.clear()

    def counts(self, taskless: bool = False) -> Mapping:
        """The counts of the task (or task-less) MLN's pair formulas as the
        files show them: numbers binned under back-off weights (:mod:`binning`)."""
        if self.weight_mode == BACKOFF:
            self.fit()
        raw = self.taskless_counts if taskless else self.task_counts
        if not self.bins:
            return raw
        if taskless not in self._counts:
            self._counts[taskless] = self.bins.counts(raw)
        return self._counts[taskless]

    def formulas(self, taskless: bool = False) -> Iterable:
        """The formula keys of the task (or task-less) MLN, without computing weights."""
        if self.weight_mode == CALIBRATED and not taskless:
            self.fit()
            return self.parameters.keys()
        if self.weight_mode == BACKOFF and not taskless:
            return self.formula_weights().keys()
        return self.counts(taskless).keys()

    def formula_weights(self, taskless: bool = False) -> Mapping:
        """Formula key -> weight: ``c + ln(count)`` (thesis 4.3), or the
        calibrated (:mod:`calibration`) or back-off (:mod:`backoff`) weights
        of the task MLN."""
        c = self.constant
        if self._weights.get(taskless, (None,))[0] != c:
            if self.weight_mode == CALIBRATED and not taskless:
                self.fit()
                self._weights[taskless] = (c, calibration.weights(self.parameters, self.task_counts, c))
            elif self.weight_mode == BACKOFF and not taskless:
                counts = self.counts()
                self._weights[taskless] = (c, backoff.formulas(self.backoff, counts, c))
            else:
                self._weights[taskless] = (c, ClosedFormWeights(self.counts(taskless), c))
        return self._weights[taskless][1]

    def weights(self, taskless: bool = False) -> dict[str, float]:
        """Formula text -> weight."""
        render = taskless_formula if taskless else task_formula
        return {render(k): w for k, w in self.formula_weights(taskless).items()}

    def stats(self) -> dict[str, Any]:
        """The summary kept in memory.json and printed by ``robot-memory info``."""
        task_check, taskless_check = self.constant_checks()
        weights = self.formula_weights()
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
    def mln_text(self, taskless: bool = False) -> str:
        self.fit()  # the bins, which the header names, come with the fit
        c = self.constant
        kind = "task-less MLN (thesis 6.2, footnote 4)" if taskless else "task MLN (thesis 4.6)"
        rule = f"c + ln(count) with c = {c:g}"
        if self.weight_mode == CALIBRATED and not taskless:
            rule = (
                f"calibrated, c + ln(count of the property pair) + theta with c = {c:g}, "
                f"prior variance {self.prior_variance:g} (docs/calibrated-weights.md)"
            )
        elif self.weight_mode == BACKOFF and not taskless:
            rule = (
                f"back-off, the closed form's success weight (c = {c:g}) + theta relative to success "
                "(docs/success-estimates.md)"
            )
        if self.bins:
            rule += f"; numbers binned ({', '.join(self.bins.cuts)})"
        lines = [
            f"// robot memory: {kind}; generated from {MEMORY_FILE}, do not edit",
            f"// weights: {rule}",
            "",
            "// predicate declarations",
        ]
        lines += TASKLESS_PREDICATES if taskless else PREDICATES
        lines += ["", "// formulas"]
        # full precision (shortest round-trip repr): probabilities follow the counts to 1e-9
        render = taskless_formula if taskless else task_formula
        lines += [
            f"{w!r} {render(k)}"
            for k, w in sorted(self.formula_weights(taskless).items(), key=lambda item: formula_order(item[0]))
        ]
        return "\n".join(lines) + "\n"

    def db_text(self, taskless: bool = False) -> str:
        """One training database per formula key, preceded by its count."""
        counts = self.counts(taskless)
        render = taskless_database if taskless else task_database
        blocks = [f"// count: {n}\n" + "\n".join(render(k)) for k, n in sorted(counts.items())]
        return "\n---\n".join(blocks) + "\n"

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "constant": self.constant,
            "constant_user_set": self.user_constant is not None,
            "dropped_contexts": sorted(self.dropped_contexts or ()),
            "episodes": [asdict(e) for _, e in sorted(self.episodes.items())],
            "task_formulas": [_task_row(k) + [n] for k, n in sorted(self.task_counts.items())],
            "taskless_formulas": [_pair_row(k) + [n] for k, n in sorted(self.taskless_counts.items())],
            "task_examples": [_example_row(e, n) for e, n in sorted(self.examples.items())],
            "weights": self.weight_mode,
            "prior_variance": self.prior_variance,
            "calibration": [
                _task_row(k) + [theta] for k, theta in sorted(self.parameters.items()) if isinstance(k, TaskFormula)
            ],
            "calibration_goals": [
                [*k, theta] for k, theta in sorted(self.parameters.items()) if isinstance(k, GoalFormula)
            ],
            **self._backoff_json(),
            "stats": self.stats(),
        }

    def _backoff_json(self) -> dict[str, Any]:
        if self.weight_mode != BACKOFF:
            return {}
        self.fit()
        slopes = sorted(self.backoff.slopes.items(), key=lambda item: formula_order(item[0]))
        return {
            "bins": self.bins.rows(),
            "backoff_pairs": [_task_row(k) + [v] for k, v in slopes if isinstance(k, TaskFormula)],
            "backoff_singles": [_single_row(k) + [v] for k, v in slopes if isinstance(k, SingleFormula)],
            "backoff_goals": [[*k, v] for k, v in sorted(self.backoff.intercepts.items())],
            "backoff_variances": [
                [*goal, group[0], group[1], list(group[2:]), v]
                for (goal, group), v in sorted(self.backoff.variances.items())
            ],
        }

    def damaged(self, names: tuple[str, ...] = DERIVED_FILES) -> list[str]:
        """The derived files (of ``names``) that are missing or do not match the
        digest memory.json holds (memories saved before digests: none)."""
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
        """Regenerate every file from the counts as a new generation, in one
        atomic step (the caller holds :meth:`lock`); raises
        :class:`~memory_builder.storage.StorageError` with the memory unchanged."""
        texts = {
            MLN_FILE: self.mln_text(),
            TASKLESS_MLN_FILE: self.mln_text(taskless=True),
            DB_FILE: self.db_text(),
            TASKLESS_DB_FILE: self.db_text(taskless=True),
        }
        files = {name: text.encode("utf-8") for name, text in texts.items()}
        files[PROJECT_FILE] = project_bytes(self, texts, MLN_FILE, DB_FILE)
        digests = {name: hashlib.sha256(data).hexdigest() for name, data in files.items()}
        manifest = dict(self.to_json(), files=digests)
        files[MEMORY_FILE] = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode("utf-8")
        self.generation = storage.write_generation(self.directory, files)
        self.digests = digests

    def load_mln(self, taskless: bool = False):
        """The memory's MLN as a pracmln ``MLN`` (PRACGrammar, first-order logic)."""
        import pracmln_fastexact  # noqa: F401  (the compatibility layer, before pracmln)

        from pracmln import MLN

        return MLN.load(
            str(self.taskless_mln_path if taskless else self.mln_path), logic="FirstOrderLogic", grammar="PRACGrammar"
        )

    def load_databases(self, taskless: bool = False) -> list:
        """The distinct training databases as pracmln ``Database`` objects."""
        import pracmln_fastexact  # noqa: F401

        from pracmln import Database

        return Database.load(self.load_mln(taskless), str(self.taskless_db_path if taskless else self.db_path))


def merge(memory_a_dir: str | Path, memory_b_dir: str | Path, out_dir: str | Path) -> Memory:
    """A memory with the episodes and summed counts of two memories (thesis 6.2:
    adding counts is ``w = c + ln(exp(w1 - c) + exp(w2 - c))``).  Episodes or
    robot runs in both (:mod:`novelty`) are refused; a user-set constant
    is kept (the larger of two), and the first memory's weight mode (calibrated
    weights are refitted on all tasks)."""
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
