"""Helpers (not tests): a few synthetic CRAM episodes and a memory learned from
them with memory_builder, for the GUI tests and ``tools/gui_screenshot.py``;
Tk helpers for driving pracmln's GUIs through their widgets."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

from memory_builder import learn
from memory_builder.designator import Designator
from memory_builder.log_writer import Episode

REPO = Path(__file__).resolve().parents[2]
#: test artifacts (gitignored), e.g. the GUI screenshot of the tests
ARTIFACTS = REPO / "test-artifacts"

#: (object type, supporting furniture, failure label or None); repeated rows are
#: repeated episodes, so the memory has counts > 1 and several failure values.
RUNS = (
    ("MUG", "Cupboard", None),
    ("MUG", "Cupboard", None),
    ("MUG", "Cupboard", None),
    ("MUG", "Cupboard", "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"),
    ("MUG", "CounterTop", None),
    ("MUG", "CounterTop", "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE"),
    ("CUP", "Cupboard", None),
)


def episode(seed: int, obj: str, place: str, failure: str | None) -> Episode:
    """An ``(achieve (object-in-hand ?obj))`` goal with a perception sub-goal,
    inside a failure handler; with ``failure`` the goal fails with that label
    and the handler catches it (so the failure is the goal's, log format §5.6)."""
    ep = Episode(seed=seed)
    location = Designator("location", (("ON", place), ("NAME", "kitchen_sink_block")))
    target = Designator("object", (("TYPE", obj), ("AT", location)))
    handler = ep.begin_task("WITH-FAILURE-HANDLING", 9.0)
    goal = ep.begin_task(
        "GOAL-ACHIEVE", 10.0, parent=handler, goal_pattern=[["OBJECT-IN-HAND", "?OBJ"]], parameters={"?OBJ": target}
    )
    perceive = ep.begin_task(
        "GOAL-PERCEIVE-OBJECT",
        10.2,
        parent=goal,
        goal_pattern=["A", "?OBJ-DESIG"],
        parameters={"?OBJ-DESIG": Designator("object", (("TYPE", obj),))},
    )
    ep.end_task(perceive, 10.5)
    if failure:
        ep.fail(goal, failure, 12.0)
        ep.catch(handler, goal)
    ep.end_task(goal, 20.0, success=failure is None)
    ep.end_task(handler, 21.0)
    return ep


def write_episodes(folder: Path) -> list[Path]:
    """Write the episodes of :data:`RUNS` below ``folder``; their folders."""
    paths = []
    for seed, run in enumerate(RUNS):
        path = Path(folder) / f"episode-{seed}"
        episode(seed, *run).write(path)
        paths.append(path)
    return paths


def learn_memory(folder: Path) -> Path:
    """Learn a memory from the episodes in ``folder/logs``; the memory's directory."""
    folder = Path(folder)
    memory_dir = folder / "memory"
    learn(write_episodes(folder / "logs"), memory_dir)
    return memory_dir


# -- Xvfb -------------------------------------------------------------------------------------


class XvfbError(RuntimeError):
    """Xvfb is missing or did not start."""


@contextlib.contextmanager
def xvfb(screen: str = "1400x1500x24") -> Iterator[str]:
    """Run a private Xvfb server; yields its display name (":N").

    ``-displayfd`` lets Xvfb pick a free display number itself and report it
    once it accepts connections: no guessed numbers, no race, no sleep.
    """
    binary = shutil.which("Xvfb")
    if binary is None:
        raise XvfbError(
            "Xvfb is not installed, but the GUI tests need it: run tools/ensure_xvfb.sh "
            "as root (make test does) or install your system's xvfb package"
        )
    read_fd, write_fd = os.pipe()
    proc = subprocess.Popen(
        [binary, "-displayfd", str(write_fd), "-screen", "0", screen, "-nolisten", "tcp", "-noreset"],
        pass_fds=(write_fd,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()  # EOF (empty) if Xvfb exits first
    if not number.isdigit():
        proc.kill()
        _, err = proc.communicate()
        raise XvfbError(f"Xvfb did not start: {err.decode(errors='replace').strip()}")
    try:
        yield f":{number}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


# -- Tk helpers ---------------------------------------------------------------------------------


def pump(widget, rounds: int = 5) -> None:
    """Process pending Tk events (instead of running mainloop)."""
    for _ in range(rounds):
        widget.update()


def menu_labels(option_menu) -> list[str]:
    """The entries of a Tk ``OptionMenu`` (e.g. pracmln's method dropdown)."""
    menu = option_menu["menu"]
    end = menu.index("end")
    return [] if end is None else [menu.entrycget(i, "label") for i in range(end + 1)]


def choose(option_menu, label: str) -> None:
    """Select ``label`` in an ``OptionMenu`` as a click on that entry would."""
    labels = menu_labels(option_menu)
    option_menu["menu"].invoke(labels.index(label))


def find_button(widget, text: str):
    """The ``Button`` showing ``text`` below ``widget`` (depth first)."""
    from tkinter import Button

    for child in widget.winfo_children():
        if isinstance(child, Button) and child.cget("text") == text:
            return child
        found = find_button(child, text)
        if found is not None:
            return found
    return None


def screenshot(window, display: str, path: Path):
    """Save the area of ``window`` on X display ``display`` as a PNG; the image."""
    from PIL import ImageGrab

    window.update()
    x, y = window.winfo_rootx(), window.winfo_rooty()
    box = (x, y, x + window.winfo_width(), y + window.winfo_height())
    image = ImageGrab.grab(bbox=box, xdisplay=display)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    image.save(path, optimize=True)
    return image
