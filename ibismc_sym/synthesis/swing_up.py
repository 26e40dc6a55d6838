"""The energy-pumping swing-up of `design.swing_up`, derived from the model's energies.

The pendulum is the coordinate the input does not drive (the cart-pendulum's theta, the Furuta's
pendulum angle); the other, driven, coordinate is the cart's position or the arm's angle. The
pendulum's energy about the upright at rest is

    E(q, p') = T(q, q')|_{driven velocity = 0} + V(q) - V(q)|_{pendulum = 0},

its kinetic energy seen with the driven coordinate still, plus its potential above the upright's
(0 upright at rest, -2 m g l hanging at rest for a rod of mass m and centre height l).

The law is written, as Astrom and Furuta (2000) write it, on the driven coordinate's acceleration
a = p_d'' (the cart's, a Furuta's arm's), and mapped to the physical input through the model's own
equations: with p_d'' = M_d0 + M_dU U and u = u(U) (the mechanics derivation's input map, e.g. a
motor's V = Rm U / kt + km theta'), the input that gives the driven coordinate the acceleration a is

    u = c(q, q') + s(q, q') a,         affine in a,

c holding what the plant does by itself (friction, the back-EMF, the pendulum's reaction) and s the
driven coordinate's effective inertia in the input's unit. Along the equations

    dE/dt = e(q, q') + b(q, q') a,     b = dE/dp' * dp''/da,

and the law (the saturated sign form, with a centering term) is

    a = sat_A(k (E0 - E) sgn(b)) - (p_d / tau^2 + 2 p_d' / tau),     u = sat_L(c + s a),

sgn(0) = +1 (so that a pendulum hanging at rest gets its first push), A the pumping term's bound
(an acceleration), L the swing-up's bound on |u| (at most `input.limit`), tau the centering time
constant.  Away from the centering term and the bounds, (E - E0) dE/dt = -k |b| (E - E0)^2 + (E -
E0) e: the law pumps energy toward E0 at the rate the acceleration allows, e being the
dissipation's share (the pendulum's friction).  Written on the input directly (u = sat(k (E0 - E)
sgn b)), a voltage-driven arm gets its pumping through the motor's back-EMF and its centering in
the wrong unit: the energy stalls short of the target (docs/swing-up.md).

Proposals where the section leaves a key out (`SwingUpLaw.proposed` lists them, docs/swing-up.md):
E0 = 0; L the smaller of `input.limit` and 2 s0 a_track with a_track (T_p/2)^2 half the driven
coordinate's track half-width (its domain), s0 the input map's slope at the hanging rest; A =
PUMP_SHARE L / s0, the acceleration half the bound gives at rest (the rest of the bound is left to
c: the back-EMF at speed, the friction, the centering); k = PUMP_RATIO A / |E_hanging - E0|; tau =
CENTERING_PERIODS T_p, T_p = 2 pi sqrt(m_pp / V'') the pendulum's small-swing period about the
hanging rest.  sympy only: a synthesis stage, below the code that emits it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import sympy

from ibismc_sym.core.errors import UsageError
from ibismc_sym.model.types import Model, SwingUpSettings

__all__ = ["SwingUpLaw", "input_map", "pendulum_energy", "swing_up_law", "PUMP_RATIO", "PUMP_SHARE",
           "DISSIPATION_MARGIN", "ENERGY_MARGIN", "CENTERING_PERIODS", "ADAPT_GAIN", "ADAPT_BAND", "COAST_RATIO"]

PUMP_RATIO = 100.0  # k = PUMP_RATIO * A / |E_hanging - E0|: at the bound until 1 % of the error is left
PUMP_SHARE = 0.5  # A = PUMP_SHARE * L / s0: half the bound pumps, the rest is the plant's own share c
ENERGY_MARGIN = 0.003  # E0 = ENERGY_MARGIN |E_hanging|: over the top by a little, not short of it
DISSIPATION_MARGIN = 2.0  # A >= this x the friction's |e| / |b| at the bottom of the target's orbit
CENTERING_PERIODS = 0.5  # tau = CENTERING_PERIODS * the small-swing period (measured: 1 let draws leave the track)
ADAPT_GAIN = 1.0  # the target rises by the whole potential a swing fell short by, per half swing
ADAPT_BAND = 0.25  # the adapted target within E0 +- ADAPT_BAND |E_hanging| (docs/swing-up.md: the draws' shifts)
COAST_RATIO = 2.0  # no pumping within COAST_RATIO x the enter box's angle (docs/swing-up.md, measured)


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
        b(q, q') = d(dE/dt)/da, a the driven coordinate's acceleration, parameters substituted.
    gain, target, limit, centering : float
        k (driven acceleration per J), E0 (J), L (input unit), tau (s).
    inertia : float
        m_d, the driven coordinate's inertia at rest (d2T/dp_d'^2 at q = 0).
    hanging_energy : float
        E at the hanging rest (the pendulum at pi).
    input_offset, input_slope : sympy.Expr
        c(q, q') and s(q, q'): u = c + s a gives the driven coordinate the acceleration a.
    pump : float
        A, the pumping term's bound (a driven acceleration).
    proposed : tuple of str
        The keys the tool proposed (the section did not give), each with how.
    adapt, band : float
        The energy target's adaptation per half swing and its bound about E0, J
        (ibismc_sym.controllers.supervisor.adapt_target; adapt 0: the target stays E0).
    coast : float
        No pumping with the pendulum within coast x the enter box's angle of the upright.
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
    input_offset: sympy.Expr = sympy.Integer(0)
    input_slope: sympy.Expr = sympy.Integer(1)
    pump: float = math.inf
    proposed: tuple[str, ...] = field(default=())
    adapt: float = 0.0
    band: float = 0.0
    coast: float = 0.0

    def functions(self, model: Model) -> tuple[Callable[..., float], ...]:
        """E, b, c and s as Python functions of the state (p1, p1', p2, p2').

        Parameters
        ----------
        model : Model

        Returns
        -------
        tuple of 4 callables
        """
        state = model.state_symbols
        return tuple(sympy.lambdify(state, e, "math")
                     for e in (self.energy, self.rate_gain, self.input_offset, self.input_slope))

    def settings(self) -> dict[str, float]:
        """The law's numbers by the section's keys (what the generated code's parameters hold).

        Returns
        -------
        dict of str to float
        """
        return {"gain": self.gain, "energy": self.target, "limit": self.limit, "centering": self.centering,
                "pump": self.pump, "adapt": self.adapt, "band": self.band, "coast": self.coast}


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


def input_map(model: Model, driven: str) -> tuple[sympy.Expr, sympy.Expr, sympy.Expr]:
    """The driven coordinate's acceleration as the symbol a, each acceleration in a, and u = c + s a.

    Parameters
    ----------
    model : Model
    driven : str
        The coordinate the input drives.

    Returns
    -------
    (sympy.Expr, sympy.Expr, sympy.Expr)
        The pendulum's acceleration in a (the driven's is a), c and s (parameters not substituted).

    Raises
    ------
    UsageError
        Where u is not affine in a, or a does not depend on U.
    """
    U = model.symbol(model.transformed_input)
    a = sympy.Symbol("a_driven")
    if model.state_names.index(driven) == 0:
        (d0, dU), (p0, pU) = (model.M11, model.M12), (model.M21, model.M22)
    else:
        (d0, dU), (p0, pU) = (model.M21, model.M22), (model.M11, model.M12)
    if sympy.simplify(dU) == 0:
        raise UsageError(f"{model.path}: the input does not reach {driven}'s acceleration: no swing-up on it")
    U_of_a = (a - d0) / dU
    u = sympy.expand(model.physical_input_expr.subs(U, U_of_a))
    slope = sympy.diff(u, a)
    if sympy.diff(slope, a) != 0:
        raise UsageError(f"{model.path}: the physical input is not affine in {driven}'s acceleration: the "
                         "swing-up's input map needs u = c + s a")
    return p0 + pU * U_of_a, sympy.simplify(u.subs(a, 0)), sympy.simplify(slope)


def _time_derivative(model: Model, E: sympy.Expr, pendulum_acc: sympy.Expr, driven: str) -> sympy.Expr:
    """dE/dt along the model's equations with the driven coordinate's acceleration a_driven."""
    p1, v1, p2, v2 = model.state_symbols
    a = sympy.Symbol("a_driven")
    acc1, acc2 = (a, pendulum_acc) if model.state_names.index(driven) == 0 else (pendulum_acc, a)
    return sympy.diff(E, p1) * v1 + sympy.diff(E, p2) * v2 + sympy.diff(E, v1) * acc1 + sympy.diff(E, v2) * acc2


def _proposed_pump(model: Model, rate: sympy.Expr, energy: sympy.Expr, rate_gain: sympy.Expr, p: sympy.Symbol,
                   vp: sympy.Symbol, values: Mapping[sympy.Symbol, float], target: float, hanging: float,
                   m_pp: float, limit: float, slope0: float, track: tuple[float, float] | None,
                   period: float) -> tuple[float, str]:
    """A, and how: what the track allows, raised to what beats the pendulum's dissipation at the bottom
    of the target's orbit, and at most the acceleration PUMP_SHARE of the bound gives at the hanging rest."""
    at_input = PUMP_SHARE * limit / abs(slope0)
    # DISSIPATION_MARGIN |e| / |b| with the pendulum at the bottom of the orbit of energy E0 (the driven
    # coordinate still): below it the friction takes out what the pumping puts in short of the target
    need = 0.0
    if target > hanging and m_pp > 0.0:
        at = {s: 0 for s in model.state_symbols}
        at.update({p: sympy.pi, vp: math.sqrt(2.0 * (target - hanging) / m_pp)})
        e = float(rate.subs(sympy.Symbol("a_driven"), 0).subs(values).subs(at))
        b = float(rate_gain.subs(at))
        need = DISSIPATION_MARGIN * abs(e) / abs(b) if b != 0.0 and math.isfinite(e) else 0.0
    wanted, why = need, f"{DISSIPATION_MARGIN:g} x the friction's |e|/|b| at the bottom of the target's orbit"
    if track is not None:
        # a push at A over half a swing moves the driven coordinate about A (T_p/2)^2: its track's half-width
        # (measured: the centering keeps the travel to about half of that, docs/swing-up.md)
        a_track = 0.5 * (track[1] - track[0]) / (0.5 * period) ** 2
        if a_track >= need:
            wanted, why = a_track, f"A (T_p/2)^2 = the track's half-width (T_p {period:.4g} s)"
    if track is None and need == 0.0 or wanted > at_input:
        return at_input, f"{PUMP_SHARE:g} L / s0, the acceleration half the bound gives at the hanging rest " \
                         f"(s0 = {slope0:.4g}; wanted: {wanted:.4g}, {why})"
    return wanted, why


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
    pendulum_acc, offset, slope = input_map(model, driven)
    rate = _time_derivative(model, E, pendulum_acc, driven)
    b = sympy.diff(rate, sympy.Symbol("a_driven"))
    energy = sympy.simplify(E.subs(values))
    rate_gain = sympy.simplify(b.subs(values))
    input_offset, input_slope = sympy.simplify(offset.subs(values)), sympy.simplify(slope.subs(values))
    p = model.symbol(pendulum)
    at_rest = {s: 0 for s in model.state_symbols}
    hanging = float(energy.subs({**at_rest, p: sympy.pi}))
    proposed = []
    target = settings.energy
    if target is None:
        # a little above the upright's: pumped to exactly 0 the friction leaves it short of the upright
        target = ENERGY_MARGIN * abs(hanging)
        proposed.append(f"energy: {target:.4g} J = {ENERGY_MARGIN:g} x |E_hanging|, a margin over the upright at rest")
    mech = model.mechanics
    assert mech is not None
    coords = {c.name: c for c in (model.unactuated, model.actuated)}
    vd, vp = model.symbol(coords[driven].velocity), model.symbol(coords[pendulum].velocity)
    T, V = mech.lagrangian.kinetic, mech.lagrangian.potential
    inertia = float(sympy.diff(T, vd, 2).subs({**at_rest, **values}))
    slope0 = float(input_slope.subs({**at_rest, p: sympy.pi}))
    if not (math.isfinite(slope0) and slope0 != 0.0):
        raise UsageError(f"{model.path}: the input map's slope du/d{driven}'' is {slope0} at the hanging rest: "
                         "the swing-up cannot be proposed")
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
        if model.input_limit is None:
            raise UsageError(f"{model.path}: design.swing_up needs a bound on |u|: give input.limit or "
                             "design.swing_up.limit")
        limit = float(model.input_limit)
        proposed.append(f"limit: {limit:.4g}, the input's limit")
    elif model.input_limit is not None and limit > model.input_limit:
        raise UsageError(f"{model.path}: design.swing_up.limit ({limit:g}) exceeds input.limit "
                         f"({model.input_limit:g})")
    gap = abs(hanging - target)
    if gap == 0.0:
        raise UsageError(f"{model.path}: design.swing_up.energy equals the hanging rest's energy: nothing to pump")
    pump = settings.pump
    if pump is None:
        pump, why = _proposed_pump(model, rate, energy, rate_gain, p, vp, values, target, hanging, m_pp,
                                   limit, slope0, track, period)
        proposed.append(f"pump: {pump:.4g} rad/s^2 or m/s^2 of {driven}, {why}")
    gain = settings.gain
    if gain is None:
        gain = PUMP_RATIO * pump / gap
        proposed.append(f"gain: {gain:.6g} = {PUMP_RATIO:g} A / |E_hanging - E0| (at the bound until "
                        f"{100.0 / PUMP_RATIO:g} % of the energy error is left)")
    adapt, band, coast = settings.adapt, settings.band, settings.coast
    if adapt is None:
        adapt = ADAPT_GAIN
        proposed.append(f"adapt: {adapt:g}, the whole potential a swing fell short by, per half swing")
    if band is None:
        band = ADAPT_BAND * abs(hanging)
        proposed.append(f"band: {band:.4g} J = {ADAPT_BAND:g} x |E_hanging|, the adapted target's bound about E0")
    if coast is None:
        coast = COAST_RATIO
        proposed.append(f"coast: {coast:g} x the enter box's angle: no pumping over the top, the driven "
                        "coordinate's rate comes into the box")
    return SwingUpLaw(pendulum=pendulum, driven=driven, energy=energy, rate_gain=rate_gain, gain=float(gain),
                      target=float(target), limit=float(limit), centering=float(centering), inertia=inertia,
                      hanging_energy=hanging, input_offset=input_offset, input_slope=input_slope,
                      pump=float(pump), proposed=tuple(proposed), adapt=float(adapt), band=float(band),
                      coast=float(coast))
