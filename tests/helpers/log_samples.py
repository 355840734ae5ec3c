"""Helpers (not tests): episodes written by hand in the log format (docs/log-format.md §1.9, §2.6),
and a small log_writer episode, for the memory_builder tests."""

from __future__ import annotations

from pathlib import Path

from memory_builder.designator import Designator
from memory_builder.log_writer import Episode, PoseStamped
from memory_builder.memory import DERIVED_FILES, MEMORY_FILE

HEADER = """<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE rdf:RDF [
    <!ENTITY owl "http://www.w3.org/2002/07/owl#">
    <!ENTITY xsd "http://www.w3.org/2001/XMLSchema#">
    <!ENTITY knowrob "{knowrob}">
    <!ENTITY rdfs "http://www.w3.org/2000/01/rdf-schema#">
    <!ENTITY rdf "http://www.w3.org/1999/02/22-rdf-syntax-ns#">
    <!ENTITY log "{log}">
]>
<rdf:RDF xmlns="{log}"
     xml:base="http://knowrob.org/kb/cram_log.owl"
     xmlns:owl="http://www.w3.org/2002/07/owl#"
     xmlns:xsd="http://www.w3.org/2001/XMLSchema#"
     xmlns:knowrob="{knowrob}"
     xmlns:rdfs="http://www.w3.org/2000/01/rdf-schema#"
     xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#"
     xmlns:log="{log}">
    <owl:Ontology rdf:about="http://knowrob.org/kb/cram_log.owl">
        <owl:imports rdf:resource="package://knowrob_common/owl/knowrob.owl"/>
    </owl:Ontology>
    <owl:ObjectProperty rdf:about="&knowrob;taskContext"/>
"""

#: The log format's §1.9 example (an OBJECT-IN-HAND goal whose first grasp fails and is caught).
BODY_1_9 = """
    <{ni} rdf:about="&log;CRAMPerform_a1B2c3D4e5F6g7H8">
        <rdf:type rdf:resource="&knowrob;CRAMPerform"/>
        <knowrob:taskContext rdf:datatype="&xsd;string">GOAL-PERFORM</knowrob:taskContext>
        <knowrob:taskSuccess rdf:datatype="&xsd;boolean">false</knowrob:taskSuccess>
        <knowrob:startTime rdf:resource="&log;timepoint_1700000010.250"/>
        <knowrob:endTime rdf:resource="&log;timepoint_1700000014.500"/>
        <knowrob:nextAction rdf:resource="&log;CRAMPerform_z9Y8x7W6v5U4t3S2"/>
        <knowrob:eventFailure rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8_failure_0"/>
        <knowrob:designator rdf:resource="&{linkns};action_Pq1Rs2Tu3Vw4Xy"/>
    </{ni}>
    <{ni} rdf:about="&log;CRAMPerform_z9Y8x7W6v5U4t3S2">
        <rdf:type rdf:resource="&knowrob;CRAMPerform"/>
        <knowrob:taskContext rdf:datatype="&xsd;string">GOAL-PERFORM</knowrob:taskContext>
        <knowrob:taskSuccess rdf:datatype="&xsd;boolean">true</knowrob:taskSuccess>
        <knowrob:startTime rdf:resource="&log;timepoint_1700000015.000"/>
        <knowrob:endTime rdf:resource="&log;timepoint_1700000021.125"/>
        <knowrob:previousAction rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8"/>
        <knowrob:designator rdf:resource="&{linkns};action_Zz9Yy8Xx7Ww6Vv"/>
    </{ni}>
    <{ni} rdf:about="&log;WithFailureHandling_Mm1Nn2Oo3Pp4Qq5R">
        <rdf:type rdf:resource="&knowrob;WithFailureHandling"/>
        <knowrob:taskContext rdf:datatype="&xsd;string">WITH-FAILURE-HANDLING</knowrob:taskContext>
        <knowrob:taskSuccess rdf:datatype="&xsd;boolean">true</knowrob:taskSuccess>
        <knowrob:startTime rdf:resource="&log;timepoint_1700000010.100"/>
        <knowrob:endTime rdf:resource="&log;timepoint_1700000021.200"/>
        <knowrob:subAction rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8"/>
        <knowrob:subAction rdf:resource="&log;CRAMPerform_z9Y8x7W6v5U4t3S2"/>
        <knowrob:caughtFailure rdf:resource="&log;CRAMPerform_a1B2c3D4e5F6g7H8_failure_0"/>
    </{ni}>
    <{ni} rdf:about="&log;CRAMAchieve_Qm3xT8bV1LpZ0aRc">
        <rdf:type rdf:resource="&knowrob;CRAMAchieve"/>
        <knowrob:taskContext rdf:datatype="&xsd;string">GOAL-ACHIEVE</knowrob:taskContext>
        <knowrob:taskSuccess rdf:datatype="&xsd;boolean">true</knowrob:taskSuccess>
        <knowrob:startTime rdf:resource="&log;timepoint_1700000010.000"/>
        <knowrob:endTime rdf:resource="&log;timepoint_1700000021.300"/>
        <knowrob:goalContext rdf:datatype="&xsd;string">(OBJECT-IN-HAND ?OBJ)</knowrob:goalContext>
        <knowrob:subAction rdf:resource="&log;WithFailureHandling_Mm1Nn2Oo3Pp4Qq5R"/>
        <knowrob:designator rdf:resource="&{linkns};action_Hk2PzR8sLw4TqX"/>
    </{ni}>
    <{ni} rdf:about="&log;action_Hk2PzR8sLw4TqX">
        <rdf:type rdf:resource="&knowrob;CRAMDesignator"/>
    </{ni}>
    <{ni} rdf:about="&log;action_Pq1Rs2Tu3Vw4Xy">
        <rdf:type rdf:resource="&knowrob;CRAMDesignator"/>
    </{ni}>
    <{ni} rdf:about="&log;action_Zz9Yy8Xx7Ww6Vv">
        <rdf:type rdf:resource="&knowrob;CRAMDesignator"/>
    </{ni}>
    <{ni} rdf:about="&log;CRAMPerform_a1B2c3D4e5F6g7H8_failure_0">
        <rdf:type rdf:resource="&knowrob;CRAMFailure"/>
        <rdfs:label rdf:datatype="&xsd;string">{label}</rdfs:label>
        <knowrob:startTime rdf:resource="&log;timepoint_1700000014.400"/>
    </{ni}>
    <{ni} rdf:about="&log;timepoint_1700000010.000">
        <rdf:type rdf:resource="&knowrob;TimePoint"/>
    </{ni}>
    <{ni} rdf:about="&log;RobotExperiment_Ee5Ff6Gg7Hh8Ii9J">
        <rdf:type rdf:resource="&knowrob;RobotExperiment"/>
        <knowrob:subAction rdf:resource="&log;CRAMAchieve_Qm3xT8bV1LpZ0aRc"/>
        <knowrob:startTime rdf:resource="&log;timepoint_1700000010.000"/>
        <knowrob:endTime rdf:resource="&log;timepoint_1700000021.300"/>
        <knowrob:owlExporterVersion rdf:datatype="&xsd;string">0.93</knowrob:owlExporterVersion>
    </{ni}>
</rdf:RDF>
"""

CURRENT = {"knowrob": "http://knowrob.org/kb/knowrob.owl#", "log": "http://knowrob.org/kb/cram_log.owl#"}
OLD = {"knowrob": "http://ias.cs.tum.edu/kb/knowrob.owl#", "log": "http://ias.cs.tum.edu/kb/cram_log.owl#"}


def owl_1_9(
    namespaces: dict = CURRENT,
    element: str = "owl:NamedIndividual",
    link_namespace: str = "log",
    label: str = "MANIPULATION-POSE-UNREACHABLE",
) -> str:
    """The §1.9 example with a choice of namespaces, element spelling and link namespace."""
    return HEADER.format(**namespaces) + BODY_1_9.format(ni=element, linkns=link_namespace, label=label)


#: mongoexport relaxed lines for the three designators of §1.9; the goal
#: designator uses the empty-key PARAMETERS of §2.6 (repeated "" keys).
GOAL_DOC = (
    '{"_id": {"$oid": "65a0f0c8aa11bb22cc33dd55"}, "designator": {"NAME": "ACHIEVE", '
    '"PATTERN": {"": {"": "OBJECT-IN-HAND", "": "?OBJ"}}, '
    '"PARAMETERS": {"": {"": "?OBJ", "": {"": {"": "TYPE", "": "MUG"}, '
    '"": {"": "AT", "": {"": {"": "ON", "": "Cupboard"}, "": {"": "NAME", "": "kitchen_sink_block"}, '
    '"": {"": "_DESIGNATOR_TYPE", "": "LOCATION"}, "": {"": "_DESIGNATOR_MEMORY_ADDRESS", "": "68733112208"}}}, '
    '"": {"": "_DESIGNATOR_TYPE", "": "OBJECT"}, "": {"": "_DESIGNATOR_MEMORY_ADDRESS", "": "68733113040"}}}}, '
    '"BODY-CODE": {"": {"": "AT-LOCATION", "": {"": "?LOC"}}}, "_time_created": "1700000010.010", '
    '"_id": "action_Hk2PzR8sLw4TqX", "_annotation": "task-details", "_designator_type": "action"}, '
    '"__recorded": {"$date": "2023-11-14T22:13:30Z"}, "__topic": "/logged_designators"}'
)
GRASP_DOCS = [
    (
        '{"_id": {"$oid": "65a0f0c8aa11bb22cc33dd6%d"}, "designator": {"TO": "GRASP", "SIDE": "%s", '
        '"OBJ": {"TYPE": "MUG", "_DESIGNATOR_TYPE": "OBJECT", "_DESIGNATOR_MEMORY_ADDRESS": "68733113040"}, '
        '"POSE": {"header": {"seq": 0, "stamp": {"$date": "1970-01-01T00:00:00Z"}, "frame_id": "map"}, '
        '"pose": {"position": {"x": 1.5, "y": 0.0, "z": 0.9}, '
        '"orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}, '
        '"_id": "%s", "_designator_type": "action"}, "__recorded": {"$date": "2023-11-14T22:13:31Z"}, '
        '"__topic": "/logged_designators"}'
    )
    % (i, side, ident)
    for i, (side, ident) in enumerate([("LEFT", "action_Pq1Rs2Tu3Vw4Xy"), ("RIGHT", "action_Zz9Yy8Xx7Ww6Vv")])
]
UNRELATED_DOC = (
    '{"_id": {"$oid": "65a0f0c8aa11bb22cc33dd99"}, "designator": {"TYPE": "SPOON", '
    '"_id": "object_Unrelated1234a", "_designator_type": "object"}, '
    '"__recorded": {"$date": "2023-11-14T22:13:31Z"}, "__topic": "/logged_designators"}'
)


def write_raw_episode(folder: Path, owl: str | None = None, docs: list[str] | None = None) -> Path:
    """A hand-written episode folder: log.owl + logged_designators.json."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "log.owl").write_text(owl if owl is not None else owl_1_9(), encoding="utf-8")
    lines = docs if docs is not None else [GOAL_DOC, *GRASP_DOCS, UNRELATED_DOC]
    (folder / "logged_designators.json").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return folder


LOCATION = Designator("location", (("ON", "Cupboard"), ("NAME", "kitchen_sink_block")))
MUG = Designator("object", (("TYPE", "MUG"), ("AT", LOCATION)))


def generated_episode(
    seed: int, obj: str = "MUG", place: str = "Cupboard", fail: bool = False, keyed: bool = False
) -> Episode:
    """An ACHIEVE goal with a caught failing PERFORM, a perception and a parameterless task."""
    ep = Episode(seed=seed)
    location = Designator("location", (("ON", place), ("NAME", "kitchen_sink_block")))
    target = Designator("object", (("TYPE", obj), ("AT", location)))
    goal = ep.begin_task(
        "GOAL-ACHIEVE",
        10.0,
        goal_pattern=[["OBJECT-IN-HAND", "?OBJ"]],
        parameters={"?OBJ": target},
        keyed_parameters=keyed,
    )
    handler = ep.begin_task("WITH-FAILURE-HANDLING", 10.1, parent=goal)
    perceive = ep.begin_task(
        "GOAL-PERCEIVE-OBJECT",
        10.2,
        parent=handler,
        goal_pattern=["A", "?OBJ-DESIG"],
        parameters={"?OBJ-DESIG": Designator("object", (("TYPE", obj),))},
    )
    ep.end_task(perceive, 10.5)
    grasp = ep.begin_task("GOAL-PERFORM", 11.0, parent=handler)
    ep.attach(
        grasp,
        Designator("action", (("TO", "GRASP"), ("OBJ", target))),
        poses={"POSE": PoseStamped("map", (1.5, 0.0, 0.9))},
    )
    if fail:
        ep.fail(grasp, "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE", 12.0)
        ep.catch(handler, grasp)
    ep.end_task(grasp, 12.5)
    park = ep.begin_task("PARK-ARMS", 13.0, parent=goal)
    ep.end_task(park, 13.5)
    ep.end_task(handler, 14.0)
    ep.end_task(goal, 20.0)
    return ep


def snapshot(memory_dir: Path) -> dict[str, bytes]:
    """The bytes of a memory's files (memory.json and what is derived from it)."""
    return {name: (memory_dir / name).read_bytes() for name in (MEMORY_FILE, *DERIVED_FILES)}
