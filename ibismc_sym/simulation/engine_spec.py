"""What the batch engine needs to run one controller on one model's plant, as data.

    spec = engine_spec(synthesis, "lqr")      # or "ibismc", "sosmc"
    engine = BatchEngine(spec)                # the same engine as BatchEngine(synthesis, controller="lqr")

An `EngineSpec` holds the controller's generated code (C and the numpy module), its flat
parameters, the plant's equations (sympy expressions) and compiled-kernel source, the
reference chain, the start, the period, the domain and the sensor model with its generated
estimator (ibismc_sym.simulation.sensing): everything a process needs to run the closed
loops, nothing it must derive.  Every controller of a model gets the same sensing, so a
comparison sees one sensor and one estimator (LQR with the Kalman filter is LQG).  It
pickles, so a dask worker receives it once and builds the engine from it, without the model
file, the synthesis or its certificate.
"""

from __future__ import annotations

import hashlib
import pickle
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Mapping

import sympy

from ibismc_sym import codegen, controllers
from ibismc_sym.codegen.c import render_c
from ibismc_sym.core import interface
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.simulation.plant import PlantEquations, plant_c_source, plant_equations
from ibismc_sym.simulation.sensing import Sensing, model_sensing
from ibismc_sym.synthesis.conditions import domain_checker, initial_state, reference_chain
from ibismc_sym.synthesis.dynamics import EXTRA_NAMES

if TYPE_CHECKING:
    from ibismc_sym.synthesis.stages import Synthesis

__all__ = ["CONTROLLERS", "EngineSpec", "engine_spec"]

# the kinds the batch engine runs: those with generated code (ibismc_sym.controllers)
CONTROLLERS = tuple(n for n, k in controllers.KINDS.items() if k.engine_code is not None)


@dataclass(frozen=True, eq=False)
class EngineSpec:
    """One controller on one plant, as the batch engine runs it (see the module docstring).

    Parameters
    ----------
    model : str
        The model's name.
    controller : str
        One of `CONTROLLERS`.
    prefix : str
        The controller's C prefix (`<prefix>_step`, `<prefix>_params`, ...).
    param_fields : tuple of interface.Field
        The members of `<prefix>_params`, in order; their flat names are `param_names`.
    param_defaults : tuple of float
        The flat parameter vector of the model file.
    state_names : tuple of str
        The names of q = (p1, p1', p2, p2').
    q0 : tuple of float
        The model's start.
    period, duration : float
        The model's controller period and run length, s.
    limits : tuple of (int, float, float)
        (index in q, low, high) of each coordinate the domain bounds.
    reference : tuple of sympy.Expr
        r0..r4 in t, the parameters' values substituted.
    plant : PlantEquations
        The accelerations with the extra accelerations as trailing parameters.
    plant_c : str
        The same plant as C (templates/plant.c.j2).
    controller_c : mapping of str to bytes
        ``<prefix>.c`` and ``<prefix>.h``.
    controller_py : str
        The controller's numpy module (`reset_arrays`, `step_arrays`).
    sensing : Sensing
        The sensor model and the generated estimator of the sensed runs.
    law_header : bytes
        The IBISMC's ``<model>.h``, which the estimator's C includes (for every controller).
    digest : str
        A hash of all of the above: equal specs build equal engines.
    """

    model: str
    controller: str
    prefix: str
    param_fields: tuple[interface.Field, ...]
    param_defaults: tuple[float, ...]
    state_names: tuple[str, ...]
    q0: tuple[float, ...]
    period: float
    duration: float
    limits: tuple[tuple[int, float, float], ...]
    reference: tuple[sympy.Expr, ...]
    plant: PlantEquations
    plant_c: str
    controller_c: Mapping[str, bytes]
    controller_py: str
    sensing: Sensing
    law_header: bytes
    digest: str = field(default="")

    @property
    def param_names(self) -> tuple[str, ...]:
        """The flat parameter vector's names, in struct order."""
        return tuple(n for f in self.param_fields for n in f.flat_names())

    @property
    def plant_param_names(self) -> tuple[str, ...]:
        """The model parameters of the plant, the order of `Runs.plant_params`."""
        return self.plant.param_names[:len(self.plant.param_names) - len(EXTRA_NAMES)]


def _with_digest(spec: EngineSpec) -> EngineSpec:
    text = pickle.dumps((spec.model, spec.controller, spec.prefix, spec.param_fields, spec.param_defaults,
                         spec.q0, spec.period, spec.duration, spec.limits, [str(r) for r in spec.reference],
                         [str(e) for e in spec.plant.exprs], spec.plant_c, sorted(spec.controller_c.items()),
                         spec.controller_py, sorted(spec.sensing.files.items()), spec.sensing.param_defaults,
                         repr(spec.sensing.sensors), spec.sensing.declared, spec.law_header))
    return replace(spec, digest=hashlib.sha256(text).hexdigest())


@per_synthesis
def _specs(synthesis: Synthesis) -> dict[tuple[str, bool, str], EngineSpec]:  # by controller, plant, sensing
    return {}


def engine_spec(synthesis: Synthesis, controller: str = "ibismc", with_disturbance: bool = True,
                sensing: Sensing | None = None) -> EngineSpec:
    """The `EngineSpec` of a controller of the synthesis, built once per synthesis.

    Parameters
    ----------
    synthesis : Synthesis
    controller : str, optional
        "ibismc" (the generated law), "lqr" or "sosmc" (the baselines).
    with_disturbance : bool, optional
        Include the model's `simulation.disturbance` in the plant.
    sensing : Sensing, optional
        The sensor model and estimator of the sensed runs (default the model's,
        `ibismc_sym.simulation.sensing.model_sensing`).

    Returns
    -------
    EngineSpec

    Raises
    ------
    ValueError
        An unknown controller.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; choose one of {', '.join(CONTROLLERS)}")
    specs = _specs(synthesis)
    sensing = model_sensing(synthesis) if sensing is None else sensing
    key = (controller, with_disturbance, repr((sensing.sensors, sensing.declared)))
    if key not in specs:
        engine_code = controllers.kind(controller).engine_code
        assert engine_code is not None  # CONTROLLERS holds the kinds with one
        code = engine_code(synthesis)
        prefix, fields, defaults, c_files, py = (code.prefix, code.param_fields, code.param_defaults,
                                                 dict(code.c_files), code.python)
        m = synthesis.model
        law_header = (c_files[f"{m.name}.h"] if controller == "ibismc"
                      else render_c(codegen.law_expressions(synthesis))[f"{m.name}.h"].encode("utf-8"))
        names = m.state_names
        _, limits = domain_checker(synthesis)
        specs[key] = _with_digest(EngineSpec(
            model=m.name, controller=controller, prefix=prefix, param_fields=fields, param_defaults=defaults,
            state_names=names, q0=tuple(initial_state(synthesis)), period=float(m.simulation.controller_period),
            duration=float(m.simulation.duration),
            limits=tuple((names.index(n), float(lo), float(hi)) for n, (lo, hi) in limits.items()),
            reference=reference_chain(synthesis), plant=plant_equations(synthesis, with_disturbance, extra=True),
            plant_c=plant_c_source(synthesis, with_disturbance, extra=True), controller_c=c_files,
            controller_py=py, sensing=sensing, law_header=law_header))
    return specs[key]
