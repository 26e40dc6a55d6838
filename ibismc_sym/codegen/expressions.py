"""What the code generators emit: the controller's expressions, their symbols and their CSE.

Every generator (C, Python, CasADi) starts from one `LawExpressions`, so the
three cannot drift apart.  The expressions keep the model parameters and the
gains symbolic; the generated code reads them from a parameter set at run time.

Evaluation order (the same in every backend):

1. x = q_to_x(q)                       (stage "x", in the physical state q)
2. e1..e4, sigma, b, U, u, chi', z'    (stage "law", in x, chi, z, ref, parameters, gains)

Each stage goes through `sympy.cse` once, over the joint list of its outputs,
so shared subexpressions (tan(x3), 1/b, the sigma inside sign(sigma), ...) are
computed once.
"""

from __future__ import annotations

import keyword
import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import sympy

from ..design import CHI, ETA, KAPPA, R, SIGMA, U_SYM, Z
from ..errors import IbismcError
from ..regular_form import X

# Names of the outputs of the law stage, in evaluation order.
LAW_OUTPUTS = ("e1", "e2", "e3", "e4", "sigma", "b", "U", "u", "chi1_dot", "chi2_dot", "chi3_dot", "z_dot")
# Members of the C parameter struct besides the model parameters.
STRUCT_MEMBERS = ("kappa", "eta", "u_limit", "b_min", "state_limit")
C_RESERVED = frozenset(
    ["auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
     "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
     "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef",
     "union", "unsigned", "void", "volatile", "while", "_Bool", "_Complex", "_Imaginary",
     "NAN", "INFINITY", "errno", "p", "q", "s", "ref", "out", "dt"])

# |b| below B_MIN_FRACTION * |b at rest, default parameters| is reported singular.
B_MIN_FRACTION = 1e-3
# Bound of every integrator state (chi1..chi3, z) in the generated code.
STATE_LIMIT = 1e6


class CodegenError(IbismcError):
    """The synthesis cannot be emitted as code (e.g. a parameter name the C API cannot carry)."""

    exit_status = 1


@dataclass(frozen=True)
class Stage:
    """One CSE'd block: temporaries (symbol, expr) in order, then the outputs."""

    outputs: tuple[str, ...]
    exprs: tuple[sympy.Expr, ...]  # before CSE
    temps: tuple[tuple[sympy.Symbol, sympy.Expr], ...]
    reduced: tuple[sympy.Expr, ...]  # outputs in the temporaries

    @property
    def ops_before(self) -> int:
        return int(sum(sympy.count_ops(e) for e in self.exprs))

    @property
    def ops_after(self) -> int:
        return int(sum(sympy.count_ops(v) for _, v in self.temps) + sum(sympy.count_ops(r) for r in self.reduced))


@dataclass(frozen=True)
class DomainCheck:
    index: int  # index in q
    name: str
    low: float
    high: float


@dataclass(frozen=True)
class LawExpressions:
    name: str  # C identifier, the prefix of every generated symbol
    description: str
    case: str
    switching: str
    q_symbols: tuple[sympy.Symbol, ...]  # (p1, p1', p2, p2')
    q_names: tuple[str, ...]
    param_symbols: tuple[sympy.Symbol, ...]
    param_names: tuple[str, ...]
    param_values: tuple[float, ...]
    gain_values: Mapping[str, float]  # kappa1..kappa5, eta1..eta4
    u_limit: float  # 0: none
    b_min: float
    state_limit: float
    domain: tuple[DomainCheck, ...]
    x_stage: Stage
    law_stage: Stage
    b_at_rest: float
    example_q: tuple[float, ...]  # the model's simulation.initial, in q order

    @property
    def upper(self) -> str:
        return self.name.upper()

    @property
    def flat_param_names(self) -> tuple[str, ...]:
        """The flat parameter vector (Python dicts, the CasADi `params` input), in struct order."""
        return (*self.param_names, *(f"kappa{i}" for i in range(1, 6)), *(f"eta{i}" for i in range(1, 5)),
                "u_limit", "b_min", "state_limit")

    @property
    def flat_param_defaults(self) -> tuple[float, ...]:
        return (*self.param_values, *(self.gain_values[f"kappa{i}"] for i in range(1, 6)),
                *(self.gain_values[f"eta{i}"] for i in range(1, 5)), self.u_limit, self.b_min, self.state_limit)

    def law_symbols(self) -> tuple[sympy.Symbol, ...]:
        """Every free symbol the law stage may use."""
        return (*X, *CHI, Z, *R[:5], *self.param_symbols, *KAPPA, *ETA)

    def output(self, name: str) -> sympy.Expr:
        """The law stage output `name` (before CSE), in x, chi, z, ref, parameters and gains."""
        return self.law_stage.exprs[self.law_stage.outputs.index(name)]

    def op_count(self) -> dict[str, int]:
        return {"x before cse": self.x_stage.ops_before, "x after cse": self.x_stage.ops_after,
                "law before cse": self.law_stage.ops_before, "law after cse": self.law_stage.ops_after}

    def in_q(self, expr: sympy.Expr) -> sympy.Expr:
        """expr with x replaced by q_to_x(q)."""
        return expr.xreplace(dict(zip(X, self.x_stage.exprs)))


def _tan_to_sin_cos(expr: sympy.Expr, context: Sequence[sympy.Expr]) -> sympy.Expr:
    """tan(a) -> sin(a)/cos(a) where sin(a) or cos(a) is computed anyway: one libm call less."""
    have = set()
    for e in context:
        have |= {f.args[0] for f in sympy.sympify(e).atoms(sympy.sin, sympy.cos)}

    def sec2(n):  # 1 + tan(a)**2 + rest -> cos(a)**-2 + rest
        for t in n.args:
            if t.is_Pow and t.exp == 2 and isinstance(t.base, sympy.tan) and t.base.args[0] in have:
                rest = [a for a in n.args if a is not t]
                rest.remove(sympy.S.One)
                return sympy.Add(sympy.cos(t.base.args[0]) ** -2, *rest)
        return n
    expr = expr.replace(lambda n: n.is_Add and sympy.S.One in n.args
                        and any(t.is_Pow and t.exp == 2 and isinstance(t.base, sympy.tan) for t in n.args), sec2)
    return expr.replace(lambda n: isinstance(n, sympy.tan) and n.args[0] in have,
                        lambda n: sympy.sin(n.args[0]) / sympy.cos(n.args[0]))


def _cse(outputs: Sequence[str], exprs: Sequence[sympy.Expr], prefix: str,
         named: Mapping[sympy.Symbol, int] | None = None,
         defs: Mapping[sympy.Symbol, sympy.Expr] | None = None) -> Stage:
    """CSE over the joint list.

    `named` maps a symbol to the index of the output it stands for: the law's
    sign(sigma) is written with the symbol SIGMA, and the output sigma's value
    is scheduled as a temporary right where its dependencies are ready, so
    sigma is computed once and the switching term sees exactly that value.
    """
    named = dict(named or {})
    defs = dict(defs or {})
    temps, reduced = sympy.cse([*exprs, *defs.values()], symbols=sympy.numbered_symbols(prefix, real=True),
                               optimizations="basic", order="canonical")
    temps, reduced = list(temps), list(reduced)
    for sym, value in zip(defs, reduced[len(exprs):]):
        temps.append((sym, value))
    reduced = reduced[:len(exprs)]
    for sym, index in named.items():
        temps.append((sym, reduced[index]))
        reduced[index] = sym
    return Stage(tuple(outputs), tuple(exprs), _schedule(temps), tuple(reduced))


def _schedule(temps: list[tuple[sympy.Symbol, sympy.Expr]]) -> tuple[tuple[sympy.Symbol, sympy.Expr], ...]:
    """Order the temporaries so that each comes after those it uses (stable: CSE order kept)."""
    defined = {sym for sym, _ in temps}
    done: set[sympy.Symbol] = set()
    pending = list(temps)
    order = []
    while pending:
        for i, (sym, expr) in enumerate(pending):
            if not (expr.free_symbols & defined) - done:
                order.append((sym, expr))
                done.add(sym)
                del pending[i]
                break
        else:
            raise CodegenError("cyclic temporaries in the CSE")
    return tuple(order)


E4 = sympy.Symbol("e4", real=True)  # stands for the output e4 inside sigma, U and z'


def _expand_named(expr: sympy.Expr, design) -> sympy.Expr:
    return expr.xreplace({SIGMA: E4 + Z}).xreplace({E4: design.e[3]})


def _structured_law(model, rf, design) -> tuple[list[sympy.Expr], dict[sympy.Symbol, int]]:
    """The law outputs written with the symbols e4 and sigma where the design has them.

    design.U is U0 + U1 with sigma substituted everywhere; written as
    U0(e4) - (a + kappa4 (sigma + kappa5 switch(sigma))) / b (design.py, eq. 34-36)
    the CSE computes e4 and sigma once and sign() sees exactly the output sigma.
    The structured form is checked against design.U at random points; where it
    disagrees (the design changed), the plain expressions are used.
    """
    plain_u = sympy.sympify(rf.physical_input).xreplace({U_SYM: design.U})
    plain = [*design.e, design.sigma, design.b, design.U, plain_u, *design.e[:3], design.z_dot]
    U_s = sympy.sympify(design.U0).xreplace({design.e[3]: E4}) \
        - (design.a + KAPPA[3] * (SIGMA + KAPPA[4] * design.switch)) / design.b
    structured = [*design.e, E4 + Z, design.b, U_s, sympy.sympify(rf.physical_input).xreplace({U_SYM: U_s}),
                  *design.e[:3], sympy.sympify(design.z_dot).xreplace({design.e[3]: E4})]
    if _agree([_expand_named(e, design) for e in structured], plain, model):
        return structured, {E4: LAW_OUTPUTS.index("e4"), SIGMA: LAW_OUTPUTS.index("sigma")}
    return plain, {}


def _agree(a: Sequence[sympy.Expr], b: Sequence[sympy.Expr], model, points: int = 16) -> bool:
    import numpy as np
    syms = (*X, *CHI, Z, *R[:5], *model.parameter_symbols, *KAPPA, *ETA)
    rng = np.random.default_rng(1)
    fa = sympy.lambdify(syms, list(a), modules="numpy")
    fb = sympy.lambdify(syms, list(b), modules="numpy")
    base = np.array([0.0] * (len(syms) - len(model.parameter_symbols) - 9)
                    + list(model.parameters.values()) + [model.gains[str(k)] for k in (*KAPPA, *ETA)])
    for _ in range(points):
        v = base + rng.uniform(-0.3, 0.3, size=base.shape) * np.maximum(1.0, np.abs(base)) * 0.5
        with np.errstate(all="ignore"):
            ya, yb = np.array(fa(*v), dtype=float), np.array(fb(*v), dtype=float)
        if not np.allclose(ya, yb, rtol=1e-9, atol=1e-9, equal_nan=True):
            return False
    return True


def _check_names(model) -> None:
    bad = [n for n in model.parameters if n in C_RESERVED or n in STRUCT_MEMBERS or keyword.iskeyword(n)
           or n.startswith("_")]
    if bad:
        raise CodegenError(f"parameter name(s) {', '.join(bad)} cannot be members of the C parameter "
                           f"struct (reserved: {', '.join(STRUCT_MEMBERS)} and C keywords); rename them")


def _checked_expr(expr, label: str, allowed: set) -> sympy.Expr:
    expr = sympy.sympify(expr)
    extra = expr.free_symbols - allowed
    if extra:
        raise CodegenError(f"{label} depends on {sorted(map(str, extra))}, which the generated code cannot supply")
    for node in sympy.preorder_traversal(expr):
        if isinstance(node, sympy.Function) and not isinstance(node, SUPPORTED_FUNCTIONS):
            raise CodegenError(f"{label} contains {type(node).__name__}, which the code generators do not support")
        if node.is_number and not node.is_real:
            raise CodegenError(f"{label} contains the non-real constant {node}")
    return expr


SUPPORTED_FUNCTIONS = (sympy.sin, sympy.cos, sympy.tan, sympy.asin, sympy.acos, sympy.atan, sympy.atan2,
                       sympy.sinh, sympy.cosh, sympy.tanh, sympy.asinh, sympy.acosh, sympy.atanh,
                       sympy.exp, sympy.log, sympy.Abs, sympy.sign, sympy.Max, sympy.Min)


def build(synthesis) -> LawExpressions:
    """Collect the expressions of a synthesis and run the CSE."""
    model, rf, design = synthesis.model, synthesis.regular_form, synthesis.design
    _check_names(model)
    q_syms = tuple(model.state_symbols)
    params = tuple(model.parameter_symbols)
    allowed_x = set(q_syms) | set(params)
    x_exprs = [_checked_expr(e, f"x{i + 1}(q)", allowed_x) for i, e in enumerate(rf.q_to_x)]
    allowed = set(X) | set(CHI) | {Z, SIGMA, E4} | set(R[:5]) | set(params) | set(KAPPA) | set(ETA)
    law, named = _structured_law(model, rf, design)
    law = [_checked_expr(e, name, allowed) for name, e in zip(LAW_OUTPUTS, law)]
    # One CSE over x(q) and the law: x3, x4 are the actuated coordinate and its velocity, so
    # sin(q[2]) etc. are shared; x1, x2 become temporaries the law uses by name.
    identity = {X[i]: x_exprs[i] for i in (2, 3) if x_exprs[i] in q_syms}
    law_q = [_tan_to_sin_cos(e.xreplace(identity), [*x_exprs, *law]) for e in law]
    defs = {X[i]: _tan_to_sin_cos(x_exprs[i], [*x_exprs, *law]) for i in (0, 1, 2, 3) if X[i] not in identity}
    x_stage = Stage(tuple(f"x{i}" for i in range(1, 5)), tuple(x_exprs), (),
                    tuple(identity.get(X[i], X[i]) for i in range(4)))
    law_stage = _cse(LAW_OUTPUTS, law_q, "t", named, defs)
    expanded = tuple(_expand_named(e, design) for e in law)
    law_stage = Stage(law_stage.outputs, expanded, law_stage.temps, law_stage.reduced)

    values = {**model.parameter_values(),
              **{k: model.gains[str(k)] for k in (*KAPPA, *ETA)},
              **{s: 0.0 for s in (*X, *CHI, Z, *R[:5])}}
    b0 = float(sympy.sympify(design.b).subs(values).evalf())
    if not math.isfinite(b0) or b0 == 0.0:
        raise CodegenError(f"b = {b0} at rest: the law is singular at the equilibrium")
    names = [str(s) for s in q_syms]
    domain = []
    for name, (lo, hi) in sorted(synthesis.domain.limits.items(), key=lambda kv: names.index(kv[0])
                                 if kv[0] in names else 99):
        if name in names:
            domain.append(DomainCheck(names.index(name), name, float(lo), float(hi)))
    return LawExpressions(
        name=model.name, description=model.description or "", case=design.case, switching=model.switching,
        q_symbols=q_syms, q_names=tuple(names),
        param_symbols=params, param_names=tuple(model.parameters),
        param_values=tuple(float(v) for v in model.parameters.values()),
        gain_values={k: float(v) for k, v in model.gains.items()},
        u_limit=float(model.input_limit or 0.0),
        b_min=B_MIN_FRACTION * abs(b0), state_limit=STATE_LIMIT,
        domain=tuple(domain), x_stage=x_stage, law_stage=law_stage, b_at_rest=b0,
        example_q=tuple(float(model.simulation.initial.get(n, 0.0)) for n in names))
