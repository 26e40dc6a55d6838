"""ibismc-sym: integral backstepping integral sliding mode control, derived with sympy.

The pipeline, stage by stage::

    from ibismc_sym import load_model, synthesize, write_code, make_controller, simulate

    model = load_model("examples/cart_pendulum.yaml")
    synthesis = synthesize(model)                 # regular form, assumptions, design, certificate
    write_code(synthesis, folder)                 # C99, Python, CasADi, the interface contract
    controller = make_controller(synthesis, "c")  # the generated code, loaded
    result = simulate(synthesis, controller)      # the sampled closed loop

A model may also be YAML text or a dict (``load_model({"name": ..., ...})``); arrays are states x
time, python-control's layout (``result.states`` is (4, N)); ``linearize(synthesis)`` gives A, B
(``.statespace()`` with python-control), and ``plant_system``, ``controller_system`` and
``closed_loop_system`` are python-control NonlinearIOSystems (the extra ``ibismc-sym[control]``).

or all of it, written atomically to OUTDIR/<name>/ as the command line does::

    from ibismc_sym import run_pipeline
    run_pipeline("examples/cart_pendulum.yaml", "generated")

and from a rig's logs back to the model file (docs/identify.md)::

    from ibismc_sym import identify, write_identification

    result = identify("qube_furuta.yaml", ["run1.csv", "run2.csv"], free=["Dr", "Dp", "km"])
    result.parameters                             # values, 95 % intervals, what the runs cannot separate
    write_identification(result, folder)          # identified.yaml, identify.md, identify.json, plots
"""

import os

from ibismc_sym.core import moved
from ibismc_sym.core.version import __version__

# sympy keeps 1000 results per cached function by default; a synthesis recomputes what a larger cache
# keeps (the Furuta pendulum's basic command spends 7 % less CPU with 20000, for 7 MB more; the
# results are the same, a cache only spares recomputing them).  sympy reads the size once, when it is
# first imported, which no module above does; a size the user set wins.
os.environ.setdefault("SYMPY_CACHE_SIZE", "20000")
moved.install()  # the modules that moved in 0.2 still import, with a DeprecationWarning (docs/CHANGELOG.md)

__all__ = ["__version__", "load_model", "synthesize", "write_code", "make_controller", "simulate",
           "run_pipeline", "identify", "write_identification",
           "linearize", "plant_system", "controller_system", "closed_loop_system"]

_CONTROL_SYSTEMS = ("linearize", "plant_system", "controller_system", "closed_loop_system")


def __getattr__(name: str):
    # The package's face imports its entry points on first use: `import ibismc_sym` stays cheap
    # (sympy, scipy and casadi load only when one of them is asked for).
    if name == "load_model":
        from ibismc_sym.model.loading import load_model
        return load_model
    if name == "synthesize":
        from ibismc_sym.synthesis.stages import synthesize
        return synthesize
    if name == "write_code":
        from ibismc_sym.codegen import write_code
        return write_code
    if name == "make_controller":
        from ibismc_sym.controllers import make_controller
        return make_controller
    if name == "simulate":
        from ibismc_sym.simulation.closed_loop import simulate
        return simulate
    if name == "run_pipeline":
        from ibismc_sym.pipeline import run_pipeline
        return run_pipeline
    if name == "identify":
        from ibismc_sym.analysis.identification import identify
        return identify
    if name == "write_identification":
        from ibismc_sym.reports.identify_report import write_identification
        return write_identification
    if name in _CONTROL_SYSTEMS:
        import ibismc_sym.analysis.control_systems as control_systems
        return getattr(control_systems, name)
    raise AttributeError(f"module 'ibismc_sym' has no attribute {name!r}")
