"""The model file: loading, validation and the checked, immutable Model it yields.

Every expression in the file is parsed by ibismc_sym.model.expressions (no eval).
Problems are collected, located by file, line and column, and raised together
as one ModelError.
"""

from __future__ import annotations

__all__ = ["Coordinate", "GAIN_NAMES", "MAX_FILE_SIZE", "Model", "RESERVED_NAMES", "Simulation",
           "load_model", "load_model_text"]

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import sympy

# Names the synthesis uses for its own symbols; a model may not declare them.
# x1..x4 may appear in a disturbance expression (regular-form state).
RESERVED_NAMES = frozenset(
    ["t", "pi", "x1", "x2", "x3", "x4", "chi1", "chi2", "chi3", "z", "sigma",
     "r0", "r1", "r2", "r3", "r4", "r5", "e1", "e2", "e3", "e4",
     "kappa1", "kappa2", "kappa3", "kappa4", "kappa5",
     "eta1", "eta2", "eta3", "eta4",
     # members of the generated parameter struct besides the model's (ibismc_sym.core.interface)
     "kappa", "eta", "u_limit", "b_min", "state_limit", "lqr_k"]
)

from ibismc_sym.core.interface import DEFAULT_SINGULAR_LAW, SINGULAR_LAWS  # noqa: E402
from ibismc_sym.core.symbols import GAIN_NAMES  # noqa: E402,F401 -- re-exported for the model's users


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
    scenarios: Any = None  # ibismc_sym.model.scenarios.Scenarios from the `scenarios` section, None: the defaults
    singular: str = DEFAULT_SINGULAR_LAW  # design.singular: the law where |b| < b_min (interface.SINGULAR_LAWS)
    sensors: Any = None  # ibismc_sym.model.sensors.Sensors from the `sensors` section, None: the exact state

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

    def parameter_values(self) -> dict[sympy.Symbol, float]:
        """The parameters as a substitution.

        Returns
        -------
        dict of sympy.Symbol to float
            Parameter symbol -> value, in file order.
        """
        return {self.symbols[n]: v for n, v in self.parameters.items()}


# ---------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------

import difflib  # noqa: E402  (the dataclasses above are kept first, as the file's API)
import keyword  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import re  # noqa: E402

import yaml  # noqa: E402
from sympy.calculus.util import continuous_domain  # noqa: E402
from yaml.constructor import SafeConstructor  # noqa: E402

from ibismc_sym.core.errors import ModelError, Problem  # noqa: E402
from ibismc_sym.model.expressions import FUNCTIONS, ExpressionError, ParsedExpression, parse_number, parse_with_calls
from ibismc_sym.model.realness import ACTUATED_SEARCH_BOUND, Range, not_real_message  # noqa: E402
from ibismc_sym.model.scenarios import CHANNELS, Disturbance, Scenarios

MAX_FILE_SIZE = 1 << 20  # bytes
MAX_YAML_DEPTH = 20  # nesting of YAML collections (the schema needs 4)
MAX_MODEL_NAME = 40

C_KEYWORDS = frozenset(
    ["auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
     "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
     "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
     "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary"]
)
# further names a model's C prefix may not be
C_COMMON_NAMES = frozenset(["main", "NULL", "NAN", "INFINITY", "errno"])
# Macros and names of the C headers the generated code includes (<math.h>, <stddef.h>, and
# glibc's math constants): a parameter becomes a struct member, which a macro would replace.
C_STANDARD_NAMES = frozenset([
    "NULL", "NAN", "INFINITY", "HUGE_VAL", "HUGE_VALF", "HUGE_VALL", "EOF", "errno", "EDOM", "ERANGE",
    "EILSEQ", "FP_NAN", "FP_INFINITE", "FP_ZERO", "FP_SUBNORMAL", "FP_NORMAL", "FP_ILOGB0", "FP_ILOGBNAN",
    "FP_FAST_FMA", "FP_FAST_FMAF", "FP_FAST_FMAL", "MATH_ERRNO", "MATH_ERREXCEPT", "math_errhandling",
    "offsetof", "assert", "isfinite", "isnan", "isinf", "isnormal", "signbit", "fpclassify", "isgreater",
    "isgreaterequal", "isless", "islessequal", "islessgreater", "isunordered", "bool", "true", "false",
    "M_E", "M_LOG2E", "M_LOG10E", "M_LN2", "M_LN10", "M_PI", "M_PI_2", "M_PI_4", "M_1_PI", "M_2_PI",
    "M_2_SQRTPI", "M_SQRT2", "M_SQRT1_2", "main", "size_t", "ptrdiff_t", "wchar_t", "max_align_t",
    "float_t", "double_t", "fabs", "fabsf", "copysign", "fmax", "fmin", "sqrtf", "powf", "pow",
])

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_STR, _INT, _FLOAT, _BOOL, _NULL, _MERGE, _MAP, _SEQ = (
    "tag:yaml.org,2002:" + kind for kind in ("str", "int", "float", "bool", "null", "merge", "map", "seq"))

TOP_REQUIRED = ("name", "coordinates", "parameters", "dynamics", "input", "design")
TOP_OPTIONAL = ("description", "definitions", "domain", "reference", "simulation", "scenarios")
DYNAMICS_KEYS = ("M11", "M12", "M21", "M22")
SWITCHING = ("sign", "sat", "tanh")
CASE_REQUIRED_GAINS = {"I": ("kappa3", "kappa4", "kappa5"),
                       "II": ("kappa1", "kappa2", "kappa3", "kappa4", "kappa5")}

_BAD = object()  # a scalar whose problem is already reported


class _Node:
    """A converted YAML node that keeps its location (1-based line and column)."""

    __slots__ = ("kind", "value", "line", "column", "plain", "keys", "tag")

    def __init__(self, kind: str, value: Any, line: int, column: int, plain: bool = False,
                 tag: str = ""):
        self.kind = kind  # "map", "seq" or "scalar"
        self.value = value  # dict[str, _Node], list[_Node] or a Python scalar
        self.line = line
        self.column = column
        self.plain = plain  # a plain scalar on one line: offsets in it are columns
        self.keys: dict[str, _Node] = {}  # for maps: the key nodes
        self.tag = tag


def _describe(node: _Node) -> str:
    if node.kind == "map":
        return "a mapping"
    if node.kind == "seq":
        return "a list"
    value = node.value
    if isinstance(value, bool):
        return "a boolean"
    if value is None:
        return "nothing (null)"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return f"the string {value!r}" if len(value) <= 40 else "a string"
    return type(value).__name__


def _suggestion(word: str, candidates) -> str:
    close = difflib.get_close_matches(word, sorted(candidates), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class _Loader:
    def __init__(self, path: str):
        self.path = path
        self.problems: list[Problem] = []
        self.constructor = SafeConstructor()
        # dotted key -> (value node, parsed expression): the calls the realness check judges
        self.parsed: dict[str, tuple[_Node, ParsedExpression]] = {}

    # --- problems ---------------------------------------------------------------
    def add(self, at: _Node | tuple[int, int] | None, where: str, message: str) -> None:
        if at is None:
            line, column = 1, 1
        elif isinstance(at, tuple):
            line, column = at
        else:
            line, column = at.line, at.column
        self.problems.append(Problem(self.path, line, column, where or "model", message))

    # --- YAML -> nodes ----------------------------------------------------------
    def compose(self, text: str) -> _Node | None:
        try:
            if not self._scan_events(text):
                return None
            root = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.YAMLError as error:
            self._yaml_error(error)
            return None
        except (RecursionError, MemoryError):
            self.add(None, "yaml", "the YAML is nested too deeply")
            return None
        if root is None:
            self.add(None, "model", "the file is empty (expected a mapping)")
            return None
        return self._convert(root, "", 1)

    def _yaml_error(self, error: yaml.YAMLError) -> None:
        mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
        at = (mark.line + 1, mark.column + 1) if mark is not None else None
        if isinstance(error, yaml.MarkedYAMLError):
            parts = [part for part in (error.context, error.problem) if part]
            message = ", ".join(parts) if parts else "invalid YAML"
        elif isinstance(error, yaml.reader.ReaderError):
            message = f"character {chr(error.character)!r} is not allowed in YAML" \
                if isinstance(error.character, int) else str(error.reason)
        else:
            message = str(error)
        self.add(at, "yaml", f"invalid YAML: {message}")

    def _scan_events(self, text: str) -> bool:
        """Refuse anchors and aliases and bound the nesting before composing (alias bombs)."""
        depth = 0
        ok = True
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            mark = event.start_mark
            at = (mark.line + 1, mark.column + 1)
            if isinstance(event, yaml.AliasEvent):
                self.add(at, "yaml", f"aliases ('*{event.anchor}') are not supported")
                ok = False
            elif getattr(event, "anchor", None) is not None:
                self.add(at, "yaml", f"anchors ('&{event.anchor}') are not supported")
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_YAML_DEPTH:
                    self.add(at, "yaml", f"the YAML is nested too deeply (more than {MAX_YAML_DEPTH} levels)")
                    return False
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
        return ok

    def _convert(self, node: yaml.Node, where: str, depth: int) -> _Node:
        line, column = node.start_mark.line + 1, node.start_mark.column + 1
        if isinstance(node, yaml.MappingNode) and node.tag != _MAP or \
                isinstance(node, yaml.SequenceNode) and node.tag != _SEQ:
            self.add((line, column), where, f"unsupported YAML value (tag {node.tag})")
            return _Node("scalar", _BAD, line, column, tag=node.tag)
        if isinstance(node, yaml.MappingNode):
            result = _Node("map", {}, line, column, tag=node.tag)
            first_lines: dict[str, int] = {}
            for key_node, value_node in node.value:
                key_at = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
                if key_node.tag == _MERGE:
                    self.add(key_at, where, "merge keys ('<<') are not supported")
                    continue
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag != _STR:
                    shown = key_node.value if isinstance(key_node, yaml.ScalarNode) else "a collection"
                    self.add(key_at, where, f"keys must be strings, got {shown!r} (quote it)"
                             if isinstance(key_node, yaml.ScalarNode) else "keys must be strings")
                    continue
                key = key_node.value
                child_where = f"{where}.{key}" if where else key
                if key in result.value:
                    self.add(key_at, child_where,
                             f"duplicate key '{key}' (first at line {first_lines[key]})")
                    continue
                first_lines[key] = key_at[0]
                result.value[key] = self._convert(value_node, child_where, depth + 1)
                result.keys[key] = _Node("scalar", key, *key_at, plain=key_node.style is None)
            return result
        if isinstance(node, yaml.SequenceNode):
            return _Node("seq", [self._convert(item, f"{where}[{index}]", depth + 1)
                                 for index, item in enumerate(node.value)], line, column, tag=node.tag)
        plain = node.style is None and node.start_mark.line == node.end_mark.line
        if node.tag == _STR:
            return _Node("scalar", node.value, line, column, plain, node.tag)
        if node.tag in (_INT, _FLOAT, _BOOL, _NULL):
            try:
                value = self.constructor.construct_object(node)
            except (yaml.YAMLError, ValueError, OverflowError):
                self.add((line, column), where, f"cannot read the value {node.value!r}")
                value = _BAD
            return _Node("scalar", value, line, column, plain, node.tag)
        self.add((line, column), where, f"unsupported YAML value (tag {node.tag})")
        return _Node("scalar", _BAD, line, column, plain, node.tag)

    # --- schema helpers -----------------------------------------------------------
    def mapping(self, node: _Node | None, where: str, required=(), optional=(),
                free: bool = False) -> dict[str, _Node] | None:
        """The entries of a mapping node; unknown and missing keys are problems."""
        if node is None:
            return None
        if node.kind != "map":
            self.add(node, where, f"expected a mapping, got {_describe(node)}")
            return None
        if not free:
            allowed = tuple(required) + tuple(optional)
            for key in node.value:
                if key not in allowed:
                    self.add(node.keys[key], f"{where}.{key}" if where else key,
                             f"unknown key '{key}'" + _suggestion(key, allowed))
            for key in required:
                if key not in node.value:
                    self.add(node, where, f"missing required key '{key}'")
        return {key: value for key, value in node.value.items()
                if free or key in tuple(required) + tuple(optional)}

    def named_entries(self, node: _Node | None, where: str, names: Sequence[str], what: str) -> dict[str, _Node]:
        """The entries of a mapping keyed by declared names; a key that is not one of them
        is a problem (`'{key}' is not a {what}`, with a suggestion)."""
        kept = {}
        for key, value in (self.mapping(node, where, free=True) or {}).items():
            if names and key not in names:
                self.add(node.keys[key], f"{where}.{key}", f"'{key}' is not a {what}" + _suggestion(key, names))
            else:
                kept[key] = value
        return kept

    def string(self, node: _Node, where: str, what: str = "a string") -> str | None:
        if node.kind == "scalar" and node.value is _BAD:
            return None
        if node.kind != "scalar" or not isinstance(node.value, str):
            self.add(node, where, f"expected {what}, got {_describe(node)}")
            return None
        return node.value

    def _located(self, node: _Node, error: ExpressionError) -> tuple[int, int]:
        return (node.line, node.column + error.offset) if node.plain else (node.line, node.column)

    def number(self, node: _Node, where: str) -> float | None:
        if node.kind == "scalar" and node.value is _BAD:
            return None
        if node.kind != "scalar":
            self.add(node, where, f"expected a number, got {_describe(node)}")
            return None
        value = node.value
        if isinstance(value, bool) or value is None:
            self.add(node, where, f"expected a number, got {_describe(node)}")
            return None
        try:
            return parse_number(value)
        except ExpressionError as error:
            self.add(self._located(node, error), where, error.message)
            return None

    def positive(self, node: _Node, where: str, strict: bool = True) -> float | None:
        value = self.number(node, where)
        if value is None:
            return None
        if value < 0 or (strict and value == 0):
            self.add(node, where, f"must be {'positive' if strict else 'non-negative'}, got {value:g}")
            return None
        return value

    def expression(self, node: _Node, where: str, names: Mapping[str, sympy.Expr]) -> sympy.Expr | None:
        if node.kind == "scalar" and node.value is _BAD:
            return None
        if node.kind != "scalar":
            self.add(node, where, f"expected an expression, got {_describe(node)}")
            return None
        if node.value is None:
            self.add(node, where, "expected an expression, got nothing (null)")
            return None
        try:
            parsed = parse_with_calls(node.value, names)
        except ExpressionError as error:
            self.add(self._located(node, error), where, error.message)
            return None
        self.parsed[where] = (node, parsed)
        return parsed.expr

    def name(self, node: _Node, where: str) -> str | None:
        """A declared name (coordinate, velocity, parameter, definition or input)."""
        text = self.string(node, where, "a name")
        if text is None:
            return None
        message = _name_problem(text)
        if message:
            self.add(node, where, message)
            return None
        return text


def _name_problem(text: str) -> str | None:
    if text.startswith("_"):
        return f"name '{text}' must not start with an underscore"
    if not _IDENTIFIER.fullmatch(text):
        return (f"'{text}' is not a valid name (letters, digits and '_', starting with a letter)")
    if keyword.iskeyword(text) or keyword.issoftkeyword(text):
        return f"name '{text}' is a Python keyword"
    if text in C_KEYWORDS:
        return f"name '{text}' is a C keyword"
    if text in FUNCTIONS:
        return f"name '{text}' is the name of a function"
    if text in RESERVED_NAMES:
        return f"name '{text}' is reserved"
    if text in C_STANDARD_NAMES:
        return f"name '{text}' is a name of the C standard library the generated code uses"
    return None


def _model_name_problem(text: str) -> str | None:
    if not _IDENTIFIER.fullmatch(text):
        return (f"'{text}' is not a valid model name (letters, digits and '_', starting with a letter;"
                " it becomes a C prefix)")
    if len(text) > MAX_MODEL_NAME:
        return f"model name is too long ({len(text)} characters, at most {MAX_MODEL_NAME})"
    if keyword.iskeyword(text) or keyword.issoftkeyword(text):
        return f"model name '{text}' is a Python keyword"
    if text in C_KEYWORDS or text in C_COMMON_NAMES:
        return f"model name '{text}' is reserved in C"
    return None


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
    shown = os.fspath(path)
    shown = shown.decode("utf-8", "replace") if isinstance(shown, bytes) else str(shown)
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_SIZE + 1)
    except OSError as error:
        raise ModelError([Problem(shown, 1, 1, "file", f"cannot read the file: {error.strerror or error}")]) from None
    if len(data) > MAX_FILE_SIZE:
        raise ModelError([Problem(shown, 1, 1, "file", f"the file is larger than {MAX_FILE_SIZE} bytes")])
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise ModelError([Problem(shown, line, column, "file",
                                  f"the file is not UTF-8 (byte {error.start})")]) from None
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
    loader = _Loader(path)
    if len(text.encode("utf-8", "surrogatepass")) > MAX_FILE_SIZE:
        loader.add(None, "file", f"the file is larger than {MAX_FILE_SIZE} bytes")
        raise ModelError(loader.problems)
    root = loader.compose(text)
    model = _build(loader, root) if root is not None else None
    if loader.problems or model is None:
        if not loader.problems:  # pragma: no cover - defensive
            loader.add(None, "model", "invalid model")
        problems = sorted(loader.problems, key=lambda p: (p.line, p.column))
        raise ModelError(problems)
    return model


# ---------------------------------------------------------------------------------------
# Building the Model, one reader per section of the file
# ---------------------------------------------------------------------------------------
# The readers run in the order of _SECTIONS. That order is part of the behaviour: problems
# at the same line and column keep the order in which they were found, and later sections
# need the names earlier ones declared (definitions see coordinates and parameters, the
# reference needs the case, ...).


@dataclass(frozen=True)
class _Declared:
    """A name the file declares, with the node and key path to report a clash at."""

    name: str
    category: str  # the section: "coordinates", "parameters", "definitions" or "input"
    node: _Node
    where: str


@dataclass
class _Draft:
    """The parts of the Model read so far; None where a part is missing or invalid.

    A reader that finds a problem reports it through the loader and leaves its part None
    (or at its default), so later readers still run and report their own problems.
    """

    top: dict[str, _Node]  # the top-level entries
    name: str | None = None
    description: str = ""
    declared: list[_Declared] = field(default_factory=list)
    # role ("unactuated", "actuated") -> (coordinate name, velocity name)
    coordinates: dict[str, tuple[str | None, str | None]] = field(default_factory=dict)
    parameters: dict[str, float | None] = field(default_factory=dict)
    definition_nodes: dict[str, _Node] = field(default_factory=dict)
    input_section: dict[str, _Node] | None = None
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
    switching: str = "sign"
    boundary_layer: float | None = None
    singular: str = DEFAULT_SINGULAR_LAW
    reference_coordinate: str | None = None
    reference: sympy.Expr | None = sympy.Integer(0)
    initial: dict[str, float] = field(default_factory=dict)
    duration: float | None = 10.0
    period: float | None = 1e-3
    disturbance: dict[str, sympy.Expr] = field(default_factory=dict)
    scenarios: Any = None
    reference_node: Any = None
    reference_where: str = "reference"
    not_real: set[str] = field(default_factory=set)  # the keys refused by the realness check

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

    def named(self, names: Sequence[str]) -> dict[str, sympy.Expr]:
        """Name -> symbol for the given declared names."""
        return {n: self.symbols[n] for n in names}


def _read_name(ld: _Loader, draft: _Draft) -> None:
    """Read `name` (a model name, the C prefix) and the optional `description`.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``name`` (None when invalid) and ``description`` ("" when absent or null).
    """
    top = draft.top
    if "name" in top:
        draft.name = ld.string(top["name"], "name", "a name")
        if draft.name is not None:
            message = _model_name_problem(draft.name)
            if message:
                ld.add(top["name"], "name", message)
                draft.name = None
    if "description" in top and top["description"].value is not None:
        draft.description = ld.string(top["description"], "description") or ""


def _read_coordinates(ld: _Loader, draft: _Draft) -> None:
    """Read `coordinates`: the unactuated (p1) and actuated (p2) name and velocity.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``coordinates`` (every role, names None when invalid) and the declared names.
    """
    section = ld.mapping(draft.top.get("coordinates"), "coordinates", ("unactuated", "actuated"))
    for role in ("unactuated", "actuated"):
        entry = ld.mapping((section or {}).get(role), f"coordinates.{role}", ("name", "velocity"))
        got: list[str | None] = [None, None]
        for index, key in enumerate(("name", "velocity")):
            if entry and key in entry:
                where = f"coordinates.{role}.{key}"
                got[index] = ld.name(entry[key], where)
                if got[index] is not None:
                    draft.declared.append(_Declared(got[index], "coordinates", entry[key], where))
        draft.coordinates[role] = (got[0], got[1])


def _read_parameters(ld: _Loader, draft: _Draft) -> None:
    """Read `parameters`: name -> number, in file order.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``parameters`` (values None when invalid) and the declared names.
    """
    section = ld.mapping(draft.top.get("parameters"), "parameters", free=True)
    for key, node in (section or {}).items():
        where = f"parameters.{key}"
        if ld.name(node_key := _key_node(draft.top["parameters"], key), where) is not None:
            draft.declared.append(_Declared(key, "parameters", node_key, where))
        draft.parameters[key] = ld.number(node, where)


def _declare_definitions(ld: _Loader, draft: _Draft) -> None:
    """Declare the names of the optional `definitions`; their expressions are read later.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``definition_nodes`` and the declared names.
    """
    if "definitions" not in draft.top:
        return
    section = ld.mapping(draft.top["definitions"], "definitions", free=True)
    for key, node in (section or {}).items():
        where = f"definitions.{key}"
        if ld.name(node_key := _key_node(draft.top["definitions"], key), where) is not None:
            draft.declared.append(_Declared(key, "definitions", node_key, where))
        draft.definition_nodes[key] = node


def _declare_inputs(ld: _Loader, draft: _Draft) -> None:
    """Read the keys of `input` and declare the transformed (U) and physical (u) input names.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``input_section``, ``inputs`` and the declared names.
    """
    draft.input_section = ld.mapping(draft.top.get("input"), "input", ("transformed", "physical", "u"), ("limit",))
    for key in ("transformed", "physical"):
        if draft.input_section and key in draft.input_section:
            where = f"input.{key}"
            draft.inputs[key] = ld.name(draft.input_section[key], where)
            if draft.inputs[key] is not None:
                draft.declared.append(_Declared(draft.inputs[key], "input", draft.input_section[key], where))


def _check_unique_names(ld: _Loader, draft: _Draft) -> None:
    """Report every name declared twice, at its second declaration.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Its ``declared`` names are checked.
    """
    seen: dict[str, str] = {}
    for item in draft.declared:
        first = seen.get(item.name)
        if first is None:
            seen[item.name] = item.category
        elif first == item.category:
            ld.add(item.node, item.where, f"name '{item.name}' is declared twice in {item.category}")
        else:
            ld.add(item.node, item.where, f"name '{item.name}' is declared twice: {first} and {item.category}")


def _check_generated_names(ld: _Loader, draft: _Draft) -> None:
    """Refuse a declared name that starts like the generated identifiers (`<name>_*`, `<NAME>_*`).

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Its ``name`` and ``declared`` are read already.
    """
    if not draft.name:
        return
    prefix = draft.name.lower() + "_"
    for d in draft.declared:
        if d.name.lower().startswith(prefix):
            ld.add(d.node, d.where, f"name '{d.name}' starts like the generated C identifiers "
                   f"({draft.name}_*, {draft.name.upper()}_*); rename it")


def _make_symbols(ld: _Loader, draft: _Draft) -> None:
    """One real Symbol per declared name (definitions are expanded, not symbols) and t.

    Parameters
    ----------
    ld : _Loader
        Unused; every reader takes it.
    draft : _Draft
        Receives ``symbols``.
    """
    for item in draft.declared:
        if item.category != "definitions" and item.name not in draft.symbols:
            draft.symbols[item.name] = sympy.Symbol(item.name, real=True)
    draft.symbols["t"] = sympy.Symbol("t", real=True)


def _read_definitions(ld: _Loader, draft: _Draft) -> None:
    """Parse the definitions in order, each expanded in terms of the earlier ones.

    A later definition used early is reported as such rather than as an unknown name.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``definitions`` and ``with_definitions``.
    """
    base = draft.named(draft.state_names + draft.parameter_names)
    expanded: dict[str, sympy.Expr] = {}
    order = list(draft.definition_nodes)
    for index, (key, node) in enumerate(draft.definition_nodes.items()):
        before = len(ld.problems)
        value = ld.expression(node, f"definitions.{key}", {**base, **expanded})
        _reword_forward_uses(ld, before, order[index:])
        if value is None:
            value = sympy.Symbol(key, real=True)  # placeholder; problems are reported anyway
        else:
            draft.definitions[key] = value
        expanded[key] = value
    draft.with_definitions = {**base, **expanded}


def _reword_forward_uses(ld: _Loader, since: int, later: Sequence[str]) -> None:
    """Say 'used before it is defined' for the unknown names, since problem `since`, that are
    this or a later definition.

    Parameters
    ----------
    ld : _Loader
        Its problems from index `since` on are reworded in place.
    since : int
        Index of the first problem of the definition just parsed.
    later : sequence of str
        The definition just parsed and every one after it.
    """
    for name in later:
        for position, problem in enumerate(ld.problems[since:], start=since):
            if problem.message.startswith(f"unknown name '{name}'"):
                ld.problems[position] = Problem(
                    problem.file, problem.line, problem.column, problem.where,
                    f"'{name}' is used before it is defined (definitions are evaluated in order)")


def _read_dynamics(ld: _Loader, draft: _Draft) -> None:
    """Read `dynamics`: M11, M12, M21, M22 (paper eq. 2), free of the inputs.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``dynamics`` (every key; None when missing or invalid).
    """
    U_name, u_name = draft.inputs["transformed"], draft.inputs["physical"]
    # the inputs are known names here so that using one says so, not "unknown name"
    names = {**draft.with_definitions, **draft.named([n for n in (U_name, u_name) if n is not None])}
    section = ld.mapping(draft.top.get("dynamics"), "dynamics", DYNAMICS_KEYS)
    for key in DYNAMICS_KEYS:
        draft.dynamics[key] = None
        if section and key in section:
            where = f"dynamics.{key}"
            value = ld.expression(section[key], where, dict(names))
            if value is not None:
                for role, input_name in (("transformed", U_name), ("physical", u_name)):
                    if input_name is not None and draft.symbols[input_name] in value.free_symbols:
                        ld.add(section[key], where, f"the {role} input '{input_name}' must not appear in the dynamics")
                        value = None
                        break
            draft.dynamics[key] = value


def _read_input(ld: _Loader, draft: _Draft) -> None:
    """Read `input.u` (u as an expression of U and the state) and the optional `input.limit`.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``u_expr`` and ``limit``.
    """
    section = draft.input_section
    if not section:
        return
    if "u" in section:
        draft.u_expr = _input_expression(ld, draft, section["u"])
    if "limit" in section:
        draft.limit = ld.positive(section["limit"], "input.limit")


def _input_expression(ld: _Loader, draft: _Draft, node: _Node) -> sympy.Expr | None:
    """The physical input's expression: it must use U and must not use u itself.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        The names read so far.
    node : _Node
        The `input.u` node.

    Returns
    -------
    sympy.Expr or None
        The expression, None when it is invalid.
    """
    U_name, u_name = draft.inputs["transformed"], draft.inputs["physical"]
    names = {**draft.with_definitions, **draft.named([n for n in (U_name, u_name) if n is not None])}
    value = ld.expression(node, "input.u", names)
    if value is None:
        return None
    if u_name is not None and draft.symbols[u_name] in value.free_symbols:
        ld.add(node, "input.u", f"the physical input '{u_name}' must not appear in its own expression")
        return None
    if U_name is not None and draft.symbols[U_name] not in value.free_symbols:
        ld.add(node, "input.u", f"the physical input must depend on the transformed input '{U_name}'")
        return None
    return value


def _read_domain(ld: _Loader, draft: _Draft) -> None:
    """Read the optional `domain`: coordinate or velocity -> [low, high] with low < high.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``domain`` (the valid entries).
    """
    if "domain" not in draft.top:
        return
    entries = ld.named_entries(draft.top["domain"], "domain", draft.state_names, "coordinate or velocity")
    for key, node in entries.items():
        where = f"domain.{key}"
        if node.kind != "seq" or len(node.value) != 2:
            ld.add(node, where, f"expected [low, high], got {_describe(node)}"
                   if node.kind != "seq" else f"expected [low, high], got {len(node.value)} items")
            continue
        low = ld.number(node.value[0], f"{where}[0]")
        high = ld.number(node.value[1], f"{where}[1]")
        if low is None or high is None:
            continue
        if not low < high:
            ld.add(node, where, f"the low bound must be below the high bound, got [{low:g}, {high:g}]")
        else:
            draft.domain[key] = (low, high)


def _read_design(ld: _Loader, draft: _Draft) -> None:
    """Read `design`: the case, the gains, the switching function and its boundary layer.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``case``, ``gains``, ``switching`` and ``boundary_layer``.
    """
    section = ld.mapping(draft.top.get("design"), "design", ("case", "gains"),
                         ("switching", "boundary_layer", "singular"))
    if not section:
        return
    if "case" in section:
        draft.case = _design_case(ld, section["case"])
    if "gains" in section:
        draft.gains = _design_gains(ld, section["gains"], draft.case)
    _design_switching(ld, draft, section)
    if "singular" in section:
        _design_singular(ld, draft, section["singular"])


def _design_singular(ld: _Loader, draft: _Draft, node: _Node) -> None:
    """`design.singular`: what the controller does where |b| < b_min (zero, floor or lqr).

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``singular``.
    node : _Node
        The `design.singular` node.
    """
    value = ld.string(node, "design.singular")
    if value is None:
        return
    if value not in SINGULAR_LAWS:
        ld.add(node, "design.singular",
               f"singular must be {', '.join(SINGULAR_LAWS[:-1])} or {SINGULAR_LAWS[-1]}, got {value!r}"
               + _suggestion(value, SINGULAR_LAWS))
    else:
        draft.singular = value


def _design_case(ld: _Loader, node: _Node) -> str | None:
    """`design.case`: "I" or "II".

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    node : _Node
        The `design.case` node.

    Returns
    -------
    str or None
        The case, None when invalid.
    """
    if node.kind == "scalar" and node.value in ("I", "II") and isinstance(node.value, str):
        return node.value
    if not (node.kind == "scalar" and node.value is _BAD):
        ld.add(node, "design.case", f"expected 'I' or 'II', got {_describe(node)}")
    return None


def _design_gains(ld: _Loader, node: _Node, case: str | None) -> dict[str, float]:
    """`design.gains`: the kappas the case needs (positive) and optional etas (non-negative).

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    node : _Node
        The `design.gains` node.
    case : str or None
        The design case; None (invalid or missing) requires no gain.

    Returns
    -------
    dict of str to float
        Every name of GAIN_NAMES (absent or invalid ones 0), or empty when the node is not a mapping.
    """
    required = CASE_REQUIRED_GAINS.get(case, ()) if case else ()
    entries = ld.mapping(node, "design.gains", required, tuple(g for g in GAIN_NAMES if g not in required))
    gains: dict[str, float] = {}
    if entries is None:
        return gains
    for gain in GAIN_NAMES:
        gains[gain] = 0.0
        if gain in entries:
            value = ld.positive(entries[gain], f"design.gains.{gain}", strict=gain.startswith("kappa"))
            if value is not None:
                gains[gain] = value
    return gains


def _design_switching(ld: _Loader, draft: _Draft, section: dict[str, _Node]) -> None:
    """`design.switching` (default sign) and `design.boundary_layer`, which sat and tanh need.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``switching`` and ``boundary_layer``.
    section : dict of str to _Node
        The entries of `design`.
    """
    known = True
    if "switching" in section:
        value = ld.string(section["switching"], "design.switching")
        known = value in SWITCHING
        if value is not None and not known:
            ld.add(section["switching"], "design.switching",
                   f"switching must be sign, sat or tanh, got {value!r}" + _suggestion(value, SWITCHING))
        elif known:
            draft.switching = value
    if not known:
        return  # whether boundary_layer belongs depends on the switching
    if draft.switching in ("sat", "tanh"):
        if "boundary_layer" in section:
            draft.boundary_layer = ld.positive(section["boundary_layer"], "design.boundary_layer")
        else:
            ld.add(draft.top["design"], "design",
                   f"missing required key 'boundary_layer' (needed with switching {draft.switching})")
    elif "boundary_layer" in section:
        ld.add(section["boundary_layer"], "design.boundary_layer",
               "boundary_layer is only used with switching sat or tanh")


def _read_reference(ld: _Loader, draft: _Draft) -> None:
    """Read the optional `reference`: {coordinate: expression of t and parameters}, default 0.

    Case II tracks the unactuated coordinate, case I the actuated one.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``reference_coordinate`` (None without a valid case) and ``reference``.
    """
    p1, p2 = draft.coordinates["unactuated"][0], draft.coordinates["actuated"][0]
    case = draft.case
    draft.reference_coordinate = (p1 if case == "II" else p2) if case else None
    if "reference" not in draft.top:
        return
    node = draft.top["reference"]
    section = ld.mapping(node, "reference", free=True)
    if section is None:
        return
    if len(section) != 1:
        ld.add(node, "reference", f"expected exactly one key (the reference coordinate), got {len(section)}")
        return
    (key, value_node), = section.items()
    where = f"reference.{key}"
    coordinates = draft.coordinate_names
    if coordinates and key not in coordinates:
        ld.add(_key_node(node, key), where, f"'{key}' is not a coordinate" + _suggestion(key, coordinates))
    elif case and draft.reference_coordinate is not None and key != draft.reference_coordinate:
        role = "unactuated" if case == "II" else "actuated"
        ld.add(_key_node(node, key), where,
               f"for case {case} the reference applies to the {role} coordinate "
               f"'{draft.reference_coordinate}', not '{key}'")
    names = draft.named(draft.parameter_names + ["t"])
    draft.reference = ld.expression(value_node, where, names)
    draft.reference_node, draft.reference_where = value_node, where


def _read_simulation(ld: _Loader, draft: _Draft) -> None:
    """Read the optional `simulation`: initial state, duration, controller period, disturbance.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``initial`` (every state name, default 0), ``duration``, ``period`` and
        ``disturbance``.
    """
    draft.initial = {n: 0.0 for n in draft.state_names}
    if "simulation" not in draft.top:
        return
    section = ld.mapping(draft.top["simulation"], "simulation", (),
                         ("initial", "duration", "controller_period", "disturbance"))
    if not section:
        return
    if "initial" in section:
        _simulation_initial(ld, draft, section["initial"])
    if "duration" in section:
        draft.duration = ld.positive(section["duration"], "simulation.duration")
    if "controller_period" in section:
        _simulation_period(ld, draft, section["controller_period"])
    if "disturbance" in section:
        _simulation_disturbance(ld, draft, section["disturbance"])


def _simulation_initial(ld: _Loader, draft: _Draft, node: _Node) -> None:
    """`simulation.initial`: coordinate or velocity -> number.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Its ``initial`` is updated with the valid entries.
    node : _Node
        The `simulation.initial` node.
    """
    entries = ld.named_entries(node, "simulation.initial", draft.state_names, "coordinate or velocity")
    for key, value_node in entries.items():
        value = ld.number(value_node, f"simulation.initial.{key}")
        if value is not None:
            draft.initial[key] = value


def _simulation_period(ld: _Loader, draft: _Draft, node: _Node) -> None:
    """`simulation.controller_period`: positive and no longer than the duration.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``period``; its ``duration`` is read already.
    node : _Node
        The `simulation.controller_period` node.
    """
    draft.period = period = ld.positive(node, "simulation.controller_period")
    duration = draft.duration
    if period is not None and duration is not None and period > duration:
        ld.add(node, "simulation.controller_period",
               f"the controller period ({period:g}) is longer than the duration ({duration:g})")


def _simulation_disturbance(ld: _Loader, draft: _Draft, node: _Node) -> None:
    """`simulation.disturbance`: coordinate -> expression of x1..x4, the state, parameters and t.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``disturbance`` (the valid entries).
    node : _Node
        The `simulation.disturbance` node.
    """
    entries = ld.named_entries(node, "simulation.disturbance", draft.coordinate_names, "coordinate")
    names: dict[str, sympy.Expr] = {f"x{i}": sympy.Symbol(f"x{i}", real=True) for i in range(1, 5)}
    names.update(draft.named(draft.state_names + draft.parameter_names + ["t"]))
    for key, value_node in entries.items():
        value = ld.expression(value_node, f"simulation.disturbance.{key}", names)
        if value is not None:
            draft.disturbance[key] = value


# A run is at most this many samples times state values (the simulation's memory and time).
MAX_SIMULATION_SAMPLES = 2_000_000


def _check_simulation_size(ld: _Loader, draft: _Draft) -> None:
    """Refuse a simulation too long for its controller period (memory and time are bounded).

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Its ``duration`` and ``period`` are read already.
    """
    if draft.duration is None or draft.period is None or "simulation" not in draft.top:
        return
    samples = draft.duration / draft.period
    if samples > MAX_SIMULATION_SAMPLES:
        section = draft.top["simulation"]
        node = section.value.get("controller_period") or section.value.get("duration") or section
        ld.add(node, "simulation",
               f"duration / controller_period = {samples:.3g} samples is more than the "
               f"{MAX_SIMULATION_SAMPLES:,} a run may have (too large): shorten the run or lengthen the period")


REFERENCE_SAMPLES = 401  # points of [0, duration] at which the reference and its derivatives are checked


def _continuous_domain(expr: sympy.Expr, t: sympy.Symbol, run: sympy.Interval) -> sympy.Set | None:
    """Where on the run the reference is continuous: a pole between the samples (tan(t) at pi/2) is
    found by sympy, not by sampling; None where sympy cannot tell."""
    try:
        return continuous_domain(expr, t, run)
    except (NotImplementedError, ValueError, TypeError):
        return None


def _check_reference(ld: _Loader, draft: _Draft) -> None:
    """Refuse a reference that is not smooth, or not finite with its derivatives, on [0, duration].

    The design uses r and its first four derivatives (docs/method.md, section 3); each is
    evaluated at `REFERENCE_SAMPLES` points of the run.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Its ``reference``, ``parameters`` and ``duration`` are read already.
    """
    r, node = draft.reference, draft.reference_node
    if node is None or r is None or draft.duration is None or any(v is None for v in draft.parameters.values()):
        return
    if draft.reference_where in draft.not_real:  # said already, with the call and where
        return
    t = draft.symbols.get("t") or sympy.Symbol("t", real=True)
    values = {draft.symbols[n]: v for n, v in draft.parameters.items() if n in draft.symbols}
    chain = [sympy.sympify(r).xreplace(values)]
    for _ in range(4):
        chain.append(sympy.diff(chain[-1], t))
    rough = (sympy.Abs, sympy.sign, sympy.Heaviside, sympy.DiracDelta, sympy.Piecewise, sympy.Max, sympy.Min,
             sympy.floor, sympy.ceiling)
    for k, expr in enumerate(chain):
        if expr.has(*rough) or expr.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            ld.add(node, draft.reference_where, f"the reference is not smooth: its derivative of order {k} "
                   f"is {expr}; the design needs r and its first four derivatives")
            return
    run = sympy.Interval(0, draft.duration)
    domain = run if not chain[0].has(t) else _continuous_domain(chain[0], t, run)
    if domain is not None and domain != run:
        gap = run - domain
        ld.add(node, draft.reference_where, f"the reference is not defined or not continuous on all of the run "
               f"[0, {draft.duration:g}]: it is not at {gap}")
        return
    f = sympy.lambdify(t, chain, modules="math")
    for i in range(REFERENCE_SAMPLES):
        at = draft.duration * i / (REFERENCE_SAMPLES - 1)
        try:
            vals = [float(v) for v in f(at)]
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            vals = [math.nan]
        if not all(math.isfinite(v) for v in vals):
            ld.add(node, draft.reference_where, f"the reference or one of its first four derivatives is not "
                   f"finite at t = {at:g} s, inside the run [0, {draft.duration:g}]")
            return


def _state_ranges(draft: _Draft) -> dict[str, Range]:
    """Where each coordinate and velocity ranges for the realness check.

    The domain's interval where it gives one.  An actuated coordinate it does not bound gets
    its interval found within +-ACTUATED_SEARCH_BOUND, so that is where it ranges; anything
    else it does not bound is a physical state that can take any value.

    Parameters
    ----------
    draft : _Draft
        Its coordinates and ``domain`` are read already.

    Returns
    -------
    dict of str to Range
        Every valid coordinate and velocity name.
    """
    p2 = draft.coordinates["actuated"][0]
    ranges = {}
    for name in draft.state_names:
        if name in draft.domain:
            ranges[name] = Range(*draft.domain[name], "the domain")
        elif name == p2:
            ranges[name] = Range(-ACTUATED_SEARCH_BOUND, ACTUATED_SEARCH_BOUND,
                                 "inside {}, where the interval of the actuated coordinate is searched "
                                 "(the domain does not bound it)")
        else:
            ranges[name] = Range(-math.inf, math.inf, "")
    return ranges


def _used_definitions(ld: _Loader, wheres: Sequence[str]) -> set[str]:
    """The definitions the expressions at `wheres` use, directly or through other definitions.

    Parameters
    ----------
    ld : _Loader
        Its ``parsed`` expressions give the names each uses.
    wheres : sequence of str
        Dotted keys of parsed expressions.

    Returns
    -------
    set of str
        Dotted keys (``definitions.<name>``) of the definitions used.
    """
    used: set[str] = set()
    todo = [w for w in wheres if w in ld.parsed]
    while todo:
        for name in ld.parsed[todo.pop()][1].names:
            key = f"definitions.{name}"
            if key in ld.parsed and key not in used:
                used.add(key)
                todo.append(key)
    return used


def _check_real(ld: _Loader, draft: _Draft) -> None:
    """Refuse an expression that is not real somewhere it is evaluated, at the call, in seconds.

    sqrt, log, asin, acos, acosh, atanh and powers with an exponent that is not an integer are
    checked in every expression that reaches the plant (the dynamics, input.u, the definitions
    they use, the disturbance) on the domain, and in the reference on the run [0, duration]:
    a call is refused where `ibismc_sym.model.realness.not_real_message` finds a point at which its
    argument is out of range.  sympy would otherwise spend the symbolic stages' whole budget
    on the sign of such an argument before anything fails.

    Parameters
    ----------
    ld : _Loader
        Its ``parsed`` expressions are checked; problems go to it.
    draft : _Draft
        The parameters, domain, duration and the accepted expressions; receives ``not_real``.
    """
    values = {draft.symbols[n]: sympy.Rational(repr(v)) for n, v in draft.parameters.items()
              if v is not None and n in draft.symbols}
    by_name = _state_ranges(draft)
    state = {draft.symbols[n]: r for n, r in by_name.items()}
    U_name = draft.inputs["transformed"]
    if U_name is not None and U_name in draft.symbols:
        state[draft.symbols[U_name]] = Range(-math.inf, math.inf, "")
    run = {draft.symbols["t"]: Range(0.0, draft.duration, "the run")} if draft.duration is not None else {}
    p1, v1 = draft.coordinates["unactuated"]
    p2, v2 = draft.coordinates["actuated"]
    # x1..x4 are p1 - G(p2), p1' - G'(p2) p2', p2, p2'.  G is derived later; x1, x2 take the ranges
    # of p1, p1', which they equal where p2 = p2' = 0 (G(0) = 0)
    regular = {sympy.Symbol(f"x{i}", real=True): by_name.get(n, Range(-math.inf, math.inf, ""))
               for i, n in enumerate((p1, v1, p2, v2), start=1) if n is not None}
    plant = [f"dynamics.{k}" for k, v in draft.dynamics.items() if v is not None]
    plant += ["input.u"] if draft.u_expr is not None else []
    used = _used_definitions(ld, plant)
    checked: dict[str, dict[sympy.Symbol, Range]] = {where: state for where in plant + sorted(used)}
    if draft.reference is not None and draft.reference_node is not None:
        checked[draft.reference_where] = run
    for key in draft.disturbance:
        checked[f"simulation.disturbance.{key}"] = {**state, **regular, **run}
    for where, ranges in checked.items():
        if where not in ld.parsed:
            continue
        node, parsed = ld.parsed[where]
        for call in parsed.calls:
            message = not_real_message(call, values, ranges)
            if message:
                ld.add(ld._located(node, ExpressionError(message, call.offset)), where, message)
                draft.not_real.add(where)
    for where in checked:  # what sympy itself made complex, unless a call above explains it
        if where not in ld.parsed or where in draft.not_real or _used_definitions(ld, [where]) & draft.not_real:
            continue
        node, parsed = ld.parsed[where]
        if parsed.expr.has(sympy.I):
            shown = str(parsed.expr)
            shown = shown if len(shown) <= 120 else shown[:117] + "..."
            ld.add(node, where, f"the expression is not real: sympy evaluates it to {shown}")
            draft.not_real.add(where)


_SCENARIO_KEYS = ("box", "count", "uncertainty", "default_uncertainty", "draws", "rates", "disturbances",
                  "noise", "velocity_tau", "seed", "bands", "duration")


def _read_scenarios(ld: _Loader, draft: _Draft) -> None:
    """Read the optional `scenarios` section (what tune and robustness judge a controller on).

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    draft : _Draft
        Receives ``scenarios`` (a `ibismc_sym.model.scenarios.Scenarios`, defaults where absent).
    """
    if "scenarios" not in draft.top:
        return
    sec = ld.mapping(draft.top["scenarios"], "scenarios", (), _SCENARIO_KEYS)
    if not sec:
        return
    values: dict[str, Any] = {}
    if "box" in sec:
        box = {}
        for key, node in ld.named_entries(sec["box"], "scenarios.box", draft.state_names,
                                          "coordinate or velocity").items():
            pair = _number_pair(ld, node, f"scenarios.box.{key}")
            if pair is not None:
                box[key] = pair
        values["box"] = box
    for key, kind in (("count", "int"), ("draws", "int"), ("seed", "int")):
        if key in sec:
            values[key] = _count(ld, sec[key], f"scenarios.{key}")
    for key in ("default_uncertainty", "velocity_tau"):
        if key in sec:
            values[key] = ld.positive(sec[key], f"scenarios.{key}", strict=False)
    if "duration" in sec:
        values["duration"] = ld.positive(sec["duration"], "scenarios.duration")
    for key, names, what in (("uncertainty", draft.parameter_names, "parameter"),
                             ("noise", draft.coordinate_names, "coordinate"),
                             ("bands", draft.state_names, "coordinate or velocity")):
        if key in sec:
            entries = ld.named_entries(sec[key], f"scenarios.{key}", names, what)
            values[key] = {k: ld.positive(v, f"scenarios.{key}.{k}", strict=(key == "bands"))
                           for k, v in entries.items()}
    if "rates" in sec:
        node = sec["rates"]
        if node.kind != "seq":
            ld.add(node, "scenarios.rates", "expected a list of controller rates in Hz, e.g. [1000, 100]")
        else:
            values["rates"] = tuple(ld.positive(n, f"scenarios.rates[{i}]") for i, n in enumerate(node.value))
    if "disturbances" in sec:
        node = sec["disturbances"]
        if node.kind != "seq":
            ld.add(node, "scenarios.disturbances",
                   "expected a list of {channel: unactuated|actuated|matched, value: number, at: time}")
        else:
            found = []
            for i, item in enumerate(node.value):
                where = f"scenarios.disturbances[{i}]"
                d = ld.mapping(item, where, ("channel", "value"), ("at",))
                if not d:
                    continue
                channel = ld.string(d["channel"], f"{where}.channel")
                if channel is not None and channel not in CHANNELS:
                    ld.add(d["channel"], f"{where}.channel",
                           f"unknown channel {channel!r} (choose from {', '.join(CHANNELS)})")
                    channel = None
                value = ld.number(d["value"], f"{where}.value")
                at = ld.positive(d["at"], f"{where}.at", strict=False) if "at" in d else 0.0
                if channel is not None and value is not None and at is not None:
                    found.append(Disturbance(channel, value, at))
            values["disturbances"] = tuple(found)
    bad = any(v is None for v in values.values()) or any(
        isinstance(v, (dict, tuple)) and any(x is None for x in (v.values() if isinstance(v, dict) else v))
        for v in values.values())
    if not bad:
        draft.scenarios = Scenarios(**values)


def _number_pair(ld: _Loader, node: _Node, where: str) -> tuple[float, float] | None:
    """[low, high] with low <= high."""
    if node.kind != "seq" or len(node.value) != 2:
        ld.add(node, where, "expected [low, high]")
        return None
    lo, hi = (ld.number(n, where) for n in node.value)
    if lo is None or hi is None:
        return None
    if lo > hi:
        ld.add(node, where, f"low {lo:g} is above high {hi:g}")
        return None
    return lo, hi


def _count(ld: _Loader, node: _Node, where: str) -> int | None:
    """A whole number >= 0 (a count or a seed)."""
    value = ld.number(node, where)
    if value is None:
        return None
    if value < 0 or value != int(value) or value > 1_000_000:
        ld.add(node, where, f"expected a whole number from 0 to 1000000, not {value:g}")
        return None
    return int(value)


_Reader = Callable[[_Loader, _Draft], None]

# In the order they must run (see the comment at the top of this part).
_SECTIONS: tuple[_Reader, ...] = (
    _read_name, _read_coordinates, _read_parameters, _declare_definitions, _declare_inputs,
    _check_unique_names, _check_generated_names, _make_symbols, _read_definitions, _read_dynamics, _read_input,
    _read_domain, _read_design, _read_reference, _read_simulation, _check_simulation_size, _check_real,
    _check_reference, _read_scenarios,
)


def _build(ld: _Loader, root: _Node) -> Model | None:
    """Read every section of the file and assemble the Model.

    Parameters
    ----------
    ld : _Loader
        Collects the problems.
    root : _Node
        The file's root node.

    Returns
    -------
    Model or None
        The model, None when any problem was found.
    """
    top = ld.mapping(root, "", TOP_REQUIRED, TOP_OPTIONAL)
    if top is None:
        return None
    draft = _Draft(top)
    for read in _SECTIONS:
        read(ld, draft)
    if ld.problems:
        return None
    return _assemble(ld.path, draft)


def _assemble(path: str, d: _Draft) -> Model:
    """The Model of a draft in which every section was read without a problem.

    Parameters
    ----------
    path : str
        The file's path, as shown in messages.
    d : _Draft
        The complete draft.

    Returns
    -------
    Model
        The validated model.
    """
    (p1, v1), (p2, v2) = d.coordinates["unactuated"], d.coordinates["actuated"]
    U_name, u_name = d.inputs["transformed"], d.inputs["physical"]
    assert d.name is not None and d.case is not None and d.u_expr is not None
    assert None not in (p1, v1, p2, v2, U_name, u_name, d.reference_coordinate, d.reference,
                        d.duration, d.period)
    return Model(
        path=path,
        name=d.name,
        description=d.description,
        unactuated=Coordinate(p1, v1),
        actuated=Coordinate(p2, v2),
        parameters={n: float(v) for n, v in d.parameters.items()},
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
        switching=d.switching,
        boundary_layer=d.boundary_layer,
        reference_coordinate=d.reference_coordinate,
        reference=d.reference,
        simulation=Simulation(initial=d.initial, duration=d.duration, controller_period=d.period,
                              disturbance=d.disturbance),
        scenarios=d.scenarios,
        singular=d.singular,
    )


def _key_node(mapping: _Node, key: str) -> _Node:
    """The node of `key` itself (not its value) in a mapping node, to locate a bad key."""
    return mapping.keys[key]
