"""The scenarios a controller is judged on: starts, parameter error, noise, rates, disturbances.

A model file's optional `scenarios` section (docs/model-file.md) fills a `Scenarios`;
every field has a default chosen so that gains tuned on them hold up beyond one start:

- starts: the model's own start, the corners of a box of initial states of 1.25 times
  that start in each coordinate that is not 0 there (both signs), and `count` seeded
  random starts inside the box;
- parameter error: each model parameter drawn uniformly within +-10 % (`uncertainty`),
  `draws` draws per start besides the nominal plant;
- controller rates: the model's own;
- disturbances: none beyond the model's own (a constant or step acceleration may be
  added per channel: unactuated, actuated, matched); each runs from rest at the
  reference, so that it measures the rejection alone (the starts measure the transient);
- noise: none (exact velocities); a noise scenario adds position noise with velocities
  from a filtered backward difference;
- settling: absolute bands per coordinate (p1, p1', p2, p2'), by default 5 % of the
  larger of the start's |p| and 0.1 for a position, five times that for its velocity.

This is the specification, read from the model file; ibismc_sym.simulation.scenario_runs turns it into
the batch engine's runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

__all__ = ["Disturbance", "Scenarios", "CHANNELS"]

# Where a constant disturbance acts: on p1'', on p2'', or added to U (matched).
CHANNELS = ("unactuated", "actuated", "matched")


@dataclass(frozen=True)
class Disturbance:
    """A constant acceleration added on one channel from time `at` (a step; 0: from the start).

    Parameters
    ----------
    channel : str
        "unactuated" (p1''), "actuated" (p2'') or "matched" (added to U).
    value : float
    at : float
    """

    channel: str
    value: float
    at: float = 0.0


@dataclass(frozen=True)
class Scenarios:
    """What a controller is judged on (see the module docstring for the defaults).

    Parameters
    ----------
    box : mapping of str to (float, float)
        Initial-state box per coordinate or velocity name; absent names: the default box.
    count : int
        Random starts inside the box besides the model's start and the box's corners.
    uncertainty : mapping of str to float
        Relative uncertainty per model parameter (absent: `default_uncertainty`).
    default_uncertainty : float
    draws : int
        Parameter draws per start besides the nominal plant.
    rates : tuple of float
        Controller rates, Hz (empty: the model's own).
    disturbances : tuple of Disturbance
        Each adds one scenario per start on the nominal plant.
    noise : mapping of str to float
        Standard deviation of the measurement noise on p1 and p2 (by name); empty: none.
    velocity_tau : float
        Time constant of the velocity filter of the noise scenarios, s.
    seed : int
    bands : mapping of str to float
        Absolute settling band per coordinate or velocity name (absent: the default).
    duration : float or None
        Run length (None: the model's simulation.duration).
    """

    box: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    count: int = 8
    uncertainty: Mapping[str, float] = field(default_factory=dict)
    default_uncertainty: float = 0.1
    draws: int = 2
    rates: tuple[float, ...] = ()
    disturbances: tuple[Disturbance, ...] = ()
    noise: Mapping[str, float] = field(default_factory=dict)
    velocity_tau: float = 0.01
    seed: int = 0
    bands: Mapping[str, float] = field(default_factory=dict)
    duration: float | None = None

    def noise_std(self, names: Sequence[str]) -> list[float]:
        """The position noise's standard deviation on (p1, p2), 0 where `noise` names neither.

        Parameters
        ----------
        names : sequence of str
            The state names (p1, p1', p2, p2').

        Returns
        -------
        list of float
        """
        return [float(self.noise.get(names[0], 0.0)), float(self.noise.get(names[2], 0.0))]
