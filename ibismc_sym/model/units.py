"""Numbers with units in a model file: ``20 deg``, ``36 cm``, ``0.5 kg``, ``1.2 rad/s``, ``3000 rpm``, in SI.

Wherever a number is expected, the file may write a unit after it, separated by a space.  The
number is read as every number is (`ibismc_sym.model.expressions`: ``pi/4 rad`` is allowed), the
unit by pint, and the value is converted to SI base units (degrees to radians, centimetres to
metres, grams to kilograms, rpm to rad/s).  The result is a `Quantity`: a float, which remembers
what was written, its SI unit and its dimension, so that the loader can check that an angle is an
angle and a time a time (`ibismc_sym.model.plausibility`), and the reports can print the unit.

pint and its registry take about a second to load, so pint is imported only when a file writes a
unit (`split` decides that without it).  Only the unit's text reaches pint, never the number,
and only after its length, characters and exponents are checked.
"""

from __future__ import annotations

import functools
import math
import re
import sys
from typing import Any

from ibismc_sym.core.cbuild import cache_dir
from ibismc_sym.model.expressions import ExpressionError, parse_number
from ibismc_sym.model.names import closest

__all__ = ["COMMON_UNITS", "Quantity", "ANGLE", "dimension_text", "plain", "quantity", "si_text", "split",
           "unit_registry"]

MAX_UNIT_LENGTH = 40
_UNIT_TEXT = re.compile(r"([A-Za-z_°µΩ%]|1\s*/)[A-Za-z0-9_ */^().°µΩ%-]*\Z")
_BIG_EXPONENT = re.compile(r"(\*\*|\^)\s*\(?\s*-?\d{3,}")
# What the "did you mean" of an unknown unit offers.
COMMON_UNITS = ("deg", "rad", "rev", "rpm", "m", "cm", "mm", "km", "kg", "g", "s", "ms", "min", "h", "Hz", "N",
                "V", "A", "W", "rad/s", "deg/s", "m/s", "N*m", "kg*m^2", "percent")

# A dimension is the SI base units' exponents, radian included (pint's radian is a base unit).
Dimension = tuple[tuple[str, float], ...]
ANGLE: Dimension = (("radian", 1),)
_SYMBOLS = {"meter": "m", "kilogram": "kg", "second": "s", "radian": "rad", "ampere": "A", "kelvin": "K",
            "mole": "mol", "candela": "cd"}
# SI's own names for a few derived units, by dimension
_NAMED: dict[Dimension, str] = {
    (("kilogram", 1), ("meter", 1), ("second", -2)): "N",
    (("kilogram", 1), ("meter", 2), ("second", -2)): "N m",
    (("ampere", -1), ("kilogram", 1), ("meter", 2), ("second", -3)): "V",
    (("kilogram", 1), ("meter", 2), ("second", -3)): "W",
}
_WORDS: dict[Dimension, str] = {
    ANGLE: "an angle", (("meter", 1),): "a length", (("second", 1),): "a time", (("kilogram", 1),): "a mass",
    (("second", -1),): "a rate (1/s)", (("radian", 1), ("second", -1)): "an angular velocity",
    (("meter", 1), ("second", -1)): "a velocity", (): "a pure number",
}


class Quantity(float):
    """A number the file wrote with a unit: its value in SI, and what was written.

    Parameters
    ----------
    value : float
        The value in SI base units.
    written : str
        The text as the file has it (``"20 deg"``).
    dimension : tuple of (str, float)
        The SI base units' exponents, sorted (radian counts as one).
    """

    written: str
    dimension: Dimension

    def __new__(cls, value: float, written: str = "", dimension: Dimension = ()) -> "Quantity":
        self = super().__new__(cls, value)
        self.written = written
        self.dimension = dimension
        return self

    def __getnewargs__(self) -> tuple[float, str, Dimension]:  # type: ignore[override]  # pickled with its unit
        return (float(self), self.written, self.dimension)

    @property
    def unit(self) -> str:
        """The SI unit the value is in, as the reports print it (``"rad"``, ``"m"``, ``"N"``)."""
        return si_text(self.dimension)


def si_text(dimension: Dimension) -> str:
    """The SI unit of a dimension: SI's name where it has one (N, V), else its base units.

    Parameters
    ----------
    dimension : tuple of (str, float)

    Returns
    -------
    str
        E.g. ``"m"``, ``"rad/s"``, ``"N"``, ``"kg m^2"``; ``""`` for a pure number.
    """
    if dimension in _NAMED:
        return _NAMED[dimension]
    def power(name: str, exponent: float) -> str:
        e = int(exponent) if float(exponent).is_integer() else exponent
        return _SYMBOLS.get(name, name) + ("" if e == 1 else f"^{e}")
    up = [power(n, e) for n, e in dimension if e > 0]
    down = [power(n, -e) for n, e in dimension if e < 0]
    text = " ".join(up) or ("1" if down else "")
    return text + (f"/{down[0]}" if len(down) == 1 else f"/({' '.join(down)})" if down else "")


def dimension_text(dimension: Dimension) -> str:
    """A dimension in words, for a message: "an angle", "a length", "a time", or its SI unit.

    Parameters
    ----------
    dimension : tuple of (str, float)

    Returns
    -------
    str
    """
    return _WORDS.get(dimension, f"a quantity in {si_text(dimension)}")


def split(text: Any) -> tuple[str, str, int] | None:
    """Where a number's text ends and its unit begins, without pint.

    Parameters
    ----------
    text : object
        A value of the file.

    Returns
    -------
    (str, str, int) or None
        The number's text, the unit's text and the unit's offset in `text`, for the first space
        after which a unit-like word follows and before which a number stands; None where `text`
        is not such a string (a plain number, an expression).
    """
    if not isinstance(text, str):
        return None
    for match in re.finditer(r"\s+", text):
        left, right = text[:match.start()], text[match.end():]
        if not left.strip() or not _UNIT_TEXT.match(right.rstrip()):
            continue
        try:
            parse_number(left)
        except ExpressionError:
            continue
        return left, right.rstrip(), match.end()
    return None


@functools.lru_cache(maxsize=1)
def unit_registry() -> Any:
    """pint's unit registry, built once: the one the model files' units and the logs' units share.

    Returns
    -------
    pint.UnitRegistry
        Built on first use (about half a second: only a file or a log that writes a unit pays it), from
        pint's cache of its definitions in the tool's cache folder where it can be written.
    """
    if "pint" not in sys.modules and "dask" not in sys.modules:
        # pint imports dask (0.3 s) where it is installed, to accept dask arrays; the tool hands
        # pint plain floats only, so dask is hidden from pint's import (`find_spec` answers None
        # for a module that sys.modules maps to None) and stays importable afterwards
        sys.modules["dask"] = None  # type: ignore[assignment]
        try:
            import pint  # a file with units only: pint's import and registry cost about half a second
        finally:
            del sys.modules["dask"]
    import pint
    try:
        # pint's own cache of its parsed definitions (0.06 s instead of 0.2 s), in the tool's cache folder
        return pint.UnitRegistry(cache_folder=cache_dir() / "pint")
    except Exception:  # noqa: BLE001 -- an unwritable folder or a half-written cache file: parse them anew
        return pint.UnitRegistry()


def quantity(text: str) -> Quantity:
    """A number with a unit, as a Quantity in SI base units.

    Parameters
    ----------
    text : str
        E.g. ``"20 deg"``, ``"pi/4 rad"``, ``"36 cm"``, ``"1.2 rad/s"``.

    Returns
    -------
    Quantity

    Raises
    ------
    ExpressionError
        Where the text is not a number and a unit, the unit is not one pint knows (the offset
        points at it), or the value in SI is not finite.
    """
    found = split(text)
    if found is None:
        raise ExpressionError("expected a number, optionally with a unit (20 deg, 36 cm)")
    number_text, unit_text, offset = found
    number = parse_number(number_text)
    if len(unit_text) > MAX_UNIT_LENGTH or _BIG_EXPONENT.search(unit_text):
        raise ExpressionError(f"the unit {unit_text!r} is too long or has too large an exponent", offset)
    ureg = unit_registry()
    try:
        base = ureg.Quantity(number, ureg.parse_units(unit_text)).to_base_units()
        value = float(base.magnitude)
        dimension = tuple(sorted((str(n), float(e)) for n, e in base.unit_items()))
    except Exception:  # noqa: BLE001 -- pint refuses hostile text with many exception types; each is the same problem
        raise ExpressionError(f"{unit_text!r} is not a unit (write e.g. 20 deg, 36 cm, 0.5 kg, 1.2 rad/s)"
                              + closest(unit_text, COMMON_UNITS), offset) from None
    if not math.isfinite(value):
        raise ExpressionError(f"{text.strip()} is not a finite number in SI units", offset)
    dimension = tuple((n, int(e) if e.is_integer() else e) for n, e in dimension)
    return Quantity(value, text.strip(), dimension)


def plain(value: Any) -> Any:
    """A value of the file with every Quantity made a plain float (in mappings, tuples and lists too).

    Parameters
    ----------
    value : object

    Returns
    -------
    object
    """
    if isinstance(value, Quantity):
        return float(value)
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return type(value)(plain(v) for v in value)
    return value
