"""A small run of the protocol: every CSV, the learned memory, resuming (the CLI: test_evaluation)."""

import pytest

from queries import parse_designator
from sim_eval import protocol
from sim_eval.csv_files import read_csv
from sim_eval.protocol import Config, run

pytestmark = pytest.mark.slow  # runs the pybullet kitchen

SMALL = Config(n_train=1, n_test=1, n_objects=3, seed=0)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    return out, run(out, SMALL)


def test_two_kitchen_run_writes_every_csv_and_learns(small_run):
    out, results = small_run
    for phase in ("training", "informed", "naive"):
        rows = read_csv(out / f"{phase}.csv")
        assert len(rows) == 3 and rows == [{k: str(v) for k, v in r.items()} for r in results[phase]]
        assert {"kitchen", "object", "type", "location", "success", "failure", "designator"} <= set(rows[0])
        kitchen = "train-00" if phase == "training" else "test-00"
        assert (out / phase / kitchen / "log.owl").exists()
    naive = read_csv(out / "naive.csv")
    assert all(1 <= int(r["tries"]) <= 7 for r in naive)
    assert all(int(r["success"]) or int(r["tries"]) == 7 for r in naive)
    assert any(
        k.startswith("DUMMY-KEY")
        for k in parse_designator(read_csv(out / "informed.csv")[0]["designator"]).keys()  # noqa: SIM118 -- a designator, not a dict
    )
    assert (out / "memory" / "memory.mln").exists()
    assert "LOC ?OBJ ?LOC" in (out / "memory" / "memory.mln").read_text()


def test_finished_kitchens_are_not_redone(small_run, monkeypatch):
    out, results = small_run
    monkeypatch.setattr(protocol, "run_kitchen", lambda *a, **k: pytest.fail("finished kitchen rerun"))
    assert run(out, SMALL) == {p: [{k: str(v) for k, v in r.items()} for r in rows] for p, rows in results.items()}
    with pytest.raises(ValueError, match="cannot be resumed"):
        run(out, Config(n_train=2, n_test=1, n_objects=3))


def test_interrupted_run_resumes(tmp_path, monkeypatch):
    calls = []
    real = protocol.run_kitchen

    def counting(kitchen, *args, **kwargs):
        calls.append(kitchen.name)
        if kitchen.name == "train-01" and len(calls) == 2:
            raise KeyboardInterrupt
        return real(kitchen, *args, **kwargs)

    monkeypatch.setattr(protocol, "run_kitchen", counting)
    config = Config(n_train=2, n_test=0, n_objects=2)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, config, learner=lambda folders, memory: None)
    run(tmp_path, config, learner=lambda folders, memory: None)
    assert calls == ["train-00", "train-01", "train-01"]
    assert len(read_csv(tmp_path / "training.csv")) == 4
