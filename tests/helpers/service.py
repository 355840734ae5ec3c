"""A real ``robot-memory serve`` on a free loopback port, for the service tests."""

from __future__ import annotations

import select
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

SCRIPT = Path(sys.executable).with_name("robot-memory")


@dataclass
class Running:
    """The service's process, the line it announced itself with, its URL, and,
    once the block is left, what it wrote on stderr."""

    process: subprocess.Popen
    line: str
    url: str
    stderr: str = ""

    @property
    def host_and_port(self) -> tuple[str, int]:
        host, port = self.url.removeprefix("http://").rsplit(":", 1)
        return host, int(port)


@contextmanager
def running_service(directory: Path, *extra: str, timeout: float = 120) -> Iterator[Running]:
    """``robot-memory serve --memory DIRECTORY --port 0 EXTRA...`` until the block
    is left, then SIGTERM (unless the test ended it) and its exit awaited."""
    command = [str(SCRIPT), "serve", "--memory", str(directory), "--port", "0", *extra]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    running = None
    try:
        ready, _, _ = select.select([process.stdout], [], [], timeout)
        line = process.stdout.readline() if ready else ""
        assert " on http://" in line, (line, process.poll())
        running = Running(process, line, line.split(" on ")[1].split()[0])
        yield running
    finally:
        if process.poll() is None:
            process.terminate()
        _, stderr = process.communicate(timeout=60)
        if running is not None:
            running.stderr = stderr
