"""A logged run: a CSV of time, the physical input and the measured signals, read and checked.

    # comment lines and blank lines are skipped
    t [s], V [V], theta [rad], alpha [deg]
    0.000, 0.00, 0.0000, 180.00
    0.001, 0.25, 0.0000, 180.00

The header names the columns as the model file names its signals: the time (``t`` or ``time``),
the physical input (``input.physical``), and the coordinates and velocities (the measured ones:
those of the `sensors` section, or both positions without one, and a velocity column wherever the
rig measures one).  A unit in brackets or parentheses is optional; without one a column is in the
model's SI unit.  A unit is read with pint, checked against what the column is (a time, an
angle or a length for a coordinate, that per second for a velocity: a coordinate is an angle
where the dynamics take its sine or cosine, else it may be either) and converted: ``deg``,
``mm``, ``rpm`` and ``ms`` are fine.  ``count`` reads encoder counts with the quantization step of
the model's `sensors` section.  Other columns are ignored and listed.

Every problem is reported with its line and column (a missing column, a cell that is not a
number, NaN, a time that does not increase, a unit that does not fit), all of them at once, as a
`LogError`: exit status 2, like an invalid model file.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.core.errors import ModelError, Problem
from ibismc_sym.model.names import closest
from ibismc_sym.model.types import Model
from ibismc_sym.model.units import unit_registry

__all__ = ["LogError", "Run", "MAX_LOG_BYTES", "MAX_PROBLEMS", "TIME_NAMES", "coordinate_kinds", "measured_names",
           "read_run"]

MAX_LOG_BYTES = 512 << 20  # a 1 kHz log of an hour with ten columns is some 400 MB
MAX_PROBLEMS = 20  # reported one by one; past these a count
TIME_NAMES = ("t", "time")
_HEADER = re.compile(r"^\s*(?P<name>[^\[\(]*?)\s*(?:[\[\(]\s*(?P<unit>[^\]\)]*?)\s*[\]\)])?\s*$")


class LogError(ModelError):
    """A logged run that cannot be used: every problem, located by file, line and column (exit status 2).

    Parameters
    ----------
    problems : list of Problem
    """


@dataclass(frozen=True)
class Run:
    """One logged experiment, in the model's units.

    Parameters
    ----------
    path : str
        The file as named.
    t : numpy.ndarray
        Sample times, s, strictly increasing.
    u : numpy.ndarray
        The physical input at each sample (held until the next).
    signals : mapping of str to numpy.ndarray
        The measured coordinates and velocities, by the model's names.
    units : mapping of str to str
        Each used column's unit as the header gave it ("" where none).
    ignored : tuple of str
        Columns not used.
    """

    path: str
    t: np.ndarray
    u: np.ndarray
    signals: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    ignored: tuple[str, ...] = ()

    @property
    def duration(self) -> float:
        """The logged time span, s."""
        return float(self.t[-1] - self.t[0])


def coordinate_kinds(model: Model, accelerations: Sequence[sympy.Expr] = ()) -> dict[str, str | None]:
    """Each coordinate's kind: "angle" where the dynamics take a trigonometric function of it, else None
    (an angle or a length: the model file does not say).

    Parameters
    ----------
    model : Model
    accelerations : sequence of sympy.Expr, optional
        Further expressions to look in (the accelerations in the physical input).

    Returns
    -------
    dict of str to str or None
    """
    exprs = [model.M11, model.M12, model.M21, model.M22, *accelerations]
    trig = set()
    for e in exprs:
        for f in sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan):
            trig |= f.args[0].free_symbols
    return {c.name: ("angle" if model.symbol(c.name) in trig else None) for c in (model.unactuated, model.actuated)}


def measured_names(model: Model) -> tuple[str, ...]:
    """The signals a log must have: the `sensors` section's, or both positions.

    Parameters
    ----------
    model : Model

    Returns
    -------
    tuple of str
    """
    if model.sensors is not None:
        return tuple(s.name for s in model.sensors.signals)
    return (model.unactuated.name, model.actuated.name)


def _expected(model: Model, kinds: Mapping[str, str | None]) -> dict[str, tuple[str, str | None]]:
    """Column name -> (what it is, its kind): "time", "input", "position" or "velocity"."""
    out: dict[str, tuple[str, str | None]] = {model.physical_input: ("input", None)}
    for c in (model.unactuated, model.actuated):
        out[c.name] = ("position", kinds[c.name])
        out[c.velocity] = ("velocity", kinds[c.name])
    return out


def _unit_factor(unit: str, role: str, kind: str | None, name: str, step: float | None) -> tuple[float, str | None]:
    """The factor from the column's unit to the model's, or a message saying why it does not fit."""
    if unit in ("", "1", "-", "SI", "si"):
        return 1.0, None
    if unit.lower() in ("count", "counts", "cnt"):
        if role != "position" or not step:
            return 1.0, (f"'{unit}' needs the quantization step of {name} in the model's sensors section "
                         "(sensors.measured.<name>.counts_per_rev or per_count)")
        return step, None
    ureg = unit_registry()
    try:
        q = ureg.Quantity(1.0, unit)
    except Exception:  # noqa: BLE001 - pint raises several kinds for text it cannot read
        return 1.0, f"unknown unit '{unit}'"
    dim = q.dimensionality
    want = {"time": ["[time]"], "position": ["", "[length]"], "velocity": ["1 / [time]", "[length] / [time]"]}
    if role == "input":
        return float(q.to_base_units().magnitude), None
    options = want[role]
    if role in ("position", "velocity") and kind == "angle":
        options = options[:1]
    text = str(dim) if str(dim) != "dimensionless" else ""
    if text not in options:
        what = {"time": "a time (s, ms)", "position": "an angle (rad, deg) or a length (m, mm)",
                "velocity": "an angular velocity (rad/s, deg/s, rpm) or a velocity (m/s)"}[role]
        if kind == "angle":
            what = {"position": "an angle (rad, deg, turn)",
                    "velocity": "an angular velocity (rad/s, deg/s, rpm)"}[role]
        return 1.0, f"the unit '{unit}' is {str(dim).strip('[]') or 'dimensionless'}, but {name} is {what}"
    return float(q.to_base_units().magnitude), None


def _cells(line: str, delimiter: str) -> list[tuple[int, str]]:
    """The cells of one line with their 1-based columns (no quoting: a log is numbers)."""
    out, col = [], 1
    for cell in line.split(delimiter):
        out.append((col, cell))
        col += len(cell) + 1
    return out


def read_run(path: str | os.PathLike, model: Model, kinds: Mapping[str, str | None] | None = None) -> Run:
    """Read and check one logged run.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    model : Model
        The model whose names and units the columns must have.
    kinds : mapping, optional
        `coordinate_kinds` of the model (computed when not given).

    Returns
    -------
    Run

    Raises
    ------
    LogError
        Every problem, located (exit status 2).
    """
    shown = os.fspath(path)
    problems: list[Problem] = []

    def add(line: int, column: int, where: str, message: str) -> None:
        problems.append(Problem(shown, line, column, where, message))

    try:
        size = os.path.getsize(path)
        if size > MAX_LOG_BYTES:
            raise LogError([Problem(shown, 1, 1, "file", f"the log is larger than {MAX_LOG_BYTES >> 20} MiB")])
        with open(path, encoding="utf-8", errors="strict", newline="") as f:
            text = f.read()
    except UnicodeDecodeError as err:
        raise LogError([Problem(shown, 1, 1, "file", f"not UTF-8 text ({err.reason} at byte {err.start})")]) from None
    except OSError as err:
        raise LogError([Problem(shown, 1, 1, "file", f"cannot read the log: {err.strerror or err}")]) from None
    lines = text.splitlines()
    rows = [(i + 1, line) for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise LogError([Problem(shown, 1, 1, "file", "no header and no data (a CSV with a header row is expected)")])
    header_line, header = rows[0]
    delimiter = max((",", ";", "\t"), key=header.count)
    kinds = dict(coordinate_kinds(model) if kinds is None else kinds)
    expected = _expected(model, kinds)
    steps = {s.name: s.resolution for s in (model.sensors.signals if model.sensors is not None else ())}
    columns: dict[str, tuple[int, int, float, str]] = {}  # name -> (index, header column, factor, unit)
    shown_names = {"time": "time"}
    ignored = []
    for index, (col, cell) in enumerate(_cells(header, delimiter)):
        match = _HEADER.match(cell.strip().strip('"').strip("'"))
        name, unit = (match.group("name"), match.group("unit") or "") if match else (cell.strip(), "")
        if name.lower() in TIME_NAMES and "time" not in columns:
            role, kind, key = "time", None, "time"
            shown_names["time"] = name
        elif name in expected:
            (role, kind), key = expected[name], name
        else:
            ignored.append(name)
            continue
        if key in columns:
            add(header_line, col, "header", f"column '{name}' appears twice")
            continue
        factor, message = _unit_factor(unit, role, kind, name, steps.get(name))
        if message:
            add(header_line, col, f"column {name}", message)
        columns[key] = (index, col, factor, unit)
    required = ["time", model.physical_input, *measured_names(model)]
    missing = [n for n in required if n not in columns]
    for name in missing:
        if name not in columns:
            label = "the time ('t' or 'time')" if name == "time" else f"'{name}'"
            role = {"time": "", model.physical_input: " (the physical input)"}.get(name, " (a measured signal)")
            hint = closest(name, ignored) if name != "time" else closest("time", ignored)
            add(header_line, 1, "header", f"missing column {label}{role}{hint}; the header has: "
                + ", ".join(c.strip() for _, c in _cells(header, delimiter)))
    if missing:
        raise LogError(problems)
    used = {k: v for k, v in columns.items() if k == "time" or k == model.physical_input
            or k in measured_names(model) or model.sensors is None}
    for k in columns:
        if k not in used:
            ignored.append(k)
    data = {k: np.empty(len(rows) - 1) for k in used}
    width = len(_cells(header, delimiter))
    for r, (line_no, line) in enumerate(rows[1:]):
        cells = _cells(line, delimiter)
        if len(cells) != width:
            add(line_no, 1, "row", f"{len(cells)} cells where the header has {width}")
            for k in data:
                data[k][r] = math.nan
            continue
        for key, (index, _, factor, _) in used.items():
            col, cell = cells[index]
            try:
                value = float(cell)
            except ValueError:
                add(line_no, col, f"column {shown_names.get(key, key)}", f"'{cell.strip()}' is not a number")
                value = math.nan
            else:
                if not math.isfinite(value):
                    add(line_no, col, f"column {shown_names.get(key, key)}",
                        f"{cell.strip()}: every sample must be a finite number "
                        "(a gap in the log? cut the run there, or fill it)")
            data[key][r] = value * factor
    if len(rows) < 3:
        add(header_line, 1, "file", f"{len(rows) - 1} data rows: a run needs at least 2")
    t = data["time"]
    dt = np.diff(t)
    for k in np.nonzero(~(dt > 0) & np.isfinite(dt))[0][:MAX_PROBLEMS]:
        line_no = rows[k + 2][0]
        add(line_no, used["time"][1], f"column {shown_names['time']}",
            f"{t[k + 1] / used['time'][2]:g} does not come after the previous sample's {t[k] / used['time'][2]:g}: "
            "time must increase strictly from row to row")
    if problems:
        problems.sort(key=lambda p: (p.line, p.column))
        shown_problems = problems[:MAX_PROBLEMS]
        if len(problems) > MAX_PROBLEMS:
            last = problems[MAX_PROBLEMS - 1]
            shown_problems.append(Problem(shown, last.line, 1, "file", f"and {len(problems) - MAX_PROBLEMS} "
                                          "more problems"))
        raise LogError(shown_problems)
    signals = {k: v for k, v in data.items() if k not in ("time", model.physical_input)}
    return Run(path=shown, t=t, u=data[model.physical_input], signals=signals,
               units={k: v[3] for k, v in used.items()}, ignored=tuple(ignored))
