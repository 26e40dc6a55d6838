"""The hand-over region of the swing-up, measured, and the supervisor built on it.

    region, evidence = handover_region(synthesis)         # the IBISMC settles from every grid point
    sup = build_supervisor(synthesis, region, balance="ibismc", backend="python")

The region is a box about the upright, a half-width per state (p1 - r, p1', p2, p2'), trusted the
way the robustness report's region of attraction is: measured.  `GRID` points per axis over the
box (its corners, its faces' centres, its centre: 3^4 = 81 starts) are run by the batch engine
with the balance controller reset at each (the IBISMC's init: integral states 0, sigma = 0) under
the input limit, for `CHECK_DURATION` s, and judged by the one settling rule; the box is kept where
every start settles and, where one does not, shrunk by `SHRINK` and measured again, at most
`ATTEMPTS` times.  The leave box, the hysteresis, is the larger of `LEAVE_RATIO` times the enter
box and `PEAK_MARGIN` times the largest deviation the balance controller's runs from the grid
reached (each within 95 % of the domain where it gives one): a catch the grid's runs show
settling does not leave it on its way.  What the grid shows is what is claimed: the balance
controller settles from those 81 states; between them the region is not proven (no Lyapunov
sublevel set is used).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ibismc_sym.controllers import make_controller
from ibismc_sym.controllers.supervisor import HandOverRegion, Supervisor, SwingLaw
from ibismc_sym.core.errors import UsageError
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.swing_up import SwingUpLaw, swing_up_law

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["RegionEvidence", "handover_region", "build_supervisor", "START_BOX", "GRID", "CHECK_DURATION",
           "SHRINK", "ATTEMPTS", "LEAVE_RATIO", "PEAK_MARGIN"]

# The first box tried, as fractions of the pendulum's domain half-width (angle and its rate per
# second) and of the driven coordinate's (position, velocity per second); absolute where no domain.
START_BOX = (0.3, 0.6, 0.25, 1.25)  # (p1, p1', p2, p2') as fractions
GRID = 3
CHECK_DURATION = 15.0
SHRINK = 0.7
ATTEMPTS = 4
LEAVE_RATIO = 2.0
PEAK_MARGIN = 1.25


@dataclass(frozen=True)
class RegionEvidence:
    """How the region was measured.

    Parameters
    ----------
    balance : str
        The balance controller's kind.
    starts : int
        The grid's points per attempt.
    attempts : tuple of (tuple of 4 floats, int)
        Each box tried and how many of its starts settled.
    duration : float
        Each run's length, s.
    input_limit : float or None
    """

    balance: str
    starts: int
    attempts: tuple[tuple[tuple[float, float, float, float], int], ...]
    duration: float
    input_limit: float | None


def _half_widths(synthesis: Synthesis) -> tuple[float, ...]:
    """The domain's half-width per state (1 where it gives none): what START_BOX scales."""
    m = synthesis.model
    out = []
    for name in m.state_names:
        lo, hi = m.domain.get(name, (-1.0, 1.0))
        out.append(0.5 * (hi - lo))
    # a velocity without a domain of its own: its position's half-width per second
    for i in (1, 3):
        if m.state_names[i] not in m.domain:
            out[i] = out[i - 1]
    return tuple(out)


def _settles(synthesis: Synthesis, engine: BatchEngine, box: tuple[float, ...]) -> tuple[int, np.ndarray]:
    """How many of the grid's starts over the box the engine's controller settles from, and the
    largest |deviation| per state over all their runs."""
    r = conditions.reference_function(synthesis)(0.0)[0]
    axes = [np.linspace(-w, w, GRID) for w in box]
    starts = np.array([[a + (r if i == 0 else 0.0) for i, a in enumerate(p)] for p in itertools.product(*axes)])
    bands = conditions.settle_bands(synthesis.model)
    result = engine.run(engine.runs(q0=starts, duration=CHECK_DURATION, accel_p1=0.0, accel_p2=0.0),
                        settle_band=bands)
    return int(np.count_nonzero(result.settled)), np.max(result.peak_error, axis=0)


def handover_region(synthesis: Synthesis, balance: str = "ibismc",
                    backend: str = "auto") -> tuple[HandOverRegion, RegionEvidence]:
    """The hand-over region (the module's docstring) for a balance controller.

    Parameters
    ----------
    synthesis : Synthesis
    balance : {"ibismc", "lqr"}, optional
    backend : {"auto", "c", "numpy"}, optional
        The batch engine's.

    Returns
    -------
    (HandOverRegion, RegionEvidence)

    Raises
    ------
    UsageError
        Where no box of the `ATTEMPTS` settles from every start.
    """
    m = synthesis.model
    half = _half_widths(synthesis)
    box = tuple(f * w for f, w in zip(START_BOX, half))
    engine = BatchEngine(synthesis, backend, controller=balance, with_disturbance=False, threads=1)
    n = GRID ** 4
    tried = []
    for _ in range(ATTEMPTS):
        ok, peak = _settles(synthesis, engine, box)
        tried.append((tuple(float(v) for v in box), ok))
        if ok == n:
            wide = [max(LEAVE_RATIO * b, PEAK_MARGIN * float(pk)) for b, pk in zip(box, peak)]
            leave = tuple(min(v, 0.95 * w) if m.state_names[i] in m.domain else v
                          for i, (v, w) in enumerate(zip(wide, half)))
            region = HandOverRegion(enter=tuple(float(v) for v in box),  # type: ignore[arg-type]
                                    leave=tuple(float(v) for v in leave))  # type: ignore[arg-type]
            return region, RegionEvidence(balance, n, tuple(tried), CHECK_DURATION, m.input_limit)  # type: ignore[arg-type]
        box = tuple(SHRINK * b for b in box)
    raise UsageError(f"{m.path}: no hand-over box found: the {balance} controller does not settle from every "
                     f"one of the {n} starts of any of {ATTEMPTS} boxes about the upright ({tried})")


def build_supervisor(synthesis: Synthesis, region: HandOverRegion, balance: str = "ibismc",
                     backend: str = "python", law: SwingUpLaw | None = None) -> Supervisor:
    """The swing-up supervisor of the synthesis's model with a balance controller of its own.

    Parameters
    ----------
    synthesis : Synthesis
    region : HandOverRegion
    balance : {"ibismc", "lqr"}, optional
        The balance controller's kind.
    backend : str, optional
        The balance controller's backend (ibismc_sym.controllers.make_controller).
    law : SwingUpLaw, optional
        Default: the model's (ibismc_sym.synthesis.swing_up.swing_up_law).

    Returns
    -------
    Supervisor
    """
    m = synthesis.model
    law = law or swing_up_law(m)
    E, b, c, s = law.functions(m)
    names = m.state_names
    pendulum_index = names.index(law.pendulum)
    numbers = SwingLaw.of(law, names)
    controller = make_controller(synthesis, backend, kind=balance)
    return Supervisor(numbers, lambda *q: (E(*q), b(*q), c(*q), s(*q)), region, controller, pendulum_index)
