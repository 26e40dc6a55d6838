"""The batch engine's C path: the controller's C, the batch loop and the plant kernel in one library.

The loop (templates/batch_loop.c.j2) takes one struct, batch_io, whose layout is declared
once here (`_IO_FIELDS`): the template renders it, and ctypes builds the same struct from
it, its inputs the engine's arrays, its outputs the result's.  `CLoop.run` runs chunks of
the runs on threads (ctypes releases the GIL during the call), each chunk with the noise of
its sensed runs drawn from their seeds (ibismc_sym.simulation.batch_runs.run_noise), the
numbers the numpy path (ibismc_sym.simulation.batch_numpy) draws too.
"""

from __future__ import annotations

import ctypes
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ibismc_sym.core import interface
from ibismc_sym.core.cbuild import BASE_FLAGS, build_shared
from ibismc_sym.core.templating import render
from ibismc_sym.simulation.batch_runs import Runs, run_noise
from ibismc_sym.simulation.closed_loop import DIVERGENCE_BOUND, FAULT_MASK
from ibismc_sym.simulation.engine_spec import EngineSpec

__all__ = ["CLoop"]

_SATURATED = int(interface.Status.SATURATED)


@dataclass(frozen=True)
class _IoField:
    name: str
    ctype: str
    doc: str


# The one layout of the C loop's batch_io, rendered into templates/batch_loop.c.j2 and built in ctypes.
_IO_FIELDS: tuple[_IoField, ...] = (
    _IoField("n_param", "int", "length of a controller parameter vector"),
    _IoField("n_plant", "int", "length of a plant parameter vector (model parameters, then the extras)"),
    _IoField("ctrl_params", "const double *", "runs x n_param"),
    _IoField("plant_params", "const double *", "runs x n_plant"),
    _IoField("q0", "const double *", "runs x 4"),
    _IoField("period", "const double *", "runs"),
    _IoField("n_steps", "const int *", "runs"),
    _IoField("substeps", "const int *", "runs"),
    _IoField("ref", "const double *", "reference tables, 5 values a row"),
    _IoField("ref_offset", "const long long *", "runs: where a run's table starts in ref"),
    _IoField("ref_stride", "const int *", "runs: 5 (a row per sample) or 0 (constant)"),
    _IoField("sensed", "const int *", "runs: 1 = the controller reads the estimator's estimate"),
    _IoField("n_est", "int", "length of an estimator parameter vector"),
    _IoField("est_params", "const double *", "runs x n_est"),
    _IoField("rms_after", "const double *", "runs: RMS of u over the samples at t >= this"),
    _IoField("band", "const double *", "4: absolute settling band per coordinate"),
    _IoField("has_lim", "const int *", "4: the domain limits this coordinate"),
    _IoField("lo", "const double *", "4"),
    _IoField("hi", "const double *", "4"),
    _IoField("bound", "double", "|q| at or beyond this counts as diverged"),
    _IoField("fault_mask", "int", "status bits that end a run"),
    _IoField("saturated_bit", "int", "the SATURATED status bit"),
    _IoField("outcome", "int *", "runs: 0 ok, 1 diverged, 2 left the domain, 3 controller fault"),
    _IoField("status", "int *", "runs: last status (-1 diverged)"),
    _IoField("left", "int *", "runs: index of q that left the domain, else -1"),
    _IoField("end_time", "double *", "runs"),
    _IoField("n_samples", "int *", "runs"),
    _IoField("settling", "double *", "runs x 4"),
    _IoField("itae", "double *", "runs x 2"),
    _IoField("iae", "double *", "runs x 2"),
    _IoField("u_tv", "double *", "runs"),
    _IoField("u_peak", "double *", "runs"),
    _IoField("u_rms", "double *", "runs"),
    _IoField("b_abs_min", "double *", "runs"),
    _IoField("sat_time", "double *", "runs"),
    _IoField("peak_error", "double *", "runs x 4"),
    _IoField("q_final", "double *", "runs x 4"),
    _IoField("e1_final", "double *", "runs"),
)
_CTYPES = {"int": ctypes.c_int, "double": ctypes.c_double}
_ARRAY_DTYPE = {"double": np.float64, "int": np.intc, "long long": np.longlong}
# batch_io member -> result field, where the names differ
_RESULT_OF = {"settling": "settling_time"}


def _ctype(decl: str):
    base = decl.replace("const", "").replace("*", "").strip()
    if "*" in decl:
        return ctypes.POINTER(ctypes.c_longlong if base == "long long" else _CTYPES[base])
    return _CTYPES[base]


class _BatchIo(ctypes.Structure):
    _fields_ = [(f.name, _ctype(f.ctype)) for f in _IO_FIELDS]


class CLoop:
    """The controller's C, the batch loop and the plant kernel in one library.

    Parameters
    ----------
    spec : EngineSpec
        The controller, the plant and the sensing to build the loop of.

    Raises
    ------
    CompileError
        The library does not build.
    OSError
        It does not load.
    """

    def __init__(self, spec: EngineSpec):
        p, est = spec.prefix, spec.model
        sensing = spec.sensing
        loop = render("batch_loop.c.j2", name=p, io_fields=_IO_FIELDS,
                      assign=interface.param_assignments(spec.param_fields),
                      est=est, EST=est.upper(), est_assign=interface.param_assignments(sensing.param_fields),
                      n_y=sensing.n_y, measured=list(sensing.measured), delay=sensing.design.delay,
                      resolution=[repr(float(r)) for r in sensing.design.resolution])
        files: dict[str, bytes | str]
        files = {f"{est}.h": spec.law_header, **spec.controller_c, "batch.c": loop, "plant.c": spec.plant_c,
                 **{n: t for n, t in sensing.files.items() if not n.endswith(".py")}}
        # the estimator without <model>_step_measured: a baseline's engine has no IBISMC step to call
        flags = (*BASE_FLAGS, f"-D{est.upper()}_ESTIMATOR_ONLY")
        lib = build_shared(files, [f"{p}.c", f"{est}_estimator.c", "batch.c", "plant.c"], f"batch_{p}", flags)
        self._dll = ctypes.CDLL(str(lib))
        self.fn = self._dll.batch_run
        self.fn.restype = ctypes.c_int
        self.fn.argtypes = [ctypes.POINTER(_BatchIo), ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_double),
                            ctypes.POINTER(ctypes.c_longlong)]

    def run(self, runs: Runs, inputs: Mapping[str, np.ndarray], out: Mapping[str, np.ndarray],
            jobs: Sequence[tuple[int, int]], threads: int, done: Callable[[int], object]) -> None:
        """Run the runs' chunks `jobs` on `threads` threads, writing their metrics into `out`.

        Parameters
        ----------
        runs : Runs
            The runs (their noise is drawn from them, a chunk at a time).
        inputs : mapping of str to numpy.ndarray
            The loop's input arrays, by batch_io member (C-contiguous, of the member's type),
            kept alive by the caller for the call.
        out : mapping of str to numpy.ndarray
            The result's arrays (`ibismc_sym.simulation.batch_runs.empty_result`), written in place.
        jobs : sequence of (int, int)
            The chunks, as [first, end) rows.
        threads : int
            The threads that run them.
        done : callable
            Called with the number of runs of each chunk that finishes (a progress bar's update).
        """
        io = _BatchIo()
        io.n_param, io.n_plant = inputs["ctrl_params"].shape[1], inputs["plant_params"].shape[1]
        io.n_est = inputs["est_params"].shape[1]
        io.bound, io.fault_mask, io.saturated_bit = DIVERGENCE_BOUND, FAULT_MASK, _SATURATED
        for f in _IO_FIELDS:
            if "*" not in f.ctype:
                continue
            if "const" in f.ctype:
                setattr(io, f.name, _ptr(inputs[f.name], f.ctype))
            else:
                setattr(io, f.name, _ptr(out[_RESULT_OF.get(f.name, f.name)], f.ctype))
        noisy = np.any(runs.noise_std > 0, axis=1) & runs.sensed

        def chunk(bounds: tuple[int, int]) -> int:
            a, b = bounds
            noise, offsets = None, None
            if noisy[a:b].any():
                parts, offsets, at = [], np.full(b - a, -1, np.longlong), 0
                for i in range(a, b):
                    nz = run_noise(runs, i)
                    if nz is not None:
                        offsets[i - a] = at
                        parts.append(nz.ravel())
                        at += nz.size
                noise = np.ascontiguousarray(np.concatenate(parts))
            self.fn(ctypes.byref(io), a, b - a,
                    None if noise is None else noise.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
                    None if offsets is None else offsets.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong)))
            return b - a

        with ThreadPoolExecutor(max_workers=threads) as pool:
            for n in pool.map(chunk, jobs):
                done(n)


def _ptr(a: np.ndarray, decl: str):
    base = decl.replace("const", "").replace("*", "").strip()
    want = _ARRAY_DTYPE[base]
    if a.dtype != want or not a.flags.c_contiguous:
        raise TypeError(f"internal: array for {decl} must be C-contiguous {np.dtype(want)}")
    return a.ctypes.data_as(_ctype(decl))
