"""Robustness of a designed controller: how the disturbance enters sigma', and the margin of
the switching gain against it (docs/method.md, the robustness condition
kappa4 kappa5 >= sup |Delta db|)."""

from __future__ import annotations

import json
import math
from typing import Any, Mapping, Sequence

import numpy as np
import sympy

from . import closed_loop
from . import interface
from .symbols import CHI, ETA, GAIN_NAMES, KAPPA, R, X, Z

__all__ = ["disturbance_in_sigma", "slowest_settling_rate", "robustness_check", "OUTCOME_CLASSES", "classify",
           "roa_starts", "parameter_draws", "noise_sensor", "robustness_report"]


def disturbance_in_sigma(synthesis):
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


def robustness_check(synthesis, result, gains: Mapping[str, float]) -> dict[str, Any]:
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
        kappa4_kappa5, sup_abs_delta_db_along_run, abs_delta_db_at_start, holds_along_run.
    """
    f = disturbance_in_sigma(synthesis)
    m = synthesis.model
    q = result.q[np.all(np.isfinite(result.q), axis=1)]
    t = result.t[: len(q)]
    n = len(q)
    zeros = np.zeros(n)
    ref = closed_loop.reference_function(synthesis)
    refs = np.array([ref(float(tt)) for tt in t]) if not getattr(ref, "constant", False) else \
        np.tile(ref(0.0), (n, 1))
    pv = [m.parameters[str(p)] for p in m.parameter_symbols]
    g = [gains[k] for k in GAIN_NAMES]
    with np.errstate(all="ignore"):
        v = np.asarray(f(*q.T, zeros, zeros, zeros, zeros, *refs.T, *pv, *g, t), dtype=float) * np.ones(n)
    sup = float(np.nanmax(np.abs(v))) if n else math.nan
    k45 = gains["kappa4"] * gains["kappa5"]
    return {"kappa4_kappa5": k45, "sup_abs_delta_db_along_run": sup,
            "abs_delta_db_at_start": float(abs(v[0])) if n else math.nan,
            "holds_along_run": bool(k45 >= sup)}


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


def _grid(synthesis, quick: bool) -> tuple[np.ndarray, np.ndarray]:
    names = closed_loop.state_names(synthesis.model)
    q0 = closed_loop.initial_state(synthesis)
    # five times the model's start in p1 (a TORA's 2 cm is not a cart-pendulum's 20 cm), inside
    # p1's own domain where it has one
    p1 = 5.0 * abs(q0[0]) if q0[0] != 0.0 else 0.5
    lo1, hi1 = synthesis.domain.limits.get(names[0], (None, None))
    if lo1 is not None:
        p1 = min(p1, 0.98 * min(abs(float(lo1)), abs(float(hi1))))
    lo, hi = synthesis.domain.limits.get(names[2], (None, None))
    p2 = 0.98 * min(abs(float(lo)), abs(float(hi))) if lo is not None else max(1.5 * abs(q0[2]), 0.5)
    n1, n2 = (9, 11) if quick else (21, 29)
    return np.linspace(-p1, p1, n1), np.linspace(-p2, p2, n2)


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


def roa_starts(synthesis, quick: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
    return g1, g2, np.array([[a, 0.0, b, 0.0] for a in g1 for b in g2])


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


def _p2_is_angle(m, names) -> bool:
    return any(f.has(m.symbol(names[2])) for f in sympy.sympify(m.M21).atoms(sympy.sin, sympy.cos))


def noise_sensor(synthesis) -> tuple[np.ndarray, float]:
    """The report's noisy sensor: the model's own (its scenarios' noise) where it names one, else
    1 mm on p1 and 0.1 deg on p2 (1e-3 where p2 is not an angle); velocities by a filtered
    difference with the scenarios' time constant.

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    std : numpy.ndarray
        (2,) standard deviations on (p1, p2).
    tau : float
        The velocity filter's time constant, s.
    """
    from .scenarios import Scenarios
    m = synthesis.model
    names = closed_loop.state_names(m)
    scen = getattr(m, "scenarios", None) or Scenarios()
    if scen.noise:
        std = np.array(scen.noise_std(names))
    else:
        std = np.array([1e-3, (0.1 * math.pi / 180.0) if _p2_is_angle(m, names) else 1e-3])
    return std, float(scen.velocity_tau)


def _heat_maps(g1, g2, classes: dict[str, np.ndarray], names, scale2: float, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    colors = ["#2ca02c", "#bcbd22", "#9467bd", "#ff7f0e", "#d62728", "#7f7f7f"]
    cmap = ListedColormap(colors)
    fig, axes = plt.subplots(1, len(classes), figsize=(5.2 * len(classes), 4.2), squeeze=False)
    for ax, (title, cls) in zip(axes[0], classes.items()):
        ax.pcolormesh(g1, g2 * scale2, cls.reshape(len(g1), len(g2)).T, cmap=cmap, vmin=-0.5, vmax=5.5,
                      shading="nearest")
        share = 100.0 * np.mean(cls == 0)
        ax.set_title(f"{title}: {share:.0f} % settle")
        ax.set_xlabel(f"{names[0]}(0)")
        ax.set_ylabel(f"{names[2]}(0)" + (" [deg]" if scale2 != 1.0 else ""))
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colors]
    fig.legend(handles, OUTCOME_CLASSES, loc="lower center", ncol=6, fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


def _num(v) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


def robustness_report(synthesis, folder, *, scheduler: str | None = None, quick: bool = False,
                      progress: bool = False) -> list[str]:
    """robustness.md, robustness.json and the PNGs: the IBISMC beside LQR on four tests.

    1. region of attraction: a grid of (p1(0), p2(0)), zero velocities, each cell's outcome;
    2. Monte Carlo: every model parameter but g drawn within +-20 %, from the model's start;
    3. controller rates from 1 kHz down to 50 Hz;
    4. measurement noise on the positions with velocities from a filtered backward
       difference (tau = 10 ms): the RMS of u over the second half of the run.

    Parameters
    ----------
    synthesis : Synthesis
    folder : path
        OUTDIR/<name>.
    scheduler : str, optional
        A dask.distributed scheduler for the IBISMC runs.
    quick : bool, optional
        Smaller grids.
    progress : bool, optional

    Returns
    -------
    list of str
        One summary line per test.
    """
    from pathlib import Path

    from .batch import BatchEngine
    from .codegen.render import render
    from .distributed import run_batch
    from .metrics import settle_dwell
    from .outputs import json_ready, write_atomic
    from .scenarios import Scenarios, settle_bands

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    m = synthesis.model
    names = closed_loop.state_names(m)
    engine = BatchEngine(synthesis)
    lqr = BatchEngine(synthesis, controller="lqr")
    scen = getattr(m, "scenarios", None) or Scenarios()
    bands = settle_bands(synthesis, scen)
    scale2 = 180.0 / math.pi if _p2_is_angle(m, names) else 1.0
    q0 = np.array(closed_loop.initial_state(synthesis), dtype=float)
    tests: dict[str, dict] = {}

    def both(runs, label):
        """The IBISMC and the LQR on the same runs, through the same engine and settling rule."""
        return run_batch(engine, runs, bands, scheduler), run_batch(lqr, lqr.own(runs), bands, scheduler)

    # 1. region of attraction
    g1, g2, starts = roa_starts(synthesis, quick)
    ib, lq = both(engine.runs(q0=starts), "roa")
    c_ib = classify(ib.outcome, ib.status, ib.settled)
    c_lq = classify(lq.outcome, lq.status, lq.settled)
    _heat_maps(g1, g2, {"IBISMC": c_ib, "LQR": c_lq}, names, scale2, folder / "robustness_roa.png")

    def largest_settling(cls, row_value):
        j = int(np.argmin(np.abs(g1 - row_value)))
        row = cls.reshape(len(g1), len(g2))[j]
        pos = [g2[k] for k in range(len(g2)) if g2[k] >= 0 and all(row[i] == 0 for i in range(len(g2))
                                                                  if 0 <= g2[i] <= g2[k])]
        neg = [g2[k] for k in range(len(g2)) if g2[k] <= 0 and all(row[i] == 0 for i in range(len(g2))
                                                                  if g2[k] <= g2[i] <= 0)]
        return (max(pos) * scale2 if pos else None, min(neg) * scale2 if neg else None)
    tests["region_of_attraction"] = {
        "grid": {names[0]: [float(g1[0]), float(g1[-1]), len(g1)], names[2]: [float(g2[0]), float(g2[-1]), len(g2)]},
        "ibismc": {c: int(np.sum(c_ib == i)) for i, c in enumerate(OUTCOME_CLASSES)},
        "lqr": {c: int(np.sum(c_lq == i)) for i, c in enumerate(OUTCOME_CLASSES)},
        "ibismc_settled_share": float(np.mean(c_ib == 0)), "lqr_settled_share": float(np.mean(c_lq == 0)),
        "largest_start_settling_at_model_p1": {"ibismc": largest_settling(c_ib, q0[0]),
                                               "lqr": largest_settling(c_lq, q0[0])},
    }
    # 2. Monte Carlo of parameter errors
    n_draws = 40 if quick else 200
    draws, rel = parameter_draws(engine, n_draws)
    ib, lq = both(engine.runs(q0=q0, plant_params=draws), "mc")
    tests["parameter_error"] = {"draws": n_draws, "relative": 0.2,
                                "parameters": [n for n, r in zip(engine.plant_param_names, rel) if r > 0],
                                "ibismc_settled_share": float(np.mean(ib.settled)),
                                "lqr_settled_share": float(np.mean(lq.settled))}
    # 3. controller rates
    rates = sorted({1000.0, 500.0, 250.0, 200.0, 125.0, 100.0, 50.0, 1.0 / m.simulation.controller_period},
                   reverse=True)
    runs = engine.runs(q0=q0, period=1.0 / np.array(rates))
    ib, lq = both(runs, "rates")
    tests["rates"] = {"rates_hz": rates, "ibismc_settled": [bool(v) for v in ib.settled],
                      "lqr_settled": [bool(v) for v in lq.settled],
                      "ibismc_outcome": [ib.describe(i) for i in range(len(rates))]}
    # 4. noise with the velocity estimator
    std, tau = noise_sensor(synthesis)
    runs = engine.runs(q0=q0, noise_std=std, seed=1, filtered_velocity=True, tau=tau)
    ib, lq = both(runs, "noise")
    tests["noise"] = {"std": std.tolist(), "tau_s": tau, "rms_after_s": float(0.5 * m.simulation.duration),
                      "ibismc": {"settled": bool(ib.settled[0]), "u_rms": float(ib.u_rms[0]),
                                 "u_tv": float(ib.u_tv[0])},
                      "lqr": {"settled": bool(lq.settled[0]), "u_rms": float(lq.u_rms[0]),
                              "u_tv": float(lq.u_tv[0])}}
    data = json_ready({"model": m.name, "bands": dict(zip(names, bands.tolist())),
                       "dwell_s": float(settle_dwell(m.simulation.duration)), "tests": tests})
    write_atomic(folder / "robustness.json", json.dumps(data, indent=2) + "\n")
    write_atomic(folder / "robustness.md", render("reports/robustness.md.j2", filters={"num": _num}, name=m.name,
                                                 names=names,
                                                 d=data, t=data["tests"], scale2=scale2, classes=OUTCOME_CLASSES))
    roa = tests["region_of_attraction"]

    def slowest(c: str) -> str:
        rate = slowest_settling_rate(rates, tests["rates"][f"{c}_settled"])
        return "none" if rate is None else f"{rate:g} Hz"

    def quiet(c: str) -> str:
        n = tests["noise"][c]
        if n["u_rms"] is None or not math.isfinite(n["u_rms"]):
            return "does not complete"
        return f"{n['u_rms']:.3g}" + ("" if n["settled"] else " (not settled)")
    return [f"region of attraction: IBISMC {100 * roa['ibismc_settled_share']:.0f} % settle, "
            f"LQR {100 * roa['lqr_settled_share']:.0f} %",
            f"parameter error +-20 %: IBISMC {100 * tests['parameter_error']['ibismc_settled_share']:.0f} %, "
            f"LQR {100 * tests['parameter_error']['lqr_settled_share']:.0f} %",
            f"slowest rate that settles: IBISMC {slowest('ibismc')}, LQR {slowest('lqr')}",
            f"noise: RMS u IBISMC {quiet('ibismc')}, LQR {quiet('lqr')}"]
