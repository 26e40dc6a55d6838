"""What the tool writes for people: synthesis.json and derivation.md, the simulation's
metrics.json and report.md with plots, tune.md, robustness.md and firmware.md.

A report takes results (of ibismc_sym.analysis, of a target) and renders them, every file through
ibismc_sym.core.outputs; nothing here runs a controller, a batch, a cluster or a build
(tests/test_rooms.py)."""

__all__: list[str] = []
