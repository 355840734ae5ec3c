r"""CRAM's designator notation: parse and print :class:`~memory_builder.designator.Designator`.

Three spellings are read (thesis listings 2.4, 7.1-7.11 and the CLI):

* the description form ``(an object (type mug) (at (a location (on "Cupboard"))))``;
* the make-designator form ``:object '((:type :mug) (:at ,(make-designator :location '((:on "Cupboard")))))``
  (``cram-designators::make-designator`` prefixes, quotes and commas are accepted);
* a bare property list ``(:type :mug) (:at ((:on "Cupboard") (:name "kitchen_sink_block")))``,
  whose kind is given by the caller (``default_kind``); a nested bare list takes
  its kind from its key (``AT`` → location, ``OBJ`` → object, ...);
* a designator as CRAM prints it, ``#<OBJECT-DESIGNATOR ((:TYPE :MUG)
  (:AT #<LOCATION-DESIGNATOR ((:ON "Cupboard")) {1008F3B113}>)) {1008F3B2E3}>``.

A value that is a list but not a designator, such as a pose
``(pose ((1.0 2.0 0.0) (0 0 0 1)))``, is kept as its text
(``"((1.0 2.0 0.0) (0 0 0 1))"``), and ``;`` starts a comment to the end
of the line.

Keys and symbols are upper-cased without their colon (``:type`` → ``TYPE``,
``mug`` → ``MUG``), as the logs store them; strings keep their case.  A key
that is not such a symbol is written as Lisp writes symbols with special
characters, between bars with ``\`` escaping ``|`` and ``\``
(``|Note "x")|``): it is read back exactly, case included.
:func:`to_cram` prints the description form, symbols in lower case, so that
what it prints parses back to the same designator whatever the keys and
values hold::

    >>> d = parse_designator('(an object (type mug) (at (a location (on "Cupboard"))))')
    >>> d.get("TYPE"), d.get("AT").get("ON")
    ('MUG', 'Cupboard')
    >>> to_cram(d)
    '(an object (type mug) (at (a location (on "Cupboard"))))'
"""

from __future__ import annotations

import re
from typing import Any, Union

from memory_builder.designator import KINDS, MAX_DEPTH, Designator

#: Kind of a nested designator written as a bare property list, by its key.
KIND_BY_KEY = {
    "AT": "location",
    "LOC": "location",
    "LOCATION": "location",
    "TO": "location",
    "FROM": "location",
    "OBJ": "object",
    "OBJECT": "object",
    "ACTION": "action",
    "HANDLE": "object",
}

_SYMBOL = re.compile(r"[A-Z0-9][A-Z0-9+*/<>=.-]*")


class DesignatorSyntaxError(ValueError):
    """A designator text that cannot be parsed; the message shows where."""

    def __init__(self, text: str, pos: int, message: str):
        self.text, self.pos = text, pos
        pointer = " " * pos + "^"
        super().__init__(f"{message} at column {pos + 1}:\n  {text}\n  {pointer}")


Sexp = Union[str, "_Str", list]


class _Str(str):
    """A string literal (as opposed to a symbol) in the token stream."""


class _Bars(str):
    """A symbol written between bars: taken as it is, never a keyword."""


#: The token that opens a designator in CRAM's print form ``#<...>``.
PRINTED = object()


#: Parentheses may nest this deep (a designator level takes two to four).
MAX_NESTING = 4 * MAX_DEPTH


def _delimited(text: str, i: int, end: str) -> tuple[str, int]:
    """Return the text after ``text[i]`` up to the unescaped ``end``, and the position after it."""
    j, buf, n = i + 1, [], len(text)
    while j < n and text[j] != end:
        if text[j] == "\\" and j + 1 < n:
            j += 1
        buf.append(text[j])
        j += 1
    if j >= n:
        raise DesignatorSyntaxError(text, i, "unterminated string" if end == '"' else "unterminated |symbol|")
    return "".join(buf), j + 1


def _tokenize(text: str) -> list[tuple[object, int]]:
    tokens, i, n, printed = [], 0, len(text), 0
    while i < n:
        ch = text[i]
        if ch.isspace() or ch in "',`":
            i += 1
        elif ch == ";":  # a Lisp comment, to the end of the line
            while i < n and text[i] != "\n":
                i += 1
        elif text.startswith("#<", i):  # a designator as CRAM prints it: #<OBJECT-DESIGNATOR (...) {1008F3B2E3}>
            tokens.append((PRINTED, i))
            printed += 1
            i += 2
        elif ch == ">" and printed:
            tokens.append((")", i))
            printed -= 1
            i += 1
        elif ch == "{" and printed:  # the printed object's address
            j = text.find("}", i)
            if j < 0:
                raise DesignatorSyntaxError(text, i, "unterminated {address}")
            i = j + 1
        elif ch in "()":
            tokens.append((ch, i))
            i += 1
        elif ch in '"|':
            value, j = _delimited(text, i, ch)
            tokens.append(((_Str if ch == '"' else _Bars)(value), i))
            i = j
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in "()\"'|;" and not (printed and text[j] in "{>"):
                j += 1
            tokens.append((text[i:j], i))
            i = j
    return tokens


def _read(text: str) -> list:
    """All top-level s-expressions of ``text``, each item as ``(value, pos)``."""
    tokens = _tokenize(text)
    stack: list[list] = [[]]
    opens: list[int] = []
    for tok, pos in tokens:
        if tok is PRINTED:
            tok = "("
            stack.append([(PRINTED, pos)])
            opens.append(pos)
            continue
        if tok == "(" and type(tok) is str:
            if len(stack) > MAX_NESTING:
                raise DesignatorSyntaxError(
                    text, pos, f"nested deeper than {MAX_NESTING} parentheses (designators may nest {MAX_DEPTH} deep)"
                )
            stack.append([])
            opens.append(pos)
        elif tok == ")" and type(tok) is str:
            if len(stack) == 1:
                raise DesignatorSyntaxError(text, pos, "unbalanced ')'")
            done = stack.pop()
            stack[-1].append((done, opens.pop()))
        else:
            stack[-1].append((tok, pos))
    if len(stack) > 1:
        raise DesignatorSyntaxError(text, opens[-1], "unclosed '('")
    return stack[0]


def _symbol(tok: Any) -> str:
    if isinstance(tok, _Bars):
        return str(tok)
    return tok.lstrip(":").split("::")[-1].upper()


def _is_number(tok: Any) -> bool:
    try:
        float(tok)
    except (TypeError, ValueError):
        return False
    return True


def _is_designator(items: list) -> bool:
    """Whether a list value is a designator (else it is a list value, such as a pose)."""
    if not items:
        return False
    head = items[0][0]
    if head is PRINTED:
        return True
    if type(head) is str and (
        _symbol(head) in ("A", "AN", "MAKE-DESIGNATOR") or head.startswith(":") and _symbol(head).lower() in KINDS
    ):
        return True
    if _properties_only(items):
        return True
    return len(items) == 1 and isinstance(head, list) and _properties_only(head)  # (((:on "x") ...))


def _properties_only(items: list) -> bool:
    """Every item is a ``(key value)`` list with a symbol for its key."""
    return bool(items) and all(
        isinstance(t, list) and len(t) >= 2 and type(t[0][0]) in (str, _Bars) and not _is_number(t[0][0])
        for t, _ in items
    )


def _list_text(items: list) -> str:
    """Return a list value as text, e.g. ``((1.0 2.0 0.0) (0 0 0 1))``."""
    parts = []
    for tok, _ in items:
        if isinstance(tok, list):
            parts.append(_list_text(tok))
        elif isinstance(tok, _Str):
            parts.append('"' + tok.replace("\\", "\\\\").replace('"', '\\"') + '"')
        elif tok is PRINTED:  # a print form that is no designator, inside a list value
            parts.append("#<")
        else:
            parts.append(str(tok) if _is_number(tok) else _symbol(tok))
    return "(" + " ".join(parts) + ")"


def _value(text: str, item: tuple[Any, int], key: str) -> Any:
    tok, pos = item
    if isinstance(tok, list):
        if _is_designator(tok):
            return _designator_from(text, tok, pos, KIND_BY_KEY.get(key))
        return _list_text(tok)
    if isinstance(tok, _Str):
        return str(tok)
    return _symbol(tok)


def _properties(text: str, items: list, kind: str) -> Designator:
    props = []
    for tok, pos in items:
        if not isinstance(tok, list) or len(tok) < 2 or not isinstance(tok[0][0], str):  # a list or #<: no key
            raise DesignatorSyntaxError(text, pos, "expected a property '(key value)'")
        key = _symbol(tok[0][0])
        if len(tok) == 2:
            props.append((key, _value(text, tok[1], key)))
        elif _is_make_designator(tok[1:]):
            props.append((key, _designator_from(text, tok[1:], tok[1][1], None)))
        else:
            raise DesignatorSyntaxError(text, tok[2][1], f"property {key} has more than one value")
    return Designator(kind, tuple(props))


def _is_make_designator(items: list) -> bool:
    return (
        bool(items)
        and type(items[0][0]) is str
        and (_symbol(items[0][0]) == "MAKE-DESIGNATOR" or _symbol(items[0][0]).lower() in KINDS)
    )


def _kind(text: str, word: str, pos: int) -> str:
    """Return the designator kind named by ``word`` (``OBJECT``, ``:location``, ...), or raise a syntax error."""
    kind = word.lower()
    if kind not in KINDS:
        raise DesignatorSyntaxError(text, pos, f"unknown designator kind {kind!r}")
    return kind


def _one_list(items: list) -> list:
    """Return the items of ``((:type :mug) ...)`` written as one list, or the items as they are."""
    return items[0][0] if len(items) == 1 and isinstance(items[0][0], list) else items


def _printed_designator(text: str, items: list, pos: int, default_kind: str | None) -> Designator:
    """``#<OBJECT-DESIGNATOR ((:TYPE :MUG)) {...}>`` or ``#<A LOCATION (ON "x")>``: the items after ``#<``."""
    if items and type(items[0][0]) is str and _symbol(items[0][0]).endswith("-DESIGNATOR"):
        kind = _kind(text, _symbol(items[0][0])[: -len("-DESIGNATOR")], items[0][1])
        return _properties(text, _one_list(items[1:]), kind)
    return _designator_from(text, items, pos, default_kind)


def _symbol_designator(text: str, items: list, default_kind: str | None) -> Designator:
    """Read a designator whose list starts with a symbol: ``make-designator``, ``a``/``an`` or ``:kind``."""
    head, head_pos = items[0]
    word = _symbol(head)
    if word == "MAKE-DESIGNATOR":
        return _designator_from(text, items[1:], head_pos, default_kind)
    if word in ("A", "AN"):
        if len(items) < 2 or not isinstance(items[1][0], str):
            raise DesignatorSyntaxError(text, head_pos, "expected a kind after 'a'/'an'")
        return _properties(text, items[2:], _kind(text, _symbol(items[1][0]), items[1][1]))
    if head.startswith(":") and word.lower() in KINDS:
        return _properties(text, _one_list(items[1:]), word.lower())
    raise DesignatorSyntaxError(text, head_pos, f"unexpected {head!r}")


def _designator_from(text: str, items: list, pos: int, default_kind: str | None) -> Designator:
    """Read a designator from the items of one list (or of the whole text)."""
    if not items:
        raise DesignatorSyntaxError(text, pos, "empty designator")
    head, head_pos = items[0]
    if head is PRINTED:
        return _printed_designator(text, items[1:], head_pos, default_kind)
    if isinstance(head, (_Str, _Bars)):
        raise DesignatorSyntaxError(text, head_pos, f"unexpected {head!r}")
    if not isinstance(head, list):
        return _symbol_designator(text, items, default_kind)
    if len(items) == 1 and head and isinstance(head[0][0], list):
        items = head  # ((:on "x") (:name "y")): one list of properties
    if default_kind is None:
        raise DesignatorSyntaxError(
            text, pos, "cannot tell the designator kind; write '(a location ...)' or ':location ...'"
        )
    return _properties(text, items, default_kind)


def parse_designator(text: str, default_kind: str | None = None) -> Designator:
    """Parse any of the spellings (module docstring); ``default_kind`` for a bare property list."""
    if not text or not text.strip():
        raise DesignatorSyntaxError(text or "", 0, "empty designator text")
    items = _read(text)
    if len(items) == 1 and isinstance(items[0][0], list) and items[0][0] and not isinstance(items[0][0][0][0], list):
        head = items[0][0][0][0]
        if head is PRINTED or type(head) is str and _symbol(head) in ("A", "AN", "MAKE-DESIGNATOR"):
            return _checked(text, _designator_from(text, items[0][0], items[0][1], default_kind))
    return _checked(text, _designator_from(text, items, 0, default_kind))


def _checked(text: str, designator: Designator) -> Designator:
    if designator.depth() > MAX_DEPTH:
        raise DesignatorSyntaxError(text, 0, f"designators nested deeper than {MAX_DEPTH} levels")
    return designator


def _print_value(value: Any) -> str:
    if isinstance(value, Designator):
        return to_cram(value)
    if _SYMBOL.fullmatch(value):
        return value.lower()
    escaped = value.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _print_key(key: str) -> str:
    if _SYMBOL.fullmatch(key):
        return key.lower()
    escaped = key.replace("\\", "\\\\").replace("|", "\\|")
    return f"|{escaped}|"


def to_cram(designator: Designator) -> str:
    """Print ``designator`` in the description form, e.g. ``(an object (type mug))``.

    What it prints parses back to ``designator`` (module docstring).
    """
    article = "an" if designator.kind[0] in "aeiou" else "a"
    props = "".join(f" ({_print_key(key)} {_print_value(value)})" for key, value in designator.properties)
    return f"({article} {designator.kind}{props})"
