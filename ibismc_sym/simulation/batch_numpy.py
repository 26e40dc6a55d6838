"""The batch engine's numpy path: runs with one period, length and substeps stepped together over arrays.

Exactly the loop of the C path (templates/batch_loop.c.j2), written over numpy arrays: for a
sensed run the sensor model (delay, noise, quantization) and the estimator's generated numpy
module, the controller's `reset_arrays` / `step_arrays` (its generated numpy module), the
metrics accumulated sample by sample, and the plant's RK4
(`ibismc_sym.simulation.plant.rk4_period`).  Any controller with the contract of ibismc_sym.core.interface
runs here: the IBISMC and the baselines alike (`ArrayController`).
"""

from __future__ import annotations

from types import ModuleType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ibismc_sym.core import interface
from ibismc_sym.simulation.batch_runs import Runs, run_noise
from ibismc_sym.simulation.closed_loop import DIVERGENCE_BOUND, FAULT_MASK
from ibismc_sym.simulation.plant import rk4_period
from ibismc_sym.simulation.sensing import Sensing, SensorChain

__all__ = ["ArrayController", "Accumulator", "NumpyGroup"]

_SATURATED = int(interface.Status.SATURATED)


class ArrayController:
    """A controller's numpy module behind one state convention: a tuple of arrays, one per state variable.

    The IBISMC's module steps (chi, z); a baseline's module steps its own tuple.

    Parameters
    ----------
    module : module
        The generated numpy module (`reset_arrays`, `step_arrays`).
    controller : str
        "ibismc", "lqr" or "sosmc".
    """

    def __init__(self, module: ModuleType, controller: str):
        self.module, self.ibismc = module, controller == "ibismc"

    def reset(self, P, q: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, ...]:
        """The state at the start of the runs (a tuple of arrays)."""
        if self.ibismc:
            chi, z, _ = self.module.reset_arrays(P, q, ref)
            return (*chi, z)
        state, _ = self.module.reset_arrays(P, q, ref)
        return tuple(state)

    def step(self, P, q: np.ndarray, ref: np.ndarray, state: tuple[np.ndarray, ...], dt: float
             ) -> tuple[Mapping[str, Any], tuple[np.ndarray, ...]]:
        """The outputs (u, b, e, status, ...) and the state after dt."""
        if self.ibismc:
            out, chi, z = self.module.step_arrays(P, q, ref, np.stack(state[:3]), state[3], dt)
            return out, (*chi, z)
        out, nxt = self.module.step_arrays(P, q, ref, state, dt)
        return out, tuple(nxt)


class Accumulator:
    """The metrics of the C loop's batch_metrics, over arrays (one entry per run of a group).

    Parameters
    ----------
    K : int
        The group's number of runs.
    band, rms_after : numpy.ndarray
        The settling bands (4,) and the RMS start per run.
    """

    def __init__(self, K: int, band: np.ndarray, rms_after: np.ndarray):
        self.band, self.rms_after = band, rms_after
        self.rows = np.zeros(K, np.intc)
        self.t_prev, self.u_prev = np.zeros(K), np.zeros(K)
        self.abs_prev = np.zeros((K, 2))
        self.pending = np.zeros((K, 4), bool)
        self.settle, self.f_out, self.t_out, self.peak_err = (np.zeros((K, 4)) for _ in range(4))
        self.itae, self.iae = np.zeros((K, 2)), np.zeros((K, 2))
        self.tv, self.peak, self.rms_sum, self.sat_time = (np.zeros(K) for _ in range(4))
        self.b_abs_min = np.full(K, np.inf)
        self.rms_n = np.zeros(K, np.intc)
        self.q_last = np.zeros((K, 4))
        self.e1_last = np.zeros(K)
        self.status_last = np.zeros(K, np.intc)

    def add(self, s: np.ndarray, t: float, q: Sequence[np.ndarray], r: np.ndarray, o: Mapping[str, Any]) -> None:
        """Sample at t of the runs s (indices), true state q, reference rows r (5, len(s))."""
        qa = np.stack(q, axis=1)
        err = np.stack([qa[:, 0] - r[0], qa[:, 1] - r[1], qa[:, 2], qa[:, 3]], axis=1)
        a = np.abs(err)
        f = a - self.band
        outside = ~(f <= 0)
        back = ~outside & self.pending[s]
        cross = self.t_out[s] + (t - self.t_out[s]) * self.f_out[s] / np.where(back, self.f_out[s] - f, 1.0)
        self.settle[s] = np.where(back, cross, self.settle[s])
        self.pending[s] = np.where(outside, True, np.where(back, False, self.pending[s]))
        self.f_out[s] = np.where(outside, f, self.f_out[s])
        self.t_out[s] = np.where(outside, t, self.t_out[s])
        self.peak_err[s] = np.where(~(a <= self.peak_err[s]), a, self.peak_err[s])
        self.q_last[s] = qa
        u, b = o["u"], o["b"]
        later = self.rows[s] > 0
        d = t - self.t_prev[s]
        ae = a[:, [0, 2]]
        self.iae[s] += np.where(later[:, None], d[:, None] * (ae + self.abs_prev[s]) / 2.0, 0.0)
        self.itae[s] += np.where(later[:, None], d[:, None] * (t * ae + self.t_prev[s][:, None] * self.abs_prev[s])
                                 / 2.0, 0.0)
        self.tv[s] += np.where(later, np.abs(u - self.u_prev[s]), 0.0)
        self.peak[s] = np.where(~(np.abs(u) <= self.peak[s]), np.abs(u), self.peak[s])
        late = t >= self.rms_after[s]
        self.rms_sum[s] += np.where(late, u * u, 0.0)
        self.rms_n[s] += late
        self.b_abs_min[s] = np.where(~(np.abs(b) >= self.b_abs_min[s]), np.abs(b), self.b_abs_min[s])
        self.abs_prev[s] = ae
        self.t_prev[s] = t
        self.u_prev[s] = u
        self.e1_last[s] = o["e"][0]
        self.status_last[s] = o["status"]
        self.rows[s] += 1

    def store(self, out: Mapping[str, np.ndarray], rows: np.ndarray, s: np.ndarray, code: int, end_time: float,
              which: np.ndarray | None = None, diverged_q: np.ndarray | None = None) -> None:
        """Write the runs s (group indices) into the result rows `rows`."""
        out["outcome"][rows] = code
        out["left"][rows] = -1 if which is None else which
        out["end_time"][rows] = end_time
        ok = code == 0
        out["settling_time"][rows] = np.where(ok & ~self.pending[s], self.settle[s], np.nan)
        out["peak_error"][rows] = self.peak_err[s]
        out["itae"][rows], out["iae"][rows] = self.itae[s], self.iae[s]
        out["u_tv"][rows], out["u_peak"][rows] = self.tv[s], self.peak[s]
        with np.errstate(invalid="ignore", divide="ignore"):
            out["u_rms"][rows] = np.where(self.rms_n[s] > 0, np.sqrt(self.rms_sum[s] / np.maximum(self.rms_n[s], 1)),
                                          np.nan)
        out["b_abs_min"][rows], out["sat_time"][rows] = self.b_abs_min[s], self.sat_time[s]
        if diverged_q is None:
            out["n_samples"][rows] = self.rows[s]
            out["q_final"][rows], out["e1_final"][rows] = self.q_last[s], self.e1_last[s]
            out["status"][rows] = self.status_last[s]
        else:
            out["n_samples"][rows] = self.rows[s] + 1
            out["q_final"][rows] = np.where(np.isfinite(diverged_q), diverged_q, np.nan)
            out["e1_final"][rows] = np.nan
            out["status"][rows] = -1


class NumpyGroup:
    """Runs with one period, length and substeps, stepped together over arrays.

    Parameters
    ----------
    law : ArrayController
        The controller.
    acc : callable
        The plant's accelerations over arrays (`ibismc_sym.simulation.plant.PlantEquations.function`).
    ref_fn : callable
        t -> r0..r4, with the attribute ``constant``.
    limits : sequence of (int, float, float)
        (index in q, low, high) of the domain.
    runs : Runs
    idx : numpy.ndarray
        The group's rows of `runs`.
    plant : numpy.ndarray
        (len(idx), n_plant) the plant parameters with the extra accelerations.
    h, n, sub : float, int, int
        Period, samples after the first, RK4 steps per period.
    band, rms_after : numpy.ndarray
        The settling bands (4,) and the RMS start per run.
    sensing : Sensing
        The sensor model of the sensed runs.
    estimator : module
        The estimator's generated numpy module (`init_arrays`, `step_arrays`).
    """

    def __init__(self, law: ArrayController, acc: Callable, ref_fn: Callable,
                 limits: Sequence[tuple[int, float, float]], runs: Runs, idx: np.ndarray, plant: np.ndarray, h: float,
                 n: int, sub: int, band: np.ndarray, rms_after: np.ndarray, sensing: Sensing, estimator: ModuleType):
        self.law, self.acc, self.limits = law, acc, tuple(limits)
        self.idx, self.h, self.n, self.sub = idx, h, n, sub
        self.P = [np.ascontiguousarray(runs.ctrl_params[idx, j]) for j in range(runs.ctrl_params.shape[1])]
        self.pp = [np.ascontiguousarray(plant[:, j]) for j in range(plant.shape[1])]
        self.q = tuple(np.array(runs.q0[idx, j], dtype=float) for j in range(4))
        if getattr(ref_fn, "constant", False):
            self.ref = np.asarray(ref_fn(0.0), dtype=float)[None, :]
        else:
            self.ref = np.array([ref_fn(k * h) for k in range(n + 1)], dtype=float)
        noises = [run_noise(runs, int(i)) for i in idx]
        noise = np.stack([np.zeros((n + 1, sensing.n_y)) if nz is None else nz for nz in noises]) \
            if any(nz is not None for nz in noises) else None
        self.sensor = SensorChain(sensing, estimator, [np.ascontiguousarray(runs.est_params[idx, j])
                                                       for j in range(runs.est_params.shape[1])],
                                  noise, runs.sensed[idx], h)
        K = idx.size
        self.acc_metrics = Accumulator(K, band, rms_after)

    def _ref_row(self, k: int, K: int) -> np.ndarray:
        row = self.ref[k if self.ref.shape[0] > 1 else 0]
        return np.broadcast_to(row[:, None], (5, K))

    def _left(self, qa: np.ndarray, bad: np.ndarray) -> np.ndarray:
        """The index in q of the first coordinate outside the domain (as the C loop reports it), else -1."""
        which = np.full(qa.shape[1], -1)
        for j, lo, hi in sorted(self.limits, reverse=True):
            outside = ~((lo <= qa[j]) & (qa[j] <= hi))
            which = np.where(outside & ~bad, j, which)
        return which

    def run(self, out: Mapping[str, np.ndarray]) -> None:
        """Run the group to its end, writing each run's metrics into the result arrays `out`."""
        law, h, n = self.law, self.h, self.n
        K = self.idx.size
        act = np.arange(K)  # group indices of the runs still going
        q, P, pp = self.q, self.P, self.pp
        acc = self.acc_metrics
        with np.errstate(all="ignore"):
            qm, se = self.sensor.observe(act, np.stack(q), 0)
            state = law.reset(P, qm, self._ref_row(0, K))
            for k in range(n + 1):
                t = k * h
                last = k == n
                rk = self._ref_row(k, act.size)
                if k > 0:
                    qm, se = self.sensor.observe(act, np.stack(q), k)
                o, state = law.step(P, qm, rk, state, 0.0 if last else h)
                o = {**o, "status": np.asarray(o["status"]) | se}
                self.sensor.applied(act, o["u"])
                acc.add(act, t, q, rk, o)
                status = np.asarray(o["status"])
                fault = (status & FAULT_MASK) != 0
                if fault.any():
                    acc.store(out, self.idx[act[fault]], act[fault], 3, t)
                if last:
                    acc.store(out, self.idx[act[~fault]], act[~fault], 0, t)
                    return
                keep = ~fault
                act, q, state, P, pp, o = _select(keep, act, q, state, P, pp, o)
                if act.size == 0:
                    return
                acc.sat_time[act] += np.where((np.asarray(o["status"]) & _SATURATED) != 0, h, 0.0)
                q = rk4_period(self.acc, q, o["u"], t, h, self.sub, pp)
                qa = np.stack(q)
                bad = ~np.all(np.isfinite(qa) & (np.abs(qa) < DIVERGENCE_BOUND), axis=0)
                if bad.any():
                    acc.store(out, self.idx[act[bad]], act[bad], 1, t + h, diverged_q=qa[:, bad].T)
                which = self._left(qa, bad)
                left = which >= 0
                if left.any():
                    s = act[left]
                    ql = tuple(c[left] for c in q)
                    qm, se = self.sensor.observe(s, np.stack(ql), k + 1)
                    Pl = [c[left] if np.ndim(c) else c for c in P]
                    ol, _ = law.step(Pl, qm, self._ref_row(k + 1, s.size), tuple(c[left] for c in state), 0.0)
                    ol = {**ol, "status": np.asarray(ol["status"]) | se}
                    acc.add(s, t + h, ql, self._ref_row(k + 1, s.size), ol)
                    acc.store(out, self.idx[s], s, 2, t + h, which=which[left])
                keep = ~(bad | left)
                if not keep.all():
                    act, q, state, P, pp, _ = _select(keep, act, q, state, P, pp, None)
                    if act.size == 0:
                        return


def _select(keep: np.ndarray, act: np.ndarray, q: Sequence[np.ndarray], state: tuple[np.ndarray, ...], P: list,
            pp: list, o: Mapping[str, Any] | None):
    """The runs kept (a mask over the active runs)."""
    if keep.all():
        return act, q, state, P, pp, o
    o2 = None if o is None else {"u": o["u"][keep], "status": np.asarray(o["status"])[keep]}
    return (act[keep], tuple(c[keep] for c in q), tuple(c[keep] for c in state),
            [c[keep] if np.ndim(c) else c for c in P], [c[keep] if np.ndim(c) else c for c in pp], o2)
