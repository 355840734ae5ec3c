"""``RobotMemory``: the questions a robot plan asks its memory (thesis 4.6, 6.3).

    >>> memory = RobotMemory("kitchen-memory")                      # doctest: +SKIP
    >>> memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ",
    ...     {"?OBJ": parse_designator('(an object (type mug))')}).success   # doctest: +SKIP
    0.62

Every question becomes a :class:`~queries.question.Question`, rendered as an
evidence database in the final design, and a pracmln query answered by
FastExact (or any pracmln inference method given as ``method``).  Without a
task the memory's task-less MLN answers (thesis section 6.2, footnote 4): the
two MLNs are two views of one interface (:class:`QueryView`).  An answer carries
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
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from memory_builder import Memory, MemoryFormatError, storage
from memory_builder.binning import Bins
from memory_builder.designator import Designator
from memory_builder.escaping import unquote
from memory_builder.formula_store import FORMULA_STORE_FILE
from memory_builder.memory import BACKOFF
from memory_builder.mln_design import (
    NO_FAILURE,
    NO_OTHER_PROPERTY,
    NO_PARAMETER,
    NO_PROPERTY,
    Property,
    formula_literals,
    formula_order,
)
from memory_builder.mln_views import MEMORY_FILE, MLNView, TasklessMLN, TaskMLN

from .answers import Completion, Distribution, SuccessEstimate
from .completion import complete
from .formula_index import TaskIndex, TasklessIndex
from .question import OTHER_PROPERTY, TASK, Literal, Question
from .reduction import unused_properties
from .saved_index import FormulaStore, SavedTaskIndex, SavedTasklessIndex

if TYPE_CHECKING:  # pracmln is imported when a memory is opened
    from pracmln import Database

_log = logging.getLogger("queries")

#: How many formula objects a memory keeps for building those MLNs (about 4 kB each, and as much
#: again for FastExact's analysis of each once grounded).
PROTOTYPES = 20_000
#: How many parsed queries, and how many parsed evidence atoms, a memory keeps per view (about
#: 0.3 kB each; then it starts again).
PARSED_ATOMS = 10_000
#: How many answers a memory keeps for questions asked again (``cached_answers``; about 3.5 kB each).
ANSWERS = 2_000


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
    """Raw result of one inference: probabilities by ground atom, and each ground query atom's last argument."""

    results: dict
    experience: bool
    #: ground query atom (as ``results`` names it) -> its last argument, unquoted
    values: dict[str, str] = field(default_factory=dict)

    def copy(self) -> Answer:
        """Return an answer equal to this one that shares nothing that can change with it."""
        return Answer(dict(self.results), self.experience, dict(self.values))

    def distribution(self, min_probability: float = 0.0) -> Distribution:
        """Return the queried atoms' last arguments as a distribution."""
        out = {}
        for atom, p in self.results.items():
            if atom not in self.values:
                raise QueryError(f"cannot read the value of {atom}: not a ground atom of the query")
            if p >= min_probability:
                out[self.values[atom]] = float(p)
        return Distribution.of(out, self.experience)


@dataclass
class QueryView:
    """One of the memory's MLNs as the queries use it.

    That is its design (the memory's view class, :mod:`memory_builder.mln_views`:
    predicates and file names), its number among the memory's views, its
    formula index (saved with the generation, or built from memory.json), the
    weights and counts of the formulas the index selects, and what is built
    once for it (the MLN of its predicates that parses, its whole MLN, the
    queries parsed).
    """

    design: type[MLNView]
    number: int
    index: TaskIndex | TasklessIndex
    #: the weights of formulas the index selected for the question asked last
    weights_of: Callable[[Sequence[Any]], list[float]]
    #: the learned count of a formula the index gave (0 if none)
    count_of: Callable[[Any], int]
    template: Any = None
    whole: Any = None
    #: queries and evidence atoms as pracmln parsed them, by text
    queries: dict[str, Any] = field(default_factory=dict)
    atoms: dict[str, Any] = field(default_factory=dict)


class _Known:
    """The quoted (key, value) pairs some formula of an index has, asked one at a time (:mod:`queries.reduction`)."""

    def __init__(self, index: TaskIndex | TasklessIndex) -> None:
        self.index = index

    def __contains__(self, prop: object) -> bool:
        if not isinstance(prop, tuple) or len(prop) != 2:
            return False
        key, value = prop
        return self.index.knows((unquote(key), unquote(value)))


class RobotMemory:
    """A memory written by :mod:`memory_builder`, opened for queries."""

    def __init__(
        self,
        path: str | Path,
        method: str = "FastExact",
        reduce: bool = True,
        indexed: bool = True,
        saved_index: bool = True,
        cached_answers: int = ANSWERS,
        **params: Any,
    ) -> None:
        """Open the memory at ``path`` for queries answered by pracmln's ``method``.

        ``indexed=False`` answers on the whole MLN instead of the
        formulas the evidence can make true (same answers, cost growing with the
        memory; :mod:`queries.formula_index`); ``saved_index=False`` builds the
        index from memory.json instead of reading the generation's
        ``formulas.sqlite`` (same answers, opening cost growing with the memory;
        :mod:`queries.saved_index`); ``reduce=False`` keeps property
        objects no formula can use in the evidence (same answers, slower;
        :mod:`queries.reduction`).  The answers of the last ``cached_answers``
        distinct questions are kept, and a question asked again is answered
        from them without an inference (0: none kept).
        """
        import pracmln_fastexact  # noqa: F401  (compatibility layer and FastExact, before pracmln)

        from pracmln.mln.methods import InferenceMethods

        self.path = path
        self.reduce, self.indexed = reduce, indexed
        try:
            self._method = InferenceMethods.clazz(method)
        except KeyError:
            known = ", ".join(sorted(InferenceMethods.id2clazz))
            raise QueryError(f"unknown inference method {method!r}; pracmln knows {known}") from None
        self.method = method
        self.params = {"multicore": False, "verbose": False, **params}
        self._memory: Memory | None = None
        generation = storage.generation(Path(path))  # looked up once: a save may switch it meanwhile
        store = _saved_store(generation) if indexed and saved_index else None
        if store is None:
            self._open_memory(generation)
        else:
            self._open_store(store)
        self._prototypes: OrderedDict[Any, Any] = OrderedDict()
        self.lock = threading.Lock()  # one inference at a time: pracmln objects are not thread-safe
        if cached_answers < 0:
            raise ValueError(f"cached_answers must be 0 or more, not {cached_answers}")
        self.cached_answers = cached_answers
        #: (question, queries) -> its answer, the most recently asked last; under its own lock, so that
        #: a question asked again is answered while an inference runs
        self._answers: OrderedDict[tuple[Question, tuple[str, ...]], Answer] = OrderedDict()
        self._answers_lock = threading.Lock()
        self._deadline = threading.local()  # the time budget of the question asked in this thread

    def _open_store(self, store: FormulaStore) -> None:
        """Answer from the formulas saved with the generation (:mod:`queries.saved_index`)."""
        meta = store.meta
        self.generation = store.path.parent
        self.weight_mode: str = meta["weight_mode"]
        self.bins = Bins.from_rows(meta["bins"])
        self.formula_count: int = meta["formulas"]
        self.taskless_formula_count: int = meta["taskless_formulas"]
        self.episode_count: int = meta["episodes"]
        task, taskless = SavedTaskIndex(store), SavedTasklessIndex(store)
        self.task_view = QueryView(TaskMLN, 0, task, task.weights, task.count)
        self.taskless_view = QueryView(TasklessMLN, 1, taskless, taskless.weights, store.count)

    def _open_memory(self, generation: Path) -> None:
        """Answer from an index built from the generation's memory.json (:mod:`queries.formula_index`)."""
        memory = self._memory = Memory.open(self.path, generation)
        self.generation = memory.generation
        self.weight_mode = memory.weight_mode
        self.bins = memory.bins
        self.formula_count = memory.formula_count
        self.taskless_formula_count = memory.taskless_formula_count
        self.episode_count = len(memory.episodes)
        views = []
        for number, (view, index) in enumerate(((memory.task_mln, TaskIndex), (memory.taskless_mln, TasklessIndex))):
            weights, counts = view.formula_weights, view.counts
            views.append(
                QueryView(
                    type(view),
                    number,
                    index(view.formulas()),
                    lambda formulas, weights=weights: [weights()[f] for f in formulas],  # type: ignore[misc]
                    lambda formula, counts=counts: counts().get(formula, 0),  # type: ignore[misc]
                )
            )
        self.task_view, self.taskless_view = views

    @property
    def memory(self) -> Memory:
        """The memory as memory.json holds it, at the generation opened (read when first needed)."""
        if self._memory is None:
            self._memory = Memory.open(self.path, self.generation)
        return self._memory

    # -- inference --------------------------------------------------------------------

    def _formula_count(self, view: QueryView) -> int:
        return self.taskless_formula_count if view.number else self.formula_count

    def view_of(self, question: Question) -> QueryView:
        """Return the MLN that answers ``question``: the task MLN, or the task-less one without a task."""
        return self.taskless_view if question.taskless else self.task_view

    def _whole(self, view: QueryView) -> Any:
        """Return the view's whole MLN, read from its file and materialised once.

        It is the path of ``indexed=False``, checked against memory.json's digests.
        """
        if view.whole is None:
            from pracmln import Database

            name = view.design.mln_file
            if self.memory.damaged((name,)):
                raise MemoryFormatError(
                    f"{self.path}: {name} does not match memory.json (damaged or edited); "
                    f"run 'robot-memory learn --memory {self.path}' to regenerate it from memory.json"
                )
            mln = self.memory.views[view.number].load_mln()
            view.whole = mln.materialize(Database(mln))
        return view.whole

    def _template(self, view: QueryView) -> Any:
        """Return an MLN with the view's predicates and no formula (parses queries and evidence)."""
        if view.template is None:
            from pracmln import MLN

            mln = MLN(logic="FirstOrderLogic", grammar="PRACGrammar")
            for declaration in view.design.predicates:
                mln << declaration
            view.template = mln
        return view.template

    def _sub_mln(self, formulas: list | None, view: QueryView, question: Question) -> Any:
        """Return a materialised MLN of ``formulas`` (None: all of them) with the whole memory's domains.

        The domains are as :mod:`queries.formula_index` gives them.  The MLN is
        made of formula objects built once (:meth:`_prototype`) and attached to
        it: valid until the next query's MLN takes them (queries run one at a
        time, under :attr:`lock`).
        """
        from pracmln_fastexact.formula_builders import with_formulas

        if formulas is None:  # every formula: those of memory.json
            every = self.memory.views[view.number].formula_weights()
            chosen = sorted(every, key=formula_order)
            weights = [every[f] for f in chosen]
        else:
            chosen = sorted(formulas, key=formula_order)
            weights = view.weights_of(chosen)
        return with_formulas(
            self._template(view),
            [self._prototype(f, view) for f in chosen],
            weights,
            view.index.domains(question, chosen if formulas is not None else None),
        )

    def _prototype(self, formula: Any, view: QueryView) -> Any:
        """Return the pracmln formula of a memory formula, built from its atoms (not parsed) once.

        The most recently used :data:`PROTOTYPES` are kept.
        """
        prototype = self._prototypes.get(formula)
        if prototype is not None:
            self._prototypes.move_to_end(formula)
            return prototype
        from pracmln_fastexact.formula_builders import conjunction_of_atoms

        prototype = conjunction_of_atoms(self._template(view), formula_literals(formula))
        self._prototypes[formula] = prototype
        if len(self._prototypes) > PROTOTYPES:
            self._prototypes.popitem(last=False)
        return prototype

    def prepare(self) -> RobotMemory:
        """Build what every question needs (evidence parsers, the index's domains).

        Then the first question costs what the others do.
        """
        for view in (self.task_view, self.taskless_view):
            self._template(view)
            view.index.domains()
            if self._memory is not None:  # the weights an index built from memory.json needs
                self._memory.views[view.number].formula_weights()
        return self

    @staticmethod
    def _parse(text: str, cache: dict[str, Any], parse: Any) -> Any:
        """Return ``parse(text)``, parsing each text once; ``cache`` starts again when full.

        Each text is parsed once because pracmln parses a query for every
        inference, and raises bare exceptions.
        """
        parsed = cache.get(text)
        if parsed is None:
            parsed = parse(text)
            if len(cache) >= PARSED_ATOMS:
                cache.clear()
            cache[text] = parsed
        return parsed

    def _parse_extra(self, question: Question, view: QueryView) -> list[Literal]:
        """Parse a general question's further evidence atoms."""
        logic = self._template(view).logic

        def parse(atom: str) -> Literal:
            try:
                return logic.parse_literal(atom)
            except Exception as exc:  # pracmln raises Exception('unable to parse string', atom)
                raise QueryError(f"cannot read the evidence atom {atom!r}: not a literal like p(A,B)") from exc

        return [self._parse(atom, view.atoms, parse) for atom in question.extra]

    def _parse_queries(self, queries: list, view: QueryView) -> list:
        """Each query with arguments parsed once per memory; predicate names stay."""
        from pracmln.mln.errors import NoSuchPredicateError

        template = self._template(view)

        def parse(query: str) -> Any:
            try:
                return template.logic.parse_formula(query)
            except NoSuchPredicateError as exc:
                raise _unknown_predicate(exc, template) from exc
            except Exception as exc:
                raise QueryError(f"cannot read the query {query!r}: {exc}") from exc

        return [
            (query, self._parse(query, view.queries, parse)) if isinstance(query, str) and "(" in query else query
            for query in queries
        ]

    @staticmethod
    def _ground_queries(parsed: list, mln: Any, mrf: Any) -> tuple[list, dict[str, str]]:
        """Return the parsed queries' ground formulas in ``mrf`` and the last argument of each ground atom.

        The queries are grounded as pracmln expands a query; the last
        arguments are those of the ground atoms among the ground formulas.
        """
        from pracmln_fastexact.formula_builders import copy_formula

        grounded: list = []
        values: dict[str, str] = {}
        for query in parsed:
            if not isinstance(query, tuple):
                grounded.append(query)
                continue
            text, formula = query
            ground = list(copy_formula(formula, mln).itergroundings(mrf))
            if not ground:
                raise QueryError(f"the query {text!r} has no ground atom here (are its constants in the evidence?)")
            values.update((str(g), value) for g in ground if (value := _last_value(g)) is not None)
            grounded += ground
        return grounded, values

    def _evidence_db(self, mln: Any, literals: list[Literal], view: QueryView) -> Database:
        """Return a pracmln database of the evidence literals, without the property objects no formula can use.

        See :mod:`queries.reduction`.
        """
        from pracmln import Database

        db = Database(mln)
        logic = mln.logic
        unused, domains = unused_properties(literals, _Known(view.index)) if self.reduce else (set(), {})
        for true, predname, args in literals:
            if not unused.intersection(args):
                db.add(logic.gnd_lit(logic.gnd_atom(predname, args, mln), not true, mln))
        db.domain({name: values for name, values in domains.items() if values})
        return db

    @contextlib.contextmanager
    def budget(self, seconds: float) -> Iterator[None]:
        """Give the questions asked in this thread within the block ``seconds`` in all.

        Waiting for another question's inference and each inference started
        after the time is up raise :class:`QueryTimeout` (an inference under
        way is not interrupted; the limits on a question bound it).
        """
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

    def infer(self, question: Question, queries: Sequence[str] | str) -> Answer:
        """Run ``queries`` (predicate names, atoms or formulas) given the question's evidence.

        A question asked before, among the last :attr:`cached_answers`, gets
        that answer again: the memory's generation does not change, nor does
        its answer.
        """
        queries = [queries] if isinstance(queries, str) else list(queries)
        key = (question, tuple(queries))
        with self._answers_lock:
            known = self._answers.get(key)
            if known is not None:
                self._answers.move_to_end(key)
        if known is not None:
            return known.copy()
        left = self._remaining()
        if not self.lock.acquire(timeout=-1 if left is None else left):
            raise QueryTimeout(
                f"the memory was busy with other questions for all of this one's time budget of "
                f"{self._deadline.seconds:g} s; ask again"
            )
        try:
            self._remaining()
            answer = self._infer(question, queries)
        finally:
            self.lock.release()
        if self.cached_answers:
            with self._answers_lock:
                self._answers[key] = answer.copy()
                while len(self._answers) > self.cached_answers:
                    self._answers.popitem(last=False)
        return answer

    def _infer(self, question: Question, queries: list) -> Answer:
        from pracmln_fastexact import NotConjunctiveError
        from pracmln_fastexact.inference import GroundProblem

        from pracmln.mln.errors import MRFValueException, NoSuchPredicateError

        view = self.view_of(question)
        extra = self._parse_extra(question, view)
        try:
            literals = question.literals(extra)
        except ValueError as exc:  # a task without its goal pattern
            raise QueryError(str(exc)) from None
        parsed = self._parse_queries(queries, view)
        if self.indexed:  # never reads a file: the generation opened may be gone after two saves
            selected = view.index.select(question, extra)
            chosen = self._formula_count(view) if selected is None else len(selected)
            if chosen > MAX_SELECTED_FORMULAS:
                raise QueryTooLarge(
                    f"the question can make {chosen:,} formulas true, more than the limit of "
                    f"{MAX_SELECTED_FORMULAS:,} for one inference; name more of its properties"
                )
            mln = self._sub_mln(selected, view, question)
        else:
            mln = self._whole(view)
        try:
            db = self._evidence_db(mln, literals, view)
            mrf = mln.ground(db)
            grounded, values = self._ground_queries(parsed, mln, mrf)
            inference = self._method(mrf, grounded, **self.params).run()
            stats = getattr(inference, "stats", None) or {}
            compatible = stats.get("compatible_groundings")
            if compatible is None:  # another method: ground the evidence's formulas once more
                try:
                    compatible = GroundProblem(mrf, []).compatible_groundings
                except NotConjunctiveError:  # not countable: assume the memory knows something
                    compatible = 1
        except NoSuchPredicateError as exc:
            raise _unknown_predicate(exc, mln) from exc
        except MRFValueException as exc:  # evidence that leaves a functional atom no value
            raise QueryError(f"the evidence is impossible in the memory's design: {exc}") from exc
        except Exception as exc:  # pracmln's bare Exception for a query with constants of no domain
            if not str(exc).startswith(("String query", "Could not ground")):
                raise
            raise QueryError(f"{exc} (are the query's constants in the evidence?)") from exc
        # goal formulas, and single-property formulas of open property objects, hold whatever the
        # designators are: not experience of them
        return Answer(dict(inference.results), compatible > view.index.groundings_without_experience(question), values)

    def _flat(self, designator: Designator | Sequence[tuple[str, str]]) -> list[Property]:
        """Return a designator's flattened properties as the memory's formulas name them.

        Numbers are in their learned intervals (:mod:`memory_builder.binning`).
        """
        pairs = designator.flatten() if isinstance(designator, Designator) else tuple((k, v) for k, v in designator)
        return list(self.bins.properties(pairs))

    # -- the use cases of thesis figure 1.1 ----------------------------------------------

    def _ask(self, question: Question, parameters: Mapping[str, Designator], queries: Sequence[str] | str) -> Answer:
        """Run ``infer`` with the parameters' designators, again with unnamed open properties if needed.

        The second inference has an unnamed open property per designator, and
        is run when no learned formula fits (module docstring).
        """
        for key, designator in parameters.items():
            question = question.with_designator(None if question.taskless else key, self._flat(designator))
        answer = self.infer(question, queries)
        if answer.experience or (self.weight_mode == BACKOFF and not question.taskless):
            return answer  # back-off weights have a formula per single property: nothing to sum over
        keys = self.view_of(question).index.keys()
        unnamed = question
        for i, d in enumerate(question.designators):
            if keys - {p.key for p in d.properties}:  # only where a key is left for it
                unnamed = unnamed.with_unnamed_property(i)
        if unnamed is question:
            return answer
        return self.infer(unnamed, queries)

    def success_probability(
        self, task: str, goal_pattern: str, parameters: Mapping[str, Designator] | None = None
    ) -> SuccessEstimate:
        """Return P(the task succeeds) given its goal and parameters (listing 4.30).

        No parameters asks about the task's parameterless executions.
        """
        question = Question(task, goal_pattern)
        query = f"failure({TASK},?f)"
        if parameters:
            answer = self._ask(question, parameters, query)
        else:
            answer = self.infer(question.with_designator(NO_PARAMETER, [NO_PROPERTY, NO_OTHER_PROPERTY]), query)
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
        """Return what is expected at ``location`` (listing 4.29).

        These are the values of ``property_key`` of an object designator
        ``(an object (at location))``, ranked; ``min_probability`` drops values
        the memory has no experience of, and with no experience at all the
        ranking is empty.
        """
        obj = Designator("object", (("AT", location),))
        question = self._completion_question(obj, task, goal_pattern, parameter)
        question = question.with_open_property(0, property_key)  # its one open property: the one asked about
        answer = self.infer(question, f"propertyValue({OTHER_PROPERTY},?v)")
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
        """Answer a general query, with evidence built from task and designators (listing 6.1).

        Partly known designators are asked about as in :meth:`success_probability`.
        """
        question = _question(task, goal_pattern, success).with_extra(list(extra_evidence))
        return self._ask(question, dict(parameters or {}), queries)

    def complete(
        self,
        designator: Designator,
        task: str | None = None,
        goal_pattern: str | None = None,
        parameter: str | None = None,
        **options: Any,
    ) -> Iterator[Completion]:
        """Return the completions (:class:`~queries.answers.Completion`), best first (thesis section 6.3).

        See :func:`queries.completion.complete`.
        """
        return complete(self, designator, task, goal_pattern, parameter, **options)

    # -- used by the completion ------------------------------------------------------------

    def _completion_question(
        self,
        properties: Designator | Sequence[Property],
        task: str | None,
        goal_pattern: str | None,
        parameter: str | None,
    ) -> Question:
        """Successful executions of the task (none: the task-less MLN) with one designator."""
        question = _question(task, goal_pattern, success=True)
        key = None if question.taskless else (parameter or only_variable(goal_pattern))
        return question.with_designator(key, self._flat(properties))

    def other_key(
        self,
        properties: Sequence[Property],
        task: str | None,
        goal_pattern: str | None,
        parameter: str | None,
        min_probability: float,
    ) -> Distribution:
        """Return the key of one more property: completeKey (figure 6.7, listing 4.27)."""
        question = self._completion_question(properties, task, goal_pattern, parameter).with_open_property(0)
        answer = self.infer(question, f"propertyKey({OTHER_PROPERTY},?k)")
        return answer.distribution(min_probability)

    def seen_in_success(
        self, properties: Sequence[Property], task: str | None, goal_pattern: str | None, parameter: str | None
    ) -> frozenset[Property] | None:
        """Return the properties successful tasks of this goal and parameter had beside one of ``properties``.

        They are what a completion may offer (thesis section 6.3 completes from
        successful executions).  Under the closed form any other
        property has no success formula and a probability of about ``exp(-c)``,
        below any completion's threshold; calibrated weights give every outcome
        a formula for every learned pair, so this asks the counts.  None for a
        task-less completion, which has no outcomes: anything may be offered.
        """
        if task is None or goal_pattern is None:
            return None
        parameter = parameter or only_variable(goal_pattern)
        index, count = self.task_view.index, self.task_view.count_of
        assert isinstance(index, TaskIndex)
        found = set()
        for known in self._flat(properties):
            for f in index.pairs_with(task, goal_pattern, parameter, known):
                if f.failure == NO_FAILURE and count(f):
                    first, second = f.properties
                    found.add(second if first == known else first)
        return frozenset(found)

    def other_value(
        self,
        properties: Sequence[Property],
        key: str,
        task: str | None,
        goal_pattern: str | None,
        parameter: str | None,
        min_probability: float,
    ) -> Distribution:
        """Return the value of that property: completeValue (figure 6.8, listing 4.31)."""
        question = self._completion_question(properties, task, goal_pattern, parameter).with_open_property(0, key)
        answer = self.infer(question, f"propertyValue({OTHER_PROPERTY},?v)")
        return answer.distribution(min_probability)


def _saved_store(generation: Path) -> FormulaStore | None:
    """Return the formula store of a memory's generation.

    None where there is none (a memory saved before it, or no memory) or it
    cannot be read: then memory.json answers, and says what is wrong with it.
    """
    path = generation / FORMULA_STORE_FILE
    if not (path.is_file() and (generation / MEMORY_FILE).is_file()):
        return None
    try:
        return FormulaStore(path)
    except MemoryFormatError as exc:
        _log.warning("%s; the memory answers from memory.json", exc)
        return None


def _last_value(ground: Any) -> str | None:
    """Return the last argument of a ground atom (or literal), unquoted.

    It is None for a formula or an argument that is not a quoted constant.
    """
    args = getattr(ground, "args", None)
    if not args:
        return None
    try:
        return unquote(args[-1])
    except ValueError:
        return None


def _unknown_predicate(exc: Exception, mln: Any) -> QueryError:
    known = ", ".join(p.name for p in mln.predicates)
    return QueryError(f"{exc}; the memory's predicates are {known}")


def _question(task: str | None, goal_pattern: str | None, success: bool | None) -> Question:
    """Return a question naming the task, or none without a task (the task-less MLN answers)."""
    if task is None:
        return Question()
    if goal_pattern is None:
        raise QueryError(f"task {task!r} needs its goal pattern")
    return Question(task, goal_pattern, success=success)


def only_variable(goal_pattern: str | None) -> str:
    """Return the single ``?VAR`` of a goal pattern such as ``A ?OBJ-DESIG``."""
    variables = [w for w in (goal_pattern or "").split() if w.startswith("?")]
    if len(variables) != 1:
        raise QueryError(f"goal pattern {goal_pattern!r} has {len(variables)} variables; name the parameter explicitly")
    return variables[0]
