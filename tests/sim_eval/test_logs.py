"""Logs: byte-identical for the same seed, in the CRAM format the learner reads."""

from memory_builder.log_writer import Episode
from memory_builder.owl_reader import read_owl
from memory_builder.task_tree import build_tree
from sim_eval.protocol import run_kitchen
from sim_eval.sampling import sample_kitchens
from sim_eval.strategies import informed


def write_log(tmp_path, name, kitchen, seed=0):
    episode = Episode(seed=seed)
    rows = run_kitchen(kitchen, informed, episode)
    episode.write(tmp_path / name)
    return rows


def files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_same_seed_gives_byte_identical_logs(tmp_path):
    kitchen = sample_kitchens(1, 0, 4)[0]
    rows_a = write_log(tmp_path, "a", kitchen)
    rows_b = write_log(tmp_path, "b", sample_kitchens(1, 0, 4)[0])
    assert rows_a == rows_b
    a, b = files(tmp_path / "a"), files(tmp_path / "b")
    assert set(a) == {"log.owl", "logged_designators.bson", "logged_designators.json"}
    assert a == b
    write_log(tmp_path, "c", sample_kitchens(1, 0, 4, seed=1)[0])
    assert files(tmp_path / "c")["log.owl"] != a["log.owl"]


def test_log_has_the_cram_plan_structure(tmp_path):
    kitchen = sample_kitchens(1, 0, 3)[0]
    rows = write_log(tmp_path, "k", kitchen)
    log = read_owl(tmp_path / "k" / "log.owl")
    contexts = {t.context for t in log.tasks.values()}
    assert {
        "WITH-FAILURE-HANDLING",
        "GOAL-ACHIEVE",
        "GOAL-PERCEIVE-OBJECT",
        "UIMA-PERCEIVE",
        "REPLACEABLE-FUNCTION-NAVIGATE",
        "GOAL-PERFORM",
        "PERFORM-ACTION-DESIGNATOR",
    } <= contexts
    roots = build_tree(log)
    assert len(roots) == len(rows)  # one evaluator handler per displacement
    achieve = roots[0].children[0]
    assert achieve.name == "ACHIEVE"
    text = (tmp_path / "k" / "log.owl").read_text()
    assert "(LOC ?OBJ ?LOC)" in text and "(OBJECT-IN-HAND ?OBJ)" in text
    failed = [r for r in rows if not int(r["plan_success"])]
    for row in failed:
        assert row["failure"] in text
