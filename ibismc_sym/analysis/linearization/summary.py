"""The IBISMC's and the LQR's linearizations as the reports hold them (synthesis.json, metrics.json),
and the sample rate down to which the continuous-time certificate carries to the sampled loop."""

from __future__ import annotations

import math
from typing import Any

from threadpoolctl import threadpool_limits

from ibismc_sym.analysis.linearization.linearize import closed_loop_linearization, lqr_linearization
from ibismc_sym.analysis.linearization.loop import LinearizationError
from ibismc_sym.analysis.linearization.modes import slowest_mode_warning
from ibismc_sym.analysis.linearization.sampled import (
    SCAN_START_S,
    ibismc_sampled_loop,
    largest_stable_period,
    lqr_sampled_loop,
    spectral_radius,
)
from ibismc_sym.analysis.linearization.sampled_decrease import sampled_decrease
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.outputs import json_ready
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["linearization_dict", "sampled_dict", "sampled_period_warning", "CHECKED_RATES_HZ"]

CHECKED_RATES_HZ = (1000.0, 100.0)  # the rates issue 29 names, checked beside the model's own
# The matrices here are 4x4 to 9x9: OpenBLAS's threads only add their wake-ups to each call (an
# expm of the sampled loop took 0.7 ms of CPU with two threads, 0.02 ms with one), so the
# analyses run on one
_ONE_THREAD = threadpool_limits.wrap(limits=1, user_api="blas")


@per_synthesis
@_ONE_THREAD
def linearization_dict(s: Synthesis) -> dict[str, Any]:
    """The closed loop linearized at the equilibrium, IBISMC and LQR.

    Eigenvalues, slowest time constant, smallest damping ratio and a warning when the slowest
    mode is slower than the simulation; numbers rounded to 8 significant digits so the file
    does not depend on the last bits of the eigenvalue solver (the independent derivation of A
    is checked in the test suite, `ibismc_sym.analysis.linearization.sympy_jacobian`).  Computed once
    per synthesis.

    Parameters
    ----------
    s : Synthesis

    Returns
    -------
    dict
        ``{"ibismc": ..., "lqr": ...}``, each the linearization's JSON without A, or ``{"error": text}``.
    """
    out: dict[str, Any] = {}
    for name, make in (("ibismc", closed_loop_linearization), ("lqr", lqr_linearization)):
        try:
            lin = make(s)
        except (LinearizationError, ValueError, ArithmeticError) as err:
            out[name] = {"error": str(err)}
            continue
        entry = json_ready(lin.to_json(), digits=8)
        entry.pop("A", None)  # the eigenvalues say it; A is in the Python API
        entry["warning"] = slowest_mode_warning(lin, s.model.simulation.duration)
        out[name] = entry
    return out


def sampled_period_warning(model_period: float, largest: float | None) -> str:
    """The warning when the model's controller period is not below the largest stable one.

    Parameters
    ----------
    model_period : float
        simulation.controller_period, s.
    largest : float or None
        The IBISMC's largest stable period at rest, s (None: not computed).

    Returns
    -------
    str
        The warning, or "" where the period is shorter.
    """
    if largest is None or model_period < largest:
        return ""
    if largest == 0:
        return ("the sampled loop linearized at rest is not stable at any period tried (from "
                f"{SCAN_START_S:g} s): the continuous-time loop at rest is not stable, so the certificate's claim "
                "carries to no sampled loop; see the linearization's eigenvalues")
    return (f"the controller period {model_period:g} s is not shorter than {largest:.4g} s, the longest for "
            "which the sampled loop linearized at rest is stable: the continuous-time certificate does not "
            "carry to this sampled loop; shorten simulation.controller_period (or raise the rate of the rig's "
            "controller), or lower the fastest gains")


def _one(loop, periods) -> dict[str, Any]:
    largest = largest_stable_period(lambda T: spectral_radius(loop, T))
    if 0 < largest < math.inf:
        largest = float(f"{largest:.4g}")  # the bisection's tolerance is 1e-4 relative: its digits, no more
    return {"largest_stable_period_s": largest if math.isfinite(largest) else None,
            "rate_hz": float(f"{1.0 / largest:.4g}") if 0 < largest < math.inf else None,
            "margin": {f"{1.0 / T:g} Hz": 1.0 - spectral_radius(loop, T) for T in periods}}


@per_synthesis
@_ONE_THREAD
def sampled_dict(s: Synthesis) -> dict[str, Any]:
    """The sampled-data statement: the longest controller period for which the sampled loop at rest
    is stable, IBISMC and LQR, and the certificate's V checked on the sampled loop.

    The loop is the plant with a zero-order hold over the period and the generated law with its
    integrators advanced by forward Euler, as the generated step does (ibismc_sym.analysis.linearization.sampled).
    The spectral radii are at the model's period and at CHECKED_RATES_HZ; V's decrease is checked on
    the nonlinear sampled loop at the model's period and at 100 Hz (`sampled_decrease`).

    Parameters
    ----------
    s : Synthesis

    Returns
    -------
    dict
        ``model_period_s``, ``ibismc`` and ``lqr`` (``largest_stable_period_s``, ``rate_hz``,
        ``margin`` by rate: 1 - the spectral radius, > 0 where stable), ``lyapunov_decrease`` (one entry
        a period), ``method`` and
        ``warning`` ("" when the model's period is shorter than the IBISMC's longest); or
        ``{"error": text}``.
    """
    h = float(s.model.simulation.controller_period)
    periods = sorted({h, *(1.0 / r for r in CHECKED_RATES_HZ)})
    try:
        out: dict[str, Any] = {"model_period_s": h, "ibismc": _one(ibismc_sampled_loop(s), periods)}
        try:
            out["lqr"] = _one(lqr_sampled_loop(s), periods)
        except (LinearizationError, ValueError, ArithmeticError) as err:
            out["lqr"] = {"error": str(err)}
        out["lyapunov_decrease"] = [sampled_decrease(s, T) for T in sorted({h, 0.01})]
    except (LinearizationError, ValueError, ArithmeticError, RuntimeError) as err:
        return {"error": str(err)}
    out["method"] = ("the plant linearized at rest with a zero-order hold over the period (scipy.linalg.expm), "
                     "the generated law linearized with its integrators advanced by forward Euler as the "
                     "generated step advances them; largest period by a geometric scan then bisection "
                     "(relative 1e-4) on the spectral radius")
    if s.model.switching == "sign":
        out["method"] += ("; sign switching: its discontinuous term is left out, as in the linearization, so below "
                          "the longest period the sampled loop may settle into a chattering band (kappa5 and the "
                          "period set its width) rather than to rest")
    out["warning"] = sampled_period_warning(h, out["ibismc"]["largest_stable_period_s"])
    return json_ready(out, digits=6)
