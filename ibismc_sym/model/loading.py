"""Loading a model file: its text -> the positioned tree -> the schema -> the expressions -> the Model.

`ibismc_sym.model.tree` reads the YAML, `ibismc_sym.model.schema` checks every section's keys,
types and ranges, and the steps here check what crosses sections (a name declared twice, an
expression's names, the reference's coordinate for the case, the gains the case needs, ...),
parse every expression with `ibismc_sym.model.expressions` (no eval) and run the checks of
`ibismc_sym.model.checks`.  Problems are collected, located by file, line and column, and raised
together as one ModelError.
"""

from __future__ import annotations

import os
from typing import Callable

from ibismc_sym.core.errors import MethodModelError
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model import read_options, read_plant, read_sensors
from ibismc_sym.model.checks import check_real, check_reference, check_simulation_size
from ibismc_sym.model.draft import Draft, Reading
from ibismc_sym.model.names import RESERVED_NAMES
from ibismc_sym.model.scenarios import Disturbance, Scenarios
from ibismc_sym.model.schema import validate
from ibismc_sym.model.tree import MAX_FILE_SIZE, Problems, read_model_file
from ibismc_sym.model.types import Coordinate, Model, Simulation
from ibismc_sym.model.yaml_reader import compose

__all__ = ["Coordinate", "GAIN_NAMES", "MAX_FILE_SIZE", "Model", "RESERVED_NAMES", "Simulation",
           "load_model", "load_model_text"]


def load_model(path: str | os.PathLike) -> Model:
    """Load, validate and return a model file.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML model file (at most MAX_FILE_SIZE bytes, UTF-8).

    Returns
    -------
    Model
        The validated model; its ``path`` is `path` as given.

    Raises
    ------
    ModelError
        Every problem found, each located by file, line and column.
    """
    text, shown = read_model_file(path)
    return load_model_text(text, shown)


def load_model_text(text: str, path: str = "<string>") -> Model:
    """Validate model text (the contents of a model file) and return the Model.

    Parameters
    ----------
    text : str
        The YAML text.
    path : str, optional
        The name problems and the Model show for the text.

    Returns
    -------
    Model
        The validated model.

    Raises
    ------
    ModelError
        Every problem found, sorted by line and column.
    """
    problems = Problems(path)
    method: list = []
    if len(text.encode("utf-8", "surrogatepass")) > MAX_FILE_SIZE:
        problems.add(None, "file", f"the file is larger than {MAX_FILE_SIZE} bytes")
        raise problems.error()
    root = compose(text, problems)
    doc = validate(root, problems) if root is not None else None
    model = _build(Reading(root, doc, problems), path, method) if root is not None and doc is not None else None
    if not problems.items and method:  # a valid file, but not a system of the method's class
        for at, where, message in method:
            problems.add(at, where, message)
        raise MethodModelError(problems.error().problems)
    if problems.items or model is None:
        if not problems.items:  # pragma: no cover - defensive
            problems.add(None, "model", "invalid model")
        raise problems.error()
    return model


_Step = Callable[[Reading, Draft], None]

# The steps, in order. That order is part of the behaviour: problems at the same line and column
# keep the order in which they were found (the schema's first), and later steps need the names
# earlier ones declared (definitions see coordinates and parameters, the reference needs the case).
_STEPS: tuple[_Step, ...] = (
    *read_plant.STEPS, *read_options.DESIGN_STEPS, check_simulation_size, check_real, check_reference,
    *read_options.SCENARIO_STEPS, *read_sensors.STEPS,
)


def _build(rd: Reading, path: str, method: list) -> Model | None:
    """Run every step on the file and assemble the Model (None when any problem was found, or the
    system is not in the method's class: those problems go to `method`)."""
    draft = Draft()
    for step in _STEPS:
        step(rd, draft)
    method.extend(draft.method_problems)
    if rd.problems.items or method:
        return None
    return _assemble(rd, path, draft)


def _scenarios(rd: Reading) -> Scenarios:
    """The `scenarios` section as a Scenarios (its defaults where a key, or the section, is absent)."""
    section = rd.doc.scenarios
    if section is None or not section.model_fields_set:
        return Scenarios()
    values = {key: getattr(section, key) for key in section.model_fields_set}
    if "disturbances" in values:
        values["disturbances"] = tuple(Disturbance(d.channel, d.value, d.at) for d in values["disturbances"])
    return Scenarios(**values)


def _assemble(rd: Reading, path: str, d: Draft) -> Model:
    """The Model of a draft in which every step ran without a problem."""
    (p1, v1), (p2, v2) = d.coordinates["unactuated"], d.coordinates["actuated"]
    U_name, u_name = d.inputs["transformed"], d.inputs["physical"]
    assert d.name is not None and d.case is not None and d.u_expr is not None
    assert (p1 is not None and v1 is not None and p2 is not None and v2 is not None and U_name is not None
            and u_name is not None and d.reference_coordinate is not None and d.reference is not None
            and d.duration is not None and d.period is not None)
    return Model(
        path=path,
        name=d.name,
        description=d.description,
        unactuated=Coordinate(p1, v1),
        actuated=Coordinate(p2, v2),
        parameters={n: float(v) for n, v in d.parameters.items()},  # type: ignore[arg-type]  # no problem: none is None
        symbols=d.symbols,
        definitions=d.definitions,
        M11=d.dynamics["M11"], M12=d.dynamics["M12"], M21=d.dynamics["M21"], M22=d.dynamics["M22"],
        transformed_input=U_name,
        physical_input=u_name,
        physical_input_expr=d.u_expr,
        input_limit=d.limit,
        domain=d.domain,
        case=d.case,
        gains=d.gains,
        gains_source="auto" if d.gains_auto else "file",
        lqr=d.lqr,
        switching=d.switching,
        boundary_layer=d.boundary_layer,
        reference_coordinate=d.reference_coordinate,
        reference=d.reference,
        simulation=Simulation(initial=d.initial, duration=d.duration, controller_period=d.period,
                              disturbance=d.disturbance),
        scenarios=_scenarios(rd),
        singular=d.singular,
        sensors=d.sensors,
        mechanics=d.mechanics,
    )
