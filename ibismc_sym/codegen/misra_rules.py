"""The category of each MISRA C:2012 guideline, for the static-analysis gate.

The MISRA rule texts are not free, so cppcheck's MISRA addon, run without them, names a finding
by its rule number only.  This is the project's own table of the categories (Mandatory, Required,
Advisory) of MISRA C:2012 with its amendments (up to the 2023 consolidation), written from the
public headline list of the guidelines: rule numbers and categories, no rule text.  A rule that is
not in the table is treated as Required (`category`), so a gap in it can only make the gate
stricter.
"""

from __future__ import annotations

__all__ = ["MANDATORY", "REQUIRED", "ADVISORY", "RULE_CATEGORY", "category"]

MANDATORY = "Mandatory"
REQUIRED = "Required"
ADVISORY = "Advisory"

_M, _R, _A = MANDATORY, REQUIRED, ADVISORY

# Section -> the categories of its rules 1, 2, ... in order (Rule <section>.<n>).
_RULES: dict[int, str] = {
    1: "R A R R R",
    2: "R R A A A A A A",
    3: "R R",
    4: "R A",
    5: "R R R R R R R R A",
    6: "R R R",
    7: "R R R R M R",
    8: "R R R R R R A R A R A R A R R A A",
    9: "M R R R R R M",
    10: "R R R R A R R R",
    11: "R R R A A R R R R R",
    12: "A R A A M R",
    13: "R R A A R M",
    14: "R R R R",
    15: "A R R A A R R",
    16: "R R R R R R R",
    17: "R R M M A M R A M R A A R",
    18: "R R R A A R R R R M",
    19: "M A R",
    20: "A R R R A R R R R A R R R R",
    21: "R R R R R R R R R R R A M R R R M M M M R M R R R R",
    22: "R M R M M M R R R R R M R M R R R R R M",
    23: "A R A R A R A R",
}

# Dir <section>.<n>: cppcheck's addon checks few of them; they are listed for docs/misra.md.
_DIRECTIVES: dict[int, str] = {
    1: "R",
    2: "R",
    3: "R",
    4: "R A R A A A R A A R R R A R R",
    5: "R R R",
}

_LETTER = {"M": _M, "R": _R, "A": _A}

RULE_CATEGORY: dict[str, str] = {
    **{f"{s}.{n}": _LETTER[c] for s, row in _RULES.items() for n, c in enumerate(row.split(), start=1)},
    **{f"Dir {s}.{n}": _LETTER[c] for s, row in _DIRECTIVES.items() for n, c in enumerate(row.split(), start=1)},
}


def category(rule: str) -> str:
    """The category of a MISRA C:2012 rule (``"10.4"``) or directive (``"Dir 4.9"``).

    Parameters
    ----------
    rule : str
        The rule number as cppcheck's addon names it (``misra-c2012-10.4`` -> ``"10.4"``).

    Returns
    -------
    str
        `MANDATORY`, `REQUIRED` or `ADVISORY`; `REQUIRED` for a number the table does not know.
    """
    return RULE_CATEGORY.get(rule, REQUIRED)
