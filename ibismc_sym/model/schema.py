"""The model file's schema: every section's keys, types, ranges and defaults, declared once, in pydantic.

`validate` checks the positioned tree (`ibismc_sym.model.tree`) against `ModelFile` and turns
each of pydantic's errors into a located problem: its ``loc`` is followed down the tree to the
node (the key's own node for an unknown or badly named key, the mapping's for a missing one), a
number's or expression's column offset is added inside a plain scalar, and an unknown key gets
the closest of the section's field names.  Every problem of the file is collected, not the first.

To let the rest of the file be checked after a problem, what failed is then replaced by a
`ibismc_sym.model.tree.Hole` (a badly named key by a `BadKey`) and the document validated
again: every type here lets a hole through, so the second pass yields a `ModelFile` whose valid
parts are the values, and whose holes the loader skips.

Expressions stay text here (``Expression``); `ibismc_sym.model.loading` parses them afterwards.
Rules across sections (names declared twice, an undeclared name, the reference's coordinate
for the case, the gains the case needs, ...) are the loader's.
"""

from __future__ import annotations

from typing import Any

from pydantic import (
    ConfigDict,
    ValidationError,
    WrapValidator,
    create_model,
)

from ibismc_sym.core.interface import DEFAULT_SINGULAR_LAW
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.schema_problems import BadKey, repaired, report
from ibismc_sym.model.schema_sensors import EstimatorSection, MeasuredSignal, SensorsSection
from ibismc_sym.model.schema_values import (
    SWITCHING,
    Box,
    Case,
    Channel,
    Count,
    Description,
    Expression,
    Interval,
    ModelName,
    Name,
    NonNegative,
    Number,
    Positive,
    Section,
    Singular,
    Switching,
    Velocity,
    _section,
    _shape,
    gains_or_auto,
)
from ibismc_sym.model.tree import Hole, Node, Problems

__all__ = ["BadKey", "CASE_REQUIRED_GAINS", "CoordinateEntry", "CoordinateEquation", "Coordinates", "Design",
           "DisturbanceEntry",
           "Dynamics", "EstimatorSection", "Gains", "Input", "LQRSection", "MeasuredSignal", "Mechanics", "ModelFile",
           "ScenariosSection", "Section", "SensorsSection", "SimulationSection",
           "SWITCHING", "SwingUpSection", "validate"]

CASE_REQUIRED_GAINS = {"I": ("kappa3", "kappa4", "kappa5"),
                       "II": ("kappa1", "kappa2", "kappa3", "kappa4", "kappa5")}


# --- sections ------------------------------------------------------------------------------

class CoordinateEntry(Section):
    """`coordinates.unactuated` or `coordinates.actuated`.

    Parameters
    ----------
    name : str
        The coordinate's name (``x``, ``theta``).
    velocity : str
        Its velocity's name (``dx``, ``dtheta``).
    """

    name: Name
    velocity: Name


class Coordinates(Section):
    """`coordinates`: the two coordinates, each with its velocity (``{x: dx, theta: dtheta}``); the tool
    finds which takes which role of the regular form (`ibismc_sym.model.roles`).

    Files written before 0.3 name the roles instead, ``unactuated`` (p1) and ``actuated`` (p2),
    each ``{name, velocity}``; the loader reads them, with a note, and refuses a mixture.

    Parameters
    ----------
    unactuated : CoordinateEntry, optional
        The old form's p1.
    actuated : CoordinateEntry, optional
        The old form's p2.
    **extra_data : str
        Coordinate name -> its velocity's name, in the file's order.
    """

    model_config = ConfigDict(extra="allow", frozen=True)
    __pydantic_extra__: dict[str, Velocity]  # pydantic validates the extra keys' values as this
    unactuated: _section(CoordinateEntry) = None
    actuated: _section(CoordinateEntry) = None


class CoordinateEquation(Section):
    """One coordinate's acceleration in `dynamics`: p'' = drift + gain (U + d).

    Parameters
    ----------
    drift : Expression
        What p'' is without the input, in the state and the parameters.
    gain : Expression
        How the transformed input U (and a matched disturbance d) enter p''.
    """

    drift: Expression
    gain: Expression


class Dynamics(Section):
    """`dynamics`: each coordinate's acceleration, ``{x: {drift: ..., gain: ...}, theta: {...}}``, or, in
    the regular form's roles (files before 0.3), p1'' = M11 + M12 (U + d1), p2'' = M21 + M22 (U + d2)
    (paper eq. 2); the loader requires one form, whole.

    Parameters
    ----------
    M11, M12, M21, M22 : str, optional
        Expressions of the state and the parameters (text here; parsed by the loader).
    **extra_data : CoordinateEquation
        Coordinate name -> its drift and gain.
    """

    model_config = ConfigDict(extra="allow", frozen=True)
    __pydantic_extra__: dict[str, _section(CoordinateEquation)]  # pydantic validates the extra keys' values as this
    M11: Expression = None
    M12: Expression = None
    M21: Expression = None
    M22: Expression = None


class Mechanics(Section):
    """`mechanics`, instead of `dynamics`: the energies and forces that M11..M22 are derived from
    (`ibismc_sym.model.mechanics`); the loader requires one of the two.

    Parameters
    ----------
    kinetic : Expression
        T(q, q').
    potential : Expression, optional
        V(q) (default 0).
    dissipation : Expression, optional
        Rayleigh's function R(q, q') (default none).
    forces : dict of str to Expression, optional
        Coordinate -> a further generalized force on it (default none).
    input : dict of str to Expression
        Coordinate -> the input's generalized force on it.
    """

    kinetic: Expression
    potential: Expression = 0
    dissipation: Expression = None  # Rayleigh's function, none
    forces: _section(dict[str, Expression]) = {}  # coordinate -> generalized force
    input: _section(dict[str, Expression])  # coordinate -> the input's generalized force


class Input(Section):
    """`input`: the names of U and u, u as an expression of U, and an optional |u| bound.

    Parameters
    ----------
    transformed : str
        The name of U, the input of the M-form.
    physical : str
        The name of u, what the actuator applies.
    u : str
        u as an expression of U, the state and the parameters (derived with `mechanics`: the loader).
    limit : float, optional
        The bound on |u| (None: no limit).
    """

    transformed: Name
    physical: Name
    u: Expression = None
    limit: Positive = None  # no limit


# design.gains: the kappas > 0, the etas >= 0; absent ones are 0 (which the case requires: the loader)
_GAINS_DOC = """`design.gains`: kappa1..kappa5 (> 0), eta1..eta4 (>= 0); an absent one is 0.

    Parameters
    ----------
    kappa1, kappa2, kappa3, kappa4, kappa5 : float, optional
        The backstepping gains of e1..e4 and the switching gain.
    eta1, eta2, eta3, eta4 : float, optional
        The gains of the integral terms chi1..chi3 and of the integral sliding variable z.
    """
Gains = create_model("Gains", __base__=Section, __doc__=_GAINS_DOC,  # type: ignore[call-overload]  # fields built at run time
                     **{g: (Positive if g.startswith("kappa") else NonNegative, 0.0) for g in GAIN_NAMES})


class LQRSection(Section):
    """`design.lqr`: the weights of every LQR the tool builds (the baseline, the NMPC's cost, the
    proposed gains' targets); an absent one follows Bryson's rule (the loader and
    ibismc_sym.synthesis.lqr).

    Parameters
    ----------
    Q : dict of str to float, optional
        Coordinate or velocity name -> its weight (>= 0).
    R : float, optional
        The weight of the physical input (> 0).
    integral_time : float, optional
        The time scale T of the integral states' weights, s (> 0).
    """

    Q: _section(dict[str, NonNegative]) = {}
    R: Positive = None
    integral_time: Positive = None


class SwingUpSection(Section):
    """`design.swing_up`: the energy-pumping swing-up and its hand-over to the balance law
    (docs/swing-up.md); every key absent is proposed (ibismc_sym.synthesis.swing_up).

    Parameters
    ----------
    gain : float, optional
        k of the driven coordinate's acceleration a = sat_A(k (E0 - E) sgn(dE/da)) - centering, in
        its acceleration's unit per joule (m/s^2 or rad/s^2 per J).
    energy : float, optional
        E0, the pendulum's energy to pump to, J, about the upright at rest (default 0).
    limit : float, optional
        The bound on |u| while swinging (default the input's limit).
    centering : float, optional
        The centering term's time constant, s: it pulls the driven coordinate back to 0.
    pump : float, optional
        A, the bound on the pumping term, an acceleration of the driven coordinate.
    adapt : float, optional
        The energy target's adaptation per half swing, >= 0 (0: the target stays E0).
    band : float, optional
        The adapted target's bound about E0, J, >= 0.
    coast : float, optional
        No pumping with the pendulum within coast x the enter box's angle of the upright, >= 0.
    """

    gain: Positive = None
    energy: Number = None
    limit: Positive = None
    centering: Positive = None
    pump: Positive = None
    adapt: NonNegative = None
    band: NonNegative = None
    coast: NonNegative = None


class Design(Section):
    """`design`: the case, the gains, the switching function and the singular law.

    Parameters
    ----------
    case : {"I", "II"}, optional
        Which coordinate the reference acts on (paper section 3); absent: case II where the
        reference names the coordinate in the p1 role, or names none, case I where it names p2's
        (the loader, once the roles are known).
    gains : Gains, optional
        None (absent, or ``auto``): the synthesis proposes them.
    lqr : LQRSection, optional
    switching : {"sign", "sat", "tanh"}, optional
        The switching function of the sliding term.
    boundary_layer : float, optional
        The layer width, with sat and tanh.
    singular : str, optional
        The law where |b| < b_min (one of ibismc_sym.core.interface.SINGULAR_LAWS).
    swing_up : SwingUpSection, optional
        The swing-up from hanging (None: none; mechanics-form models only, the loader checks).
    """

    case: Case = None  # None: from the reference (`ibismc_sym.model.read_options`)
    gains: _section(Gains, WrapValidator(gains_or_auto)) = None  # absent or `auto`: proposed
    lqr: _section(LQRSection) = LQRSection()
    switching: Switching = "sign"
    boundary_layer: Positive = None  # with sat and tanh (the loader checks which)
    singular: Singular = DEFAULT_SINGULAR_LAW
    swing_up: _section(SwingUpSection) = None  # None: no swing-up


class SimulationSection(Section):
    """`simulation`: initial state (0 where not given: the loader), duration, period, disturbance.

    Parameters
    ----------
    initial : dict of str to float, optional
        Initial values by state name.
    duration : float, optional
        Seconds simulated.
    controller_period : float, optional
        The controller's sample period in seconds.
    disturbance : dict of str to str, optional
        d1, d2 as expressions of t, the state and the parameters.
    """

    initial: _section(dict[str, Number]) = {}
    duration: Positive = 10.0
    controller_period: Positive = 1e-3
    disturbance: _section(dict[str, Expression]) = {}


class DisturbanceEntry(Section):
    """One of `scenarios.disturbances`: a constant acceleration on a channel from time `at`.

    Parameters
    ----------
    channel : str
        The coordinate whose equation it enters, or "matched" (added to U); files before 0.3 may
        name the roles, "unactuated" or "actuated" (the loader checks which).
    value : float
        The acceleration.
    at : float, optional
        The time it starts.
    """

    channel: Channel
    value: Number
    at: NonNegative = 0.0


class ScenariosSection(Section):
    """`scenarios`; an absent key (None) takes the default of `ibismc_sym.model.scenarios.Scenarios`.

    Parameters
    ----------
    box : dict of str to [float, float], optional
        The initial-state box the start scenarios are drawn from.
    count : int, optional
        How many starts.
    uncertainty : dict of str to float, optional
        Relative parameter error per parameter for the draws.
    default_uncertainty : float, optional
        The relative error of the parameters not listed.
    draws : int, optional
        How many parameter draws.
    rates : list of float, optional
        Controller rates in Hz to run at.
    disturbances : list of DisturbanceEntry, optional
    noise : dict of str to float, optional
        Sensor noise standard deviation per measured signal.
    velocity_tau : float, optional
        The filtered difference's time constant, without a `sensors` section.
    seed : int, optional
        The random generator's seed.
    bands : dict of str to float, optional
        The settling band per state.
    duration : float, optional
        Seconds per scenario run.
    """

    box: _section(dict[str, Box]) = None
    count: Count = None
    uncertainty: _section(dict[str, NonNegative]) = None
    default_uncertainty: NonNegative = None
    draws: Count = None
    rates: _section(tuple[Positive, ...], _shape(
        lambda v: None if isinstance(v, list) else
        "expected a list of controller rates in Hz, e.g. [1000, 100]")) = None
    disturbances: _section(tuple[_section(DisturbanceEntry), ...], _shape(
        lambda v: None if isinstance(v, list) else
        "expected a list of {channel: <coordinate>|matched, value: number, at: time}")) = None
    noise: _section(dict[str, NonNegative]) = None
    velocity_tau: NonNegative = None
    seed: Count = None
    bands: _section(dict[str, Positive]) = None
    duration: Positive = None


def _one_key(value: Any) -> str | None:
    if isinstance(value, dict) and len(value) != 1:
        return f"expected exactly one key (the reference coordinate), got {len(value)}"
    return None


class ModelFile(Section):
    """The whole file (docs/model-file.md).

    Parameters
    ----------
    name : str
        The model's name, also the generated files' prefix.
    description : str, optional
    coordinates : Coordinates
    parameters : dict of str to float
    definitions : dict of str to str, optional
        Named expressions, in file order, each may use the earlier ones.
    dynamics : Dynamics
        Each coordinate's drift and gain, or M11..M22 (or `mechanics`, not both).
    mechanics : Mechanics
        The energies and forces M11..M22 are derived from.
    input : Input
    domain : dict of str to [float, float], optional
        Where the design must hold, per coordinate or velocity.
    design : Design, optional
    reference : dict of str to str, optional
        One coordinate's reference, an expression of t (None: 0 on the case's coordinate).
    simulation : SimulationSection, optional
    scenarios : ScenariosSection, optional
    sensors : SensorsSection, optional
    """

    name: ModelName
    description: Description = ""
    coordinates: _section(Coordinates)
    parameters: _section(dict[Name, Number])
    definitions: _section(dict[Name, Expression]) = {}  # in file order, each may use the earlier ones
    dynamics: _section(Dynamics) = None  # or mechanics: the loader requires exactly one
    mechanics: _section(Mechanics) = None
    input: _section(Input)
    domain: _section(dict[str, Interval]) = {}
    design: _section(Design) = Design()  # absent: case from the reference, gains proposed, sign switching
    reference: _section(dict[str, Expression], _shape(_one_key)) = None  # None: 0, on the case's coordinate
    simulation: _section(SimulationSection) = SimulationSection()
    scenarios: _section(ScenariosSection) = None  # None: every default
    sensors: _section(SensorsSection) = None  # None: the law reads the exact state


# --- pydantic's errors, located --------------------------------------------------------------


def validate(root: Node, problems: Problems) -> ModelFile | None:
    """Check the file's tree against the schema.

    Parameters
    ----------
    root : Node
        The file's root (`ibismc_sym.model.yaml_reader.compose`).
    problems : Problems
        Receives a located problem for each of pydantic's errors, in the order of the file.

    Returns
    -------
    ModelFile or None
        The file's sections, with a `ibismc_sym.model.tree.Hole` for every value that has a
        problem; None where the file is not a mapping.
    """
    data = root.data()
    try:
        return ModelFile.model_validate(data)
    except ValidationError as error:
        errors = error.errors(include_url=False, include_input=False)
    report(ModelFile, root, errors, problems)  # type: ignore[arg-type]  # pydantic's ErrorDetails: dicts
    data = repaired(data, errors)  # type: ignore[arg-type]
    if isinstance(data, Hole):
        return None
    return ModelFile.model_validate(data)
