r"""The one escaping rule for texts in pracmln constants (docs/pracmln-on-python311.md §9).

Every value text that goes into an ``.mln`` formula, a ``.db`` line, a domain
declaration or a query string passes through :func:`quote`; nothing else in
the project may build a quoted constant.  Under pracmln's ``PRACGrammar`` a
quoted constant may hold printable ASCII and spaces but no ``"`` and there is
no escape mechanism and no empty constant; ``.db`` parsing treats any line
with ``{`` as a domain declaration, domain declarations and ``Database.write``
split on ``,``, ``parse_queries`` counts parentheses without regard to quotes,
tabs are expanded by column, non-ASCII fails, and the comment stripper treats
``\`` inside quotes as an escape.

The rule:

* kept verbatim: ASCII letters, digits, space and ``_ - . : ; / ? < > = !``
  (so ``"OBJECT-IN-HAND ?OBJ"``, ``"object.AT::location.ON"``,
  ``"<hard coded pose>"`` and ``" "`` stay readable; runs of spaces were
  probed and survive formulas, ``.db`` lines, queries and domain declarations);
* every other character, and ``%`` itself, becomes ``%XX`` for each byte of
  its UTF-8 encoding (upper-case hex);
* the empty text becomes ``"%"`` -- a lone ``%`` never occurs otherwise, so
  the encoding is unambiguous.
"""

from __future__ import annotations

import re
import string

SAFE_CHARACTERS = frozenset(string.ascii_letters + string.digits + " _-.:;/?<>=!")
EMPTY_TEXT = '"%"'
_ESCAPE = re.compile(r"(?:%[0-9A-F]{2})+")


def quote(text: str) -> str:
    """Return the pracmln constant (double quotes included) that stands for ``text``."""
    if text == "":
        return EMPTY_TEXT
    out = []
    for char in text:
        if char in SAFE_CHARACTERS:
            out.append(char)
        else:
            out.extend(f"%{byte:02X}" for byte in char.encode("utf-8"))
    return '"' + "".join(out) + '"'


def unquote(constant: str) -> str:
    """Return the text a constant made by :func:`quote` stands for (its inverse)."""
    if len(constant) < 2 or constant[0] != '"' or constant[-1] != '"':
        raise ValueError(f"not a quoted constant: {constant!r}")
    if constant == EMPTY_TEXT:
        return ""
    body = constant[1:-1]
    rest = _ESCAPE.sub("", body)
    if any(char not in SAFE_CHARACTERS for char in rest):
        raise ValueError(f"not a constant made by quote(): {constant!r}")
    return _ESCAPE.sub(lambda m: bytes.fromhex(m.group(0).replace("%", "")).decode("utf-8"), body)


def for_terminal(text: str) -> str:
    r"""Return ``text`` safe to print on a terminal.

    Control and format characters (ESC sequences, carriage returns,
    bidirectional overrides), and what is not text (lone surrogates), become
    visible escapes such as ``\x1b``; a value read from a log cannot move the
    cursor, retitle the window or hide what follows.  JSON output needs none of
    this (``json.dumps`` escapes).

    >>> for_terminal("MUG\x1b]0;owned\x07 \u202e")
    'MUG\\x1b]0;owned\\x07 \\u202e'
    """
    if text.isprintable():
        return text
    return "".join(char if char.isprintable() or char == " " else _visible(char) for char in text)


def lines_for_terminal(text: str) -> str:
    """Return a message of several lines for the terminal: each line :func:`for_terminal`."""
    return "\n".join(map(for_terminal, text.split("\n")))


def _visible(char: str) -> str:
    code = ord(char)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"
