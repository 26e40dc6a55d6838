"""Robustness of a designed controller: how the disturbance enters sigma', and the margin of
the switching gain against it (docs/method.md, the robustness condition
kappa4 kappa5 >= sup |Delta db|)."""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np
import sympy

from ibismc_sym import estimators
from ibismc_sym.core import interface
from ibismc_sym.core.symbols import CHI, ETA, GAIN_NAMES, KAPPA, R, X, Z
from ibismc_sym.model.sensors import EstimatorSpec, Sensors, SignalSensor
from ibismc_sym.simulation.sensing import Sensing, model_sensors, sensing_for
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.estimators import EstimatorError, design_inputs

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["disturbance_in_sigma", "slowest_settling_rate", "robustness_check", "OUTCOME_CLASSES", "classify",
           "roa_starts", "roa_limits", "grid_starts", "parameter_draws", "noise_sensor", "position_noise",
           "p2_is_angle", "estimator_variants"]

def disturbance_in_sigma(synthesis: Synthesis):
    """The term the disturbance adds to sigma' (Delta * db), as a function of q, chi, z, ref, params, gains.

    Parameters
    ----------
    synthesis : Synthesis
        Its model's `simulation.disturbance` is the Delta.

    Returns
    -------
    callable
        f(q0..q3, chi1..3, z, r0..r4, *parameters, *gains, t) over numpy arrays.
    """
    m, rf, d = synthesis.model, synthesis.regular_form, synthesis.design
    to_q = dict(zip(X, rf.q_to_x))
    sim_t = m.symbol("t")
    dx2, dx4 = sympy.Integer(0), sympy.Integer(0)
    for name, expr in m.simulation.disturbance.items():
        dist = sympy.sympify(expr)
        if name == m.unactuated.name:
            dx2 += dist
        else:
            dx4 += dist
            dx2 += -rf.G_prime.subs(rf.p2, X[2]) * dist
    term = sympy.diff(d.sigma, X[1]) * dx2 + sympy.diff(d.sigma, X[3]) * dx4
    qs = list(m.state_symbols)
    x_of_q = {X[i]: rf.q_to_x[i] for i in range(4)}
    args = [*qs, *CHI, Z, *R[:5], *m.parameter_symbols, *KAPPA, *ETA, sim_t]
    return sympy.lambdify(args, term.xreplace(to_q).xreplace(x_of_q), modules="numpy")


def robustness_check(synthesis: Synthesis, result, gains: Mapping[str, float]) -> dict[str, Any]:
    """kappa4 kappa5 against sup |Delta db| along the run (docs/method.md, section 3).

    Parameters
    ----------
    synthesis : Synthesis
    result : SimResult
        The run along which |Delta db| is evaluated.
    gains : mapping of str to float
        The gains of the run.

    Returns
    -------
    dict
        kappa4_kappa5, sup_abs_delta_db_along_run, abs_delta_db_at_start, holds_along_run, and
        where it fails, kappa5_needed, chatter_per_sample (2 kappa4 kappa5 / |b| at rest with that
        kappa5: how far sampled sign switching makes u jump) and advice (what to do, in a sentence).
    """
    f = disturbance_in_sigma(synthesis)
    m = synthesis.model
    q = result.q[np.all(np.isfinite(result.q), axis=1)]
    t = result.t[: len(q)]
    n = len(q)
    zeros = np.zeros(n)
    ref = conditions.reference_function(synthesis)
    refs = np.array([ref(float(tt)) for tt in t]) if not getattr(ref, "constant", False) else \
        np.tile(ref(0.0), (n, 1))
    pv = [m.parameters[str(p)] for p in m.parameter_symbols]
    g = [gains[k] for k in GAIN_NAMES]
    with np.errstate(all="ignore"):
        v = np.asarray(f(*q.T, zeros, zeros, zeros, zeros, *refs.T, *pv, *g, t), dtype=float) * np.ones(n)
    sup = float(np.nanmax(np.abs(v))) if n else math.nan
    k45 = gains["kappa4"] * gains["kappa5"]
    out: dict[str, Any] = {"kappa4_kappa5": k45, "sup_abs_delta_db_along_run": sup,
                           "abs_delta_db_at_start": float(abs(v[0])) if n else math.nan,
                           "holds_along_run": bool(k45 >= sup)}
    if not out["holds_along_run"] and math.isfinite(sup):
        at_rest = {**m.parameter_values(), **{x: 0 for x in (*X, *CHI, Z, *R)},
                   **{k: gains[str(k)] for k in (*KAPPA, *ETA)}}
        b0 = abs(complex(sympy.sympify(synthesis.design.b).subs(at_rest).evalf()))
        needed = sup / gains["kappa4"]
        chatter = 2.0 * sup / b0 if b0 > 0 else math.inf
        sampled = m.switching == "sign"
        out.update(kappa5_needed=needed, chatter_per_sample=chatter, advice=(
            f"to meet it, raise kappa5 to {needed:.3g} (kappa4 kappa5 >= {sup:.3g})"
            + (f": with sign switching sampled every {m.simulation.controller_period:g} s, u then jumps by about "
               f"{chatter:.3g} (in {m.physical_input}) per sample; `switching: tanh` with a `boundary_layer` meets it "
               "without chattering" if sampled else "")
            + "; the integral action removes a constant disturbance without it"
            + ("; this one vanishes where the run ends, so it matters only on the way there"
               if abs(v[-1]) <= 0.01 * sup else "")))
    return out


# --- the robustness report: region of attraction, parameter error, rates, noise, beside LQR ---------

OUTCOME_CLASSES = ("settled", "not settled", "singular", "left the domain", "diverged", "other fault")
SINGULAR_BIT = int(interface.Status.SINGULAR)


def classify(outcome: np.ndarray, status: np.ndarray, settled: np.ndarray) -> np.ndarray:
    """Each run's class, an index in `OUTCOME_CLASSES`.

    Parameters
    ----------
    outcome : numpy.ndarray
        The batch outcome codes (0 ok, 1 diverged, 2 left_domain, 3 controller_fault).
    status : numpy.ndarray
        The last controller status.
    settled : numpy.ndarray
        Whether every coordinate settled.

    Returns
    -------
    numpy.ndarray
    """
    cls = np.full(outcome.shape, 5, dtype=int)
    cls[(outcome == 0) & settled] = 0
    cls[(outcome == 0) & ~settled] = 1
    cls[(outcome == 3) & ((status & SINGULAR_BIT) != 0)] = 2
    cls[outcome == 2] = 3
    cls[outcome == 1] = 4
    return cls


def _grid(synthesis: Synthesis, quick: bool) -> tuple[np.ndarray, np.ndarray]:
    names = synthesis.model.state_names
    q0 = conditions.initial_state(synthesis)
    # five times the model's start in p1 (a TORA's 2 cm is not a cart-pendulum's 20 cm), inside
    # p1's own domain where it has one
    p1 = 5.0 * abs(q0[0]) if q0[0] != 0.0 else 0.5
    lo1, hi1 = synthesis.domain.limits.get(names[0], (None, None))
    if lo1 is not None:
        p1 = min(p1, 0.98 * min(abs(float(lo1)), abs(float(hi1))))  # type: ignore[arg-type]  # lo, hi: None together
    lo, hi = synthesis.domain.limits.get(names[2], (None, None))
    p2 = 0.98 * min(abs(float(lo)), abs(float(hi))) if lo is not None else max(1.5 * abs(q0[2]), 0.5)  # type: ignore[arg-type]  # noqa: E501  # lo, hi: None together
    n1, n2 = (9, 11) if quick else (21, 29)
    return np.linspace(-p1, p1, n1), np.linspace(-p2, p2, n2)


def roa_limits(synthesis: Synthesis) -> tuple[tuple[float, float], tuple[float, float]]:
    """The region-of-attraction map's (p1(0), p2(0)) box: five times the model's start in p1 within p1's
    domain, p2's domain (98 % of it), else 1.5 times the start's p2 and at least 0.5.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    tuple of (float, float)
        (lo, hi) of p1 and of p2.
    """
    g1, g2 = _grid(synthesis, True)
    return (float(g1[0]), float(g1[-1])), (float(g2[0]), float(g2[-1]))


def grid_starts(p1: tuple[float, float], p2: tuple[float, float], n1: int,
                n2: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An n1 x n2 grid of starts at rest over a (p1(0), p2(0)) box, ends included.

    Parameters
    ----------
    p1, p2 : (float, float)
        The box's (lo, hi) in p1 and p2.
    n1, n2 : int
        Points in p1 and p2.

    Returns
    -------
    g1, g2 : numpy.ndarray
        The grid's p1(0) and p2(0) values.
    starts : numpy.ndarray
        (n1 * n2, 4) starts, p1 major, zero velocities.
    """
    g1, g2 = np.linspace(p1[0], p1[1], n1), np.linspace(p2[0], p2[1], n2)
    return g1, g2, np.array([[a, 0.0, b, 0.0] for a in g1 for b in g2]).reshape(n1 * n2, 4)


def slowest_settling_rate(rates: Sequence[float], settled: Sequence[bool]) -> float | None:
    """The slowest controller rate from which every faster one settles too (None: not the fastest).

    Parameters
    ----------
    rates : sequence of float
        Hz, in any order.
    settled : sequence of bool
        Whether the run at each rate settled.

    Returns
    -------
    float or None
    """
    slowest = None
    for i in np.argsort(rates)[::-1]:
        if not settled[i]:
            break
        slowest = float(rates[i])
    return slowest


def roa_starts(synthesis: Synthesis, quick: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The region-of-attraction grid of the report: its p1 and p2 values and the starts.

    Parameters
    ----------
    synthesis : Synthesis
    quick : bool, optional
        The smaller grid.

    Returns
    -------
    g1, g2 : numpy.ndarray
        The grid's p1(0) and p2(0) values.
    starts : numpy.ndarray
        (len(g1) * len(g2), 4) starts, p1 major, zero velocities.
    """
    g1, g2 = _grid(synthesis, quick)
    return grid_starts((g1[0], g1[-1]), (g2[0], g2[-1]), len(g1), len(g2))


def parameter_draws(engine, n: int, relative: float = 0.2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The report's Monte Carlo: every plant parameter but g within +-`relative`, uniformly.

    Parameters
    ----------
    engine : BatchEngine
        Gives the plant parameters' names and order.
    n : int
        Number of draws.
    relative : float, optional
    seed : int, optional

    Returns
    -------
    draws : numpy.ndarray
        (n, n_plant_params) plant parameter vectors.
    rel : numpy.ndarray
        The relative spread of each parameter (0 for g).
    """
    m = engine.synthesis.model
    nominal = np.array([m.parameters[k] for k in engine.plant_param_names])
    rel = np.array([0.0 if k == "g" else relative for k in engine.plant_param_names])
    rng = np.random.default_rng(seed)
    return nominal * (1.0 + rel * rng.uniform(-1, 1, (n, len(nominal)))), rel


def p2_is_angle(m, names) -> bool:
    """Whether the actuated coordinate is an angle (it enters M21 through sin or cos): shown in degrees.

    Parameters
    ----------
    m : Model
    names : sequence of str
        The state names (p1, p1', p2, p2').

    Returns
    -------
    bool
    """
    return any(f.has(m.symbol(names[2])) for f in sympy.sympify(m.M21).atoms(sympy.sin, sympy.cos))


def position_noise(synthesis: Synthesis) -> np.ndarray:
    """`noise_sensor`'s standard deviations on the positions (p1, p2), 0 where it has none.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    numpy.ndarray
        (2,)
    """
    noise, names = noise_sensor(synthesis), synthesis.model.state_names
    return np.array([noise.get(names[0], 0.0), noise.get(names[2], 0.0)], dtype=float)


def noise_sensor(synthesis: Synthesis) -> dict[str, float]:
    """The report's noisy sensor, the standard deviation of the noise per signal name: the
    scenarios' noise where it names any; else the noise the model's `sensors` declare, where
    they declare one; else 1 mm on p1 and 0.1 deg on p2 (1e-3 where p2 is not an angle).

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    dict of str to float
        Signal name -> standard deviation (a measured signal it does not name has none).
    """
    m = synthesis.model
    names = m.state_names
    scen = m.scenarios
    if scen.noise:
        return {k: float(v) for k, v in scen.noise.items()}
    sensors = m.sensors
    if sensors is not None and any(s.noise > 0 for s in sensors.signals):
        return {s.name: float(s.noise) for s in sensors.signals}
    return {names[0]: 1e-3, names[2]: (0.1 * math.pi / 180.0) if p2_is_angle(m, names) else 1e-3}


def _variant(sensors: Sensors, kind: str, synthesis: Synthesis) -> Sensors:
    """The sensors with another estimator: the model's settings for its own kind, else the kind's
    comparison settings (`ibismc_sym.estimators.kind.EstimatorKind.comparison_settings`)."""
    if kind == sensors.estimator.kind:
        return sensors
    inputs = design_inputs(synthesis, sensors, float(synthesis.model.simulation.controller_period))
    settings = estimators.kind(kind).comparison_settings(inputs)
    return dataclasses.replace(sensors, estimator=EstimatorSpec(kind, **settings))


def estimator_variants(synthesis: Synthesis) -> tuple[Sensors, list[tuple[str, Sensing | str]]]:
    """The sensor the report's estimator rows see, and each estimator on it (or why it cannot be).

    The sensor is the model's `sensors` section (its signals, quantization, noise and delay); a
    model without one is read by its positions with `noise_sensor`'s noise, exactly and at once.
    On it run the model's estimator, then every other kind of `ibismc_sym.estimators` with its
    comparison settings (a filtered difference of 10 ms, Levant's differentiator with the derived
    bound, a Kalman filter whose process noise is a share of the largest |p''| on the domain, a
    Luenberger observer at four times the LQR's poles).

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    sensors : Sensors
        The sensor of the rows, with the model's estimator (or a filtered difference).
    variants : list of (str, Sensing or str)
        Estimator kind -> its sensing, or the reason it cannot be designed here.
    """
    sensors, declared = model_sensors(synthesis)
    if not declared:
        noise = noise_sensor(synthesis)
        sensors = Sensors(tuple(SignalSensor(s.name, 0.0, float(noise.get(s.name, 0.0))) for s in sensors.signals),
                          0, EstimatorSpec("filtered_difference"))
    kinds = [sensors.estimator.kind] + [k for k in estimators.NAMES if k != sensors.estimator.kind]
    variants: list[tuple[str, Sensing | str]] = []
    for kind in kinds:
        try:
            variants.append((kind, sensing_for(synthesis, _variant(sensors, kind, synthesis), declared=True)))
        except EstimatorError as err:
            variants.append((kind, str(err)))
    return sensors, variants
