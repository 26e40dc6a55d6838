"""The two baselines the IBISMC is measured beside, as laws the code generators emit.

LQR -- on the linearization of the nominal plant at rest (ibismc_sym.synthesis.lqr):

    u = -K (q - q_ref),   q_ref = (r0, r1, 0, 0),   clamped to +-u_limit.

SOSMC -- a stand-in for Riachy et al. (2008), whose exact law is not available: Levant's
twisting algorithm on the linear sliding surface of the regular-form state

    s = c1 (x1 - r0) + c2 (x2 - r1) + c3 x3 + x4.

s has relative degree 1 in U, so the twisting acts on the derivative of the equivalent-
control-compensated input (a second-order sliding mode on s):

    U = (v - c1 x2 - c2 H1(x) - c3 x4 - H2(x)) / G2(x),
    v' = -r1 sign(s) - r2 sign(s'),        s' estimated by the backward difference of s,

so that, nominally, s' = v and s'' = v' + phi with phi the time derivative of the
disturbance as it enters s'.  With |phi| <= C and the input gain of v' equal to 1
(Km = KM = 1), Levant's sufficient conditions for finite-time convergence of s = s' = 0 are
r1 > r2 + C and r2 > C.  On s = 0 the regular-form linearization x1''' + c3 x1'' + a c2 x1'
+ a c1 x1 = 0 (a = dH1/dx3 at the equilibrium) has its three poles where the design puts
them: c3 = 3 p, c2 = 3 p^2 / a, c1 = p^3 / a.

A `BaselineLaw` holds what the generated code needs: its flat parameters with their
defaults (the model's parameters first, then the baseline's gains and u_limit; u_limit <= 0
means none, as in the IBISMC's parameters) and the expressions it evaluates, in the
physical state q, the reference chain and the parameters.  ibismc_sym.codegen.baselines
prints them into C and Python.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping

import sympy

from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.core.symbols import X
from ibismc_sym.synthesis.dynamics import input_maps
from ibismc_sym.synthesis.lqr import LQRWeights, lqr_design

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["TwistingGains", "BaselineLaw", "BaselineError", "lqr_law", "sosmc_law", "surface", "surface_slope",
           "U_PHYS", "U_TRANS"]

# The inputs as they appear in the laws' expressions (never a model name: those are validated
# identifiers without a leading underscore).
U_PHYS = sympy.Symbol("_u", real=True)
U_TRANS = sympy.Symbol("_U", real=True)


class BaselineError(IbismcError):
    """A baseline cannot be built for this model (no stabilizing LQR, no linear sliding surface)."""

    exit_status = ExitStatus.METHOD


@dataclass(frozen=True)
class TwistingGains:
    """Gains of the twisting SOSMC.

    Parameters
    ----------
    pole : float, optional
        The sliding surface's triple pole p in rad/s: c3 = 3 p, c2 = 3 p^2 / a, c1 = p^3 / a.
    r1, r2 : float, optional
        The twisting gains of v' = -r1 sign(s) - r2 sign(s'); Levant's conditions are
        r1 > r2 + C and r2 > C.
    """

    pole: float = 2.5
    r1: float = 60.0
    r2: float = 30.0


@dataclass(frozen=True, eq=False)
class BaselineLaw:
    """A baseline's law for the code generators.

    Parameters
    ----------
    kind : str
        Its controller kind (ibismc_sym.controllers): the name of its templates, templates/baselines/<kind>.
    title : str
    model_parameters : tuple of str
        The model's parameter names, in file order (the first flat parameters).
    own : tuple of str
        The baseline's own flat parameters after them (gains, then u_limit).
    defaults : mapping of str to float
        Every flat parameter's default.
    q_symbols : tuple of sympy.Symbol
        The physical state (p1, p1', p2, p2') in the model's symbols.
    param_symbols : tuple of sympy.Symbol
        The model parameters' symbols.
    x : tuple of sympy.Expr
        x = q_to_x(q), the regular-form state.
    u_of_U, U_of_u : sympy.Expr
        The input map and its inverse, in q, `U_TRANS` and `U_PHYS`.
    H : tuple of sympy.Expr, optional
        (H1, H2, G2) in x1..x4 (the SOSMC's equivalent control); empty for the LQR.
    state_names : tuple of str, optional
        The members of its state struct (its template keeps them; none for a static law).
    """

    kind: str
    title: str
    model_parameters: tuple[str, ...]
    own: tuple[str, ...]
    defaults: Mapping[str, float]
    q_symbols: tuple[sympy.Symbol, ...]
    param_symbols: tuple[sympy.Symbol, ...]
    x: tuple[sympy.Expr, ...]
    u_of_U: sympy.Expr
    U_of_u: sympy.Expr
    H: tuple[sympy.Expr, ...] = ()
    state_names: tuple[str, ...] = ()

    @property
    def param_names(self) -> tuple[str, ...]:
        """The flat parameter vector's names: the model parameters, then `own`."""
        return (*self.model_parameters, *self.own)

    @property
    def param_defaults(self) -> tuple[float, ...]:
        """`defaults` in `param_names` order."""
        return tuple(float(self.defaults[n]) for n in self.param_names)


def _common(synthesis: Synthesis) -> dict:
    m, rf = synthesis.model, synthesis.regular_form
    u_of_U, U_of_u, Usym, usym = input_maps(synthesis)
    return {
        "model_parameters": tuple(m.parameters), "q_symbols": tuple(m.state_symbols),
        "param_symbols": tuple(m.parameter_symbols), "x": tuple(sympy.sympify(e) for e in rf.q_to_x),
        "u_of_U": sympy.sympify(u_of_U).xreplace({Usym: U_TRANS}),
        "U_of_u": sympy.sympify(U_of_u).xreplace({usym: U_PHYS}),
    }


def _u_limit(synthesis: Synthesis) -> float:
    return float(synthesis.model.input_limit or 0.0)


def lqr_law(synthesis: Synthesis, weights: LQRWeights | None = None) -> BaselineLaw:
    """The LQR baseline: u = -K (q - q_ref) with K of `ibismc_sym.synthesis.lqr.lqr_design`.

    Parameters
    ----------
    synthesis : Synthesis
    weights : LQRWeights, optional
        Default `LQRWeights()`.

    Returns
    -------
    BaselineLaw

    Raises
    ------
    LQRError
        The linearization at rest has no stabilizing LQR.
    """
    K = lqr_design(synthesis, weights).K
    own = ("k1", "k2", "k3", "k4", "u_limit")
    defaults = {**synthesis.model.parameters, **{f"k{i + 1}": k for i, k in enumerate(K)},
                "u_limit": _u_limit(synthesis)}
    return BaselineLaw("lqr", "LQR (linearization at the equilibrium)", own=own, defaults=defaults,
                       **_common(synthesis))


def surface_slope(synthesis: Synthesis, params: Mapping[str, float] | None = None) -> float:
    """a = dH1/dx3 at the equilibrium x = 0, with the model's parameter values.

    Parameters
    ----------
    synthesis : Synthesis
    params : mapping, optional
        Model parameter values replacing the model's.

    Returns
    -------
    float
    """
    m = synthesis.model
    values = {s: float((params or {}).get(n, v)) for s, n, v in
              zip(m.parameter_symbols, m.parameters, m.parameters.values())}
    at = {**values, **{x: 0 for x in X}}
    return float(sympy.diff(synthesis.regular_form.H1, X[2]).xreplace(at))


def surface(pole: float, a: float) -> tuple[float, float, float]:
    """The sliding surface's (c1, c2, c3) with its triple pole at -pole (see the module docstring).

    Parameters
    ----------
    pole : float
        p, rad/s.
    a : float
        dH1/dx3 at the equilibrium (`surface_slope`).

    Returns
    -------
    tuple of float
    """
    return pole ** 3 / a, 3 * pole ** 2 / a, 3 * pole


def sosmc_law(synthesis: Synthesis, gains: TwistingGains | None = None) -> BaselineLaw:
    """The twisting SOSMC baseline on the linear sliding surface of the regular form.

    Parameters
    ----------
    synthesis : Synthesis
    gains : TwistingGains, optional
        Default `TwistingGains()`.

    Returns
    -------
    BaselineLaw

    Raises
    ------
    BaselineError
        dH1/dx3 vanishes at the equilibrium, so the surface's poles cannot be placed.
    """
    gains = gains or TwistingGains()
    a = surface_slope(synthesis)
    if a == 0:
        raise BaselineError("dH1/dx3 vanishes at the equilibrium: no linear sliding surface of this form")
    c1, c2, c3 = surface(gains.pole, a)
    rf = synthesis.regular_form
    own = ("c1", "c2", "c3", "r1", "r2", "u_limit")
    defaults = {**synthesis.model.parameters, "c1": c1, "c2": c2, "c3": c3, "r1": gains.r1, "r2": gains.r2,
                "u_limit": _u_limit(synthesis)}
    H = tuple(sympy.sympify(e) for e in (rf.H1, rf.H2, rf.G2))
    return BaselineLaw("sosmc", "SOSMC (twisting, stand-in for Riachy et al. 2008)", own=own, defaults=defaults,
                       H=H, state_names=("v", "s_prev", "started"), **_common(synthesis))
