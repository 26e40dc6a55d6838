"""The energy-pumping swing-up of `design.swing_up`, derived from the model's energies.

The pendulum is the coordinate the input does not drive (the cart-pendulum's theta, the Furuta's
pendulum angle); the other, driven, coordinate is the cart's position or the arm's angle. The
pendulum's energy about the upright at rest is

    E(q, p') = T(q, q')|_{driven velocity = 0} + V(q) - V(q)|_{pendulum = 0},

its kinetic energy seen with the driven coordinate still, plus its potential above the upright's
(0 upright at rest, -2 m g l hanging at rest for a rod of mass m and centre height l). Along the
model's equations, with U = U(u) the input map the mechanics derivation gives,

    dE/dt = a(q, q') + b(q, q') u,     b = dE/dp' * dp''/dU * dU/du,

and the law (Astrom and Furuta 2000, the saturated sign form, with a centering term) is

    u = sat_L( sat_{L/2}(k (E0 - E) sgn(b)) - m_d (p_d / tau^2 + 2 p_d' / tau) ),

sgn(0) = +1 (so that a pendulum hanging at rest gets its first push), L the swing-up's bound on
|u| (at most `input.limit`), m_d the driven coordinate's inertia at rest, tau the centering time
constant.  Away from the centering term and the bound, (E - E0) dE/dt = -k |b| (E - E0)^2 + (E -
E0) a: the law pumps energy toward E0 at the rate the input allows, a being the
dissipation's share (the friction's).

Proposals where the section leaves a key out (`SwingUpLaw.proposed` lists them, docs/swing-up.md):
E0 = 0; L the smaller of `input.limit` and 2 m_d a with a (T_p/2)^2 half the driven coordinate's
track half-width (its domain); k = PUMP_RATIO L / |E_hanging - E0|; tau = CENTERING_PERIODS T_p,
T_p = 2 pi sqrt(m_pp / V'') the pendulum's small-swing period about the hanging rest.  The
pumping term is clamped to L/2, the sum to L.  sympy only: a synthesis stage, below the code that
emits it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import sympy

from ibismc_sym.core.errors import UsageError
from ibismc_sym.model.types import Model, SwingUpSettings

__all__ = ["SwingUpLaw", "pendulum_energy", "swing_up_law", "PUMP_RATIO", "CENTERING_PERIODS"]

PUMP_RATIO = 10.0  # k = PUMP_RATIO * L / |E_hanging - E0|: at the bound until a tenth of the error is left
CENTERING_PERIODS = 1.0  # tau = CENTERING_PERIODS * the pendulum's small-swing period


@dataclass(frozen=True)
class SwingUpLaw:
    """The swing-up law of a model, its expressions and its numbers.

    Parameters
    ----------
    pendulum, driven : str
        The pendulum's coordinate (its energy is pumped) and the driven one (kept centred).
    energy : sympy.Expr
        E(q, q') about the upright at rest, parameters substituted, in the state symbols.
    rate_gain : sympy.Expr
        b(q, q') = d(dE/dt)/du, parameters substituted.
    gain, target, limit, centering : float
        k (input unit per J), E0 (J), L (input unit), tau (s).
    inertia : float
        m_d, the driven coordinate's inertia at rest (d2T/dp_d'^2 at q = 0).
    hanging_energy : float
        E at the hanging rest (the pendulum at pi).
    proposed : tuple of str
        The keys the tool proposed (the section did not give), each with how.
    """

    pendulum: str
    driven: str
    energy: sympy.Expr
    rate_gain: sympy.Expr
    gain: float
    target: float
    limit: float
    centering: float
    inertia: float
    hanging_energy: float
    proposed: tuple[str, ...] = field(default=())

    def functions(self, model: Model) -> tuple[Callable[..., float], Callable[..., float]]:
        """E and b as Python functions of the state (p1, p1', p2, p2').

        Parameters
        ----------
        model : Model

        Returns
        -------
        (callable, callable)
        """
        state = model.state_symbols
        return (sympy.lambdify(state, self.energy, "math"), sympy.lambdify(state, self.rate_gain, "math"))

    def settings(self) -> dict[str, float]:
        """The law's numbers by the section's keys (what the generated code's parameters hold).

        Returns
        -------
        dict of str to float
        """
        return {"gain": self.gain, "energy": self.target, "limit": self.limit, "centering": self.centering}


def pendulum_energy(model: Model) -> tuple[str, str, sympy.Expr]:
    """The pendulum's coordinate, the driven one, and the pendulum's energy about the upright.

    Parameters
    ----------
    model : Model
        A model given in the `mechanics` form.

    Returns
    -------
    (str, str, sympy.Expr)
        The pendulum's and the driven coordinate's names, and E in the coordinates, velocities and
        parameters (the module's docstring).

    Raises
    ------
    UsageError
        Where the model has no energies (its plant given as `dynamics`).
    """
    mech = model.mechanics
    if mech is None:
        raise UsageError(f"{model.path}: design.swing_up needs the plant's energies: give it as `mechanics`")
    coords = {c.name: c for c in (model.unactuated, model.actuated)}
    driven = mech.driven
    pendulum = next(n for n in coords if n != driven)
    p = model.symbol(pendulum)
    T, V = mech.lagrangian.kinetic, mech.lagrangian.potential
    still = T.subs(model.symbol(coords[driven].velocity), 0)
    energy = sympy.simplify(still + V - V.subs(p, 0))
    return pendulum, driven, energy


def _time_derivative(model: Model, E: sympy.Expr) -> sympy.Expr:
    """dE/dt along the model's equations, in the physical input u (parameters not substituted)."""
    mech = model.mechanics
    assert mech is not None
    p1, v1, p2, v2 = model.state_symbols
    U = model.symbol(model.transformed_input)
    acc1, acc2 = model.M11 + model.M12 * U, model.M21 + model.M22 * U
    dE = sympy.diff(E, p1) * v1 + sympy.diff(E, p2) * v2 + sympy.diff(E, v1) * acc1 + sympy.diff(E, v2) * acc2
    return dE.subs(U, mech.transformed_input)


def swing_up_law(model: Model, settings: SwingUpSettings | None = None) -> SwingUpLaw:
    """The swing-up law of the model, the section's keys where given and proposed where not.

    Parameters
    ----------
    model : Model
        A model in the `mechanics` form.
    settings : SwingUpSettings, optional
        Default: the model's `design.swing_up` (all proposed where it has none).

    Returns
    -------
    SwingUpLaw

    Raises
    ------
    UsageError
        Without energies, without a bound on u (neither `input.limit` nor `design.swing_up.limit`), or
        where the energy at the hanging rest equals the target (nothing to pump).
    """
    settings = settings or model.swing_up or SwingUpSettings()
    pendulum, driven, E = pendulum_energy(model)
    values: Mapping[sympy.Symbol, float] = model.parameter_values()
    u = model.symbol(model.physical_input)
    b = sympy.diff(_time_derivative(model, E), u)
    energy = sympy.simplify(E.subs(values))
    rate_gain = sympy.simplify(b.subs(values))
    p = model.symbol(pendulum)
    at_rest = {s: 0 for s in model.state_symbols}
    hanging = float(energy.subs({**at_rest, p: sympy.pi}))
    proposed = []
    target = settings.energy
    if target is None:
        target = 0.0
        proposed.append("energy: 0 J, the upright at rest")
    mech = model.mechanics
    assert mech is not None
    coords = {c.name: c for c in (model.unactuated, model.actuated)}
    vd, vp = model.symbol(coords[driven].velocity), model.symbol(coords[pendulum].velocity)
    T, V = mech.lagrangian.kinetic, mech.lagrangian.potential
    inertia = float(sympy.diff(T, vd, 2).subs({**at_rest, **values}))
    m_pp = float(sympy.diff(T, vp, 2).subs({**at_rest, p: sympy.pi, **values}))
    stiffness = float(sympy.diff(V, p, 2).subs({**at_rest, p: sympy.pi, **values}))
    if not (m_pp > 0 and stiffness > 0):
        raise UsageError(f"{model.path}: the pendulum {pendulum} has no stable hanging rest at pi "
                         "(d2V/dp2 <= 0 there): the swing-up cannot be proposed")
    period = 2.0 * math.pi * math.sqrt(m_pp / stiffness)
    centering = settings.centering
    if centering is None:
        centering = CENTERING_PERIODS * period
        proposed.append(f"centering: {centering:.4g} s = {CENTERING_PERIODS:g} x the pendulum's small-swing "
                        f"period {period:.4g} s")
    limit = settings.limit
    track = model.domain.get(driven)
    if limit is None:
        if model.input_limit is None and track is None:
            raise UsageError(f"{model.path}: design.swing_up needs a bound on |u|: give input.limit, a domain "
                             f"for {driven} (its travel) or design.swing_up.limit")
        candidates = [] if model.input_limit is None else [float(model.input_limit)]
        if track is not None:
            # a push of half a swing from rest at the pumping term's bound L/2, and the coasting after
            # it, move the driven coordinate about a (T_p/2)^2: half its track's half-width
            half = 0.5 * (track[1] - track[0])
            candidates.append(2.0 * inertia * (0.5 * half) / (0.5 * period) ** 2)
        limit = min(candidates)
        proposed.append(f"limit: {limit:.4g}, " + ("the input's limit" if limit == model.input_limit else
                        f"2 m_d a with a (T_p/2)^2 half of {driven}'s track half-width (T_p {period:.4g} s)"))
    elif model.input_limit is not None and limit > model.input_limit:
        raise UsageError(f"{model.path}: design.swing_up.limit ({limit:g}) exceeds input.limit "
                         f"({model.input_limit:g})")
    gap = abs(hanging - target)
    if gap == 0.0:
        raise UsageError(f"{model.path}: design.swing_up.energy equals the hanging rest's energy: nothing to pump")
    gain = settings.gain
    if gain is None:
        gain = PUMP_RATIO * limit / gap
        proposed.append(f"gain: {gain:.6g} = {PUMP_RATIO:g} L / |E_hanging - E0| (at the bound until a "
                        f"tenth of the energy error is left)")
    return SwingUpLaw(pendulum=pendulum, driven=driven, energy=energy, rate_gain=rate_gain, gain=float(gain),
                      target=float(target), limit=float(limit), centering=float(centering), inertia=inertia,
                      hanging_energy=hanging, proposed=tuple(proposed))
