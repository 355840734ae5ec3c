"""A small run of the protocol: every CSV, the learned memory, resuming (the CLI: test_evaluation)."""

import pytest

from queries import RobotMemory, parse_designator
from sim_eval import protocol
from sim_eval.csv_files import read_csv
from sim_eval.protocol import Config, run
from sim_eval.strategies import DISPLACE, OBJECT_PARAMETER

pytestmark = pytest.mark.slow  # runs the pybullet kitchen

SMALL = Config(n_train=1, n_test=1, n_objects=3, seed=0, n_estimate=1)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    return out, run(out, SMALL)


def test_two_kitchen_run_writes_every_csv_and_learns(small_run):
    out, results = small_run
    for phase, kitchens in (("training", ["train-00"]), ("informed", ["test-00", "test-01"]), ("naive", ["test-00"])):
        rows = read_csv(out / f"{phase}.csv")
        assert len(rows) == 3 * len(kitchens) and rows == [{k: str(v) for k, v in r.items()} for r in results[phase]]
        assert {"kitchen", "object", "type", "location", "success", "failure", "designator"} <= set(rows[0])
        assert sorted({r["kitchen"] for r in rows}) == kitchens
        assert all((out / phase / kitchen / "log.owl").exists() for kitchen in kitchens)
    naive = read_csv(out / "naive.csv")
    assert all(1 <= int(r["tries"]) <= 7 for r in naive)
    assert all(int(r["success"]) or int(r["tries"]) == 7 for r in naive)
    assert any(
        k.startswith("DUMMY-KEY")
        for k in parse_designator(read_csv(out / "informed.csv")[0]["designator"]).keys()  # noqa: SIM118 -- a designator, not a dict
    )
    assert (out / "memory" / "memory.mln").exists()
    assert "LOC ?OBJ ?LOC" in (out / "memory" / "memory.mln").read_text()


def test_estimate_kitchens_have_the_memory_s_success_estimate_and_no_completion(small_run):
    out, results = small_run
    estimate, theory = read_csv(out / "estimate.csv"), read_csv(out / "theory.csv")
    assert {r["kitchen"] for r in estimate} == {"test-01"} and {r["kitchen"] for r in theory} == {"test-00"}
    assert set(estimate[0]) == {"kitchen", "object", "type", "location", "x", "y", "z"} | {
        "designator",
        "estimated_success",
        "experience",
    }
    assert not (out / "estimate" / "test-01" / "log.owl").exists()  # no plan ran
    memory = RobotMemory(out / "memory")
    informed = {(r["kitchen"], r["object"]): r["designator"] for r in read_csv(out / "informed.csv")}
    for row in estimate:  # the estimate of the designator the informed test displaced the object with
        assert row["designator"] == informed[(row["kitchen"], row["object"])]
        asked = memory.success_probability(*DISPLACE, {OBJECT_PARAMETER: parse_designator(row["designator"])})
        assert float(row["estimated_success"]) == pytest.approx(asked.success, abs=1e-12)
        assert int(row["experience"]) == int(asked.experience)


def test_finished_kitchens_are_not_redone(small_run, monkeypatch):
    out, results = small_run
    monkeypatch.setattr(protocol, "run_kitchen", lambda *a, **k: pytest.fail("finished kitchen rerun"))
    assert run(out, SMALL) == {p: [{k: str(v) for k, v in r.items()} for r in rows] for p, rows in results.items()}
    with pytest.raises(ValueError, match="cannot be resumed"):
        run(out, Config(n_train=2, n_test=1, n_objects=3, n_estimate=1))


def test_interrupted_run_resumes(tmp_path, monkeypatch):
    calls = []
    real = protocol.run_kitchen

    def counting(kitchen, *args, **kwargs):
        calls.append(kitchen.name)
        if kitchen.name == "train-01" and len(calls) == 2:
            raise KeyboardInterrupt
        return real(kitchen, *args, **kwargs)

    monkeypatch.setattr(protocol, "run_kitchen", counting)
    config = Config(n_train=2, n_test=0, n_objects=2, n_estimate=0)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, config, learner=lambda folders, memory: None)
    run(tmp_path, config, learner=lambda folders, memory: None)
    assert calls == ["train-00", "train-01", "train-01"]
    assert len(read_csv(tmp_path / "training.csv")) == 4
