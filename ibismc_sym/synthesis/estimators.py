"""The estimator's design: from the measured signals to the state the law reads.

Every estimator sees, at sample k, the measurement y_k of the signals the `sensors` section
names (quantized, noisy, taken `delay` samples earlier) and the input u_(k-1) applied over the
last period, and gives the estimate q^ of q = (p1, p1', p2, p2'):

- ``filtered_difference``: positions as measured; each velocity that is not measured is
  v_k = (tau v_(k-1) + y_k - y_(k-1)) / (tau + h), from v_0 = 0.
- ``levant``: positions as measured; each velocity that is not measured from Levant's robust
  exact differentiator (a second-order sliding mode: exact for |y''| <= L without noise),
  explicit Euler at the sample period:
      e = z0 - y,  z0 += h (z1 - lambda1 L^(1/2) |e|^(1/2) sign(e)),  z1 += -h lambda0 L sign(e),
  velocity z1; lambda1 = 1.5, lambda0 = 1.1 (Levant, 2003).  L, a bound of |p''| per
  position, is the model file's, or `LIPSCHITZ_MARGIN` times the largest |p''| of the plant
  over the domain's sampling box with |u| at most the input limit.
- ``kalman`` and ``luenberger``: an observer of the plant linearized at rest (ibismc_sym.
  synthesis.lqr), discretized for the held input over the period h (Ad = e^(A h),
  Bd = integral of e^(A s) ds B), in the filter form
      x- = Ad e + Bd u_(k-1-d),  e = x- + M (y_k - C x-),
  for the estimate e of the delayed state x_(k-d), then predicted to now with the inputs of
  the last d periods: q^ = Ad^d e + ... (the delay compensated).  Kalman: M is the
  steady-state gain, P C' (C P C' + R)^-1 with P of the discrete Riccati equation, for the
  process noise Qd (the stated acceleration noise on each coordinate, integrated over the
  period) and the measurement noise R (stated, else noise^2 + resolution^2 / 12 per signal).
  Luenberger: M places the error dynamics (I - M C) Ad at e^(p h) for the stated continuous
  poles p (else four times the LQR baseline's closed-loop poles).

Numbers that come from LAPACK (the gains, Ad, Bd) are rounded to `ibismc_sym.synthesis.lqr.GAIN_DIGITS`
significant digits, so the generated code is the same on every machine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np
import scipy.linalg
import scipy.signal
import sympy

from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.model.sensors import Sensors
from ibismc_sym.synthesis.dynamics import plant_accelerations
from ibismc_sym.synthesis.lqr import LQRError, lqr_design, plant_linearization, significant

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["LEVANT_LAMBDA0", "LEVANT_LAMBDA1", "LIPSCHITZ_MARGIN", "LIPSCHITZ_SAMPLES", "EstimatorError",
           "EstimatorDesign", "design_estimator", "discretize", "acceleration_bounds"]

LEVANT_LAMBDA0 = 1.1
LEVANT_LAMBDA1 = 1.5
LIPSCHITZ_MARGIN = 1.2  # the derived L: this times the largest |p''| found on the domain
LIPSCHITZ_SAMPLES = 20000  # seeded random points of the domain's box where |p''| is evaluated


class EstimatorError(IbismcError):
    """The estimator cannot be designed for this model (the message says what to state or change)."""

    exit_status = ExitStatus.METHOD


@dataclass(frozen=True, eq=False)
class EstimatorDesign:
    """An estimator, as the code generators and the simulators need it.

    Parameters
    ----------
    kind : str
        ibismc_sym.model.sensors.ESTIMATORS.
    measured : tuple of int
        The index in q of each measured signal, in q order (the layout of y).
    resolution, noise : tuple of float
        Per measured signal: its quantization step and its noise's standard deviation.
    delay : int
        Samples between taking a measurement and using it.
    period : float
        The sample period h the discrete estimators were designed for, s.
    params : mapping of str to tuple of float
        The estimator's parameters by name (each a flat tuple), the fields of
        `<name>_estimator_params`: tau; lambda0, lambda1, L; Ad, Bd, M.
    notes : tuple of str
        What was derived and from what (for the reports).
    """

    kind: str
    measured: tuple[int, ...]
    resolution: tuple[float, ...]
    noise: tuple[float, ...]
    delay: int
    period: float
    params: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def n_y(self) -> int:
        """The number of measured signals."""
        return len(self.measured)

    @property
    def differentiated(self) -> tuple[int, ...]:
        """The positions (0 for p1, 1 for p2) whose velocity is estimated, not measured."""
        return tuple(j for j in (0, 1) if 2 * j + 1 not in self.measured)


def discretize(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Ad = e^(A h), Bd = integral over [0, h] of e^(A s) ds B (the held input), by one matrix exponential.

    Parameters
    ----------
    A : numpy.ndarray
        (n, n)
    B : numpy.ndarray
        (n, m)
    h : float

    Returns
    -------
    Ad, Bd : numpy.ndarray
    """
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    E = scipy.linalg.expm(block * h)
    return E[:n, :n], E[:n, n:]


def _rounded(a: np.ndarray) -> tuple[float, ...]:
    return tuple(significant(v) for v in np.asarray(a, dtype=float).ravel())


def acceleration_bounds(synthesis: Synthesis, samples: int = LIPSCHITZ_SAMPLES) -> tuple[float, float]:
    """The largest |p1''| and |p2''| of the nominal plant over the domain's box, |u| <= the input limit.

    Parameters
    ----------
    synthesis : Synthesis
    samples : int, optional
        Seeded random points of the box (and the box's corners).

    Returns
    -------
    tuple of float

    Raises
    ------
    EstimatorError
        The model has no input limit, so |p''| has no bound to derive.
    """
    m = synthesis.model
    if not m.input_limit:
        raise EstimatorError("sensors.estimator: levant needs a bound L of |p''| (lipschitz: {p1: ..., p2: ...}); "
                             "it cannot be derived without input.limit")
    a1, a2 = plant_accelerations(synthesis, with_disturbance=False)
    qs, usym = list(m.state_symbols), m.symbol(m.physical_input)
    f = sympy.lambdify([*qs, usym], [sympy.sympify(a).subs(m.parameter_values()) for a in (a1, a2)],
                       modules="numpy")
    rng = np.random.default_rng(0)
    box = np.array([synthesis.domain.box[n] for n in m.state_names], dtype=float)
    pts = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((samples, 4))
    u = float(m.input_limit) * rng.uniform(-1.0, 1.0, samples)
    u[: samples // 4] = np.sign(u[: samples // 4]) * float(m.input_limit)  # the limit itself, where |p''| peaks
    with np.errstate(all="ignore"):
        vals = [np.abs(np.asarray(v, dtype=float) * np.ones(samples)) for v in f(*pts.T, u)]
    return tuple(float(np.nanmax(v)) for v in vals)  # type: ignore[return-value]


def _measured(synthesis: Synthesis, sensors: Sensors) -> tuple[int, ...]:
    names = synthesis.model.state_names
    return tuple(names.index(n) for n in sensors.names)


def _observer_matrices(synthesis: Synthesis, measured: tuple[int, ...],
                       h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    A, B = plant_linearization(synthesis)
    Ad, Bd = discretize(A, B, h)
    C = np.zeros((len(measured), 4))
    for row, i in enumerate(measured):
        C[row, i] = 1.0
    return A, B, Ad, Bd, C


def _kalman_gain(synthesis: Synthesis, sensors: Sensors, measured: tuple[int, ...],
                 h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    spec, names = sensors.estimator, synthesis.model.state_names
    A, _, Ad, Bd, C = _observer_matrices(synthesis, measured, h)
    coords = (names[0], names[2])
    missing = [c for c in coords if c not in spec.process_noise]
    if missing:
        raise EstimatorError(f"sensors.estimator.process_noise: the Kalman filter needs the standard deviation "
                             f"of the unknown acceleration on {' and '.join(missing)} (e.g. process_noise: "
                             f"{{{coords[0]}: 0.5, {coords[1]}: 2.0}})")
    E = np.zeros((4, 2))
    E[1, 0] = E[3, 1] = 1.0
    _, G = discretize(A, E, h)
    Qd = G @ np.diag([spec.process_noise[c] ** 2 for c in coords]) @ G.T
    r = [spec.measurement_noise.get(s.name, math.sqrt(s.noise ** 2 + s.resolution ** 2 / 12.0))
         for s in sensors.signals]
    if not all(v > 0 for v in r):
        raise EstimatorError("sensors.estimator.measurement_noise: the Kalman filter needs a positive measurement "
                             "noise on every measured signal (state it, or give the sensor a noise or resolution)")
    R = np.diag(np.square(r))
    try:
        P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Qd, R)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise EstimatorError(f"sensors: no steady-state Kalman filter for these measurements ({err}): the "
                             "linearization at rest is not detectable from them") from None
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    note = (f"Kalman filter: process noise {', '.join(f'{c} {spec.process_noise[c]:g}' for c in coords)} (std of "
            "the acceleration), measurement noise "
            + ", ".join(f"{s.name} {v:.3g}" for s, v in zip(sensors.signals, r)))
    return Ad, Bd, M, note


def _luenberger_gain(synthesis: Synthesis, sensors: Sensors, measured: tuple[int, ...],
                     h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    _, _, Ad, Bd, C = _observer_matrices(synthesis, measured, h)
    poles: tuple[complex, ...] = sensors.estimator.poles
    if not poles:
        try:
            poles = tuple(4.0 * complex(p) for p in lqr_design(synthesis).poles)
        except LQRError as err:
            raise EstimatorError(f"sensors.estimator.poles: state the observer's poles (no LQR to place them "
                                 f"from: {err})") from None
    z = np.exp(np.asarray(poles, dtype=complex) * h)
    try:
        placed = scipy.signal.place_poles(Ad.T, (C @ Ad).T, z)
    except (ValueError, np.linalg.LinAlgError) as err:
        raise EstimatorError(f"sensors.estimator.poles: the observer's poles cannot be placed ({err}): state "
                             "distinct poles, as many real or complex-conjugate pairs as the state has") from None
    M = placed.gain_matrix.T
    note = "Luenberger observer: continuous poles " + ", ".join(f"{complex(p):.4g}" for p in poles)
    return Ad, Bd, M, note


def design_estimator(synthesis: Synthesis, sensors: Sensors, period: float | None = None) -> EstimatorDesign:
    """The estimator of a `sensors` section, designed for the model's controller period (or `period`).

    Parameters
    ----------
    synthesis : Synthesis
    sensors : Sensors
    period : float, optional
        The sample period the discrete estimators are designed for (default the model's).

    Returns
    -------
    EstimatorDesign

    Raises
    ------
    EstimatorError
        A setting the estimator needs is missing, or the design has no solution.
    """
    h = float(synthesis.model.simulation.controller_period if period is None else period)
    measured = _measured(synthesis, sensors)
    spec = sensors.estimator
    base: dict[str, Any] = dict(kind=spec.kind, measured=measured,
                                resolution=tuple(float(s.resolution) for s in sensors.signals),
                noise=tuple(float(s.noise) for s in sensors.signals), delay=int(sensors.delay), period=h)
    positions = [i for i in (0, 2) if i not in measured]
    if spec.kind in ("filtered_difference", "levant") and positions:
        names = synthesis.model.state_names
        raise EstimatorError(f"sensors.estimator: {spec.kind} differentiates measured positions; "
                             f"{', '.join(names[i] for i in positions)} is not measured (measure it, or use "
                             "kalman or luenberger)")
    if spec.kind == "filtered_difference":
        return EstimatorDesign(**base, params={"tau": (float(spec.tau),)},
                               notes=(f"filtered difference, tau {spec.tau:g} s",))
    if spec.kind == "levant":
        names = synthesis.model.state_names
        given = [spec.lipschitz.get(names[i]) for i in (0, 2)]
        derived = acceleration_bounds(synthesis) if None in given else (math.nan, math.nan)
        L = tuple(float(g) if g is not None else significant(LIPSCHITZ_MARGIN * d, 6) for g, d in zip(given, derived))
        how = ", ".join(f"{names[i]} {v:.4g}" + (" (given)" if g is not None else " (derived)")
                        for i, v, g in zip((0, 2), L, given))
        return EstimatorDesign(**base, params={"lambda0": (LEVANT_LAMBDA0,), "lambda1": (LEVANT_LAMBDA1,), "L": L},
                               notes=(f"Levant's differentiator, L = {how}",))
    design = _kalman_gain if spec.kind == "kalman" else _luenberger_gain
    Ad, Bd, M, note = design(synthesis, sensors, measured, h)
    return EstimatorDesign(**base, params={"Ad": _rounded(Ad), "Bd": _rounded(Bd), "M": _rounded(M)},
                           notes=(note,))
