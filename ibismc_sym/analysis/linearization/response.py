"""The closed loop simulated from rest under a constant disturbance: e1 = x1 - r, p1 - r and p2
sampled at given instants, for the IBISMC or the LQR."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym.analysis.linearization.equilibria import _guess
from ibismc_sym.analysis.linearization.loop import CONTROLLERS, LinearizationError, _ibismc_loop, _param_vector
from ibismc_sym.analysis.linearization.steady_state import _numeric_in_q
from ibismc_sym.controllers import make_controller
from ibismc_sym.model.scenarios import CHANNELS
from ibismc_sym.simulation.closed_loop import simulate
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS, Plant
from ibismc_sym.synthesis.conditions import reference_function
from ibismc_sym.synthesis.lqr import lqr_design
from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["DisturbanceResponse", "disturbance_response"]


@dataclass(frozen=True)
class DisturbanceResponse:
    """e1 = x1 - r and p1 - r of a simulated run from rest under a constant disturbance.

    Parameters
    ----------
    controller : str
        "IBISMC" or "LQR".
    channel : str
        One of CHANNELS.
    d : float
        The disturbance.
    times : tuple of float
        The sample times, s.
    e1, offset_p1, offset_p2 : tuple of float
        x1 - r, p1 - r and p2 - p2 at the equilibrium, at each time.
    status, message : str
        The run's status and message (ibismc_sym.simulation.closed_loop).
    """

    controller: str
    channel: str
    d: float
    times: tuple[float, ...]
    e1: tuple[float, ...]
    offset_p1: tuple[float, ...]
    offset_p2: tuple[float, ...]
    status: str
    message: str

    def to_json(self) -> dict[str, Any]:
        """The result as JSON.

        Returns
        -------
        dict
            A JSON-ready dict of every field.
        """
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()}


def _disturbed_plant(synthesis: Synthesis, d: float, channel: str, substeps: int, params: Mapping[str, float] | None):
    """The simulator's Plant with the constant disturbance in place of simulation.disturbance."""
    m = synthesis.model
    p1, p2 = m.unactuated.name, m.actuated.name
    d_ = sympy.Float(d)
    table = {"unactuated": {p1: d_}, "actuated": {p2: d_}, "matched": {p1: m.M12 * d_, p2: m.M22 * d_}}
    if channel not in table:
        raise LinearizationError(f"unknown disturbance channel {channel!r}; choose one of {', '.join(CHANNELS)}")
    model = dataclasses.replace(m, simulation=dataclasses.replace(m.simulation, disturbance=table[channel]))
    return Plant(dataclasses.replace(synthesis, model=model), substeps, params=params)


def disturbance_response(synthesis: Synthesis, d: float, channel: str, controller: str = "ibismc",
                         times: Sequence[float] = (5.0, 10.0, 30.0), backend: str = "c",
                         period: float | None = None, workdir: str | os.PathLike | None = None,
                         params: Mapping[str, float] | None = None) -> DisturbanceResponse:
    """Simulate from rest under a constant disturbance and sample e1 = x1 - r and p1 - r.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    d : float
        The disturbance (see disturbance_steady_state).
    channel : str
        One of CHANNELS.
    controller : str
        "ibismc" (the generated code through `backend`) or "lqr".
    times : sequence of float
        Sampling instants in seconds; the run lasts until the last one.
    backend : str
        The IBISMC backend for simulate.make_controller ("c", "python", "casadi", "sympy").
    period : float, optional
        The controller period (the model's when None).
    workdir : path, optional
        Where the generated code goes (a temporary folder when None).
    params : mapping of str to float, optional
        Parameter overrides for the controller and the plant, as for closed_loop_linearization
        (the LQR and the plant take the model parameters among them).

    Returns
    -------
    DisturbanceResponse
        e1, p1 - r and p2 at each instant (nan after a run that ended early), and the run's status.
    """
    if controller not in CONTROLLERS:
        raise LinearizationError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    m = synthesis.model
    loop = _ibismc_loop(synthesis)
    P = _param_vector(loop, params)
    model_params = {k: v for k, v in (params or {}).items() if k in m.parameters}
    plant = _disturbed_plant(synthesis, d, channel, DEFAULT_SUBSTEPS, model_params)
    if controller == "ibismc":
        ctrl = make_controller(synthesis, backend, workdir, params)
    else:  # designed on the plant with the model parameters given, as lqr_linearization
        K = lqr_design(synthesis, params=model_params or None).K
        ctrl = make_controller(synthesis, "c" if backend == "c" else "python",
                               params={**model_params, **{f"k{i + 1}": k for i, k in enumerate(K)}}, kind="lqr")
    r0 = reference_function(synthesis)(0.0)[0]
    q0 = _guess(synthesis, loop, 8, P, np.array([r0, 0, 0, 0, 0]))[:4]
    names = m.state_names
    res = simulate(synthesis, ctrl, duration=float(max(times)), period=period, plant=plant,
                   initial=dict(zip(names, (float(v) for v in q0))))
    x1 = _numeric_in_q(synthesis, synthesis.regular_form.q_to_x[0], P, loop.names)
    samples = []
    for t in times:
        k = int(np.argmin(np.abs(res.t - t)))
        ok = abs(res.t[k] - t) <= 0.5 * (res.t[1] - res.t[0] if len(res.t) > 1 else 1.0)
        q = res.q[k]
        samples.append((x1(*q) - r0, q[0] - r0, q[2] - q0[2]) if ok else (math.nan,) * 3)
    e1, p1, p2 = (tuple(float(s[i]) for s in samples) for i in range(3))
    return DisturbanceResponse("IBISMC" if controller == "ibismc" else "LQR", channel, float(d),
                               tuple(float(t) for t in times), e1, p1, p2, res.status, res.message)
