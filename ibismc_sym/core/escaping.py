"""Text from the model file made safe for each file it is copied into.

A model's description (any Unicode, control characters included) reaches C
comments, Python comments and docstrings, and Markdown.  Each target gets the
text on one line, with what that target would read as syntax neutralized:

- C comment: ``/*`` and ``*/`` broken apart, line splices (a trailing backslash)
  and trigraphs impossible, non-ASCII and control characters as ``\\uXXXX``-style
  escapes, so any C99 compiler in any source character set reads it as plain text;
- Python: the same characters escaped inside a ``#`` comment or a docstring that
  is raw-safe (no backslash, no quote run, no NUL can end or break it);
- Markdown: the characters Markdown interprets escaped with a backslash.
"""

from __future__ import annotations

import re

__all__ = ["one_line", "c_comment", "python_text", "markdown_text"]

_MAX_LENGTH = 500


def one_line(text: str, limit: int = _MAX_LENGTH) -> str:
    """The text's words joined by single spaces, cut to `limit` characters.

    Parameters
    ----------
    text : str
    limit : int, optional

    Returns
    -------
    str
    """
    words = " ".join(str(text).split())
    return words if len(words) <= limit else words[: limit - 3] + "..."


def _ascii(text: str) -> str:
    """Printable ASCII only: every other character as <U+XXXX> (backslash-free)."""
    return "".join(ch if " " <= ch <= "~" else f"<U+{ord(ch):04X}>" for ch in text)


def c_comment(text: str) -> str:
    """Text that can stand inside a C block comment.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        Printable ASCII without ``/*``, ``*/``, backslashes or ``??`` (trigraphs).
    """
    s = _ascii(one_line(text)).replace("\\", "/")
    while "/*" in s or "*/" in s:
        s = s.replace("/*", "/ *").replace("*/", "* /")
    while "??" in s:
        s = s.replace("??", "? ?")
    return s


def python_text(text: str) -> str:
    """Text that can stand inside a Python comment or a triple-quoted docstring.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
        Printable ASCII without backslashes or double quotes.
    """
    return _ascii(one_line(text)).replace("\\", "/").replace('"', "'")


_MARKDOWN_SPECIAL = re.compile(r"([\\`*_{}\[\]()#+\-.!|<>~])")


def markdown_text(text: str) -> str:
    """Text shown literally in Markdown.

    Parameters
    ----------
    text : str

    Returns
    -------
    str
    """
    s = "".join(ch for ch in one_line(text) if ch >= " " and ch != "\x7f")
    return _MARKDOWN_SPECIAL.sub(r"\\\1", s)
