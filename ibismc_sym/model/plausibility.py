"""The loader's checks that the file's numbers mean what they say: units that fit, angles in radians,
a start inside the domain.  Each problem is told at the value, with what to write instead.

- A number written with a unit (`ibismc_sym.model.units`) must have the dimension of what it
  sets: an angle's value an angle (``20 deg``), its velocity an angle per time (``1.2 rad/s``,
  ``3000 rpm``), a time a time (``1 ms``), a rate a frequency (``100 Hz``); a coordinate that is
  not an angle takes the dimension of its first value with a unit, and its others must agree.
- A bare number beyond 2 pi on an angle (`ibismc_sym.model.angles`: a coordinate the dynamics
  read through sin, cos or tan), in the start, the domain or the box of starts, is almost always
  degrees: it is refused with the hint to write ``20 deg`` (or ``20 rad``, where radians are meant).
- The start (`simulation.initial`, 0 where not given) must lie inside the domain.

What the file says of units is kept for the reports (`Draft.units`: name -> SI unit).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Iterator

from ibismc_sym.model.angles import angle_coordinates
from ibismc_sym.model.draft import Draft, Reading, valid
from ibismc_sym.model.tree import Node
from ibismc_sym.model.units import ANGLE, Dimension, Quantity, dimension_text, si_text

__all__ = ["STEPS"]

_TIME: Dimension = (("second", 1),)
_RATE: Dimension = (("second", -1),)


def _per_second(dimension: Dimension, power: int) -> Dimension:
    """A dimension divided by seconds**power."""
    exponents = dict(dimension)
    exponents["second"] = exponents.get("second", 0) - power
    return tuple(sorted((n, e) for n, e in exponents.items() if e != 0))


def _values(rd: Reading, draft: Draft) -> Iterator[tuple[tuple[Any, ...], Any, str | None, int]]:
    """Every number of the file whose dimension is known: (its key path, its value, the coordinate it
    is a position of, or a derivative of, or None, and that order: 0 position, 1 velocity, 2 acceleration;
    -1 a time, -2 a rate)."""
    velocity_of = {v: c for c, v in (draft.coordinates["unactuated"], draft.coordinates["actuated"]) if c and v}
    def state(name: str) -> tuple[str | None, int]:
        return (name, 0) if name in draft.coordinate_names else (velocity_of.get(name), 1)
    doc = rd.doc
    simulation = doc.simulation if valid(doc.simulation) else None
    for name, value in (simulation.initial.items() if simulation is not None and valid(simulation.initial) else ()):
        yield ("simulation", "initial", name), value, *state(name)
    for name, pair in (doc.domain.items() if valid(doc.domain) else ()):
        for index, value in enumerate(pair if valid(pair) else ()):
            yield ("domain", name, index), value, *state(name)
    for key in ("duration", "controller_period"):
        if simulation is not None and key in simulation.model_fields_set:
            yield ("simulation", key), getattr(simulation, key), None, -1
    scenarios = doc.scenarios if valid(doc.scenarios) and doc.scenarios is not None else None
    if scenarios is None:
        return
    for key in ("box", "bands", "noise"):
        for name, entry in (getattr(scenarios, key) or {}).items() if valid(getattr(scenarios, key)) else ():
            if isinstance(entry, tuple):
                for index, value in enumerate(entry):
                    yield ("scenarios", key, name, index), value, *state(name)
            else:
                yield ("scenarios", key, name), entry, *state(name)
    for key in ("duration", "velocity_tau"):
        if key in scenarios.model_fields_set:
            yield ("scenarios", key), getattr(scenarios, key), None, -1
    for index, rate in enumerate(scenarios.rates if valid(scenarios.rates) and scenarios.rates else ()):
        yield ("scenarios", "rates", index), rate, None, -2
    for index, entry in enumerate(scenarios.disturbances if valid(scenarios.disturbances)
                                  and scenarios.disturbances else ()):
        if valid(entry):
            yield ("scenarios", "disturbances", index, "at"), entry.at, None, -1
            if valid(entry.channel) and entry.channel in draft.coordinate_names:
                yield ("scenarios", "disturbances", index, "value"), entry.value, entry.channel, 2


def _where(loc: tuple[Any, ...]) -> str:
    return ".".join(str(step) for step in loc if not isinstance(step, int))


def _check_units(rd: Reading, draft: Draft) -> None:
    """Every number with a unit has the dimension of what it sets; the coordinates' units are kept."""
    draft.angles = angle_coordinates(draft.dynamics.values(), draft.named(draft.coordinate_names))
    values = list(_values(rd, draft))
    base: dict[str, Dimension] = {name: ANGLE for name in draft.angles}
    for _, value, name, order in values:  # a coordinate that is not an angle: its first value with a unit
        if isinstance(value, Quantity) and name is not None and name not in base and order >= 0:
            base[name] = _per_second(value.dimension, -order)
    for loc, value, name, order in values:
        if not isinstance(value, Quantity):
            continue
        if order == -1:
            wanted, what = _TIME, "a time"
        elif order == -2:
            wanted, what = _RATE, "a rate (write e.g. 100 Hz)"
        elif name is not None and name in base:
            wanted = _per_second(base[name], order)
            what = (("an angle", "an angular velocity", "an angular acceleration")[order] if name in draft.angles
                    else f"in {si_text(wanted)}, as {name}'s other values")
        else:
            continue
        if value.dimension != wanted:
            rd.add(rd.node(*loc), _where(loc), f"{value.written} is {dimension_text(value.dimension)}, but this "
                   f"value is {what}" + (f" ({name} enters the dynamics through sin, cos or tan)"
                                          if name in draft.angles else ""))
    for name, dimension in base.items():
        velocity = dict((draft.coordinates["unactuated"], draft.coordinates["actuated"])).get(name)
        draft.units[name] = si_text(dimension)
        if velocity:
            draft.units[velocity] = si_text(_per_second(dimension, 1))
    for name, value in (rd.doc.parameters.items() if valid(rd.doc.parameters) else ()):
        if isinstance(value, Quantity) and isinstance(name, str):
            draft.units[name] = value.unit
    limit = rd.doc.input.limit if valid(rd.doc.input) else None
    if isinstance(limit, Quantity) and draft.inputs["physical"]:
        draft.units[draft.inputs["physical"]] = limit.unit


def _written(node: Node, value: float) -> str:
    return str(node.value).strip() if node.kind == "scalar" and not isinstance(node.value, bool) else f"{value:g}"


def _check_bare_angles(rd: Reading, draft: Draft) -> None:
    """A bare number beyond 2 pi on an angle, in the start, the domain or the box: degrees, almost always."""
    for loc, value, name, order in _values(rd, draft):
        if order != 0 or name not in draft.angles or isinstance(value, Quantity) or not isinstance(value, float) \
                or abs(value) <= 2 * math.pi or loc[:2] == ("scenarios", "bands"):
            continue
        node = rd.node(*loc)
        text = _written(node, value)
        rd.add(node, _where(loc), f"{text} on the angle {name} is {abs(value) / (2 * math.pi):.3g} turns "
               f"({name} enters the dynamics through sin, cos or tan): for degrees write `{text} deg`; "
               f"where radians are meant, write `{text} rad`")


def _check_start_in_domain(rd: Reading, draft: Draft) -> None:
    """The start lies inside the domain (the simulation would stop at once with left_domain)."""
    told = {p.where for p in rd.problems.items}
    for name, (low, high) in draft.domain.items():
        value = draft.initial.get(name)
        if f"simulation.initial.{name}" in told:  # a bare angle's degrees, said already
            continue
        if not all(isinstance(v, float) for v in (value, low, high)) or low <= value <= high:  # type: ignore[operator]
            continue
        given = valid(rd.doc.simulation) and valid(rd.doc.simulation.initial) and name in rd.doc.simulation.initial
        at, where = ((rd.node("simulation", "initial", name), f"simulation.initial.{name}") if given
                     else (rd.node("domain", name), f"domain.{name}"))
        start = f"{value:g}" if given else f"{value:g} (simulation.initial does not give it)"
        rd.add(at, where, f"the start {name} = {start} is outside the domain {name} in [{low:g}, {high:g}]")


STEPS: tuple[Callable[[Reading, Draft], None], ...] = (_check_units, _check_bare_angles, _check_start_in_domain)
