"""The fixture of the real-log tests: the folder of the public real robot logs
(where it is looked for: tests.helpers.real_logs)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.real_logs import reallogs_folder


@pytest.fixture(scope="session")
def reallogs() -> Path:
    return reallogs_folder()
