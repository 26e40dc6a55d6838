"""A registry of kinds: the declarations a package's modules make, found by importing them.

    KINDS = discover(__name__, __path__, EstimatorKind)      # in ibismc_sym/estimators/__init__.py

Each module (or subpackage) of a registry's package that declares a `KIND`, a tuple `KINDS` or a
`TARGET` of the registry's type adds it; the mapping is ordered by each declaration's rank, then
its name.  Nothing else lists the kinds, so adding one is adding its module.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import MappingProxyType
from typing import Any, Iterable, Mapping, TypeVar

__all__ = ["DECLARATIONS", "discover", "lookup"]

T = TypeVar("T")
DECLARATIONS = ("KIND", "KINDS", "TARGET")  # the module attributes a declaration may be made in


def _declared(module: Any, kind_type: type[T]) -> Iterable[T]:
    for attribute in DECLARATIONS:
        value = getattr(module, attribute, None)
        for item in value if isinstance(value, tuple) else (value,):
            if isinstance(item, kind_type):
                yield item


def discover(package: str, path: Iterable[str], kind_type: type[T]) -> Mapping[str, T]:
    """Every declaration of `kind_type` in the modules of a package, by name, in rank order.

    Parameters
    ----------
    package : str
        The package's name (its ``__name__``).
    path : iterable of str
        Its ``__path__``.
    kind_type : type
        The declarations' class; it has ``name`` and ``rank``.

    Returns
    -------
    mapping of str to kind_type
        Read-only.
    """
    found: list[Any] = []
    for info in pkgutil.iter_modules(path):
        found += _declared(importlib.import_module(f"{package}.{info.name}"), kind_type)
    return MappingProxyType({k.name: k for k in sorted(found, key=lambda k: (k.rank, k.name))})


def lookup(registry: Mapping[str, T], name: str, what: str) -> T:
    """One declaration of a registry by name.

    Parameters
    ----------
    registry : mapping of str to object
        A registry (`discover`).
    name : str
    what : str
        What the registry holds, for the message ("estimator kind").

    Returns
    -------
    object

    Raises
    ------
    ValueError
        For a name no module declares, naming those that are.
    """
    try:
        return registry[name]
    except KeyError:
        raise ValueError(f"unknown {what} {name!r}; choose one of {', '.join(registry)}") from None
