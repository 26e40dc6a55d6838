"""The `mechanics` section: M11..M22 derived from the energies by the Euler-Lagrange equations.

A model file may give, instead of `dynamics`, the kinetic energy T(q, q'), the potential V(q),
optionally Rayleigh's dissipation function R(q, q') and further generalized forces per
coordinate, and the input's generalized force on the coordinate it drives.  With q = (p1, p2)
the equations are

    d/dt dT/dq_i' - dT/dq_i + dV/dq_i + dR/dq_i' = Q_i + Q_u,i           (i = 1, 2)

written as  m(q) q'' + h(q, q') + dV/dq + dR/dq' = Q + Q_u  with the inertia m = d2T/dq'dq'
and the velocity terms h (Coriolis and centrifugal).  The input drives one coordinate k, with
Q_u,k = beta(q) u + gamma(q, q') affine in the physical input u.  The transformed input is

    U = beta u + gamma - s,   s = the velocity part of h_k at q_k' = 0,

the whole generalized force of the input channel less the velocity terms the driven coordinate's
equation gets from the other coordinate's motion alone (the cart-pendulum's m l theta'^2 sin
theta, which the paper moves into U by hand).  The terms of h_k that vanish while the driven
coordinate is still (its Coriolis terms) stay in the dynamics, as its friction does.  Then
q'' = m^-1 (Q - h - dV/dq - dR/dq' + s e_k) + m^-1 e_k U, whose rows are M11, M21 and M12, M22,
and u = (U - gamma + s)/beta is `input.u`.

The method needs G' = M12/M22 = (m^-1)_1k/(m^-1)_2k, a ratio of the inertia's entries, to depend
on p2 alone (the regular form r = p1 - G(p2)); `derive` says so, in terms of T, where it does not
(an acrobot's or pendubot's T).  sympy only: this is symbolic model work, run while the file is read.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import sympy

__all__ = ["Lagrangian", "MechanicsDerivation", "MechanicsProblem", "canonical", "derive"]


class MechanicsProblem(Exception):
    """The energies do not give a model of the method's form.

    Parameters
    ----------
    key : str
        The key of the `mechanics` section the problem is about (``kinetic``, ``input``, ...).
    message : str
        What is wrong, in terms of the energies.
    method : bool, optional
        True where the system is mechanical but not in the method's class (exit status 3),
        False where the section is invalid (exit status 2).
    """

    def __init__(self, key: str, message: str, method: bool = False):
        super().__init__(message)
        self.key = key
        self.message = message
        self.method = method


@dataclass(frozen=True)
class Lagrangian:
    """The `mechanics` section, parsed: every expression in the coordinates, velocities, parameters.

    Parameters
    ----------
    kinetic, potential, dissipation : sympy.Expr
        T(q, q'), V(q) and Rayleigh's R(q, q') (0 where not given).
    forces : mapping of str to sympy.Expr
        Coordinate name -> further generalized force on it (viscous friction, a spring).
    input_force : mapping of str to sympy.Expr
        Coordinate name -> the input's generalized force on it, affine in the physical input.
    """

    kinetic: sympy.Expr
    potential: sympy.Expr
    dissipation: sympy.Expr
    forces: Mapping[str, sympy.Expr]
    input_force: Mapping[str, sympy.Expr]


@dataclass(frozen=True)
class MechanicsDerivation:
    """What `derive` found, for the Model and derivation.md.

    Parameters
    ----------
    lagrangian : Lagrangian
        The section it was derived from.
    inertia : tuple of tuple of sympy.Expr
        m(q) = d2T/dq'dq', 2 x 2.
    equations : tuple of (sympy.Expr, sympy.Expr)
        Each coordinate's Euler-Lagrange equation as (left side, right side), the left side
        d/dt dT/dq' - dT/dq + dV/dq + dR/dq' in the accelerations, the right side the forces.
    accelerations : tuple of sympy.Symbol
        The symbols of p1'' and p2'' in `equations`.
    driven : str
        The coordinate the input drives.
    absorbed : sympy.Expr
        s: the velocity terms of the driven coordinate's equation (left side) moved into U, which is
        beta u + gamma - s (0 where none).
    transformed_input : sympy.Expr
        U in the physical input and the state.
    physical_input : sympy.Expr
        u in U and the state (`input.u`).
    M : tuple of sympy.Expr
        (M11, M12, M21, M22).
    """

    lagrangian: Lagrangian
    inertia: tuple[tuple[sympy.Expr, ...], ...]  # 2 x 2
    equations: tuple[tuple[sympy.Expr, sympy.Expr], ...]  # one (left, right) per coordinate
    accelerations: tuple[sympy.Symbol, sympy.Symbol]
    driven: str
    absorbed: sympy.Expr
    transformed_input: sympy.Expr
    physical_input: sympy.Expr
    M: tuple[sympy.Expr, sympy.Expr, sympy.Expr, sympy.Expr]


def canonical(expr: sympy.Expr) -> sympy.Expr:
    """One rational function over one denominator, numerator and denominator expanded and the
    numeric content of the denominator taken out: the form every derived expression is given in.

    Parameters
    ----------
    expr : sympy.Expr

    Returns
    -------
    sympy.Expr
    """
    num, den = sympy.fraction(sympy.cancel(sympy.together(expr)))
    num, den = sympy.expand(num), sympy.expand(den)
    if den == 0:  # pragma: no cover - cancel never gives one
        return expr
    content, _ = den.as_content_primitive()
    lead = den.as_ordered_terms()[0].as_coeff_Mul()[0]
    factor = content if lead > 0 else -content
    return sympy.expand(num / factor) / sympy.expand(den / factor)


def _name(symbol: sympy.Symbol) -> str:
    return symbol.name


def derive(coordinates: Sequence[sympy.Symbol], velocities: Sequence[sympy.Symbol], lagrangian: Lagrangian,
           physical: sympy.Symbol, transformed: sympy.Symbol,
           values: Mapping[sympy.Symbol, float] | None = None, check_roles: bool = True) -> MechanicsDerivation:
    """Derive M11..M22 and the input map from the energies (the rule of the module's docstring).

    Parameters
    ----------
    coordinates : sequence of sympy.Symbol
        (p1, p2): the unactuated and the actuated coordinate.
    velocities : sequence of sympy.Symbol
        (p1', p2') as the file names them.
    lagrangian : Lagrangian
        The parsed `mechanics` section.
    physical, transformed : sympy.Symbol
        u and U.
    values : mapping of sympy.Symbol to float, optional
        The parameters' values: the inertia is checked positive definite at q = 0 with them.
    check_roles : bool, optional
        Check that the order of `coordinates` is the method's, p1 then p2 (where the file names
        the roles); False where the order is the file's and the roles are chosen afterwards
        (`ibismc_sym.model.roles`).

    Returns
    -------
    MechanicsDerivation

    Raises
    ------
    MechanicsProblem
        Where T is not a kinetic energy (not quadratic in the velocities, a singular inertia),
        the input's force is not affine in u or drives both or no coordinate, or the system is not
        in the method's class (``method`` True).
    """
    q, v = tuple(coordinates), tuple(velocities)
    names = [_name(c) for c in q]
    T, V, R = lagrangian.kinetic, lagrangian.potential, lagrangian.dissipation
    used = sorted(_name(s) for s in V.free_symbols & set(v))
    if used:
        raise MechanicsProblem("potential",
                               f"the potential energy must not depend on the velocities ({', '.join(used)})")
    inertia = tuple(tuple(sympy.diff(T, v[i], v[j]) for j in range(2)) for i in range(2))
    for i in range(2):
        for j in range(2):
            used = sorted(_name(s) for s in inertia[i][j].free_symbols & set(v))
            if used:
                raise MechanicsProblem("kinetic", "the kinetic energy must be quadratic in the velocities "
                                       f"(d2T/d{_name(v[i])}d{_name(v[j])} depends on {', '.join(used)})")
    for key, expr in (("dissipation", R), *((f"forces.{n}", f) for n, f in lagrangian.forces.items())):
        if physical in expr.free_symbols or transformed in expr.free_symbols:  # pragma: no cover - the loader's
            raise MechanicsProblem(key, "the inputs must not appear here")
    det = sympy.expand(inertia[0][0] * inertia[1][1] - inertia[0][1] * inertia[1][0])
    if det == 0:
        raise MechanicsProblem("kinetic", "the kinetic energy's inertia matrix d2T/dq'dq' is singular "
                               "(its determinant is 0)")
    if values is not None:
        at_rest = {**{c: 0 for c in q}, **values}
        m11, det0 = (sympy.sympify(e).subs(at_rest) for e in (inertia[0][0], det))
        if m11.is_number and det0.is_number and not (m11.is_extended_real and det0.is_extended_real
                                                     and m11.is_finite and det0.is_finite):
            raise MechanicsProblem("kinetic", "the kinetic energy's inertia is not finite at q = 0 with these "
                                   f"parameter values (d2T/d{_name(v[0])}^2 = {m11}, det d2T/dq'dq' = {det0}): "
                                   "a length, radius or mass of 0 in a denominator?")
        if m11.is_number and det0.is_number and not (float(m11) > 0 and float(det0) > 0):
            raise MechanicsProblem("kinetic", "the kinetic energy is not positive definite at q = 0 "
                                   f"(d2T/d{_name(v[0])}^2 = {float(m11):.6g}, det d2T/dq'dq' = {float(det0):.6g})")
    # input: affine in u, on one coordinate
    beta, gamma = {}, {}
    for name, force in lagrangian.input_force.items():
        b = sympy.diff(force, physical)
        if physical in b.free_symbols:
            raise MechanicsProblem("input", f"the input's generalized force on {name} must be affine in "
                                   f"'{_name(physical)}' (it has {sympy.sstr(force)})")
        beta[name], gamma[name] = sympy.simplify(b), force.subs(physical, 0)
    driven_names = [n for n in names if n in beta and beta[n] != 0]
    if not driven_names:
        raise MechanicsProblem("input", f"the input '{_name(physical)}' appears in no generalized force")
    if len(driven_names) == 2:
        raise MechanicsProblem("input", f"the input '{_name(physical)}' drives both coordinates; give its "
                               "generalized force on one (an actuator on one joint)")
    k = names.index(driven_names[0])
    # Euler-Lagrange
    a = tuple(sympy.Symbol(f"dd{_name(c)}", real=True) for c in q)
    momentum = [sympy.diff(T, v[i]) for i in range(2)]
    h = [sympy.expand(sum(sympy.diff(momentum[i], q[j]) * v[j] for j in range(2)) - sympy.diff(T, q[i]))
         for i in range(2)]
    grad_V = [sympy.diff(V, q[i]) for i in range(2)]
    drag = [sympy.diff(R, v[i]) for i in range(2)]
    Q = [lagrangian.forces.get(names[i], sympy.Integer(0)) for i in range(2)]
    Qu = [lagrangian.input_force.get(names[i], sympy.Integer(0)) for i in range(2)]
    equations = tuple((sum(inertia[i][j] * a[j] for j in range(2)) + h[i] + grad_V[i] + drag[i], Q[i] + Qu[i])
                      for i in range(2))
    at_zero_velocity = {vv: 0 for vv in v}
    s = sympy.expand((h[k] - h[k].subs(at_zero_velocity)).subs(v[k], 0))
    rest = [Q[i] - h[i] - grad_V[i] - drag[i] + (s if i == k else 0) for i in range(2)]
    adj = ((inertia[1][1], -inertia[0][1]), (-inertia[1][0], inertia[0][0]))
    f = [canonical((adj[i][0] * rest[0] + adj[i][1] * rest[1]) / det) for i in range(2)]
    g = [canonical(adj[i][k] / det) for i in range(2)]
    if check_roles:
        _check_roles(names, v, q, k, g)
    U_of_u = beta[names[k]] * physical + gamma[names[k]] - s
    u_of_U = canonical((transformed - gamma[names[k]] + s) / beta[names[k]])
    return MechanicsDerivation(
        lagrangian=lagrangian, inertia=inertia, equations=equations, accelerations=a, driven=names[k],
        absorbed=s, transformed_input=U_of_u, physical_input=u_of_U, M=(f[0], g[0], f[1], g[1]))


def _check_roles(names: Sequence[str], v: Sequence[sympy.Symbol], q: Sequence[sympy.Symbol], k: int,
                 g: Sequence[sympy.Expr]) -> None:
    """The method's class in the order the file names: the input's gains g = (M12, M22) in the ratio
    of a function of p2 alone (MechanicsProblem with ``method`` where not)."""
    if g[1] == 0:
        raise MechanicsProblem("input", f"not in the method's class: the input on {names[k]} does not reach "
                               f"{names[1]}'' (the kinetic energy couples the coordinates only through "
                               f"d2T/d{_name(v[0])}d{_name(v[1])} = 0)", method=True)
    ratio = g[0] / g[1]
    if ratio.free_symbols & {q[0], v[0], v[1]}:
        # simplify never adds a symbol: only a ratio that names one outside p2 needs it (to see
        # whether the symbol cancels), not every model's
        ratio = sympy.simplify(ratio)
    outside = sorted(_name(s_) for s_ in ratio.free_symbols & {q[0], v[0], v[1]})
    if outside:
        n1, n2 = (_name(vv) for vv in v)
        entries = (f"-m22/m12 = -(d2T/d{n2}^2)/(d2T/d{n1}d{n2})" if k == 0 else
                   f"-m12/m11 = -(d2T/d{n1}d{n2})/(d2T/d{n1}^2)")
        swapped = sympy.simplify(g[1] / g[0]) if g[0] != 0 else None
        hint = (f"; with {names[0]} as the actuated coordinate and {names[1]} as the unactuated one it does "
                f"(list the coordinates by name, `coordinates: {{{names[1]}: {_name(v[1])}, {names[0]}: "
                f"{_name(v[0])}}}`, and the tool finds the roles)"
                if swapped is not None and not swapped.free_symbols & {q[1], v[0], v[1]} else "")
        raise MechanicsProblem(
            "kinetic", f"not in the method's class: the input on {names[k]} reaches {names[0]}'' and {names[1]}'' "
            f"in the ratio M12/M22 = {entries} = {sympy.sstr(ratio)} of the kinetic energy's inertia, which "
            f"depends on {', '.join(outside)}; the regular form r = {names[0]} - G({names[1]}) needs it to depend "
            f"on {names[1]} alone (a pendubot's does not){hint}", method=True)
