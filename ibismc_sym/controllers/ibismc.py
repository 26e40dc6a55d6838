"""The IBISMC as its generated code, behind the `Controller` protocol, in every backend.

Every backend runs the step of the generated code (templates/): "c" the
compiled C through ctypes (ibismc_sym.codegen.cloader), "python" the generated
module's Controller, "casadi" the generated module's Controller with the CasADi
`law` Function as its raw law.  What a step does is defined there and only there;
this module only builds and loads it.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from ibismc_sym import codegen
from ibismc_sym.codegen.casadi_export import loads
from ibismc_sym.codegen.cloader import load_c_controller
from ibismc_sym.codegen.pyloader import module_from_source
from ibismc_sym.controllers.base import BackendError, Controller, resolve_backend
from ibismc_sym.controllers.kind import ControllerKind, GeneratedCode
from ibismc_sym.core import interface
from ibismc_sym.core.cbuild import CompileError

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["make_controller", "GeneratedPythonController", "generated_module", "KIND"]

def _known(params: Mapping[str, float] | None, names: Sequence[str]) -> dict[str, float] | None:
    if not params:
        return None
    return {k: float(v) for k, v in params.items() if k in names}


def generated_module(synthesis: Synthesis) -> ModuleType:
    """The generated Python module of a synthesis, made from its source text (no file is written).

    Parameters
    ----------
    synthesis : Synthesis

    Returns
    -------
    module
        With `step_arrays`, `reset_arrays`, `param_vector`, `PARAM_NAMES`, `Controller`, ...
    """
    name = synthesis.model.name
    text = codegen.render_all(synthesis, casadi=False)[f"{name}.py"].decode("utf-8")
    return module_from_source(text, f"ibismc_generated_{name}")


def make_controller(synthesis: Synthesis, backend: str = "python", workdir: str | os.PathLike | None = None,
                    params: Mapping[str, float] | None = None, single: bool = False) -> Controller:
    """A Controller running the generated code of the synthesis.

    Parameters
    ----------
    synthesis : Synthesis
        A certified synthesis.
    backend : {"python", "c", "casadi", "auto"}, optional
        Which generated code runs the step.
    workdir : path, optional
        Where the code is written first (OUTDIR/<name>); None keeps it in memory (the C
        library and extension are cached by content, ibismc_sym.core.cbuild).
    params : mapping, optional
        Parameter values by flat name (model parameters, gains, u_limit, ...); others are ignored.
    single : bool, optional
        The single-precision C build (backend "c" only).

    Returns
    -------
    Controller

    Raises
    ------
    BackendError
        When the requested backend cannot be built (no fallback).
    """
    backend = resolve_backend(backend)
    name = synthesis.model.name
    if workdir is not None:
        folder = Path(workdir)
        folder.mkdir(parents=True, exist_ok=True)
        codegen.write_code(synthesis, folder)  # rewrites only what changed: never runs stale code
    sources = codegen.render_all(synthesis, casadi=backend == "casadi")
    names = codegen.law_expressions(synthesis).flat_param_names
    if backend in ("python", "casadi"):
        casadi = sources[f"{name}.casadi"] if backend == "casadi" else None
        return GeneratedPythonController(sources[f"{name}.py"].decode("utf-8"), name, _known(params, names), casadi)
    try:
        ctrl = load_c_controller(sources, name=name, params=_known(params, names), single=single)
    except (CompileError, OSError) as err:
        raise BackendError(f"the C backend cannot be built: {err}") from err
    ctrl.sources = sources  # lets simulate() run the whole loop in C
    return ctrl


class GeneratedPythonController:
    """The generated <name>.py module's Controller; with CasADi Functions, its raw law is the
    CasADi `law` Function, under the module's own step.

    Parameters
    ----------
    source : str
        The generated module's text.
    name : str
        The model's name.
    params : mapping, optional
        Parameter values by flat name.
    casadi : bytes, optional
        The content of ``<name>.casadi``, whose `law` replaces the module's raw law.
    """

    def __init__(self, source: str, name: str, params: Mapping[str, float] | None = None,
                 casadi: bytes | None = None):
        self.module = module_from_source(source, f"ibismc_generated_{name}")
        raw_law = _casadi_raw_law(casadi, self.module) if casadi is not None else None
        self._c = self.module.Controller(params, raw_law=raw_law)

    def reset(self, q: Sequence[float], ref: Sequence[float] | None = None) -> int:
        """See the generated module's Controller.reset."""
        return self._c.reset(q, ref)

    def step(self, q: Sequence[float], ref: Sequence[float] | None = None, dt: float = 0.0) -> float:
        """See the generated module's Controller.step."""
        return self._c.step(q, ref, dt)

    def __getattr__(self, item: str) -> Any:  # u, U, sigma, e, x, status, chi, z, b, params
        return getattr(self.__dict__["_c"], item)


def _casadi_raw_law(data: bytes, module: ModuleType) -> Callable:
    """The generated module's raw law (the tuple module.OUTPUTS) evaluated by CasADi."""
    law = loads(data)["law"]
    eta4 = list(module.PARAM_NAMES).index("eta4")
    index = interface.law_index

    def raw_law(P, q, chi, z, ref):
        _, U, sigma, e, x, b, u_raw = law(np.asarray(q, dtype=float), np.asarray(chi, dtype=float), float(z),
                                          np.asarray(ref, dtype=float), np.asarray(P, dtype=float))
        values = {"U": float(U), "sigma": float(sigma), "b": float(b), "u": float(u_raw)}
        e = [float(v) for v in np.asarray(e).ravel()]
        x = [float(v) for v in np.asarray(x).ravel()]
        values.update({f"e{i + 1}": v for i, v in enumerate(e)})
        values.update({f"x{i + 1}": v for i, v in enumerate(x)})
        values.update({"chi1_dot": e[0], "chi2_dot": e[1], "chi3_dot": e[2], "z_dot": P[eta4] * e[3]})
        y = [0.0] * interface.N_LAW
        for name, v in values.items():
            y[index(name)] = v
        return tuple(y)
    return raw_law


def _engine_code(synthesis: Synthesis) -> GeneratedCode:
    le = codegen.law_expressions(synthesis)
    name = synthesis.model.name
    files = codegen.render_all(synthesis, casadi=False)
    return GeneratedCode(name, interface.param_fields(le.param_names), tuple(float(v) for v in le.flat_param_defaults),
                         {f"{name}.c": files[f"{name}.c"], f"{name}.h": files[f"{name}.h"]},
                         files[f"{name}.py"].decode("utf-8"))


KIND = ControllerKind(name="ibismc", rank=0, title="IBISMC", label="IBISMC (this tool)",
                      style={"color": "#1f4e9c", "lw": 1.8, "ls": "-"}, make=make_controller, engine_code=_engine_code,
                      baseline=False)
