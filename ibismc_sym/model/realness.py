"""Is an expression real on the model's domain?  The check behind a located refusal at load.

sqrt, log, asin, acos, acosh, atanh and powers with an exponent that is not an integer are
real only where their argument stays in range (sqrt: >= 0, log: > 0, ...).  sympy cannot
decide the sign of such an argument on a box, so a model with sqrt(theta) on theta in
[-1.2, 1.2] used to spend the whole time budget in the symbolic stages before it failed.

The check here refuses a call only where it shows a point of the domain at which the
argument is out of range: the argument, with the parameter values substituted, is sampled
densely over the box (one variable: a fine grid and the edges of the bad set by bisection;
several: a seeded random sample and a grid of probe values), and the worst points are
confirmed by evaluating the argument exactly, at a rational point, with 30 digits.  A float
rounding (1 - sin(x)**2 < 0 by 1e-17) is therefore never a reason to refuse.  Where sympy
proves the argument in range for every real value (dx**2 + 1 > 0) nothing is sampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
import sympy

from ibismc_sym.model.expressions import DomainCall

__all__ = ["ACTUATED_SEARCH_BOUND", "Range", "not_real_message"]

# The interval of an actuated coordinate the domain does not bound is searched within this
# bound (ibismc_sym.synthesis.regular_form.SEARCH_BOUND, which imports the model and so cannot be
# imported here); the controller is never valid beyond it.
ACTUATED_SEARCH_BOUND = 2 * math.pi

GRID_POINTS = 4001  # of a bounded interval of one variable
RANDOM_POINTS = 20000  # of a box of several variables
CANDIDATES = 8  # worst sampled points confirmed exactly
DIGITS = 30  # of the exact confirmation
CONFIRM = sympy.Float("1e-20")  # out of range by more than this at DIGITS digits
BISECTIONS = 60
ASSUMPTION_OPS = 100  # sympy's sign reasoning is tried on arguments at most this large
# Probe values of a variable the domain does not bound: a physical state is anywhere, so these
# span many magnitudes.
UNBOUNDED_PROBES = (0.0, 1e-3, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 100.0, 1e3, 1e6)


@dataclass(frozen=True)
class Range:
    """Where one variable ranges for the check, and how the message names that range.

    Parameters
    ----------
    low, high : float
        The bounds; -inf and inf where nothing bounds the variable.
    context : str
        What the range is, for the message: ``"the domain"``, ``"the run"`` (the message says
        "inside the domain theta in [-1.2, 1.2]"), a phrase with ``{}`` where the intervals go, or
        ``""`` for an unbounded variable.
    """

    low: float
    high: float
    context: str

    @property
    def bounded(self) -> bool:
        """Both bounds are finite."""
        return math.isfinite(self.low) and math.isfinite(self.high)


@dataclass(frozen=True)
class _Rule:
    """The real range of one function's argument a."""

    bad: Callable[[np.ndarray], np.ndarray]  # a out of range, on a float sample
    excess: Callable[[np.ndarray], np.ndarray]  # how far out, to order the candidates
    confirm: Callable[[sympy.Expr], bool]  # a out of range, exactly (a number to DIGITS digits)
    relation: str  # the bad set, "{a} < 0"
    needs: str  # the real domain, "an argument >= 0"
    strict: bool  # the bad set is open at its edges (the edge value itself is allowed)
    proof: Callable[[sympy.Expr], bool | None]  # sympy's assumptions show a is always in range


def _at_least(limit: int, closed: bool) -> _Rule:
    """The rule of a function real for a >= limit (closed) or a > limit (open)."""
    if closed:
        return _Rule(bad=lambda v: v < limit, excess=lambda v: limit - v,
                     confirm=lambda v: bool(v < limit - CONFIRM),
                     relation=f"{{a}} < {limit}", needs=f"an argument >= {limit}", strict=True,
                     proof=lambda a: (a - limit).is_nonnegative)
    # open: the edge itself is out (log(0)); an exact zero at a rational point is exactly 0
    return _Rule(bad=lambda v: v <= limit, excess=lambda v: limit - v,
                 confirm=lambda v: bool((v - limit).is_zero or v < limit - CONFIRM),
                 relation=f"{{a}} <= {limit}", needs=f"an argument > {limit}", strict=False,
                 proof=lambda a: (a - limit).is_positive)


def _within_one(closed: bool) -> _Rule:
    """The rule of a function real for |a| <= 1 (closed) or |a| < 1 (open)."""
    if closed:
        return _Rule(bad=lambda v: np.abs(v) > 1, excess=lambda v: np.abs(v) - 1,
                     confirm=lambda v: bool(abs(v) > 1 + CONFIRM),
                     relation="|{a}| > 1", needs="an argument in [-1, 1]", strict=True, proof=lambda a: None)
    return _Rule(bad=lambda v: np.abs(v) >= 1, excess=lambda v: np.abs(v) - 1,
                 confirm=lambda v: bool((abs(v) - 1).is_zero or abs(v) > 1 + CONFIRM),
                 relation="|{a}| >= 1", needs="an argument in (-1, 1)", strict=False, proof=lambda a: None)


RULES: Mapping[str, _Rule] = {
    "sqrt": _at_least(0, closed=True), "**": _at_least(0, closed=True), "log": _at_least(0, closed=False),
    "acosh": _at_least(1, closed=True), "asin": _within_one(True), "acos": _within_one(True),
    "atanh": _within_one(False),
}
# Why a power is in the list: sympy and C's pow() give a complex value or NaN for a negative base,
# also for an odd root such as x**(1/3).
POWER_NOTE = "; a power with an exponent that is not an integer is real only for a base >= 0"


def _number(value: float) -> str:
    """A bound or a point as the message shows it (6 significant digits, no '-0')."""
    text = f"{value:.6g}"
    return "0" if text == "-0" else text


def _exact(value: float) -> sympy.Rational:
    """A sampled float as the decimal it prints as: a bound read from the file as 1.2 is 6/5 again,
    so that log(1.2 - theta) at theta = 1.2 is log(0), and not log(4.4e-17)."""
    return sympy.Rational(repr(float(value)))


def _evaluate(argument: sympy.Expr, point: Mapping[sympy.Symbol, float]) -> sympy.Expr | None:
    """The argument at a point, exactly there, to DIGITS digits; None where it is not a real number."""
    try:
        value = argument.xreplace({s: _exact(v) for s, v in point.items()}).evalf(DIGITS)
    except (ValueError, TypeError, ZeroDivisionError, OverflowError):
        return None
    return value if value.is_real and value.is_finite else None


def _numeric(argument: sympy.Expr, symbols: list[sympy.Symbol]) -> Callable[..., np.ndarray]:
    return sympy.lambdify(symbols, argument, modules="numpy")


def _values(f: Callable[..., np.ndarray], columns: list[np.ndarray], n: int) -> np.ndarray:
    """The argument on a sample, complex or failed values as nan (an inner call out of range)."""
    with np.errstate(all="ignore"):
        try:
            raw = np.asarray(f(*columns)) * np.ones(n)
        except (ValueError, TypeError, ZeroDivisionError, OverflowError):
            return np.full(n, np.nan)
    if np.iscomplexobj(raw):
        raw = np.where(np.abs(raw.imag) > 0, np.nan, raw.real)
    return raw.astype(float)


def _probes(r: Range) -> np.ndarray:
    """Probe values of one variable: its bounds, 0, and a spread of magnitudes inside its range."""
    if r.bounded:
        inside = np.linspace(r.low, r.high, 9)
        return np.unique(np.concatenate([inside, [0.0] if r.low < 0 < r.high else []]))
    magnitudes = np.array(UNBOUNDED_PROBES)
    both = np.concatenate([-magnitudes, magnitudes])
    return np.unique(np.clip(both, r.low, r.high))


def _line(r: Range) -> np.ndarray:
    """A fine grid of one variable's range (many magnitudes on an unbounded side)."""
    low = r.low if math.isfinite(r.low) else -10.0
    high = r.high if math.isfinite(r.high) else 10.0
    parts = [np.linspace(low, high, GRID_POINTS), _probes(r)]
    if not math.isfinite(r.low):
        parts.append(-np.logspace(1, 6, 201))
    if not math.isfinite(r.high):
        parts.append(np.logspace(1, 6, 201))
    return np.unique(np.concatenate(parts))


def _box_sample(ranges: list[Range], n: int, seed: int = 0) -> list[np.ndarray]:
    """A seeded sample of a box: half uniform in each range, half the range's probe values, and
    the grid of every combination of probe values where it is small enough."""
    rng = np.random.default_rng(seed)
    probes = [_probes(r) for r in ranges]
    columns = []
    for r, p in zip(ranges, probes):
        low = r.low if math.isfinite(r.low) else -10.0
        high = r.high if math.isfinite(r.high) else 10.0
        uniform = rng.uniform(low, high, size=n)
        picked = rng.choice(p, size=n)
        columns.append(np.where(rng.random(n) < 0.5, uniform, picked))
    if math.prod(len(p) for p in probes) <= n:
        grid = np.meshgrid(*probes, indexing="ij")
        columns = [np.concatenate([c, g.ravel()]) for c, g in zip(columns, grid)]
    return columns


def _witness(argument: sympy.Expr, rule: _Rule, symbols: list[sympy.Symbol],
             columns: list[np.ndarray]) -> dict[sympy.Symbol, float] | None:
    """A sampled point where the argument is out of range, confirmed exactly; None if none is."""
    n = len(columns[0])
    values = _values(_numeric(argument, symbols), columns, n)
    with np.errstate(invalid="ignore"):
        bad = np.flatnonzero(np.isfinite(values) & rule.bad(values))
    if bad.size == 0:
        return None
    worst = bad[np.argsort(-rule.excess(values[bad]), kind="stable")]
    # the points nearest the origin read best in a message; the worst ones are rarely a float
    # artefact (the exact evaluation drops those)
    size = np.max(np.abs(np.array(columns)[:, bad]), axis=0)
    nearest = bad[np.argsort(size, kind="stable")]
    for index in dict.fromkeys([*nearest[:CANDIDATES], *worst[:CANDIDATES]]):
        point = {s: float(c[index]) for s, c in zip(symbols, columns)}
        value = _evaluate(argument, point)
        if value is not None and rule.confirm(value):
            return point
    return None


def _bad_intervals(argument: sympy.Expr, rule: _Rule, symbol: sympy.Symbol, r: Range) -> list[tuple[float, float]]:
    """The maximal runs of the grid of one variable where the argument is out of range, their
    edges refined by bisection (an edge at a bound of the range stays there)."""
    grid = _line(r)
    f = _numeric(argument, [symbol])
    values = _values(f, [grid], grid.size)
    with np.errstate(invalid="ignore"):
        bad = np.isfinite(values) & rule.bad(values)

    def is_bad(x: float) -> bool:
        v = _values(f, [np.array([x])], 1)[0]
        return bool(math.isfinite(v) and rule.bad(np.array([v]))[0])

    def edge(good: float, out: float) -> float:
        for _ in range(BISECTIONS):
            mid = 0.5 * (good + out)
            if is_bad(mid):
                out = mid
            else:
                good = mid
        return 0.5 * (good + out)

    runs = []
    index = 0
    while index < grid.size:
        if not bad[index]:
            index += 1
            continue
        start = index
        while index + 1 < grid.size and bad[index + 1]:
            index += 1
        low = grid[start] if start == 0 else edge(grid[start - 1], grid[start])
        high = grid[index] if index == grid.size - 1 else edge(grid[index + 1], grid[index])
        runs.append((low, high))
        index += 1
    return runs


def _snap(value: float, scale: float) -> float:
    """An edge found by bisection, with the rounding noise of a zero removed."""
    return 0.0 if abs(value) <= 1e-9 * max(1.0, scale) else value


def _describe_runs(runs: list[tuple[float, float]], name: str, r: Range, strict: bool) -> str:
    """The bad set of one variable, e.g. "theta < 0" or "-1 < x < 1 or x > 3"."""
    lt, gt = ("<", ">") if strict else ("<=", ">=")
    scale = max(abs(v) for run in runs for v in run)
    parts = []
    for low, high in runs:
        low, high = _snap(low, scale), _snap(high, scale)
        at_low = low <= r.low or (not math.isfinite(r.low) and low <= -1e6)
        at_high = high >= r.high or (not math.isfinite(r.high) and high >= 1e6)
        if at_low and at_high:
            return f"every {name}"
        if abs(high - low) <= 1e-9 * max(1.0, scale):  # one point, e.g. log(t) at t = 0
            parts.append(f"{name} = {_number(low)}")
        elif at_low:
            parts.append(f"{name} {lt} {_number(high)}")
        elif at_high:
            parts.append(f"{name} {gt} {_number(low)}")
        else:
            parts.append(f"{_number(low)} {lt} {name} {lt} {_number(high)}")
    return " or ".join(parts)


def _ranges_text(symbols: list[sympy.Symbol], ranges: Mapping[sympy.Symbol, Range]) -> tuple[str, str]:
    """Where the variables range, as the message says it: ("inside the domain theta in
    [-1.2, 1.2]", "dx is not bounded by the domain"), either part empty."""
    groups: dict[str, list[str]] = {}
    free = []
    for s in symbols:
        r = ranges[s]
        if r.context:
            groups.setdefault(r.context, []).append(f"{s.name} in [{_number(r.low)}, {_number(r.high)}]")
        else:
            free.append(s.name)
    inside = "; ".join(context.format(", ".join(items)) if "{}" in context else f"inside {context} {', '.join(items)}"
                       for context, items in groups.items())
    unbounded = f"{', '.join(free)} {'is' if len(free) == 1 else 'are'} not bounded by the domain" if free else ""
    return inside, unbounded


def _located_text(symbols: list[sympy.Symbol], ranges: Mapping[sympy.Symbol, Range]) -> str:
    """", inside the domain theta in [-1.2, 1.2] (dx is not bounded by the domain)", for the end of
    a message."""
    inside, unbounded = _ranges_text(symbols, ranges)
    return (f", {inside}" if inside else "") + (f" ({unbounded})" if unbounded else "")


def _applies(call: DomainCall, values: Mapping[sympy.Symbol, sympy.Expr]) -> bool:
    """A power is checked only where its exponent is not an integer with the parameter values."""
    if call.function != "**" or call.exponent is None:
        return True
    exponent = call.exponent.xreplace(values)
    return not (exponent.is_number and exponent.is_integer)


def not_real_message(call: DomainCall, values: Mapping[sympy.Symbol, sympy.Expr],
                     ranges: Mapping[sympy.Symbol, Range]) -> str | None:
    """Why a call is not real somewhere on the domain, or None where no such point is found.

    Parameters
    ----------
    call : DomainCall
        A call of sqrt, log, asin, acos, acosh or atanh, or a power with an exponent that is not
        an integer, from `ibismc_sym.model.expressions.parse_with_calls`.
    values : Mapping of sympy.Symbol to sympy.Expr
        The parameters' values (exact numbers), substituted before anything is evaluated.
    ranges : Mapping of sympy.Symbol to Range
        Where each variable ranges (the state on the domain, t on the run).  A call whose
        argument has any other free symbol is not judged (None).

    Returns
    -------
    str or None
        One sentence, e.g. ``"sqrt(theta) is not real for theta < 0, inside the domain theta in
        [-1.2, 1.2]"``, naming the function, its argument and where it leaves the function's real
        domain; None where the argument is in range at every point checked, or where the call
        cannot be judged.
    """
    if not _applies(call, values):
        return None
    rule = RULES[call.function]
    argument = sympy.sympify(call.argument).xreplace(values)
    symbols = sorted(argument.free_symbols, key=lambda s: s.name)
    if any(s not in ranges for s in symbols):
        return None
    text, arg_text = call.text, call.argument_text
    relation = rule.relation.format(a=arg_text)
    note = POWER_NOTE if call.function == "**" else ""
    if not symbols:
        value = _evaluate(argument, {})
        if value is None or not rule.confirm(value):
            return None  # in range; or an inner call is out of range, and that call is reported
        what = "its base" if call.function == "**" else "its argument"
        shown = _number(float(value))
        named = "" if shown == arg_text.replace(" ", "") else f" {arg_text}"
        params = " with the parameters' values" if sympy.sympify(call.argument).free_symbols else ""
        needs = ("a power with an exponent that is not an integer needs a base >= 0" if call.function == "**"
                 else f"{call.function} needs {rule.needs}")
        return f"{text} is not real: {what}{named} is {shown}{params} ({needs})"
    if argument.count_ops() <= ASSUMPTION_OPS and rule.proof(argument):
        return None
    if len(symbols) == 1:
        columns = [_line(ranges[symbols[0]])]
    else:
        columns = _box_sample([ranges[s] for s in symbols], RANDOM_POINTS)
    point = _witness(argument, rule, symbols, columns)
    if point is None:
        return None
    located = _located_text(symbols, ranges)
    if len(symbols) == 1:
        s = symbols[0]
        runs = _bad_intervals(argument, rule, s, ranges[s])
        if runs:
            where = _describe_runs(runs, s.name, ranges[s], rule.strict)
            if arg_text.strip() == s.name:
                return f"{text} is not real for {where}{located}{note}"
            return f"{text} is not real where {relation}: for {where}{located}{note}"
    at = ", ".join(f"{s.name} = {_number(v)}" for s, v in point.items())
    return f"{text} is not real where {relation}, e.g. at {at}{located}{note}"
