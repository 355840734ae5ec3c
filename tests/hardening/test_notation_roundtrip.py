"""Every designator printed in CRAM notation parses back to itself
(docs/hardening.md, "Output"): keys and values with quotes, parentheses, bars, backslashes, ``::``,
lower case, blanks and control characters included; and flattened keys
(thesis 4.6) keep a key's own ``::`` apart from the nesting."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from memory_builder.designator import KINDS, Designator
from queries.notation import parse_designator, to_cram

texts = st.text(max_size=12) | st.sampled_from(
    ["::", "A::B", "|", "\\", '"', ")", "(", "a", "an", "make-designator", "OBJECT", "%3A", "%", ":TYPE", "MUG", " "]
)


def designators(depth: int = 2):
    values = texts if depth == 0 else texts | st.deferred(lambda: designators(depth - 1))
    return st.builds(Designator, st.sampled_from(KINDS), st.lists(st.tuples(texts, values), max_size=4).map(tuple))


@settings(max_examples=400, deadline=None, derandomize=True, database=None)
@given(designators())
def test_cram_notation_round_trips(designator):
    assert parse_designator(to_cram(designator)) == designator


@settings(max_examples=400, deadline=None, derandomize=True, database=None)
@given(designators())
def test_flattened_keys_round_trip(designator):
    flat = designator.flatten()
    if flat and all(isinstance(v, str) for _, v in designator.properties):  # from_flat merges nested paths
        assert Designator.from_flat(flat) == designator
        assert all("::" not in key for key, _ in flat)  # a key's own "::" is encoded


def test_an_injected_key_stays_one_key():
    key = 'NOTE "x") (TYPE KNIFE) (AT (a location (name "stove"))) (X'
    parsed = parse_designator(to_cram(Designator("object", ((key, "v"), ("TYPE", "MUG")))))
    assert parsed.properties == ((key, "v"), ("TYPE", "MUG"))
