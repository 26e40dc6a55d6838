"""What the tool writes for people: synthesis.json and derivation.md, the simulation's
metrics.json and report.md with plots, tune.md and robustness.md."""

__all__: list[str] = []
