"""The region of attraction in MuJoCo's own integration: the IBISMC beside the LQR baseline.

Each start (p1_0, p2_0) of a grid, at rest, runs in MuJoCo (ibismc_sym.simulation.mujoco) with the
generated controller, and again with the LQR baseline's generated code, under the actuator's own
ctrlrange (MuJoCo clamps both controllers' ctrl the same way), and is settled by one rule for both
(`ibismc_sym.simulation.mujoco.BANDS` at every sample of the last second).  The controllers may be
sampled slower than MuJoCo integrates: `period` is the controller's, `timestep` MuJoCo's.  Each
run also says whether MuJoCo's end stops acted (`MujocoRun.beyond_range`: a limited joint passed
its range), which the model file, and so the design, does not have: a start "settled" by the
cart striking the end of its rail is one to count apart.

`domain_grid` is the grid that spans the model file's domain: 98 % of each coordinate's range
(the region-of-attraction map's margin, `ibismc_sym.analysis.tuning.region.box_limits`), which for
an imported MJCF is the joints' ranges where MuJoCo limits them and the tool's own domain
elsewhere (a cart-pole's pole: short of horizontal).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ibismc_sym.analysis.tuning.region import box_limits
from ibismc_sym.controllers import make_controller
from ibismc_sym.core.errors import UsageError
from ibismc_sym.simulation.mujoco import MujocoPlant, run_in_mujoco

__all__ = ["region_of_attraction", "region_runs", "domain_grid"]


def domain_grid(synthesis: Any, n1: int, n2: int) -> tuple[np.ndarray, np.ndarray]:
    """An n1 x n2 grid of (p1_0, p2_0) over 98 % of the model's domain of p1 and p2, ends included.

    Parameters
    ----------
    synthesis : Synthesis
    n1, n2 : int
        Points in p1 and in p2.

    Returns
    -------
    p1_values, p2_values : numpy.ndarray

    Raises
    ------
    UsageError
        A coordinate the domain does not bound (no range to span).
    """
    (lo1, hi1), (lo2, hi2) = box_limits(synthesis)
    names = synthesis.model.state_names
    for name, lo, hi in ((names[0], lo1, hi1), (names[2], lo2, hi2)):
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise UsageError(f"the domain of {name} is not bounded: give the grid's range of {name}")
    return np.linspace(lo1, hi1, n1), np.linspace(lo2, hi2, n2)


def region_of_attraction(synthesis: Any, mjcf: str | Path, p1_values: Sequence[float], p2_values: Sequence[float],
                         duration: float = 8.0, backend: str = "auto", actuator: str | None = None,
                         period: float | None = None, timestep: float | None = None) -> dict[str, np.ndarray]:
    """Which starts (p1_0, p2_0), at rest, the IBISMC and the LQR baseline settle from, in MuJoCo.

    Parameters
    ----------
    synthesis : Synthesis
        Of the model file imported from `mjcf`.
    mjcf : str or pathlib.Path
    p1_values, p2_values : sequence of float
        The grid's starts.
    duration, backend, actuator, period, timestep : optional
        As `region_runs`.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"ibismc"`` and ``"lqr"``: booleans of shape (len(p2_values), len(p1_values)), True where settled.
    """
    runs = region_runs(synthesis, mjcf, p1_values, p2_values, duration, backend, actuator, period, timestep)
    return {name: np.vectorize(lambda r: r.settled, otypes=[bool])(grid) for name, grid in runs.items()}


def region_runs(synthesis: Any, mjcf: str | Path, p1_values: Sequence[float], p2_values: Sequence[float],
                duration: float = 8.0, backend: str = "auto", actuator: str | None = None,
                period: float | None = None, timestep: float | None = None) -> dict[str, np.ndarray]:
    """The IBISMC's and the LQR baseline's run in MuJoCo from each start (p1_0, p2_0) at rest.

    Parameters
    ----------
    synthesis : Synthesis
        Of the model file imported from `mjcf`.
    mjcf : str or pathlib.Path
    p1_values, p2_values : sequence of float
        The grid's starts.
    duration : float, optional
        Each run's seconds (settled: inside `BANDS` for its last second).
    backend : str, optional
        The generated code that runs ("auto": C where a compiler works).
    actuator : str, optional
        The MJCF actuator, where it has several.
    period : float, optional
        The controllers' sample period (default the model's `simulation.controller_period`).
    timestep : float, optional
        MuJoCo's integration step (default the model's controller period, whatever `period` is);
        `period` must be a whole number of them.

    Returns
    -------
    dict of str to numpy.ndarray
        ``"ibismc"`` and ``"lqr"``: `MujocoRun` objects, shape (len(p2_values), len(p1_values)).
    """
    m = synthesis.model
    own = float(m.simulation.controller_period)
    plant = MujocoPlant(mjcf, m.unactuated.name, m.actuated.name, actuator, own if period is None else float(period),
                        own if timestep is None else float(timestep))
    makers = {"ibismc": lambda: make_controller(synthesis, backend=backend),
              "lqr": lambda: make_controller(synthesis, "python" if backend == "python" else "auto", kind="lqr")}
    maps = {}
    for name, make in makers.items():
        grid = np.empty((len(p2_values), len(p1_values)), dtype=object)
        for a, p2 in enumerate(p2_values):
            for b, p1 in enumerate(p1_values):
                grid[a, b] = run_in_mujoco(plant, make(), (p1, 0.0, p2, 0.0), duration)
        maps[name] = grid
    return maps
