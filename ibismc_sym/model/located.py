"""What the synthesis finds in the expressions a file gave, told at the file's own key and line.

The synthesis names what it works on by the regular form's keys: ``dynamics.M11`` .. ``M22`` (p1'' =
M11 + M12 (U + d1), p2'' = M21 + M22 (U + d2)), ``input.u``, ``domain``, ``design.gains``.  A file
that lists its coordinates by name, or gives `mechanics`, has none of the M keys: its M11 is the
drift of the coordinate in the p1 role, or a part of what the Euler-Lagrange equations derived from
its energies.  The loader records, for each such key, where in the file it came from (`Origin`);
`located_problems` turns a message of the synthesis into problems at those places, in the file's
words, and says what sympy's ``zoo`` and ``nan`` are.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Mapping

from ibismc_sym.core.errors import Problem

__all__ = ["Origin", "PLANT", "located_problems", "plain_words"]

PLANT = "dynamics"  # the key an unkeyed message of the synthesis is about: the plant
_SECTIONS = ("coordinates", "parameters", "definitions", "dynamics", "mechanics", "input", "domain", "design",
             "reference", "simulation", "scenarios", "sensors")
_KEY = r"(?:%s)(?:\.[A-Za-z0-9_]+)*" % "|".join(_SECTIONS)
_KEYED = re.compile(rf"^({_KEY}(?:, {_KEY})*): (.*)$", re.S)
_SUBJECT = re.compile(rf"^({_KEY}) (.*)$", re.S)  # "dynamics.M11 is zoo at ...": the key is the sentence's subject
_SYMPY_WORDS = ((re.compile(r"-zoo\b|\bzoo\b"), "infinite (a division by zero)"),
                (re.compile(r"\bnan\b"), "undefined (0/0)"),
                (re.compile(r"-oo\b"), "-infinity"), (re.compile(r"\boo\b"), "infinity"))


@dataclass(frozen=True)
class Origin:
    """Where a key of the synthesis came from in the file.

    Parameters
    ----------
    where : str
        The file's own key(s), e.g. ``dynamics.theta.gain`` or ``mechanics.kinetic``.
    line, column : int
        1-based.
    """

    where: str
    line: int
    column: int


def plain_words(text: str, words: Mapping[str, str] | None = None) -> str:
    """A message with sympy's names for infinities said in words, and the regular form's names
    replaced by the file's (`words`: e.g. ``{"M12": "gain(x)"}``).

    Parameters
    ----------
    text : str
    words : mapping of str to str, optional

    Returns
    -------
    str
    """
    for pattern, said in _SYMPY_WORDS:
        text = pattern.sub(said, text)
    for name, said in (words or {}).items():
        text = re.sub(rf"(?<![A-Za-z0-9_.]){re.escape(name)}(?![A-Za-z0-9_])", said, text)
    return text


def located_problems(path: str, origins: Mapping[str, Origin], message: str,
                     words: Mapping[str, str] | None = None) -> list[Problem]:
    """The lines of a synthesis message as problems at the file's keys.

    Parameters
    ----------
    path : str
        The file, as problems show it.
    origins : mapping of str to Origin
        The synthesis's keys (``dynamics.M12``, ``input.u``, ``domain``, ...) -> where they came from.
    message : str
        One problem a line, ``"key, key: text"`` or unkeyed (then about the plant).
    words : mapping of str to str, optional
        The regular form's names -> the file's, for the text (none where the file uses them).

    Returns
    -------
    list of Problem
        One per line, at the first key's origin, naming the file's keys.
    """
    problems = []
    for line in message.splitlines():
        if not line.strip():
            continue
        found, subject = _KEYED.match(line), _SUBJECT.match(line)
        keys, text = (found.group(1).split(", "), found.group(2)) if found else \
            ([subject.group(1)], subject.group(2)) if subject else ([PLANT], line)
        places: list[Origin] = []
        for key in keys:
            origin = origins.get(key) or origins.get(key.split(".")[0]) or Origin(key, 1, 1)
            if all(origin.where != p.where for p in places):
                places.append(origin)
        where = ", ".join(p.where for p in places)
        text = f"{where} {text}" if subject and not found else text
        problems.append(Problem(path, places[0].line, places[0].column, where, plain_words(text, words)))
    return problems
