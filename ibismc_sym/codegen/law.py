"""What the code generators emit: the controller's expressions, their symbols and their CSE.

Every generator (C, Python, CasADi) starts from one `LawExpressions`, so the
three cannot drift apart.  The expressions keep the model parameters and the
gains symbolic; the generated code reads them from a parameter set at run time.

Evaluation order (the same in every backend):

1. x = q_to_x(q)                       (stage "x", in the physical state q)
2. e1..e4, sigma, b, U, u, chi', z'    (stage "law", in x, chi, z, ref, parameters, gains)

The law is written in the error coordinates e1, e2 (x1 = e1 + r0, ...), with e4,
sigma, b and U as named values (ibismc_sym.codegen.structured_law), and goes through
`sympy.cse` over the joint list of its outputs (then again, until the count of operations
stops falling; ibismc_sym.codegen.cse), so shared subexpressions (tan(x3), 1/b, the sigma
inside sign(sigma), ...) are computed once.  The symbols and functions the expressions may
use beyond the model's are those of ibismc_sym.codegen.law_symbols.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping

import sympy

from ibismc_sym.codegen.cse import CSE_OPTIMIZATIONS, Stage, computed_angles, cse_stage, tan_to_sin_cos
from ibismc_sym.codegen.law_symbols import (
    B_MIN,
    E4,
    ERRORS,
    INLINE_FUNCTIONS,
    INTERNAL_NAMES,
    LAW_OUTPUTS,
    SUPPORTED_FUNCTIONS,
    B,
    CodegenError,
    FloorB,
    checked_expr,
)
from ibismc_sym.codegen.structured_law import error_coordinates, expand_named, structured_law
from ibismc_sym.core import interface
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.symbols import CHI, ETA, KAPPA, SIGMA, U_SYM, R, X, Z
from ibismc_sym.synthesis.antiderivative import ChebyshevG
from ibismc_sym.synthesis.lqr import LQRError, lqr_design

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

# With its own names, those of the CSE (ibismc_sym.codegen.cse) and of the law's vocabulary
# (ibismc_sym.codegen.law_symbols) that were defined here before they had modules of their own.
__all__ = ["LAW_OUTPUTS", "STRUCT_MEMBERS", "CSE_OPTIMIZATIONS", "B_MIN_FRACTION",
           "STATE_LIMIT", "CodegenError", "Stage", "DomainCheck", "LawExpressions", "E4", "B",
           "ERRORS", "B_MIN", "FloorB", "INLINE_FUNCTIONS", "SUPPORTED_FUNCTIONS", "law_expressions"]

# Members of the C parameter struct besides the model parameters.
STRUCT_MEMBERS = tuple(f.name for f in interface.TUNING_FIELDS)
# |b| below B_MIN_FRACTION * |b at rest, default parameters| is reported singular.
B_MIN_FRACTION = 1e-3
# Bound of every integrator state (chi1..chi3, z) in the generated code.
STATE_LIMIT = 1e6


@dataclass(frozen=True)
class DomainCheck:
    """A bound of one physical coordinate that the generated code checks (the working domain).

    Parameters
    ----------
    index : int
        The coordinate's index in q.
    name : str
        The coordinate's name.
    low, high : float
        Its bounds.
    """

    index: int  # index in q
    name: str
    low: float
    high: float


@dataclass(frozen=True)
class LawExpressions:
    """Everything the code generators emit for one synthesis: names, defaults, limits, stages.

    Built by `law_expressions`; the field comments give the units and orders.

    Parameters
    ----------
    name : str
        The C identifier, the prefix of every generated symbol.
    description, case, switching : str
        The model's description, the design's case ("I" or "II") and switching function.
    q_symbols : tuple of sympy.Symbol
        (p1, p1', p2, p2').
    q_names : tuple of str
        Their names.
    param_symbols : tuple of sympy.Symbol
        The model's parameters.
    param_names : tuple of str
        Their names.
    param_values : tuple of float
        Their values in the model file.
    gain_values : mapping of str to float
        kappa1..kappa5, eta1..eta4.
    u_limit : float
        The input limit (0: none).
    b_min : float
        |b| below this is singular.
    state_limit : float
        The bound of |chi_i| and |z|.
    domain : tuple of DomainCheck
        The working domain's bounds the generated code checks.
    x_stage, law_stage : Stage
        x1..x4 in q; the law's outputs (`interface.LAW_OUTPUTS`), in one CSE with x(q).
    b_at_rest : float
        b at the equilibrium.
    example_q : tuple of float
        The model's simulation.initial, in q order.
    singular : str, optional
        design.singular: "zero", "floor" or "lqr" (`interface.SINGULAR_LAWS`).
    lqr_gain : tuple of float, optional
        K of the LQR of the linearization, in q order.
    g_series : ChebyshevG or None, optional
        G's Chebyshev series where G has no closed form (the x stage calls it).
    """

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
    # design.singular: "zero", "floor" or "lqr" (interface.SINGULAR_LAWS)
    singular: str = interface.DEFAULT_SINGULAR_LAW
    lqr_gain: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # K of the LQR of the linearization, in q order
    g_series: ChebyshevG | None = None  # G's series where it has no closed form

    @property
    def upper(self) -> str:
        """`name` in capitals, the prefix of the generated macros."""
        return self.name.upper()

    def symbol_names(self, q: str, chi: str, ref: str, param: str, kappa: str, eta: str) -> dict[sympy.Symbol, str]:
        """The printed name of every input symbol and temporary, from one format per group:
        {i} is the 0-based index, {j} the 1-based one, {n} a parameter's name."""
        names = {s: q.format(i=i, j=i + 1) for i, s in enumerate(self.q_symbols)}
        names.update({s: f"x{i + 1}" for i, s in enumerate(X)})
        names.update({s: chi.format(i=i, j=i + 1) for i, s in enumerate(CHI)})
        names[Z] = "z"
        names.update({s: ref.format(i=i, j=i + 1) for i, s in enumerate(R[:5])})
        names.update({s: param.format(n=n) for s, n in zip(self.param_symbols, self.param_names)})
        names.update({s: kappa.format(i=i, j=i + 1) for i, s in enumerate(KAPPA)})
        names.update({s: eta.format(i=i, j=i + 1) for i, s in enumerate(ETA)})
        names[B_MIN] = param.format(n="b_min")
        names.update({sym: str(sym) for stage in (self.x_stage, self.law_stage) for sym, _ in stage.temps})
        names.update({sym: text for sym, text in INTERNAL_NAMES.items() if sym in names})
        return names

    @property
    def flat_param_names(self) -> tuple[str, ...]:
        """The flat parameter vector (Python dicts, the CasADi `params` input), in struct order."""
        return interface.flat_param_names(self.param_names)

    @property
    def flat_param_defaults(self) -> tuple[float, ...]:
        """The model's values of `flat_param_names`, in that order."""
        values = {**dict(zip(self.param_names, self.param_values)), **self.gain_values,
                  "u_limit": self.u_limit, "b_min": self.b_min, "state_limit": self.state_limit,
                  **{f"lqr_k{i + 1}": k for i, k in enumerate(self.lqr_gain)}}
        return tuple(values[n] for n in self.flat_param_names)


def law_expressions(synthesis: Synthesis) -> LawExpressions:
    """The expressions of a synthesis after CSE, computed once per synthesis object.

    Collects x = q_to_x(q) and the law's outputs (e1..e4, sigma, b, U, u, chi', z'; the
    design of paper eq. 20-36, Case I eq. 7-18), checks that the generated code can supply
    every symbol and print every function, and runs the CSE.  The result is cached per
    synthesis object (weakly), so the C, Python and CasADi backends share one CSE.

    Parameters
    ----------
    synthesis : Synthesis
        A completed synthesis.

    Returns
    -------
    LawExpressions

    Raises
    ------
    CodegenError
        A parameter name cannot be a C struct member, an expression depends on a symbol or
        contains a function or constant the generators cannot emit, or b is 0 or not finite
        at rest (the law is singular at the equilibrium).
    """
    return _build(synthesis)


# One LawExpressions per synthesis: the CLI writes the code, then the simulation loads it and
# the published-gain run loads it again; the CSE (a third of a second) runs once.
@per_synthesis
def _build(synthesis: Synthesis) -> LawExpressions:
    """Collect the expressions of a synthesis and run the CSE."""
    model, rf, design = synthesis.model, synthesis.regular_form, synthesis.design
    q_syms = tuple(model.state_symbols)
    params = tuple(model.parameter_symbols)
    allowed_x = set(q_syms) | set(params)
    x_exprs = [checked_expr(e, f"x{i + 1}(q)", allowed_x) for i, e in enumerate(rf.q_to_x)]
    allowed = set(X) | set(CHI) | {Z, SIGMA, E4, B, B_MIN, U_SYM, *ERRORS} | set(R[:5]) | set(params) | set(KAPPA) \
        | set(ETA)
    singular = model.singular
    law, named = structured_law(model, rf, design, floor=singular == "floor")
    law = [checked_expr(e, name, allowed) for name, e in zip(LAW_OUTPUTS, law)]
    to_errors, error_defs = error_coordinates(design)
    # One CSE over x(q) and the law: x3, x4 are the actuated coordinate and its velocity, so
    # sin(q[2]) etc. are shared; x1, x2 become temporaries the law uses by name.
    identity = {X[i]: x_exprs[i] for i in (2, 3) if x_exprs[i] in q_syms}
    angles = computed_angles([*x_exprs, *law])  # scanned once for every expression below
    law_q = [tan_to_sin_cos(e.xreplace(to_errors).xreplace(identity), angles) for e in law]
    defs = {X[i]: tan_to_sin_cos(x_exprs[i], angles) for i in (0, 1, 2, 3) if X[i] not in identity}
    defs.update(error_defs)
    x_stage = Stage(tuple(f"x{i}" for i in range(1, 5)), tuple(x_exprs), (),
                    tuple(identity.get(X[i], X[i]) for i in range(4)))
    law_stage = cse_stage(LAW_OUTPUTS, law_q, "t", named, defs)
    expanded = tuple(expand_named(e, design) for e in law)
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
        example_q=tuple(float(model.simulation.initial.get(n, 0.0)) for n in names),
        singular=singular, lqr_gain=_lqr_gain(synthesis, singular), g_series=rf.G_series)


def _lqr_gain(synthesis: Synthesis, singular: str) -> tuple[float, ...]:
    """K of the LQR of the linearization at rest (ibismc_sym.synthesis.lqr), the default of lqr_k.

    Computed for every option, so that lqr_k is a meaningful default everywhere; where it
    cannot be (the linearization is not stabilizable) it is 0, and the lqr option, which
    needs it, is refused.
    """
    try:
        return lqr_design(synthesis).K
    except LQRError as exc:
        if singular == "lqr":
            raise CodegenError(f"design.singular lqr: no LQR gain for the linearization at rest ({exc})") from exc
        return (0.0, 0.0, 0.0, 0.0)
