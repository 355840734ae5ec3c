"""The one escaping rule, through pracmln's own parser."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pracmln import MLN, Database
from pracmln.mln.util import parse_queries

from memory_builder.escaping import quote, unquote


@pytest.mark.parametrize(
    "text",
    ["OBJECT-IN-HAND ?OBJ", "object.AT::location.ON", "<hard coded pose>", " ", "kitchen_sink_block", "a=b;c/d!"],
)
def test_plain_cram_texts_stay_readable(text):
    assert quote(text) == f'"{text}"'


@pytest.mark.parametrize(
    "text, constant",
    [
        ("", '"%"'),
        ("%", '"%25"'),
        ('say "hi"', '"say %22hi%22"'),
        ("a,b", '"a%2Cb"'),
        ("{x}", '"%7Bx%7D"'),
        ("f(x)", '"f%28x%29"'),
        ("tab\tx", '"tab%09x"'),
        ("l1\nl2", '"l1%0Al2"'),
        ("back\\slash", '"back%5Cslash"'),
        ("Café", '"Caf%C3%A9"'),
    ],
)
def test_special_characters_are_escaped(text, constant):
    assert quote(text) == constant
    assert unquote(constant) == text


@pytest.mark.parametrize("bad", ['%', '"unterminated', '"a"b"', '"tab\there"', '"50%"'])
def test_unquote_rejects_what_quote_never_makes(bad):
    with pytest.raises(ValueError):
        unquote(bad)


@given(st.text())
def test_quote_round_trips_and_is_injective(text):
    constant = quote(text)
    assert unquote(constant) == text
    assert constant.isascii() and '"' not in constant[1:-1]


def _load(tmp_path, texts):
    constants = [quote(t) for t in texts]
    mln_file, db_file = tmp_path / "x.mln", tmp_path / "x.db"
    mln_file.write_text(
        "value(thing,text!)\n" + "".join(f"1.5 value(?t,{c}) ^ value(?t,{c})\n" for c in constants), encoding="utf-8"
    )
    db_file.write_text("\n---\n".join(f"value(Thing{i},{c})" for i, c in enumerate(constants)) + "\n", encoding="utf-8")
    mln = MLN.load(str(mln_file), logic="FirstOrderLogic", grammar="PRACGrammar")
    return constants, mln, Database.load(mln, str(db_file))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.lists(
        st.text(alphabet=st.characters(codec="utf-8"), max_size=12)
        | st.lists(
            st.sampled_from(['"', "(", ")", "?", ":", "", "\n", ",", "{", "  ", "é", "//", "%"]), min_size=1
        ).map("".join),
        min_size=1,
        max_size=4,
    )
)
def test_any_text_round_trips_through_pracmln_files(tmp_path, texts):
    constants, mln, dbs = _load(tmp_path, texts)
    formula_constants = [str(f).split(",", 1)[1].split(")")[0] for f in mln.formulas]
    assert [unquote(c) for c in formula_constants] == texts
    db_constants = [next(iter(db.evidence)).split(",", 1)[1][:-1] for db in dbs]
    assert [unquote(c) for c in db_constants] == texts
    for i, c in enumerate(constants):
        assert parse_queries(mln, f"value(Thing{i},{c})") == [f"value(Thing{i},{c})"]
