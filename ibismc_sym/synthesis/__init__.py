"""The synthesis: regular form, assumptions, design and certificate, all symbolic (sympy).

    from ibismc_sym.synthesis import synthesize
    synthesis = synthesize(model)

Also here, because code generation reads them from below: the model's equations as a plant
(`dynamics`), the LQR of its linearization (`lqr`) and the baselines' laws (`baseline_laws`).
"""

from ibismc_sym.synthesis.stages import Synthesis, synthesize, synthesize_file

__all__ = ["Synthesis", "synthesize", "synthesize_file"]
