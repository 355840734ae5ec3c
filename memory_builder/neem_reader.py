"""A NEEM as a task tree of the thesis's final design (docs/log-format.md, "NEEMs").

The thesis learns from semrec's task trees (section 6.2).  A NEEM holds the
same experience in another vocabulary; this module maps it onto the
:class:`~memory_builder.task_tree.Task` tree that the rest of the pipeline
(normalisation, training databases, weights) takes from semrec logs:

* **a task** is an action with an outcome: ``knowrob:taskSuccess`` (CRAM's
  ``cram_cloud_logger``, 2018-2019) or ``soma:hasExecutionState``
  ``ExecutionState_Succeeded``/``_Failed`` (KnowRob 2 / SOMA, 2020+); its name
  is the local name of its action type (the individual's class, or the class
  of the task it ``dul:executesTask``);
* **its failure** is the failure as the logger named it (``knowrob:failure``,
  or the ``dul:satisfies`` class): ``AM-COMMON-FAILURES:...``, which the 2019
  logger cut short from ``CRAM-COMMON-FAILURES:...``, is kept as written.  A
  failed action with several failures keeps the one its parent action also
  has (the one that propagated), else the first by name; a successful
  action's failures are ones it recovered from and are not learned;
* **its goal pattern** is the action type of its nearest learned ancestor (the
  purpose it served: a ``Reaching`` inside ``PickingUp`` is another
  experience than one inside ``Opening``); a top-level action has the NEEM's
  ``knowrob:taskContext`` (the experiment's name), or none;
* **its goal parameters**, keyed like semrec's linked designators by what
  they are (log format §5.3): ``OBJECT``, an object designator per object
  acted on or participating (``TYPE``, ``NAME``, ``ROLE`` where a role
  individual that classifies it is linked to the action or its task, and
  ``AT``: the goal or target location region); ``ACTION``, an action
  designator of the arm, body parts and grasp (``ARM``, ``BODY-PART``,
  ``GRASP``); ``LOCATION``, the region of an action without an object.
  Region properties become location keys in CRAM's spelling (``onPhysical``
  -> ``ON-PHYSICAL``); a pose region is ``(POSE "<hard coded pose>")`` with
  its ``FRAME``; ``NIL`` (Lisp's "none") is no value;
* **sub-actions** (``knowrob:subAction``, ``dul:hasConstituent``) are the
  children; an action without outcome (a Prolog query, a ``Get...``
  reasoning step, the copy the 2019 logger links by ``knowrob:equate``) or
  of a dropped context is not learned, its sub-actions take its place.

The run's identity is its actions' ``(name, start, end)``
(:mod:`run_identity`), so the same NEEM in another form is learned once.

    >>> from memory_builder.neem_sources import NeemTriples
    >>> K = "http://knowrob.org/kb/knowrob.owl#"
    >>> neem = NeemTriples("ep.owl", [
    ...     (K + "Grasp_1", "http://www.w3.org/1999/02/22-rdf-syntax-ns#type", K + "PickingUpAnObject"),
    ...     (K + "Grasp_1", K + "taskSuccess", "false"),
    ...     (K + "Grasp_1", K + "failure", "CRAM-COMMON-FAILURES:OBJECT-UNFETCHABLE"),
    ...     (K + "Grasp_1", K + "objectType", "BOWL")])
    >>> task = read_neem(neem).roots[0]
    >>> task.name, task.failure, task.parameters[0][1].flatten()
    ('PickingUpAnObject', 'CRAM-COMMON-FAILURES:OBJECT-UNFETCHABLE', (('object.TYPE', 'BOWL'),))
"""

from __future__ import annotations

import hashlib
import math
import re
from collections import Counter
from dataclasses import dataclass, field

from .designator import MAX_DEPTH, Designator, Value
from .errors import LogError
from .mln_design import HARD_CODED_POSE
from .neem_sources import NeemTriples
from .owl_reader import RawTask, local_name, parse_time
from .run_identity import run_identity
from .task_tree import UNNAMED_FAILURE, Task, find_cycle

KNOWROB = "http://knowrob.org/kb/knowrob.owl#"
DUL = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#"
SOMA = "http://www.ease-crc.org/ont/SOMA.owl#"
RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
IGNORED_TYPES = frozenset({"NamedIndividual", "Thing"})
#: Lisp's "none", written where a designator had no value
NIL = "NIL"
CRAM_CLOUD_LOGGER, SOMA_NEEM = "cram_cloud_logger", "KnowRob 2 / SOMA"
#: the goal-parameter keys of a NEEM task (module docstring)
OBJECT_KEY, ACTION_KEY, LOCATION_KEY = "OBJECT", "ACTION", "LOCATION"
#: why an action without outcome is not learned when an action with one links it by ``knowrob:equate``
EQUATE_COPY = "a knowrob:equate copy of an action with an outcome"
_CAMEL = re.compile(r"(?<=[a-z0-9])(?=[A-Z])")
#: an action designator's keys, from the cram_cloud_logger's properties
_ACTION_PROPERTIES = (("arm", "ARM"), ("bodyPartsUsed", "BODY-PART"), ("grasp", "GRASP"))
_LOCATION_PROPERTIES = ("goalLocation", "targetLocation")

Index = dict[str, dict[str, list[str]]]


@dataclass
class Action:
    """One action individual of a NEEM, before the tree is made."""

    name: str
    kind: str | None
    outcome: bool | None
    #: why the action has no outcome, when it has none
    missing: str = ""
    failures: list[str] = field(default_factory=list)
    children: list[str] = field(default_factory=list)
    start: float | None = None
    end: float | None = None
    context: str | None = None
    parameters: list[tuple[str, Designator]] = field(default_factory=list)


@dataclass
class NeemEpisode:
    """A NEEM read as an episode."""

    source: str
    logger: str
    roots: list[Task]
    #: every action individual, learned or not
    actions: int
    #: ``(action type, reason) -> number`` of the actions not learned
    dropped: Counter = field(default_factory=Counter)
    warnings: list[str] = field(default_factory=list)
    run: str = ""
    hash: str = ""


def cram_key(name: str) -> str:
    """Return a NEEM property as a CRAM designator key: ``onPhysical`` -> ``ON-PHYSICAL``."""
    return _CAMEL.sub("-", name).upper()


def value_text(value: str) -> str:
    """Return an IRI's local name; any other text as it is (``BOWL``, ``(:BOTTOM :TOP)``)."""
    return local_name(value) if "://" in value else value


def index_triples(neem: NeemTriples) -> Index:
    """Return subject -> predicate -> sorted distinct objects of the NEEM's triples."""
    index: Index = {}
    for s, p, o in neem.triples:
        index.setdefault(s, {}).setdefault(p, []).append(o)
    for properties in index.values():
        for p, values in properties.items():
            properties[p] = sorted(set(values))
    return index


def _types(index: Index, iri: str) -> list[str]:
    return sorted({local_name(t) for t in index.get(iri, {}).get(RDF_TYPE, [])} - IGNORED_TYPES)


def _one_kind(kinds: list[str], where: str, warnings: list[str]) -> str | None:
    if len(kinds) > 1:
        warnings.append(f"{where}: several action types {kinds}; using {kinds[0]}")
    return kinds[0] if kinds else None


def _outcome(values: list[str], successes: set[str], failures: set[str], source: str, where: str) -> bool | None:
    outcomes = set()
    for value in values:
        text = value_text(value).strip().lower()
        if text in successes:
            outcomes.add(True)
        elif text in failures:
            outcomes.add(False)
    if len(outcomes) > 1:
        shown = ", ".join(repr(value_text(v)) for v in values)
        raise LogError(source, where, f"two conflicting outcomes ({shown}); refused")
    return outcomes.pop() if outcomes else None


def _times(values: list[str]) -> list[float]:
    found = [parse_time(local_name(v)) for v in values]
    return [t for t in found if t is not None and math.isfinite(t)]


def _float(values: list[str]) -> list[float]:
    found = []
    for value in values:
        try:
            number = float(value)
        except ValueError:
            continue
        if math.isfinite(number):
            found.append(number)
    return found


class _Designators:
    """Builds the designators of a NEEM's actions from its index."""

    def __init__(self, index: Index) -> None:
        self.index = index
        self.roles: dict[str, list[tuple[str, str]]] = {}  # classified individual -> [(role, role type)]
        for iri, properties in index.items():
            for classified in properties.get(DUL + "classifies", []):
                for kind in _types(index, iri) or [value_text(iri)]:
                    self.roles.setdefault(classified, []).append((iri, kind))
        role_iris = {role for found in self.roles.values() for role, _ in found}
        self.linked: dict[str, set[str]] = {role: set() for role in role_iris}  # role -> individuals it links
        for iri, properties in index.items():
            for p, values in properties.items():
                for value in values:
                    if value in self.linked and p != DUL + "classifies":
                        self.linked[value].add(iri)
                    if iri in self.linked and p != DUL + "classifies":
                        self.linked[iri].add(value)

    def location(self, iri: str, depth: int = 1, seen: frozenset[str] = frozenset()) -> Designator | None:
        """Return a region or pose individual as a location designator (module docstring)."""
        properties = self.index.get(iri)
        if properties is None or iri in seen or depth > MAX_DEPTH:
            return None
        seen = seen | {iri}
        if "Pose" in _types(self.index, iri):
            frames = properties.get(KNOWROB + "relativeTo", []) + properties.get(KNOWROB + "frameName", [])
            pairs: list[tuple[str, Value]] = [("POSE", HARD_CODED_POSE)]
            pairs += [("FRAME", value_text(f)) for f in sorted(frames) if f != NIL]
            return Designator("location", tuple(pairs))
        pairs = []
        for p in sorted(properties):
            if p == RDF_TYPE:
                continue
            key = cram_key(local_name(p))
            for value in properties[p]:
                if value == NIL:
                    continue
                nested = self.location(value, depth + 1, seen) if value in self.index else None
                pairs.append((key, nested if nested is not None else value_text(value)))
        return Designator("location", tuple(pairs)) if pairs else None

    def role_names(self, thing: str, action: str, task: str | None) -> list[str]:
        """Return the roles of ``thing`` that are linked to the action or its task."""
        near = {action} | ({task} if task else set())
        return sorted({kind for role, kind in self.roles.get(thing, []) if self.linked.get(role, set()) & near})

    def soma_object(self, thing: str, action: str, task: str | None, at: Designator | None) -> Designator:
        pairs: list[tuple[str, Value]] = [("TYPE", t) for t in _types(self.index, thing)]
        pairs.append(("NAME", value_text(thing)))
        pairs += [("ROLE", role) for role in self.role_names(thing, action, task)]
        if at is not None:
            pairs.append(("AT", at))
        return Designator("object", tuple(pairs))

    def is_grasp(self, region: str) -> bool:
        kinds = _types(self.index, region) + [kind for _, kind in self.roles.get(region, [])]
        return any(k.endswith("Grasp") or k == "GraspingOrientation" for k in kinds)


def _values(properties: dict[str, list[str]], name: str, namespace: str = KNOWROB) -> list[str]:
    return [v for v in properties.get(namespace + name, []) if v != NIL]


def _cram_cloud_action(
    iri: str, properties: dict[str, list[str]], designators: _Designators, neem: NeemTriples, warnings: list[str]
) -> Action:
    """One ``cram_cloud_logger`` action (module docstring)."""
    name = value_text(iri)
    kinds = [k for k in _types(designators.index, iri)]
    outcome = _outcome(
        properties.get(KNOWROB + "taskSuccess", []), {"true", "1"}, {"false", "0"}, neem.source, f"action {name}"
    )
    action = Action(name, _one_kind(kinds, f"{neem.source}: action {name}", warnings), outcome)
    action.missing = "" if outcome is not None else "no knowrob:taskSuccess"
    action.failures = [value_text(v) for v in _values(properties, "failure")]
    action.children = properties.get(KNOWROB + "subAction", [])
    starts, ends = _times(properties.get(KNOWROB + "startTime", [])), _times(properties.get(KNOWROB + "endTime", []))
    action.start, action.end = min(starts, default=None), max(ends, default=None)
    contexts = properties.get(KNOWROB + "taskContext", [])
    action.context = contexts[0] if contexts else None
    regions = [r for p in _LOCATION_PROPERTIES for r in _values(properties, p)]
    locations = [d for d in (designators.location(r) for r in regions) if d is not None]
    types = [value_text(v) for v in _values(properties, "objectType")]
    names = [value_text(v) for v in _values(properties, "objectActedOn")]
    at = locations[0] if locations else None
    if at is not None and not types:
        types = [v for k, v in at.properties if k == "FOR" and isinstance(v, str)]
    if at is not None:
        at = Designator("location", tuple((k, v) for k, v in at.properties if k != "FOR"))
    if types or names:
        pairs: list[tuple[str, Value]] = [("TYPE", t) for t in types]
        pairs += [("NAME", n) for n in names]
        if at is not None and at.properties:
            pairs.append(("AT", at))
        action.parameters.append((OBJECT_KEY, Designator("object", tuple(pairs))))
        locations = locations[1:]
    action.parameters += [(LOCATION_KEY, location) for location in locations]
    gear = [(key, value_text(v)) for prop, key in _ACTION_PROPERTIES for v in _values(properties, prop)]
    if gear:
        action.parameters.append((ACTION_KEY, Designator("action", tuple(gear))))
    return action


def _soma_action(
    iri: str, properties: dict[str, list[str]], designators: _Designators, neem: NeemTriples, warnings: list[str]
) -> Action:
    """One KnowRob 2 / SOMA action (module docstring)."""
    index, name = designators.index, value_text(iri)
    tasks = properties.get(DUL + "executesTask", [])
    kinds = sorted({k for task in tasks for k in _types(index, task)})
    outcome = _outcome(
        properties.get(SOMA + "hasExecutionState", []),
        {"executionstate_succeeded"},
        {"executionstate_failed"},
        neem.source,
        f"action {name}",
    )
    action = Action(name, _one_kind(kinds, f"{neem.source}: action {name}", warnings), outcome)
    states = [value_text(v) for v in properties.get(SOMA + "hasExecutionState", [])]
    action.missing = (
        "" if outcome is not None else (f"execution state {states[0]}" if states else "no soma:hasExecutionState")
    )
    action.failures = [value_text(v) for v in _values(properties, "satisfies", DUL)]
    action.children = properties.get(DUL + "hasConstituent", [])
    intervals = [index.get(i, {}) for i in properties.get(DUL + "hasTimeInterval", [])]
    starts = _float([v for i in intervals for v in i.get(SOMA + "hasIntervalBegin", [])])
    ends = _float([v for i in intervals for v in i.get(SOMA + "hasIntervalEnd", [])])
    action.start, action.end = min(starts, default=None), max(ends, default=None)
    task = tasks[0] if tasks else None
    grasps: list[str] = []
    regions: list[str] = []
    for region in _values(properties, "hasRegion", DUL):
        (grasps if designators.is_grasp(region) else regions).append(region)
    locations = [d for d in (designators.location(r) for r in regions) if d is not None]
    things = _values(properties, "hasParticipant", DUL)
    at = locations[0] if locations and things else None
    for thing in things:
        action.parameters.append((OBJECT_KEY, designators.soma_object(thing, iri, task, at)))
    action.parameters += [(LOCATION_KEY, location) for location in (locations if at is None else locations[1:])]
    gear = [("GRASP", kind) for region in grasps for kind in (_types(index, region) or [value_text(region)])]
    if gear:
        action.parameters.append((ACTION_KEY, Designator("action", tuple(gear))))
    return action


def actions_of(index: Index, neem: NeemTriples, warnings: list[str]) -> tuple[str, dict[str, Action]]:
    """Return the NEEM's logger and its action individuals (module docstring)."""
    designators = _Designators(index)
    soma = {
        s
        for s, properties in index.items()
        if DUL + "executesTask" in properties or DUL + "Action" in properties.get(RDF_TYPE, [])
    }
    cram = {
        s
        for s, properties in index.items()
        if KNOWROB + "taskSuccess" in properties or KNOWROB + "taskContext" in properties
    } - soma
    if not soma and not cram:
        raise LogError(
            neem.source,
            "NEEM",
            "no action individual (knowrob:taskSuccess or dul:Action): an ontology without an episode? Nothing learned",
        )
    actions = {}
    for iri in sorted(soma):
        actions[iri] = _soma_action(iri, index[iri], designators, neem, warnings)
    for iri in sorted(cram):
        actions[iri] = _cram_cloud_action(iri, index[iri], designators, neem, warnings)
    for iri in sorted(cram):  # the logger writes a second individual for many actions
        if actions[iri].outcome is not None:
            for copy in index[iri].get(KNOWROB + "equate", []):
                if copy in actions and actions[copy].outcome is None:
                    actions[copy].missing = EQUATE_COPY
    return (SOMA_NEEM if soma else CRAM_CLOUD_LOGGER), actions


def _parents(actions: dict[str, Action], source: str, warnings: list[str]) -> dict[str, str]:
    """Each action's parent; :class:`LogError` on a cycle."""
    candidates: dict[str, list[str]] = {}
    for iri, action in actions.items():
        for child in action.children:
            if child in actions and child != iri:
                candidates.setdefault(child, []).append(iri)
            elif child == iri:
                raise LogError(source, f"action {action.name}", "is its own sub-action; refused")
    parents = {}
    for child, names in sorted(candidates.items()):
        names.sort()
        if len(names) > 1:
            warnings.append(
                f"{source}: action {value_text(child)}: a sub-action of {len(names)} actions; "
                f"learned under {value_text(names[0])}"
            )
        parents[child] = names[0]
    cycle = [value_text(n) for n in find_cycle(parents) or ()]
    if cycle:
        raise LogError(source, f"action {cycle[0]}", f"sub-action cycle {' -> '.join(cycle)}; refused")
    return parents


def _failure(action: Action, parent: Action | None, source: str, warnings: list[str]) -> str:
    names = sorted(set(action.failures))
    if not names:
        return UNNAMED_FAILURE
    if len(names) == 1:
        return names[0]
    shared = [n for n in names if parent is not None and n in parent.failures]
    chosen = shared[0] if len(shared) == 1 else names[0]
    warnings.append(f"{source}: action {action.name}: failed with {len(names)} failures {names}; learned as {chosen}")
    return chosen


def _episode_hash(roots: list[Task], logger: str) -> str:
    """Return the content hash of what is learned from a NEEM: the same in every form."""
    digest = hashlib.sha256(f"NEEM\0{logger}\n".encode())
    stack = list(reversed(roots))
    while stack:
        task = stack.pop()
        line = (task.local_name, task.context, task.start, task.end, task.failure, task.goal_pattern, task.parameters)
        digest.update(repr(line).encode() + b"\n" + str(len(task.children)).encode() + b"\n")
        stack.extend(reversed(task.children))
    return digest.hexdigest()


def read_neem(neem: NeemTriples, dropped: frozenset[str] = frozenset()) -> NeemEpisode:
    """Read the task tree of a NEEM (module docstring).

    ``dropped`` are action types not learned (compared case-insensitively, like
    semrec's contexts).
    """
    warnings: list[str] = []
    logger, actions = actions_of(index_triples(neem), neem, warnings)
    parents = _parents(actions, neem.source, warnings)
    why: dict[str, str] = {}
    for iri, action in actions.items():
        if action.kind is None:
            why[iri] = "no action type"
        elif action.outcome is None:
            why[iri] = action.missing
        elif action.kind.upper() in dropped:
            why[iri] = "dropped context"
    tasks: dict[str, Task] = {}
    for iri, action in actions.items():
        if iri in why:
            continue
        parent = actions.get(parents.get(iri, ""))
        failure = None if action.outcome else _failure(action, parent, neem.source, warnings)
        assert action.kind is not None
        tasks[iri] = Task(
            action.name, action.kind, action.start, action.end, failure=failure, parameters=list(action.parameters)
        )
    recovered = sum(len(set(a.failures)) for iri, a in actions.items() if iri in tasks and a.outcome)
    if recovered:
        warnings.append(f"{neem.source}: {recovered} failure(s) of successful actions (recovered from); not learned")
    roots: list[Task] = []
    for iri, task in tasks.items():
        node = parents.get(iri)
        while node is not None and node not in tasks:
            node = parents.get(node)
        if node is None:
            roots.append(task)
            task.goal_pattern = actions[iri].context
        else:
            tasks[node].children.append(task)
            task.goal_pattern = tasks[node].context
    order = lambda t: (math.inf if t.start is None else t.start, t.local_name)  # noqa: E731
    for task in tasks.values():
        task.children.sort(key=order)
    roots.sort(key=order)
    dropped_counts = Counter((actions[iri].kind or "?", reason) for iri, reason in why.items())
    if not roots:
        reasons = ", ".join(f"{n} {reason}" for reason, n in sorted(Counter(why.values()).items()))
        raise LogError(
            neem.source, "NEEM", f"none of its {len(actions)} actions can be learned ({reasons}); nothing to learn"
        )
    run = run_identity(RawTask(a.name, a.kind or "", start=a.start, end=a.end) for a in actions.values())
    return NeemEpisode(
        neem.source, logger, roots, len(actions), dropped_counts, warnings, run, _episode_hash(roots, logger)
    )
