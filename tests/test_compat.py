"""pracmln 1.2.4 on Python 3.11 through pracmln_fastexact.compat (issue: foundation).

Every registered inference method answers P(Likes(Marc,Pizza) | CSS(Marc)) on
thesis listing 2.5 with human={Marc,Svenja}, meal={Pizza}; the reference is
computed here by enumerating the 16 worlds of table 2.1 (equation 2.5).
"""

from __future__ import annotations

import itertools
import math
import os
import random
import subprocess
import sys

from pracmln_fastexact import compat, example_path

import pytest
from pracmln import MLN, Database, MLNQuery
from pracmln.mln.database import parse_db
from pracmln.mln.errors import MLNParsingError

W_CS_LIKES, W_CS_NOT, W_NOT_LIKES, W_NOT_NOT = 6.197, 4.0, 9.794, 9.794


def world_logweight(cs: dict, likes: dict) -> float:
    total = 0.0
    for person in ("Marc", "Svenja"):
        c, liked = cs[person], likes[person]
        total += {(1, 1): W_CS_LIKES, (1, 0): W_CS_NOT, (0, 1): W_NOT_LIKES, (0, 0): W_NOT_NOT}[(c, liked)]
    return total


def all_worlds():
    for cm, cs_, lm, ls in itertools.product((0, 1), repeat=4):
        yield {"Marc": cm, "Svenja": cs_}, {"Marc": lm, "Svenja": ls}


def hand_probability() -> float:
    """Equation 2.5 over the worlds 9..16 of table 2.1 (CSS(Marc) true)."""
    num = den = 0.0
    for cs, likes in all_worlds():
        if not cs["Marc"]:
            continue
        weight = math.exp(world_logweight(cs, likes))
        den += weight
        num += weight * likes["Marc"]
    return num / den


@pytest.fixture(scope="module")
def pizza():
    mln = MLN.load(example_path("pizza.mln"), grammar="StandardGrammar")
    db = Database.load(mln, example_path("pizza.db"))[0]
    return mln, db


def run(pizza, method, queries="Likes", **params):
    mln, db = pizza
    random.seed(0)
    return (
        MLNQuery(mln=mln, db=db, method=method, queries=queries, multicore=False, verbose=False, **params).run().results
    )


def python(code: str, *args: str, env: dict | None = None) -> list[str]:
    """The words a fresh interpreter running ``code`` prints (it must succeed)."""
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_hand_value_matches_thesis():
    assert hand_probability() == pytest.approx(0.89998, abs=1e-5)


def test_the_import_repairs_hold():
    """C1, C4 and C10, which the other tests do not reach: pracmln's GUI module
    imports (StringVar), mlnlearn has ``sys``, and pracmln's math helpers exist."""
    import tkinter
    import tkinter.filedialog

    from pracmln import mlnlearn, mlnquery
    from pracmln.mln import util

    assert tkinter.filedialog.StringVar is tkinter.StringVar and mlnquery.MLNQueryGUI
    assert mlnlearn.sys is sys
    assert float(util.fsum([0.1] * 10)) == pytest.approx(1.0) and float(util.exp(util.log(2.0))) == pytest.approx(2.0)


def test_the_import_leaves_no_filter_on_the_root_logger():
    """pracmln's toulbar2 notice is held back while pracmln imports, and only then:
    a fresh interpreter importing the plug-in and pracmln's solvers logs nothing
    about toulbar2 and keeps its root logger unfiltered."""
    code = (
        "import logging; logging.basicConfig()\n"
        "import pracmln_fastexact\n"
        "from pracmln_fastexact import compat; compat.apply()\n"
        "import pracmln.wcsp\n"
        "root = logging.getLogger()\n"
        "print(len(root.filters), sum(len(h.filters) for h in root.handlers))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0", "0"]
    assert "toulbar2" not in done.stderr


def test_every_repair_is_in_the_docs_table_and_has_its_test():
    """compat.REPAIRS is the one list: the docs' table C1-C13 names the same
    repairs in the same order, each names a test that exists, and after the
    import every repair that applies in this interpreter has run."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    table = (root / "docs" / "pracmln-on-python311.md").read_text()
    rows = [line.split("|")[1].strip() for line in table.splitlines() if line.startswith("| C")]
    names = [r.name for r in compat.REPAIRS]
    assert rows == [n for n in names if n.startswith("C")]
    for repair in compat.REPAIRS:
        path, _, test = repair.test.partition("::")
        assert f"def {test}(" in (root / path).read_text(), repair
    # C1/C4 run when pracmln's front ends are imported, C12 where stdout has no buffer
    lazy = {"C1", "C4", "C12"}
    assert set(names) - lazy <= set(compat.APPLIED) <= set(names)


def test_speedups_can_be_left_out():
    """PRACMLN_FASTEXACT_SPEEDUPS=off keeps pracmln's own methods; the repairs still apply."""
    code = (
        "import pracmln_fastexact\n"
        "from pracmln_fastexact import compat, speedups\n"
        "from pracmln import MLN\n"
        "print(MLN.materialize is speedups.ORIGINAL, 'speedups' in compat.APPLIED, 'C2' in compat.APPLIED)\n"
    )
    assert python(code, env={**os.environ, compat.SPEEDUPS_VARIABLE: "off"}) == ["True", "False", "True"]


def test_importing_compat_alone_changes_nothing():
    code = (
        "import importlib.util, sys\n"
        "spec = importlib.util.spec_from_file_location('c', sys.argv[1])\n"
        "module = sys.modules['c'] = importlib.util.module_from_spec(spec); spec.loader.exec_module(module)\n"
        "print(module.APPLIED, 'pracmln' in sys.modules)\n"
    )
    assert python(code, compat.__file__) == ["[]", "False"]


def test_enumeration_ask_is_exact(pizza):
    assert run(pizza, "EnumerationAsk")["Likes(Marc,Pizza)"] == pytest.approx(hand_probability(), abs=1e-6)


@pytest.mark.parametrize(
    "method,params",
    [
        ("MCSAT", {"maxsteps": 5000, "rndseed": 0}),
        ("GibbsSampler", {"maxsteps": 5000}),
    ],
)
def test_sampling_methods_are_close(pizza, method, params):
    assert run(pizza, method, **params)["Likes(Marc,Pizza)"] == pytest.approx(hand_probability(), abs=0.05)


def test_gibbs_keeps_evidence_fixed(pizza):
    """C9: an evidence atom has marginal 1, not about 0.5."""
    results = run(pizza, "GibbsSampler", queries="ComputerScienceStudent", maxsteps=300)
    assert results["ComputerScienceStudent(Marc)"] == 1.0


@pytest.mark.parametrize("method", ["SAMaxWalkSAT", "WCSPInference"])
def test_map_methods_return_a_most_probable_world(pizza, method):
    if method == "WCSPInference" and not compat.toulbar2_available():
        pytest.fail("toulbar2 must be installed by `make` (pracmln's build copies it)")
    results = run(pizza, method, queries="Likes,ComputerScienceStudent")
    cs = {p: int(results[f"ComputerScienceStudent({p})"]) for p in ("Marc", "Svenja")}
    likes = {p: int(results[f"Likes({p},Pizza)"]) for p in ("Marc", "Svenja")}
    assert cs["Marc"] == 1  # evidence
    best = max(world_logweight(c, liked) for c, liked in all_worlds() if c["Marc"])
    assert world_logweight(cs, likes) == pytest.approx(best)


def test_maxwalksat_sees_positive_formulas(pizza):
    """C8: with only positive weights the answer used to be a random world."""
    answers = {run(pizza, "SAMaxWalkSAT")["Likes(Marc,Pizza)"] for _ in range(5)}
    assert answers == {1}


def test_mcsat_survives_constant_cnf_formulas():
    """C7: a ground formula made constant by the evidence used to raise KeyError."""
    mln = MLN(grammar="StandardGrammar")
    mln << "a(dom)"
    mln << "b(dom)"
    mln << "1.0 a(x) v b(x)"
    mln << "1.5 a(x)"
    db = parse_db(mln, "dom = {X, Y}\nb(X)\n")[0]
    random.seed(1)
    results = (
        MLNQuery(mln=mln, db=db, method="MCSAT", queries="a", maxsteps=3000, multicore=False, verbose=False)
        .run()
        .results
    )
    # worlds of (a(Y), b(Y)): 11 and 10 weigh e^2.5, 01 weighs e^1, 00 weighs 1
    expected = 2 * math.exp(2.5) / (2 * math.exp(2.5) + math.exp(1.0) + 1.0)
    assert results["a(Y)"] == pytest.approx(expected, abs=0.05)


def test_db_parse_errors_are_readable():
    """C5: a bad .db line raises MLNParsingError with the reason, not AttributeError."""
    mln = MLN(grammar="StandardGrammar")
    mln << "a(dom)"
    with pytest.raises(MLNParsingError, match="cannot parse"):
        parse_db(mln, "dom = {X}\na(X,,)\n")


def test_gui_config_dump_creates_its_folder(tmp_path):
    """C2 and C6: PRACMLNConfig reads back and dumps into a missing folder."""
    from pracmln.mlnquery import DEFAULT_CONFIG
    from pracmln.utils.project import PRACMLNConfig

    conf = PRACMLNConfig(DEFAULT_CONFIG)
    conf["prev_query_path"] = str(tmp_path)
    conf.dump()
    again = PRACMLNConfig(DEFAULT_CONFIG)
    assert again["prev_query_path"] == str(tmp_path)


def test_logic_objects_hash_by_identity():
    """C3: distinct ground formulas that print alike stay distinct in a set."""
    mln = MLN(grammar="StandardGrammar")
    mln << "a(dom)"
    mln << "1 a(x)"
    db = parse_db(mln, "dom = {X}\n")[0]
    mrf = mln.materialize(db).ground(db)
    lit1 = mln.logic.gnd_lit(mrf.gndatom("a(X)"), negated=False, mln=mln)
    lit2 = mln.logic.gnd_lit(mrf.gndatom("a(X)"), negated=False, mln=mln)
    assert lit1 == lit2 and len({lit1, lit2}) == 2


def test_colorize_prints_no_set_braces():
    """C11."""
    from pracmln.mln.util import colorize

    text = colorize("hello", (None, "red", True), True)
    assert "{" not in text and "hello" in text


def test_copying_an_existential_copies_its_formula():
    """C13: materialising leaves the source's quantified literal tied to the source."""
    mln = MLN(grammar="StandardGrammar")
    mln << "p(dom)"
    mln << "q(dom,dom)"
    mln << "1.0 p(x) ^ !(EXIST y (q(x,y)))"
    db = Database(mln)
    db << "q(A,B)"

    def quantified(m: MLN):
        exist = m.formulas[0].children[1].children[0]
        assert type(exist).__name__ == "Exist"
        return exist.formula

    source = quantified(mln)
    copies = [mln.materialize(db), mln.materialize(db)]
    assert quantified(mln) is source and source.mln is mln
    for copy in copies:
        assert quantified(copy) is not source and quantified(copy).mln is copy
    assert str(copies[0].formulas[0]) == str(mln.formulas[0])


@pytest.mark.parametrize("stdout", ["io.StringIO()", "None"])
def test_pracmln_imports_where_stdout_has_no_buffer(stdout):
    """C12: a console without a byte buffer (an IDE's, a notebook's) or none at all."""
    script = (
        "import io, sys\n"
        f"fake = sys.stdout = {stdout}\n"
        "import pracmln_fastexact\n"
        "from pracmln import MLN, MLNQuery\n"
        "from pracmln.wcsp import wcsp\n"
        "kept = sys.stdout is fake\n"
        "sys.stdout = sys.__stdout__\n"
        "print(kept, MLNQuery.__name__, 'C12' in pracmln_fastexact.compat.APPLIED)\n"
    )
    assert python(script) == ["True", "MLNQuery", "True"]


def test_wcsp_without_toulbar2_fails_clearly(pizza, monkeypatch):
    from pracmln.wcsp import wcsp

    monkeypatch.setattr(wcsp, "_tb2path", "/nonexistent/toulbar2")
    with pytest.raises(RuntimeError, match="toulbar2"):
        run(pizza, "WCSPInference")


@pytest.mark.parametrize("method", ["LL", "BPLL", "CLL"])
def test_learner_recovers_weight(method):
    """Independent atoms a(X1), a(X2), !a(X3): the ML weight is ln(2/1)."""
    from pracmln import MLNLearn

    mln = MLN(grammar="StandardGrammar")
    mln << "a(dom)"
    mln << "0 a(x)"
    db = parse_db(mln, "dom = {X1, X2, X3}\na(X1)\na(X2)\n!a(X3)\n")[0]
    learned = MLNLearn(mln=mln, db=[db], method=method, multicore=False, verbose=False).run()
    assert learned.formulas[0].weight == pytest.approx(math.log(2), abs=1e-3)
