"""The closed loop at rest under a constant disturbance: its steady state, the offsets of p1, p2
and e1 it leaves, and the structural floor G(p2*) - G(0) of regulating x1 instead of p1."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.analysis.linearization.equilibria import _equilibrium
from ibismc_sym.analysis.linearization.loop import (
    CONTROLLERS,
    LinearizationError,
    _evaluate,
    _ibismc_loop,
    _lqr,
    _param_vector,
    _reference,
)
from ibismc_sym.model.scenarios import CHANNELS
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["SteadyState", "structural_floor", "disturbance_steady_state", "disturbance_steady_states"]


@dataclass(frozen=True)
class SteadyState:
    """The closed loop at rest under a constant disturbance.

    Parameters
    ----------
    controller : str
        "IBISMC" or "LQR".
    channel : str
        One of CHANNELS.
    d : float
        The disturbance (an acceleration, or for "matched" a value of U).
    q : tuple of float
        (p1, p1', p2, p2') at rest.
    chi, z : tuple of float or None, float or None
        The IBISMC's integrators at rest (None for the LQR).
    u : float
        The physical input that holds the disturbance.
    offset_p1, offset_p2 : float
        p1 - r and p2 - p2 at the undisturbed equilibrium.
    e1 : float
        x1 - r = p1 - G(p2) - r; 0 with integral action.
    structural_floor : float
        G(p2) - G(p2 at the undisturbed equilibrium): the part of offset_p1 that regulating x1
        instead of p1 leaves.
    regime : str
        "smooth", or "sliding" (sign switching held on sigma = 0 by its equivalent value).
    residual : float
        max |f| at the solution.
    """

    controller: str
    channel: str
    d: float
    q: tuple[float, float, float, float]
    chi: tuple[float, float, float] | None
    z: float | None
    u: float
    offset_p1: float
    offset_p2: float
    e1: float
    structural_floor: float
    regime: str
    residual: float

    def to_json(self) -> dict[str, Any]:
        """The result as JSON.

        Returns
        -------
        dict
            A JSON-ready dict of every field.
        """
        out = dataclasses.asdict(self)
        out["q"] = list(self.q)
        out["chi"] = None if self.chi is None else list(self.chi)
        return out


def _disturbance_vector(channel: str, d: float) -> np.ndarray:
    if channel not in CHANNELS:
        raise LinearizationError(f"unknown disturbance channel {channel!r}; choose one of {', '.join(CHANNELS)}")
    v = np.zeros(3)
    v[CHANNELS.index(channel)] = float(d)
    return v


def _numeric_in_q(synthesis: Synthesis, expr: sympy.Expr, P: np.ndarray, names: Sequence[str]):
    m = synthesis.model
    values = {s: P[list(names).index(n)] for s, n in zip(m.parameter_symbols, m.parameters)}
    return sympy.lambdify(list(m.state_symbols), sympy.sympify(expr).xreplace(values), modules="math")


def structural_floor(synthesis: Synthesis, p2: float, params: Mapping[str, float] | None = None) -> float:
    """G(p2) - G(0): where p1 rests when x1 = p1 - G(p2) is regulated to the reference and p2 is held tilted.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesis whose regular form gives G.
    p2 : float
        The actuated coordinate at rest.
    params : mapping of str to float, optional
        Overrides of the model parameters.

    Returns
    -------
    float
        The offset of p1 from the reference that the design leaves by construction.
    """
    m, rf = synthesis.model, synthesis.regular_form
    values = {s: float((params or {}).get(n, v)) for s, n, v in
              zip(m.parameter_symbols, m.parameters, m.parameters.values())}
    G = sympy.sympify(rf.G).xreplace(values)
    return float(G.subs(rf.p2, p2)) - float(G.subs(rf.p2, 0))


def disturbance_steady_state(synthesis: Synthesis, d: float, channel: str, controller: str = "ibismc",
                             params: Mapping[str, float] | None = None) -> SteadyState:
    """The closed loop's equilibrium under a constant disturbance, and its offsets.

    With integral action (eta1 > 0) the IBISMC's equilibrium has e1 = x1 - r = 0 exactly:
    chi1' = e1 vanishes only there.  The design regulates x1 = p1 - G(p2), so p1 keeps the
    structural offset G(p2*) - G(0).  The LQR has no integral action: its offsets are the
    static gain of the loop.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    d : float
        The disturbance: an acceleration on p1'' ("unactuated") or p2'' ("actuated"), or a value
        of U ("matched": p1'' += M12 d, p2'' += M22 d).
    channel : str
        One of CHANNELS.
    controller : str
        "ibismc" (the generated law) or "lqr" (the baseline with its default weights).
    params : mapping of str to float, optional
        Parameter overrides, as for closed_loop_linearization (model parameters only for "lqr").

    Returns
    -------
    SteadyState
        The state at rest, the input, the offsets of p1, p2 and e1, and the structural floor.

    Raises
    ------
    LinearizationError
        When the loop has no equilibrium near the linearization's guess (e.g. the disturbance is
        more than the input can hold), or the channel or controller is unknown.
    """
    if controller not in CONTROLLERS:
        raise LinearizationError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    dvec = _disturbance_vector(channel, d)
    if controller == "ibismc":
        loop, n = _ibismc_loop(synthesis), 8
        P = _param_vector(loop, params)
    else:
        _, _, loop, P = _lqr(synthesis, None, params)
        n = 4
    ref, _ = _reference(synthesis)
    w_eq, _, _, _ = _equilibrium(synthesis, loop, n, P, ref, np.zeros(3))
    _, A, E = _evaluate(loop, w_eq, P, ref, np.zeros(3))
    try:  # the linearization's guess: A dw + E d = 0
        guess = w_eq - np.linalg.solve(A, E @ dvec)
    except np.linalg.LinAlgError:
        guess = w_eq
    w, regime, residual, u = _equilibrium(synthesis, loop, n, P, ref, dvec, guess)
    x1 = _numeric_in_q(synthesis, synthesis.regular_form.q_to_x[0], P, loop.names)
    mp = {n_: P[list(loop.names).index(n_)] for n_ in synthesis.model.parameters}
    floor = structural_floor(synthesis, w[2], mp) - structural_floor(synthesis, w_eq[2], mp)
    return SteadyState(
        controller="IBISMC" if n == 8 else "LQR", channel=channel, d=float(d),
        q=tuple(float(v) for v in w[:4]),  # type: ignore[arg-type]
        chi=tuple(float(v) for v in w[4:7]) if n == 8 else None,  # type: ignore[arg-type]
        z=float(w[7]) if n == 8 else None, u=u,
        offset_p1=float(w[0] - ref[0]), offset_p2=float(w[2] - w_eq[2]),
        e1=float(x1(*w[:4]) - ref[0]), structural_floor=floor, regime=regime, residual=residual)


def disturbance_steady_states(synthesis: Synthesis, d: float, channels: Sequence[str] = CHANNELS,
                              params: Mapping[str, float] | None = None) -> list[SteadyState]:
    """disturbance_steady_state for the IBISMC and the LQR on each channel.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    d : float
        The disturbance (see disturbance_steady_state).
    channels : sequence of str
        Channels from CHANNELS.
    params : mapping of str to float, optional
        Overrides of the IBISMC's parameters (the LQR gets the model parameters among them).

    Returns
    -------
    list of SteadyState
        IBISMC then LQR for each channel in turn.
    """
    lqr_params = {k: v for k, v in (params or {}).items() if k in synthesis.model.parameters}
    return [disturbance_steady_state(synthesis, d, ch, c, params if c == "ibismc" else lqr_params)
            for ch in channels for c in CONTROLLERS]
