"""``RobotMemory``: the questions a robot plan asks its memory (thesis 4.6, 6.3).

    >>> memory = RobotMemory("kitchen-memory")                      # doctest: +SKIP
    >>> memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ",
    ...     {"?OBJ": parse_designator('(an object (type mug))')})   # doctest: +SKIP
    SuccessEstimate(success=0.62, failures={'OBJECT-NOT-FOUND': 0.38}, experience=True)

Every question becomes an evidence database in the final design
(:mod:`queries.evidence`) and a pracmln query answered by FastExact (or any
pracmln inference method given as ``method``).  Without a task the memory's
task-less MLN answers (thesis section 6.2, footnote 4).  An answer carries
``experience=False`` when no learned formula is compatible with the evidence:
the memory has nothing to say and the distribution is uniform.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Mapping, Optional, Sequence

from memory_builder import Memory
from memory_builder.designator import Designator
from memory_builder.escaping import unquote
from memory_builder.mln_design import NO_FAILURE, NO_OTHER_PROPERTY, NO_PROPERTY
from pracmln import Database
from pracmln.mln.errors import NoSuchPredicateError
from pracmln.mln.methods import InferenceMethods
from pracmln_fastexact import NotConjunctiveError
from pracmln_fastexact.inference import GroundProblem

from . import evidence as ev

#: Keys the memory uses for designators with fewer than two properties.
MARKER_KEYS = frozenset({NO_PROPERTY[0], NO_OTHER_PROPERTY[0]})
_LAST_CONSTANT = re.compile(r',?("[^"]*")\)$')


class QueryError(ValueError):
    """A question the memory cannot be asked (unknown predicate, bad argument)."""


@dataclass(frozen=True)
class Distribution:
    """Values with probabilities, most probable first."""

    ranking: tuple[tuple[str, float], ...]
    experience: bool = True

    @property
    def best(self) -> Optional[str]:
        return self.ranking[0][0] if self.ranking else None

    def probability(self, value: str) -> float:
        return dict(self.ranking).get(value, 0.0)

    def rank(self, value: str) -> Optional[int]:
        """1-based rank of ``value`` (None if absent)."""
        for i, (v, _) in enumerate(self.ranking, 1):
            if v == value:
                return i
        return None

    def is_uniform(self, tolerance: float = 1e-9) -> bool:
        probs = [p for _, p in self.ranking]
        return len(probs) > 1 and max(probs) - min(probs) <= tolerance


@dataclass(frozen=True)
class SuccessEstimate:
    """P(success) and the distribution over failure names (listing 4.30)."""

    success: float
    failures: dict = field(default_factory=dict)
    experience: bool = True


@dataclass
class Answer:
    """Raw result of one inference: probabilities by ground atom."""

    results: dict
    experience: bool

    def distribution(self, min_probability: float = 0.0) -> Distribution:
        """The queried atoms' last arguments (unquoted) as a distribution."""
        pairs = []
        for atom, p in self.results.items():
            match = _LAST_CONSTANT.search(atom)
            if match is None:
                raise QueryError(f"cannot read the value of {atom}")
            if p >= min_probability:
                pairs.append((unquote(match.group(1)), float(p)))
        pairs.sort(key=lambda vp: (-vp[1], vp[0]))
        return Distribution(tuple(pairs), self.experience)


class RobotMemory:
    """A memory written by :mod:`memory_builder`, opened for queries."""

    def __init__(self, path: str | Path, method: str = "FastExact", **params):
        self.memory = Memory.open(path)
        try:
            self._method = InferenceMethods.clazz(method)
        except KeyError:
            known = ", ".join(sorted(InferenceMethods.id2clazz))
            raise QueryError(f"unknown inference method {method!r}; pracmln knows {known}") from None
        self.method = method
        self.params = {"multicore": False, "verbose": False, **params}
        self._mlns: dict[bool, object] = {}
        self._literals: dict[str, tuple] = {}

    # -- inference --------------------------------------------------------------------

    def _mln(self, taskless: bool):
        """The memory's MLN, materialised once (it has no template formulas, so
        every query's domains come from its evidence alone)."""
        if taskless not in self._mlns:
            mln = self.memory.load_mln(taskless=taskless)
            self._mlns[taskless] = mln.materialize(Database(mln))
        return self._mlns[taskless]

    def _evidence_db(self, mln, evidence: Sequence[str]) -> Database:
        """A pracmln database of evidence atoms; each distinct atom text is parsed
        once per memory (a completion asks many queries with the same atoms)."""
        db = Database(mln)
        logic = mln.logic
        for atom in evidence:
            literal = self._literals.get(atom)
            if literal is None:
                literal = self._literals[atom] = logic.parse_literal(atom)
            true, predname, args = literal
            db.add(logic.gnd_lit(logic.gnd_atom(predname, args, mln), not true, mln))
        return db

    def infer(self, evidence: Sequence[str], queries: Sequence[str] | str,
              taskless: bool = False) -> Answer:
        """Run ``queries`` (predicate names, atoms or formulas) given evidence atoms."""
        mln = self._mln(taskless)
        queries = [queries] if isinstance(queries, str) else list(queries)
        try:
            db = self._evidence_db(mln, evidence)
            mrf = mln.ground(db)
            inference = self._method(mrf, queries, **self.params).run()
            stats = getattr(inference, "stats", None) or {}
            compatible = stats.get("compatible_groundings")
            if compatible is None:  # another method: ground the evidence's formulas once more
                try:
                    compatible = GroundProblem(mrf, []).compatible_groundings
                except NotConjunctiveError:  # not countable: assume the memory knows something
                    compatible = 1
        except NoSuchPredicateError as exc:
            known = ", ".join(p.name for p in mln.predicates)
            raise QueryError(f"{exc}; the memory's predicates are {known}") from exc
        return Answer(dict(inference.results), compatible > 0)

    # -- the use cases of thesis figure 1.1 ----------------------------------------------

    def success_probability(self, task: str, goal_pattern: str,
                            parameters: Mapping[str, Designator]) -> SuccessEstimate:
        """P(the task succeeds) given its goal and parameters (listing 4.30)."""
        evidence = ev.task_atoms(task, goal_pattern)
        for i, (key, designator) in enumerate(parameters.items()):
            evidence += ev.parameter_atoms(key, designator, i)
        dist = self.infer(evidence, f"failure({ev.TASK},?f)").distribution()
        failures = {v: p for v, p in dist.ranking if v != NO_FAILURE}
        return SuccessEstimate(dist.probability(NO_FAILURE), failures, dist.experience)

    def expected_objects(self, location: Designator, task: Optional[str] = None,
                         goal_pattern: Optional[str] = None, parameter: Optional[str] = None,
                         property_key: str = "object.TYPE",
                         min_probability: float = 1e-6) -> Distribution:
        """What is expected at ``location`` (listing 4.29): the values of
        ``property_key`` of an object designator ``(an object (at location))``,
        ranked; ``min_probability`` drops values the memory has no experience of."""
        obj = Designator("object", (("AT", location),))
        taskless = task is None
        evidence = [] if taskless else ev.task_atoms(task, goal_pattern, success=True)
        key = None if taskless else (parameter or only_variable(goal_pattern))
        evidence += ev.parameter_atoms(key, obj, 0, with_task=not taskless)
        evidence += ev.open_property_atoms(0, property_key)
        answer = self.infer(evidence, f"propertyValue({ev.OTHER_PROPERTY},?v)", taskless=taskless)
        return answer.distribution(min_probability)

    def query(self, queries: Sequence[str] | str, task: Optional[str] = None,
              goal_pattern: Optional[str] = None, parameters: Mapping[str, Designator] = None,
              success: Optional[bool] = None, extra_evidence: Sequence[str] = ()) -> Answer:
        """A general query; evidence built from task and designators (listing 6.1)."""
        taskless = task is None
        evidence = [] if taskless else ev.task_atoms(task, goal_pattern, success=success)
        for i, (key, designator) in enumerate((parameters or {}).items()):
            evidence += ev.parameter_atoms(key, designator, i, with_task=not taskless)
        return self.infer(evidence + list(extra_evidence), queries, taskless=taskless)

    def complete(self, designator: Designator, task: Optional[str] = None,
                 goal_pattern: Optional[str] = None, parameter: Optional[str] = None,
                 **options) -> Iterator[Designator]:
        """Completed designators, best first (thesis section 6.3); see
        :func:`queries.completion.complete`."""
        from .completion import complete

        return complete(self, designator, task, goal_pattern, parameter, **options)

    # -- used by the completion ------------------------------------------------------------

    def _completion_evidence(self, properties, task, goal_pattern, parameter) -> tuple[list, bool]:
        taskless = task is None
        evidence = [] if taskless else ev.task_atoms(task, goal_pattern, success=True)
        key = None if taskless else (parameter or only_variable(goal_pattern))
        evidence += ev.parameter_atoms(key, list(properties), 0, with_task=not taskless)
        return evidence, taskless

    def other_key(self, properties, task, goal_pattern, parameter,
                  min_probability: float) -> Distribution:
        """completeKey (figure 6.7, listing 4.27): the key of one more property."""
        evidence, taskless = self._completion_evidence(properties, task, goal_pattern, parameter)
        evidence += ev.open_property_atoms(0)
        answer = self.infer(evidence, f"propertyKey({ev.OTHER_PROPERTY},?k)", taskless=taskless)
        return answer.distribution(min_probability)

    def other_value(self, properties, key, task, goal_pattern, parameter,
                    min_probability: float) -> Distribution:
        """completeValue (figure 6.8, listing 4.31): the value of that property."""
        evidence, taskless = self._completion_evidence(properties, task, goal_pattern, parameter)
        evidence += ev.open_property_atoms(0, key)
        answer = self.infer(evidence, f"propertyValue({ev.OTHER_PROPERTY},?v)", taskless=taskless)
        return answer.distribution(min_probability)


def only_variable(goal_pattern: Optional[str]) -> str:
    """The single ``?VAR`` of a goal pattern such as ``A ?OBJ-DESIG``."""
    variables = [w for w in (goal_pattern or "").split() if w.startswith("?")]
    if len(variables) != 1:
        raise QueryError(f"goal pattern {goal_pattern!r} has {len(variables)} variables; "
                         "name the parameter explicitly")
    return variables[0]
