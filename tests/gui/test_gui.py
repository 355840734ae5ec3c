"""pracmln's GUIs on Python 3.11 with FastExact, driven through their Tk
widgets on a private Xvfb display (see conftest.py)."""

from __future__ import annotations

import json
import re
import tkinter
import warnings
from pathlib import Path

from pracmln_fastexact import METHOD_ID, METHOD_NAME, gui

import pytest
from pracmln import MLN, Database, MLNQuery
from pracmln.mln.methods import InferenceMethods, LearningMethods
from pracmln.utils.project import MLNProject, PRACMLNConfig

from memory_builder import Memory
from memory_builder.project import QUERY_PRESET, SUCCESS_DB, success_evidence
from tests.helpers.gui_support import ARTIFACTS, choose, find_button, menu_labels, pump, screenshot

START = ">> Start Inference <<"


def editor_text(container) -> str:
    return container.editor.get("1.0", tkinter.END).strip()


def python_api_results(project_path: Path) -> dict[str, float]:
    """The success query of the GUI's project answered through the Python API."""
    project = MLNProject.open(str(project_path))
    mln = MLN.load(f"{project_path}:memory.mln", logic="FirstOrderLogic", grammar="PRACGrammar")
    db = Database.load(mln, f"{project_path}:{SUCCESS_DB}")
    assert len(db) == 1
    assert project.queryconf["queries"] == "failure"
    return (
        MLNQuery(mln=mln, db=db[0], method=METHOD_ID, queries="failure", multicore=False, verbose=False).run().results
    )


# -- the query GUI ------------------------------------------------------------------------------


def test_query_gui_shows_memory_and_fastexact_gives_python_api_results(root, memory_dir, xvfb):
    own_project = (memory_dir / "memory.pracmln").read_bytes()
    app = gui.start_query_gui(memory_dir / "memory.pracmln", master=root)
    root.geometry("1100x1400+0+0")
    pump(root)

    # the memory is loaded: MLN, evidence database and query preset
    assert app.mln_container.selected_file.get() == "memory.mln"
    assert editor_text(app.mln_container) == (memory_dir / "memory.mln").read_text().strip()
    assert app.db_container.selected_file.get() == SUCCESS_DB
    evidence = editor_text(app.db_container)
    assert evidence == MLNProject.open(str(memory_dir / "memory.pracmln")).dbs[SUCCESS_DB].strip()
    atoms = [line for line in evidence.splitlines() if not line.startswith("//")]
    for constant in ('"ACHIEVE"', '"OBJECT-IN-HAND ?OBJ"', '"?OBJ"', '"kitchen_sink_block"', '"Cupboard"', '"MUG"'):
        assert any(constant in atom for atom in atoms), constant  # thesis listing 4.30
    assert not any(atom.startswith("failure(") for atom in atoms)
    assert set(app.project.dbs) >= {"training.db", SUCCESS_DB}
    assert app.query.get() == "failure"
    assert app.selected_grammar.get() == "PRACGrammar"
    assert app.selected_logic.get() == "FirstOrderLogic"
    assert "memory.pracmln" in root.title()

    # FastExact is in the method list; choose another method, then FastExact, by the menu
    labels = menu_labels(app.list_methods)
    assert METHOD_NAME in labels
    assert InferenceMethods.name("EnumerationAsk") in labels
    choose(app.list_methods, InferenceMethods.name("EnumerationAsk"))
    assert app.selected_method.get() == InferenceMethods.name("EnumerationAsk")
    choose(app.list_methods, METHOD_NAME)
    assert app.selected_method.get() == METHOD_NAME

    # press Start
    start = find_button(app.frame, START)
    assert start is not None
    start.invoke()
    pump(root)
    assert app.last_error is None
    assert app.project.queryconf["method"] == METHOD_ID  # the run used FastExact
    assert type(app.last_result).__name__ == "FastExact"
    got = app.last_results
    expected = python_api_results(memory_dir / "memory.pracmln")
    assert set(got) == set(expected)
    # success and the two failures of the episodes; the domain also holds the
    # never-failed PERCEIVE-OBJECT goal's <unseen failure>, which no formula of this goal supports
    assert len([p for p in got.values() if p > 1e-12]) == 3
    assert got['failure(Task,"<unseen failure>")'] < 1e-12
    for atom, p in expected.items():
        assert got[atom] == pytest.approx(p, abs=1e-9), atom
    assert sum(got.values()) == pytest.approx(1.0, abs=1e-9)  # failure is functional
    assert 0.5 < got['failure(Task," ")'] < 1 - 1e-6  # a real distribution, not 0/1
    assert got['failure(Task,"CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND")'] > 1e-6

    # the results are shown in the window
    shown = app.results_text.get("1.0", tkinter.END)
    assert METHOD_NAME in shown
    for atom, p in got.items():
        assert f"{gui._probability(p)}  {atom}" in shown
    assert root.state() == "normal"  # pracmln hides the window while inferring

    image = screenshot(root, xvfb, ARTIFACTS / "gui-query.png")
    assert image.size == (root.winfo_width(), root.winfo_height())
    assert len(set(image.convert("L").getdata())) > 10  # not a blank screen

    # the memory itself was not modified
    assert (memory_dir / "memory.pracmln").read_bytes() == own_project


def test_query_gui_reports_a_failed_run_in_the_window(root, memory_dir):
    app = gui.start_query_gui(memory_dir / "memory.pracmln", master=root)
    pump(root)
    app.query.set("noSuchPredicate")
    find_button(app.frame, START).invoke()
    pump(root)
    assert app.last_results is None
    assert app.last_error and "noSuchPredicate" in app.last_error
    assert "Inference failed" in app.results_text.get("1.0", tkinter.END)
    assert root.state() == "normal"


def test_the_memory_project_is_ready_for_a_success_query(memory_dir):
    """memory_builder writes the success-query evidence and the preset itself."""
    project = MLNProject.open(str(memory_dir / "memory.pracmln"))
    for key, value in dict(QUERY_PRESET, mln="memory.mln").items():
        assert project.queryconf[key] == value, key
    assert project.dbs[SUCCESS_DB] == success_evidence(Memory.open(memory_dir))
    assert project.mlns["memory.mln"] == (memory_dir / "memory.mln").read_text()
    assert project.dbs["training.db"] == (memory_dir / "training.db").read_text()


# -- settings -----------------------------------------------------------------------------------


def test_settings_are_kept_where_pracmln_keeps_them(root, memory_dir, tmp_path, monkeypatch):
    import appdirs
    from pracmln import mlnquery

    def no_dialog(*args, **kwargs):  # quit() asks only when there are unsaved changes
        raise AssertionError(f"unexpected dialog {args}")

    monkeypatch.setattr(mlnquery.messagebox, "askyesnocancel", no_dialog)

    path = gui.settings_path()
    assert path == Path(appdirs.user_data_dir("pracmln", "danielnyga")) / ".pracmln.conf"
    assert path == tmp_path / "xdg" / "pracmln" / ".pracmln.conf"  # XDG_DATA_HOME of conftest
    assert not path.exists()
    app = gui.start_query_gui(memory_dir / "memory.pracmln", master=root)
    pump(root)
    settings = json.loads(path.read_text())  # written by pracmln when it opened the project
    project = memory_dir / "memory.pracmln"
    assert settings["prev_query_path"] == str(project.parent)
    assert settings["prev_query_project"] == {str(project.parent): "memory.pracmln"}
    app.quit()  # unmodified: pracmln writes the settings (with geometry) and closes
    assert "window_loc_query" in json.loads(path.read_text())
    # pracmln itself reads them back
    assert PRACMLNConfig(str(path))["prev_query_path"] == str(project.parent)


def _project_with_method(folder: Path, method: str) -> Path:
    project = MLNProject("stale")
    project.add_mln("m.mln", "foo(x)\n1.0 foo(?x)\n")
    project.add_db("e.db", "foo(A)\n")
    project.queryconf.update(
        {
            "mln": "m.mln",
            "db": "e.db",
            "method": method,
            "queries": "foo",
            "grammar": "PRACGrammar",
            "logic": "FirstOrderLogic",
        }
    )
    folder.mkdir(parents=True, exist_ok=True)
    project.save(str(folder))
    return folder / "stale.pracmln"


BROKEN = {
    "invalid JSON": lambda tmp: "{this is not json",
    "not an object": lambda tmp: "[1, 2, 3]",
    "wrong types": lambda tmp: json.dumps({"prev_query_path": 42, "window_loc_query": [1, 2]}),
    "bad geometry": lambda tmp: json.dumps({"window_loc_query": "huge"}),
    "project gone": lambda tmp: json.dumps(
        {"prev_query_path": str(tmp), "prev_query_project": {str(tmp): "gone.pracmln"}}
    ),
    "unregistered method": lambda tmp: json.dumps(
        {"prev_query_path": str(tmp), "prev_query_project": {str(tmp): _project_with_method(tmp, "NoSuchMethod").name}}
    ),
}


@pytest.mark.parametrize("problem", list(BROKEN))
def test_broken_settings_are_ignored_with_a_warning(root, tmp_path, problem):
    path = gui.settings_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(BROKEN[problem](tmp_path / "projects"))
    with pytest.warns(gui.SettingsWarning, match=re.escape(str(path))):
        app = gui.start_query_gui(master=root)
    pump(root)
    assert app.initialized
    assert app.project.name == "unknown.pracmln"  # fresh settings: a new project
    assert METHOD_NAME in menu_labels(app.list_methods)
    app.write_gconfig()
    assert isinstance(json.loads(path.read_text()), dict)  # the same file, usable again


def test_unregistered_method_breaks_plain_pracmln(root, tmp_path):
    """The failure the warning above avoids (docs/pracmln-on-python311.md §7)."""
    from pracmln.mlnquery import MLNQueryGUI

    folder = tmp_path / "projects"
    stale = _project_with_method(folder, "NoSuchMethod")
    path = gui.settings_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"prev_query_path": str(folder), "prev_query_project": {str(folder): stale.name}}))
    with pytest.raises(KeyError, match="NoSuchMethod"):
        MLNQueryGUI(root, PRACMLNConfig(str(path)))


def test_good_settings_are_used_without_warning(root, tmp_path):
    folder = tmp_path / "projects"
    project = _project_with_method(folder, METHOD_ID)
    path = gui.settings_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        json.dumps(
            {
                "prev_query_path": str(folder),
                "window_loc_query": "900x1300+0+0",
                "prev_query_project": {str(folder): project.name},
            }
        )
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", gui.SettingsWarning)
        app = gui.start_query_gui(master=root)
    pump(root)
    assert app.project.name == "stale.pracmln"  # the remembered project was reopened
    assert app.selected_method.get() == METHOD_NAME


def test_broken_settings_do_not_stop_opening_a_memory(root, memory_dir):
    path = gui.settings_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\x00garbage")
    with pytest.warns(gui.SettingsWarning):
        app = gui.start_query_gui(memory_dir / "memory.pracmln", master=root)
    pump(root)
    assert editor_text(app.mln_container) == (memory_dir / "memory.mln").read_text().strip()
    assert app.selected_method.get() == METHOD_NAME


# -- the learning GUI ---------------------------------------------------------------------------


def test_learn_gui_opens_the_memory(root, memory_dir):
    app = gui.start_learn_gui(memory_dir / "memory.pracmln", master=root)
    pump(root)
    assert app.initialized
    assert "memory.pracmln" in root.title()
    assert app.mln_container.selected_file.get() == "memory.mln"
    assert editor_text(app.mln_container) == (memory_dir / "memory.mln").read_text().strip()
    assert app.db_container.selected_file.get() == "training.db"
    assert editor_text(app.db_container) == (memory_dir / "training.db").read_text().strip()
    learn_conf = MLNProject.open(str(memory_dir / "memory.pracmln")).learnconf
    assert app.selected_method.get() == LearningMethods.name(learn_conf["method"])
    assert app.selected_method.get() in menu_labels(app.list_methods)
    settings = json.loads(gui.settings_path().read_text())
    assert settings["prev_learnwts_project"] == {str((memory_dir / "memory.pracmln").parent): "memory.pracmln"}


# -- the command line ---------------------------------------------------------------------------


@pytest.fixture
def no_mainloop(monkeypatch):
    """Replace Tk's mainloop by a few update rounds and keep the GUI object."""
    started = {}
    for name in ("start_query_gui", "start_learn_gui"):
        original = getattr(gui, name)

        def start(*args, _original=original, _name=name, **kwargs):
            started[_name] = _original(*args, **kwargs)
            return started[_name]

        monkeypatch.setattr(gui, name, start)
    monkeypatch.setattr(tkinter.Misc, "mainloop", lambda self, n=0: pump(self))
    yield started
    for app in started.values():
        app.master.destroy()


@pytest.mark.parametrize("learn", [False, True])
def test_cli_gui_opens_the_memory(no_mainloop, memory_dir, learn):
    from robot_memory_cli.main import main

    argv = ["gui", "--memory", str(memory_dir)] + (["--learn"] if learn else [])
    assert main(argv) == 0
    app = no_mainloop["start_learn_gui" if learn else "start_query_gui"]
    assert editor_text(app.mln_container) == (memory_dir / "memory.mln").read_text().strip()
    assert METHOD_NAME in menu_labels(app.list_methods) or learn


def test_cli_gui_refuses_a_folder_that_is_not_a_memory(no_mainloop, tmp_path, capsys):
    from robot_memory_cli.main import main

    assert main(["gui", "--memory", str(tmp_path)]) == 2
    assert "not a robot memory" in capsys.readouterr().err
    assert not no_mainloop


def test_cli_gui_warns_about_broken_settings_on_stderr(no_mainloop, memory_dir, capsys):
    from robot_memory_cli.main import main

    path = gui.settings_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("{broken")
    assert main(["gui", "--memory", str(memory_dir)]) == 0
    err = capsys.readouterr().err
    assert "robot-memory gui: warning: ignoring pracmln's GUI settings file" in err
    assert no_mainloop["start_query_gui"].initialized
