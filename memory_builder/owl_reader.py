"""The semrec OWL task tree, read with rdflib into raw individuals (log format §1).

Individuals are identified by their local name (the part after ``#``) in any
namespace (§1.2, Q10); tasks are the subjects with a ``taskContext`` literal
(§1.3).  A file that is not well-formed is repaired once (Q4 unescaped ``<``
and ``&`` in literals, Q6 undeclared entities and prefixes) and marked
``repaired``.

Beyond the thesis, the reader keeps what the OWL itself knows about a task
when no designator document is available: the ``goalContext``
literal, and semrec's *annotated parameters* -- plain literals on a task whose
property names are listed by ``knowrob:annotatedParameterType`` (on the task
or on the file's ``AnnotationInformation`` individual), e.g.
``<knowrob:ARM>LEFT</knowrob:ARM>``.  Book-keeping names starting with ``_``
(``_time_created``) are not parameters; a leading ``parameter-`` is not part
of the key (``parameter-OBJECT`` -> ``OBJECT``).  See docs/real-logs.md.
"""

from __future__ import annotations

import hashlib
import logging
import re
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax import handler as sax_handler

from defusedxml.expatreader import DefusedExpatParser
from rdflib import RDF, RDFS, Graph, Literal, URIRef
from rdflib.parser import InputSource, create_input_source
from rdflib.plugins.parsers.rdfxml import ErrorHandler, RDFXMLHandler
from rdflib.term import Node

from . import xml_guard
from .errors import LogError
from .files import NotRegularFile, TooLarge, read_regular
from .xml_guard import check_entities

KNOWROB_NAMESPACES = (
    "http://knowrob.org/kb/knowrob.owl#",
    "http://ias.cs.tum.edu/kb/knowrob.owl#",
    "http://knowrob.org#",
)
#: Task properties that are structure, not designator links (§1.4).
#: Task properties with exactly one value (§1.4).
SINGLE_VALUED = ("taskContext", "goalContext", "taskSuccess", "startTime", "endTime")
STRUCTURE_PROPERTIES = frozenset(
    {
        "subAction",
        "nextAction",
        "previousAction",
        "eventFailure",
        "caughtFailure",
        "startTime",
        "endTime",
        "startTimeSystem",
    }
)
DESIGNATOR_CLASSES = frozenset(
    {"CRAMDesignator", "CRAMActionDesignator", "CRAMObjectDesignator", "CRAMLocationDesignator", "CRAMHumanDesignator"}
)
IGNORED_CLASSES = frozenset({"NamedIndividual", "namedIndividual"})
#: semrec's property for the designators of annotated parameters (log format §1.7); a
#: task whose annotations are literals has them twice, so these links are not looked up
ANNOTATION_LINK = "parameterAnnotation"
DESIGNATOR_ID = re.compile(r"^(action|object|location|human|designator)_[0-9A-Za-z]+$")
KNOWN_ENTITIES = {"knowrob_cram": "http://knowrob.org/kb/knowrob_cram.owl#"}


def local_name(iri: str) -> str:
    """Return the part of an IRI after ``#`` (or after the last ``/``)."""
    return iri.rsplit("#", 1)[-1] if "#" in iri else iri.rsplit("/", 1)[-1]


def parse_time(time_point: str) -> float | None:
    """Seconds of a ``timepoint_<seconds>`` local name; None for ``timepoint_`` (§1.5, Q3)."""
    suffix = time_point.partition("timepoint_")[2]
    try:
        return float(suffix) if suffix else None
    except ValueError:
        return None


@dataclass
class RawTask:
    """A task individual's triples (§1.4), link targets as local names."""

    local_name: str
    context: str
    goal_context: str | None = None
    success: bool | None = None
    start: float | None = None
    end: float | None = None
    sub_actions: list[str] = field(default_factory=list)
    next_actions: list[str] = field(default_factory=list)
    previous_actions: list[str] = field(default_factory=list)
    event_failures: list[str] = field(default_factory=list)
    caught_failures: list[str] = field(default_factory=list)
    #: ``(property local name, designator ID)``, e.g. ``("designator", "action_…")``.
    designator_links: list[tuple[str, str]] = field(default_factory=list)
    #: annotated parameters ``(key, text)`` in file order of their names, e.g. ``("ARM", "LEFT")``
    annotations: list[tuple[str, str]] = field(default_factory=list)


@dataclass
class RawFailure:
    """A failure individual (§1.6); several labels if merged (Q8)."""

    local_name: str
    labels: list[str] = field(default_factory=list)
    classes: list[str] = field(default_factory=list)


@dataclass
class OwlLog:
    """Everything the task tree needs from one OWL file."""

    path: str
    tasks: dict[str, RawTask]
    failures: dict[str, RawFailure]
    designators: set[str]
    warnings: list[str] = field(default_factory=list)
    repaired: bool = False
    #: what the file looks like, for telling look-alike formats apart (:mod:`format_check`):
    #: individuals per class, and the namespaces of classes and typed individuals
    classes: dict[str, int] = field(default_factory=dict)
    namespaces: set[str] = field(default_factory=set)
    #: SHA-256 of the bytes read (the episode's content hash starts from it)
    digest: Any = None
    #: the parsed triples (a NEEM in RDF/XML is read from them: :mod:`neem_reader`)
    graph: Any = None


_LITERAL_START = re.compile(r"<([\w.-]+:[\w.-]+)\b[^<>]*?rdf:datatype=\"[^\"]*\"[^<>]*>")
_BARE_AMPERSAND = re.compile(r"&(?!(?:#[0-9]+|#x[0-9A-Fa-f]+|[A-Za-z_][\w.-]*);)")
_CLOSING = re.compile(r"</([\w.-]+:[\w.-]+)\s*>")


def _escape_literals(text: str) -> str:
    """Q4: escape ``&`` and ``<`` in the body of each literal element.

    A body ends at its closing tag, looked for only up to the next literal's
    start tag, so the work is linear in the text whatever is unclosed.
    """
    starts = list(_LITERAL_START.finditer(text))
    out, done = [], 0
    for i, start in enumerate(starts):
        if start.start() < done:
            continue
        limit = starts[i + 1].start() if i + 1 < len(starts) else len(text)
        closing = next((m for m in _CLOSING.finditer(text, start.end(), limit) if m.group(1) == start.group(1)), None)
        if closing is None:
            continue
        body = _BARE_AMPERSAND.sub("&amp;", text[start.end() : closing.start()]).replace("<", "&lt;")
        out += [text[done : start.end()], body]
        done = closing.start()
    return "".join(out) + text[done:]


def repair_xml(text: str) -> str:
    """Q4: escape ``&``/``<`` inside literal elements; Q6: declare entities and prefixes used but not declared.

    The undeclared ones get placeholder IRIs.
    """
    text = _escape_literals(text)
    declared = set(re.findall(r"<!ENTITY\s+([\w.-]+)", text))
    builtin = {"amp", "lt", "gt", "quot", "apos"}
    missing = sorted(set(re.findall(r"&([A-Za-z_][\w.-]*);", text)) - declared - builtin)
    bound = set(re.findall(r"xmlns:([\w.-]+)=", text)) | {"xml"}
    unbound = sorted(set(re.findall(r"</?([A-Za-z_][\w.-]*):[\w.-]+", text)) - bound)
    iri = lambda name: KNOWN_ENTITIES.get(name, f"urn:semrec-undeclared:{name}#")  # noqa: E731
    if missing:
        entities = "".join(f'\n    <!ENTITY {name} "{iri(name)}">' for name in missing)
        if "<!DOCTYPE" in text:
            text = re.sub(r"(<!DOCTYPE\s+[\w:]+\s*\[)", lambda m: m.group(1) + entities, text, count=1)
        else:
            text = re.sub(
                r"(<\?xml[^>]*\?>)", lambda m: m.group(1) + f"\n<!DOCTYPE rdf:RDF [{entities}\n]>", text, count=1
            )
    if unbound:
        xmlns = "".join(f' xmlns:{name}="{iri(name)}"' for name in unbound)
        text = re.sub(r"<rdf:RDF\b", lambda m: m.group(0) + xmlns, text, count=1)
    return text


class _Triples(Graph):
    """rdflib's parse target, keeping the triples in a list.

    :func:`read_owl` walks them once, so the indexed store rdflib fills by
    default (about a tenth of the parse) is not needed.
    """

    def __init__(self) -> None:
        super().__init__()
        self.collected: list[tuple] = []

    def add(self, triple):  # the parser's only write
        self.collected.append(triple)
        return self

    def __iter__(self):
        return iter(dict.fromkeys(self.collected))  # a graph is a set of triples


class _Handler(RDFXMLHandler):
    """rdflib's RDF/XML handler, remembering the IRIs it made absolute.

    A semrec file names the same few hundred IRIs (its classes, properties and
    individuals) over and over, and ``urljoin`` was a third of the parse.
    The result is a function of the base and the reference alone.
    """

    def reset(self) -> None:
        super().reset()
        self._absolute: dict[tuple[str, str], URIRef] = {}

    def absolutize(self, uri: str) -> URIRef:
        key = (self.current.base, uri)
        found = self._absolute.get(key)
        if found is None:
            if len(self._absolute) > 100_000:  # every individual has its own IRI: keep the cache small
                self._absolute.clear()
            found = self._absolute[key] = super().absolutize(uri)
        return found


@contextmanager
def quiet_rdflib() -> Iterator[None]:
    """Hold back rdflib's warnings about IRIs it cannot serialise while a file is parsed.

    rdflib logs a warning for every IRI it cannot serialise (a relative
    reference such as ``(:BOTTOM :TOP)``); read, not serialised, they are no
    problem.
    """
    term_logger = logging.getLogger("rdflib.term")
    level = term_logger.level
    term_logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        term_logger.setLevel(level)


def _rdf_xml(source: InputSource) -> _Triples:
    """Parse ``source`` with rdflib's RDF/XML parser driven by defusedxml's hardened expat reader.

    That is rdflib's own ``create_parser`` with another reader (:mod:`xml_guard`).
    """
    graph = _Triples()
    reader = DefusedExpatParser(forbid_dtd=False, forbid_entities=False, forbid_external=True)
    reader.start_namespace_decl("xml", "http://www.w3.org/XML/1998/namespace")
    reader.setFeature(sax_handler.feature_namespaces, 1)
    content = _Handler(graph)
    # the handler only keeps it and asks it for getPublicId/getSystemId, which an InputSource
    # has; rdflib's own create_parser passes one too (with the same ignore)
    content.setDocumentLocator(source)  # type: ignore[arg-type]
    reader.setContentHandler(content)
    reader.setErrorHandler(ErrorHandler())
    try:
        with quiet_rdflib():
            reader.parse(source)
    finally:
        source.close()
    return graph


def episode_bytes(path: Path) -> bytes:
    """Return the bytes of an episode file; :class:`LogError` for anything but a regular file small enough.

    The file is read as a regular file of at most
    :data:`~memory_builder.xml_guard.MAX_OWL_BYTES` bytes (:mod:`memory_builder.files`).
    """
    try:
        return read_regular(path, xml_guard.MAX_OWL_BYTES)
    except TooLarge as exc:
        raise LogError(
            path, "file", f"more than the limit of {xml_guard.MAX_OWL_BYTES:,} bytes for one episode"
        ) from exc
    except NotRegularFile as exc:
        raise LogError(path, "file", str(exc).removeprefix(f"{path}: ")) from exc
    except OSError as exc:
        raise LogError(path, "file", f"cannot read ({exc})") from exc


def _parse(path: Path) -> tuple[Graph, bool, Any]:
    """Return the file's graph, whether it had to be repaired, and the SHA-256 of its bytes.

    The file is read once, as a regular file of at most
    :data:`~memory_builder.xml_guard.MAX_OWL_BYTES` bytes read
    (:mod:`memory_builder.files`), and parsed from those bytes with the
    file's own URI as base, as rdflib would give it.
    """
    data = episode_bytes(path)
    check_entities(data, path)
    digest = hashlib.sha256(data)
    try:
        source = create_input_source(data=data, format="xml", publicID=path.absolute().as_uri())
        return _rdf_xml(source), False, digest
    except Exception as first:  # rdflib raises SAX, rdflib and value errors alike
        try:
            text = repair_xml(data.decode("utf-8", errors="replace"))
            check_entities(text.encode("utf-8"), path)
            return (
                _rdf_xml(create_input_source(data=text, format="xml", publicID="http://knowrob.org/kb/cram_log.owl")),
                True,
                digest,
            )
        except LogError:
            raise
        except Exception:
            where = first.getLineNumber() if hasattr(first, "getLineNumber") else None
            element = f"line {where}" if where else "RDF/XML"
            raise LogError(path, element, f"not a readable OWL file ({type(first).__name__}: {first})") from first


def _knowrob(predicate: Node) -> str | None:
    text = str(predicate)
    for ns in KNOWROB_NAMESPACES:
        if text.startswith(ns):
            return text[len(ns) :]
    return None


def _namespace(iri: str) -> str:
    return iri.rsplit("#", 1)[0] + "#" if "#" in iri else iri.rsplit("/", 1)[0] + "/"


def _annotation_key(name: str) -> str:
    return name[len("parameter-") :] if name.startswith("parameter-") and len(name) > 10 else name


def _annotations(triples, listed: set[str]) -> list[tuple[str, str]]:
    """Return the task's annotated parameters (module docstring), sorted by key and value."""
    names = {str(o) for prop, _, o in triples if prop == "annotatedParameterType" and isinstance(o, Literal)}
    names = {n for n in names | listed if n and not n.startswith("_")}
    found = [(_annotation_key(prop), str(o)) for prop, _, o in triples if prop in names and isinstance(o, Literal)]
    return sorted(set(found))


def _check_single_values(path: Path, name: str, triples) -> None:
    """Check that a task has one context, goal context, success flag, start and end.

    Two different ones mean two individuals were merged (a duplicated ID).
    """
    for prop in SINGLE_VALUED:
        values = sorted({str(o) for p, _, o in triples if p == prop})
        if len(values) > 1:
            shown = ", ".join(repr(v[:60]) for v in values[:3])
            raise LogError(
                path,
                f"task {name}",
                f"{len(values)} different {prop} values ({shown}): two individuals with one ID?; refused",
            )


#: link properties of a task -> the RawTask list their targets go to (§1.4)
_TASK_LINKS = {
    "subAction": "sub_actions",
    "nextAction": "next_actions",
    "previousAction": "previous_actions",
    "eventFailure": "event_failures",
    "caughtFailure": "caught_failures",
}

Triples = list[tuple[str | None, Node, Node]]


def _by_subject(graph) -> tuple[dict[str, Triples], dict[str, set[str]], dict[str, int], set[str]]:
    """Return the triples and classes of each named subject, the individuals per class and the namespaces.

    The triples are (knowrob local name, predicate, object); the namespaces are
    those of classes and typed individuals.
    """
    by_subject: dict[str, Triples] = {}
    classes: dict[str, set[str]] = {}
    class_counts: dict[str, int] = {}
    namespaces: set[str] = set()
    rdf_type = RDF.type
    for s, p, o in graph:
        if not isinstance(s, URIRef):
            continue
        name = local_name(str(s))
        if p != rdf_type:
            by_subject.setdefault(name, []).append((_knowrob(p), p, o))
        elif isinstance(o, URIRef) and local_name(str(o)) not in IGNORED_CLASSES:
            cls = local_name(str(o))
            classes.setdefault(name, set()).add(cls)
            class_counts[cls] = class_counts.get(cls, 0) + 1
            namespaces.update((_namespace(str(o)), _namespace(str(s))))
    return by_subject, classes, class_counts, namespaces


def _fill_task(
    task: RawTask, triples: Triples, tasks: dict[str, RawTask], objects: dict[str, str], designators: set[str]
) -> None:
    """Fill in a task's literals, times, links and designator links from its triples (§1.4-1.7)."""
    for prop, predicate, o in sorted(triples, key=lambda t: (str(t[1]), str(t[2]))):
        if isinstance(o, Literal):
            if prop == "goalContext":
                task.goal_context = str(o)
            elif prop == "taskSuccess":
                task.success = str(o).strip().lower() == "true"
            continue
        target = local_name(str(o))
        if prop in ("startTime", "endTime"):
            if getattr(task, prop[:-4]) is None:
                setattr(task, prop[:-4], parse_time(target))
        elif prop in _TASK_LINKS:
            getattr(task, _TASK_LINKS[prop]).append(target)
        elif prop in STRUCTURE_PROPERTIES or target in tasks or (prop == ANNOTATION_LINK and task.annotations):
            continue  # structure, links to tasks, and annotations (read from the task's literals)
        elif target in objects:
            task.designator_links.append((local_name(str(predicate)), objects[target]))
        elif DESIGNATOR_ID.match(target) or target in designators:
            task.designator_links.append((local_name(str(predicate)), target))


def read_owl(path: str | Path) -> OwlLog:
    """Read one semrec OWL file (log format §1); raises :class:`LogError` if unreadable."""
    path = Path(path)
    graph, repaired, digest = _parse(path)
    by_subject, classes, class_counts, namespaces = _by_subject(graph)
    tasks: dict[str, RawTask] = {}
    for name in sorted(by_subject):
        if any(prop == "taskContext" and isinstance(o, Literal) for prop, _, o in by_subject[name]):
            _check_single_values(path, name, by_subject[name])
            tasks[name] = RawTask(name, next(str(o) for prop, _, o in by_subject[name] if prop == "taskContext"))
    designators = {n for n, c in classes.items() if c & DESIGNATOR_CLASSES}
    objects = {
        n: local_name(str(o))
        for n, triples in by_subject.items()
        if n not in tasks
        for prop, _, o in triples
        if prop == "designator" and isinstance(o, URIRef)
    }
    listed = {
        str(o)
        for n, c in classes.items()
        if "AnnotationInformation" in c
        for prop, _, o in by_subject.get(n, [])
        if prop == "annotatedParameterType"
    }
    failures: dict[str, RawFailure] = {}
    log = OwlLog(
        str(path),
        tasks,
        failures,
        designators,
        repaired=repaired,
        classes=class_counts,
        namespaces=namespaces,
        digest=digest,
        graph=graph,
    )
    if repaired:
        log.warnings.append(f"{path}: not well-formed; read after repair (Q4/Q6)")
    for name, task in tasks.items():
        task.annotations = _annotations(by_subject[name], listed)
        _fill_task(task, by_subject[name], tasks, objects, designators)
    for name in sorted({f for t in tasks.values() for f in t.event_failures}):
        triples = by_subject.get(name, [])
        failures[name] = RawFailure(
            name, sorted(str(o) for _, p, o in triples if p == RDFS.label), sorted(classes.get(name, ()))
        )
    if designators and not any(t.designator_links for t in tasks.values()):
        log.warnings.append(f"{path}: no designator links (Q11); tasks are learned without designators")
    return log
