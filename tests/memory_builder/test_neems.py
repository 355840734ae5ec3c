"""The NEEM mapping (docs/log-format.md, "NEEMs") on small
NEEMs written here, one property at a time, and the forms a NEEM comes in:
files found in folders, and a live KnowRob 2 triples collection."""

from __future__ import annotations

import bson
import pytest
from mockupdb import MockupDB, OpMsg

from memory_builder import Memory, learn
from memory_builder.episodes import find_episodes
from memory_builder.mln_design import HARD_CODED_POSE, NO_FAILURE
from memory_builder.neem_reader import read_neem
from memory_builder.neem_sources import NeemTriples, read_neem_file
from memory_builder.task_tree import UNNAMED_FAILURE, iter_tasks

PREFIXES = (
    "@prefix dul: <http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#> .\n"
    "@prefix soma: <http://www.ease-crc.org/ont/SOMA.owl#> .\n"
    "@prefix fail: <http://www.ease-crc.org/ont/cram_failures.owl#> .\n"
    "@prefix knowrob: <http://knowrob.org/kb/knowrob.owl#> .\n"
    "@prefix pr2: <http://knowrob.org/kb/PR2.owl#> .\n"
    "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
)

#: fetching a bowl: the fetch succeeded, its picking-up failed, a reasoning step has no state
SOMA_NEEM = """
soma:Fetching_T a soma:Fetching .
soma:PickingUp_T a soma:PickingUp ; dul:hasParameter soma:GraspingOrientation_R ; dul:isTaskOf soma:AlteredObject_R .
soma:GetGrasps_T a soma:GetActionGrasps .
soma:bowl_1 a soma:Bowl , owl:NamedIndividual .
soma:AlteredObject_R a soma:AlteredObject ; dul:classifies soma:bowl_1 .
soma:Item_R a soma:Item ; dul:classifies soma:bowl_1 .
soma:TopGrasp_G a soma:TopGrasp .
soma:GraspingOrientation_R a soma:GraspingOrientation ; dul:classifies soma:TopGrasp_G .
dul:Action_F a dul:Action ; dul:executesTask soma:Fetching_T ; soma:hasExecutionState soma:ExecutionState_Succeeded ;
    dul:hasConstituent dul:Action_Q ; dul:hasTimeInterval dul:Interval_F .
dul:Interval_F soma:hasIntervalBegin 10.0 ; soma:hasIntervalEnd 20.0 .
dul:Action_Q a dul:Action ; dul:executesTask soma:GetGrasps_T ; dul:hasConstituent dul:Action_P .
dul:Action_P a dul:Action ; dul:executesTask soma:PickingUp_T ; soma:hasExecutionState soma:ExecutionState_Failed ;
    dul:satisfies fail:CRAMManipulationLowLevelFailure ; dul:hasParticipant soma:bowl_1 , <NIL> ;
    dul:hasRegion soma:TopGrasp_G .
"""

#: the cram_cloud_logger: a delivery that failed, its putting-down with two failures, a recovered navigation
CRAM_NEEM = """
knowrob:FetchAndDeliver_A a knowrob:FetchAndDeliver ; knowrob:taskContext "TableSetting" ;
    knowrob:taskSuccess false ; knowrob:failure <CRAM-COMMON-FAILURES:OBJECT-UNDELIVERABLE> ;
    knowrob:objectType <SPOON> ; knowrob:targetLocation knowrob:Region_T ;
    knowrob:subAction knowrob:PuttingDownAnObject_B , knowrob:MovingToLocation_C .
knowrob:Region_T a knowrob:ConnectedSpaceRegion ; knowrob:for <SPOON> ; knowrob:rightOf <BOWL> ; knowrob:near <BOWL> .
knowrob:PuttingDownAnObject_B a knowrob:PuttingDownAnObject ; knowrob:taskContext "TableSetting" ;
    knowrob:taskSuccess false ; knowrob:objectActedOn <SPOON-1> ; knowrob:objectType <SPOON> ;
    knowrob:failure <AM-COMMON-FAILURES:OBJECT-UNREACHABLE> , <CRAM-COMMON-FAILURES:OBJECT-UNDELIVERABLE> ;
    knowrob:arm pr2:pr2_left_arm ; knowrob:grasp "NIL" ; knowrob:goalLocation knowrob:Pose_P .
knowrob:Pose_P a knowrob:Pose ; knowrob:relativeTo pr2:pr2_base_footprint ; knowrob:translation "0.1 0.2 0.3" .
knowrob:MovingToLocation_C a knowrob:MovingToLocation ; knowrob:taskContext "TableSetting" ; knowrob:taskSuccess true ;
    knowrob:failure <AM-COMMON-FAILURES:NAVIGATION-POSE-UNREACHABLE> ; knowrob:goalLocation knowrob:Region_G .
knowrob:Region_G a knowrob:ConnectedSpaceRegion ; knowrob:onPhysical <COUNTER-TOP> ; knowrob:side <FRONT> , <LEFT> ;
    knowrob:goalLocation knowrob:Region_H .
knowrob:Region_H a knowrob:ConnectedSpaceRegion ; knowrob:inReachOf pr2:PR2Robot1 .
knowrob:FetchAndDeliver_E a knowrob:FetchAndDeliver ; knowrob:taskContext "TableSetting" .
"""


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(PREFIXES + text)
    return path


def _tasks(path, **options):
    episode = read_neem(read_neem_file(path), **options)
    return episode, {task.local_name: task for task in iter_tasks(episode.roots)}


def test_a_soma_neem_maps_actions_outcomes_failures_and_designators(tmp_path):
    episode, tasks = _tasks(_write(tmp_path, "soma/neem.ttl", SOMA_NEEM))
    assert sorted(tasks) == ["Action_F", "Action_P"]
    fetch, pick = tasks["Action_F"], tasks["Action_P"]
    assert (fetch.name, fetch.failure, fetch.goal_pattern, fetch.start, fetch.end) == (
        "Fetching",
        None,
        None,
        10.0,
        20.0,
    )
    # the reasoning step without state is not learned; its sub-action goes under the fetch
    assert fetch.children == [pick] and pick.goal_pattern == "Fetching"
    assert episode.dropped == {("GetActionGrasps", "no soma:hasExecutionState"): 1}
    assert pick.name == "PickingUp" and pick.failure == "CRAMManipulationLowLevelFailure"
    parameters = {key: designator.flatten() for key, designator in pick.parameters}
    # NIL is no participant; the role linked to the action's task is its role, the unlinked Item is not
    assert parameters == {
        "OBJECT": (("object.TYPE", "Bowl"), ("object.NAME", "bowl_1"), ("object.ROLE", "AlteredObject")),
        "ACTION": (("action.GRASP", "TopGrasp"),),
    }


def test_a_cram_cloud_logger_neem_maps_regions_poses_and_failures(tmp_path):
    episode, tasks = _tasks(_write(tmp_path, "cram/neem.ttl", CRAM_NEEM))
    deliver, put, move = tasks["FetchAndDeliver_A"], tasks["PuttingDownAnObject_B"], tasks["MovingToLocation_C"]
    assert deliver.goal_pattern == "TableSetting" and put.goal_pattern == move.goal_pattern == "FetchAndDeliver"
    assert episode.dropped == {("FetchAndDeliver", "no knowrob:taskSuccess"): 1}
    assert deliver.failure == "CRAM-COMMON-FAILURES:OBJECT-UNDELIVERABLE"
    # of two failures the one its parent has too (the one that propagated); relative IRIs as written
    assert put.failure == "CRAM-COMMON-FAILURES:OBJECT-UNDELIVERABLE"
    assert move.failure is None  # a failure recovered from
    assert any("recovered from" in w for w in episode.warnings)
    ((key, target),) = deliver.parameters
    assert key == "OBJECT" and target.flatten() == (
        ("object.TYPE", "SPOON"),
        ("object.AT::location.NEAR", "BOWL"),
        ("object.AT::location.RIGHT-OF", "BOWL"),
    )
    put_parameters = dict(put.parameters)
    assert put_parameters["OBJECT"].flatten() == (
        ("object.TYPE", "SPOON"),
        ("object.NAME", "SPOON-1"),
        ("object.AT::location.POSE", HARD_CODED_POSE),
        ("object.AT::location.FRAME", "pr2_base_footprint"),
    )
    assert put_parameters["ACTION"].flatten() == (("action.ARM", "pr2_left_arm"),)  # grasp NIL is no value
    ((key, region),) = move.parameters
    assert key == "LOCATION" and region.flatten() == (
        ("location.GOAL-LOCATION::location.IN-REACH-OF", "PR2Robot1"),
        ("location.ON-PHYSICAL", "COUNTER-TOP"),
        ("location.SIDE", "FRONT"),
        ("location.SIDE", "LEFT"),
    )


def test_a_failed_action_without_failure_is_an_unnamed_failure_and_contexts_can_be_dropped(tmp_path):
    path = _write(
        tmp_path,
        "neem.ttl",
        "knowrob:Reaching_A a knowrob:Reaching ; knowrob:taskSuccess false .\n"
        "knowrob:Grasp_B a knowrob:Grasping ; knowrob:taskSuccess true ; knowrob:subAction knowrob:Reaching_A .",
    )
    _, tasks = _tasks(path)
    assert tasks["Reaching_A"].failure == UNNAMED_FAILURE and tasks["Reaching_A"].goal_pattern == "Grasping"
    episode, tasks = _tasks(path, dropped=frozenset({"GRASPING"}))
    assert list(tasks) == ["Reaching_A"] and tasks["Reaching_A"].goal_pattern is None
    assert episode.dropped == {("Grasping", "dropped context"): 1}


def test_the_relative_references_of_every_form_are_what_the_logger_wrote(tmp_path):
    first = read_neem(read_neem_file(_write(tmp_path / "a", "neem.ttl", CRAM_NEEM)))
    second = read_neem(read_neem_file(_write(tmp_path / "b" / "deeper", "neem.ttl", CRAM_NEEM)))
    assert first.hash == second.hash and first.run == second.run
    text = NeemTriples("x", [(s, p, o) for s, p, o in read_neem_file(tmp_path / "a" / "neem.ttl").triples])
    assert not any(o.startswith("file:") for _, _, o in text.triples)


def test_learn_finds_neems_in_folders_beside_semrec_logs(tmp_path):
    turtle = _write(tmp_path / "logs" / "one", "neem.ttl", SOMA_NEEM)
    dump = tmp_path / "logs" / "two" / "triples.bson"
    dump.parent.mkdir(parents=True)
    dump.write_bytes(b"".join(bson.encode({"s": s, "p": p, "o": o}) for s, p, o in read_neem_file(turtle).triples))
    assert [str(s.owl) for s in find_episodes([tmp_path / "logs"])] == [str(turtle), str(dump)]
    summary = learn([tmp_path / "logs"], tmp_path / "memory")
    # the same NEEM twice: the dump is already known
    assert summary.learned == [str(turtle)] and summary.already_known == [str(dump)]
    memory = Memory.open(tmp_path / "memory")
    assert {(e.name, e.failure) for e in memory.examples} == {
        ("Fetching", NO_FAILURE),
        ("PickingUp", "CRAMManipulationLowLevelFailure"),
    }


class TriplesServer:
    """A MongoDB wire-protocol server on a loopback port answering ``find`` on
    a NEEM database's ``triples`` collection."""

    def __init__(self, documents: list[dict]) -> None:
        self.documents = documents
        self.mock = MockupDB(auto_ismaster={"ismaster": True, "minWireVersion": 0, "maxWireVersion": 21})
        self.mock.autoresponds("endSessions")
        self.mock.autoresponds(OpMsg("find", "triples"), self.find)
        self.mock.run()

    def find(self, request) -> bool:
        return request.replies({"cursor": {"id": 0, "ns": "neem_1.triples", "firstBatch": self.documents}})


def test_a_live_neem_collection_learns_what_its_dump_learns(tmp_path):
    turtle = _write(tmp_path / "neem", "neem.ttl", SOMA_NEEM)
    documents = [{"s": s, "p": p, "o": o} for s, p, o in read_neem_file(turtle).triples]
    learn([turtle], tmp_path / "reference")
    server = TriplesServer(documents)
    try:
        summary = learn(
            [], tmp_path / "live", mongodb=f"mongodb://{server.mock.address_string}/neem_1", neem_collection="triples"
        )
    finally:
        server.mock.stop()
    assert len(summary.learned) == 1, summary.failed
    reference, live = Memory.open(tmp_path / "reference"), Memory.open(tmp_path / "live")
    assert live.task_mln.mln_text() == reference.task_mln.mln_text()
    assert live.task_mln.db_text() == reference.task_mln.db_text()


def test_a_neem_collection_needs_its_database(tmp_path):
    with pytest.raises(ValueError, match="needs the MongoDB URI"):
        learn([], tmp_path / "memory", neem_collection="triples")
    summary = learn([], tmp_path / "memory", mongodb="mongodb://127.0.0.1:1/", neem_collection="triples")
    assert "names no database" in summary.failed[0][1]
