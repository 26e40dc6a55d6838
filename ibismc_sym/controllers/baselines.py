"""A baseline controller from its generated code: what every baseline kind (LQR, twisting SOSMC) shares.

    KIND = baseline_kind("lqr", law=lqr_law, rank=20, title="LQR", label="LQR", style={...})
    ctrl = make_controller(synthesis, "c", kind="lqr")     # ibismc_sym.controllers
    ctrl.reset(q, ref); u = ctrl.step(q, ref, dt)          # u, U, sigma, e, x, b, status

A baseline's law (ibismc_sym.synthesis.baseline_laws) is emitted by ibismc_sym.codegen.baselines
with the contract of every controller the simulators run, so the batch engine, `simulate` and
the reports run one law per baseline: "c" is the generated C through ctypes, "python" the
generated numpy module.  `baseline_kind` declares a kind from its law.
"""

from __future__ import annotations

import ctypes
import os
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

from ibismc_sym.codegen.baselines import BaselineCode, render_baseline
from ibismc_sym.codegen.pyloader import module_from_source
from ibismc_sym.controllers.base import BackendError
from ibismc_sym.controllers.kind import ControllerKind, GeneratedCode
from ibismc_sym.core import interface
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.cbuild import CompileError, build_shared, compiler_available
from ibismc_sym.synthesis.baseline_laws import BaselineLaw

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["Law", "baseline_code", "baseline_kind", "make_generated_baseline", "CBaseline", "PythonBaseline",
           "baseline_library"]

Law = Callable[["Synthesis"], BaselineLaw]  # a baseline's law with its default gains


@per_synthesis
def _codes(synthesis: Synthesis) -> dict[str, BaselineCode]:
    return {}


def baseline_code(synthesis: Synthesis, kind: str, law: Law) -> BaselineCode:
    """The generated code of a baseline with its default gains, rendered once per synthesis.

    Parameters
    ----------
    synthesis : Synthesis
    kind : str
        The baseline's kind (the cache's key).
    law : callable
        synthesis -> its `BaselineLaw`.

    Returns
    -------
    BaselineCode
    """
    codes = _codes(synthesis)
    if kind not in codes:
        codes[kind] = render_baseline(law(synthesis), synthesis.model.name)
    return codes[kind]


def _param_vector(code: BaselineCode, params: Mapping[str, float] | None) -> list[float]:
    values = dict(zip(code.param_names, code.defaults))
    values.update({k: float(v) for k, v in (params or {}).items() if k in values})
    return [values[n] for n in code.param_names]


def baseline_library(code: BaselineCode) -> str:
    """The cached shared library of a baseline's C.

    Parameters
    ----------
    code : BaselineCode

    Returns
    -------
    str
        Its path.
    """
    files = {f"{code.prefix}.c": code.files[f"{code.prefix}.c"], f"{code.prefix}.h": code.files[f"{code.prefix}.h"]}
    return str(build_shared(files, [f"{code.prefix}.c"], f"lib{code.prefix}"))


def _structs(code: BaselineCode) -> tuple[type, type, type]:
    def struct(members):
        return type("Struct", (ctypes.Structure,), {"_fields_": members})
    D = ctypes.c_double
    params = struct([(n, D) for n in code.param_names])
    state = struct([(n, D) for n in code.state_names] or [("unused", ctypes.c_int)])
    output = struct([(f.name, D * f.length if f.length > 1 else D) for f in interface.OUTPUT_FIELDS]
                    + [("status", ctypes.c_int)])
    return params, state, output


class CBaseline:
    """A baseline's generated C, stepped through ctypes (the interface of `simulate`'s controllers).

    Parameters
    ----------
    code : BaselineCode
    params : mapping, optional
        Flat parameter values replacing the defaults (model parameters, gains, u_limit).
    """

    def __init__(self, code: BaselineCode, params: Mapping[str, float] | None = None):
        self.name = code.title
        lib = ctypes.CDLL(baseline_library(code))
        Params, State, Output = _structs(code)
        self._params = Params(*_param_vector(code, params))
        self._state, self._out = State(), Output()
        vec = ctypes.POINTER(ctypes.c_double)
        self._init, self._step = lib[f"{code.prefix}_init"], lib[f"{code.prefix}_step"]
        self._init.argtypes = [ctypes.POINTER(State), ctypes.POINTER(Params), vec, vec]
        self._step.argtypes = [ctypes.POINTER(State), ctypes.POINTER(Params), vec, vec, ctypes.c_double,
                               ctypes.POINTER(Output)]
        self._init.restype = self._step.restype = ctypes.c_int
        self._lib = lib
        self._q, self._r = (ctypes.c_double * 4)(), (ctypes.c_double * 5)()
        self.params = dict(zip(code.param_names, _param_vector(code, params)))

    def _args(self, q: Sequence[float], ref: Sequence[float] | None):
        self._q[:] = [float(v) for v in q]
        if ref is None:
            return self._q, None
        self._r[:] = [float(v) for v in ref]
        return self._q, self._r

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """The state at the start of a run; returns the status."""
        qa, ra = self._args(q, ref)
        self.status = int(self._init(ctypes.byref(self._state), ctypes.byref(self._params), qa, ra))
        return self.status

    def step(self, q: Sequence[float], ref: Sequence[float] | None = None, dt: float = 0.0) -> float:
        """The output from the state on entry, then the state advanced by dt; returns u."""
        qa, ra = self._args(q, ref)
        self._step(ctypes.byref(self._state), ctypes.byref(self._params), qa, ra, float(dt), ctypes.byref(self._out))
        return self._out.u

    u = property(lambda self: self._out.u)
    U = property(lambda self: self._out.U)
    sigma = property(lambda self: self._out.sigma)
    b = property(lambda self: self._out.b)
    e = property(lambda self: list(self._out.e))
    x = property(lambda self: list(self._out.x))

    @property
    def status(self) -> int:
        return int(self._out.status)

    @status.setter
    def status(self, value: int) -> None:
        self._out.status = int(value)


class PythonBaseline:
    """A baseline's generated numpy module, one run at a time (0-d arrays: the arrays' own numbers).

    Parameters
    ----------
    code : BaselineCode
    params : mapping, optional
        Flat parameter values replacing the defaults.
    """

    def __init__(self, code: BaselineCode, params: Mapping[str, float] | None = None):
        self.name = code.title
        self.module = module_from_source(code.files[f"{code.prefix}.py"], f"ibismc_baseline_{code.prefix}")
        self._c = self.module.Controller({k: v for k, v in (params or {}).items() if k in code.param_names})
        self.params = self._c.params

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """See the generated module's Controller.reset."""
        return self._c.reset(q, ref)

    def step(self, q: Sequence[float], ref: Sequence[float] | None = None, dt: float = 0.0) -> float:
        """See the generated module's Controller.step."""
        return self._c.step(q, ref, dt)

    def __getattr__(self, item: str) -> Any:  # u, U, sigma, e, x, b, status
        return getattr(self.__dict__["_c"], item)


def make_generated_baseline(code: BaselineCode, backend: str = "auto",
                            params: Mapping[str, float] | None = None) -> CBaseline | PythonBaseline:
    """A baseline controller running its generated code.

    Parameters
    ----------
    code : BaselineCode
    backend : {"auto", "c", "python"}, optional
        The generated C (through ctypes) or numpy module; "auto": C where a compiler works.
    params : mapping, optional
        Flat parameter values replacing the defaults: model parameters, the baseline's gains
        (k1..k4; c1, c2, c3, r1, r2) and ``u_limit``; other names are ignored.

    Returns
    -------
    CBaseline or PythonBaseline

    Raises
    ------
    ValueError
        An unknown backend.
    BackendError
        The C backend was named and cannot be built.
    """
    if backend == "auto":
        backend = "c" if compiler_available() else "python"
    if backend == "python":
        return PythonBaseline(code, params)
    if backend != "c":
        raise ValueError(f"unknown baseline backend {backend!r}; choose auto, c or python")
    try:
        return CBaseline(code, params)
    except (CompileError, OSError) as err:
        raise BackendError(f"the C code of the {code.kind} baseline cannot be built: {err}") from err


def baseline_kind(name: str, law: Law, **declared: Any) -> ControllerKind:
    """The controller kind of a baseline whose law is `law`: built, and run by the batch engine,
    from its generated code.

    Parameters
    ----------
    name : str
        The kind's name (also its templates' name, templates/baselines/<name>.*.j2).
    law : callable
        synthesis -> its `BaselineLaw`.
    **declared : object
        The rest of `ControllerKind` (rank, title, label, style, details).

    Returns
    -------
    ControllerKind
    """
    def make(synthesis: Synthesis, backend: str = "python", workdir: str | os.PathLike | None = None,
             params: Mapping[str, float] | None = None, single: bool = False) -> CBaseline | PythonBaseline:
        if single:
            raise ValueError(f"the {name} baseline has no single-precision build")
        del workdir  # its code is compiled from memory (cached by content)
        return make_generated_baseline(baseline_code(synthesis, name, law), backend, params)

    def engine_code(synthesis: Synthesis) -> GeneratedCode:
        code = baseline_code(synthesis, name, law)
        p = code.prefix
        return GeneratedCode(p, tuple(interface.Field(n, 1, "") for n in code.param_names), tuple(code.defaults),
                             {f"{p}.c": code.files[f"{p}.c"].encode(), f"{p}.h": code.files[f"{p}.h"].encode()},
                             code.files[f"{p}.py"])

    return ControllerKind(name=name, make=make, engine_code=engine_code, **declared)
