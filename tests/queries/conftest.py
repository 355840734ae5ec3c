"""Fixtures: memories learned from episodes the tests write (see tests.helpers.query_episodes)."""

from __future__ import annotations

import pytest

from memory_builder import learn
from queries import RobotMemory
from tests.helpers.query_episodes import experience, write_episode  # noqa: F401


@pytest.fixture
def learn_memory(tmp_path):
    """learn_memory(experiences, name, weights) -> RobotMemory over a freshly learned memory
    (``weights``: the weight mode, a new memory's default if None)."""
    counter = iter(range(1000))

    def build(
        experiences: list[experience], name: str = "memory", weights: str | None = None, **options
    ) -> RobotMemory:
        episode = write_episode(tmp_path / f"episode-{next(counter)}", experiences)
        learn([episode], tmp_path / name, weights=weights)
        return RobotMemory(tmp_path / name, **options)

    return build


@pytest.fixture
def ask_cli(capsys):
    """ask_cli(command, *arguments) -> the JSON that ``robot-memory COMMAND --json
    ARGUMENTS...`` printed (its exit status 0 is asserted)."""
    import json

    from robot_memory_cli.main import main

    def ask(command: str, *arguments: str):
        capsys.readouterr()
        assert main([command, "--json", *arguments]) == 0
        return json.loads(capsys.readouterr().out)

    return ask
