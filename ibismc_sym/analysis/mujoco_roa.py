"""The region of attraction in MuJoCo's own integration: the IBISMC beside the LQR baseline.

Each start (p1_0, p2_0) of a grid, at rest, runs in MuJoCo (ibismc_sym.simulation.mujoco) with the
generated controller, and again with the LQR baseline's generated code, under the actuator's own
ctrlrange.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ibismc_sym.controllers import make_controller
from ibismc_sym.simulation.mujoco import MujocoPlant, run_in_mujoco

__all__ = ["region_of_attraction"]


def region_of_attraction(synthesis: Any, mjcf: str | Path, p1_values: Sequence[float], p2_values: Sequence[float],
                         duration: float = 8.0, backend: str = "auto",
                         actuator: str | None = None) -> dict[str, np.ndarray]:
    """Which starts (p1_0, p2_0), at rest, the IBISMC and the LQR baseline settle from, in MuJoCo.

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

    Returns
    -------
    dict of str to numpy.ndarray
        ``"ibismc"`` and ``"lqr"``: booleans of shape (len(p2_values), len(p1_values)), True where settled.
    """
    m = synthesis.model
    plant = MujocoPlant(mjcf, m.unactuated.name, m.actuated.name, actuator, m.simulation.controller_period)
    makers = {"ibismc": lambda: make_controller(synthesis, backend=backend),
              "lqr": lambda: make_controller(synthesis, "python" if backend == "python" else "auto", kind="lqr")}
    maps = {}
    for name, make in makers.items():
        grid = np.zeros((len(p2_values), len(p1_values)), dtype=bool)
        for a, p2 in enumerate(p2_values):
            for b, p1 in enumerate(p1_values):
                grid[a, b] = run_in_mujoco(plant, make(), (p1, 0.0, p2, 0.0), duration).settled
        maps[name] = grid
    return maps
