"""The swing-up supervisor's step as a CasADi Function, beside the law's (codegen.casadi_export).

    f = supervisor_function(synthesis, law)
    mode, flags, u, energy, chi, z, adapt = f(mode, fault, q, chi, z, ref, dt, params, sup, adapt)

One sample of ``<name>_step_supervised`` (templates/supervisor.c.j2) as one SX graph: the pendulum's
angle wrapped to (-pi, pi], the finiteness checks, the mode rule with hysteresis (enter box while
swinging, leave box or a fault of the balance law while balancing), the pumping law with its bounds
and centering term, and the balance law's u (the `law` Function of ``<name>.casadi``) at the
integral state it is stepped from: the caller's (chi, z), or at the hand-over the one its init gives
(chi = 0, z = -e4 clamped to +-state_limit, so sigma = 0), 0 where it is not finite.  Inputs:

    mode     the mode before this sample (interface.SUP_SWING 0, SUP_BALANCE 1)
    fault    1 where the balance law's status at its last step had a fault bit (interface.is_fault)
    q[4], chi[3], z, ref[5], dt, params[n]   as the law's (params in flat_param_names order)
    sup[16]  the supervisor's parameters, interface.supervisor_flat_names() order
    adapt[3] the swing-up law's own state before this sample (interface.SUPERVISOR_ADAPT_STATE:
             shift, rate_sign, armed; zeros at init)

Outputs (mode_out, flags, u, energy, chi_used, z_used, adapt_out): the mode that ran, its flags
(interface.SupervisorFlag bits, as a real), u, E, the (chi, z) the balance law's u was computed
from, and the swing-up law's state after this sample (advanced where it swung, else as it was).
What is not in the graph is what the law's own graph leaves out (codegen.casadi_export): the
balance law's status logic and its integrators' advance, which the caller's balance controller
does (ibismc_sym.controllers.supervisor_casadi).
Every quantity is computed in the C's order of operations, so the two agree to rounding.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import casadi as ca

from ibismc_sym.codegen.casadi_export import SympyToCasadi, functions, pack_functions
from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.codegen.supervisor import sup_vector
from ibismc_sym.core import interface
from ibismc_sym.synthesis.swing_up import SwingUpLaw

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["SUPERVISOR_FUNCTION", "supervisor_function", "serialize_supervisor", "sup_vector"]

SUPERVISOR_FUNCTION = "supervisor"
_F = interface.SupervisorFlag


def _finite(v: Any) -> Any:
    return ca.fabs(v) < ca.inf  # false for NaN and +-inf


def _den(v: Any) -> Any:
    """The C's SUP_DEN: an exact 0 becomes NaN (reported NONFINITE), no division by zero."""
    return ca.if_else(v != 0, v, math.nan)


def _adapt(s: dict[str, Any], state: Any, w: list[Any], energy: Any, pend: int) -> tuple[Any, Any, Any]:
    """<name>_sup_adapt (ibismc_sym.controllers.supervisor.adapt_target): the state after one sample."""
    shift0, sign0, armed0 = state[0], state[1], state[2]
    angle, rate = w[pend], w[pend + 1]
    enter_angle, enter_rate = s[f"enter{pend + 1}"], s[f"enter{pend + 2}"]
    sign = ca.if_else(rate > 0, 1.0, ca.if_else(rate < 0, -1.0, sign0))
    outside = ca.fabs(angle) > enter_angle
    turn = (armed0 != 0) * (sign0 != 0) * (sign != sign0)
    passed = (1 - turn) * (armed0 != 0) * (1 - outside) * (ca.fabs(rate) > enter_rate) * (rate != 0)
    ratio = enter_rate / _den(rate)
    shift = ca.if_else(turn, shift0 + (s["adapt"] * ca.fmax(-energy, 0.0)),
                       ca.if_else(passed, shift0 - ((s["adapt"] * ca.fmax(energy, 0.0)) * (1.0 - (ratio * ratio))),
                                  shift0))
    armed = ca.if_else(turn + passed, 0.0, armed0)
    shift = ca.fmin(ca.fmax(shift, -s["band"]), s["band"])
    armed = ca.if_else(outside * (energy >= (s["energy"] + shift)), 1.0, armed)
    on = s["adapt"] > 0
    return ca.if_else(on, shift, shift0), sign, ca.if_else(on, armed, armed0)


def supervisor_function(synthesis: Synthesis, law: SwingUpLaw) -> Any:
    """The CasADi Function of one supervised sample (the module's docstring).

    Parameters
    ----------
    synthesis : Synthesis
        The certified synthesis whose law is the balance controller.
    law : SwingUpLaw
        The swing-up law (ibismc_sym.synthesis.swing_up.swing_up_law).

    Returns
    -------
    casadi.Function
        Named `SUPERVISOR_FUNCTION`.
    """
    le = law_expressions(synthesis)
    m = synthesis.model
    balance = functions(le)["law"]
    names = le.flat_param_names
    mode, fault, z, dt = (ca.SX.sym(n) for n in ("mode", "fault", "z", "dt"))
    q, chi, ref = ca.SX.sym("q", 4), ca.SX.sym("chi", 3), ca.SX.sym("ref", 5)
    params = ca.SX.sym("params", len(names))
    sup = ca.SX.sym("sup", len(interface.supervisor_flat_names()))
    adapt = ca.SX.sym("adapt", len(interface.SUPERVISOR_ADAPT_STATE))
    s = dict(zip(interface.supervisor_flat_names(), ca.vertsplit(sup)))
    pend, driven = m.state_names.index(law.pendulum), m.state_names.index(law.driven)
    two_pi, pi = 6.283185307179586, 3.141592653589793
    wr = ca.fmod(q[pend] + pi, two_pi)
    wr = ca.if_else(wr <= 0, wr + two_pi, wr) - pi
    wr = ca.if_else(_finite(q[pend]), wr, q[pend])
    w = [wr if i == pend else q[i] for i in range(4)]
    walk = SympyToCasadi({sym: w[i] for i, sym in enumerate(m.state_symbols)})
    energy, b = walk(law.energy), walk(law.rate_gain)
    c, slope = walk(law.input_offset), walk(law.input_slope)
    r = ref[0]
    finite = (_finite(r) * _finite(energy) * _finite(b) * _finite(c) * _finite(slope) * _finite(dt)
              * (dt >= 0))
    for v in w:
        finite = finite * _finite(v)
    d = [w[0] - r, w[1], w[2], w[3]]
    in_enter: Any = 1
    in_leave: Any = 1
    for i in range(4):
        in_enter = in_enter * (ca.fabs(d[i]) <= s[f"enter{i + 1}"])
        in_leave = in_leave * (ca.fabs(d[i]) <= s[f"leave{i + 1}"])
    balancing = mode == interface.SUP_BALANCE
    handed_over = (1 - balancing) * in_enter
    fell_back = balancing * ca.logic_or(fault * balancing, 1 - in_leave)
    balance_now = ca.if_else(balancing, 1 - fell_back, handed_over)
    shift, rate_sign, armed = _adapt(s, adapt, w, energy, pend)
    # the pumping law, in the order of <name>_sup_swing
    direction = ca.if_else(b >= 0, 1.0, -1.0)
    bound = s["pump"]
    tau = s["centering"]
    pump = ca.fmin(ca.fmax((s["gain"] * ((s["energy"] + shift) - energy)) * direction, -bound), bound)
    coasting = (shift != 0) * (ca.fabs(w[pend]) < (s["coast"] * s[f"enter{pend + 1}"]))  # once the target moved
    pump = ca.if_else(coasting, 0.0, pump)
    drive = pump - ((w[driven] / _den(tau * tau)) + ((2.0 * w[driven + 1]) / _den(tau)))
    raw = c + (slope * drive)  # u = c + s a: the driven coordinate's acceleration through the input map
    above, below = raw > s["limit"], raw < -s["limit"]
    u_swing = ca.if_else(above, s["limit"], ca.if_else(below, -s["limit"], raw))
    clamped = ca.logic_or(ca.logic_or(above, below), ca.fabs(pump) >= bound)
    swing_ok = _finite(u_swing)
    # the balance law from its state: at the hand-over, its init's (chi = 0, z = -e4, clamped)
    wq = ca.vertcat(*w)
    zero3 = ca.SX.zeros(3)
    e_init = balance(wq, zero3, 0, ref, params)[3]
    limit = params[names.index("state_limit")]
    z_init = ca.fmin(ca.fmax(-e_init[3], -limit), limit)
    chi_b = ca.if_else(handed_over, zero3, chi)
    z_b = ca.if_else(handed_over, z_init, z)
    u_balance = balance(wq, chi_b, z_b, ref, params)[0]
    u_balance = ca.if_else(_finite(u_balance), u_balance, 0.0)  # as the C step's u where the law is not finite
    flags = (handed_over * int(_F.HANDED_OVER) + fell_back * int(_F.FELL_BACK)
             + balance_now * int(_F.BALANCE_RAN)
             + (1 - balance_now) * (clamped * int(_F.SWING_SATURATED) + (1 - swing_ok) * int(_F.NONFINITE)))
    u = ca.if_else(balance_now, u_balance, ca.if_else(swing_ok, u_swing, 0.0))
    mode_out = ca.if_else(balance_now, interface.SUP_BALANCE, interface.SUP_SWING)
    swung = finite * (1 - balance_now)  # the law's state advances only where it ran
    adapt_out = ca.vertcat(*(ca.if_else(swung, new, adapt[i]) for i, new in enumerate((shift, rate_sign, armed))))
    outputs = [ca.if_else(finite, mode_out, interface.SUP_SWING),
               ca.if_else(finite, flags, int(_F.NONFINITE)), ca.if_else(finite, u, 0.0),
               ca.if_else(finite, energy, 0.0), chi_b, z_b, adapt_out]
    return ca.Function(SUPERVISOR_FUNCTION, [mode, fault, q, chi, z, ref, dt, params, sup, adapt], outputs,
                       ["mode", "fault", "q", "chi", "z", "ref", "dt", "params", "sup", "adapt"],
                       ["mode_out", "flags", "u", "energy", "chi_used", "z_used", "adapt_out"])


def serialize_supervisor(synthesis: Synthesis, law: SwingUpLaw) -> bytes:
    """The bytes of ``<name>_supervisor.casadi``: the Function list [supervisor].

    Parameters
    ----------
    synthesis : Synthesis
    law : SwingUpLaw

    Returns
    -------
    bytes
        casadi.FileSerializer's output (ibismc_sym.codegen.casadi_export.load reads it by name).
    """
    return pack_functions([supervisor_function(synthesis, law)])
