"""The sampled closed loop, the way firmware runs it.

The controller is sampled every `controller_period`: it computes its output from
the state at t_k, then advances its integrators by the period; its physical
output u is held over the period (zero-order hold) while the plant
(ibismc_sym.simulation.plant) integrates the model's equations with RK4.

A run ends early, with its status and time, when the state is not finite
("diverged"), leaves the validity domain ("left_domain") or the controller
reports a fault ("controller_fault", any status bit but the informational ones
of ibismc_sym.core.interface).

A *sensed* run (the default where the model file has a `sensors` section) puts the sensor
model and the generated estimator between the plant and the controller
(ibismc_sym.simulation.sensing.SensorChain): the controller reads the estimate, the
recorded q is the true state, `SimResult.q_read` what the controller read.

With the double-precision C backend, a C plant kernel, a constant reference and no sensing,
the whole loop runs in C (templates/closed_loop.c.j2); it computes exactly what
the Python loop computes.
"""

from __future__ import annotations

import ctypes
import math
import sys
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
from tqdm import tqdm

from ibismc_sym.controllers.base import Controller
from ibismc_sym.core import interface, moved
from ibismc_sym.core.cbuild import BASE_FLAGS, CompileError, build_shared
from ibismc_sym.core.templating import render
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS, Plant
from ibismc_sym.simulation.sensing import (
    Sensing,
    SensorChain,
    estimator_module,
    estimator_params_at,
    model_sensing,
    sensor_noise,
)
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.conditions import Reference

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["RUN_OK", "RUN_DIVERGED", "RUN_LEFT_DOMAIN", "RUN_FAULT", "DIVERGENCE_BOUND", "FAULT_MASK", "SimResult",
           "simulate"]

# moved in 0.2 to where the other facts of a run's conditions are (docs/CHANGELOG.md)
__getattr__ = moved.names_moved_to(__name__, conditions, ("reference_chain", "reference_from_chain",
                                                        "reference_function", "initial_state", "domain_checker"))

RUN_OK = "ok"
RUN_DIVERGED = "diverged"
RUN_LEFT_DOMAIN = "left_domain"
RUN_FAULT = "controller_fault"

DIVERGENCE_BOUND = 1e6  # |state| beyond this counts as diverged
FAULT_MASK = ~int(interface.INFORMATIONAL_STATUS)

@dataclass
class SimResult:
    """Samples at the controller instants t_k = k * period (the last one at the end of the run).

    Parameters
    ----------
    t : numpy.ndarray
    q : numpy.ndarray
        (n, 4) physical state.
    u, U, sigma : numpy.ndarray
        Held physical input from t_k, transformed input, sliding variable.
    e, x : numpy.ndarray
        (n, 4) errors e1..e4 and the regular-form state as the controller computed them.
    ctrl_status : numpy.ndarray
        The controller's status bits at each sample, with the estimator's for a sensed run
        (-1 after divergence).
    status : str
        ok, diverged, left_domain or controller_fault.
    end_time : float
    message : str
    settings : dict, optional
    wall_time_s : float, optional
    ref : numpy.ndarray, optional
        (n, 5) the reference chain r0..r4 at t_k.
    q_read : numpy.ndarray, optional
        (n, 4) what the controller read: the estimate of a sensed run, else q itself.
    """

    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    U: np.ndarray
    sigma: np.ndarray
    e: np.ndarray
    x: np.ndarray
    ctrl_status: np.ndarray
    status: str
    end_time: float
    message: str
    settings: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    ref: np.ndarray | None = None
    q_read: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.q_read is None:
            self.q_read = self.q

    @property
    def ok(self) -> bool:
        """Whether the run completed without a fault."""
        return self.status == RUN_OK


class _Recorder:
    """The samples of a run, appended one controller instant at a time."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def add(self, t: float, q: Sequence[float], c: Controller | None, ref: Sequence[float],
            read: Sequence[float] | None = None, extra_status: int = 0) -> None:
        if c is None:  # the state diverged: nothing the controller computed is kept
            nan4 = (math.nan,) * 4
            self.rows.append((t, tuple(v if math.isfinite(v) else math.nan for v in q), math.nan, math.nan,
                              math.nan, nan4, nan4, -1, tuple(ref), nan4))
        else:
            self.rows.append((t, tuple(q), float(c.u), float(c.U), float(c.sigma), tuple(c.e), tuple(c.x),
                              int(c.status) | int(extra_status), tuple(ref), tuple(q if read is None else read)))

    def arrays(self) -> dict[str, np.ndarray]:
        cols = list(zip(*self.rows))
        names = ("t", "q", "u", "U", "sigma", "e", "x", "ctrl_status", "ref", "q_read")
        out = {n: np.asarray(c, dtype=float) for n, c in zip(names, cols)}
        out["ctrl_status"] = out["ctrl_status"].astype(int)
        return out


def _fault_message(status: int, t: float) -> str:
    return f"the controller reported status {status} ({interface.describe_status(status)}) at t = {t:.4f} s"


def _diverged_message(t: float) -> str:
    return f"the state is not finite (or beyond {DIVERGENCE_BOUND:g}) at t = {t:.4f} s"


def _left_message(name: str, value: float, limits: tuple[float, float], t: float) -> str:
    return f"{name} = {value:.4g} left the domain [{limits[0]:g}, {limits[1]:g}] at t = {t:.4f} s"


def simulate(synthesis: Synthesis, controller: Controller, *, duration: float | None = None,
             period: float | None = None, initial: Mapping[str, float] | None = None,
             substeps: int = DEFAULT_SUBSTEPS, plant: Plant | None = None, progress: bool = False,
             label: str = "simulating", fused: bool = True, sensed: bool | None = None,
             sensing: Sensing | None = None, noise: Mapping[str, float] | None = None, seed: int = 0) -> SimResult:
    """Run the sampled closed loop from the model's initial state (or `initial`).

    Parameters
    ----------
    synthesis : Synthesis
    controller : Controller
        A backend of ibismc_sym.controllers.ibismc, or a baseline.
    duration, period : float, optional
        Run length and controller period (default: the model's `simulation` section).
    initial : mapping, optional
        Initial values by name that replace the model's.
    substeps : int, optional
        RK4 steps per period when no `plant` is given.
    plant : Plant, optional
        The plant (e.g. with other parameter values).
    progress : bool, optional
        A tqdm bar on a terminal, for runs that take more than a second.
    label : str, optional
        The bar's label.
    fused : bool, optional
        Allow the all-C loop where it applies.
    sensed : bool, optional
        Put the sensor model and the estimator between the plant and the controller (default:
        where the model file has a `sensors` section).
    sensing : Sensing, optional
        The sensor model and estimator (default the model's,
        ibismc_sym.simulation.sensing.model_sensing).
    noise : mapping of str to float, optional
        The noise's standard deviation per measured signal (default: the sensors' own).
    seed : int, optional
        The seed of the noise.

    Returns
    -------
    SimResult
    """
    m = synthesis.model
    duration = float(m.simulation.duration if duration is None else duration)
    h = float(m.simulation.controller_period if period is None else period)
    plant = plant or Plant(synthesis, substeps)
    n_steps = int(round(duration / h))
    ref_fn = conditions.reference_function(synthesis)
    q = conditions.initial_state(synthesis, initial)
    settings = {"duration_s": duration, "controller_period_s": h, "substeps": plant.substeps,
                "integrator": f"fixed-step RK4, {plant.substeps} steps per controller period ({plant.kernel} kernel)",
                "initial": dict(zip(("p1", "dp1", "p2", "dp2"), q)),
                "input_limit": m.input_limit, "zero_order_hold": True}
    sensing = sensing or model_sensing(synthesis)
    chain = None
    if sensing.declared if sensed is None else sensed:
        std = sensing.noise_for(noise) if noise is not None else np.array(sensing.noise, dtype=float)
        chain = _SensedRun(sensing, estimator_params_at(synthesis, sensing, h),
                           sensor_noise(seed, n_steps, std) if np.any(std > 0) else None)
        settings["sensing"] = {"measured": list(sensing.names), "resolution": list(sensing.design.resolution),
                               "delay_samples": sensing.design.delay, "estimator": "; ".join(sensing.design.notes),
                               "noise_std": std.tolist(), "noise_seed": int(seed)}
    wall = time.perf_counter()
    result = _fused(synthesis, controller, plant, ref_fn, n_steps, h, q, chain) if fused else None
    if result is None:
        settings["loop"] = "Python"
        result = _python_loop(synthesis, controller, plant, ref_fn, n_steps, h, q, duration,
                              progress, label, None if chain is None else chain.python(h))
    else:
        settings["loop"] = "C (generated controller and plant kernel in one library)"
    result.settings = settings
    result.wall_time_s = time.perf_counter() - wall
    return result


class _SensedRun:
    """A sensed run's sensor chain as data: the sensing, the estimator's parameters for the period,
    and the noise (n_steps + 1, n_y), or None."""

    def __init__(self, sensing: Sensing, est_params: Sequence[float], noise: np.ndarray | None):
        self.sensing, self.est_params = sensing, tuple(est_params)
        self.noise = None if noise is None else np.ascontiguousarray(noise, dtype=float)
        self.c_params = np.array(self.est_params or [0.0], dtype=float)  # what the C loop reads

    def python(self, h: float) -> SensorChain:
        """The chain for the Python loop (the estimator's generated numpy module)."""
        draws = None if self.noise is None else self.noise[None]
        return SensorChain(self.sensing, estimator_module(self.sensing), self.est_params, draws,
                           np.array([True]), h)


_ONE = np.array([0])


def _read(chain: SensorChain | None, q: Sequence[float], k: int) -> tuple[list[float], int]:
    """What the controller reads at sample k (the true q without sensing) and the estimator's status."""
    if chain is None:
        return list(q), 0
    qm, status = chain.observe(_ONE, np.array(q, dtype=float)[:, None], k)
    return [float(v) for v in qm[:, 0]], int(np.asarray(status).ravel()[0])


def _python_loop(synthesis: Synthesis, controller: Controller, plant: Plant, ref_fn: Reference, n_steps: int, h: float,
                 q: tuple[float, ...], duration: float, progress: bool, label: str,
                 chain: SensorChain | None = None) -> SimResult:
    outside, limits = conditions.domain_checker(synthesis)
    names = synthesis.model.state_names
    rec = _Recorder()
    status, message, end_time = RUN_OK, "completed", n_steps * h
    bar = _progress_bar(duration, progress, label)
    read, se = _read(chain, q, 0)
    controller.reset(read, ref_fn(0.0))
    try:
        for k in range(n_steps + 1):
            t = k * h
            last = k == n_steps
            ref = ref_fn(t)
            if k > 0:
                read, se = _read(chain, q, k)
            u = controller.step(read, ref, 0.0 if last else h)
            if chain is not None:
                chain.applied(_ONE, np.array([float(u)]))
            rec.add(t, q, controller, ref, read, se)
            cs = int(controller.status) | se
            if cs & FAULT_MASK:
                status, end_time, message = RUN_FAULT, t, _fault_message(cs, t)
                break
            if last:
                break
            q = plant.period(q, u, t, h)
            t_next = t + h
            if not all(math.isfinite(v) and abs(v) < DIVERGENCE_BOUND for v in q):
                status, end_time, message = RUN_DIVERGED, t_next, _diverged_message(t_next)
                rec.add(t_next, q, None, ref_fn(t_next))
                break
            name = outside(q)
            if name is not None:
                status, end_time = RUN_LEFT_DOMAIN, t_next
                message = _left_message(name, q[names.index(name)], limits[name], t_next)
                read, se = _read(chain, q, k + 1)
                controller.step(read, ref_fn(t_next), 0.0)  # the state that left, evaluated, no advance
                rec.add(t_next, q, controller, ref_fn(t_next), read, se)
                break
            if bar is not None and (k & 255) == 0:
                bar.n = min(t, duration)
                bar.refresh()
    finally:
        if bar is not None:
            bar.close()
    return SimResult(**rec.arrays(), status=status, end_time=end_time, message=message)  # type: ignore[arg-type]  # the arrays


def _progress_bar(total: float, enabled: bool, label: str):
    """A tqdm bar on stderr, shown on a terminal once the run has taken a second."""
    if not (enabled and sys.stderr.isatty()):
        return None
    return tqdm(total=total, unit="s(sim)", desc=label, leave=False, delay=1.0, mininterval=0.1)


class _FusedLoop:
    """The generated controller's C and the plant kernel linked into one library."""

    def __init__(self, plant: Plant, code: Mapping[str, bytes], name: str, sensing: Sensing | None = None):
        sources: dict[str, bytes | str]
        sources = {f"{name}.c": code[f"{name}.c"], f"{name}.h": code[f"{name}.h"], "plant.c": plant.c_source or ""}
        units, flags = [f"{name}.c", "loop.c", "plant.c"], tuple(BASE_FLAGS)
        if sensing is None:
            sources["loop.c"] = render("closed_loop.c.j2", name=name, est=None)
        else:
            sources["loop.c"] = render("closed_loop.c.j2", name=name, est=name,
                                       est_assign=interface.param_assignments(sensing.param_fields), n_y=sensing.n_y,
                                       measured=list(sensing.measured), delay=sensing.design.delay,
                                       resolution=[repr(float(r)) for r in sensing.design.resolution])
            sources.update({n: t for n, t in sensing.files.items() if not n.endswith(".py")})
            units.append(f"{name}_estimator.c")
            # the estimator alone: the loop calls the law's step itself
            flags = (*BASE_FLAGS, f"-D{name.upper()}_ESTIMATOR_ONLY")
        lib = build_shared(sources, units, f"loop_{name}", flags)
        self._dll = ctypes.CDLL(str(lib))
        self.fn = self._dll.closed_loop
        self.fn.restype = ctypes.c_int


_FUSED: dict[tuple[bytes, bytes, str, str], _FusedLoop | None] = {}


def _fused_loop(plant: Plant, code: Mapping[str, bytes], name: str, sensing: Sensing | None) -> _FusedLoop | None:
    key = (code[f"{name}.c"], code[f"{name}.h"], plant.c_source or "", "" if sensing is None else repr(
        (sensing.sensors, sorted(sensing.files.items()))))
    if key not in _FUSED:
        try:
            _FUSED[key] = _FusedLoop(plant, code, name, sensing)
        except (OSError, CompileError):
            _FUSED[key] = None
    return _FUSED[key]


def _fused(synthesis: Synthesis, controller: Controller, plant: Plant, ref_fn: Reference, n_steps: int, h: float,
           q0: Sequence[float], sensed: _SensedRun | None = None) -> SimResult | None:
    """The loop in C when the controller is the double-precision C backend; None otherwise."""
    code = getattr(controller, "sources", None)
    params = getattr(controller, "_params", None)
    if code is None or params is None or getattr(controller, "single", True) or plant.kernel != "c" \
            or not getattr(ref_fn, "constant", False):
        return None
    loop = _fused_loop(plant, code, synthesis.model.name, None if sensed is None else sensed.sensing)
    if loop is None:
        return None
    _, limits = conditions.domain_checker(synthesis)
    names = synthesis.model.state_names
    n = n_steps + 2
    T_, Q = np.zeros(n), np.zeros((n, 4))
    Uo, UT, SIG = np.zeros(n), np.zeros(n), np.zeros(n)
    E, X_ = np.zeros((n, 4)), np.zeros((n, 4))
    ST = np.zeros(n, dtype=np.intc)
    QR = np.zeros((n, 4))
    has, lo, hi = np.zeros(4, dtype=np.intc), np.zeros(4), np.zeros(4)
    for name, (l_, h_) in limits.items():
        i = names.index(name)
        has[i], lo[i], hi[i] = 1, l_, h_
    n_out, which = ctypes.c_int(0), ctypes.c_int(-1)

    def ptr(a: np.ndarray, kind=ctypes.c_double):
        return a.ctypes.data_as(ctypes.POINTER(kind))
    q0a = np.array(q0, dtype=float)
    ref = np.array(ref_fn(0.0), dtype=float)
    pp = np.array(plant.param_vector or [0.0], dtype=float)
    code = loop.fn(ctypes.byref(params), ptr(q0a), ptr(ref), ctypes.c_double(h), ctypes.c_int(n_steps),
                   ctypes.c_int(plant.substeps), ptr(pp), ptr(has, ctypes.c_int), ptr(lo), ptr(hi),
                   ctypes.c_double(DIVERGENCE_BOUND), ctypes.c_int(FAULT_MASK), ptr(T_), ptr(Q), ptr(Uo),
                   ptr(UT), ptr(SIG), ptr(E), ptr(X_), ptr(ST, ctypes.c_int), ctypes.byref(n_out),
                   ctypes.byref(which), ptr(QR), *_sensed_args(sensed))
    w = n_out.value
    end_time = float(T_[w - 1])
    status, message = RUN_OK, "completed"
    if code == 1:
        status, message = RUN_DIVERGED, _diverged_message(end_time)
    elif code == 2:
        name = names[which.value]
        status, message = RUN_LEFT_DOMAIN, _left_message(name, Q[w - 1, which.value], limits[name], end_time)
    elif code == 3:
        status, message = RUN_FAULT, _fault_message(int(ST[w - 1]), end_time)
    return SimResult(t=T_[:w], q=Q[:w], u=Uo[:w], U=UT[:w], sigma=SIG[:w], e=E[:w], x=X_[:w],
                     ctrl_status=ST[:w].astype(int), status=status, end_time=end_time, message=message,
                     ref=np.tile(ref, (w, 1)), q_read=QR[:w])


def _sensed_args(sensed: _SensedRun | None) -> tuple:
    """The fused loop's sensed arguments: the estimator's parameters and the noise (or NULL)."""
    if sensed is None:
        return ()
    return (sensed.c_params.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
            None if sensed.noise is None else sensed.noise.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
