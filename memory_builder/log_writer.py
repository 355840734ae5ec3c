"""Writing episodes in the CRAM log format (the inverse of the readers; log format §1, §2).

For tests and the simulation: build an episode in memory, then write a folder
with ``log.owl`` (semrec-style RDF/XML, log format §1.1/§1.9), ``logged_designators.bson``
(mongodump) and ``logged_designators.json`` (mongoexport relaxed JSON)::

    ep = Episode(seed=0)
    goal = ep.begin_task("GOAL-ACHIEVE", start=10.0, goal_pattern=[["OBJECT-IN-HAND", "?OBJ"]],
                         parameters={"?OBJ": mug})          # task-details designator
    grasp = ep.begin_task("GOAL-PERFORM", start=11.0, parent=goal)
    ep.attach(grasp, action, role="designator")            # role = OWL property local name
    ep.fail(grasp, "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE", time=12.0)
    ep.catch(goal, grasp)                                  # caughtFailure on the handler
    ep.annotate(grasp, "ARM", "LEFT")                       # semrec's annotated parameter
    ep.end_task(grasp, end=12.5)
    ep.end_task(goal, end=20.0, success=True)
    ep.write(folder)

* ``goal_pattern`` is the goal's argument list (items are atoms or nested
  lists): ``[["OBJECT-IN-HAND", "?OBJ"]]`` for ``(achieve (object-in-hand ?obj))``,
  ``["A", "?OBJ-DESIG"]`` for ``(perceive-object a ?obj-desig)``; its atoms
  joined by spaces are the goal pattern string.
* ``parameters`` maps variables to :class:`Designator`, :class:`PoseStamped`
  or text values; they are written in the empty-key form of §2.4-2.6 (nested
  designators as pair documents with ``_DESIGNATOR_TYPE`` and
  ``_DESIGNATOR_MEMORY_ADDRESS``), or keyed with ``keyed_parameters=True``.
* ``attach(..., poses={"POSE": PoseStamped(...)})`` adds pose stamped
  documents to an attached (keyed) designator; ``begin_task(...,
  poses={"?OBJ": {"POSE": PoseStamped(...)}})`` adds them to a goal parameter
  designator (a perception result carries its pose so).
* ``annotate(task, name, value)`` writes an annotated parameter as semrec
  does: a plain literal ``<knowrob:NAME>value</knowrob:NAME>`` on the task,
  ``annotatedParameterType`` entries for it and its ``_time_created``, and a
  ``parameterAnnotation`` link to a designator individual that has no
  document; the file's ``AnnotationInformation`` lists every name.
* Tasks without ``end_task`` get the empty end time point ``timepoint_`` (Q3).

Deterministic: IDs (16 / 14 alphanumerics), ObjectIds and memory addresses
come from ``random.Random(seed)``, times are given by the caller, so equal
inputs give byte-identical files.
"""

from __future__ import annotations

import json
import random
import re
import string
import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import bson
from bson.objectid import ObjectId
from bson.raw_bson import RawBSONDocument

from .designator import Designator
from .designator_reader import Pairs

ALNUM = string.ascii_letters + string.digits
KNOWROB = "http://knowrob.org/kb/knowrob.owl#"
LOG = "http://knowrob.org/kb/cram_log.owl#"
ENTITIES = (
    ("owl", "http://www.w3.org/2002/07/owl#"),
    ("xsd", "http://www.w3.org/2001/XMLSchema#"),
    ("knowrob", KNOWROB),
    ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
    ("rdf", "http://www.w3.org/1999/02/22-rdf-syntax-ns#"),
    ("log", LOG),
)
TASK_CLASSES = {
    "GOAL-ACHIEVE": "CRAMAchieve",
    "GOAL-PERCEIVE-OBJECT": "CRAMPerceive",
    "GOAL-PERFORM": "CRAMPerform",
    "GOAL-MONITOR-ACTION": "CRAMMonitor",
    "WITH-DESIGNATORS": "WithDesignators",
    "WITH-FAILURE-HANDLING": "WithFailureHandling",
    "UIMA-PERCEIVE": "UIMAPerception",
    "AT-LOCATION": "AtLocation",
    "PERFORM-ACTION-DESIGNATOR": "PerformActionDesignator",
}
RECORDED = datetime(2023, 11, 14, 22, 13, 30, tzinfo=UTC)
_XML_NAME = re.compile(r"[A-Za-z_][\w.-]*")


@dataclass(frozen=True)
class PoseStamped:
    """A pose stamped value: frame, position (x, y, z), orientation (x, y, z, w)."""

    frame: str
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def document(self) -> Pairs:
        """Return the pose stamped as a document: a header naming the frame, and the pose."""
        return Pairs(
            [
                ("header", Pairs([("seq", 0), ("stamp", datetime(1970, 1, 1, tzinfo=UTC)), ("frame_id", self.frame)])),
                (
                    "pose",
                    Pairs(
                        [
                            ("position", Pairs(zip("xyz", map(float, self.position)))),
                            ("orientation", Pairs(zip("xyzw", map(float, self.orientation)))),
                        ]
                    ),
                ),
            ]
        )


ParameterValue = Designator | PoseStamped | str


@dataclass
class _Task:
    ident: str
    context: str
    start: float
    parent: str | None
    goal_context: str | None = None
    end: float | None = None
    success: bool = True
    children: list[str] = field(default_factory=list)
    links: list[tuple[str, str]] = field(default_factory=list)
    failures: list[tuple[str, str, float]] = field(default_factory=list)
    caught: list[str] = field(default_factory=list)
    annotations: list[tuple[str, str, str]] = field(default_factory=list)  # name, value, designator ID


def _time_point(seconds: float | None) -> str:
    return "timepoint_" if seconds is None else f"timepoint_{seconds:.3f}"


class Episode:
    """One plan execution being written (see the module docstring)."""

    def __init__(self, seed: int = 0, experiment: str = "robot-memory episode") -> None:
        self._rng = random.Random(seed)
        self.experiment = experiment
        self.tasks: dict[str, _Task] = {}
        self.roots: list[str] = []
        self.documents: list[Pairs] = []
        self._designator_ids: list[str] = []

    # -- ids -----------------------------------------------------------------
    def _alnum(self, n: int) -> str:
        return "".join(self._rng.choice(ALNUM) for _ in range(n))

    def _address(self) -> str:
        return str(self._rng.randrange(10**10, 10**11))

    # -- building ------------------------------------------------------------
    def begin_task(
        self,
        context: str,
        start: float,
        parent: str | None = None,
        goal_pattern: list | None = None,
        parameters: Mapping[str, ParameterValue] | None = None,
        keyed_parameters: bool = False,
        poses: dict[str, dict[str, PoseStamped]] | None = None,
    ) -> str:
        """Start a plan context; with ``goal_pattern`` a task-details designator is attached."""
        ident = f"{TASK_CLASSES.get(context, 'CRAMAction')}_{self._alnum(16)}"
        task = _Task(ident, context, start, parent)
        self.tasks[ident] = task
        (self.tasks[parent].children if parent else self.roots).append(ident)
        if goal_pattern is not None:
            atoms = " ".join(_atoms(goal_pattern))
            if context == "GOAL-ACHIEVE":
                task.goal_context = f"({atoms})"
            params, extra = parameters or {}, poses or {}
            if keyed_parameters:
                encoded = Pairs((k, self._keyed_value(v, extra.get(k, {}))) for k, v in params.items())
            else:
                encoded = Pairs(
                    ("", Pairs([("", k), ("", self._list_value(v, extra.get(k, {})))])) for k, v in params.items()
                )
            name = context[5:] if context.startswith("GOAL-") else context
            description = [
                ("NAME", name),
                ("PATTERN", _list(goal_pattern)),
                ("PARAMETERS", encoded),
                ("BODY-CODE", Pairs([("", Pairs([("", "PROGN")]))])),
            ]
            self._add_document(task, "designator", "action", description, "task-details")
        return ident

    def attach(
        self, task: str, designator: Designator, role: str = "designator", poses: dict[str, PoseStamped] | None = None
    ) -> str:
        """Attach a (keyed) designator document under the OWL property ``role``."""
        description = [(k, self._keyed_value(v)) for k, v in designator.properties]
        description += [(k, p.document()) for k, p in (poses or {}).items()]
        return self._add_document(self.tasks[task], role, designator.kind, description, None)

    def fail(self, task: str, label: str, time: float, failure_class: str = "CRAMFailure") -> None:
        """Record a failure raised while ``task`` was innermost (eventFailure, taskSuccess false)."""
        self.tasks[task].failures.append((label, failure_class, time))

    def catch(self, handler: str, failed_task: str) -> None:
        """Record that ``handler`` caught the latest failure of ``failed_task`` (caughtFailure)."""
        index = max(len(self.tasks[failed_task].failures) - 1, 0)
        self.tasks[handler].caught.append(f"{failed_task}_failure_{index}")

    def annotate(self, task: str, name: str, value: str) -> None:
        """Record an annotated parameter ``name = value`` of ``task`` (module docstring)."""
        if not _XML_NAME.fullmatch(name):
            raise ValueError(f"an annotated parameter's name must be an XML name, not {name!r}")
        ident = f"object_{self._alnum(14)}"
        self.tasks[task].annotations.append((name, str(value), ident))
        self._designator_ids.append(ident)

    def end_task(self, task: str, end: float, success: bool = True) -> None:
        """Record when ``task`` ended and whether it succeeded."""
        self.tasks[task].end, self.tasks[task].success = end, success

    # -- documents -----------------------------------------------------------
    def _add_document(self, task: _Task, role: str, kind: str, description: list, annotation: str | None) -> str:
        ident = f"{kind if kind in ('action', 'object', 'location', 'human') else 'designator'}_{self._alnum(14)}"
        meta = [("_time_created", f"{task.start:.3f}"), ("_id", ident)]
        if annotation:
            meta.append(("_annotation", annotation))
        meta.append(("_designator_type", kind))
        oid = ObjectId(bytes(self._rng.getrandbits(8) for _ in range(12)))
        self.documents.append(
            Pairs(
                [
                    ("_id", oid),
                    ("designator", Pairs(description + meta)),
                    ("__recorded", RECORDED),
                    ("__topic", "/logged_designators"),
                ]
            )
        )
        task.links.append((role, ident))
        self._designator_ids.append(ident)
        return ident

    def _keyed_value(self, value: ParameterValue, poses: dict[str, PoseStamped] | None = None) -> Any:
        if isinstance(value, Designator):
            return Pairs(
                [(k, self._keyed_value(v)) for k, v in value.properties]
                + [(k, pose.document()) for k, pose in (poses or {}).items()]
                + [("_DESIGNATOR_TYPE", value.kind.upper()), ("_DESIGNATOR_MEMORY_ADDRESS", self._address())]
            )
        return value.document() if isinstance(value, PoseStamped) else value

    def _list_value(self, value: ParameterValue, poses: dict[str, PoseStamped] | None = None) -> Any:
        if isinstance(value, Designator):
            pairs = [(k, self._list_value(v)) for k, v in value.properties]
            pairs += [(k, pose.document()) for k, pose in (poses or {}).items()]
            pairs += [("_DESIGNATOR_TYPE", value.kind.upper()), ("_DESIGNATOR_MEMORY_ADDRESS", self._address())]
            return Pairs(("", Pairs([("", k), ("", v)])) for k, v in pairs)
        return value.document() if isinstance(value, PoseStamped) else value

    # -- output --------------------------------------------------------------
    def owl_text(self) -> str:
        """Return the OWL task tree as semrec writes it (entities, owl:NamedIndividual)."""
        out = ['<?xml version="1.0" encoding="utf-8"?>', "<!DOCTYPE rdf:RDF ["]
        out += [f'    <!ENTITY {p} "{iri}">' for p, iri in ENTITIES]
        out += ["]>", f'<rdf:RDF xmlns="{LOG}"', '     xml:base="http://knowrob.org/kb/cram_log.owl"']
        out += [f'     xmlns:{p}="{iri}"' for p, iri in ENTITIES]
        out[-1] += ">"
        out += [
            '    <owl:Ontology rdf:about="http://knowrob.org/kb/cram_log.owl">',
            '        <owl:imports rdf:resource="package://knowrob_common/owl/knowrob.owl"/>',
            "    </owl:Ontology>",
        ]
        times: set[str] = set()

        def individual(ident: str, cls: str, body: list[str]) -> None:
            out.append(f'    <owl:NamedIndividual rdf:about="&log;{ident}">')
            out.append(f'        <rdf:type rdf:resource="&knowrob;{cls}"/>')
            out.extend("        " + line for line in body)
            out.append("    </owl:NamedIndividual>")

        def link(prop: str, target: str) -> str:
            if target.startswith("timepoint_"):
                times.add(target)
            return f'<knowrob:{prop} rdf:resource="&log;{target}"/>'

        def literal(prop: str, text: str, kind: str = "string") -> str:
            return f'<knowrob:{prop} rdf:datatype="&xsd;{kind}">{escape(text)}</knowrob:{prop}>'

        failures: list[tuple[str, list[tuple[str, str, float]]]] = []
        for ident in self._post_order():
            task = self.tasks[ident]
            siblings = self.tasks[task.parent].children if task.parent else self.roots
            position = siblings.index(ident)
            body = [
                literal("taskContext", task.context),
                literal("taskSuccess", "false" if task.failures or not task.success else "true", "boolean"),
                link("startTime", _time_point(task.start)),
                link("endTime", _time_point(task.end)),
            ]
            if task.goal_context:
                body.append(literal("goalContext", task.goal_context))
            body += [link("subAction", child) for child in task.children]
            if position > 0:
                body.append(link("previousAction", siblings[position - 1]))
            if position + 1 < len(siblings):
                body.append(link("nextAction", siblings[position + 1]))
            if task.failures:
                body.append(link("eventFailure", f"{ident}_failure_0"))
                failures.append((f"{ident}_failure_0", task.failures))
            body += [link("caughtFailure", caught) for caught in task.caught]
            body += [link(role, target) for role, target in task.links]
            for name, value, designator in task.annotations:
                body += [
                    f"<knowrob:{name}>{escape(value)}</knowrob:{name}>",
                    literal("annotatedParameterType", name),
                    f"<knowrob:_time_created>{task.start:.3f}</knowrob:_time_created>",
                    literal("annotatedParameterType", "_time_created"),
                    link("parameterAnnotation", designator),
                ]
            individual(ident, TASK_CLASSES.get(task.context, "CRAMAction"), body)
        for ident in self._designator_ids:
            individual(ident, "CRAMDesignator", [])
        for ident, entries in failures:  # Q8: several failures merge into one individual
            body = [f'<rdfs:label rdf:datatype="&xsd;string">{escape(label)}</rdfs:label>' for label, _, _ in entries]
            body += [link("startTime", _time_point(time)) for _, _, time in entries]
            individual(ident, entries[0][1], body)
        starts = [t.start for t in self.tasks.values()]
        ends = [t.end for t in self.tasks.values() if t.end is not None]
        experiment = [link("subAction", root) for root in self.roots]
        experiment += [
            link("startTime", _time_point(min(starts, default=None))),
            link("endTime", _time_point(max(ends, default=None))),
            literal("experimentName", self.experiment),
        ]
        for time in sorted(times):
            individual(time, "TimePoint", [])
        individual(f"RobotExperiment_{self._alnum(16)}", "RobotExperiment", experiment)
        names = sorted({name for t in self.tasks.values() for name, _, _ in t.annotations})
        if names:
            individual(
                f"AnnotationInformation_{self._alnum(16)}",
                "AnnotationInformation",
                [literal("annotatedParameterType", n) for n in names + ["_time_created"]],
            )
        out.append("</rdf:RDF>")
        return "\n".join(out) + "\n"

    def _post_order(self) -> list[str]:
        order: list[str] = []

        def visit(ident: str) -> None:
            for child in self.tasks[ident].children:
                visit(child)
            order.append(ident)

        for root in self.roots:
            visit(root)
        return order

    def bson_bytes(self) -> bytes:
        """Return the documents as a mongodump file (duplicate keys kept)."""
        return b"".join(encode_bson(doc) for doc in self.documents)

    def json_text(self) -> str:
        """Return the documents as mongoexport relaxed Extended JSON, one per line."""
        return "".join(encode_json(doc) + "\n" for doc in self.documents)

    def write(
        self, folder: str | Path, *, owl_name: str = "log.owl", bson_file: bool = True, json_file: bool = True
    ) -> Path:
        """Write the episode folder; returns the OWL file's path."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        owl_text = self.owl_text()  # first: it draws the experiment ID from the generator
        (folder / owl_name).write_text(owl_text, encoding="utf-8")
        if bson_file:
            (folder / "logged_designators.bson").write_bytes(self.bson_bytes())
        if json_file:
            (folder / "logged_designators.json").write_text(self.json_text(), encoding="utf-8")
        return folder / owl_name


@dataclass
class Goal:
    """One executed goal for :func:`write_goals`: context, pattern, parameters, and the failure label if it failed.

    The failure is caught by a surrounding handler.
    """

    pattern: list
    parameters: dict
    failure: str | None = None
    context: str = "GOAL-ACHIEVE"
    #: pose stamped properties per parameter, e.g. ``{"?OBJ": {"POSE": PoseStamped("map")}}``
    poses: dict = field(default_factory=dict)


def write_goals(folder: str | Path, goals: list[Goal], seed: int = 0) -> Path:
    """Write an episode of consecutive goals into ``folder`` and return its path.

    Each goal is under a ``WITH-FAILURE-HANDLING`` that catches its failure (so
    that log format §5.6 attributes it to the goal).
    """
    ep = Episode(seed=seed)
    t = 0.0
    for goal in goals:
        handler = ep.begin_task("WITH-FAILURE-HANDLING", start=t)
        task = ep.begin_task(
            goal.context,
            start=t + 0.1,
            parent=handler,
            goal_pattern=goal.pattern,
            parameters=goal.parameters,
            poses=goal.poses,
        )
        if goal.failure:
            ep.fail(task, goal.failure, time=t + 0.5)
            ep.catch(handler, task)
        ep.end_task(task, end=t + 0.8, success=goal.failure is None)
        ep.end_task(handler, end=t + 0.9)
        t += 1.0
    return ep.write(folder)


def _atoms(pattern: Any) -> list[str]:
    if isinstance(pattern, (list, tuple)):
        return [atom for item in pattern for atom in _atoms(item)]
    return [str(pattern)]


def _list(pattern: Any) -> Any:
    if isinstance(pattern, (list, tuple)):
        return Pairs(("", _list(item)) for item in pattern)
    return pattern


def encode_bson(doc: Pairs) -> bytes:
    """Return BSON for a :class:`Pairs` document, element by element.

    pymongo's encoder would look keys up and lose repeated ones.
    """
    elements = []
    for key, value in doc.pairs:
        if isinstance(value, Pairs):
            value = RawBSONDocument(encode_bson(value))
        elements.append(bson.encode({key: value})[4:-1])
    body = b"".join(elements)
    return struct.pack("<i", len(body) + 5) + body + b"\x00"


def encode_json(value: Any) -> str:
    """Relaxed Extended JSON (mongoexport >= 4.2) with repeated keys kept."""
    if isinstance(value, Pairs):
        return "{" + ", ".join(f"{json.dumps(k, ensure_ascii=False)}: {encode_json(v)}" for k, v in value.pairs) + "}"
    if isinstance(value, ObjectId):
        return json.dumps({"$oid": str(value)})
    if isinstance(value, datetime):
        return json.dumps({"$date": value.astimezone(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")})
    return json.dumps(value, ensure_ascii=False)
