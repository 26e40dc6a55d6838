"""The checked, immutable Model a model file yields, and its parts (Coordinate, Simulation).

These are what every later stage reads; `ibismc_sym.model.loading` builds them from the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import sympy

from ibismc_sym.core.interface import DEFAULT_SINGULAR_LAW
from ibismc_sym.model.angles import angle_coordinates
from ibismc_sym.model.display import model_markdown
from ibismc_sym.model.located import Origin
from ibismc_sym.model.mechanics import MechanicsDerivation
from ibismc_sym.model.roles import Roles
from ibismc_sym.model.scenarios import Scenarios
from ibismc_sym.model.sensors import Sensors

__all__ = ["Coordinate", "LQRSettings", "Model", "Simulation", "SwingUpSettings", "GAINS_SOURCES"]

# Where a Model's gains come from: the file's `design.gains`; "auto" (absent or `auto`: the
# mapping is empty until the synthesis proposes them); "proposed" (the synthesis's proposal).
GAINS_SOURCES = ("file", "auto", "proposed")


@dataclass(frozen=True)
class Coordinate:
    """One generalized coordinate and its velocity, as named in the file.

    Parameters
    ----------
    name : str
    velocity : str
    """

    name: str
    velocity: str


@dataclass(frozen=True)
class LQRSettings:
    """The `design.lqr` section as written: what is absent follows Bryson's rule
    (ibismc_sym.synthesis.lqr.lqr_weights).

    Parameters
    ----------
    Q : mapping of str to float
        Coordinate or velocity name -> its weight; names not listed: absent.
    R : float or None
        The physical input's weight.
    integral_time : float or None
        The time scale of the integral states' weights, s.
    """

    Q: Mapping[str, float] = field(default_factory=dict)
    R: float | None = None
    integral_time: float | None = None


@dataclass(frozen=True)
class SwingUpSettings:
    """The `design.swing_up` section as written: what is None is proposed
    (ibismc_sym.synthesis.swing_up.swing_up_design).

    Parameters
    ----------
    gain : float or None
        k of the energy-pumping law, in the driven coordinate's acceleration per joule.
    energy : float or None
        E0, the energy to pump to, J (about the upright at rest).
    limit : float or None
        The bound on |u| while swinging.
    centering : float or None
        The centering term's time constant, s.
    pump : float or None
        The pumping term's bound, an acceleration of the driven coordinate.
    adapt : float or None
        The energy target's adaptation per half swing (0: the target stays E0).
    band : float or None
        The adapted target's bound about E0, J.
    coast : float or None
        No pumping with the pendulum within coast x the enter box's angle of the upright (0: none).
    """

    gain: float | None = None
    energy: float | None = None
    limit: float | None = None
    centering: float | None = None
    pump: float | None = None
    adapt: float | None = None
    band: float | None = None
    coast: float | None = None


@dataclass(frozen=True)
class Simulation:
    """The `simulation` section; every key has its default filled in (the defaults are the schema's,
    `ibismc_sym.model.schema.SimulationSection`).

    Parameters
    ----------
    initial : mapping of str to float
        Every coordinate and velocity name -> its initial value (default 0).
    duration : float
    controller_period : float
    disturbance : mapping of str to sympy.Expr
        Coordinate name -> an expression in the state, the parameters and t, added to that
        coordinate's acceleration.
    """

    initial: Mapping[str, float]  # every coordinate and velocity name -> value (default 0)
    duration: float
    controller_period: float
    # coordinate name (unactuated or actuated) -> expression in x1..x4, coordinates,
    # velocities, parameters and t; added to that coordinate's acceleration
    disturbance: Mapping[str, sympy.Expr]


@dataclass(frozen=True)
class Model:
    """A validated model (paper eq. 2): p1'' = M11 + M12 (U + d1), p2'' = M21 + M22 (U + d2).

    Parameters
    ----------
    path, name, description : str
    unactuated, actuated : Coordinate
        p1 and p2.
    parameters : mapping of str to float
        Name -> value, in file order.
    symbols : mapping of str to sympy.Symbol
        Every declared name (coordinates, velocities, parameters, U and u) and "t".
    definitions : mapping of str to sympy.Expr
        Name -> expression, earlier definitions expanded.
    M11, M12, M21, M22 : sympy.Expr
        Definitions substituted: in coordinates, velocities and parameters.
    transformed_input, physical_input : str
        The names of U and u.
    physical_input_expr : sympy.Expr
        u as an expression of U, the state and the parameters.
    input_limit : float or None
        The bound on |u|.
    domain : mapping of str to (float, float)
        Coordinate or velocity name -> (low, high), as given.
    case : {"I", "II"}
    gains : mapping of str to float
        All of GAIN_NAMES; absent ones are 0.  Empty where `gains_source` is "auto".
    switching : {"sign", "sat", "tanh"}
    boundary_layer : float or None
        With sat and tanh.
    reference_coordinate : str
    reference : sympy.Expr
        An expression of t and the parameters.
    simulation : Simulation
    scenarios : Scenarios, optional
        The `scenarios` section, its defaults where a key (or the section) is absent.
    singular : str, optional
        The law where |b| < b_min (interface.SINGULAR_LAWS).
    sensors : Sensors, optional
        The `sensors` section (None: the law reads the exact state).
    mechanics : MechanicsDerivation, optional
        Where the file gives `mechanics`: the derivation M11..M22 and physical_input_expr come
        from (None where it gives `dynamics`).
    roles : Roles, optional
        Which coordinate takes which role, and why (None: as `unactuated` and `actuated` say).
    origins : mapping of str to Origin, optional
        The synthesis's keys (dynamics.M11, input.u, domain, ...) -> where the file gave them.
    words : mapping of str to str, optional
        The regular form's names (M11..M22) -> the file's (drift(x), gain(x), ...), where the file
        does not write M11..M22.
    units : mapping of str to str, optional
        Coordinate, velocity, parameter or input name -> its SI unit, where the file says it (a unit
        on one of its values, or an angle's rad).
    source : str, optional
        The file's text, from which the other order of the roles is read where the synthesis needs
        it (not compared).
    gains_source : {"file", "auto", "proposed"}, optional
        Where `gains` come from (`GAINS_SOURCES`).
    lqr : LQRSettings, optional
        The `design.lqr` section.
    swing_up : SwingUpSettings, optional
        The `design.swing_up` section (None: no swing-up).
    """

    path: str
    name: str
    description: str
    unactuated: Coordinate  # p1
    actuated: Coordinate  # p2
    parameters: Mapping[str, float]  # name -> value, in file order
    symbols: Mapping[str, sympy.Symbol]  # every declared name (coordinates, velocities,
    #   parameters, transformed and physical input) and "t" -> its real Symbol
    definitions: Mapping[str, sympy.Expr]  # name -> expression, earlier definitions expanded
    M11: sympy.Expr  # definitions substituted; in coordinates, velocities, parameters
    M12: sympy.Expr
    M21: sympy.Expr
    M22: sympy.Expr
    transformed_input: str  # name of U
    physical_input: str  # name of u
    physical_input_expr: sympy.Expr  # u as an expression of U, the state and the parameters
    input_limit: float | None  # |u| bound, None when absent
    domain: Mapping[str, tuple[float, float]]  # coordinate/velocity name -> (low, high), as given
    case: str  # "I" or "II"
    gains: Mapping[str, float]  # all of GAIN_NAMES; absent etas are 0
    switching: str  # "sign", "sat" or "tanh"
    boundary_layer: float | None  # required for sat and tanh
    reference_coordinate: str  # the coordinate the reference applies to
    reference: sympy.Expr  # expression of t (and parameters)
    simulation: Simulation
    scenarios: Scenarios = field(default_factory=Scenarios)  # the `scenarios` section, with its defaults
    singular: str = DEFAULT_SINGULAR_LAW  # design.singular: the law where |b| < b_min (interface.SINGULAR_LAWS)
    sensors: Sensors | None = None  # the `sensors` section; None: the law reads the exact state
    # where the file gives `mechanics`: M11..M22 and physical_input_expr are derived from it;
    # None where it gives `dynamics`
    mechanics: MechanicsDerivation | None = None
    roles: Roles | None = None
    origins: Mapping[str, Origin] = field(default_factory=dict, compare=False)  # where, not what
    words: Mapping[str, str] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)
    source: str = field(default="", compare=False, repr=False)

    def is_angle(self, name: str) -> bool:
        """Whether a coordinate is an angle: it enters the dynamics through sin, cos or tan.

        Parameters
        ----------
        name : str
            A coordinate's name.

        Returns
        -------
        bool
        """
        return name in angle_coordinates((self.M11, self.M12, self.M21, self.M22), {name: self.symbol(name)})
    gains_source: str = "file"  # GAINS_SOURCES
    lqr: LQRSettings = field(default_factory=LQRSettings)  # design.lqr as written
    swing_up: SwingUpSettings | None = None  # design.swing_up as written; None: no swing-up

    def symbol(self, name: str) -> sympy.Symbol:
        """The real Symbol of a declared name.

        Parameters
        ----------
        name : str
            A coordinate, velocity, parameter or input name, or "t".

        Returns
        -------
        sympy.Symbol
            Its symbol (KeyError for any other name).
        """
        return self.symbols[name]

    @property
    def state_names(self) -> tuple[str, str, str, str]:
        """(p1, p1', p2, p2') as named in the file: the order of q everywhere."""
        return (self.unactuated.name, self.unactuated.velocity, self.actuated.name, self.actuated.velocity)

    @property
    def state_symbols(self) -> tuple[sympy.Symbol, sympy.Symbol, sympy.Symbol, sympy.Symbol]:
        """(p1, p1', p2, p2') as symbols."""
        s = self.symbols
        return (s[self.unactuated.name], s[self.unactuated.velocity],
                s[self.actuated.name], s[self.actuated.velocity])

    @property
    def parameter_symbols(self) -> tuple[sympy.Symbol, ...]:
        """The parameters' symbols, in file order."""
        return tuple(self.symbols[n] for n in self.parameters)

    def _repr_markdown_(self) -> str:
        return model_markdown(self)  # Jupyter's rich display

    def parameter_values(self) -> dict[sympy.Symbol, float]:
        """The parameters as a substitution.

        Returns
        -------
        dict of sympy.Symbol to float
            Parameter symbol -> value, in file order.
        """
        return {self.symbols[n]: v for n, v in self.parameters.items()}
