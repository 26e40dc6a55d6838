"""The state of one file being read: its tree, its schema document, the problems, the parsed expressions,
and the parts of the Model read so far (`Draft`).

The loader's steps (`ibismc_sym.model.loading`) and its checks of meaning
(`ibismc_sym.model.checks`) share it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import sympy

from ibismc_sym.core.interface import DEFAULT_SINGULAR_LAW
from ibismc_sym.model import units
from ibismc_sym.model.expressions import ExpressionError, ParsedExpression, parse_with_calls
from ibismc_sym.model.located import Origin
from ibismc_sym.model.mechanics import Lagrangian, MechanicsDerivation
from ibismc_sym.model.names import closest
from ibismc_sym.model.roles import Roles
from ibismc_sym.model.schema import ModelFile
from ibismc_sym.model.sensors import Sensors
from ibismc_sym.model.tree import Hole, Node, Problems
from ibismc_sym.model.types import LQRSettings, SwingUpSettings

__all__ = ["Declared", "Draft", "Reading", "named_reference", "valid"]


class Reading:
    """One file being read.

    Parameters
    ----------
    root : Node
        The file's positioned tree.
    doc : ModelFile
        Its sections as the schema read them (holes where a value has a problem).
    problems : Problems
        Collects every problem.
    """

    def __init__(self, root: Node, doc: ModelFile, problems: Problems):
        self.root = root
        self.doc = doc
        self.problems = problems
        # dotted key -> (value node, parsed expression): the calls the realness check judges
        self.parsed: dict[str, tuple[Node, ParsedExpression]] = {}

    def named_entries(self, entries: dict | None, loc: tuple[str, ...], names: Sequence[str], what: str) -> dict:
        """The entries of a mapping keyed by declared names; a key that is not one of them is a
        problem at the key (`'{key}' is not a {what}`, with a suggestion).

        Parameters
        ----------
        entries : dict or None
            The mapping as the schema read it (None or a hole: no entries).
        loc : tuple of str
            Its key path in the file.
        names : sequence of str
            The names its keys may take (every key passes where none is known).
        what : str
            What a name is, for the message ("coordinate", "parameter").

        Returns
        -------
        dict
            The entries whose keys are names.
        """
        kept = {}
        for key, value in (entries.items() if valid(entries) and entries is not None else ()):
            if names and key not in names:
                self.add(self.node(*loc, key, "[key]"), ".".join((*loc, key)),
                         f"'{key}' is not a {what}" + closest(key, names))
            else:
                kept[key] = value
        return kept

    def add(self, at: Node | tuple[int, int] | None, where: str, message: str) -> None:
        """Record a problem (see `ibismc_sym.model.tree.Problems.add`).

        Parameters
        ----------
        at : Node, (line, column) or None
        where : str
        message : str
        """
        self.problems.add(at, where, message)

    def node(self, *loc: str | int) -> Node:
        """The node at a key path, e.g. ``node("dynamics", "M11")``; ``"[key]"`` last: the key's own.

        Parameters
        ----------
        *loc : str or int
            Keys and indices from the root.

        Returns
        -------
        Node
        """
        return self.root.find(loc)

    @staticmethod
    def located(node: Node, error: ExpressionError) -> tuple[int, int]:
        """Where an expression's problem is: at its column inside a plain scalar, else at the value.

        Parameters
        ----------
        node : Node
            The expression's value node.
        error : ExpressionError
            The problem, with its offset in the text.

        Returns
        -------
        (int, int)
            Line and column.
        """
        return (node.line, node.column + error.offset) if node.plain else (node.line, node.column)

    def expression(self, node: Node, where: str, names: Mapping[str, sympy.Expr]) -> sympy.Expr | None:
        """Parse an expression's value (`ibismc_sym.model.expressions`), recording its calls.

        Parameters
        ----------
        node : Node
            The value node.
        where : str
            Its dotted key.
        names : mapping of str to sympy.Expr
            The names it may use.

        Returns
        -------
        sympy.Expr or None
            None where it has a problem: reported here, or by the schema already (a value that
            is not an expression's text or number).
        """
        if node.kind != "scalar" or isinstance(node.value, (Hole, bool)) or node.value is None:
            return None
        try:
            parsed = parse_with_calls(node.value, names)
        except ExpressionError as refused:
            error = refused
            quantity = units.split(node.value)
            if quantity is not None:  # "20 cm", or "2 x" meant as a product
                error = ExpressionError(f"{node.value.strip()!r}: an expression takes no unit (give the value in "
                                        f"SI, or name it in `parameters`, where a unit may follow a number: "
                                        f"`p: {node.value.strip()}`); for a product write "
                                        f"{quantity[0].strip()}*{quantity[1]}", quantity[2])
            self.add(self.located(node, error), where, error.message)
            return None
        self.parsed[where] = (node, parsed)
        return parsed.expr


def valid(value: Any) -> bool:
    """Whether a value of the schema's document has no problem (is not a hole).

    Parameters
    ----------
    value : object

    Returns
    -------
    bool
    """
    return not isinstance(value, Hole)


@dataclass(frozen=True)
class Declared:
    """A name the file declares, with the node and key path to report a clash at.

    Parameters
    ----------
    name : str
    category : str
        The section: "coordinates", "parameters", "definitions" or "input".
    node : Node
    where : str
        The key path, for the message.
    """

    name: str
    category: str  # the section: "coordinates", "parameters", "definitions" or "input"
    node: Node
    where: str


@dataclass
class Draft:
    """The parts of the Model read so far; None where a part is missing or invalid.

    A step that finds a problem reports it and leaves its part None (or at its default), so
    later steps still run and report their own problems.  Each field is the Model's field of
    the same name, or what builds it:

    Parameters
    ----------
    name, description : str
    declared : list of Declared
        Every name declared so far.
    coordinates : dict
        Role ("unactuated", "actuated") -> (coordinate name, velocity name): the file's order until
        the roles are chosen.
    parameters : dict of str to float
    definition_nodes : dict of str to Node
    inputs : dict
        "transformed" and "physical" -> their names.
    symbols : dict of str to sympy.Symbol
    definitions : dict of str to sympy.Expr
        The valid definitions.
    with_definitions : dict of str to sympy.Expr
        Coordinates, velocities, parameters and every definition (placeholders for invalid ones).
    dynamics : dict of str to sympy.Expr
    u_expr : sympy.Expr
    limit : float
    domain : dict of str to (float, float)
    case : str
    gains : dict of str to float
    gains_auto : bool
        `design.gains` absent or ``auto``.
    lqr : LQRSettings
    swing_up : SwingUpSettings
        The `design.swing_up` section, None without one.
    switching : str
    boundary_layer : float
    singular : str
    reference_coordinate : str
    reference : sympy.Expr
    initial : dict of str to float
    duration, period : float
    disturbance : dict of str to sympy.Expr
    reference_node : Node
    reference_where : str
    not_real : set of str
        The keys the realness check refused.
    sensors : Sensors
    mechanics : MechanicsDerivation
        The `mechanics` section's derivation, None with `dynamics`.
    method_problems : list of (Node, str, str)
        Problems of a valid file whose system is not in the method's class (exit status 3).
    roles_by_file : bool
        The file names the roles (coordinates.unactuated, .actuated: the form before 0.3).
    order : (str, str) or None
        The order the caller asks for (p1, p2), instead of the one the loader would choose.
    roles : Roles
        The order chosen, and why.
    equations : dict of str to (sympy.Expr, sympy.Expr)
        Coordinate -> its drift and input gain (from `dynamics`, or derived from `mechanics`).
    lagrangian : Lagrangian
        The parsed `mechanics` section (None with `dynamics`).
    origins : dict of str to Origin
        The synthesis's keys (dynamics.M11, input.u, ...) -> where the file gave them.
    words : dict of str to str
        The regular form's names (M11..M22) -> the file's, where the file does not use them.
    angles : set of str
        The coordinates that enter the dynamics through sin, cos or tan.
    units : dict of str to str
        Name -> its SI unit, where the file says it (a unit on one of its values, or an angle).
    """

    name: str | None = None
    description: str = ""
    declared: list[Declared] = field(default_factory=list)
    # role ("unactuated", "actuated") -> (coordinate name, velocity name)
    coordinates: dict[str, tuple[str | None, str | None]] = field(
        default_factory=lambda: {"unactuated": (None, None), "actuated": (None, None)})
    parameters: dict[str, float | None] = field(default_factory=dict)
    definition_nodes: dict[str, Node] = field(default_factory=dict)
    inputs: dict[str, str | None] = field(default_factory=lambda: {"transformed": None, "physical": None})
    symbols: dict[str, sympy.Symbol] = field(default_factory=dict)
    definitions: dict[str, sympy.Expr] = field(default_factory=dict)  # the valid ones, for the Model
    # coordinates, velocities, parameters and every definition (placeholders for invalid ones)
    with_definitions: dict[str, sympy.Expr] = field(default_factory=dict)
    dynamics: dict[str, sympy.Expr | None] = field(default_factory=dict)
    u_expr: sympy.Expr | None = None
    limit: float | None = None
    domain: dict[str, tuple[float, float]] = field(default_factory=dict)
    case: str | None = None
    gains: dict[str, float] = field(default_factory=dict)
    gains_auto: bool = False
    lqr: LQRSettings = field(default_factory=LQRSettings)
    swing_up: SwingUpSettings | None = None
    switching: str = "sign"
    boundary_layer: float | None = None
    singular: str = DEFAULT_SINGULAR_LAW
    reference_coordinate: str | None = None
    reference: sympy.Expr | None = sympy.Integer(0)
    initial: dict[str, float] = field(default_factory=dict)
    duration: float | None = None
    period: float | None = None
    disturbance: dict[str, sympy.Expr] = field(default_factory=dict)
    reference_node: Node | None = None
    reference_where: str = "reference"
    not_real: set[str] = field(default_factory=set)  # the keys refused by the realness check
    sensors: Sensors | None = None  # the `sensors` section's Sensors, None without one
    mechanics: MechanicsDerivation | None = None  # the `mechanics` section's derivation, None with `dynamics`
    # problems of a valid file whose system is not in the method's class (exit status 3)
    method_problems: list[tuple[Node, str, str]] = field(default_factory=list)
    roles_by_file: bool = False
    order: tuple[str, str] | None = None
    roles: Roles | None = None
    equations: dict[str, tuple[sympy.Expr | None, sympy.Expr | None]] = field(default_factory=dict)
    lagrangian: Lagrangian | None = None
    origins: dict[str, Origin] = field(default_factory=dict)
    words: dict[str, str] = field(default_factory=dict)
    angles: set[str] = field(default_factory=set)
    units: dict[str, str] = field(default_factory=dict)

    @property
    def state_names(self) -> list[str]:
        """The valid names of (p1, p1', p2, p2'), in that order."""
        p1, v1 = self.coordinates["unactuated"]
        p2, v2 = self.coordinates["actuated"]
        return [n for n in (p1, v1, p2, v2) if n is not None]

    @property
    def coordinate_names(self) -> list[str]:
        """The valid names of (p1, p2)."""
        return [n for n in (self.coordinates["unactuated"][0], self.coordinates["actuated"][0]) if n is not None]

    @property
    def parameter_names(self) -> list[str]:
        """The parameters with a valid name, in file order."""
        return [n for n in self.parameters if n in self.symbols]

    def origin(self, node: Node, where: str) -> Origin:
        """Where a key of the synthesis came from: the file's key and its node's place.

        Parameters
        ----------
        node : Node
        where : str

        Returns
        -------
        Origin
        """
        return Origin(where, node.line, node.column)

    def named(self, names: Sequence[str]) -> dict[str, sympy.Expr]:
        """Name -> symbol for the given declared names.

        Parameters
        ----------
        names : sequence of str

        Returns
        -------
        dict of str to sympy.Expr
        """
        return {n: self.symbols[n] for n in names}


def named_reference(rd: Reading) -> str | None:
    """The coordinate the file's `reference` names (None where it gives none, or it has a problem).

    Parameters
    ----------
    rd : Reading

    Returns
    -------
    str or None
    """
    section = rd.doc.reference
    if "reference" not in rd.doc.model_fields_set or not valid(section) or len(section) != 1:
        return None
    return next(iter(section))
