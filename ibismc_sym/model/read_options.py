"""The design's part of a model file: the domain, the design section, the reference and the
simulation (`DESIGN_STEPS`), and the scenarios a controller is judged on (`SCENARIO_STEPS`).
"""

from __future__ import annotations

from typing import Callable

import sympy

from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.draft import Draft, Reading, named_reference, valid
from ibismc_sym.model.names import closest
from ibismc_sym.model.schema import CASE_REQUIRED_GAINS, SimulationSection
from ibismc_sym.model.types import LQRSettings, SwingUpSettings

__all__ = ["DESIGN_STEPS", "SCENARIO_STEPS"]


def _read_domain(rd: Reading, draft: Draft) -> None:
    """The optional `domain`: coordinate or velocity -> [low, high] (low < high: the schema)."""
    entries = rd.named_entries(rd.doc.domain, ("domain",), draft.state_names, "coordinate or velocity")
    draft.domain = {key: pair for key, pair in entries.items() if valid(pair)}


def _case_of_reference(rd: Reading, draft: Draft) -> str | None:
    """The case a file without `design.case` means: II (regulate p1, balance p2) unless its reference
    names the coordinate in the p2 role; None where the roles are not known (a problem told already)."""
    p1, p2 = draft.coordinates["unactuated"][0], draft.coordinates["actuated"][0]
    if p1 is None or p2 is None:
        return None
    return "I" if named_reference(rd) == p2 else "II"


def _read_design(rd: Reading, draft: Draft) -> None:
    """`design`: the case, the gains the case requires (absent or `auto`: proposed by the synthesis),
    the LQR weights, the switching function and its boundary layer."""
    section = rd.doc.design
    if not valid(section):
        return
    draft.case = section.case if valid(section.case) else None
    if "case" not in section.model_fields_set:
        draft.case = _case_of_reference(rd, draft)
    gains = section.gains
    draft.gains_auto = gains is None
    if gains is None and draft.case == "I":
        at = rd.node("design", "gains") if "gains" in section.model_fields_set else rd.node("design")
        rd.add(at, "design.gains", "case I needs its gains: the tool proposes gains for case II only "
                                   "(give kappa3, kappa4, kappa5 and the etas)")
    if gains is not None and valid(gains):
        for gain in CASE_REQUIRED_GAINS.get(draft.case, ()) if draft.case else ():
            if gain not in gains.model_fields_set:
                rd.add(rd.node("design", "gains"), "design.gains", f"missing required key '{gain}'")
        draft.gains = {g: getattr(gains, g) if valid(getattr(gains, g)) else 0.0 for g in GAIN_NAMES}
    if valid(section.switching):  # whether boundary_layer belongs depends on the switching
        draft.switching = section.switching
        given = "boundary_layer" in section.model_fields_set
        if draft.switching in ("sat", "tanh") and not given:
            rd.add(rd.node("design"), "design",
                   f"missing required key 'boundary_layer' (needed with switching {draft.switching})")
        elif draft.switching in ("sat", "tanh"):
            draft.boundary_layer = section.boundary_layer if valid(section.boundary_layer) else None
        elif given:
            rd.add(rd.node("design", "boundary_layer"), "design.boundary_layer",
                   "boundary_layer is only used with switching sat or tanh")
    if valid(section.singular):
        draft.singular = section.singular
    lqr = section.lqr
    if valid(lqr):
        weights = rd.named_entries(lqr.Q, ("design", "lqr", "Q"), draft.state_names, "coordinate or velocity")
        draft.lqr = LQRSettings(Q={k: float(v) for k, v in weights.items() if valid(v)},
                                R=lqr.R if valid(lqr.R) else None,
                                integral_time=lqr.integral_time if valid(lqr.integral_time) else None)
    _read_swing_up(rd, draft)


def _read_swing_up(rd: Reading, draft: Draft) -> None:
    """The optional `design.swing_up`: its law is built from the energies, so the plant must be given
    in the `mechanics` form (an equations-form file is told what to add)."""
    section = rd.doc.design.swing_up
    if section is None or not valid(section):
        return
    if "mechanics" not in rd.doc.model_fields_set:
        rd.add(rd.node("design", "swing_up", "[key]"), "design.swing_up",
               "the swing-up is built from the plant's energies, and this file gives its equations "
               "(`dynamics`): give the plant as `mechanics` instead (its kinetic and potential energy, "
               "and the input's generalized force; docs/model-file.md), or remove `design.swing_up`")
        return

    def value(key: str) -> float | None:
        v = getattr(section, key)
        return float(v) if v is not None and valid(v) else None

    draft.swing_up = SwingUpSettings(gain=value("gain"), energy=value("energy"), limit=value("limit"),
                                     centering=value("centering"), pump=value("pump"), adapt=value("adapt"),
                                     band=value("band"), coast=value("coast"))


def _read_reference(rd: Reading, draft: Draft) -> None:
    """The optional `reference`: {coordinate: expression of t and parameters}, default 0.

    Case II tracks the unactuated coordinate, case I the actuated one.
    """
    p1, p2 = draft.coordinates["unactuated"][0], draft.coordinates["actuated"][0]
    case = draft.case
    draft.reference_coordinate = (p1 if case == "II" else p2) if case else None
    section = rd.doc.reference
    if "reference" not in rd.doc.model_fields_set or not valid(section):
        return
    (key, value), = section.items()
    where = f"reference.{key}"
    coordinates = draft.coordinate_names
    if coordinates and key not in coordinates:
        rd.add(rd.node("reference", key, "[key]"), where, f"'{key}' is not a coordinate" + closest(key, coordinates))
    elif case and draft.reference_coordinate is not None and key != draft.reference_coordinate \
            and draft.roles_by_file:  # the coordinates listed by name: the role choice checked it
        role = "unactuated" if case == "II" else "actuated"
        rd.add(rd.node("reference", key, "[key]"), where,
               f"for case {case} the reference applies to the {role} coordinate "
               f"'{draft.reference_coordinate}', not '{key}'")
    node = rd.node("reference", key)
    draft.reference = rd.expression(node, where, draft.named(draft.parameter_names + ["t"])) if valid(value) else None
    draft.reference_node, draft.reference_where = node, where


def _read_simulation(rd: Reading, draft: Draft) -> None:
    """The optional `simulation`: initial state (0 where not given), duration, controller period
    (no longer than the duration), disturbance."""
    section = rd.doc.simulation if valid(rd.doc.simulation) else SimulationSection()
    draft.initial = {n: 0.0 for n in draft.state_names}
    for key, value in rd.named_entries(section.initial, ("simulation", "initial"), draft.state_names,
                                     "coordinate or velocity").items():
        if valid(value):
            draft.initial[key] = value
    draft.duration = section.duration if valid(section.duration) else None
    draft.period = period = section.controller_period if valid(section.controller_period) else None
    if "controller_period" in section.model_fields_set and period is not None and draft.duration is not None \
            and period > draft.duration:
        rd.add(rd.node("simulation", "controller_period"), "simulation.controller_period",
               f"the controller period ({period:g}) is longer than the duration ({draft.duration:g})")
    names: dict[str, sympy.Expr] = {f"x{i}": sympy.Symbol(f"x{i}", real=True) for i in range(1, 5)}
    names.update(draft.named(draft.state_names + draft.parameter_names + ["t"]))
    for key, value in rd.named_entries(section.disturbance, ("simulation", "disturbance"), draft.coordinate_names,
                                     "coordinate").items():
        expr = rd.expression(rd.node("simulation", "disturbance", key), f"simulation.disturbance.{key}",
                             names) if valid(value) else None
        if expr is not None:
            draft.disturbance[key] = expr


def _read_scenarios(rd: Reading, draft: Draft) -> None:
    """The optional `scenarios` section: the keys of its mappings name the model's coordinates and parameters."""
    section = rd.doc.scenarios
    if section is None or not valid(section):
        return
    for key, names, what in (("box", draft.state_names, "coordinate or velocity"),
                             ("uncertainty", draft.parameter_names, "parameter"),
                             ("noise", draft.coordinate_names, "coordinate"),
                             ("bands", draft.state_names, "coordinate or velocity")):
        rd.named_entries(getattr(section, key), ("scenarios", key), names, what)
    coordinates = draft.coordinate_names
    allowed = (*coordinates, "matched", *(("unactuated", "actuated") if draft.roles_by_file else ()))
    for index, entry in enumerate(section.disturbances if valid(section.disturbances) and section.disturbances else ()):
        if not valid(entry) or not valid(entry.channel) or entry.channel in allowed or len(coordinates) != 2:
            continue
        roles = " (the roles are the tool's to choose where the coordinates are listed by name)" \
            if entry.channel in ("unactuated", "actuated") else closest(entry.channel, allowed)
        rd.add(rd.node("scenarios", "disturbances", index, "channel"), f"scenarios.disturbances[{index}].channel",
               f"unknown channel {entry.channel!r}: name the coordinate whose equation it enters "
               f"({' or '.join(coordinates)}), or matched (added to U){roles}")


# In the order they must run.
DESIGN_STEPS: tuple[Callable[[Reading, Draft], None], ...] = (
    _read_domain, _read_design, _read_reference, _read_simulation,
)
SCENARIO_STEPS: tuple[Callable[[Reading, Draft], None], ...] = (_read_scenarios,)
