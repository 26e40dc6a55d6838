"""The model file: loading, validation and the checked, immutable Model it yields.

Every expression in the file is parsed by ibismc_sym.expressions (no eval).
Problems are collected, located by file, line and column, and raised together
as one ModelError.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import sympy

# Names the synthesis uses for its own symbols; a model may not declare them.
# x1..x4 may appear in a disturbance expression (regular-form state).
RESERVED_NAMES = frozenset(
    ["t", "pi", "x1", "x2", "x3", "x4", "chi1", "chi2", "chi3", "z", "sigma",
     "r0", "r1", "r2", "r3", "r4", "e1", "e2", "e3", "e4",
     "kappa1", "kappa2", "kappa3", "kappa4", "kappa5",
     "eta1", "eta2", "eta3", "eta4"]
)

GAIN_NAMES = ("kappa1", "kappa2", "kappa3", "kappa4", "kappa5", "eta1", "eta2", "eta3", "eta4")


@dataclass(frozen=True)
class Coordinate:
    """One generalized coordinate and its velocity, as named in the file."""

    name: str
    velocity: str


@dataclass(frozen=True)
class Simulation:
    """The `simulation` section; every key has its default filled in."""

    initial: Mapping[str, float]  # every coordinate and velocity name -> value (default 0)
    duration: float = 10.0
    controller_period: float = 1e-3
    # coordinate name (unactuated or actuated) -> expression in x1..x4, coordinates,
    # velocities, parameters and t; added to that coordinate's acceleration
    disturbance: Mapping[str, sympy.Expr] = field(default_factory=dict)


@dataclass(frozen=True)
class Model:
    """A validated model (paper eq. 2): p1'' = M11 + M12 (U + d1), p2'' = M21 + M22 (U + d2)."""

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

    def symbol(self, name: str) -> sympy.Symbol:
        return self.symbols[name]

    @property
    def state_symbols(self) -> tuple[sympy.Symbol, sympy.Symbol, sympy.Symbol, sympy.Symbol]:
        """(p1, p1', p2, p2') as symbols."""
        s = self.symbols
        return (s[self.unactuated.name], s[self.unactuated.velocity],
                s[self.actuated.name], s[self.actuated.velocity])

    @property
    def parameter_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(self.symbols[n] for n in self.parameters)

    def parameter_values(self) -> dict[sympy.Symbol, float]:
        return {self.symbols[n]: v for n, v in self.parameters.items()}
