"""OWL and designator readers, task tree and normalisation on hand-written logs
(log-format.md §1-§5, quirks Q2, Q4, Q6, Q7, Q8, Q11, Q17)."""

from __future__ import annotations

import pytest

from memory_builder.designator import Designator
from memory_builder.designator_reader import Pairs, index_documents, read_bson, read_json_lines
from memory_builder.documents import extract_designator, fold_parameters, goal_pattern
from memory_builder.episodes import EpisodeSource, read_episode
from memory_builder.errors import LogError
from memory_builder.log_writer import encode_bson
from memory_builder.normalise import normalise_designator, normalise_text
from memory_builder.owl_reader import read_owl
from memory_builder.task_tree import build_tree, iter_tasks
from tests.helpers.log_samples import CURRENT, GOAL_DOC, GRASP_DOCS, OLD, generated_episode, owl_1_9, write_raw_episode

EXPECTED_MUG = Designator(
    "object", (("TYPE", "MUG"), ("AT", Designator("location", (("ON", "Cupboard"), ("NAME", "kitchen_sink_block")))))
)


def _tree(tmp_path, owl_text):
    path = tmp_path / "log.owl"
    path.write_text(owl_text, encoding="utf-8")
    log = read_owl(path)
    return log, build_tree(log)


@pytest.mark.parametrize(
    "namespaces, element, link_ns",
    [
        (CURRENT, "owl:NamedIndividual", "log"),
        (OLD, "owl:namedIndividual", "log"),
        (CURRENT, "owl:NamedIndividual", "knowrob"),
    ],
)
def test_the_spec_example_tree(tmp_path, namespaces, element, link_ns):
    log, roots = _tree(tmp_path, owl_1_9(namespaces, element, link_ns))
    assert [t.context for t in roots] == ["GOAL-ACHIEVE"]
    (handler,) = roots[0].children
    assert handler.context == "WITH-FAILURE-HANDLING"
    first, second = handler.children
    assert (first.local_name, second.local_name) == ("CRAMPerform_a1B2c3D4e5F6g7H8", "CRAMPerform_z9Y8x7W6v5U4t3S2")
    assert (first.start, first.end) == (1700000010.25, 1700000014.5)
    # §5.6: caught by the handler -> only the emitter (below the catcher) fails
    assert [t.failure for t in iter_tasks(roots)] == [None, None, "MANIPULATION-POSE-UNREACHABLE", None]
    assert roots[0].designator_links == [("designator", "action_Hk2PzR8sLw4TqX")]
    assert log.warnings == []


def test_uncaught_failure_goes_to_its_failed_emitter_only(tmp_path):
    """§5.6 gives an uncaught failure to no task; the emitter says taskSuccess
    false, so it keeps its own failure, its ancestors none."""
    text = owl_1_9().replace('<knowrob:caughtFailure rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8_failure_0"/>', "")
    _, roots = _tree(tmp_path, text)
    assert [t.failure for t in iter_tasks(roots)] == [None, None, "MANIPULATION-POSE-UNREACHABLE", None]
    unmarked = text.replace('<knowrob:taskSuccess rdf:datatype="&xsd;boolean">false</knowrob:taskSuccess>', "")
    _, roots = _tree(tmp_path, unmarked)  # before semrec 2014-09 there is no taskSuccess: thesis rule
    assert all(t.failure is None for t in iter_tasks(roots))


def test_failure_goes_up_to_the_catcher(tmp_path):
    text = owl_1_9().replace('<knowrob:caughtFailure rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8_failure_0"/>', "")
    text = text.replace(
        '<knowrob:goalContext',
        '<knowrob:caughtFailure rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8_failure_1"/>\n<knowrob:goalContext',
    )
    _, roots = _tree(tmp_path, text)
    assert [t.failure for t in iter_tasks(roots)] == [
        None,
        "MANIPULATION-POSE-UNREACHABLE",
        "MANIPULATION-POSE-UNREACHABLE",
        None,
    ]


def test_merged_failures_take_the_smallest_label(tmp_path):  # Q8
    text = owl_1_9(label="Z-FAILURE").replace(
        '<rdfs:label rdf:datatype="&xsd;string">Z-FAILURE</rdfs:label>',
        '<rdfs:label rdf:datatype="&xsd;string">Z-FAILURE</rdfs:label>'
        '<rdfs:label rdf:datatype="&xsd;string">A-FAILURE</rdfs:label>',
    )
    log, roots = _tree(tmp_path, text)
    assert roots[0].children[0].children[0].failure == "A-FAILURE"
    assert any("Q8" in w for w in log.warnings)


def test_broken_next_chain_falls_back_to_start_time(tmp_path):
    text = owl_1_9().replace('<knowrob:nextAction rdf:resource="&log;CRAMPerform_z9Y8x7W6v5U4t3S2"/>', "")
    text = text.replace(
        '<knowrob:previousAction rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8"/>',
        '<knowrob:previousAction rdf:resource="&log;CRAMPerform_Nothing000000000"/>',
    )
    text = text.replace("timepoint_1700000015.000", "timepoint_1700000009.000")
    log, roots = _tree(tmp_path, text)
    names = [t.local_name for t in roots[0].children[0].children]
    assert names == ["CRAMPerform_z9Y8x7W6v5U4t3S2", "CRAMPerform_a1B2c3D4e5F6g7H8"]


def test_order_follows_next_action_not_names(tmp_path):
    # swap the chain: z9 first, a1 second, whatever the start times say
    text = owl_1_9().replace(
        '<knowrob:nextAction rdf:resource="&log;CRAMPerform_z9Y8x7W6v5U4t3S2"/>',
        '<knowrob:previousAction rdf:resource="&log;CRAMPerform_z9Y8x7W6v5U4t3S2"/>',
    )
    text = text.replace(
        '<knowrob:previousAction rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8"/>',
        '<knowrob:nextAction rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8"/>',
    )
    _, roots = _tree(tmp_path, text)
    assert [t.local_name for t in roots[0].children[0].children] == [
        "CRAMPerform_z9Y8x7W6v5U4t3S2",
        "CRAMPerform_a1B2c3D4e5F6g7H8",
    ]


@pytest.mark.parametrize(
    "text",
    [
        owl_1_9(),
        owl_1_9(OLD, "owl:namedIndividual"),
        owl_1_9(link_namespace="knowrob"),
        owl_1_9(label="#<MANIPULATION-POSE-UNREACHABLE {1004A2B3C3}> & more"),  # repaired
        None,
    ],
)  # generated
def test_parse_keeps_exactly_rdflibs_triples(tmp_path, text):
    """read_owl parses into a plain triple list (no indexed store): the same
    triples rdflib's own Graph holds, each once."""
    from rdflib import Graph

    from memory_builder.owl_reader import _parse, repair_xml

    if text is None:
        path = generated_episode(3).write(tmp_path / "ep")
    else:
        path = tmp_path / "log.owl"
        path.write_text(text, encoding="utf-8")
    graph, repaired, _ = _parse(path)
    try:
        expected = Graph().parse(str(path), format="xml")
    except Exception:
        assert repaired
        expected = Graph().parse(
            data=repair_xml(path.read_text()), format="xml", publicID="http://knowrob.org/kb/cram_log.owl"
        )
    triples = list(graph)
    assert len(triples) == len(set(triples)) == len(expected) and set(triples) == set(expected)


def test_unescaped_literal_is_repaired(tmp_path):  # Q4
    text = owl_1_9(label="#<MANIPULATION-POSE-UNREACHABLE {1004A2B3C3}> & more")
    log, roots = _tree(tmp_path, text)
    assert log.repaired
    assert roots[0].children[0].children[0].failure == "#<MANIPULATION-POSE-UNREACHABLE {1004A2B3C3}> & more"


def test_undeclared_entity_is_repaired(tmp_path):  # Q6
    text = owl_1_9().replace('rdf:resource="&knowrob;CRAMAchieve"', 'rdf:resource="&knowrob_cram;CRAMAchieve"')
    log, roots = _tree(tmp_path, text)
    assert log.repaired and roots[0].context == "GOAL-ACHIEVE"


def test_malformed_owl_names_file_and_line(tmp_path):
    path = tmp_path / "log.owl"
    path.write_text(owl_1_9().replace("</rdf:RDF>", "<broken"), encoding="utf-8")
    with pytest.raises(LogError) as info:
        read_owl(path)
    assert str(path) in str(info.value) and "line" in info.value.element


def test_sub_action_cycle_is_an_error(tmp_path):  # Q7
    text = owl_1_9().replace(
        '<knowrob:caughtFailure',
        '<knowrob:subAction rdf:resource="&log;CRAMAchieve_Qm3xT8bV1LpZ0aRc"/><knowrob:caughtFailure',
    )
    text = text.replace(
        '<knowrob:subAction rdf:resource="&log;CRAMAchieve_Qm3xT8bV1LpZ0aRc"/>\n'
        '        <knowrob:startTime rdf:resource="&log;timepoint_1700000010.000"/>',
        '<knowrob:startTime rdf:resource="&log;timepoint_1700000010.000"/>',
    )
    path = tmp_path / "log.owl"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(LogError, match="subAction cycle") as info:
        build_tree(read_owl(path))
    assert "CRAMAchieve_Qm3xT8bV1LpZ0aRc" in str(info.value) and str(path) in str(info.value)


def test_no_designator_links_warns_once(tmp_path):  # Q11
    text = "\n".join(line for line in owl_1_9().splitlines() if "knowrob:designator " not in line)
    log, roots = _tree(tmp_path, text)
    assert [w for w in log.warnings if "Q11" in w] and len(log.warnings) == 1
    assert all(not t.designator_links for t in iter_tasks(roots))


def test_json_lines_keep_duplicate_empty_keys_and_fold(tmp_path):
    path = tmp_path / "logged_designators.json"
    path.write_text(GOAL_DOC + "\n\nnot json\n", encoding="utf-8")
    docs, problems = read_json_lines(path)
    assert len(docs) == 1 and len(problems) == 1 and "line 3" in problems[0]
    body = docs[0]["designator"]
    assert goal_pattern(body["PATTERN"]) == "OBJECT-IN-HAND ?OBJ"
    folded = fold_parameters(body["PARAMETERS"])
    assert list(folded) == ["?OBJ"]
    assert extract_designator(folded["?OBJ"], [], "test") == EXPECTED_MUG


def test_keyed_parameters_pass_unchanged():
    keyed = Pairs([("?OBJ", Pairs([("TYPE", "MUG"), ("_DESIGNATOR_TYPE", "OBJECT")]))])
    assert fold_parameters(keyed) == keyed


def test_canonical_json_dialect(tmp_path):
    path = tmp_path / "d.json"
    path.write_text(
        '{"designator": {"X": {"$numberDouble": "0.87"}, "N": {"$numberInt": "3"}, '
        '"_id": "object_Abc", "_designator_type": "object"}, '
        '"__recorded": {"$date": {"$numberLong": "1454493600000"}}}\n',
        encoding="utf-8",
    )
    (doc,), _ = read_json_lines(path)
    assert doc["designator"]["X"] == 0.87 and doc["designator"]["N"] == 3
    assert extract_designator(doc["designator"], [], "t").properties == (("X", "0.87"), ("N", "3"))


def test_bson_dump_preserves_duplicates_like_json(tmp_path):
    json_path = tmp_path / "d.json"
    json_path.write_text(GOAL_DOC + "\n", encoding="utf-8")
    (doc,), _ = read_json_lines(json_path)
    bson_path = tmp_path / "d.bson"
    bson_path.write_bytes(encode_bson(doc) * 2)
    docs = read_bson(bson_path)
    assert docs == [doc, doc]
    parameter = docs[0]["designator"]["PARAMETERS"][""]
    assert [k for k, _ in parameter.pairs[1][1].pairs] == [""] * 4  # TYPE, AT and the two metadata pairs
    assert index_documents(docs)["action_Hk2PzR8sLw4TqX"] == [doc, doc]


def test_corrupt_bson_is_a_log_error(tmp_path):
    path = tmp_path / "logged_designators.bson"
    path.write_bytes(b"\x30\x00\x00\x00garbage")
    with pytest.raises(LogError, match="corrupt") as info:
        read_bson(path)
    assert str(path) in str(info.value)


def test_normalisation_rules():
    assert normalise_text("0.87") == "0.870"
    assert normalise_text("0.050000000000000003") == "0.050"
    assert [normalise_text(t) for t in ("12.5", "-0.3", "1", "2.0e-3")] == ["12.5", "-0.3", "1", "2.0e-3"]
    assert normalise_text("(map,1.500,0.000,0.900,1.000,0.000,0.000,0.000)") == "<hard coded pose>"
    assert normalise_text("(base_link,1.500)") == "(base_link,1.500)"
    d = Designator(
        "object",
        (
            ("PARAMETERS", "a\nb"),
            ("PARAMETERS", "one line"),
            ("AT", Designator("location", (("PARAMETERS", "x\ny"), ("X", "0.5")))),
        ),
    )
    assert normalise_designator(d) == Designator(
        "object", (("PARAMETERS", "one line"), ("AT", Designator("location", (("X", "0.500"),))))
    )


def test_episode_joins_documents_and_drops_contexts(tmp_path):
    folder = write_raw_episode(tmp_path / "ep")
    result = read_episode(EpisodeSource(folder / "log.owl", folder / "logged_designators.json"))
    # WITH-FAILURE-HANDLING and both GOAL-PERFORMs are dropped; ACHIEVE keeps its 3 pairs
    assert result.record.tasks == 1 and result.record.designators == 1
    assert sum(result.counts.task.values()) == 3
    assert {f.name for f in result.counts.task} == {"ACHIEVE"}
    kept = read_episode(EpisodeSource(folder / "log.owl", folder / "logged_designators.json"), keep_goal_perform=True)
    performs = [f for f in kept.counts.task if f.name == "PERFORM"]
    assert {f.failure for f in performs} == {"MANIPULATION-POSE-UNREACHABLE", " "}
    assert {f.parameter for f in performs} == {"designator"}
    assert ("action.POSE", "<hard coded pose>") in {p for f in performs for p in f.properties}


def test_missing_and_conflicting_documents_are_errors_in_strict_mode(tmp_path):
    folder = write_raw_episode(tmp_path / "missing", docs=GRASP_DOCS)
    source = EpisodeSource(folder / "log.owl", folder / "logged_designators.json")
    with pytest.raises(LogError, match="no designator document") as info:
        read_episode(source, strict=True)
    assert "action_Hk2PzR8sLw4TqX" in info.value.element
    assert read_episode(source).record.unresolved == 1  # not strict: learned without it
    other = GOAL_DOC.replace('"MUG"', '"CUP"')
    folder = write_raw_episode(tmp_path / "dup", docs=[GOAL_DOC, other, *GRASP_DOCS])
    with pytest.raises(LogError, match="Q2"):
        read_episode(EpisodeSource(folder / "log.owl", folder / "logged_designators.json"), strict=True)
    folder = write_raw_episode(tmp_path / "same", docs=[GOAL_DOC, GOAL_DOC, *GRASP_DOCS])
    result = read_episode(EpisodeSource(folder / "log.owl", folder / "logged_designators.json"), strict=True)
    assert result.record.tasks == 1 and result.record.unresolved == 0


def test_written_bson_and_json_agree(tmp_path):
    ep = generated_episode(3)
    ep.write(tmp_path)
    from_bson = read_bson(tmp_path / "logged_designators.bson")
    from_json, problems = read_json_lines(tmp_path / "logged_designators.json")
    assert from_bson == from_json == ep.documents and not problems
