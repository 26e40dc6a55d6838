"""What the batch engine takes and gives: the runs (one row per run) and their metrics.

    runs = engine.runs(q0=starts, plant_params=draws)     # Runs: broadcast from the defaults
    res = engine.run(runs, settle_band=bands)            # EngineResult: row i is run i
    res.settled, res.settling_time, res.u_rms, ...

A run is settled when it completed and every coordinate stayed inside its absolute band over
the last `ibismc_sym.simulation.metrics.settle_dwell` of the run (at least 1 s, or a tenth of the run):
`EngineResult.settling_time` is when it entered the band for the last time, `settled` asks it
to be at least the dwell before the end.  Tuning, the robustness report and every comparison
use this one rule, for every controller.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from ibismc_sym.core import interface
from ibismc_sym.simulation.closed_loop import RUN_DIVERGED, RUN_FAULT, RUN_LEFT_DOMAIN, RUN_OK
from ibismc_sym.simulation.metrics import held_to_the_end
from ibismc_sym.simulation.sensing import sensor_noise

__all__ = ["OUTCOMES", "Runs", "EngineResult", "run_noise", "RUN_WIDTH", "RUN_DTYPE", "empty_result"]

# outcome codes: the index in this tuple (the run statuses of ibismc_sym.simulation.closed_loop)
OUTCOMES = (RUN_OK, RUN_DIVERGED, RUN_LEFT_DOMAIN, RUN_FAULT)


@dataclass
class Runs:
    """One row per run; build it with `BatchEngine.runs`, which fills the defaults and broadcasts.

    Parameters
    ----------
    ctrl_params : numpy.ndarray
        (R, n_param) the controller's flat parameter vectors (`BatchEngine.param_names`:
        model parameters, kappa1..5, eta1..4, u_limit, b_min, state_limit).
    plant_params : numpy.ndarray
        (R, n_model) the plant's model parameter values (`BatchEngine.plant_param_names`);
        they may differ from the controller's (parameter error).
    q0 : numpy.ndarray
        (R, 4) initial state (p1, p1', p2, p2').
    period, duration : numpy.ndarray
        (R,) controller period and run length, s.
    substeps : numpy.ndarray
        (R,) int, RK4 steps per period.
    accel_p1, accel_p2, accel_matched, accel_t_on : numpy.ndarray
        (R,) extra accelerations on p1'', on p2'', added to U (matched), and their step time.
    sensed : numpy.ndarray
        (R,) bool: the controller reads the estimate from the measured signals (the sensor
        model and the estimator, ibismc_sym.simulation.sensing); else the exact state.
    noise_std : numpy.ndarray
        (R, n_y) standard deviation of the noise on each measured signal.
    seed : numpy.ndarray
        (R,) int, the seed of the run's noise.
    est_params : numpy.ndarray
        (R, n_est) the estimator's flat parameter vectors (`BatchEngine.est_param_names`).
    """

    ctrl_params: np.ndarray
    plant_params: np.ndarray
    q0: np.ndarray
    period: np.ndarray
    duration: np.ndarray
    substeps: np.ndarray
    accel_p1: np.ndarray
    accel_p2: np.ndarray
    accel_matched: np.ndarray
    accel_t_on: np.ndarray
    sensed: np.ndarray
    noise_std: np.ndarray
    seed: np.ndarray
    est_params: np.ndarray

    def __len__(self) -> int:
        return int(self.period.shape[0])

    def digest(self) -> str:
        """A hash of every field's dtype, shape and values: equal digests, equal runs.

        Returns
        -------
        str
            sha256, hexadecimal.
        """
        h = hashlib.sha256()
        for f in fields(self):
            a = np.ascontiguousarray(getattr(self, f.name))
            h.update(f"{f.name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.tobytes())
        return h.hexdigest()

    def take(self, index: Any) -> "Runs":
        """The runs at `index` (an index array, a mask or a slice).

        Parameters
        ----------
        index : array_like or slice

        Returns
        -------
        Runs
        """
        return Runs(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def cross(self, ctrl_params: np.ndarray) -> "Runs":
        """Every parameter set on every run of this set: (G x R) runs, parameter set major.

        Parameters
        ----------
        ctrl_params : numpy.ndarray
            (G, n_param) controller parameter vectors.

        Returns
        -------
        Runs
            Run g * R + i is run i of this set with parameter set g.
        """
        G = np.atleast_2d(np.asarray(ctrl_params, dtype=float))
        R = len(self)
        out = {f.name: np.tile(getattr(self, f.name), (G.shape[0],) + (1,) * (getattr(self, f.name).ndim - 1))
               for f in fields(self)}
        out["ctrl_params"] = np.repeat(G, R, axis=0)
        return Runs(**out)

    @staticmethod
    def concat(parts: Sequence["Runs"]) -> "Runs":
        """The runs of `parts`, one after the other.

        Parameters
        ----------
        parts : sequence of Runs

        Returns
        -------
        Runs
        """
        return Runs(**{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Runs)})


RUN_WIDTH = {"q0": 4}
RUN_DTYPE = {"substeps": np.intc, "seed": np.int64, "sensed": bool}


def run_noise(runs: Runs, i: int) -> np.ndarray | None:
    """The measurement noise of run i: (n_steps + 1, n_y), one row a sample, or None when it has none
    (a run that is not sensed has none).

    Parameters
    ----------
    runs : Runs
    i : int
        The run's row.

    Returns
    -------
    numpy.ndarray or None
    """
    std = runs.noise_std[i]
    if not runs.sensed[i] or not np.any(std > 0):
        return None
    return sensor_noise(int(runs.seed[i]), int(np.rint(runs.duration[i] / runs.period[i])), std)


@dataclass
class EngineResult:
    """The metrics of every run (row i is run i); see the module docstring for the definitions.

    Parameters
    ----------
    outcome : numpy.ndarray
        (R,) int: the index in `OUTCOMES` (0 ok, 1 diverged, 2 left_domain, 3 controller_fault).
    status : numpy.ndarray
        (R,) int: the controller status bits of the last sample (the faulting bits of a
        controller fault; -1 for a diverged run).
    left : numpy.ndarray
        (R,) int: the index in q of the coordinate that left the domain, else -1.
    end_time : numpy.ndarray
    n_samples : numpy.ndarray
        (R,) int: samples recorded (as ``len(simulate(...).t)``).
    settling_time : numpy.ndarray
        (R, 4) per coordinate, NaN where not settled.
    itae, iae : numpy.ndarray
        (R, 2) of p1 - r and of p2.
    u_tv, u_peak, u_rms : numpy.ndarray
    b_abs_min, b_margin : numpy.ndarray
    sat_time : numpy.ndarray
    peak_error : numpy.ndarray
        (R, 4) max |error| per coordinate.
    q_final : numpy.ndarray
        (R, 4) the last sample's state (NaN where not finite).
    e1_final : numpy.ndarray
    backend : str
    wall_s : float
    """

    outcome: np.ndarray
    status: np.ndarray
    left: np.ndarray
    end_time: np.ndarray
    n_samples: np.ndarray
    settling_time: np.ndarray
    itae: np.ndarray
    iae: np.ndarray
    u_tv: np.ndarray
    u_peak: np.ndarray
    u_rms: np.ndarray
    b_abs_min: np.ndarray
    b_margin: np.ndarray
    sat_time: np.ndarray
    peak_error: np.ndarray
    q_final: np.ndarray
    e1_final: np.ndarray
    backend: str = ""
    wall_s: float = 0.0

    @property
    def ok(self) -> np.ndarray:
        """(R,) bool: the run completed (no divergence, domain kept, no fault)."""
        return self.outcome == 0

    @property
    def settled(self) -> np.ndarray:
        """(R,) bool: completed, every coordinate inside its band over the dwell at the end."""
        return self.settled_in((0, 1, 2, 3))

    def settled_in(self, columns: Sequence[int]) -> np.ndarray:
        """(R,) bool: completed, and the coordinates `columns` of q inside their bands over the dwell at the end.

        Parameters
        ----------
        columns : sequence of int
            Indices in q = (p1, p1', p2, p2').

        Returns
        -------
        numpy.ndarray
        """
        held = held_to_the_end(self.settling_time[:, list(columns)], self.end_time[:, None])
        return self.ok & np.all(held, axis=1)

    @property
    def outcome_names(self) -> np.ndarray:
        """(R,) str: ok, diverged, left_domain or controller_fault."""
        return np.asarray(OUTCOMES, dtype=object)[self.outcome]

    @property
    def steps(self) -> int:
        """Closed-loop steps run in all (a sample followed by a plant period counts one)."""
        return int(np.sum(self.n_samples - 1))

    def take(self, index: Any) -> "EngineResult":
        """The results of the runs at `index` (an index array, a mask or a slice).

        Parameters
        ----------
        index : array_like or slice

        Returns
        -------
        EngineResult
        """
        return EngineResult(**{f.name: getattr(self, f.name)[index] for f in fields(self) if f.name in _ARRAY_FIELDS},
                            backend=self.backend, wall_s=self.wall_s)

    @staticmethod
    def concat(parts: Sequence["EngineResult"]) -> "EngineResult":
        """The results of `parts`, one after the other (e.g. of shards of one batch).

        Parameters
        ----------
        parts : sequence of EngineResult

        Returns
        -------
        EngineResult
            Its wall_s is the sum of the parts'.
        """
        arrays = {name: np.concatenate([getattr(p, name) for p in parts]) for name in _ARRAY_FIELDS}
        return EngineResult(**arrays, backend=parts[0].backend if parts else "",
                            wall_s=float(sum(p.wall_s for p in parts)))

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every array of the result by field name, and `backend`: what `from_arrays` reads back.

        Returns
        -------
        dict of str to numpy.ndarray
        """
        return {**{name: np.asarray(getattr(self, name)) for name in _ARRAY_FIELDS},
                "backend": np.asarray(self.backend)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> "EngineResult":
        """The result `to_arrays` gave (wall_s 0: nothing ran); a KeyError or ValueError if one is missing or
        its rows differ.

        Parameters
        ----------
        arrays : mapping of str to numpy.ndarray

        Returns
        -------
        EngineResult
        """
        got: dict[str, Any] = {name: np.asarray(arrays[name]) for name in _ARRAY_FIELDS}
        if len({a.shape[0] if a.ndim else -1 for a in got.values()}) != 1:
            raise ValueError("the result's arrays have different numbers of rows")
        return EngineResult(**got, backend=str(arrays["backend"]))

    def describe(self, i: int) -> str:
        """One line on run i: its outcome, end time and, for a fault, the status bits.

        Parameters
        ----------
        i : int

        Returns
        -------
        str
        """
        name = OUTCOMES[int(self.outcome[i])]
        text = f"{name} at t = {self.end_time[i]:.4f} s"
        if name == RUN_FAULT:
            text += f" (status {int(self.status[i])}: {interface.describe_status(int(self.status[i]))})"
        return text


_ARRAY_FIELDS = tuple(f for f in EngineResult.__dataclass_fields__ if f not in ("backend", "wall_s"))


def empty_result(R: int) -> dict[str, np.ndarray]:
    """The result arrays of R runs before any has run (NaN, -1 and 0 where nothing is known yet).

    Parameters
    ----------
    R : int

    Returns
    -------
    dict of str to numpy.ndarray
    """
    nan = np.nan
    return {
        "outcome": np.zeros(R, np.intc), "status": np.zeros(R, np.intc), "left": np.full(R, -1, np.intc),
        "end_time": np.full(R, nan), "n_samples": np.zeros(R, np.intc), "settling_time": np.full((R, 4), nan),
        "itae": np.full((R, 2), nan), "iae": np.full((R, 2), nan), "u_tv": np.full(R, nan),
        "u_peak": np.full(R, nan), "u_rms": np.full(R, nan), "b_abs_min": np.full(R, nan),
        "sat_time": np.full(R, nan), "peak_error": np.full((R, 4), nan), "q_final": np.full((R, 4), nan),
        "e1_final": np.full(R, nan),
    }
