"""The analyses of a synthesized controller: its closed loop's linearization and equilibria, the
closed-loop runs beside the baselines, robustness and its tests, the robust gain search.

They compute and return results; ibismc_sym.reports renders them."""

__all__: list[str] = []
