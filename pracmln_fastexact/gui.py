"""pracmln's query and learning GUIs on Python 3.11, with FastExact selectable.

``robot-memory gui`` (:mod:`robot_memory_cli.gui`) is a thin front end to
this module.  What it adds to ``pracmln.mlnquery.main()`` /
``pracmln.mlnlearn.main()``:

* the compat layer (:mod:`pracmln_fastexact.compat`) is applied and FastExact
  is registered before the GUI classes are constructed, so the method list
  (filled once, in ``MLNQueryGUI.__init__``; docs/pracmln-on-python311.md §8) offers
  ``FastExact (exact, conjunctive MLNs)``;
* the GUI settings file stays where pracmln keeps it,
  ``appdirs.user_data_dir('pracmln', 'danielnyga')/.pracmln.conf``, resolved
  when the GUI starts (pracmln resolves it once, at import).  A settings file
  that pracmln cannot use -- invalid JSON, values of the wrong type, a
  remembered project that no longer exists or cannot be opened, or one whose
  query/learn method is not registered (pracmln raises ``KeyError`` at every
  start, docs/pracmln-on-python311.md §7) -- is ignored with a :class:`SettingsWarning`;
  the GUI starts with fresh settings and overwrites the file when it next
  saves them;
* a ``.pracmln`` project given by path is opened at start (a robot memory's
  ``memory.pracmln`` holds the MLN, the training databases, a ready evidence
  database for a success query and the query preset, see
  :mod:`memory_builder.project`);
* the query window shows the results of the last run below the Start button
  (pracmln itself prints them only to the console); the last inference object
  and its results are kept on the GUI object (:attr:`MemoryQueryGUI.last_result`).

Only pracmln's public classes are used; nothing in site-packages is edited.
"""

from __future__ import annotations

import os
import re
import traceback
import types
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pracmln_fastexact  # noqa: F401  (compat layer + FastExact registration)

if TYPE_CHECKING:  # tkinter is imported when a GUI starts
    from tkinter import Tk

#: pracmln objects (pracmln has no type stubs): GUI settings (``PRACMLNConfig``); a query or
#: learning GUI (``MLNQueryGUI``, ``MLNLearnGUI``); an inference that ran (``Inference``)
Settings = Any
GUI = Any
Inference = Any

SETTINGS_FILENAME = ".pracmln.conf"
_GEOMETRY = re.compile(r"^\d+x\d+([+-]-?\d+[+-]-?\d+)?$|^[+-]-?\d+[+-]-?\d+$")
#: settings keys of each GUI: (last directory, {directory: project name}, window geometry)
_KEYS = {
    "query": ("prev_query_path", "prev_query_project", "window_loc_query"),
    "learn": ("prev_learnwts_path", "prev_learnwts_project", "window_loc_learn"),
}


class SettingsWarning(UserWarning):
    """pracmln's GUI settings file was unusable and has been ignored."""


class GuiError(RuntimeError):
    """The GUI cannot be started (no display, not a memory, ...)."""


# -- settings ---------------------------------------------------------------------------------


def settings_path() -> Path:
    """Return pracmln's GUI settings file, resolved now so that a changed ``XDG_DATA_HOME`` is honoured.

    pracmln itself resolves it at import (``pracmln.mlnquery.DEFAULT_CONFIG``).
    """
    import appdirs
    from pracmln._version import APPAUTHOR, APPNAME

    return Path(appdirs.user_data_dir(APPNAME, APPAUTHOR)) / SETTINGS_FILENAME


def _fresh_settings(path: Path) -> Settings:
    from pracmln.utils.project import PRACMLNConfig, mlnpath

    conf = PRACMLNConfig()
    conf.config_file = mlnpath(str(path))  # dump() writes to pracmln's usual file
    return conf


def _check_project(path: str, kind: str) -> None:
    """Raise ValueError if pracmln's GUI could not open ``path`` at start."""
    from pracmln.mln.methods import InferenceMethods, LearningMethods
    from pracmln.utils.project import MLNProject

    if not os.path.isfile(path):
        raise ValueError(f"the remembered project {path} no longer exists")
    try:
        project = MLNProject.open(path)
    except Exception as exc:  # BadZipFile, eval() of a broken conf, ...
        raise ValueError(f"the remembered project {path} cannot be opened ({exc})") from exc
    for conf, methods, what in (
        (project.queryconf, InferenceMethods, "inference"),
        (project.learnconf, LearningMethods, "learning"),
    ):
        method = conf.get("method")
        if method is not None and method not in methods.id2name:
            raise ValueError(
                f"the remembered project {path} names the {what} method {method!r}, which is not registered"
            )


def _check_settings(config: object, kind: str, directory: str | None) -> None:
    """Raise ValueError for settings pracmln's GUI of ``kind`` would fail on."""
    if not isinstance(config, dict):
        raise ValueError(f"expected a JSON object, found {type(config).__name__}")
    for gui_keys in _KEYS.values():
        path_key, project_key, geometry_key = gui_keys
        if config.get(path_key) is not None and not isinstance(config[path_key], str):
            raise ValueError(f"{path_key} is not a string")
        projects = config.get(project_key)
        if projects is not None and not (
            isinstance(projects, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in projects.items())
        ):
            raise ValueError(f"{project_key} is not a mapping of folders to project names")
        geometry = config.get(geometry_key)
        if geometry is not None and not (isinstance(geometry, str) and _GEOMETRY.match(geometry)):
            raise ValueError(f"{geometry_key} is not a window geometry: {geometry!r}")
    path_key, project_key, _ = _KEYS[kind]
    start_dir = os.path.abspath(directory or config.get(path_key) or os.getcwd())
    remembered = (config.get(project_key) or {}).get(start_dir)
    if remembered is not None:
        _check_project(os.path.join(start_dir, remembered), kind)


def load_settings(kind: str = "query", directory: str | None = None, path: Path | None = None) -> Settings:
    """Return pracmln's GUI settings as the ``PRACMLNConfig`` its GUIs expect.

    ``kind`` is ``'query'`` or ``'learn'``; ``directory`` is the folder the GUI
    will start in (its remembered project there is checked).  Unusable
    settings give a :class:`SettingsWarning` and fresh settings that will be
    written to the same file.
    """
    from pracmln.utils.project import PRACMLNConfig

    if kind not in _KEYS:
        raise ValueError(f"kind must be 'query' or 'learn', not {kind!r}")
    path = Path(path) if path is not None else settings_path()
    if not path.exists():
        return _fresh_settings(path)
    try:
        conf = PRACMLNConfig(str(path))
        _check_settings(conf.config, kind, directory)
    except (ValueError, TypeError, OSError, AttributeError) as exc:
        warnings.warn(
            f"ignoring pracmln's GUI settings file {path}: {exc}; starting with fresh "
            f"settings (the file is rewritten when the GUI saves its settings)",
            SettingsWarning,
            stacklevel=2,
        )
        return _fresh_settings(path)
    return conf


# -- the GUIs -----------------------------------------------------------------------------------


def _probability(p: float) -> str:
    return f"{p:.3e}" if 0 < p < 1e-6 else f"{p:.6f}"


def _query_gui_class() -> type[GUI]:
    from tkinter import END, WORD, Label, Text

    from pracmln import mlnquery

    class MemoryQueryGUI(mlnquery.MLNQueryGUI):
        """pracmln's query GUI plus a results panel below the Start button."""

        def __init__(self, master: Tk, gconf: Settings, directory: str | None = None) -> None:
            self.last_result: Inference | None = None  # the Inference object of the last run
            self.last_results: dict[str, float] | None = None  # its results: ground atom -> probability
            self.last_error: str | None = None  # the traceback text if the last run failed
            super().__init__(master, gconf, directory=directory)
            row = self.frame.grid_size()[1]
            Label(self.frame, text="Results: ").grid(row=row, column=0, sticky="NE")
            self.results_text = Text(self.frame, height=8, wrap=WORD)
            self.results_text.grid(row=row, column=1, sticky="NEWS")
            self._show("Press Start to run the query; the results appear here.")

        def _show(self, text: str) -> None:
            self.results_text.configure(state="normal")
            self.results_text.delete("1.0", END)
            self.results_text.insert("1.0", text)
            self.results_text.configure(state="disabled")

        def infer(self, savegeometry: bool = True, options: dict = {}, *args: Any) -> None:  # noqa: B006 (pracmln's signature)
            captured: dict[str, Any] = {}
            original_query, original_tb = mlnquery.MLNQuery, mlnquery.traceback

            # pracmln's MLNQuery, kept in a variable while it is swapped: mypy takes no variable as a base class
            class RecordingQuery(original_query):  # type: ignore[valid-type, misc]
                def run(self) -> Inference:
                    result = super().run()
                    captured["result"] = result
                    return result

            def print_exc(*a: Any, **k: Any) -> None:
                captured["error"] = traceback.format_exc()
                traceback.print_exc(*a, **k)

            mlnquery.MLNQuery = RecordingQuery
            mlnquery.traceback = types.SimpleNamespace(print_exc=print_exc)
            self.last_result = self.last_results = self.last_error = None
            try:
                super().infer(savegeometry, options, *args)
            finally:
                mlnquery.MLNQuery, mlnquery.traceback = original_query, original_tb
            result = captured.get("result")
            if "error" in captured or result is None:
                self.last_error = captured.get("error", "the query produced no result")
                self._show("Inference failed:\n" + self.last_error)
                return
            self.last_result = result
            self.last_results = dict(result.results)
            method = mlnquery.InferenceMethods.name(self.config["method"])
            lines = [f"{method}, queries: {self.config['queries']}"]
            lines += [f"{_probability(p):>10}  {atom}" for atom, p in sorted(self.last_results.items())]
            self._show("\n".join(lines))

    return MemoryQueryGUI


def _tk_root(master: Tk | None = None) -> Tk:
    if master is not None:
        return master
    from tkinter import TclError, Tk

    try:
        return Tk()
    except TclError as exc:
        raise GuiError(
            f"cannot open a window ({exc}); the GUI needs an X display (set DISPLAY, or run it under Xvfb)"
        ) from exc


def _prepare(kind: str, project: str | os.PathLike[str] | None, master: Tk | None) -> tuple[Tk, Settings, str | None]:
    """Return (root, settings, start directory) with ``project`` remembered for it.

    The project is remembered absolute, but not resolved: a memory's project
    is a link into its current generation, and the memory is what is to be
    remembered.
    """
    project = Path(os.path.abspath(project)) if project is not None else None
    if project is not None and not project.is_file():
        raise GuiError(f"{project}: no such pracmln project")
    directory = str(project.parent) if project is not None else None
    settings = load_settings(kind, directory=directory)
    if project is not None:
        _, project_key, _ = _KEYS[kind]
        # the GUI opens the project remembered for its start folder while it is constructed
        settings[project_key : os.path.abspath(project.parent)] = project.name
    return _tk_root(master), settings, directory


def start_query_gui(project: str | os.PathLike[str] | None = None, master: Tk | None = None) -> GUI:
    """Construct pracmln's query GUI (with results panel) on a ``.pracmln`` project and return it.

    The caller runs ``gui.master.mainloop()`` (or pumps ``update()`` in tests).
    """
    root, settings, directory = _prepare("query", project, master)
    return _query_gui_class()(root, settings, directory=directory)


def start_learn_gui(project: str | os.PathLike[str] | None = None, master: Tk | None = None) -> GUI:
    """Construct pracmln's learning GUI and return it (see :func:`start_query_gui`)."""
    from pracmln.mlnlearn import MLNLearnGUI

    root, settings, directory = _prepare("learn", project, master)
    return MLNLearnGUI(root, settings, directory=directory)


def run(project: str | os.PathLike[str] | None = None, learn: bool = False) -> int:
    """Start a GUI on ``project`` and run its main loop until the window is closed."""
    gui = (start_learn_gui if learn else start_query_gui)(project)
    gui.master.mainloop()
    return 0


__all__ = ["GuiError", "SettingsWarning", "load_settings", "run", "settings_path", "start_learn_gui", "start_query_gui"]
