"""Hostile or broken input never hangs, crashes or silently skews a memory
(7, 8).  Every bad input is generated here; each case
asserts its message and, where the input is refused, that the memory is
byte-identical to the one learned without it."""

from __future__ import annotations

import importlib
import json
import re
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from memory_builder import LogError, Memory, MemoryFormatError, learn, xml_guard
from memory_builder.designator import Designator
from memory_builder.log_writer import Episode, Goal, write_goals
from memory_builder.storage import StorageError
from queries import QueryError, RobotMemory, parse_designator
from queries.notation import DesignatorSyntaxError
from robot_memory_cli.main import main

HEADER = (
    '<?xml version="1.0" encoding="utf-8"?>\n<!DOCTYPE rdf:RDF [\n'
    '<!ENTITY xsd "http://www.w3.org/2001/XMLSchema#">\n<!ENTITY knowrob "http://knowrob.org/kb/knowrob.owl#">\n'
    '<!ENTITY log "http://knowrob.org/kb/cram_log.owl#">\n{entities}]>\n'
)
BODY = (
    '<rdf:RDF xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" '
    'xmlns:owl="http://www.w3.org/2002/07/owl#" xmlns:knowrob="http://knowrob.org/kb/knowrob.owl#">\n'
    '<owl:NamedIndividual rdf:about="&log;CRAMAchieve_aaaaaaaaaaaaaaaa">\n'
    '<knowrob:taskContext rdf:datatype="&xsd;string">{context}</knowrob:taskContext>\n'
    '</owl:NamedIndividual>\n</rdf:RDF>\n'
)


#: The task and goal the CLI calls here ask about.
IN_HAND = ("--task", "ACHIEVE", "--goal", "OBJECT-IN-HAND ?OBJ")


def owl(entities: str = "", context: str = "GOAL-ACHIEVE") -> str:
    return HEADER.format(entities=entities) + BODY.format(context=context)


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file() and p.name != ".lock"}


def goal(seed: int, obj: str = "MUG", failure: str | None = None) -> Goal:
    return Goal(
        [["OBJECT-IN-HAND", "?OBJ"]], {"?OBJ": Designator("object", (("TYPE", obj), ("COLOR", "RED")))}, failure
    )


@pytest.fixture
def goods(tmp_path):
    """Two good episodes and the memory learned from them alone."""
    episodes = [write_goals(tmp_path / f"good{i}", [goal(i, obj)], seed=i) for i, obj in enumerate(["MUG", "CUP"])]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        learn(episodes, tmp_path / "reference")
    return episodes, snapshot(tmp_path / "reference")


def bad_file(folder: Path, name: str, data: str | bytes) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return path


def _laughs() -> str:
    levels = ['<!ENTITY lol0 "lol">'] + [f'<!ENTITY lol{i} "{("&lol%d;" % (i - 1)) * 10}">' for i in range(1, 10)]
    return owl("\n".join(levels) + "\n", "&lol9;")


def _deep_xml(levels: int) -> str:
    inner = "<knowrob:x>" * levels + "y" + "</knowrob:x>" * levels
    return owl().replace("</owl:NamedIndividual>", inner + "</owl:NamedIndividual>")


def _duplicate_task() -> str:
    return owl().replace(
        "</owl:NamedIndividual>",
        '<knowrob:taskContext rdf:datatype="&xsd;string">INJECTED</knowrob:taskContext></owl:NamedIndividual>',
    )


#: name -> (file name, content, what the skip message says)
OWL_CASES = {
    "billion laughs": ("log.owl", _laughs(), "nested entity expansion is refused"),
    "quadratic blowup": (
        "log.owl",
        owl(f'<!ENTITY big "{"x" * 100_000}">\n', "&big;" * 2_000),
        "a 'quadratic blowup' file?",
    ),
    "external entity": (
        "log.owl",
        owl('<!ENTITY ext SYSTEM "file:///etc/passwd">\n', "&ext;"),
        "an external entity; refused",
    ),
    "parameter entity": ("log.owl", owl('<!ENTITY % pe "x">\n'), "a parameter entity; refused"),
    "truncated": ("log.owl", owl()[:-60], "not a readable OWL file"),
    "binary": ("log.owl", bytes(range(256)) * 40, "not a readable OWL file"),
    "empty": ("log.owl", b"", "not a readable OWL file"),
    "html": ("log.owl", "<!DOCTYPE html><html><body><p>not a log</body></html>", "not a readable OWL file"),
    "rdf without tasks": (
        "log.owl",
        owl().replace("knowrob:taskContext", "knowrob:note"),
        "no individual has a knowrob:taskContext",
    ),
    "duplicate task id": ("log.owl", _duplicate_task(), "2 different taskContext values"),
    "unclosed literals": ("log.owl", owl() + '<a:b rdf:datatype="x">' * 20_000, "not a readable OWL file"),
    "no cram context": ("log.owl", owl(context="Contact-Table-Cup"), "is a CRAM context"),
}


@pytest.mark.parametrize("case", sorted(OWL_CASES))
def test_bad_owl_costs_only_its_episode(goods, tmp_path, case):
    episodes, reference = goods
    name, content, message = OWL_CASES[case]
    bad = bad_file(tmp_path / "bad", name, content)
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = learn([episodes[0], bad, episodes[1]], tmp_path / "memory")
    elapsed = time.perf_counter() - start
    assert [s for s, _ in summary.failed] == [str(bad)], summary.failed
    assert message in summary.failed[0][1] and str(bad) in summary.failed[0][1]
    assert summary.learned == [str(e) for e in episodes]
    assert snapshot(tmp_path / "memory") == reference
    assert any("skipped episode" in str(w.message) for w in caught)
    print(f"{case}: skipped in {elapsed:.2f} s")  # figures for the closing note; no timed assertion


def test_deeply_nested_xml_is_read_without_recursion(tmp_path):
    """50,000 nested property elements are legal RDF/XML: read, not a crash."""
    bad = bad_file(tmp_path / "deep", "log.owl", _deep_xml(50_000))
    summary = learn([bad], tmp_path / "memory")
    assert summary.learned == [str(bad)] and summary.tasks == 1


@pytest.mark.parametrize("case", ["billion laughs", "duplicate task id", "binary"])
def test_abort_mode_is_one_clear_error(goods, tmp_path, capsys, case):
    episodes, _ = goods
    name, content, message = OWL_CASES[case]
    bad = bad_file(tmp_path / "bad", name, content)
    code = main(["learn", str(episodes[0]), str(bad), "--memory", str(tmp_path / "memory"), "--abort-on-error"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and message in err
    assert not (tmp_path / "memory" / "memory.json").exists()


DOCUMENT_CASES = {
    "deeply nested JSON line": ('{"a": ' * 100_000 + "1" + "}" * 100_000, "nested too deeply"),
    "invalid ObjectId": ('{"_id": {"$oid": "zz"}, "designator": {"_id": "x"}}', "unreadable JSON (InvalidId"),
    "not JSON": ("{this is not json", "unreadable JSON"),
    "non-UTF-8": ("\udcff\udcfe", "unreadable JSON"),
}


@pytest.mark.parametrize("case", sorted(DOCUMENT_CASES))
def test_bad_designator_lines_cost_only_themselves(goods, tmp_path, case):
    episodes, _ = goods
    line, message = DOCUMENT_CASES[case]
    folder = tmp_path / "docs"
    folder.mkdir()
    owl_path = write_goals(folder, [goal(7)], seed=7)
    good_lines = (folder / "logged_designators.json").read_text(encoding="utf-8").splitlines()
    (folder / "logged_designators.bson").unlink()
    data = ("\n".join([good_lines[0], line, *good_lines[1:]]) + "\n").encode("utf-8", "surrogateescape")
    (folder / "logged_designators.json").write_bytes(data)
    summary = learn([episodes[0], owl_path, episodes[1]], tmp_path / "memory", strict=True)
    assert not summary.failed and len(summary.learned) == 3  # every document still resolves
    assert any(message in w for w in summary.warnings), summary.warnings


def test_corrupt_bson_skips_its_episode(goods, tmp_path):
    episodes, reference = goods
    folder = tmp_path / "bson"
    owl_path = write_goals(folder, [goal(8)], seed=8)
    (folder / "logged_designators.json").unlink()
    (folder / "logged_designators.bson").write_bytes(b"\xff\xff\xff\x7f" + b"\x03a\x00" * 50)
    summary = learn([episodes[0], owl_path, episodes[1]], tmp_path / "memory", strict=True)
    assert [s for s, _ in summary.failed] == [str(owl_path)] and "corrupt mongodump file" in summary.failed[0][1]
    assert snapshot(tmp_path / "memory") == reference


def test_designators_nested_too_deep_lose_only_the_deep_part(tmp_path):
    """A location 400 levels deep (written by hand: the log writer itself
    recurses) costs that property, not the episode."""
    ep = Episode(seed=12)
    task = ep.begin_task("UIMA-PERCEIVE", 1.0)
    ident = ep.attach(task, Designator("object", (("TYPE", "MUG"),)), role="perceptionResult")
    ep.end_task(task, 2.0)
    path = ep.write(tmp_path / "deep", bson_file=False)
    deep = '{"NAME": "deep", "_DESIGNATOR_TYPE": "LOCATION"}'
    for _ in range(400):
        deep = '{"AT": ' + deep + ', "_DESIGNATOR_TYPE": "LOCATION"}'
    line = (
        f'{{"_id": {{"$oid": "65a0f0c8aa11bb22cc33dd55"}}, "designator": {{"TYPE": "MUG", "AT": {deep}, '
        f'"_id": "{ident}", "_designator_type": "object"}}}}'
    )
    (tmp_path / "deep" / "logged_designators.json").write_text(line + "\n", encoding="utf-8")
    summary = learn([path], tmp_path / "memory", strict=True)
    assert summary.learned, summary.failed
    assert any("deeper than 32 levels" in w for w in summary.warnings)
    keys = {k for f in Memory.open(tmp_path / "memory").task_counts for k, _ in f.properties}
    assert "object.TYPE" in keys


def test_a_reader_bug_costs_one_episode(goods, tmp_path, monkeypatch):
    """Whatever an episode's reading raises, the batch goes on (item 2)."""
    episodes, reference = goods
    bad = write_goals(tmp_path / "bug", [goal(9)], seed=9)
    learn_module = importlib.import_module("memory_builder.episodes")

    real = learn_module.read_owl
    monkeypatch.setattr(
        learn_module,
        "read_owl",
        lambda path: (_ for _ in ()).throw(KeyError("boom")) if Path(path).parent.name == "bug" else real(path),
    )
    summary = learn([episodes[0], bad, episodes[1]], tmp_path / "memory")
    assert [s for s, _ in summary.failed] == [str(bad)] and "KeyError" in summary.failed[0][1]
    assert snapshot(tmp_path / "memory") == reference


def test_budgets_skip_what_exceeds_them(goods, tmp_path, monkeypatch):
    episodes, reference = goods
    learn_module = importlib.import_module("memory_builder.episodes")

    monkeypatch.setattr(xml_guard, "EPISODE_SECONDS", 0.3)
    real = learn_module.read_owl
    slow = write_goals(tmp_path / "slow", [goal(10)], seed=10)

    def read_slowly(path):
        if Path(path).parent.name == "slow":
            time.sleep(5)
        return real(path)

    monkeypatch.setattr(learn_module, "read_owl", read_slowly)
    summary = learn([episodes[0], slow, episodes[1]], tmp_path / "memory", jobs=1)
    assert [s for s, _ in summary.failed] == [str(slow)] and re.search(r"longer than 0\.3\d* s", summary.failed[0][1])
    monkeypatch.setattr(learn_module, "read_owl", real)
    monkeypatch.setattr(xml_guard, "MAX_OWL_BYTES", 1000)
    summary = learn([slow], tmp_path / "memory")
    assert "more than the limit of 1,000" in summary.failed[0][1]
    assert snapshot(tmp_path / "memory") == reference


@pytest.mark.parametrize("label", ["", " ", "\t\n"])
def test_blank_failure_labels_are_not_successes(tmp_path, label):
    ep = Episode(seed=11)
    handler = ep.begin_task("WITH-FAILURE-HANDLING", 1.0)
    task = ep.begin_task("GOAL-ACHIEVE", 1.1, parent=handler, goal_pattern=[["ARMS-PARKED"]])
    ep.fail(task, label, 1.2)
    ep.catch(handler, task)
    ep.end_task(task, 1.3, success=False)
    summary = learn([ep.write(tmp_path / "ep")], tmp_path / "memory")
    failures = {f.failure for f in Memory.open(tmp_path / "memory").task_counts}
    assert failures == {"UNKNOWN-FAILURE"} and any("blank failure label" in w for w in summary.warnings)


MEMORY_DAMAGE = {
    "missing episode field": (lambda d: d["episodes"][0].pop("tasks"), "$.episodes[0]: must contain ['tasks']"),
    "task_formulas not a list": (lambda d: d.update(task_formulas={"a": 1}), "$.task_formulas"),
    "count as a string": (lambda d: d["task_formulas"][0].__setitem__(8, "3"), "$.task_formulas[0][8]"),
    "count as a float": (lambda d: d["task_formulas"][0].__setitem__(8, 1.0), "$.task_formulas[0][8]"),
    "negative count": (lambda d: d["task_formulas"][0].__setitem__(8, -2), "bigger than or equal to 1"),
    "dropped_contexts null": (lambda d: d.update(dropped_contexts=None), "$.dropped_contexts"),
    "constant not a number": (lambda d: d.update(constant="big"), "$.constant"),
    "negative constant": (lambda d: d.update(constant=-3.0), "$.constant"),
    "huge constant": (lambda d: d.update(constant=1e16), "$.constant"),
    "episodes an object": (lambda d: d.update(episodes={}), "$.episodes"),
    "duplicate episode": (lambda d: d["episodes"].append(dict(d["episodes"][0])), "a duplicate of an earlier entry"),
}


@pytest.mark.parametrize("case", sorted(MEMORY_DAMAGE))
def test_a_damaged_memory_json_names_the_field(goods, tmp_path, capsys, case):
    episodes, _ = goods
    learn(episodes[:1], tmp_path / "memory")
    path = Memory.open(tmp_path / "memory").memory_path
    data = json.loads(path.read_text())
    damage, message = MEMORY_DAMAGE[case]
    damage(data)
    path.write_text(json.dumps(data))
    before = snapshot(tmp_path / "memory")
    with pytest.raises(MemoryFormatError, match="field") as info:
        Memory.open(tmp_path / "memory")
    assert message in str(info.value) and "memory.json" in str(info.value)
    for argv in (
        ["learn", str(episodes[1]), "--memory", str(tmp_path / "memory")],
        ["info", "--memory", str(tmp_path / "memory")],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    # questions read the generation's formulas.sqlite, not memory.json: they are still answered ...
    success = ["success", "--memory", str(tmp_path / "memory"), "--task", "ACHIEVE", "--goal", "X"]
    assert main(success) == 0
    # ... and where memory.json is needed, the damage is named
    with pytest.raises(MemoryFormatError, match="field") as info:
        RobotMemory(tmp_path / "memory").memory  # noqa: B018
    assert message in str(info.value)
    assert snapshot(tmp_path / "memory") == before


def test_infinity_and_nan_in_memory_json_are_refused(goods, tmp_path):
    learn(goods[0][:1], tmp_path / "memory")
    path = Memory.open(tmp_path / "memory").memory_path
    text = path.read_text()
    data = json.loads(text)
    path.write_text(text.replace(json.dumps(data["constant"]), "Infinity", 1))
    with pytest.raises(MemoryFormatError, match="Infinity"):
        Memory.open(tmp_path / "memory")


@pytest.mark.parametrize("name", ["memory.mln", "memory-taskless.mln", "training.db", "memory.pracmln"])
def test_damaged_derived_files_are_detected_and_regenerated(goods, tmp_path, capsys, name):
    episodes, _ = goods
    learn(episodes, tmp_path / "memory")
    memory = Memory.open(tmp_path / "memory")
    good = (memory.generation / name).read_bytes()
    (memory.generation / name).write_bytes(good[: len(good) // 2] + b"garbage")
    assert Memory.open(tmp_path / "memory").damaged() == [name]
    if name.endswith(".mln"):  # queries on the whole MLN refuse it; the indexed ones answer from memory.json
        mug = Designator("object", (("TYPE", "MUG"), ("COLOR", "RED")))
        question = ("ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": mug})
        taskless = name == "memory-taskless.mln"
        with pytest.raises(MemoryFormatError, match="robot-memory learn --memory"):
            whole = RobotMemory(tmp_path / "memory", indexed=False)
            whole.query(
                "propertyValue(Property0_0,?v)", parameters={"?OBJ": mug}
            ) if taskless else whole.success_probability(*question)
        assert RobotMemory(tmp_path / "memory").success_probability(*question).experience
    assert main(["learn", "--memory", str(tmp_path / "memory")]) == 0
    assert "regenerated" in capsys.readouterr().err
    repaired = Memory.open(tmp_path / "memory")
    assert repaired.damaged() == [] and (repaired.generation / name).read_bytes() == good
    RobotMemory(tmp_path / "memory")


def test_a_deleted_memory_json_is_never_overwritten(goods, tmp_path, capsys):
    episodes, _ = goods
    learn(episodes[:1], tmp_path / "memory")
    Memory.open(tmp_path / "memory").memory_path.unlink()
    before = snapshot(tmp_path / "memory")
    assert main(["learn", str(episodes[1]), "--memory", str(tmp_path / "memory")]) == 2
    assert "no memory.json" in capsys.readouterr().err
    assert snapshot(tmp_path / "memory") == before


def test_an_unusable_lock_or_directory_is_a_clear_error(goods, tmp_path, capsys, monkeypatch):
    episodes, _ = goods
    (tmp_path / "memory").mkdir()
    (tmp_path / "memory" / ".lock").mkdir()
    assert main(["learn", str(episodes[0]), "--memory", str(tmp_path / "memory")]) == 2
    err = capsys.readouterr().err
    assert "cannot lock the memory for writing" in err and "Traceback" not in err
    import memory_builder.storage as storage

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(storage.os, "mkdir", refuse)  # a read-only directory, even for root
    with pytest.raises(StorageError, match="cannot lock the memory for writing .*Permission denied.*writable"):
        learn(episodes[:1], tmp_path / "readonly")


@pytest.mark.slow
def test_a_lock_held_by_a_stopped_learner_times_out_clearly(goods, tmp_path, caplog):
    episodes, _ = goods
    memory_dir = tmp_path / "memory"
    learn(episodes[:1], memory_dir)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from memory_builder import Memory\n"
            "with Memory.lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)",
            str(memory_dir),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(StorageError, match="stayed locked for 2 s"):
            learn(episodes[1:], memory_dir, lock_timeout=2.0)
        assert any("waiting for" in r.getMessage() for r in caplog.records)
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.parametrize("constant", ["inf", "nan", "-1", "0", "1e16"])
def test_unusable_constants_are_refused(goods, tmp_path, capsys, constant):
    episodes, _ = goods
    assert main(["learn", str(episodes[0]), "--memory", str(tmp_path / "memory"), "--constant", constant]) == 2
    assert "the constant c must be" in capsys.readouterr().err
    assert not (tmp_path / "memory" / "memory.json").exists()


@pytest.mark.parametrize("constant", [0.5, 30.0, 1e3, 1e6])
def test_queries_are_right_for_every_constant_learn_accepts(tmp_path, constant):
    path = write_goals(tmp_path / "ep", [goal(0), goal(1), goal(2, failure="DROPPED")])
    learn([path], tmp_path / "memory", constant=constant)
    estimate = RobotMemory(tmp_path / "memory").success_probability(
        "ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": Designator("object", (("TYPE", "MUG"), ("COLOR", "RED")))}
    )
    total = estimate.success + sum(p for _, p in estimate.failures.ranking)
    assert total == pytest.approx(1.0, abs=1e-9) and 0 <= estimate.success <= 1
    if constant >= 30:  # exp(c) >> worlds: the closed form 2 : 1 of the counts
        assert estimate.success == pytest.approx(2 / 3, abs=1e-6)


def test_learned_keys_come_back_escaped(tmp_path, capsys):
    """Output injection: a logged key full of CRAM syntax, or with ``::``,
    comes back from ``complete --json`` as one key of the same designator."""
    key = 'NOTE "x") (TYPE KNIFE) (AT (a location (name "stove"))) (X'
    designator = Designator("object", (("TYPE", "MUG"), (key, "hi"), ("A::B", "c")))
    learn(
        [write_goals(tmp_path / "ep", [Goal([["OBJECT-IN-HAND", "?OBJ"]], {"?OBJ": designator})])], tmp_path / "memory"
    )
    assert (
        main(["complete", "--memory", str(tmp_path / "memory"), *IN_HAND, "--parameter", "?OBJ=(:type :mug)", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    (candidate,) = [c for c in out["candidates"] if len(c["steps"]) == 2]
    parsed = parse_designator(candidate["designator"])
    assert sorted(parsed.properties) == sorted(designator.properties)
    assert [p for p in parsed.properties if p[0] == "TYPE"] == [("TYPE", "MUG")]


def test_query_size_is_bounded(goods, tmp_path, capsys):
    episodes, _ = goods
    learn(episodes, tmp_path / "memory")
    memory = RobotMemory(tmp_path / "memory")
    many = Designator("object", (("TYPE", "MUG"), ("COLOR", "RED")) + tuple((f"K{i}", f"v{i}") for i in range(400)))
    estimate = memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": many})
    plain = memory.success_probability(
        "ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": Designator("object", many.properties[:2])}
    )
    assert estimate.experience and 0.5 < estimate.success < 1.0  # never failed: the rule of succession
    assert estimate.success == pytest.approx(plain.success, abs=1e-9)  # 400 unknown properties cost nothing
    too_many = "(an object " + " ".join(f"(k{i} v)" for i in range(65)) + ")"
    assert main(["success", "--memory", str(tmp_path / "memory"), *IN_HAND, "--parameter", f"?OBJ={too_many}"]) == 2
    assert "65 properties, more than the limit of 64" in capsys.readouterr().err
    deep = "(an object " + "(at (a location " * 40 + '(name "x")' + "))" * 40 + ")"
    with pytest.raises(DesignatorSyntaxError, match="nested deeper than 32"):
        parse_designator(deep)
    with pytest.raises(QueryError, match="predicates"):
        memory.query("flies(Task)", "ACHIEVE", "X")


def test_every_refusal_names_the_file(tmp_path):
    for name, (file_name, content, _) in sorted(OWL_CASES.items()):
        path = bad_file(tmp_path / name.replace(" ", "-"), file_name, content)
        with pytest.raises(LogError) as info:
            from memory_builder.episodes import EpisodeSource, read_episode

            read_episode(EpisodeSource(path, None))
        assert str(path) in str(info.value), name


# -- NEEMs ---------------------------------------------------------------

NEEM_PREFIXES = (
    "@prefix dul: <http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#> .\n"
    "@prefix soma: <http://www.ease-crc.org/ont/SOMA.owl#> .\n"
    "@prefix knowrob: <http://knowrob.org/kb/knowrob.owl#> .\n"
    "@prefix owl: <http://www.w3.org/2002/07/owl#> .\n"
)


def soma_turtle(*lines: str) -> str:
    """A SOMA NEEM of one picking-up action (succeeded), plus ``lines``."""
    return NEEM_PREFIXES + "\n".join(
        (
            "soma:Pick_1 a soma:PickingUp .",
            "dul:Action_A a dul:Action ; dul:executesTask soma:Pick_1 ;",
            "    soma:hasExecutionState soma:ExecutionState_Succeeded .",
            *lines,
        )
    )


def cram_turtle(*lines: str) -> str:
    return NEEM_PREFIXES + "\n".join(("knowrob:Reaching_A a knowrob:Reaching ; knowrob:taskSuccess true .", *lines))


def triples_dump(documents: list[dict]) -> bytes:
    import bson

    return b"".join(bson.encode(d) for d in documents)


_TRIPLE = {"s": "http://x.org/a#Action_A", "p": "http://www.w3.org/1999/02/22-rdf-syntax-ns#type", "o": "x"}

#: name -> (file name, content, what the skip message says)
NEEM_CASES = {
    "ontology only (JSON-LD)": (
        "neem.jsonld",
        json.dumps(
            [
                {
                    "@id": "http://www.ease-crc.org/ont/SOMA.owl#PickingUp",
                    "@type": ["http://www.w3.org/2002/07/owl#Class"],
                }
            ]
        ),
        "no action individual",
    ),
    "ontology only (Turtle)": (
        "neem.ttl",
        NEEM_PREFIXES + "soma:PickingUp a owl:Class .",
        "an ontology without an episode",
    ),
    "two outcomes (SOMA)": (
        "neem.ttl",
        soma_turtle("dul:Action_A soma:hasExecutionState soma:ExecutionState_Failed ."),
        "two conflicting outcomes",
    ),
    "two outcomes (cram_cloud_logger)": (
        "neem.ttl",
        cram_turtle("knowrob:Reaching_A knowrob:taskSuccess false ."),
        "two conflicting outcomes",
    ),
    "subAction cycle": (
        "neem.ttl",
        cram_turtle(
            "knowrob:Reaching_B a knowrob:Reaching ; knowrob:taskSuccess true ; knowrob:subAction knowrob:Reaching_A .",
            "knowrob:Reaching_A knowrob:subAction knowrob:Reaching_B .",
        ),
        "sub-action cycle",
    ),
    "hasConstituent cycle": (
        "neem.ttl",
        soma_turtle(
            "dul:Action_B a dul:Action ; dul:executesTask soma:Pick_1 ; dul:hasConstituent dul:Action_A .",
            "dul:Action_A dul:hasConstituent dul:Action_B .",
        ),
        "sub-action cycle",
    ),
    "action its own sub-action": (
        "neem.ttl",
        soma_turtle("dul:Action_A dul:hasConstituent dul:Action_A ."),
        "its own sub-action",
    ),
    "empty time scope": (
        "triples.bson",
        triples_dump([dict(_TRIPLE, scope={"time": {"since": 20.0, "until": 10.0}})]),
        "time scope is empty",
    ),
    "cut-short triples.bson": ("triples.bson", triples_dump([_TRIPLE] * 5)[:-7], "not a whole mongodump"),
    "not a triple": ("triples.bson", triples_dump([{"name": "x"}]), "not a triple"),
    "remote @context": (
        "neem.jsonld",
        json.dumps({"@context": "https://example.org/context.jsonld", "@id": "x"}),
        "which would be fetched; refused",
    ),
    "not JSON": ("neem.jsonld", "{not json", "not readable JSON"),
    "broken Turtle": ("neem.ttl", NEEM_PREFIXES + "soma:x a", "not a readable Turtle file"),
}


@pytest.mark.parametrize("case", sorted(NEEM_CASES))
def test_a_bad_neem_costs_only_its_episode(goods, tmp_path, case):
    episodes, reference = goods
    name, content, message = NEEM_CASES[case]
    bad = bad_file(tmp_path / "bad" / "neem_1", name, content)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = learn([episodes[0], bad.parent, episodes[1]], tmp_path / "memory")
    assert [s for s, _ in summary.failed] == [str(bad)], summary.failed
    assert message in summary.failed[0][1] and str(bad) in summary.failed[0][1], summary.failed
    assert summary.learned == [str(e) for e in episodes]
    assert snapshot(tmp_path / "memory") == reference
