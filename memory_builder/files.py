"""Reading input files that may be anything: regular files only, bounded by the bytes read.

A path given to ``learn`` (or a memory's ``memory.json``) may name a FIFO,
which blocks the first read until somebody writes to it, a device such as
``/dev/zero``, whose ``stat`` size is 0 but which never ends, or a file that
grows while it is read.  :func:`read_regular` opens without blocking
(``O_NONBLOCK``), refuses anything but a regular file by the opened
descriptor's ``fstat`` (so a link swapped after a check cannot slip
through), and stops after ``limit`` bytes *read*, whatever the size said.

    >>> read_regular("/dev/zero", 10)
    Traceback (most recent call last):
    ...
    memory_builder.files.NotRegularFile: /dev/zero: a character device, not a regular file
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

#: What a file that is not regular is, by its mode.
_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


class NotRegularFile(OSError):
    """A path that names something other than a regular file."""


class TooLarge(OSError):
    """A file with more bytes than the reader's limit."""


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def read_regular(path: str | Path, limit: int) -> bytes:
    """Return the bytes of the regular file ``path``, at most ``limit`` of them.

    :class:`NotRegularFile` for anything else, :class:`TooLarge` past the limit
    (both ``OSError`` subclasses with a message naming the file).
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFile(f"{path}: {_kind(mode)}, not a regular file")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise TooLarge(f"{path}: more than the limit of {limit:,} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)
