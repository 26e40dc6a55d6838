"""The analyses of a synthesized controller: its closed loop's linearization and equilibria,
robustness, the robust gain search, the firmware on an emulated MCU and the FMU."""

__all__: list[str] = []
