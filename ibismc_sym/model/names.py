"""The rules for the names a model file declares: identifiers that are safe in every backend.

A declared name (coordinate, velocity, parameter, definition, input) becomes a sympy symbol, a
C struct member or local, and a Python identifier, so it may not be a Python or C keyword, a
function of the expressions, one of the synthesis' own symbols or a name of the C headers the
generated code includes.  The model's `name` becomes the C prefix and the output folder.  A
misspelled name or key is answered with the closest valid one (`closest`).
"""

from __future__ import annotations

import difflib
import keyword
import re
from typing import Iterable

from ibismc_sym.model.expressions import FUNCTIONS

__all__ = ["C_COMMON_NAMES", "C_KEYWORDS", "C_STANDARD_NAMES", "MAX_MODEL_NAME", "RESERVED_NAMES",
           "closest", "model_name_problem", "name_problem"]

MAX_MODEL_NAME = 40

# Names the synthesis uses for its own symbols; a model may not declare them.
# x1..x4 may appear in a disturbance expression (regular-form state).
RESERVED_NAMES = frozenset(
    ["t", "pi", "x1", "x2", "x3", "x4", "chi1", "chi2", "chi3", "z", "sigma",
     "r0", "r1", "r2", "r3", "r4", "r5", "e1", "e2", "e3", "e4",
     "kappa1", "kappa2", "kappa3", "kappa4", "kappa5",
     "eta1", "eta2", "eta3", "eta4",
     # members of the generated parameter struct besides the model's (ibismc_sym.core.interface)
     "kappa", "eta", "u_limit", "b_min", "state_limit", "lqr_k"]
)

C_KEYWORDS = frozenset(
    ["auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
     "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
     "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
     "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary"]
)
# further names a model's C prefix may not be
C_COMMON_NAMES = frozenset(["main", "NULL", "NAN", "INFINITY", "errno"])
# Macros and names of the C headers the generated code includes (<math.h>, <stddef.h>, and
# glibc's math constants): a parameter becomes a struct member, which a macro would replace.
C_STANDARD_NAMES = frozenset([
    "NULL", "NAN", "INFINITY", "HUGE_VAL", "HUGE_VALF", "HUGE_VALL", "EOF", "errno", "EDOM", "ERANGE",
    "EILSEQ", "FP_NAN", "FP_INFINITE", "FP_ZERO", "FP_SUBNORMAL", "FP_NORMAL", "FP_ILOGB0", "FP_ILOGBNAN",
    "FP_FAST_FMA", "FP_FAST_FMAF", "FP_FAST_FMAL", "MATH_ERRNO", "MATH_ERREXCEPT", "math_errhandling",
    "offsetof", "assert", "isfinite", "isnan", "isinf", "isnormal", "signbit", "fpclassify", "isgreater",
    "isgreaterequal", "isless", "islessequal", "islessgreater", "isunordered", "bool", "true", "false",
    "M_E", "M_LOG2E", "M_LOG10E", "M_LN2", "M_LN10", "M_PI", "M_PI_2", "M_PI_4", "M_1_PI", "M_2_PI",
    "M_2_SQRTPI", "M_SQRT2", "M_SQRT1_2", "main", "size_t", "ptrdiff_t", "wchar_t", "max_align_t",
    "float_t", "double_t", "fabs", "fabsf", "copysign", "fmax", "fmin", "sqrtf", "powf", "pow",
])

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def name_problem(text: str) -> str | None:
    """Why `text` cannot be a declared name (coordinate, velocity, parameter, definition, input).

    Parameters
    ----------
    text : str
        The name as written in the file.

    Returns
    -------
    str or None
        The message, None when the name is allowed.
    """
    if text.startswith("_"):
        return f"name '{text}' must not start with an underscore"
    if not _IDENTIFIER.fullmatch(text):
        return f"'{text}' is not a valid name (letters, digits and '_', starting with a letter)"
    if keyword.iskeyword(text) or keyword.issoftkeyword(text):
        return f"name '{text}' is a Python keyword"
    if text in C_KEYWORDS:
        return f"name '{text}' is a C keyword"
    if text in FUNCTIONS:
        return f"name '{text}' is the name of a function"
    if text in RESERVED_NAMES:
        return f"name '{text}' is reserved"
    if text in C_STANDARD_NAMES:
        return f"name '{text}' is a name of the C standard library the generated code uses"
    return None


def model_name_problem(text: str) -> str | None:
    """Why `text` cannot be the model's name (the C prefix and the output folder).

    Parameters
    ----------
    text : str
        The model name as written in the file.

    Returns
    -------
    str or None
        The message, None when the name is allowed.
    """
    if not _IDENTIFIER.fullmatch(text):
        return (f"'{text}' is not a valid model name (letters, digits and '_', starting with a letter;"
                " it becomes a C prefix)")
    if len(text) > MAX_MODEL_NAME:
        return f"model name is too long ({len(text)} characters, at most {MAX_MODEL_NAME})"
    if keyword.iskeyword(text) or keyword.issoftkeyword(text):
        return f"model name '{text}' is a Python keyword"
    if text in C_KEYWORDS or text in C_COMMON_NAMES:
        return f"model name '{text}' is reserved in C"
    return None


def closest(word: str, candidates: Iterable[str]) -> str:
    """A " (did you mean 'x'?)" for the candidate closest to a misspelled word, or "".

    Parameters
    ----------
    word : str
        What the file says.
    candidates : iterable of str
        What it may say there.

    Returns
    -------
    str
    """
    close = difflib.get_close_matches(word, sorted(candidates), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""
