"""The batch closed-loop engine: many runs of `simulate`'s sampled loop at once, metrics only.

    engine = BatchEngine(synthesis)                  # the IBISMC; backend "auto": C where a compiler works
    lqr = BatchEngine(synthesis, controller="lqr")   # a baseline, through the same engine
    runs = engine.runs(ctrl_params=G, q0=starts)     # one row per run; scalars and rows broadcast
    res = engine.run(runs, settle_band=(0.02, 0.05, 0.0175, 0.05))
    res.outcome, res.settled, res.settling_time, res.itae, res.u_tv, res.b_margin, ...

Every controller runs here with one semantics, that of ibismc_sym.simulation.closed_loop.simulate: the
controller sampled every period (its output from the state at t_k, then its state
advanced), u held over the period (zero-order hold) while the plant integrates the model
with RK4 (the model's disturbance included), the run ending on a non-finite or huge state
("diverged"), on leaving the validity domain ("left_domain", after the state that left is
evaluated once) or on a controller fault ("controller_fault").  The controller is generated
code with the contract of ibismc_sym.core.interface: the IBISMC's law, or a baseline's (LQR,
SOSMC; ibismc_sym.codegen.baselines).  An `EngineSpec` says what to run; it pickles, so a
dask worker builds the same engine from it (ibismc_sym.simulation.distributed).

A run adds to `simulate`: its own plant parameters (parameter error), constant extra
accelerations on p1'', on p2'' and a matched one (added to U), switched on at a step
time, and, for a *sensed* run, the sensor model and the generated estimator of
ibismc_sym.simulation.sensing between the plant and the controller: at sample k the
measured signals of the true state taken `delay` samples earlier, plus the run's noise row
k, quantized, then the estimator (its init at the first sample, its step after), whose
estimate is what the controller reads; the metrics are of the true state.  The noise of a
run is drawn with numpy from its seed (standard normals, (n_steps + 1) x n_y, scaled by the
run's std per measured signal) and passed to the C loop, so both paths see the same numbers.

Two paths run the one generated step: "c" links the controller's C with the batch loop
(templates/batch_loop.c.j2) and the plant kernel, and runs chunks of runs on threads
(ctypes releases the GIL during the call; ibismc_sym.simulation.batch_c); "numpy" runs the
controller's numpy module over arrays (ibismc_sym.simulation.batch_numpy), runs with the same
period, length and substeps as one group.

Metrics, accumulated sample by sample over the samples `simulate` records (the state that
left the domain included; the non-finite state of a diverged run excluded), with the errors
(p1 - r, p1' - r', p2, p2') and r the reference at the sample:

- settling_time per coordinate: the first time from which the error stays within the
  absolute band of the batch, the crossing interpolated linearly between samples
  (0 if always inside); NaN if the run is not "ok" or ends outside the band.  A run is
  *settled* (`EngineResult.settled`) when every coordinate entered its band at least the
  dwell `ibismc_sym.simulation.metrics.settle_dwell` before the end (ibismc_sym.simulation.batch_runs);
- itae, iae of p1 - r and of p2 (trapezoidal), u_tv (sum |u_k - u_(k-1)|), u_peak (max |u|),
  u_rms (RMS of u over the samples at t >= rms_after), b_abs_min (min |b|) and b_margin
  (min |b| / b_min; NaN for a controller without b_min), sat_time (h times the held samples
  that were at the input limit), peak_error per coordinate, and the last sample's q, e1 and
  status.
"""

from __future__ import annotations

import dataclasses
import os
import time
from dataclasses import fields
from typing import Any, Mapping, Sequence

import numpy as np
from tqdm import tqdm

from ibismc_sym.codegen.pyloader import module_from_source
from ibismc_sym.core.cbuild import CompileError, compiler_available
from ibismc_sym.core.errors import ExitStatus, IbismcError
from ibismc_sym.simulation.batch_c import CLoop
from ibismc_sym.simulation.batch_numpy import ArrayController, NumpyGroup
from ibismc_sym.simulation.batch_runs import OUTCOMES, RUN_DTYPE, RUN_WIDTH, EngineResult, Runs, empty_result, run_noise
from ibismc_sym.simulation.engine_spec import EngineSpec, engine_spec
from ibismc_sym.simulation.plant import DEFAULT_SUBSTEPS
from ibismc_sym.simulation.sensing import Sensing, estimator_module, estimator_params_at
from ibismc_sym.synthesis.conditions import reference_from_chain

__all__ = ["runs_bar", "OUTCOMES", "ENGINE_PATHS", "DEFAULT_SETTLE_BAND", "BatchError", "Runs", "EngineResult",
           "BatchEngine", "run_noise"]

# The engine's two paths for the generated step: compiled C on threads, or numpy over arrays.
ENGINE_PATHS = ("auto", "c", "numpy")
# Absolute settling band per coordinate (p1, p1', p2, p2') in model units, when a batch names none.
DEFAULT_SETTLE_BAND = (0.01, 0.01, 0.01, 0.01)


class BatchError(IbismcError):
    """A batch description is invalid, or the requested backend cannot run."""

    exit_status = ExitStatus.INTERNAL


def _usable_cpus() -> int:
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class BatchEngine:
    """Closed loops of many runs of one controller on one model's plant (see the module docstring).

    Parameters
    ----------
    source : Synthesis or EngineSpec
        A certified synthesis, or the `EngineSpec` of one of its controllers.
    backend : {"auto", "c", "numpy"}, optional
        "c": the controller's C with the batch loop (a C compiler is needed); "numpy": its
        numpy module over arrays; "auto": "c" where a compiler works, else "numpy".
    controller : {"ibismc", "lqr", "sosmc"}, optional
        With a synthesis: the controller to run (the generated IBISMC, or a baseline).
    with_disturbance : bool, optional
        With a synthesis: include the model's `simulation.disturbance` in the plant.
    threads : int, optional
        Threads for the C path (default: the CPUs this process may use).
    sensing : Sensing, optional
        With a synthesis: the sensor model and estimator of the sensed runs (default the
        model's, ibismc_sym.simulation.sensing.model_sensing).

    Attributes
    ----------
    spec : EngineSpec
    synthesis : Synthesis or None
        The synthesis it was built from (None when built from a spec).
    backend : str
        "c" or "numpy".
    param_names : tuple of str
        The controller parameter vector's names.
    plant_param_names : tuple of str
        The model parameters, the order of `Runs.plant_params`.
    sensing : Sensing
        The sensor model and the estimator of the sensed runs.
    est_param_names : tuple of str
        The estimator parameter vector's names, the order of `Runs.est_params`.
    """

    def __init__(self, source, backend: str = "auto", *, controller: str = "ibismc", with_disturbance: bool = True,
                 threads: int | None = None, sensing: Sensing | None = None):
        if backend not in ENGINE_PATHS:
            raise BatchError(f"unknown batch backend {backend!r}; choose one of {', '.join(ENGINE_PATHS)}")
        if isinstance(source, EngineSpec):
            self.spec, self.synthesis = source, None
        else:
            self.spec, self.synthesis = engine_spec(source, controller, with_disturbance, sensing), source
        spec = self.spec
        self.name, self.controller = spec.model, spec.controller
        self.param_names: tuple[str, ...] = spec.param_names
        self._default_params = np.array(spec.param_defaults, dtype=float)
        self.plant_param_names: tuple[str, ...] = spec.plant_param_names
        self.sensing = spec.sensing
        self.est_param_names: tuple[str, ...] = spec.sensing.param_names
        self._default_plant = np.array([float(v) for v in self._plant_defaults()], dtype=float)
        self.threads = max(1, int(threads or _usable_cpus()))
        self._ref_fn = reference_from_chain(spec.reference)
        self._has_lim = np.zeros(4, np.intc)
        self._lo, self._hi = np.zeros(4), np.zeros(4)
        for i, lo, hi in spec.limits:
            self._has_lim[i], self._lo[i], self._hi[i] = 1, lo, hi
        self._c: CLoop | None = None
        self._law: ArrayController | None = None
        self._acc = None
        self._estimator = None
        chosen = backend
        if backend in ("auto", "c"):
            try:
                if not compiler_available():
                    raise CompileError("no C compiler answers")
                self._c = CLoop(spec)
                chosen = "c"
            except (OSError, CompileError) as err:
                if backend == "c":
                    raise BatchError(f"the C batch loop cannot be built: {err}") from err
                chosen = "numpy"
        if chosen == "numpy":
            module = module_from_source(spec.controller_py, f"ibismc_engine_{spec.prefix}")
            self._law = ArrayController(module, spec.controller)
            self._acc = spec.plant.function("numpy")
            self._estimator = estimator_module(spec.sensing)
        self.backend = chosen

    # what `run` returns, and what a stored result is read back as (ibismc_sym.simulation.sweep_cache)
    result_type: type[EngineResult] = EngineResult

    def identity(self) -> str:
        """What decides a run's result beside the run itself: the spec's digest, the path and the controller.

        Returns
        -------
        str
        """
        return f"{self.spec.digest}:{self.backend}:{self.controller}"

    def _plant_defaults(self) -> list[float]:
        names = self.param_names
        return [self._default_params[names.index(n)] if n in names else np.nan for n in self.plant_param_names]

    # --- describing runs --------------------------------------------------------------------
    def default_params(self, params: Mapping[str, float] | None = None) -> np.ndarray:
        """The controller parameter vector of the model file, with the entries of `params` replaced.

        Parameters
        ----------
        params : mapping, optional
            Values by flat name (``kappa1``, ``u_limit``, ``m``, ...).

        Returns
        -------
        numpy.ndarray
            (n_param,)
        """
        P = self._default_params.copy()
        for k, v in (params or {}).items():
            if k not in self.param_names:
                raise BatchError(f"unknown controller parameter {k!r}; known: {', '.join(self.param_names)}")
            P[self.param_names.index(k)] = float(v)
        return P

    def runs(self, n: int | None = None, **values: Any) -> Runs:
        """Runs with the model file's defaults, the named fields replaced and broadcast to n rows.

        Parameters
        ----------
        n : int, optional
            The number of runs (default: the longest leading dimension among the arrays given).
        **values
            Fields of `Runs`; a scalar (or one row for the (R, k) fields) applies to every run.

        Returns
        -------
        Runs
        """
        unknown = sorted(set(values) - {f.name for f in fields(Runs)})
        if unknown:
            raise BatchError(f"unknown run field(s) {unknown}; known: {[f.name for f in fields(Runs)]}")
        spec = self.spec
        sensing = spec.sensing
        width = {**RUN_WIDTH, "ctrl_params": len(self.param_names), "plant_params": len(self.plant_param_names),
                 "noise_std": sensing.n_y, "est_params": len(self.est_param_names)}
        defaults = {
            "ctrl_params": self._default_params, "plant_params": self._default_plant,
            "q0": np.array(spec.q0, dtype=float), "period": spec.period, "duration": spec.duration,
            "substeps": DEFAULT_SUBSTEPS, "accel_p1": 0.0, "accel_p2": 0.0, "accel_matched": 0.0,
            "accel_t_on": 0.0, "sensed": sensing.declared,
            "noise_std": np.array(sensing.noise if sensing.declared else np.zeros(sensing.n_y), dtype=float),
            "seed": 0, "est_params": self._est_params(values.get("period")),
        }
        arrays = {}
        for f in fields(Runs):
            a = np.asarray(values.get(f.name, defaults[f.name]), dtype=RUN_DTYPE.get(f.name, float))
            w = width.get(f.name)
            if (w is None and a.ndim > 1) or (w is not None and (a.ndim > 2 or (a.ndim >= 1 and a.shape[-1] != w))):
                shape = f"(R, {w})" if w else "(R,)"
                raise BatchError(f"run field {f.name!r} must be a scalar, a row or of shape {shape}, not {a.shape}")
            arrays[f.name] = a
        lead = [a.shape[0] for name, a in arrays.items() if a.ndim == (2 if name in width else 1)]
        R = int(n if n is not None else (max(lead) if lead else 1))
        out = {}
        for name, a in arrays.items():
            full = (R, width[name]) if name in width else (R,)
            try:
                out[name] = np.ascontiguousarray(np.broadcast_to(a, full))
            except ValueError as err:
                raise BatchError(f"run field {name!r} of shape {a.shape} does not fit {R} runs") from err
        return Runs(**out)

    def _est_params(self, period: Any) -> np.ndarray:
        """The estimator's parameters for runs of these periods: an observer's redesigned per period."""
        sensing = self.spec.sensing
        default = np.array(sensing.param_defaults, dtype=float)
        if period is None or not sensing.discrete:
            return default
        h = np.asarray(period, dtype=float)
        distinct = {float(v) for v in np.atleast_1d(h)} - {float(sensing.design.period)}
        if not distinct:
            return default
        if self.synthesis is None:
            raise BatchError(f"the {sensing.design.kind} estimator holds its sample period: give est_params designed "
                             "for each period (ibismc_sym.simulation.sensing.estimator_params_at)")
        table = {v: np.array(estimator_params_at(self.synthesis, sensing, v)) for v in distinct}
        table[float(sensing.design.period)] = default
        if h.ndim == 0:
            return table[float(h)]
        return np.stack([table[float(v)] for v in h])

    def own(self, runs: Runs) -> Runs:
        """`runs` with this engine's controller parameters (the model file's): the same scenarios
        for another controller.

        Parameters
        ----------
        runs : Runs
            Runs of any controller of the same model.

        Returns
        -------
        Runs
        """
        return dataclasses.replace(runs, ctrl_params=np.ascontiguousarray(
            np.broadcast_to(self._default_params, (len(runs), len(self._default_params)))))

    def _check(self, runs: Runs) -> np.ndarray:
        """n_steps per run; a BatchError on a value no run can have."""
        if runs.ctrl_params.shape[1:] != (len(self.param_names),):
            raise BatchError(f"ctrl_params must have {len(self.param_names)} columns ({', '.join(self.param_names)})")
        if runs.plant_params.shape[1:] != (len(self.plant_param_names),):
            raise BatchError(f"plant_params must have {len(self.plant_param_names)} columns "
                             f"({', '.join(self.plant_param_names)})")
        bad = []
        if not np.all(np.isfinite(runs.period) & (runs.period > 0)):
            bad.append("period must be finite and > 0")
        if not np.all(np.isfinite(runs.duration) & (runs.duration >= 0)):
            bad.append("duration must be finite and >= 0")
        if not np.all(runs.substeps >= 1):
            bad.append("substeps must be >= 1")
        if runs.noise_std.shape[1:] != (self.sensing.n_y,):
            bad.append(f"noise_std must have {self.sensing.n_y} columns ({', '.join(self.sensing.names)})")
        if runs.est_params.shape[1:] != (len(self.est_param_names),):
            bad.append(f"est_params must have {len(self.est_param_names)} columns ({', '.join(self.est_param_names)})")
        elif not np.all(np.isfinite(runs.est_params)):
            bad.append("est_params must be finite")
        if not np.all(np.isfinite(runs.noise_std) & (runs.noise_std >= 0)):
            bad.append("noise_std must be finite and >= 0")
        if not np.all(np.isfinite(runs.q0)):
            bad.append("q0 must be finite")
        if not np.all(runs.seed >= 0):
            bad.append("seed must be >= 0")
        if bad:
            raise BatchError("invalid runs: " + "; ".join(bad))
        n_steps = np.rint(runs.duration / runs.period)
        if np.any(n_steps > np.iinfo(np.intc).max - 2):
            raise BatchError("a run has too many steps (duration / period)")
        return n_steps.astype(np.intc)

    def _ref_tables(self, runs: Runs, n_steps: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference rows at the samples: one row for a constant reference, else a table per
        distinct (period, n_steps)."""
        R = len(runs)
        if getattr(self._ref_fn, "constant", False):
            return (np.asarray(self._ref_fn(0.0), dtype=float), np.zeros(R, np.longlong), np.zeros(R, np.intc))
        tables, offsets, at = [], np.zeros(R, np.longlong), 0
        keys: dict[tuple[float, int], int] = {}
        for i in range(R):
            key = (float(runs.period[i]), int(n_steps[i]))
            if key not in keys:
                h, n = key
                tab = np.array([self._ref_fn(k * h) for k in range(n + 1)], dtype=float).ravel()
                keys[key] = at
                tables.append(tab)
                at += tab.size
            offsets[i] = keys[key]
        return np.concatenate(tables), offsets, np.full(R, 5, np.intc)

    def _plant_matrix(self, runs: Runs) -> np.ndarray:
        extra = np.stack([runs.accel_p1, runs.accel_p2, runs.accel_matched, runs.accel_t_on], axis=1)
        return np.ascontiguousarray(np.hstack([runs.plant_params, extra]), dtype=float)

    # --- running ----------------------------------------------------------------------------
    def run(self, runs: Runs, *, settle_band: Sequence[float] | np.ndarray | None = None,
            rms_after: float | None = None, progress: bool = False, chunk_size: int | None = None) -> EngineResult:
        """Run every run; the metrics of each, in row order.

        Parameters
        ----------
        runs : Runs
            From `runs` (or built by hand with the same shapes).
        settle_band : sequence of 4 floats, optional
            Absolute band per coordinate (p1, p1', p2, p2') for the settling times
            (default `DEFAULT_SETTLE_BAND`).
        rms_after : float, optional
            The RMS of u is taken over the samples at t >= this (default: each run's half length).
        progress : bool, optional
            A tqdm bar over the chunks (on stderr).
        chunk_size : int, optional
            Runs per chunk (default: a few chunks per thread, at most 256 runs).

        Returns
        -------
        EngineResult
        """
        start = time.perf_counter()
        n_steps = self._check(runs)
        band = np.ascontiguousarray(DEFAULT_SETTLE_BAND if settle_band is None else settle_band, dtype=float)
        if band.shape != (4,) or not np.all(band >= 0):
            raise BatchError("settle_band must be 4 values >= 0 (p1, p1', p2, p2')")
        R = len(runs)
        after = (0.5 * runs.duration if rms_after is None else np.full(R, float(rms_after))).astype(float)
        out = empty_result(R)
        if R:
            if self.backend == "c":
                self._run_c(runs, n_steps, band, np.ascontiguousarray(after), out, progress, chunk_size)
            else:
                self._run_numpy(runs, n_steps, band, after, out, progress, chunk_size)
        margin = np.full(R, np.nan)
        if "b_min" in self.param_names:
            with np.errstate(divide="ignore", invalid="ignore"):
                b_min = runs.ctrl_params[:, self.param_names.index("b_min")]
                margin = np.where(b_min > 0, out["b_abs_min"] / np.where(b_min > 0, b_min, 1.0), np.nan)
        return EngineResult(**out, b_margin=margin, backend=self.backend, wall_s=time.perf_counter() - start)

    def _chunks(self, R: int, chunk_size: int | None, cap: int) -> list[tuple[int, int]]:
        size = chunk_size or max(1, min(cap, -(-R // (4 * self.threads))))
        return [(a, min(R, a + size)) for a in range(0, R, size)]

    def _run_c(self, runs: Runs, n_steps: np.ndarray, band: np.ndarray, after: np.ndarray,
               out: dict[str, np.ndarray], progress: bool, chunk_size: int | None) -> None:
        assert self._c is not None
        ref, ref_off, ref_stride = self._ref_tables(runs, n_steps)
        inputs = {  # the arrays the C loop reads, kept alive for the call
            "ctrl_params": np.ascontiguousarray(runs.ctrl_params, dtype=float),
            "plant_params": self._plant_matrix(runs), "q0": np.ascontiguousarray(runs.q0, dtype=float),
            "period": np.ascontiguousarray(runs.period, dtype=float), "n_steps": n_steps,
            "substeps": np.ascontiguousarray(runs.substeps, dtype=np.intc), "ref": np.ascontiguousarray(ref),
            "ref_offset": ref_off, "ref_stride": ref_stride,
            "sensed": np.ascontiguousarray(runs.sensed, dtype=np.intc),
            "est_params": np.ascontiguousarray(runs.est_params, dtype=float), "rms_after": after, "band": band,
            "has_lim": self._has_lim, "lo": self._lo, "hi": self._hi,
        }
        with runs_bar(len(runs), progress) as bar:
            self._c.run(runs, inputs, out, self._chunks(len(runs), chunk_size, 256), self.threads, bar.update)

    def _run_numpy(self, runs: Runs, n_steps: np.ndarray, band: np.ndarray, after: np.ndarray,
                   out: dict[str, np.ndarray], progress: bool, chunk_size: int | None) -> None:
        groups: dict[tuple[float, int, int], list[int]] = {}
        for i in range(len(runs)):
            groups.setdefault((float(runs.period[i]), int(n_steps[i]), int(runs.substeps[i])), []).append(i)
        plant = self._plant_matrix(runs)
        jobs = []
        for key, members in groups.items():
            idx = np.asarray(members)
            size = chunk_size or 512
            jobs += [(key, idx[a:a + size]) for a in range(0, idx.size, size)]
        assert self._law is not None and self._acc is not None and self._estimator is not None
        with runs_bar(len(runs), progress) as bar:
            for (h, n, sub), idx in jobs:
                self._run_group(runs, idx, plant[idx], h, n, sub, band, after[idx], out)
                bar.update(idx.size)

    def _run_group(self, runs: Runs, idx: np.ndarray, plant: np.ndarray, h: float, n: int, sub: int,
                   band: np.ndarray, after: np.ndarray, out: dict[str, np.ndarray]) -> None:
        """One group of the numpy path (the runs `idx`, of one period, length and substeps)."""
        assert self._law is not None and self._acc is not None and self._estimator is not None  # the numpy path's
        NumpyGroup(self._law, self._acc, self._ref_fn, self.spec.limits, runs, idx, plant, h, n, sub,
                   band, after, self.sensing, self._estimator).run(out)


class _NullBar:
    def update(self, n: int) -> None:
        pass

    def __enter__(self) -> "_NullBar":
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def runs_bar(total: int, enabled: bool, label: str = "batch"):
    """A tqdm bar over `total` runs, or one that shows nothing where progress is off.

    Parameters
    ----------
    total : int
    enabled : bool
    label : str, optional
        The bar's description.

    Returns
    -------
    tqdm.tqdm or a bar of the same interface that draws nothing
    """
    if not enabled:
        return _NullBar()
    return tqdm(total=total, unit="run", desc=label, leave=False, mininterval=0.2)
