"""The deployment targets: where the generated controller goes after the host.

    from ibismc_sym import targets
    targets.NAMES                      # ("firmware", "fmu")

A module (or subpackage) of this package that declares a `TARGET`
(`ibismc_sym.targets.kind.Target`) adds it here; nothing else lists them: the firmware image on
an emulated Cortex-M4F (`firmware`) and the FMI 2.0 unit (`fmu`).
"""

from __future__ import annotations

from typing import Mapping

from ibismc_sym.core.registry import discover, lookup
from ibismc_sym.targets.kind import Target

__all__ = ["TARGETS", "NAMES", "target"]


TARGETS: Mapping[str, Target] = discover(__name__, __path__, Target)
NAMES: tuple[str, ...] = tuple(TARGETS)


def target(name: str) -> Target:
    """The target of a name.

    Parameters
    ----------
    name : str
        One of `NAMES`.

    Returns
    -------
    Target

    Raises
    ------
    ValueError
        For a name no module declares.
    """
    return lookup(TARGETS, name, "target")
