"""Cross-validation over whole training kitchens (sim_eval.cross_validation)."""

import pytest

from sim_eval import cross_validation
from sim_eval.csv_files import read_csv

# runs the pybullet kitchen, and reads the shared sim run (in one worker: conftest.py)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sim-run")]


@pytest.fixture
def run(sim_run):
    """The session's simulation (tests/sim_eval/conftest.py): two training kitchens a seed."""
    return sim_run


def test_every_training_displacement_is_estimated_from_the_other_kitchen(run):
    rows = read_csv(run / "seed-0" / "training.csv")
    found, actual = cross_validation.seed_fold_estimates(run / "seed-0", [1.0], folds=2)
    assert set(found) == {"frequency per location", "memory, closed form", "memory, calibrated, prior variance 1"}
    by_kitchen = {k: [r for r in rows if r["kitchen"] == k] for k in sorted({r["kitchen"] for r in rows})}
    held_in_order = [r for kitchen in by_kitchen.values() for r in kitchen]
    assert actual == [bool(int(r["success"])) for r in held_in_order]
    for row, share in zip(held_in_order, found["frequency per location"], strict=True):
        other = [r for k, kitchen in by_kitchen.items() if k != row["kitchen"] for r in kitchen]
        at = [int(r["success"]) for r in other if r["location"] == row["location"]]
        assert share == pytest.approx((sum(at) + 1) / (len(at) + 2))
    for values in found.values():
        assert len(values) == len(actual) and all(0 <= v <= 1 for v in values)


def test_the_script_prints_each_predictor_and_refuses_too_few_kitchens(run, capsys, tmp_path):
    assert cross_validation.main([str(run), "--variances", "1", "--folds", "2"]) == 0
    printed = capsys.readouterr().out
    assert "memory, calibrated, prior variance 1" in printed and "frequency per location" in printed
    with pytest.raises(SystemExit):
        cross_validation.main([str(run), "--folds", "1"])
    assert "cannot be cut into 1 folds" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cross_validation.main([str(tmp_path)])
    assert "no seed-* folders" in capsys.readouterr().err
