"""Learning into a memory: formulas, weights, lifelong learning, files, errors,
locking and the CLI."""

from __future__ import annotations

import importlib
import json
import math
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pracmln import MLN, Database
from pracmln.utils.project import MLNProject

from memory_builder import EpisodeSkipped, LogError, Memory, NotAMemoryError, learn, merge
from memory_builder.weights import merge_weight
from robot_memory_cli.main import main
from tests.helpers.log_samples import generated_episode, snapshot, write_raw_episode

LISTING_4_26 = (
    'name(?t,"ACHIEVE") ^ failure(?t," ") ^ goalPattern(?t,"OBJECT-IN-HAND ?OBJ") ^ '
    'goalParameter(?d,?t) ^ goalParameterKey(?d,"?OBJ") ^ designatorProperty(?p0,?d) ^ '
    'propertyKey(?p0,"object.AT::location.ON") ^ propertyValue(?p0,"Cupboard") ^ '
    'designatorProperty(?p1,?d) ^ propertyKey(?p1,"object.TYPE") ^ propertyValue(?p1,"MUG")'
)


def test_raw_episode_gives_the_thesis_formulas(tmp_path):
    summary = learn([write_raw_episode(tmp_path / "ep")], tmp_path / "mem", weights="closed-form")
    memory = Memory.open(tmp_path / "mem")
    weights = memory.task_mln.weights()
    assert len(weights) == 3 and summary.learned and not summary.failed
    assert weights[LISTING_4_26] == pytest.approx(memory.constant)  # count 1: w = c
    taskless = memory.taskless_mln.weights()
    assert (
        'designatorProperty(?p0,?d) ^ propertyKey(?p0,"object.AT::location.ON") ^ propertyValue(?p0,"Cupboard")'
        ' ^ designatorProperty(?p1,?d) ^ propertyKey(?p1,"object.TYPE") ^ propertyValue(?p1,"MUG")'
    ) in taskless
    mln = memory.task_mln.load_mln()
    assert len(mln.formulas) == 3 and len(mln.predicates) == 8
    assert len(memory.taskless_mln.load_mln().predicates) == 3
    dbs = memory.task_mln.load_databases()
    assert len(dbs) == 3 and all(len(db.evidence) == 11 for db in dbs)


def test_weights_are_constant_plus_log_count(tmp_path):
    episodes = [generated_episode(seed).write(tmp_path / f"ep{seed}") for seed in range(3)]
    learn(episodes, tmp_path / "mem", constant=25, weights="closed-form")
    memory = Memory.open(tmp_path / "mem")
    assert memory.constant == 25
    assert set(memory.task_counts.values()) == {3}  # three episodes with the same content
    assert list(memory.task_mln.weights().values()) == pytest.approx([25 + math.log(3)] * memory.formula_count)
    mln = MLN.load(str(memory.task_mln.mln_path), logic="FirstOrderLogic", grammar="PRACGrammar")
    assert {round(float(f.weight), 6) for f in mln.formulas} == {round(25 + math.log(3), 6)}


def test_empty_key_and_keyed_parameters_learn_alike(tmp_path):
    learn([generated_episode(1).write(tmp_path / "a")], tmp_path / "m1")
    learn([generated_episode(1, keyed=True).write(tmp_path / "b")], tmp_path / "m2")
    assert Memory.open(tmp_path / "m1").task_counts == Memory.open(tmp_path / "m2").task_counts


def test_beyond_thesis_shapes_are_learned(tmp_path):
    learn([generated_episode(1).write(tmp_path / "a")], tmp_path / "mem")
    counts = Memory.open(tmp_path / "mem").task_counts
    perceive = [f for f in counts if f.name == "PERCEIVE-OBJECT"]
    assert [f.properties for f in perceive] == [(("<no property>", " "), ("object.TYPE", "MUG"))]
    park = [f for f in counts if f.name == "PARK-ARMS"]
    assert [(f.parameter, f.properties) for f in park] == [
        (" ", (("<no other property>", " "), ("<no property>", " ")))
    ]


def test_relearning_an_episode_is_detected(tmp_path):
    folder = write_raw_episode(tmp_path / "ep")
    learn([folder], tmp_path / "mem")
    before = snapshot(tmp_path / "mem")
    summary = learn([folder], tmp_path / "mem")
    assert summary.already_known == [str(folder / "log.owl")] and not summary.learned
    assert snapshot(tmp_path / "mem") == before


def test_a_run_is_learned_once_whatever_its_documents(tmp_path):
    """A run learned from its OWL file alone is the same run when its dump
    turns up: learning it again would count its tasks twice (run_identity)."""
    with_documents = write_raw_episode(tmp_path / "ep")
    alone = tmp_path / "owl-alone"
    alone.mkdir()
    (alone / "log.owl").write_bytes((with_documents / "log.owl").read_bytes())
    learn([alone], tmp_path / "mem")
    before = snapshot(tmp_path / "mem")
    summary = learn([with_documents], tmp_path / "mem")
    assert summary.already_known == [str(with_documents / "log.owl")] and not summary.learned
    (notice,) = summary.notices
    assert notice.startswith(f"{with_documents / 'log.owl'}: the same robot run as {alone / 'log.owl'} ")
    assert "learn its episodes into a new memory" in notice
    assert snapshot(tmp_path / "mem") == before
    learn([with_documents], tmp_path / "other")
    with pytest.raises(ValueError, match="share 1 episodes or robot runs"):
        merge(tmp_path / "mem", tmp_path / "other", tmp_path / "merged")
    assert not (tmp_path / "merged" / "memory.json").exists()


POOL_SIZE = 6


@pytest.fixture(scope="module")
def pool(tmp_path_factory):
    root = tmp_path_factory.mktemp("pool")
    objects = ["MUG", "CUP", "PLATE"]
    return [
        generated_episode(i, obj=objects[i % 3], place=["Cupboard", "Table"][i % 2], fail=i % 2 == 0).write(
            root / f"ep{i}"
        )
        for i in range(POOL_SIZE)
    ]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.permutations(range(POOL_SIZE)), st.integers(1, POOL_SIZE))
def test_one_at_a_time_equals_all_at_once(pool, order, n):
    chosen = [pool[i] for i in order[:n]]
    with tempfile.TemporaryDirectory() as tmp:
        learn(sorted(chosen), Path(tmp) / "all")
        for episode in chosen:
            learn([episode], Path(tmp) / "single")
        assert snapshot(Path(tmp) / "all") == snapshot(Path(tmp) / "single")


def _another_learner_meanwhile(monkeypatch, batch: int, episodes: list, memory_dir: Path, then=None):
    """Make learn_sources' reading of a batch of ``batch`` episodes learn
    ``episodes`` into ``memory_dir`` (another learner, between the reading and
    the lock) before it hands on its results; then call ``then``."""
    module = importlib.import_module("memory_builder.episode_readers")
    original = module.read_episodes

    def reading(sources, options, jobs=None):
        results = list(original(sources, options, jobs))
        if len(sources) == batch:
            learn(episodes, memory_dir)
            if then is not None:
                then()
        yield from results

    monkeypatch.setattr(module, "read_episodes", reading)


def test_episodes_another_learner_saves_meanwhile_are_counted_once(tmp_path, monkeypatch):
    """Counts are summed while episodes are read (running_counts); what another
    learner saved before the lock is taken away again."""
    episodes = [generated_episode(i, fail=i % 2 == 1).write(tmp_path / f"ep{i}") for i in range(5)]
    learn(episodes, tmp_path / "at-once")
    learn(episodes[:1], tmp_path / "mem")
    _another_learner_meanwhile(monkeypatch, len(episodes), [episodes[1], episodes[3]], tmp_path / "mem")
    summary = learn(episodes, tmp_path / "mem")
    assert summary.learned == [str(episodes[i]) for i in (2, 4)]
    assert sorted(summary.already_known) == sorted(str(episodes[i]) for i in (0, 1, 3))
    assert snapshot(tmp_path / "mem") == snapshot(tmp_path / "at-once")


def test_an_episode_changed_while_it_is_learned_changes_nothing(tmp_path, monkeypatch):
    episodes = [generated_episode(i).write(tmp_path / f"ep{i}") for i in range(3)]
    owl = episodes[1]

    def edit():
        owl.write_bytes(owl.read_bytes() + b"\n<!-- edited -->\n")

    _another_learner_meanwhile(monkeypatch, len(episodes), [episodes[1]], tmp_path / "mem", then=edit)
    with pytest.raises(LogError, match="changed while it was being learned"):
        learn(episodes, tmp_path / "mem")
    assert Memory.open(tmp_path / "mem").stats()["episodes"] == 1  # the other learner's


def test_the_document_cache_keeps_the_last_files_only(tmp_path, monkeypatch):
    """A shared dump is read once for its episodes side by side, but a call of
    many episodes does not keep every episode's documents."""
    module = importlib.import_module("memory_builder.episodes")
    files = [write_raw_episode(tmp_path / f"ep{i}") / "logged_designators.json" for i in range(module.CACHED_FILES + 2)]
    reads, original = [], module.read_json_lines
    monkeypatch.setattr(module, "read_json_lines", lambda path: reads.append(path) or original(path))
    cache = module.DocumentCache()
    for path in files + files[-1:] + files[:1]:
        index, _ = cache.index(path, set())
        assert index
    assert reads == files + files[:1]  # the last file again from the cache; the first was let go


def test_merge_adds_counts(pool, tmp_path):
    learn(pool[:3], tmp_path / "a")
    learn(pool[3:], tmp_path / "b")
    learn(pool, tmp_path / "all")
    merged = merge(tmp_path / "a", tmp_path / "b", tmp_path / "merged")
    whole = Memory.open(tmp_path / "all")
    assert merged.task_counts == whole.task_counts and merged.constant == whole.constant
    assert (tmp_path / "merged" / "memory.mln").read_bytes() == (tmp_path / "all" / "memory.mln").read_bytes()
    a, b = Memory.open(tmp_path / "a"), Memory.open(tmp_path / "b")
    c = whole.constant
    for key, n in whole.task_counts.items():
        if a.task_counts[key] and b.task_counts[key]:  # the thesis's merge rule agrees with adding counts
            w = merge_weight(c + math.log(a.task_counts[key]), c + math.log(b.task_counts[key]), c)
            assert w == pytest.approx(c + math.log(n))
    with pytest.raises(ValueError, match="share"):
        merge(tmp_path / "a", tmp_path / "all", tmp_path / "twice")


def test_constant_is_chosen_checked_and_overridable(pool, tmp_path):
    learn(pool, tmp_path / "mem")
    memory = Memory.open(tmp_path / "mem")
    checks = memory.constant_checks()
    assert all(check.ok for check in checks)
    assert math.exp(memory.constant) >= 1e6 * math.exp(checks[0].ln_worlds)
    assert memory.constant == math.ceil(max(c.ln_worlds for c in checks) + math.log(1e6))
    summary = learn(pool[:1], tmp_path / "small", constant=2.0)
    assert Memory.open(tmp_path / "small").constant == 2.0
    assert any("VIOLATED" in w for w in summary.warnings)
    assert json.loads((tmp_path / "small" / "memory.json").read_text())["constant_user_set"] is True


@pytest.mark.parametrize("weights", ["closed-form", "calibrated"])
def test_project_archive_opens_in_pracmln(pool, tmp_path, weights):
    learn(pool[:2], tmp_path / "mem", weights=weights)
    memory = Memory.open(tmp_path / "mem")
    with zipfile.ZipFile(memory.project_path) as archive:
        names = set(archive.namelist())
        for conf in ("learn.conf", "query.conf"):
            settings_ = eval(archive.read(conf).decode())  # pracmln reads them with eval()
            assert settings_["grammar"] == "PRACGrammar" and settings_["multicore"] == 0
    assert {"mlns/memory.mln", "mlns/memory-taskless.mln", "dbs/training.db", "dbs/training-taskless.db"} <= names
    project = MLNProject.open(str(memory.project_path))
    mln = project.loadmln("query")  # query.conf names memory.mln and the success query
    assert len(mln.formulas) == memory.formula_count
    assert len(project.loaddb(mln, "query")) == 1  # success-query.db: one evidence database
    assert len(project.loaddb(mln, "learn")) == len(memory.task_counts)  # learn.conf: training.db
    assert len(project.loadmln("learn", "memory-taskless.mln").formulas) == memory.taskless_formula_count
    via_path = MLN.load(f"{memory.project_path}:memory.mln", logic="FirstOrderLogic", grammar="PRACGrammar")
    assert len(Database.load(via_path, f"{memory.project_path}:training.db")) == len(memory.task_counts)


def test_open_requires_a_memory(tmp_path):
    with pytest.raises(NotAMemoryError):
        Memory.open(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(NotAMemoryError):
        Memory.open(tmp_path / "empty")


@pytest.mark.parametrize("damage", ["owl", "bson", "cycle", "missing"])
def test_bad_episode_aborts_or_is_skipped_without_touching_the_memory(pool, tmp_path, damage):
    learn(pool[:2], tmp_path / "mem")
    before = snapshot(tmp_path / "mem")
    bad = generated_episode(99).write(tmp_path / "bad")
    if damage == "owl":
        bad.write_text(bad.read_text()[:-40])
    elif damage == "bson":
        (tmp_path / "bad" / "logged_designators.json").unlink()
        (tmp_path / "bad" / "logged_designators.bson").write_bytes(b"\x05\x00\x00")
    elif damage == "cycle":
        text = bad.read_text()
        root = text.split('<knowrob:subAction rdf:resource="&log;')[-1].split('"')[0]
        child = text.split('<knowrob:subAction rdf:resource="&log;')[1].split('"')[0]
        bad.write_text(
            text.replace(
                f'<owl:NamedIndividual rdf:about="&log;{child}">\n',
                f'<owl:NamedIndividual rdf:about="&log;{child}">\n'
                f'        <knowrob:subAction rdf:resource="&log;{root}"/>\n',
            )
        )
    else:  # a missing document skips the episode only in strict mode
        (tmp_path / "bad" / "logged_designators.bson").unlink()
        lines = (tmp_path / "bad" / "logged_designators.json").read_text().splitlines()
        (tmp_path / "bad" / "logged_designators.json").write_text("\n".join(lines[1:]) + "\n")
    strict = damage == "missing"
    with pytest.raises(LogError) as info:
        learn([pool[2], bad], tmp_path / "mem", on_error="abort", strict=strict)
    assert str(tmp_path / "bad") in str(info.value)
    assert snapshot(tmp_path / "mem") == before
    with pytest.warns(EpisodeSkipped):
        summary = learn([pool[2], bad], tmp_path / "mem", strict=strict)
    assert [s for s, _ in summary.failed] == [str(bad)] and summary.learned == [str(pool[2])]


def test_concurrent_learners_lose_no_update(pool, tmp_path):
    memory_dir = tmp_path / "mem"
    script = "import sys; from memory_builder import learn; [learn([p], sys.argv[1]) for p in sys.argv[2:]]"
    halves = [pool[0::2], pool[1::2]]
    processes = [subprocess.Popen([sys.executable, "-c", script, str(memory_dir), *map(str, half)]) for half in halves]
    assert [p.wait(timeout=300) for p in processes] == [0, 0]
    memory = Memory.open(memory_dir)
    assert len(memory.episodes) == POOL_SIZE
    learn(pool, tmp_path / "sequential")
    assert memory.task_counts == Memory.open(tmp_path / "sequential").task_counts


def test_cli_learn_and_info(pool, tmp_path, capsys):
    assert main(["learn", str(pool[0]), str(pool[1]), "--memory", str(tmp_path / "mem"), "--constant", "30"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("learned 2 episode(s)") and "c = 30" in line
    assert main(["info", "--memory", str(tmp_path / "mem"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert {"episodes": 2, "constant": 30.0}.items() <= info.items()
    assert info["formulas"] == Memory.open(tmp_path / "mem").formula_count and info["tasks"] > 0
    assert main(["info", "--memory", str(tmp_path / "nothing")]) == 2
    assert "not a robot memory" in capsys.readouterr().err
    assert main(["learn", str(tmp_path / "missing"), "--memory", str(tmp_path / "mem")]) == 2


def test_cli_keep_goal_perform_needs_a_new_memory(pool, tmp_path, capsys):
    assert main(["learn", str(pool[0]), "--memory", str(tmp_path / "mem")]) == 0
    before = snapshot(tmp_path / "mem")
    assert main(["learn", str(pool[1]), "--memory", str(tmp_path / "mem"), "--keep-goal-perform"]) == 2
    assert snapshot(tmp_path / "mem") == before
    assert main(["learn", str(pool[1]), "--memory", str(tmp_path / "m2"), "--keep-goal-perform"]) == 0
    assert any(f.name == "PERFORM" for f in Memory.open(tmp_path / "m2").task_counts)


def test_worker_processes_learn_the_same_memory(pool, tmp_path, monkeypatch):
    """Reading episodes in worker processes (one per core, --jobs) changes
    nothing: same memory as one process, bad episodes reported or aborting
    the same way, the memory updated in the given order."""
    learn_module = importlib.import_module("memory_builder.episode_readers")

    episodes = pool + [
        generated_episode(50 + i, obj="BOWL", place="Sink").write(tmp_path / f"more{i}")
        for i in range(learn_module.PARALLEL_THRESHOLD)
    ]
    pools = []
    real_pool = learn_module.ProcessPoolExecutor
    monkeypatch.setattr(
        learn_module, "ProcessPoolExecutor", lambda *a, **k: pools.append(k["max_workers"]) or real_pool(*a, **k)
    )
    learn(episodes, tmp_path / "one", jobs=1)
    learn(episodes, tmp_path / "two", jobs=2)
    assert pools == [2]
    one, two = snapshot(tmp_path / "one"), snapshot(tmp_path / "two")
    assert one == two

    bad = generated_episode(98).write(tmp_path / "bad")
    bad.write_text(bad.read_text()[:-40])
    mixed = episodes[:5] + [bad] + episodes[5:]
    before = snapshot(tmp_path / "two")
    with pytest.raises(LogError) as info:
        learn(mixed, tmp_path / "two", jobs=2, on_error="abort")
    assert str(bad) in str(info.value) and snapshot(tmp_path / "two") == before
    with pytest.warns(EpisodeSkipped):
        summary = learn(mixed, tmp_path / "three", jobs=2)
    assert [s for s, _ in summary.failed] == [str(bad)]
    assert summary.learned == [str(e) for e in episodes]
