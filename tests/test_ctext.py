"""Text that reaches generated C: string literals give back exactly their text, comments stay comments.

The truth is the C compiler itself: a program with every hostile text as a comment and as a string
literal must compile under the strict flags (an injected declaration would be an unused variable,
an error under -Werror) and print the texts' bytes back unchanged.
"""
from __future__ import annotations

import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slosh_ocp.codegen.ctext import C99_STRING_LIMIT, c_comment, c_string
from slosh_ocp.codegen.generate import CFLAGS, compiler

from conftest import needs_cc

HOSTILE = [
    "*/", "/*", "*/ static int injected = 1; /*", '"', '"; static int injected = 1; const char *x = "', "\\",
    "back\\", "new\nline", "\r\n", "tab\t", "??/", "??=define X", "??(??)??<??>??'??!??-", "???/", "%s%n%x%%",
    "é ü ∂ 漢", "\x7f\x01\x1b[31m", "// line comment", "#include <stdlib.h>", "'", "?", "??", "a\\\nb",
]


def _round_trip(texts: list[str], tmp_path) -> list[bytes]:
    """Compile a program holding each text as a comment and a string literal; its output, split."""
    body = ["#include <stdio.h>"]
    for k, text in enumerate(texts):
        body += [f"/* {c_comment(text)} */", f"static const char S{k}[] = {c_string(text)};"]
    body += ["int main(void) {"] + [f"    fputs(S{k}, stdout); fputc(0, stdout);" for k in range(len(texts))]
    body += ["    return 0;", "}", ""]
    source = tmp_path / "texts.c"
    source.write_text("\n".join(body), encoding="ascii")
    exe = tmp_path / "texts"
    build = subprocess.run([compiler(), *CFLAGS, "-o", str(exe), str(source)], capture_output=True, text=True)
    assert build.returncode == 0 and build.stderr == "", build.stderr
    run = subprocess.run([str(exe)], capture_output=True)
    assert run.returncode == 0
    return run.stdout.split(b"\0")[:-1]


@needs_cc
def test_hostile_texts_compile_strictly_and_come_back_unchanged(tmp_path):
    assert _round_trip(HOSTILE, tmp_path) == [t.encode() for t in HOSTILE]


@needs_cc
@settings(max_examples=3, deadline=None)
@given(texts=st.lists(st.text(st.characters(blacklist_characters="\0", blacklist_categories=("Cs",)), max_size=40),
                      min_size=30, max_size=30))
def test_any_text_compiles_strictly_and_comes_back_unchanged(tmp_path_factory, texts):
    assert _round_trip(texts, tmp_path_factory.mktemp("texts")) == [t.encode() for t in texts]


def test_a_lone_surrogate_is_refused():
    """Text with no UTF-8 bytes (a lone surrogate, U+D800..U+DFFF) cannot become a literal of its bytes."""
    with pytest.raises(ValueError, match="lone surrogate"):
        c_string("t1\ud800")


def test_literals_and_comments_are_plain_ascii_without_terminators():
    for text in HOSTILE:
        literal, comment = c_string(text), c_comment(text)
        assert literal.isascii() and literal.startswith('"') and literal.endswith('"')
        assert '"' not in literal[1:-1] and "?" not in literal and "%" not in literal and "\n" not in literal
        assert comment.isascii() and comment.isprintable()
        assert "*/" not in comment and "/*" not in comment and "??" not in comment


def test_a_nul_or_an_overlong_text_is_refused():
    with pytest.raises(ValueError, match="NUL"):
        c_string("a\0b")
    assert c_string("x" * C99_STRING_LIMIT).count("x") == C99_STRING_LIMIT
    with pytest.raises(ValueError, match="4095"):
        c_string("x" * (C99_STRING_LIMIT + 1))
