"""The NMPC baseline through the batch engine: the same plant, sensor, domain, metrics and settling rule.

    engine = NmpcEngine(synthesis, NmpcOptions(variant="nmpc"))
    runs = engine.runs(q0=starts)                  # the period defaults to the NMPC's own
    res = engine.run(runs, settle_band=bands)      # an NmpcResult: the EngineResult and res.solves

The engine is the batch engine's numpy path (ibismc_sym.simulation.batch_numpy) with the NMPC
(ibismc_sym.controllers.nmpc) as its controller: the plant's RK4, the sensor chain and the
estimator, the input limit, the domain, the accumulated metrics and the settling rule are the
ones every controller runs through.  The controller parameter vector is the LQR baseline's
(the model parameters, k1..k4, u_limit): the NMPC reads the model parameters (its nominal
model) and u_limit from it, so `own` gives the same scenarios as for any other controller.
Every solve is recorded per run (`SolveStats`): the failed ones (FALLBACK in the status, the
shifted previous plan applied), the late ones (longer than the period) and the wall times.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from ibismc_sym.controllers.nmpc import NmpcArrayLaw
from ibismc_sym.controllers.nmpc_problem import NmpcOptions, NmpcProblem
from ibismc_sym.simulation.batch import BatchEngine, EngineResult, Runs

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["SolveStats", "NmpcResult", "NmpcEngine"]


@dataclass
class SolveStats:
    """The solves of every run (row i is run i).

    Parameters
    ----------
    n_solves, n_failed, n_late : numpy.ndarray
        (R,) int: solves, failed solves, solves longer than the run's period.
    median_s, max_s : numpy.ndarray
        (R,) the median and the longest solve's wall time, s.
    iterations : numpy.ndarray
        (R,) int: solver iterations in all.
    times : numpy.ndarray
        Every solve's wall time, s, run after run.
    messages : dict of str to int
        The solvers' return statuses, counted.
    """

    n_solves: np.ndarray
    n_failed: np.ndarray
    n_late: np.ndarray
    median_s: np.ndarray
    max_s: np.ndarray
    iterations: np.ndarray
    times: np.ndarray
    messages: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The totals: solves, failed, late, median / 99th percentile / worst wall time.

        Returns
        -------
        dict
        """
        t = self.times

        def pick(f) -> float:
            return float(f(t)) if t.size else float("nan")
        return {"solves": int(self.n_solves.sum()), "failed": int(self.n_failed.sum()),
                "late": int(self.n_late.sum()), "runs_with_failures": int(np.sum(self.n_failed > 0)),
                "median_s": pick(np.median), "p99_s": pick(lambda v: np.percentile(v, 99)), "max_s": pick(np.max),
                "iterations_per_solve": float(self.iterations.sum() / max(1, int(self.n_solves.sum()))),
                "messages": dict(sorted(self.messages.items()))}

    @staticmethod
    def concat(parts: list["SolveStats"]) -> "SolveStats":
        """The stats of `parts`, one after the other.

        Parameters
        ----------
        parts : list of SolveStats

        Returns
        -------
        SolveStats
        """
        msgs: dict[str, int] = {}
        for p in parts:
            for k, v in p.messages.items():
                msgs[k] = msgs.get(k, 0) + v
        cat = {name: np.concatenate([getattr(p, name) for p in parts])
               for name in ("n_solves", "n_failed", "n_late", "median_s", "max_s", "iterations", "times")}
        return SolveStats(**cat, messages=msgs)


class NmpcResult(EngineResult):
    """An `EngineResult` with the record of the NMPC's solves.

    Parameters
    ----------
    result : EngineResult
        The engine's metrics.
    solves : SolveStats
        Row i is run i.
    options : str
        `NmpcOptions.describe`.
    """

    def __init__(self, result: EngineResult, solves: SolveStats, options: str):
        super().__init__(**{f.name: getattr(result, f.name) for f in fields(result)})
        self.solves, self.options = solves, options

    def to_arrays(self) -> dict[str, np.ndarray]:
        """`EngineResult.to_arrays`, the solves' record and the options.

        Returns
        -------
        dict of str to numpy.ndarray
        """
        s = self.solves
        return {**super().to_arrays(), **{f"solves.{n}": np.asarray(getattr(s, n)) for n in _SOLVE_ARRAYS},
                "solves.messages": np.asarray(json.dumps(s.messages, sort_keys=True)),
                "options": np.asarray(self.options)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> "NmpcResult":
        """The result `to_arrays` gave.

        Parameters
        ----------
        arrays : mapping of str to numpy.ndarray

        Returns
        -------
        NmpcResult
        """
        messages = json.loads(str(arrays["solves.messages"]))
        if not isinstance(messages, dict):
            raise ValueError("the solves' messages are not a table")
        solves = SolveStats(**{n: np.asarray(arrays[f"solves.{n}"]) for n in _SOLVE_ARRAYS},
                            messages={str(k): int(v) for k, v in messages.items()})
        return NmpcResult(EngineResult.from_arrays(arrays), solves, str(arrays["options"]))

    @staticmethod
    def concat(parts: Sequence[EngineResult]) -> "NmpcResult":
        """The results of `parts` (NmpcResults), one after the other, their solves' records too.

        Parameters
        ----------
        parts : sequence of NmpcResult

        Returns
        -------
        NmpcResult
        """
        nmpc = [p for p in parts if isinstance(p, NmpcResult)]
        assert len(nmpc) == len(parts) and nmpc, "NmpcResult.concat joins NMPC results"
        return NmpcResult(EngineResult.concat(parts), SolveStats.concat([p.solves for p in nmpc]), nmpc[0].options)


_SOLVE_ARRAYS = ("n_solves", "n_failed", "n_late", "median_s", "max_s", "iterations", "times")


class NmpcEngine(BatchEngine):
    """The batch engine with the NMPC as its controller (see the module docstring).

    Parameters
    ----------
    synthesis : Synthesis
    options : NmpcOptions, optional
    sensing : Sensing, optional
        As for `BatchEngine`.
    problem : NmpcProblem, optional
        A problem already built for this synthesis and options (its solvers are reused).
    """

    def __init__(self, synthesis: Synthesis, options: NmpcOptions | None = None, *, sensing=None,
                 problem: NmpcProblem | None = None):
        super().__init__(synthesis, "numpy", controller="lqr", sensing=sensing)
        self.problem = problem or NmpcProblem(synthesis, options)
        self.options = self.problem.options
        self.controller = self.options.variant
        self._law = NmpcArrayLaw(self.problem, self.param_names)  # type: ignore[assignment]

    result_type = NmpcResult

    def identity(self) -> str:
        """`BatchEngine.identity` and the NMPC's options (its horizon, rate, solver, weights).

        Returns
        -------
        str
        """
        return f"{super().identity()}:{self.options!r}"

    def runs(self, n: int | None = None, **values: Any) -> Runs:
        """`BatchEngine.runs` with the NMPC's own period where none is given.

        Parameters
        ----------
        n : int, optional
        **values
            Fields of `Runs`.

        Returns
        -------
        Runs
        """
        values.setdefault("period", self.options.period)
        return super().runs(n, **values)

    def _run_group(self, runs, idx, plant, h, n, sub, band, after, out) -> None:
        """The group's runs get their result rows as their ids (the solvers' record is kept by row)."""
        self._law.begin(idx)  # type: ignore[union-attr]  # the NMPC's law, set in __init__
        super()._run_group(runs, idx, plant, h, n, sub, band, after, out)

    def run(self, runs: Runs, **kwargs: Any) -> NmpcResult:
        """`BatchEngine.run`, and the record of every run's solves.

        Parameters
        ----------
        runs : Runs
        **kwargs
            As for `BatchEngine.run`.

        Returns
        -------
        NmpcResult
        """
        law: NmpcArrayLaw = self._law  # type: ignore[assignment]
        law.runs.clear()
        res = super().run(runs, **kwargs)
        R = len(runs)
        z = np.zeros(R, dtype=int)
        n_solves, n_failed, n_late, iters = z.copy(), z.copy(), z.copy(), z.copy()
        med, worst = np.full(R, np.nan), np.full(R, np.nan)
        times: list = []
        msgs: dict = {}
        for i in range(R):
            rs = law.runs.get(i)
            if rs is None or not rs.times:
                continue
            t = np.asarray(rs.times)
            n_solves[i], n_failed[i], iters[i] = t.size, rs.failed, rs.iterations
            n_late[i] = int(np.sum(t > runs.period[i]))
            med[i], worst[i] = float(np.median(t)), float(t.max())
            times.append(t)
            for k, v in rs.messages.items():
                msgs[k] = msgs.get(k, 0) + v
        law.runs.clear()
        stats = SolveStats(n_solves, n_failed, n_late, med, worst, iters,
                           np.concatenate(times) if times else np.zeros(0), msgs)
        return NmpcResult(res, stats, self.options.describe())
