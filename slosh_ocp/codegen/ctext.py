"""Text that reaches generated C: comments and string literals that cannot change the program.

Generated C never embeds user text (a config path, a name) except through these functions:
:func:`c_comment` keeps a block comment a comment (no ``*/`` or ``/*``, no trigraph, one line),
:func:`c_string` writes a string literal whose compiled bytes are exactly the text's UTF-8 bytes
(every byte outside a plain set as a three-digit octal escape, so quotes, backslashes, newlines,
trigraphs and ``%`` are inert). Harness code prints such strings as data (``fputs``), never as a
format.
"""
from __future__ import annotations

import re
import string

#: Longest string literal a C99 compiler must accept (5.2.4.1, after concatenation).
C99_STRING_LIMIT = 4095
#: Bytes a string literal holds as they are; every other byte becomes an octal escape.
_PLAIN = frozenset((string.ascii_letters + string.digits + " _.,:;+=/()<>#@!~^&|*'[]{}-").encode())


def c_string(text: str) -> str:
    """``text`` as a C string literal (with its quotes) of the same bytes; ValueError for a NUL
    byte (a C string cannot hold it), a lone surrogate (no UTF-8 bytes) or a text beyond
    :data:`C99_STRING_LIMIT` bytes."""
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ValueError(f"a C string literal holds UTF-8 text; {text[exc.start]!r} (a lone surrogate) has no "
                         "UTF-8 bytes") from None
    if b"\0" in data:
        raise ValueError("a C string literal cannot hold a NUL character")
    if len(data) > C99_STRING_LIMIT:
        raise ValueError(f"a C99 string literal holds at most {C99_STRING_LIMIT} bytes, not {len(data)}")
    return '"' + "".join(chr(b) if b in _PLAIN else f"\\{b:03o}" for b in data) + '"'


def c_comment(text: str) -> str:
    """``text`` as the inside of a one-line block comment: non-printable or non-ASCII characters
    become ``?``, no two ``?`` stay adjacent (no trigraph), and ``*/`` and ``/*`` are broken apart."""
    line = "".join(c if " " <= c <= "~" else "?" for c in text)
    line = re.sub(r"\?(?=\?)", "?_", line)
    while "*/" in line or "/*" in line:
        line = line.replace("*/", "*_/").replace("/*", "/_*")
    return line
