"""Loading a model file: its text -> the positioned tree -> the schema -> the expressions -> the Model.

`ibismc_sym.model.tree` reads the YAML, `ibismc_sym.model.schema` checks every section's keys,
types and ranges, and the steps here check what crosses sections (a name declared twice, an
expression's names, the reference's coordinate for the case, the gains the case needs, ...),
parse every expression with `ibismc_sym.model.expressions` (no eval) and run the checks of
`ibismc_sym.model.checks`.  Problems are collected, located by file, line and column, and raised
together as one ModelError.
"""

from __future__ import annotations

import io
import numbers
import os
from typing import Any, Callable, Mapping

from ruamel.yaml import YAML

from ibismc_sym.core.errors import MethodModelError, ModelError, Problem
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model import plausibility, read_options, read_plant, read_roles, read_sensors
from ibismc_sym.model.checks import check_real, check_reference, check_simulation_size
from ibismc_sym.model.draft import Draft, Reading, valid
from ibismc_sym.model.located import PLANT, Origin
from ibismc_sym.model.names import RESERVED_NAMES
from ibismc_sym.model.scenarios import Disturbance, Scenarios
from ibismc_sym.model.schema import validate
from ibismc_sym.model.tree import MAX_FILE_SIZE, Problems, read_model_file
from ibismc_sym.model.types import Coordinate, Model, Simulation
from ibismc_sym.model.units import plain
from ibismc_sym.model.yaml_reader import compose

__all__ = ["Coordinate", "GAIN_NAMES", "MAX_FILE_SIZE", "Model", "RESERVED_NAMES", "Simulation",
           "load_model", "load_model_text", "model_text"]


def load_model(path: str | os.PathLike | Mapping[str, Any], order: tuple[str, str] | None = None) -> Model:
    """Load, validate and return a model: a model file, model text, or the model as a dict.

    Parameters
    ----------
    path : str, os.PathLike or mapping
        The YAML model file (at most MAX_FILE_SIZE bytes, UTF-8); or YAML text, a str that holds
        a line break or starts with "{"; or the model as a mapping of its sections (what reading
        the file would give), written to YAML text by `model_text` first so that each problem is
        located at a line of that text, which is named "<dict>".
    order : (str, str), optional
        The coordinates in the regular form's roles (p1, p2), for a file that lists them by name;
        default: the loader's choice (`ibismc_sym.model.read_roles`).

    Returns
    -------
    Model
        The validated model; its ``path`` is `path` as given ("<string>", "<dict>" for text).

    Raises
    ------
    ModelError
        Every problem found, each located by file, line and column.
    """
    if isinstance(path, Mapping):
        return load_model_text(model_text(path), "<dict>", order)
    if isinstance(path, str) and ("\n" in path or path.lstrip().startswith("{")):
        return load_model_text(path, order=order)
    text, shown = read_model_file(path)
    return load_model_text(text, shown, order)


def _plain_data(value: Any, where: str) -> Any:
    """The value with plain types only (numpy's numbers made floats), or ModelError naming its key."""
    if isinstance(value, Mapping):
        return {str(k): _plain_data(v, f"{where}.{k}" if where else str(k)) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_data(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if value is None or isinstance(value, (str, bool)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    raise ModelError([Problem("<dict>", 1, 1, where or "model",
                              f"a {type(value).__name__} cannot be a model file's value: give a number, a "
                              "string (an expression), a list or a dict")])


def model_text(data: Mapping[str, Any]) -> str:
    """The model file's YAML text of a model given as a dict (what `load_model` reads of a dict).

    Parameters
    ----------
    data : mapping
        The model's sections, as reading its file would give them: numbers, strings (names and
        expressions), lists and dicts.

    Returns
    -------
    str
        Block-style YAML, every string quoted (so that ``on`` or ``1e5`` stay strings).

    Raises
    ------
    ModelError
        A value that is not a number, a string, a list or a dict, named by its key.
    """
    yaml = YAML(typ="safe", pure=True)
    yaml.default_flow_style = False
    yaml.sort_base_mapping_type_on_output = False  # type: ignore[assignment]  # the file's order: the parameters'
    yaml.representer.add_representer(
        str, lambda r, v: r.represent_scalar("tag:yaml.org,2002:str", v, style='"'))
    out = io.StringIO()
    yaml.dump(_plain_data(data, ""), out)
    return out.getvalue()


def load_model_text(text: str, path: str = "<string>", order: tuple[str, str] | None = None) -> Model:
    """Validate model text (the contents of a model file) and return the Model.

    Parameters
    ----------
    text : str
        The YAML text.
    path : str, optional
        The name problems and the Model show for the text.
    order : (str, str), optional
        The coordinates in the regular form's roles (p1, p2), as `load_model` takes it.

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
    model = _build(Reading(root, doc, problems), path, method, text, order) \
        if root is not None and doc is not None else None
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
    *read_plant.STEPS, *read_roles.STEPS, *read_options.DESIGN_STEPS, check_simulation_size, check_real,
    check_reference, *read_options.SCENARIO_STEPS, *read_sensors.STEPS, *plausibility.STEPS,
)


def _build(rd: Reading, path: str, method: list, text: str, order: tuple[str, str] | None) -> Model | None:
    """Run every step on the file and assemble the Model (None when any problem was found, or the
    system is not in the method's class: those problems go to `method`)."""
    draft = Draft(order=order)
    for step in _STEPS:
        step(rd, draft)
    method.extend(draft.method_problems)
    if rd.problems.items or method:
        return None
    return _assemble(rd, path, draft, text)


def _scenarios(rd: Reading, draft: Draft) -> Scenarios:
    """The `scenarios` section as a Scenarios (its defaults where a key, or the section, is absent); a
    disturbance's channel named by its coordinate is that coordinate's role."""
    section = rd.doc.scenarios
    if section is None or not section.model_fields_set:
        return Scenarios()
    values = {key: plain(getattr(section, key)) for key in section.model_fields_set}
    roles = {draft.coordinates["unactuated"][0]: "unactuated", draft.coordinates["actuated"][0]: "actuated"}
    if "disturbances" in values:
        values["disturbances"] = tuple(Disturbance(roles.get(d.channel, d.channel), float(d.value), float(d.at))
                                       for d in section.disturbances)
    return Scenarios(**values)


def _assemble(rd: Reading, path: str, d: Draft, text: str) -> Model:
    """The Model of a draft in which every step ran without a problem."""
    (p1, v1), (p2, v2) = d.coordinates["unactuated"], d.coordinates["actuated"]
    U_name, u_name = d.inputs["transformed"], d.inputs["physical"]
    assert d.name is not None and d.case is not None and d.u_expr is not None and d.roles is not None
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
        input_limit=None if d.limit is None else float(d.limit),
        domain={k: (float(lo), float(hi)) for k, (lo, hi) in d.domain.items()},
        case=d.case,
        gains=d.gains,
        gains_source="auto" if d.gains_auto else "file",
        lqr=d.lqr,
        swing_up=d.swing_up,
        switching=d.switching,
        boundary_layer=d.boundary_layer,
        reference_coordinate=d.reference_coordinate,
        reference=d.reference,
        simulation=Simulation(initial={k: float(v) for k, v in d.initial.items()}, duration=float(d.duration),
                              controller_period=float(d.period), disturbance=d.disturbance),
        scenarios=_scenarios(rd, d),
        singular=d.singular,
        sensors=d.sensors,
        mechanics=d.mechanics,
        roles=d.roles,
        origins=dict(d.origins, **_section_origins(rd)),
        words=dict(d.words),
        units=dict(d.units),
        source=text,
    )


def _section_origins(rd: Reading) -> dict[str, Origin]:
    """Where the keys the synthesis names besides the plant's are in the file (the file's start where
    one is not given)."""
    origins = {}
    for loc in (("domain",), ("design",), ("design", "gains"), ("reference",), ("coordinates",), ("input",),
                *(("domain", name) for name in (rd.doc.domain if valid(rd.doc.domain) else ()))):
        node = rd.node(*loc)
        found = node is not rd.root
        origins[".".join(loc)] = Origin(".".join(loc), node.line if found else 1, node.column if found else 1)
    plant = "mechanics" if "mechanics" in rd.doc.model_fields_set else "dynamics"
    node = rd.node(plant, "[key]")
    origins[PLANT] = Origin(plant, node.line, node.column)
    return origins
