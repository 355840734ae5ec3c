"""Which kitchens each phase runs in, and configurations stored before the estimate phase (no simulation)."""

import json

import pytest

from sim_eval.protocol import PHASES, Config, phase_kitchens, prepare
from sim_eval.sampling import sample_kitchens


def test_completions_have_the_first_test_kitchens_and_estimates_the_rest():
    config = Config(n_train=2, n_test=2, n_objects=1, n_estimate=3)
    kitchens = sample_kitchens(config.n_train, config.n_test + config.n_estimate, config.n_objects)
    names = {phase: [k.name for k in phase_kitchens(phase, kitchens, config)] for phase in PHASES}
    assert names["training"] == ["train-00", "train-01"]
    assert names["informed"] == ["test-00", "test-01", "test-02", "test-03", "test-04"]
    assert names["naive"] == names["mln"] == names["theory"] == ["test-00", "test-01"]
    assert names["estimate"] == ["test-02", "test-03", "test-04"]
    # every test kitchen has its estimate from exactly one inference phase
    assert sorted(names["theory"] + names["estimate"]) == names["informed"]


def test_more_estimate_kitchens_leave_the_others_as_they_were():
    assert sample_kitchens(3, 2 + 5, 4, seed=2)[:5] == sample_kitchens(3, 2, 4, seed=2)


def test_a_run_stored_before_the_estimate_phase_resumes_without_one(tmp_path):
    old = Config(n_train=1, n_test=1, n_objects=1, n_estimate=0)
    prepare(tmp_path, old)
    stored = json.loads((tmp_path / "config.json").read_text())
    del stored["n_estimate"]  # as a run of an earlier version wrote it
    (tmp_path / "config.json").write_text(json.dumps(stored))
    assert Config.from_json(stored) == old
    assert [k.name for k in prepare(tmp_path, old)] == ["train-00", "test-00"]
    with pytest.raises(ValueError, match=r"resume it with `sim run --estimate 0`"):
        prepare(tmp_path, Config(n_train=1, n_test=1, n_objects=1))  # today's default of estimate kitchens
    with pytest.raises(ValueError, match=r"cannot be resumed with Config\(n_train=2.*\)$"):
        prepare(tmp_path, Config(n_train=2, n_test=1, n_objects=1, n_estimate=0))  # no hint where more differs


def test_a_negative_number_of_estimate_kitchens_is_refused_by_the_command_line(tmp_path, capsys):
    from robot_memory_cli.main import main

    with pytest.raises(SystemExit) as exit_:
        main(["sim", "run", "--out", str(tmp_path / "run"), "--estimate", "-1"])
    assert exit_.value.code == 2 and "--estimate: must be at least 0, not -1" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
