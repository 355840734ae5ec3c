"""Several seeds, one folder each; the results do not depend on how many run at once."""

import pytest

from sim_eval.experiment import format_tallies, run_seeds, seed_folders
from sim_eval.protocol import Config

pytestmark = pytest.mark.slow  # runs the pybullet kitchen

TINY = Config(n_train=1, n_test=1, n_objects=2, seed=3, n_estimate=1)


def _files(folder):
    """The CSVs, logs and kitchens of a seed (the memory records where its logs were)."""
    return {
        p.relative_to(folder): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.suffix in (".csv", ".owl", ".json") and "memory" not in p.relative_to(folder).parts
    }


def test_seeds_in_parallel_give_what_they_give_one_after_the_other(tmp_path):
    serial = run_seeds(tmp_path / "serial", TINY, seeds=2, workers=1)
    parallel = run_seeds(tmp_path / "parallel", TINY, seeds=2, workers=2)
    assert serial == parallel and list(serial) == [3, 4]
    assert "estimate" not in serial[3] and serial[3]["informed"][1] == 4  # no outcome to count; two test kitchens
    assert [p.name for p in seed_folders(tmp_path / "parallel")] == ["seed-3", "seed-4"]
    for name in ("seed-3", "seed-4"):
        a, b = _files(tmp_path / "serial" / name), _files(tmp_path / "parallel" / name)
        assert a and a == b
    assert _files(tmp_path / "serial" / "seed-3") != _files(tmp_path / "serial" / "seed-4")
    assert format_tallies(serial).splitlines()[0].startswith("seed 3: training ")


def test_a_bad_number_of_seeds_is_refused(tmp_path):
    with pytest.raises(ValueError, match="at least 1"):
        run_seeds(tmp_path, TINY, seeds=0)
