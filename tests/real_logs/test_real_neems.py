"""NEEMs that CRAM robots wrote after semrec: every public NEEM
learns as one episode; per action type its successes and failures are what a
SPARQL query over the file itself counts; every form of one NEEM gives the
same memory; the memory answers the queries of a plan."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import bson
import pytest
from rdflib import Graph, URIRef

from memory_builder import Memory, learn
from memory_builder.mln_design import NO_FAILURE
from memory_builder.neem_reader import DUL, EQUATE_COPY, KNOWROB, SOMA
from memory_builder.owl_reader import local_name
from queries import RobotMemory, parse_designator

pytestmark = pytest.mark.slow  # the NEEMs take seconds each

CRAM_NEEMS = ("cram-2018-cooccurrence", "cram-2019-1551794276507338", "cram-2019-1558697591164361")
SOMA_NEEM = "soma-2020-pr2-table-setting"
#: actions with an outcome per NEEM, as its README says
WITH_OUTCOME = {CRAM_NEEMS[0]: 86, CRAM_NEEMS[1]: 168, CRAM_NEEMS[2]: 120, SOMA_NEEM: 561}


def _neem_file(reallogs: Path, name: str) -> Path:
    (path,) = sorted(p for p in (reallogs / "neems" / name).iterdir() if p.suffix in (".owl", ".jsonld"))
    return path


def _graph(path: Path) -> Graph:
    return Graph().parse(str(path), format="json-ld" if path.suffix == ".jsonld" else "xml")


CRAM_COUNTS = f"""
PREFIX knowrob: <{KNOWROB}>
PREFIX owl: <http://www.w3.org/2002/07/owl#>
SELECT ?type ?success (COUNT(DISTINCT ?a) AS ?n) WHERE {{
    ?a knowrob:taskSuccess ?success ; a ?type . FILTER (?type != owl:NamedIndividual)
}} GROUP BY ?type ?success"""
SOMA_COUNTS = f"""
PREFIX dul: <{DUL}>
PREFIX soma: <{SOMA}>
PREFIX owl: <http://www.w3.org/2002/07/owl#>
SELECT ?type ?state (COUNT(DISTINCT ?a) AS ?n) WHERE {{
    ?a a dul:Action ; soma:hasExecutionState ?state ; dul:executesTask ?task .
    ?task a ?type . FILTER (?type != owl:NamedIndividual)
}} GROUP BY ?type ?state"""
CRAM_FAILURES = f"""
PREFIX knowrob: <{KNOWROB}>
SELECT ?a ?failure WHERE {{ ?a knowrob:taskSuccess ?s ; knowrob:failure ?failure . FILTER (STR(?s) = "false") }}"""
SOMA_FAILURES = f"""
PREFIX dul: <{DUL}>
PREFIX soma: <{SOMA}>
SELECT ?a ?failure WHERE {{ ?a soma:hasExecutionState soma:ExecutionState_Failed ; dul:satisfies ?failure }}"""


def _expected(graph: Graph, soma: bool) -> Counter:
    """(action type, succeeded) -> actions, counted by SPARQL over the file."""
    found: Counter = Counter()
    for row in graph.query(SOMA_COUNTS if soma else CRAM_COUNTS):
        succeeded = str(row[1]).endswith("Succeeded") if soma else str(row[1]) == "true"
        found[local_name(str(row[0])), succeeded] += int(row[2])
    return found


def _learned(memory: Memory) -> Counter:
    found: Counter = Counter()
    for example, n in memory.examples.items():
        found[example.name, example.failure == NO_FAILURE] += n
    return found


def _failure_text(term) -> str:
    """A failure as the logger wrote it: a relative reference is not under the parser's base."""
    text = str(term)
    return text.rsplit("/", 1)[-1] if text.startswith("file:") else local_name(text) if "#" in text else text


@pytest.fixture(scope="module")
def neem_memories(reallogs, tmp_path_factory):
    """Each public NEEM learned into its own memory, with its learn summary."""
    learned = {}
    for name in (*CRAM_NEEMS, SOMA_NEEM):
        directory = tmp_path_factory.mktemp(name)
        summary = learn([reallogs / "neems" / name], directory / "memory")
        learned[name] = (summary, Memory.open(directory / "memory"))
    return learned


@pytest.mark.parametrize("name", [*CRAM_NEEMS, SOMA_NEEM])
def test_every_public_neem_is_one_episode_with_the_actions_its_readme_counts(neem_memories, name):
    summary, memory = neem_memories[name]
    assert len(summary.learned) == 1 and not summary.failed
    assert summary.tasks == WITH_OUTCOME[name]
    assert sum(memory.examples.values()) == WITH_OUTCOME[name]


@pytest.mark.parametrize("name", [*CRAM_NEEMS, SOMA_NEEM])
def test_per_action_type_the_successes_and_failures_are_what_sparql_counts(reallogs, neem_memories, name):
    summary, memory = neem_memories[name]
    graph = _graph(_neem_file(reallogs, name))
    expected = _expected(graph, soma=name == SOMA_NEEM)
    assert _learned(memory) == expected
    # the actions without an outcome are the ones listed as dropped, with their reason
    dropped = sum(d["actions"] for d in summary.dropped_actions)
    if name == SOMA_NEEM:
        actions = len(
            set(graph.subjects(URIRef("http://www.w3.org/1999/02/22-rdf-syntax-ns#type"), URIRef(DUL + "Action")))
        )
    else:
        actions = len(
            set(graph.subjects(URIRef(KNOWROB + "taskSuccess"))) | set(graph.subjects(URIRef(KNOWROB + "taskContext")))
        )
    assert dropped == actions - sum(expected.values())
    assert {d["reason"] for d in summary.dropped_actions} <= {
        "no knowrob:taskSuccess",
        "no soma:hasExecutionState",
        EQUATE_COPY,
    }


@pytest.mark.parametrize("name", [*CRAM_NEEMS, SOMA_NEEM])
def test_every_failed_action_s_failure_reaches_the_formulas(reallogs, neem_memories, name):
    _, memory = neem_memories[name]
    graph = _graph(_neem_file(reallogs, name))
    names: dict[str, set[str]] = {}
    for row in graph.query(SOMA_FAILURES if name == SOMA_NEEM else CRAM_FAILURES):
        names.setdefault(str(row[0]), set()).add(_failure_text(row[1]))
    assert names, "every public NEEM has failed actions with a failure"
    learned = {example.failure for example in memory.examples}
    text = memory.task_mln.mln_text()
    for action, failures in names.items():
        assert failures & learned, (action, failures)
    for failure in {f for failures in names.values() if len(failures) == 1 for f in failures}:
        assert f'failure(?t,"{failure}")' in text


def test_the_2019_logger_s_cut_short_failure_names_are_kept_as_written(reallogs, tmp_path):
    """In the public files the cut-short names are on successful actions (failures
    recovered from) or beside the full name that propagated; an action that failed
    with one of them alone keeps it as the logger wrote it."""
    owl = _neem_file(reallogs, CRAM_NEEMS[1])
    blocks = owl.read_text().split("\n\n")
    failure = "AM-COMMON-FAILURES:NAVIGATION-POSE-UNREACHABLE"
    at = next(i for i, block in enumerate(blocks) if failure in block and ">true</knowrob:taskSuccess>" in block)
    blocks[at] = blocks[at].replace(">true</knowrob:taskSuccess>", ">false</knowrob:taskSuccess>")
    edited = tmp_path / "edited" / owl.name
    edited.parent.mkdir()
    edited.write_text("\n\n".join(blocks))
    learn([edited], tmp_path / "memory")
    assert failure in {e.failure for e in Memory.open(tmp_path / "memory").examples}


def _serialised(graph: Graph, folder: Path) -> dict[str, Path]:
    """The NEEM as Turtle, RDF/XML and a mongodump of KnowRob 2's triples collection."""
    folder.mkdir(parents=True)
    forms = {"turtle": folder / "turtle" / "neem.ttl", "xml": folder / "rdfxml" / "neem.owl"}
    for form, path in forms.items():
        path.parent.mkdir()
        graph.serialize(destination=str(path), format=form)
    dump = folder / "mongodump" / "neem_1" / "triples.bson"
    dump.parent.mkdir(parents=True)
    with dump.open("wb") as out:
        for s, p, o in graph:
            value = o.toPython() if not isinstance(o, URIRef) else str(o)
            if not isinstance(value, (str, int, float, bool)):
                value = str(o)
            doc = {
                "s": str(s),
                "p": str(p),
                "o": value,
                "graph": "user",
                "scope": {"time": {"since": 0.0, "until": 1e300}},
            }
            out.write(bson.encode(doc))
    forms["mongodump"] = dump.parent
    return forms


def _files(memory: Path) -> dict[str, bytes]:
    files = {p.name: p.read_bytes() for p in sorted(memory.iterdir()) if p.is_file() and p.name != "memory.json"}
    data = json.loads((memory / "memory.json").read_text())
    for record in data["episodes"]:
        record.pop("source")
    files["memory.json without sources"] = json.dumps(data, sort_keys=True).encode()
    return files


def test_one_neem_in_every_form_is_one_memory_and_is_learned_once(reallogs, tmp_path):
    original = _neem_file(reallogs, SOMA_NEEM)
    forms = _serialised(_graph(original), tmp_path / "forms")
    learn([original], tmp_path / "jsonld")
    reference = _files(tmp_path / "jsonld")
    for form, path in forms.items():
        summary = learn([path], tmp_path / form)
        assert len(summary.learned) == 1, (form, summary.failed)
        assert _files(tmp_path / form) == reference, form
    before = _files(tmp_path / "jsonld")
    summary = learn([original, *forms.values()], tmp_path / "jsonld")
    assert summary.learned == [] and len(summary.already_known) == 4
    assert sum("the same episode as" in notice for notice in summary.notices) == 3  # the other forms
    assert _files(tmp_path / "jsonld") == before


def test_neems_and_cram_logs_learned_together_incrementally_equal_batch(reallogs, tmp_path):
    semrec = sorted((reallogs / "semrec").iterdir())[0]
    episodes = [semrec, reallogs / "neems" / CRAM_NEEMS[2], reallogs / "neems" / SOMA_NEEM]
    learn(episodes, tmp_path / "batch")
    for episode in episodes:
        learn([episode], tmp_path / "incremental")
    assert _files(tmp_path / "batch") == _files(tmp_path / "incremental")
    assert (tmp_path / "batch" / "memory.mln").read_bytes() == (tmp_path / "incremental" / "memory.mln").read_bytes()


def test_a_neem_memory_answers_success_expectation_and_completion(neem_memories):
    memory = RobotMemory(neem_memories[CRAM_NEEMS[2]][1].directory)
    bowl = parse_designator("(an object (type BOWL))")
    estimate = memory.success_probability("PickingUpAnObject", "FetchAndDeliver", {"OBJECT": bowl})
    assert estimate.experience and 0.5 < estimate.success <= 1.0
    expected = memory.expected_objects(parse_designator("(a location (on-physical COUNTER-TOP))"))
    assert expected.experience and expected.ranking[0][0] == "BOWL"
    first = next(memory.complete(bowl, "PickingUpAnObject", "FetchAndDeliver", "OBJECT"))
    assert dict(first.designator.flatten())["object.NAME"] == "BOWL-1"
