"""The estimator kinds: every module of this package that declares a `KIND` is one, found here.

    from ibismc_sym import estimators
    estimators.kind("kalman").all_param_fields(2)
    estimators.NAMES            # ("filtered_difference", "levant", "kalman", "luenberger")

Adding a kind is adding its module (an `EstimatorKind`, `ibismc_sym.estimators.kind`), its
templates (templates/estimator/<template>.c.j2 and .py.j2), its test and its page in
docs/estimators/; nothing else lists the kinds (tests/test_registries.py checks each has all four).
"""

from __future__ import annotations

from typing import Mapping

from ibismc_sym.core.interface import Field
from ibismc_sym.core.registry import discover, lookup
from ibismc_sym.estimators.kind import EstimatorKind

__all__ = ["KINDS", "NAMES", "kind", "is_array"]


KINDS: Mapping[str, EstimatorKind] = discover(__name__, __path__, EstimatorKind)
NAMES: tuple[str, ...] = tuple(KINDS)


def kind(name: str) -> EstimatorKind:
    """The kind of a name.

    Parameters
    ----------
    name : str
        One of `NAMES`.

    Returns
    -------
    EstimatorKind

    Raises
    ------
    ValueError
        For a name no module declares.
    """
    return lookup(KINDS, name, "estimator kind")


def is_array(kind_: EstimatorKind, field: Field) -> bool:
    """Whether a struct member is a C array (also where one entry is enough: the kind says which).

    Parameters
    ----------
    kind_ : EstimatorKind
    field : Field

    Returns
    -------
    bool
    """
    return field.length > 1 or field.name in kind_.arrays
