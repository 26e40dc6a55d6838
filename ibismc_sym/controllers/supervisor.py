"""The swing-up supervisor: the energy-pumping law, a balance controller, and the rule between them.

    sup = Supervisor(law, region, balance, pendulum_index=2)
    u = sup.step(q, ref, dt)     # sup.mode: SWING or BALANCE, sup.flags: what this sample did

Each sample, with the pendulum's angle wrapped to (-pi, pi] (the plant is 2 pi periodic in it):
swinging, the state entering the region's `enter` box hands over: the balance controller is reset
at that state (the IBISMC's init: integral states 0, sigma = 0) and stepped; balancing, the state
leaving the larger `leave` box, or the balance controller reporting a fault, falls back to swinging
(hysteresis: between the two boxes the mode stays). `supervisor_step` is the rule as a pure
function, the one the generated C and Python supervisors compute (templates/supervisor.c.j2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Protocol, Sequence

from ibismc_sym.controllers.base import Controller
from ibismc_sym.core import interface

if TYPE_CHECKING:
    from ibismc_sym.synthesis.swing_up import SwingUpLaw

__all__ = ["Adaptation", "adapt_target", "HandOverRegion",
           "Supervisor", "SupervisorLike", "SwingLaw", "SWING", "BALANCE", "FLAG_BALANCE",
           "FLAG_HANDED_OVER", "FLAG_FELL_BACK", "FLAG_SWING_SATURATED", "FLAG_NONFINITE", "supervisor_step",
           "swing_input", "wrap"]

SWING, BALANCE = interface.SUP_SWING, interface.SUP_BALANCE
# The supervisor's status bits (its own: the balance law's interface.Status is unchanged), defined in
# ibismc_sym.core.interface.SupervisorFlag; these are their short names here.
FLAG_BALANCE = int(interface.SupervisorFlag.BALANCE_RAN)
FLAG_HANDED_OVER = int(interface.SupervisorFlag.HANDED_OVER)
FLAG_FELL_BACK = int(interface.SupervisorFlag.FELL_BACK)
FLAG_SWING_SATURATED = int(interface.SupervisorFlag.SWING_SATURATED)
FLAG_NONFINITE = int(interface.SupervisorFlag.NONFINITE)


def wrap(angle: float) -> float:
    """The angle in (-pi, pi].

    Parameters
    ----------
    angle : float

    Returns
    -------
    float
        A non-finite angle as it is.
    """
    if not math.isfinite(angle):
        return angle
    w = math.fmod(angle + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


@dataclass(frozen=True)
class HandOverRegion:
    """Two boxes about the upright, each a half-width per state (p1 - r, p1', p2, p2').

    Parameters
    ----------
    enter : tuple of 4 floats
        Swinging, a state inside this box hands over to the balance controller.
    leave : tuple of 4 floats
        Balancing, a state outside this box falls back to swinging (each >= enter's).
    """

    enter: tuple[float, float, float, float]
    leave: tuple[float, float, float, float]

    def inside(self, box: Sequence[float], d: Sequence[float]) -> bool:
        """Whether the deviations d are inside a box (|d_i| <= box_i for each i).

        Parameters
        ----------
        box : sequence of 4 floats
        d : sequence of 4 floats

        Returns
        -------
        bool
        """
        return all(abs(d[i]) <= box[i] for i in range(4))


@dataclass(frozen=True)
class SwingLaw:
    """The numbers of the swing-up law, written on the driven coordinate's acceleration a and mapped
    to the input by the model's u = c + s a (ibismc_sym.synthesis.swing_up):
    a = sat_A(k (E0 + shift - E) sgn(b)) - (p_d / tau^2 + 2 p_d' / tau),  u = sat_L(c + s a), the
    pumping term 0 where the pendulum is within `coast` of the upright, `shift` the adapted one
    (`adapt_target`).

    Parameters
    ----------
    gain, target, limit, centering, pump : float
        k, E0, L, tau, A (ibismc_sym.synthesis.swing_up.SwingUpLaw).
    driven_index : int
        The index of the driven coordinate in q (0 or 2); its velocity follows it.
    adapt : float, optional
        The target's adaptation per half swing (0: E0 throughout; `adapt_target`).
    band : float, optional
        The adapted target stays within E0 +- band, J.
    coast : float, optional
        Once the target has moved (shift != 0), with the pendulum within coast times the enter box's
        angle of the upright the pumping term is 0: the law only centres the driven coordinate, whose
        rate then comes into the enter box (0: pumps throughout).
    """

    gain: float
    target: float
    limit: float
    centering: float
    pump: float
    driven_index: int
    adapt: float = 0.0
    band: float = 0.0
    coast: float = 0.0

    @classmethod
    def of(cls, law: SwingUpLaw, state_names: Sequence[str]) -> SwingLaw:
        """The numbers of a synthesized swing-up law, its driven coordinate found in the state.

        Parameters
        ----------
        law : SwingUpLaw
        state_names : sequence of str
            The model's state names (p1, p1', p2, p2').

        Returns
        -------
        SwingLaw
        """
        return cls(gain=law.gain, target=law.target, limit=law.limit, centering=law.centering, pump=law.pump,
                   driven_index=list(state_names).index(law.driven), adapt=law.adapt, band=law.band,
                   coast=law.coast)


class SupervisorLike(Protocol):
    """What a supervised loop (ibismc_sym.simulation.swing_up_run) steps: `Supervisor`, or a
    backend's (ibismc_sym.controllers.supervisor_casadi.CasadiSupervisor).

    Attributes
    ----------
    law : SwingLaw
    pendulum_index : int
    mode, flags : int
    energy_value : float
    """

    law: SwingLaw
    pendulum_index: int
    mode: int
    flags: int
    energy_value: float

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """Start swinging.

        Parameters
        ----------
        q : sequence of floats
        ref : sequence of floats, optional

        Returns
        -------
        int
        """

    def step(self, q: Sequence[float], ref: Sequence[float] | None, dt: float) -> float:
        """One sample.

        Parameters
        ----------
        q : sequence of 4 floats
        ref : sequence of floats or None
        dt : float

        Returns
        -------
        float
            u.
        """


def swing_input(law: SwingLaw, q: Sequence[float], E: float, b: float, c: float = 0.0,
                s: float = 1.0, target: float | None = None, coast_angle: float = 0.0) -> tuple[float, bool]:
    """The swing-up law's u at the state q with the pendulum's energy E, b = d(dE/dt)/da and the
    input map u = c + s a.

    Parameters
    ----------
    law : SwingLaw
    q : sequence of 4 floats
    E, b : float
    c, s : float, optional
        The input map at q (default u = a: the law on the input itself).
    target : float, optional
        The energy to pump to (default the law's E0; the supervisor's adapted one, `adapt_target`).
    coast_angle : float, optional
        No pumping with the pendulum within this angle of the upright (the supervisor's: the law's
        coast times the enter box's angle).

    Returns
    -------
    (float, bool)
        u, and whether it (or its pumping term) was clamped to its bound.
    """
    direction = 1.0 if b >= 0.0 else -1.0  # sgn(0) = +1: the hanging rest gets its first push
    bound = law.pump
    goal = law.target if target is None else target
    pump = min(max(law.gain * (goal - E) * direction, -bound), bound)
    if abs(q[2 - law.driven_index]) < coast_angle:  # coasting over the top: no pumping
        pump = 0.0
    tau = law.centering
    j = law.driven_index
    accel = pump - (q[j] / (tau * tau) + 2.0 * q[j + 1] / tau)
    raw = c + s * accel
    if raw > law.limit:
        return law.limit, True
    if raw < -law.limit:
        return -law.limit, True
    return raw, abs(pump) >= bound


@dataclass(frozen=True)
class Adaptation:
    """The swing-up's adapted energy target and what its events need (the C's <name>_sup_state).

    Parameters
    ----------
    shift : float
        The target's shift from E0, J: the law pumps to E0 + shift (0 at init).
    rate_sign : int
        The sign of the pendulum's rate at the last sample it was not 0 (0: not yet seen).
    armed : int
        1 once E reached the target outside the enter box since the last event: the law then
        believes the swing complete, and the next turning point, or pass, judges it.
    """

    shift: float = 0.0
    rate_sign: int = 0
    armed: int = 0


def adapt_target(law: SwingLaw, enter: Sequence[float], state: Adaptation, w: Sequence[float],
                 E: float) -> Adaptation:
    """One sample of the target's adaptation, an integral per half swing on what the swing did.

    The law's E is computed with the file's parameters; on another plant E = E0 does not put the
    pendulum at the upright. Armed (E reached the target outside the box), a turning point of the
    pendulum (its rate changes sign) outside the enter box's angle fell short: the target rises by
    adapt times the potential missing there (-E, the rate being 0). A pass through the box's angle
    faster than its rate admits went over: the target falls by adapt times E's excess over the
    kinetic energy the box admits (E (1 - (enter rate / rate)^2), the potential about 0 there).
    The shift stays within +- band; adapt = 0 keeps E0.

    Parameters
    ----------
    law : SwingLaw
    enter : sequence of 4 floats
        The enter box's half-widths.
    state : Adaptation
        The state before this sample.
    w : sequence of 4 floats
        The state, the pendulum's angle wrapped.
    E : float
        The law's energy at w.

    Returns
    -------
    Adaptation
        The state after this sample (E0 + its shift is the target the law uses at it).
    """
    p = 2 - law.driven_index
    angle, rate = w[p], w[p + 1]
    sign = 1 if rate > 0.0 else (-1 if rate < 0.0 else state.rate_sign)
    shift, armed = state.shift, state.armed
    outside = abs(angle) > enter[p]
    if law.adapt > 0.0:
        if armed and state.rate_sign != 0 and sign != state.rate_sign:
            shift, armed = shift + law.adapt * max(-E, 0.0), 0
        elif armed and not outside and abs(rate) > enter[p + 1] and rate != 0.0:
            ratio = enter[p + 1] / rate
            shift, armed = shift - law.adapt * max(E, 0.0) * (1.0 - ratio * ratio), 0
        shift = min(max(shift, -law.band), law.band)
        if outside and E >= law.target + shift:
            armed = 1
    return Adaptation(shift, sign, armed)


def supervisor_step(mode: int, d: Sequence[float], region: HandOverRegion, balance_fault: bool) -> tuple[int, int]:
    """The mode rule: the next mode and the flags of the transition.

    Parameters
    ----------
    mode : int
        SWING or BALANCE before this sample.
    d : sequence of 4 floats
        The deviations (p1 - r, p1', wrapped p2, p2') at this sample.
    region : HandOverRegion
    balance_fault : bool
        The balance controller faulted at its last step.

    Returns
    -------
    (int, int)
        The mode for this sample and the flags FLAG_HANDED_OVER / FLAG_FELL_BACK.
    """
    if mode == SWING:
        return (BALANCE, FLAG_HANDED_OVER) if region.inside(region.enter, d) else (SWING, 0)
    if balance_fault or not region.inside(region.leave, d):
        return SWING, FLAG_FELL_BACK
    return BALANCE, 0


class Supervisor:
    """A Controller (ibismc_sym.controllers.base): swing-up, hand-over, balance, fall-back.

    Parameters
    ----------
    law : SwingLaw
    energy : callable
        (p1, p1', p2, p2') -> (E, b, c, s): the pendulum's energy, d(dE/dt)/da and the input map
        u = c + s a (a the driven coordinate's acceleration); (E, b) alone means u = a.
    region : HandOverRegion
    balance : Controller
        The balance controller (the IBISMC's backend, or a baseline).
    pendulum_index : int
        The pendulum's coordinate's index in q (0 or 2).

    Attributes
    ----------
    mode : int
        SWING or BALANCE at the last step.
    flags : int
        The supervisor's status bits of the last step (FLAG_*).
    energy_value : float
        E at the last step.
    """

    def __init__(self, law: SwingLaw, energy: Callable[..., tuple[float, ...]], region: HandOverRegion,
                 balance: Controller, pendulum_index: int):
        self.law, self._energy, self.region, self.balance = law, energy, region, balance
        self.pendulum_index = pendulum_index
        self.mode, self.flags, self.energy_value = SWING, 0, float("nan")
        self.u, self.U, self.sigma = 0.0, 0.0, 0.0
        self.e: Sequence[float] = (0.0, 0.0, 0.0, 0.0)
        self.x: Sequence[float] = (0.0, 0.0, 0.0, 0.0)
        self._balance_status = 0
        self.adaptation = Adaptation()

    def _coast_angle(self) -> float:
        """No pumping within this angle of the upright: the law's coast times the enter box's angle,
        once the target has moved (shift != 0; on the file's own plant the first approach is caught)."""
        if self.adaptation.shift == 0.0:
            return 0.0
        return self.law.coast * self.region.enter[self.pendulum_index]

    @property
    def status(self) -> int:
        """The balance controller's interface.Status bits while balancing, 0 while swinging."""
        return self._balance_status if self.mode == BALANCE else 0

    def _wrapped(self, q: Sequence[float]) -> list[float]:
        w = [float(v) for v in q]
        w[self.pendulum_index] = wrap(w[self.pendulum_index])
        return w

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """Start swinging (the mode rule hands over at the first step where the state is in `enter`).

        Parameters
        ----------
        q : sequence of 4 floats
        ref : sequence of floats, optional

        Returns
        -------
        int
            0.
        """
        self.mode, self.flags, self._balance_status = SWING, 0, 0
        self.adaptation = Adaptation()
        return 0

    def step(self, q: Sequence[float], ref: Sequence[float] | None, dt: float) -> float:
        """One sample: the mode rule, then the law of the mode.

        Parameters
        ----------
        q : sequence of 4 floats
        ref : sequence of floats or None
            The reference chain r0..r4 (None: 0).
        dt : float
            The time to the next sample.

        Returns
        -------
        float
            u.
        """
        w = self._wrapped(q)
        r = 0.0 if ref is None else float(ref[0])
        try:
            values = tuple(self._energy(*w))
            E, b, c, s = values if len(values) == 4 else (*values, 0.0, 1.0)
        except (ValueError, ZeroDivisionError, OverflowError):  # math raises where libm gives NaN
            E, b, c, s = math.nan, math.nan, math.nan, math.nan
        if not (all(math.isfinite(v) for v in (*w, r, E, b, c, s, dt)) and dt >= 0.0):
            self.mode, self.flags, self.u, self.energy_value, self._balance_status = SWING, FLAG_NONFINITE, 0.0, 0.0, 0
            return 0.0
        self.energy_value = float(E)
        d = (w[0] - r, w[1], w[2], w[3])
        fault = bool(int(self._balance_status) & ~int(interface.INFORMATIONAL_STATUS))
        self.mode, self.flags = supervisor_step(self.mode, d, self.region, fault and self.mode == BALANCE)
        if self.flags & FLAG_HANDED_OVER:
            self.balance.reset(w, ref)
        if self.mode == BALANCE:
            self.u = float(self.balance.step(w, ref, dt))
            self._balance_status = int(self.balance.status)
            self.U, self.sigma = float(self.balance.U), float(self.balance.sigma)
            self.e, self.x = self.balance.e, self.balance.x
            self.flags |= FLAG_BALANCE
            return self.u
        self._balance_status = 0
        self.adaptation = adapt_target(self.law, self.region.enter, self.adaptation, w, float(E))
        u, clamped = swing_input(self.law, w, float(E), float(b), float(c), float(s),
                                 self.law.target + self.adaptation.shift, self._coast_angle())
        self.u = u if math.isfinite(u) else 0.0
        if not math.isfinite(u):
            self.flags |= FLAG_NONFINITE
        self.U, self.sigma = 0.0, 0.0
        if clamped:
            self.flags |= FLAG_SWING_SATURATED
        return self.u
