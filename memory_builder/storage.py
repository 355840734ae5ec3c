"""Crash-safe storage of a memory's files (docs/hardening.md).

A save writes a whole new *generation* and then switches one pointer::

    DIR/generations/000007/       memory.json and every file derived from it
    DIR/current -> generations/000007
    DIR/memory.json -> current/memory.json   (and so on: links for people and tools)
    DIR/.lock

The files of a generation are written as unnamed files (``O_TMPFILE``) and
linked into a ``.partial-`` directory only once all are on disk; that
directory is renamed into place, and the symbolic link ``current`` is
replaced by ``rename(2)``, which is atomic.  A ``kill -9`` or a full disk at
any moment therefore leaves the memory as it was before the save or as it is
after it, never a mixture; readers resolve ``current`` once and read every
file of that generation.  What a killed save can leave (a ``.partial-``
directory, a temporary link) is removed by the next writer; the previous
generation is kept for readers that resolved it just before the switch.

Memories written before this layout (the files directly in ``DIR``) are read
as they are and moved to it by their next save.

Storage only ever removes what it made inside the memory's own directory.
A ``DIR/generations`` that is a symbolic link (to another memory's, say) is
refused before anything is written; :func:`clean` deletes a generation only
when ``current`` links to one of the memory's own generations, and never
follows a link.  A copy made with links followed (``cp -rL``) has a real
directory ``current``: its next save keeps that directory as the previous
generation, deleting nothing.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import math
import os
import shutil
from pathlib import Path

from filelock import FileLock, Timeout

GENERATIONS = "generations"
CURRENT = "current"
PARTIAL = ".partial-"
LOCK_FILE = ".lock"
LOCK_TIMEOUT = 600.0
_MODE = 0o666  # the umask decides, as for any file a user writes
_log = logging.getLogger("memory_builder")


class StorageError(OSError):
    """A memory directory that cannot be locked or written.

    The message says which and why, and that the memory is unchanged.
    """


def generation(directory: Path) -> Path:
    """Return the directory holding the memory's files now.

    That is the generation ``current`` names, or ``directory`` itself for the
    layout before generations.
    """
    link = directory / CURRENT
    if link.is_symlink():
        return directory / os.readlink(link)
    return directory


def has_generations(directory: Path) -> bool:
    """Return whether a save ever completed a generation here.

    A killed first save leaves only a ``.partial-`` directory, which is no memory yet.
    """
    generations = directory / GENERATIONS
    return generations.is_dir() and any(p.name.isdigit() for p in generations.iterdir())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_named(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, _MODE)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_unnamed(directory: Path, data: bytes) -> int | None:
    """Write an fsynced unnamed file in ``directory`` and return its descriptor.

    None where the file system has no ``O_TMPFILE``.
    """
    try:
        fd = os.open(directory, getattr(os, "O_TMPFILE", 0) | os.O_WRONLY, _MODE)
    except (OSError, ValueError):
        return None
    if not hasattr(os, "O_TMPFILE"):
        os.close(fd)
        return None
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        raise
    return fd


def _replace_link(link: Path, target: str) -> None:
    """Make ``link`` a symbolic link to ``target`` in one rename."""
    temporary = link.with_name(f".{link.name}.{os.getpid()}.link")
    with contextlib.suppress(FileNotFoundError):
        temporary.unlink()
    os.symlink(target, temporary)
    try:
        os.replace(temporary, link)
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


def _own_generations(directory: Path) -> Path:
    """Return ``directory/generations``, refused (:class:`StorageError`) if it is a symbolic link.

    A memory keeps its generations in its own directory.
    """
    generations = directory / GENERATIONS
    if generations.is_symlink():
        raise StorageError(
            errno.EPERM,
            f"{directory}: {GENERATIONS} is a symbolic link (to {os.readlink(generations)}); a memory keeps its "
            "generations in its own directory, so nothing was written (copy the memory with cp -a, or "
            "replace the link by a directory)",
        )
    return generations


def _adopt_copied_current(directory: Path, generations: Path, number: int) -> int:
    """Adopt a ``current`` that is a real directory as generation ``number``; return the new generation's number.

    Such a ``current`` (a copy made with links followed) is kept as the previous
    generation.  A ``current`` that is something else is refused.
    """
    current = directory / CURRENT
    if current.is_symlink() or not current.exists():
        return number
    if not current.is_dir():
        raise StorageError(
            errno.EEXIST, f"{directory}: {CURRENT} is a file, not a link to a generation; nothing was written"
        )
    os.rename(current, generations / f"{number:06d}")
    _log.warning(
        "%s: %s was a directory (a copy with links followed?); kept as generation %06d", directory, CURRENT, number
    )
    return number + 1


def write_generation(directory: Path, files: dict[str, bytes]) -> Path:
    """Write ``files`` as the next generation and make it current (module docstring).

    The files are written in order; the last one is the manifest.  The caller
    holds :func:`lock`.  Raises :class:`StorageError`, the memory unchanged.
    """
    generations = _own_generations(directory)
    try:
        generations.mkdir(parents=True, exist_ok=True)
        number = 1 + max((int(p.name) for p in generations.iterdir() if p.name.isdigit()), default=0)
        number = _adopt_copied_current(directory, generations, number)
        final, partial = generations / f"{number:06d}", generations / f"{PARTIAL}{number:06d}"
        unnamed: dict[str, int | None] = {}
        renamed = False
        try:
            for name, data in files.items():
                unnamed[name] = _write_unnamed(generations, data)
            partial.mkdir()
            for name, data in files.items():
                fd = unnamed[name]
                try:
                    if fd is None:
                        raise OSError(errno.EOPNOTSUPP, "no O_TMPFILE")
                    os.link(f"/proc/self/fd/{fd}", partial / name)
                except OSError:
                    _write_named(partial / name, data)
            _fsync_dir(partial)
            os.rename(partial, final)
            renamed = True
            _fsync_dir(generations)
            _replace_link(directory / CURRENT, f"{GENERATIONS}/{final.name}")
            renamed = False  # current names it now: it is the memory
            _fsync_dir(directory)
        except BaseException:
            shutil.rmtree(partial, ignore_errors=True)
            if renamed:  # written, but never made current
                shutil.rmtree(final, ignore_errors=True)
            raise
        finally:
            for fd in unnamed.values():
                if fd is not None:
                    os.close(fd)
        for name in files:  # the links a person or pracmln's GUI opens
            link = directory / name
            if not (link.is_symlink() and os.readlink(link) == f"{CURRENT}/{name}"):
                _replace_link(link, f"{CURRENT}/{name}")
        clean(directory)
        return final
    except OSError as exc:
        raise StorageError(
            exc.errno, f"{directory}: could not save the memory ({exc.strerror or exc}); the memory is unchanged"
        ) from exc


def _current_generation(directory: Path, generations: Path) -> str | None:
    """Return the name of the generation ``current`` links to, if it is one of the memory's own, else None.

    The memory's own are the numbered directories right inside ``generations``.
    """
    link = directory / CURRENT
    if not link.is_symlink():
        return None
    target = Path(os.readlink(link))
    if target.is_absolute() or target.parent != Path(GENERATIONS) or not target.name.isdigit():
        return None
    named = generations / target.name
    return target.name if named.is_dir() and not named.is_symlink() else None


def clean(directory: Path) -> None:
    """Remove what killed saves left and generations older than the previous one.

    The caller holds :func:`lock`.  Nothing is removed through a link, and no
    generation unless ``current`` links to one of the memory's own.
    """
    generations = directory / GENERATIONS
    if generations.is_symlink() or not generations.is_dir():
        return
    current = _current_generation(directory, generations)
    entries = [p for p in generations.iterdir() if not p.is_symlink() and p.is_dir()]
    numbered = sorted(p for p in entries if p.name.isdigit())
    keep = {current} | ({numbered[-2].name} if len(numbered) > 1 and numbered[-1].name == current else set())
    for path in entries:
        old = current is not None and path.name.isdigit() and path.name not in keep
        if path.name.startswith(PARTIAL) or old:
            shutil.rmtree(path, ignore_errors=True)
    for path in directory.glob(".*.link"):
        with contextlib.suppress(OSError):
            path.unlink()


def check_timeout(timeout: float | str) -> float:
    """``timeout`` if a lock can wait that long (finite, 0 or more), else ValueError."""
    try:
        value = float(timeout)
    except (TypeError, ValueError):
        raise ValueError(f"the lock timeout must be a number of seconds, not {timeout!r}") from None
    if not 0 <= value < math.inf:  # also refuses NaN
        raise ValueError(f"the lock timeout must be a finite number of seconds, 0 or more, not {timeout!r}")
    return value


def _refuse_broken_link(directory: Path) -> None:
    """Raise a clear :class:`StorageError` for a memory directory that is a link loop or a dangling link."""
    if not directory.is_symlink():
        return
    try:
        directory.resolve(strict=True)
    except RuntimeError:  # Python < 3.13 reports a loop so
        raise StorageError(errno.ELOOP, f"{directory}: a symbolic link loop, not a memory directory") from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise StorageError(errno.ELOOP, f"{directory}: a symbolic link loop, not a memory directory") from None
        raise StorageError(
            errno.ENOENT, f"{directory}: a symbolic link to {os.readlink(directory)}, which does not exist"
        ) from None


@contextlib.contextmanager
def lock(directory: Path, timeout: float = LOCK_TIMEOUT):
    """Hold the memory's writer lock, saying so while waiting for it.

    A directory that cannot be locked gives a clear :class:`StorageError`.
    """
    path = directory / LOCK_FILE
    check_timeout(timeout)
    _refuse_broken_link(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        file_lock = FileLock(str(path))
        try:
            file_lock.acquire(timeout=1.0)
        except Timeout:
            _log.warning(
                "waiting for %s: another process is writing this memory (a running or stopped "
                "robot-memory learn?); giving up after %g s",
                path,
                timeout,
            )
            file_lock.acquire(timeout=timeout)
    except Timeout:
        raise StorageError(
            errno.EAGAIN,
            f"{directory}: the memory stayed locked for {timeout:g} s by another "
            f"process ({path}); try again when it is done",
        ) from None
    except OSError as exc:
        raise StorageError(
            exc.errno,
            f"{directory}: cannot lock the memory for writing ({path}: "
            f"{exc.strerror or exc}); is the directory writable?",
        ) from exc
    try:
        yield
    finally:
        file_lock.release()
