"""``RobotMemory``: the questions a robot plan asks its memory (thesis 4.6, 6.3).

    >>> memory = RobotMemory("kitchen-memory")                      # doctest: +SKIP
    >>> memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ",
    ...     {"?OBJ": parse_designator('(an object (type mug))')}).success   # doctest: +SKIP
    0.62

Every question becomes an evidence database in the final design
(:mod:`queries.evidence`) and a pracmln query answered by FastExact (or any
pracmln inference method given as ``method``).  Without a task the memory's
task-less MLN answers (thesis section 6.2, footnote 4).  An answer carries
``experience=False`` when no learned formula is compatible with the evidence:
the memory has nothing to say.

**Partly known designators** (beyond listing 4.30; docs/queries.md).  A
question is first asked with exactly the properties the caller named, as in
the thesis.  Every formula pairs two properties of one designator, so when no
learned pair fits -- one property named, say ``(type mug)`` -- a success or
general question is asked again with one more property object per
designator whose key is none of the named keys and whose key and value are
summed over (completion's ``OtherProperty`` of listing 4.27, with its key
restricted): the answer then comes from every learned designator that
shares a named property with the caller's.  A designator never has more
than one open property, so any formula that fits pairs it with a named one;
expected objects and completion have theirs already (the property asked
about).  A task without parameters is asked about with the placeholder
designator it was learned with (:mod:`memory_builder.training`).
"""

from __future__ import annotations

import contextlib
import re
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from memory_builder import Memory, MemoryFormatError
from memory_builder.designator import Designator
from memory_builder.escaping import quote, unquote
from memory_builder.memory import BACKOFF, MLN_FILE, TASKLESS_MLN_FILE
from memory_builder.mln_design import (
    NO_FAILURE,
    NO_OTHER_PROPERTY,
    NO_PARAMETER,
    NO_PROPERTY,
    PREDICATES,
    TASKLESS_PREDICATES,
    formula_literals,
    formula_order,
)

from . import evidence as ev
from .answers import Completion, Distribution, SuccessEstimate
from .completion import complete
from .formula_index import FormulaIndex
from .reduction import unused_properties

if TYPE_CHECKING:  # pracmln is imported when a memory is opened
    from pracmln import Database

#: How many formula objects a memory keeps for building those MLNs (about 3 kB each).
PROTOTYPES = 20_000
#: How many parsed evidence atoms a memory keeps (then it starts again).
PARSED_ATOMS = 100_000
_LAST_CONSTANT = re.compile(r',?("[^"]*")\)$')


class QueryError(ValueError):
    """A question the memory cannot be asked (unknown predicate, bad argument)."""


class QueryTooLarge(QueryError):
    """A question over one of the limits on the work it may cause (docs/hardening.md)."""


class QueryTimeout(QueryError):
    """A question that did not finish within its time budget (:meth:`RobotMemory.budget`)."""


#: The most formulas one inference of the indexed path may take (docs/hardening.md).
MAX_SELECTED_FORMULAS = 20_000


@dataclass
class Answer:
    """Raw result of one inference: probabilities by ground atom."""

    results: dict
    experience: bool

    def distribution(self, min_probability: float = 0.0) -> Distribution:
        """The queried atoms' last arguments (unquoted) as a distribution."""
        values = {}
        for atom, p in self.results.items():
            match = _LAST_CONSTANT.search(atom)
            if match is None:
                raise QueryError(f"cannot read the value of {atom}")
            if p >= min_probability:
                values[unquote(match.group(1))] = float(p)
        return Distribution.of(values, self.experience)


class RobotMemory:
    """A memory written by :mod:`memory_builder`, opened for queries."""

    def __init__(
        self, path: str | Path, method: str = "FastExact", reduce: bool = True, indexed: bool = True, **params
    ):
        """Open the memory at ``path`` for queries answered by pracmln's
        ``method``.  ``indexed=False`` answers on the whole MLN instead of the
        formulas the evidence can make true (same answers, cost growing with the
        memory; :mod:`queries.formula_index`); ``reduce=False`` keeps property
        objects no formula can use in the evidence (same answers, slower;
        :mod:`queries.reduction`)."""
        import pracmln_fastexact  # noqa: F401  (compatibility layer and FastExact, before pracmln)

        from pracmln.mln.methods import InferenceMethods

        self.path = path
        self.memory = Memory.open(path)
        self.reduce, self.indexed = reduce, indexed
        try:
            self._method = InferenceMethods.clazz(method)
        except KeyError:
            known = ", ".join(sorted(InferenceMethods.id2clazz))
            raise QueryError(f"unknown inference method {method!r}; pracmln knows {known}") from None
        self.method = method
        self.params = {"multicore": False, "verbose": False, **params}
        self.index = FormulaIndex(self.memory.formulas(), self.memory.formulas(taskless=True))
        self._mlns: dict[bool, Any] = {}
        self._templates: dict[bool, Any] = {}
        self._prototypes: OrderedDict[Any, Any] = OrderedDict()
        self._literals: dict[str, tuple] = {}
        self._queries: dict[tuple[bool, str], Any] = {}  # parsed queries
        self._known: dict[bool, frozenset] = {}
        self.lock = threading.Lock()  # one inference at a time: pracmln objects are not thread-safe
        self._deadline = threading.local()  # the time budget of the question asked in this thread

    # -- inference --------------------------------------------------------------------

    def _mln(self, taskless: bool):
        """The memory's whole MLN, read from its file and materialised once: the
        path of ``indexed=False``, checked against memory.json's digests."""
        if taskless not in self._mlns:
            from pracmln import Database

            name = TASKLESS_MLN_FILE if taskless else MLN_FILE
            if self.memory.damaged((name,)):
                raise MemoryFormatError(
                    f"{self.path}: {name} does not match memory.json (damaged or edited); "
                    f"run 'robot-memory learn --memory {self.path}' to regenerate it from memory.json"
                )
            mln = self.memory.load_mln(taskless=taskless)
            self._mlns[taskless] = mln.materialize(Database(mln))
        return self._mlns[taskless]

    def _template(self, taskless: bool):
        """An MLN with the final design's predicates and no formula (parses evidence)."""
        if taskless not in self._templates:
            from pracmln import MLN

            mln = MLN(logic="FirstOrderLogic", grammar="PRACGrammar")
            for declaration in TASKLESS_PREDICATES if taskless else PREDICATES:
                mln << declaration
            self._templates[taskless] = mln
        return self._templates[taskless]

    def _sub_mln(self, formulas: list | None, taskless: bool, literals: list | None = None):
        """A materialised MLN of ``formulas`` (None: all of them) with the whole memory's domains
        (:mod:`queries.formula_index`), made of formula objects built once
        (:meth:`_prototype`) and attached to it: valid until the next query's
        MLN takes them (queries run one at a time, under :attr:`lock`)."""
        from pracmln_fastexact.formula_builders import with_formulas

        weights = self.memory.formula_weights(taskless)  # computed on the first query, then kept
        chosen = sorted(weights if formulas is None else formulas, key=formula_order)
        return with_formulas(
            self._template(taskless),
            [self._prototype(f, taskless) for f in chosen],
            [weights[f] for f in chosen],
            self.index.domains(taskless, literals, chosen if formulas is not None else None),
        )

    def _prototype(self, formula, taskless: bool):
        """The pracmln formula of a memory formula, built from its atoms (not
        parsed) once; the most recently used :data:`PROTOTYPES` are kept."""
        prototype = self._prototypes.get(formula)
        if prototype is not None:
            self._prototypes.move_to_end(formula)
            return prototype
        from pracmln_fastexact.formula_builders import conjunction_of_atoms

        prototype = conjunction_of_atoms(self._template(taskless), formula_literals(formula))
        self._prototypes[formula] = prototype
        if len(self._prototypes) > PROTOTYPES:
            self._prototypes.popitem(last=False)
        return prototype

    def prepare(self) -> RobotMemory:
        """Build what every question needs (evidence parsers, the index's
        domains), so that the first question costs what the others do."""
        for taskless in (False, True):
            self._template(taskless)
            self.index.domains(taskless)
            self._known_properties(taskless)
            self.memory.formula_weights(taskless)
        return self

    def _known_properties(self, taskless: bool) -> frozenset[tuple[str, str]]:
        """The (key, value) constants of every property some formula has."""
        if taskless not in self._known:
            self._known[taskless] = frozenset((quote(k), quote(v)) for k, v in self.index.properties(taskless))
        return self._known[taskless]

    def _parse(self, evidence: Sequence[str], taskless: bool) -> list[tuple]:
        """Each evidence atom parsed, each distinct text once per memory (a
        completion asks many queries with the same atoms)."""
        logic = self._template(taskless).logic
        literals = []
        for atom in evidence:
            literal = self._literals.get(atom)
            if literal is None:
                try:
                    literal = logic.parse_literal(atom)
                except Exception as exc:  # pracmln raises Exception('unable to parse string', atom)
                    raise QueryError(f"cannot read the evidence atom {atom!r}: not a literal like p(A,B)") from exc
                if len(self._literals) >= PARSED_ATOMS:
                    self._literals.clear()
                self._literals[atom] = literal
            literals.append(literal)
        return literals

    def _parse_queries(self, queries: list, taskless: bool) -> list:
        """Each query with arguments parsed once per memory (pracmln parses it
        for every inference, and raises bare exceptions); predicate names stay."""
        from pracmln.mln.errors import NoSuchPredicateError

        template = self._template(taskless)
        parsed = []
        for query in queries:
            if not (isinstance(query, str) and "(" in query):
                parsed.append(query)
                continue
            formula = self._queries.get((taskless, query))
            if formula is None:
                try:
                    formula = template.logic.parse_formula(query)
                except NoSuchPredicateError as exc:
                    raise _unknown_predicate(exc, template) from exc
                except Exception as exc:
                    raise QueryError(f"cannot read the query {query!r}: {exc}") from exc
                if len(self._queries) >= PARSED_ATOMS:
                    self._queries.clear()
                self._queries[(taskless, query)] = formula
            parsed.append((query, formula))
        return parsed

    @staticmethod
    def _ground_queries(parsed: list, mln, mrf) -> list:
        """The parsed queries' ground formulas in ``mrf``, as pracmln expands a query."""
        from pracmln_fastexact.formula_builders import copy_formula

        grounded = []
        for query in parsed:
            if not isinstance(query, tuple):
                grounded.append(query)
                continue
            text, formula = query
            ground = list(copy_formula(formula, mln).itergroundings(mrf))
            if not ground:
                raise QueryError(f"the query {text!r} has no ground atom here (are its constants in the evidence?)")
            grounded += ground
        return grounded

    def _evidence_db(self, mln, literals: list[tuple], taskless: bool) -> Database:
        """A pracmln database of the evidence literals, without the property
        objects no formula can use (:mod:`queries.reduction`)."""
        from pracmln import Database

        db = Database(mln)
        logic = mln.logic
        unused, domains = unused_properties(literals, self._known_properties(taskless)) if self.reduce else (set(), {})
        for true, predname, args in literals:
            if not unused.intersection(args):
                db.add(logic.gnd_lit(logic.gnd_atom(predname, args, mln), not true, mln))
        db.domain({name: values for name, values in domains.items() if values})
        return db

    @contextlib.contextmanager
    def budget(self, seconds: float) -> Iterator[None]:
        """Give the questions asked in this thread within the block ``seconds``
        in all: waiting for another question's inference and each inference
        started after the time is up raise :class:`QueryTimeout` (an inference
        under way is not interrupted; the limits on a question bound it)."""
        outer = getattr(self._deadline, "at", None)
        self._deadline.at, self._deadline.seconds = time.monotonic() + seconds, seconds
        try:
            yield
        finally:
            self._deadline.at = outer

    def _remaining(self) -> float | None:
        at = getattr(self._deadline, "at", None)
        if at is None:
            return None
        left = at - time.monotonic()
        if left <= 0:
            raise QueryTimeout(f"the question took more than its time budget of {self._deadline.seconds:g} s")
        return left

    def infer(self, evidence: Sequence[str], queries: Sequence[str] | str, taskless: bool = False) -> Answer:
        """Run ``queries`` (predicate names, atoms or formulas) given evidence atoms."""
        queries = [queries] if isinstance(queries, str) else list(queries)
        left = self._remaining()
        if not self.lock.acquire(timeout=-1 if left is None else left):
            raise QueryTimeout(
                f"the memory was busy with other questions for all of this one's time budget of "
                f"{self._deadline.seconds:g} s; ask again"
            )
        try:
            self._remaining()
            return self._infer(evidence, queries, taskless)
        finally:
            self.lock.release()

    def _infer(self, evidence: Sequence[str], queries: list, taskless: bool) -> Answer:
        from pracmln_fastexact import NotConjunctiveError
        from pracmln_fastexact.inference import GroundProblem

        from pracmln.mln.errors import NoSuchPredicateError

        literals = self._parse(evidence, taskless)
        parsed = self._parse_queries(queries, taskless)
        if self.indexed:  # never reads a file: the generation opened may be gone after two saves
            selected = self.index.select(literals, taskless)
            chosen = len(self.memory.formula_weights(taskless)) if selected is None else len(selected)
            if chosen > MAX_SELECTED_FORMULAS:
                raise QueryTooLarge(
                    f"the question can make {chosen:,} formulas true, more than the limit of "
                    f"{MAX_SELECTED_FORMULAS:,} for one inference; name more of its properties"
                )
            mln = self._sub_mln(selected, taskless, literals)
        else:
            mln = self._mln(taskless)
        try:
            db = self._evidence_db(mln, literals, taskless)
            mrf = mln.ground(db)
            inference = self._method(mrf, self._ground_queries(parsed, mln, mrf), **self.params).run()
            stats = getattr(inference, "stats", None) or {}
            compatible = stats.get("compatible_groundings")
            if compatible is None:  # another method: ground the evidence's formulas once more
                try:
                    compatible = GroundProblem(mrf, []).compatible_groundings
                except NotConjunctiveError:  # not countable: assume the memory knows something
                    compatible = 1
        except NoSuchPredicateError as exc:
            raise _unknown_predicate(exc, mln) from exc
        except Exception as exc:  # pracmln's bare Exception for a query with constants of no domain
            if not str(exc).startswith(("String query", "Could not ground")):
                raise
            raise QueryError(f"{exc} (are the query's constants in the evidence?)") from exc
        # goal formulas, and single-property formulas of open property objects, hold whatever the
        # designators are: not experience of them
        return Answer(
            dict(inference.results), compatible > self.index.groundings_without_experience(literals, taskless)
        )

    def _flat(self, designator: Designator | Sequence[tuple[str, str]]) -> list[tuple[str, str]]:
        """A designator's flattened properties as the memory's formulas name
        them: numbers in their learned intervals (:mod:`memory_builder.binning`)."""
        pairs = designator.flatten() if isinstance(designator, Designator) else tuple((k, v) for k, v in designator)
        return list(self.memory.bins.properties(pairs))

    # -- the use cases of thesis figure 1.1 ----------------------------------------------

    def _ask(
        self, evidence: list[str], parameters: Mapping[str, Designator], queries, taskless: bool = False
    ) -> Answer:
        """``infer`` with the parameters' atoms, again with an unnamed open property
        per designator when no learned formula fits (module docstring)."""
        with_task = not taskless
        flat = [self._flat(d) for d in parameters.values()]
        atoms = [
            a
            for i, (key, d) in enumerate(zip(parameters, flat))
            for a in ev.parameter_atoms(key, d, i, with_task=with_task)
        ]
        answer = self.infer(evidence + atoms, queries, taskless=taskless)
        if answer.experience or (self.memory.weight_mode == BACKOFF and not taskless):
            return answer  # back-off weights have a formula per single property: nothing to sum over
        keys = {unquote(k) for k, _ in self._known_properties(taskless)}
        unnamed = [
            a for i, d in enumerate(flat) if keys - {k for k, _ in d} for a in ev.unnamed_property_atoms(i, d)
        ]  # only where a key is left for it
        if not unnamed:
            return answer
        return self.infer(evidence + atoms + unnamed, queries, taskless=taskless)

    def success_probability(
        self, task: str, goal_pattern: str, parameters: Mapping[str, Designator] | None = None
    ) -> SuccessEstimate:
        """P(the task succeeds) given its goal and parameters (listing 4.30);
        no parameters asks about the task's parameterless executions."""
        evidence = ev.task_atoms(task, goal_pattern)
        if parameters:
            answer = self._ask(evidence, parameters, f"failure({ev.TASK},?f)")
        else:
            answer = self.infer(
                evidence + ev.parameter_atoms(NO_PARAMETER, [NO_PROPERTY, NO_OTHER_PROPERTY], 0),
                f"failure({ev.TASK},?f)",
            )
        dist = answer.distribution()
        failures = Distribution(tuple((v, p) for v, p in dist.ranking if v != NO_FAILURE), dist.experience)
        return SuccessEstimate(dist.probability(NO_FAILURE), failures, dist.experience)

    def expected_objects(
        self,
        location: Designator,
        task: str | None = None,
        goal_pattern: str | None = None,
        parameter: str | None = None,
        property_key: str = "object.TYPE",
        min_probability: float = 1e-6,
    ) -> Distribution:
        """What is expected at ``location`` (listing 4.29): the values of
        ``property_key`` of an object designator ``(an object (at location))``,
        ranked; ``min_probability`` drops values the memory has no experience
        of, and with no experience at all the ranking is empty."""
        obj = Designator("object", (("AT", location),))
        taskless = task is None
        evidence = _task_atoms(task, goal_pattern, success=True)
        key = None if taskless else (parameter or only_variable(goal_pattern))
        evidence += ev.parameter_atoms(key, self._flat(obj), 0, with_task=not taskless)
        evidence += ev.open_property_atoms(0, property_key)  # its one open property: the one asked about
        answer = self.infer(evidence, f"propertyValue({ev.OTHER_PROPERTY},?v)", taskless=taskless)
        if not answer.experience:
            return Distribution((), False)
        return answer.distribution(min_probability)

    def query(
        self,
        queries: Sequence[str] | str,
        task: str | None = None,
        goal_pattern: str | None = None,
        parameters: Mapping[str, Designator] | None = None,
        success: bool | None = None,
        extra_evidence: Sequence[str] = (),
    ) -> Answer:
        """A general query; evidence built from task and designators (listing 6.1),
        partly known designators as in :meth:`success_probability`."""
        taskless = task is None
        evidence = _task_atoms(task, goal_pattern, success=success)
        return self._ask(evidence + list(extra_evidence), dict(parameters or {}), queries, taskless=taskless)

    def complete(
        self,
        designator: Designator,
        task: str | None = None,
        goal_pattern: str | None = None,
        parameter: str | None = None,
        **options,
    ) -> Iterator[Completion]:
        """Completions (:class:`~queries.answers.Completion`), best first (thesis
        section 6.3); see :func:`queries.completion.complete`."""
        return complete(self, designator, task, goal_pattern, parameter, **options)

    # -- used by the completion ------------------------------------------------------------

    def _completion_evidence(self, properties, task, goal_pattern, parameter) -> tuple[list, bool]:
        taskless = task is None
        evidence = _task_atoms(task, goal_pattern, success=True)
        key = None if taskless else (parameter or only_variable(goal_pattern))
        evidence += ev.parameter_atoms(key, self._flat(properties), 0, with_task=not taskless)
        return evidence, taskless

    def other_key(self, properties, task, goal_pattern, parameter, min_probability: float) -> Distribution:
        """completeKey (figure 6.7, listing 4.27): the key of one more property."""
        evidence, taskless = self._completion_evidence(properties, task, goal_pattern, parameter)
        evidence += ev.open_property_atoms(0)
        answer = self.infer(evidence, f"propertyKey({ev.OTHER_PROPERTY},?k)", taskless=taskless)
        return answer.distribution(min_probability)

    def seen_in_success(self, properties, task, goal_pattern, parameter) -> frozenset[tuple[str, str]] | None:
        """The properties successful tasks of this goal and parameter had beside
        one of ``properties``: what a completion may offer (thesis section 6.3
        completes from successful executions).  Under the closed form any other
        property has no success formula and a probability of about ``exp(-c)``,
        below any completion's threshold; calibrated weights give every outcome
        a formula for every learned pair, so this asks the counts.  None for a
        task-less completion, which has no outcomes: anything may be offered."""
        if task is None:
            return None
        parameter = parameter or only_variable(goal_pattern)
        learned = self.memory.counts()
        found = set()
        for known in self._flat(properties):
            for f in self.index.pairs_with(task, goal_pattern, parameter, known):
                if f.failure == NO_FAILURE and learned.get(f):
                    first, second = f.properties
                    found.add(second if first == known else first)
        return frozenset(found)

    def other_value(self, properties, key, task, goal_pattern, parameter, min_probability: float) -> Distribution:
        """completeValue (figure 6.8, listing 4.31): the value of that property."""
        evidence, taskless = self._completion_evidence(properties, task, goal_pattern, parameter)
        evidence += ev.open_property_atoms(0, key)
        answer = self.infer(evidence, f"propertyValue({ev.OTHER_PROPERTY},?v)", taskless=taskless)
        return answer.distribution(min_probability)


def _unknown_predicate(exc: Exception, mln) -> QueryError:
    known = ", ".join(p.name for p in mln.predicates)
    return QueryError(f"{exc}; the memory's predicates are {known}")


def _task_atoms(task: str | None, goal_pattern: str | None, success: bool | None) -> list[str]:
    """The evidence naming the task, none without a task (the task-less MLN answers)."""
    if task is None:
        return []
    if goal_pattern is None:
        raise QueryError(f"task {task!r} needs its goal pattern")
    return ev.task_atoms(task, goal_pattern, success=success)


def only_variable(goal_pattern: str | None) -> str:
    """The single ``?VAR`` of a goal pattern such as ``A ?OBJ-DESIG``."""
    variables = [w for w in (goal_pattern or "").split() if w.startswith("?")]
    if len(variables) != 1:
        raise QueryError(f"goal pattern {goal_pattern!r} has {len(variables)} variables; name the parameter explicitly")
    return variables[0]
