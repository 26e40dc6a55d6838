"""The simulation: the plant, the controllers' generated code loaded, the sampled closed loop,
the batch engine for many runs of any controller, its metrics, and runs on a dask cluster."""

__all__: list[str] = []
