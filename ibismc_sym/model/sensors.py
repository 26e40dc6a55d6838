"""What the controller measures, and how it estimates the rest: the model file's `sensors` section.

A real rig measures positions (optical encoders on the cart and the pendulum), counted,
quantized and one sample late; the velocities come from an estimator in the firmware.  A
`Sensors` says:

- which signals are measured: positions by default, a velocity where a tachometer exists;
- per measured signal, its quantization step (a length per count, or 2 pi / counts per
  revolution) and the standard deviation of its noise;
- the delay in samples (the measurement used at sample k was taken at sample k - delay);
- the estimator that turns the measurements into the state the law reads:
  ``filtered_difference`` (a first-order filtered backward difference, time constant tau),
  ``levant`` (Levant's robust exact differentiator, a second-order sliding mode, with the
  Lipschitz constant of the signals' second derivative given or derived from the domain and
  the input limit), ``kalman`` (the steady-state Kalman filter of the plant's linearization at
  rest, with its covariances stated) or ``luenberger`` (an observer of that linearization with
  its poles stated).

Without a `sensors` section the law reads the exact state, as before; the scenario set's
noise scenario is then the special case of positions with noise and a filtered difference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

__all__ = ["ESTIMATORS", "MAX_DELAY", "SignalSensor", "EstimatorSpec", "Sensors"]

ESTIMATORS = ("filtered_difference", "levant", "kalman", "luenberger")
# The longest measurement delay, in samples: the generated code keeps fixed-size buffers (no heap).
MAX_DELAY = 8


@dataclass(frozen=True)
class SignalSensor:
    """One measured signal.

    Parameters
    ----------
    name : str
        A coordinate or velocity name of the model.
    resolution : float
        The quantization step in the signal's unit (0: none): the measurement is
        resolution * round(value / resolution).
    noise : float
        The standard deviation of the additive white noise, in the signal's unit (0: none).
    """

    name: str
    resolution: float = 0.0
    noise: float = 0.0


@dataclass(frozen=True)
class EstimatorSpec:
    """The estimator and its settings (each kind reads its own).

    Parameters
    ----------
    kind : str
        One of `ESTIMATORS`.
    tau : float
        filtered_difference: the filter's time constant, s.
    lipschitz : mapping of str to float
        levant: the bound L of |p''| per measured position (absent: derived from the domain and
        the input limit).
    process_noise : mapping of str to float
        kalman: the standard deviation of the unknown acceleration on each coordinate (its
        second derivative's white noise), per coordinate name.
    measurement_noise : mapping of str to float
        kalman: the measurement noise's standard deviation per measured signal (absent: the
        sensor's noise and its quantization, sqrt(noise^2 + resolution^2 / 12)).
    poles : tuple of complex
        luenberger: the observer's continuous-time poles, 1/s (absent: four times those of the
        LQR baseline's closed loop).
    """

    kind: str = "filtered_difference"
    tau: float = 0.01
    lipschitz: Mapping[str, float] = field(default_factory=dict)
    process_noise: Mapping[str, float] = field(default_factory=dict)
    measurement_noise: Mapping[str, float] = field(default_factory=dict)
    poles: tuple[complex, ...] = ()


@dataclass(frozen=True)
class Sensors:
    """The `sensors` section: the measured signals, the delay and the estimator.

    Parameters
    ----------
    signals : tuple of SignalSensor
        The measured signals, in the order of q = (p1, p1', p2, p2').
    delay : int
        Samples between taking a measurement and using it (0 to `MAX_DELAY`).
    estimator : EstimatorSpec
    """

    signals: tuple[SignalSensor, ...]
    delay: int = 0
    estimator: EstimatorSpec = field(default_factory=EstimatorSpec)

    @property
    def names(self) -> tuple[str, ...]:
        """The measured signals' names, in q order."""
        return tuple(s.name for s in self.signals)
