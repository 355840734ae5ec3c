"""Learning on a Dask cluster: the memory, the warnings and
the skips are those of learning in one process, whatever the cluster."""

from __future__ import annotations

import shutil
import tempfile
import warnings
from pathlib import Path

import pytest
from distributed import Client
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from memory_builder import EpisodeSkipped, LogError, fleet, learn
from memory_builder.training import EpisodeCounts
from robot_memory_cli.main import main
from tests.helpers.log_samples import generated_episode, snapshot


@pytest.fixture(scope="module")
def episodes(tmp_path_factory):
    """Good episodes, one twice (the same content in two folders), one corrupt,
    one without its designator documents."""
    root = tmp_path_factory.mktemp("fleet")
    objects, places = ["MUG", "CUP", "PLATE", "BOWL"], ["Cupboard", "Table", "Sink"]
    good = [
        generated_episode(i, obj=objects[i % 4], place=places[i % 3], fail=i % 3 == 0).write(root / f"ep{i}")
        for i in range(9)
    ]
    twin = root / "twin"
    shutil.copytree(good[2].parent, twin)
    bad = generated_episode(90).write(root / "bad")
    bad.write_text(bad.read_text()[:-60])
    alone = generated_episode(91, obj="SPOON").write(root / "alone")
    for name in ("logged_designators.bson", "logged_designators.json"):
        (alone.parent / name).unlink(missing_ok=True)
    return good[:4] + [bad] + good[4:6] + [twin / good[2].name, alone] + good[6:]


@pytest.fixture(scope="module")
def reference(episodes, tmp_path_factory):
    directory = tmp_path_factory.mktemp("reference") / "memory"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = learn(episodes, directory, jobs=1)
    return snapshot(directory), summary


@pytest.fixture(scope="module")
def clients():
    """Clusters of one and of three workers (threads of this process)."""
    made = {
        n: Client(n_workers=n, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") for n in (1, 3)
    }
    yield made
    for client in made.values():
        client.close()


def _summary_facts(summary) -> tuple:
    return (
        summary.learned,
        summary.already_known,
        summary.failed,
        summary.warnings,
        summary.notices,
        summary.tasks,
        summary.databases,
        summary.unresolved_designators,
        summary.stats,
    )


@pytest.mark.slow
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(workers=st.sampled_from([1, 3]), partitions=st.integers(1, 14))
def test_the_cluster_learns_the_memory_one_process_learns(episodes, reference, clients, workers, partitions):
    files, summary = reference
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        on_cluster = learn(episodes, Path(tmp) / "memory", client=clients[workers], partitions=partitions)
        assert snapshot(Path(tmp) / "memory") == files
    assert _summary_facts(on_cluster) == _summary_facts(summary)
    assert len(on_cluster.failed) == 1 and on_cluster.already_known == [str(episodes[7])]


def test_learning_again_on_the_cluster_knows_every_episode(episodes, reference, clients, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        learn(episodes, tmp_path / "memory", client=clients[3])
        again = learn(episodes, tmp_path / "memory", client=clients[3], partitions=2)
    assert again.learned == [] and snapshot(tmp_path / "memory") == reference[0]


def test_abort_on_the_cluster_raises_the_first_bad_episode_and_changes_nothing(episodes, clients, tmp_path):
    learn(episodes[:2], tmp_path / "memory")
    before = snapshot(tmp_path / "memory")
    with pytest.raises(LogError) as info:
        learn(episodes, tmp_path / "memory", client=clients[3], on_error="abort")
    assert str(episodes[4]) in str(info.value) and snapshot(tmp_path / "memory") == before


def test_skips_are_warned_once_each(episodes, clients, tmp_path):
    with pytest.warns(EpisodeSkipped) as record:
        learn(episodes, tmp_path / "memory", client=clients[1], partitions=5)
    assert [str(episodes[4]) in str(w.message) for w in record if w.category is EpisodeSkipped] == [True]


def test_counts_merge_in_any_tree():
    parts = [EpisodeCounts() for _ in range(5)]
    for i, part in enumerate(parts):
        part.task[("formula", i % 2)] += i + 1
        part.examples[("example", i % 3)] += 1
    left = ((parts[0] + parts[1]) + parts[2]) + (parts[3] + parts[4])
    right = parts[0] + (parts[1] + (parts[2] + (parts[3] + parts[4])))
    assert left == right and sum(left.task.values()) == 15


def test_chunks_keep_the_order_and_cover_everything():
    for n in range(0, 12):
        for partitions in range(1, 6):
            cut = fleet.chunks(list(range(n)), partitions)
            assert [x for chunk in cut for x in chunk] == list(range(n))
            assert len(cut) == min(n, partitions) and all(cut)
    with pytest.raises(ValueError, match="partitions"):
        fleet.chunks([1], 0)


@pytest.mark.slow
def test_the_cli_learns_on_a_local_cluster_of_worker_processes(episodes, reference, tmp_path, capsys):
    """--dask local: two worker processes (episodes and counts pickled between them and the client)."""
    arguments = ["learn", *map(str, episodes), "--memory", str(tmp_path / "memory")]
    assert main([*arguments, "--dask", "local", "--jobs", "2", "--partitions", "3"]) == 1  # one episode skipped
    assert snapshot(tmp_path / "memory") == reference[0]
    assert "skipped" in capsys.readouterr().err


def test_an_unreachable_scheduler_is_a_clear_error(episodes, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(fleet, "CONNECT_TIMEOUT", 1)
    assert main(["learn", str(episodes[0]), "--memory", str(tmp_path / "m"), "--dask", "tcp://127.0.0.1:9"]) == 2
    assert "no Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()
