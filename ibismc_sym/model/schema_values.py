"""The values a model file's keys take, as pydantic types that report a problem in the file's words.

Each type (a number or a constant expression, a positive one, a count, a name, an interval, a
pole, ...) is an ``Annotated`` type whose validator raises a located `_refuse` error: its message
is the one the user reads, with a column offset inside a plain scalar where one applies.  Every
type lets a `ibismc_sym.model.tree.Hole` through (a value whose problem is reported already), so
that the rest of the file is still checked.  `ibismc_sym.model.schema` declares the sections
from these.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Callable

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    PlainValidator,
    WrapValidator,
)
from pydantic_core import PydanticCustomError

from ibismc_sym import estimators
from ibismc_sym.core.interface import SINGULAR_LAWS
from ibismc_sym.model import units
from ibismc_sym.model.expressions import ExpressionError, parse_number
from ibismc_sym.model.names import closest, model_name_problem, name_problem
from ibismc_sym.model.sensors import MAX_DELAY
from ibismc_sym.model.tree import Hole, describe

__all__ = ["Box", "Case", "Channel", "Count", "Counts", "Delay", "Description", "EstimatorKind", "gains_or_auto",
           "Expression", "Interval", "ModelName", "Name", "NonNegative", "Number", "Pole", "Positive",
           "SWITCHING", "Section", "Singular", "Switching", "Velocity"]


SWITCHING = ("sign", "sat", "tanh")


class Section(BaseModel):
    """A mapping of the file: its keys are the fields, any other key is refused."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def _refuse(message: str, offset: int = 0, at_parent: bool = False) -> PydanticCustomError:
    """The error of a value: `offset` is a column offset into a plain scalar; `at_parent` names the
    key path of the enclosing value (a box's [low, high]) rather than the item's."""
    return PydanticCustomError("model_file", "{message}", {"message": message, "offset": offset,
                                                           "at_parent": at_parent})


def _number(value: Any) -> Any:
    """A number or a constant expression (``pi/4``), as a finite float."""
    if isinstance(value, Hole):
        return value
    if isinstance(value, dict) and "value" in value:  # a newcomer's {value: 0.3, unit: kg}
        written = " ".join(str(value[key]) for key in ("value", "unit") if key in value)
        raise _refuse(f"expected a number, got a mapping: write the number and its unit as one value, `{written}`")
    if isinstance(value, (dict, list, bool)) or value is None:
        raise _refuse(f"expected a number, got {describe(value)}")
    try:
        return parse_number(value)
    except ExpressionError as error:
        if units.split(value) is None:
            raise _refuse(error.message, error.offset) from None
    try:  # a number and its unit (pint, imported only now)
        return units.quantity(value)
    except ExpressionError as error:
        raise _refuse(error.message, error.offset) from None


def _bounded(strict: bool) -> Callable[[Any], Any]:
    def check(value: Any) -> Any:
        value = _number(value)
        if not isinstance(value, Hole) and (value < 0 or (strict and value == 0)):
            raise _refuse(f"must be {'positive' if strict else 'non-negative'}, got {value:g}")
        return value
    return check


def _count(value: Any) -> Any:
    value = _number(value)
    if isinstance(value, Hole):
        return value
    if value < 0 or value != int(value) or value > 1_000_000:
        raise _refuse(f"expected a whole number from 0 to 1000000, not {value:g}")
    return int(value)


def _text(what: str) -> Callable[[Any], Any]:
    def check(value: Any) -> Any:
        if not isinstance(value, (str, Hole)):
            raise _refuse(f"expected {what}, got {describe(value)}")
        return value
    return check


def _name(value: Any) -> Any:
    value = _text("a name")(value)
    problem = None if isinstance(value, Hole) else name_problem(value)
    if problem and len(value.split()) > 1:
        first, rest = value.split(None, 1)
        if name_problem(first) is None and units.split(f"1 {rest}"):
            problem = (f"'{value}' is not a name: a name takes no unit (units go on numbers, as in "
                       "`limit: 100 N` or `initial: {theta: 20 deg}`)")
    if problem:
        raise _refuse(problem)
    return value


def _model_name(value: Any) -> Any:
    value = _text("a name")(value)
    problem = None if isinstance(value, Hole) else model_name_problem(value)
    if problem:
        raise _refuse(problem)
    return value


def _description(value: Any) -> Any:
    return "" if value is None else _text("a string")(value)


def _choice(what: str, choices: tuple[str, ...]) -> Callable[[Any], Any]:
    def check(value: Any) -> Any:
        value = _text("a string")(value)
        if not isinstance(value, Hole) and value not in choices:
            raise _refuse(f"{what} must be {', '.join(choices[:-1])} or {choices[-1]}, got {value!r}"
                          + closest(value, choices))
        return value
    return check


def _case(value: Any) -> Any:
    if isinstance(value, Hole) or isinstance(value, str) and value in ("I", "II"):
        return value
    raise _refuse(f"expected 'I' or 'II', got {describe(value)}")


def _channel(value: Any) -> Any:
    """A coordinate's name or "matched" (which names are coordinates is the loader's to say)."""
    return _text("a coordinate's name or matched")(value)


def _velocity(value: Any) -> Any:
    """A coordinate's velocity name in `coordinates` (``x: dx``)."""
    if isinstance(value, dict):
        raise _refuse("expected the velocity's name, as in `coordinates: {x: dx, theta: dtheta}`, got a mapping "
                      "(the roles' form, before 0.3, is `unactuated: {name: x, velocity: dx}`)")
    return _name(value)


def _expression(value: Any) -> Any:
    """An expression's text (or a number), parsed later: anything but a collection, a boolean or null."""
    if isinstance(value, (dict, list, bool)) or value is None:
        raise _refuse(f"expected an expression, got {describe(value)}")
    return value


def _at_parent(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def at_parent(value: Any) -> Any:
        try:
            return check(value)
        except PydanticCustomError as error:
            assert error.context is not None  # _refuse always gives one
            raise _refuse(error.context["message"], error.context["offset"], at_parent=True) from None
    return at_parent


def _shape(check: Callable[[Any], str | None]) -> BeforeValidator:
    """Refuse a collection of the wrong shape with check's message, before its items are read."""
    def before(value: Any) -> Any:
        message = None if isinstance(value, Hole) else check(value)
        if message:
            raise _refuse(message)
        return value
    return BeforeValidator(before)


def _ordered(message: Callable[[float, float], str | None]) -> AfterValidator:
    def after(pair: Any) -> Any:
        if isinstance(pair, Hole) or any(isinstance(v, Hole) for v in pair):
            return pair
        problem = message(*pair)
        if problem:
            raise _refuse(problem)
        return pair
    return AfterValidator(after)


# A hole passes a collection or section untouched (its problem is reported already).
_HOLES = WrapValidator(lambda value, handler: value if isinstance(value, Hole) else handler(value))


def _section(annotation: Any, *checks: Any) -> Any:
    return Annotated[(annotation, *checks, _HOLES)]


def gains_or_auto(value: Any, handler: Callable[[Any], Any]) -> Any:
    """`design.gains`: ``auto`` is None (the synthesis proposes them, as when the key is absent);
    any other text is refused; a mapping is the gains' own section.

    Parameters
    ----------
    value : object
        What the file gives.
    handler : callable
        pydantic's validation of the gains' section.

    Returns
    -------
    object
        None for ``auto``, else the validated section.
    """
    if isinstance(value, str):
        if value.strip() == "auto":
            return None
        raise _refuse(f"expected a mapping of gains (kappa1: ..., eta4: ...) or auto, got {value!r}")
    return handler(value)


def _delay(value: Any) -> Any:
    value = _number(value)
    if isinstance(value, Hole):
        return value
    if value != int(value) or not 0 <= value <= MAX_DELAY:
        raise _refuse(f"expected a whole number of samples from 0 to {MAX_DELAY}, not {value:g}")
    return int(value)


def _counts(value: Any) -> Any:
    value = _number(value)
    if isinstance(value, Hole):
        return value
    if value != int(value) or not 1 <= value <= 2 ** 32:
        raise _refuse(f"expected a whole number of counts from 1 to {2 ** 32}, not {value:g}")
    return int(value)


def _pole(value: Any) -> Any:
    """A continuous-time pole: a number, or a complex one as text (``-20+10j``), left of the axis."""
    if isinstance(value, Hole):
        return value
    if isinstance(value, str) and "j" in value:
        try:
            pole = complex(value.replace(" ", ""))  # complex() parses a literal; it never evaluates
        except ValueError:
            raise _refuse(f"expected a number or a complex number such as -20+10j, got {value!r}") from None
    else:
        pole = complex(_number(value))
    if not (math.isfinite(pole.real) and math.isfinite(pole.imag)) or pole.real >= 0:
        raise _refuse(f"an observer's pole must have a negative real part, got {value}")
    return pole


Number = Annotated[float, PlainValidator(_number)]
Positive = Annotated[float, PlainValidator(_bounded(strict=True))]
NonNegative = Annotated[float, PlainValidator(_bounded(strict=False))]
Count = Annotated[int, PlainValidator(_count)]
Name = Annotated[str, PlainValidator(_name)]
ModelName = Annotated[str, PlainValidator(_model_name)]
Description = Annotated[str, PlainValidator(_description)]
Case = Annotated[str, PlainValidator(_case)]
Switching = Annotated[str, PlainValidator(_choice("switching", SWITCHING))]
Singular = Annotated[str, PlainValidator(_choice("singular", SINGULAR_LAWS))]
Channel = Annotated[str, PlainValidator(_channel)]
Velocity = Annotated[str, PlainValidator(_velocity)]
Expression = Annotated[Any, PlainValidator(_expression)]
Delay = Annotated[int, PlainValidator(_delay)]
Counts = Annotated[int, PlainValidator(_counts)]
Pole = Annotated[complex, PlainValidator(_pole)]
EstimatorKind = Annotated[str, PlainValidator(_choice("estimator kind", estimators.NAMES))]
# domain: [low, high] with low < high; each bound's problem is named by its index
Interval = _section(tuple[Number, Number], _shape(
    lambda v: f"expected [low, high], got {describe(v)}" if not isinstance(v, list)
    else f"expected [low, high], got {len(v)} items" if len(v) != 2 else None),
    _ordered(lambda low, high: None if low < high else
             f"the low bound must be below the high bound, got [{low:g}, {high:g}]"))
# scenarios.box: [low, high] with low <= high; a bound's problem is named by the coordinate
_BoxBound = Annotated[float, PlainValidator(_at_parent(_number))]
Box = _section(tuple[_BoxBound, _BoxBound],
               _shape(lambda v: None if isinstance(v, list) and len(v) == 2 else "expected [low, high]"),
               _ordered(lambda low, high: f"low {low:g} is above high {high:g}" if low > high else None))
