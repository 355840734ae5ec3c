"""memory.json, the memory's source of truth, to and from a :class:`~memory_builder.memory.Memory`.

:func:`encode` gives the JSON object a save writes (docs/log-format.md names
its fields; :mod:`memory_schema` validates them); :func:`decode` fills an
empty memory from one that :mod:`memory_schema` has validated, refusing rows
that repeat or parameters of formulas the memory never learned: those name
the field and say the memory is damaged.  A formula key is stored as a row
of its fields, the count or value last.

    >>> from memory_builder.mln_design import TaskFormula, TasklessFormula
    >>> row = task_row(TaskFormula("GRASP", " ", "A ?O", "?O", TasklessFormula(("k", "v"), ("l", "w"))))
    >>> row, task_key(row + [3]) == TaskFormula("GRASP", " ", "A ?O", "?O", TasklessFormula(("k", "v"), ("l", "w")))
    (['GRASP', ' ', 'A ?O', '?O', 'k', 'v', 'l', 'w'], True)
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass
from typing import Any

from . import backoff, binning, calibration, memory_schema
from .errors import MemoryFormatError
from .memory_state import MemoryState
from .mln_design import GoalFormula, SingleFormula, TaskFormula, TasklessFormula, formula_order
from .training import Example
from .weight_modes import BACKOFF, CLOSED_FORM, STRATEGIES

FORMAT = "robot-memory"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class EpisodeRecord:
    """What the memory keeps about one learned episode (a row of memory.json's ``episodes``)."""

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


def task_key(row: list) -> TaskFormula:
    """Return the task formula of a stored row (its count or value last)."""
    name, failure, pattern, parameter, k0, v0, k1, v1 = row[:-1]
    # _make: a memory of 100,000 formulas opens 0.15 s faster than with the keyword constructor
    return TaskFormula._make((name, failure, pattern, parameter, TasklessFormula._make(((k0, v0), (k1, v1)))))


def _row_key(row: list) -> tuple:
    """Return a stored row without its count or value: what makes it unique."""
    return tuple(row[:-1])


def task_row(f: TaskFormula) -> list[str]:
    """Return a task formula's fields as memory.json stores them."""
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


# -- writing ---------------------------------------------------------------------------


def encode(memory: MemoryState) -> dict[str, Any]:
    """Return the JSON object of memory.json (without the digests of the derived files)."""
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "constant": memory.constant,
        "constant_user_set": memory.user_constant is not None,
        "dropped_contexts": sorted(memory.dropped_contexts or ()),
        "episodes": [asdict(e) for _, e in sorted(memory.episodes.items())],
        "task_formulas": [task_row(k) + [n] for k, n in sorted(memory.task_counts.items())],
        "taskless_formulas": [_pair_row(k) + [n] for k, n in sorted(memory.taskless_counts.items())],
        "task_examples": [_example_row(e, n) for e, n in sorted(memory.examples.items())],
        "weights": memory.weight_mode,
        "prior_variance": memory.prior_variance,
        "calibration": [
            task_row(k) + [theta] for k, theta in sorted(memory.parameters.items()) if isinstance(k, TaskFormula)
        ],
        "calibration_goals": [
            [*k, theta] for k, theta in sorted(memory.parameters.items()) if isinstance(k, GoalFormula)
        ],
        **_encode_backoff(memory),
        "stats": memory.stats(),
    }


def _encode_backoff(memory: MemoryState) -> dict[str, Any]:
    if memory.weight_mode != BACKOFF:
        return {}
    memory.fit()
    slopes = sorted(memory.backoff.slopes.items(), key=lambda item: formula_order(item[0]))
    return {
        "bins": memory.bins.rows(),
        "backoff_pairs": [task_row(k) + [v] for k, v in slopes if isinstance(k, TaskFormula)],
        "backoff_singles": [_single_row(k) + [v] for k, v in slopes if isinstance(k, SingleFormula)],
        "backoff_goals": [[*k, v] for k, v in sorted(memory.backoff.intercepts.items())],
        "backoff_variances": [
            [*goal, group[0], group[1], list(group[2:]), v]
            for (goal, group), v in sorted(memory.backoff.variances.items())
        ],
    }


# -- reading ---------------------------------------------------------------------------


def decode(memory: MemoryState, data: dict, where: str) -> None:
    """Fill the new ``memory`` from ``data``, a validated memory.json read from ``where``."""
    memory.digests = dict(data.get("files", {}))
    memory.user_constant = data["constant"] if data["constant_user_set"] else None
    memory.dropped_contexts = tuple(data["dropped_contexts"])
    memory.episodes = {e["hash"]: EpisodeRecord(**e) for e in data["episodes"]}
    memory_schema.refuse_duplicates(where, "episodes", data["episodes"], memory.episodes, lambda e: e["hash"])
    memory.task_counts = Counter({task_key(r): r[-1] for r in data["task_formulas"]})
    memory_schema.refuse_duplicates(where, "task_formulas", data["task_formulas"], memory.task_counts, _row_key)
    memory.taskless_counts = Counter(
        {TasklessFormula((r[0], r[1]), (r[2], r[3])): r[4] for r in data["taskless_formulas"]}
    )
    memory_schema.refuse_duplicates(
        where, "taskless_formulas", data["taskless_formulas"], memory.taskless_counts, _row_key
    )
    if "task_examples" in data:
        memory.examples = Counter({_example_key(r): r[-1] for r in data["task_examples"]})
        memory_schema.refuse_duplicates(where, "task_examples", data["task_examples"], memory.examples, _example_key)
    else:  # learned before examples were kept
        memory.examples_complete = not memory.episodes
    memory.weight_mode = data.get("weights", CLOSED_FORM)
    memory.prior_variance = data.get("prior_variance", memory_schema.DEFAULT_PRIOR_VARIANCE)
    _decode_calibration(memory, data, where)
    _decode_backoff(memory, data, where)
    memory.stale = set() if STRATEGIES[memory.weight_mode].fitted else None


def _decode_calibration(memory: MemoryState, data: dict, where: str) -> None:
    memory.parameters = {task_key(r): r[-1] for r in data.get("calibration", ())}
    memory_schema.refuse_duplicates(where, "calibration", data.get("calibration", ()), memory.parameters, _row_key)
    rows = data.get("calibration_goals", ())
    goals: dict[TaskFormula | GoalFormula, float] = {GoalFormula(*r[:3]): r[3] for r in rows}
    memory_schema.refuse_duplicates(where, "calibration_goals", data.get("calibration_goals", ()), goals, _row_key)
    memory.parameters.update(goals)
    known = calibration.feature_counts(memory.task_counts) if memory.parameters else {}
    for i, f in enumerate(k for k in memory.parameters if isinstance(k, TaskFormula)):
        if (f.name, f.goal_pattern, f.parameter, f.properties) not in known:
            raise MemoryFormatError(
                f"{where}: field $.calibration[{i}]: a parameter of a property pair the memory never "
                "learned; the memory is damaged"
            )


def _decode_backoff(memory: MemoryState, data: dict, where: str) -> None:
    """Decode the back-off parameters and bins of ``memory.json`` into ``memory`` (none in other modes)."""
    try:
        memory.bins = binning.Bins.from_rows(data.get("bins", ()))
    except ValueError as exc:
        raise MemoryFormatError(f"{where}: field $.bins: {exc}; the memory is damaged") from None
    found = backoff.Parameters()
    pairs: dict[TaskFormula | SingleFormula, float] = {task_key(r): r[-1] for r in data.get("backoff_pairs", ())}
    memory_schema.refuse_duplicates(where, "backoff_pairs", data.get("backoff_pairs", ()), pairs, _row_key)
    found.slopes.update(pairs)
    singles: dict[TaskFormula | SingleFormula, float] = {
        SingleFormula(r[0], r[1], r[2], r[3], (r[4], r[5])): r[6] for r in data.get("backoff_singles", ())
    }
    memory_schema.refuse_duplicates(where, "backoff_singles", data.get("backoff_singles", ()), singles, _row_key)
    found.slopes.update(singles)
    found.intercepts = {GoalFormula(*r[:3]): r[3] for r in data.get("backoff_goals", ())}
    memory_schema.refuse_duplicates(where, "backoff_goals", data.get("backoff_goals", ()), found.intercepts, _row_key)
    found.variances = {((r[0], r[1]), (r[2], r[3], *r[4])): r[5] for r in data.get("backoff_variances", ())}
    memory.backoff = found
    if not (found.slopes or found.intercepts):
        return
    binned = memory.bins.counts(memory.task_counts)
    learned_pairs = {(f.name, f.goal_pattern, f.parameter, f.properties) for f in binned}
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
