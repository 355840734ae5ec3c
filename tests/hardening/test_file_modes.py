"""Memory files get the mode the umask gives, as an editor would write them,
and every rename is followed by an fsync of its directory."""

from __future__ import annotations

import os
import stat

import pytest

from memory_builder import Memory, learn
from memory_builder.designator import Designator
from memory_builder.log_writer import Goal, write_goals


def _episode(tmp_path):
    mug = {"?OBJ": Designator("object", (("TYPE", "MUG"), ("COLOR", "RED")))}
    return write_goals(tmp_path / "ep", [Goal([["OBJECT-IN-HAND", "?OBJ"]], mug)])


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_files_get_the_mode_the_umask_gives(tmp_path, umask):
    episode = _episode(tmp_path)
    old = os.umask(umask)
    try:
        learn([episode], tmp_path / "memory")
    finally:
        os.umask(old)
    generation = Memory.open(tmp_path / "memory").generation
    for path in generation.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask, path.name


def test_renames_are_followed_by_a_directory_fsync(tmp_path, monkeypatch):
    import memory_builder.storage as storage

    episode = _episode(tmp_path)
    events = []
    real_fsync, real_rename, real_replace = os.fsync, os.rename, os.replace

    def fsync(fd):
        events.append(("fsync", stat.S_ISDIR(os.fstat(fd).st_mode)))
        return real_fsync(fd)

    monkeypatch.setattr(storage.os, "fsync", fsync)
    monkeypatch.setattr(storage.os, "rename", lambda *a: events.append(("rename",)) or real_rename(*a))
    monkeypatch.setattr(storage.os, "replace", lambda *a: events.append(("replace",)) or real_replace(*a))
    learn([episode], tmp_path / "memory")
    switches = [i for i, e in enumerate(events) if e[0] in ("rename", "replace")]
    assert switches
    for first in switches[:2]:  # the generation's rename and the switch of `current`
        assert ("fsync", True) in events[first + 1 : first + 2], events
    assert ("fsync", False) in events  # the files themselves are on disk before that
