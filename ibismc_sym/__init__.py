"""ibismc-sym: integral backstepping integral sliding mode control, derived with sympy.

The pipeline, stage by stage::

    from ibismc_sym import load_model, synthesize, write_code, make_controller, simulate

    model = load_model("examples/cart_pendulum.yaml")
    synthesis = synthesize(model)                 # regular form, assumptions, design, certificate
    write_code(synthesis, folder)                 # C99, Python, CasADi, the interface contract
    controller = make_controller(synthesis, "c")  # the generated code, loaded
    result = simulate(synthesis, controller)      # the sampled closed loop

or all of it, written atomically to OUTDIR/<name>/ as the command line does::

    from ibismc_sym import run_pipeline
    run_pipeline("examples/cart_pendulum.yaml", "generated")
"""

from ibismc_sym.core import moved
from ibismc_sym.core.version import __version__

moved.install()  # the modules that moved in 0.2 still import, with a DeprecationWarning (docs/CHANGELOG.md)

__all__ = ["__version__", "load_model", "synthesize", "write_code", "make_controller", "simulate",
           "run_pipeline"]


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
    raise AttributeError(f"module 'ibismc_sym' has no attribute {name!r}")
