"""The public names that moved in 0.2 (the house's second floor), served from their old homes for one
release, each use with a DeprecationWarning that names the new home.

    from ibismc_sym.simulation.controllers import make_controller   # works, and warns

`MOVED` maps each module that no longer exists to where its public names went: ``"*"`` for the
module most of them went to, and the names that went elsewhere by name.  `install` puts a finder on
``sys.meta_path`` that answers an import of an old module with a module whose attributes are looked
up in the new homes when they are first used.  docs/CHANGELOG.md lists the same moves.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType
from typing import Any, Callable, Mapping, Sequence

__all__ = ["MOVED", "install", "moved_module", "names_moved_to"]

MOVED: Mapping[str, Mapping[str, str]] = {
    "ibismc_sym.simulation.controllers": {
        "*": "ibismc_sym.controllers.ibismc", "Controller": "ibismc_sym.controllers.base",
        "BACKENDS": "ibismc_sym.controllers.base", "BackendError": "ibismc_sym.controllers.base",
        "resolve_backend": "ibismc_sym.controllers.base", "import_module_from_path": "ibismc_sym.codegen.pyloader",
        "module_from_source": "ibismc_sym.codegen.pyloader"},
    "ibismc_sym.simulation.baselines": {
        "*": "ibismc_sym.controllers.baselines", "make_baseline": "ibismc_sym.controllers",
        "gain_conditions": "ibismc_sym.controllers.sosmc", "twisting_disturbance_rate": "ibismc_sym.controllers.sosmc"},
    "ibismc_sym.simulation.nmpc": {"*": "ibismc_sym.controllers.nmpc"},
    "ibismc_sym.analysis.fmu": {"*": "ibismc_sym.targets.fmu"},
    "ibismc_sym.analysis.firmware": {"*": "ibismc_sym.targets.firmware"},
    "ibismc_sym.analysis.firmware.building": {"*": "ibismc_sym.targets.firmware.building"},
    "ibismc_sym.analysis.firmware.measurements": {"*": "ibismc_sym.targets.firmware.measurements"},
    "ibismc_sym.analysis.firmware.project": {"*": "ibismc_sym.targets.firmware.project"},
    "ibismc_sym.analysis.firmware.report": {"*": "ibismc_sym.targets.firmware.run",
                                            "firmware": "ibismc_sym.targets.firmware.target"},
    "ibismc_sym.analysis.firmware.runs": {"*": "ibismc_sym.targets.firmware.runs"},
    "ibismc_sym.analysis.firmware.toolchain": {"*": "ibismc_sym.targets.firmware.toolchain"},
    "ibismc_sym.analysis.mjcf": {"*": "ibismc_sym.model.importers.mjcf"},
    "ibismc_sym.analysis.mujoco_loop": {"*": "ibismc_sym.simulation.mujoco",
                                        "region_of_attraction": "ibismc_sym.analysis.mujoco_roa"},
}


def _home(old: str, name: str) -> str:
    homes = MOVED[old]
    return homes.get(name, homes["*"])


class _OldModule(ModuleType):
    """An old module's stand-in: a public name is the new home's, looked up when first used."""

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        home = _home(self.__name__, name)
        warnings.warn(f"{self.__name__}.{name} moved to {home}.{name}: import it from there (the old path "
                      "goes in the next release)", DeprecationWarning, stacklevel=2)
        value = getattr(importlib.import_module(home), name)
        setattr(self, name, value)  # warned once: `from old import name` looks the name up twice
        return value

    def __dir__(self) -> list[str]:
        return sorted(set(dir(importlib.import_module(MOVED[self.__name__]["*"]))) | set(MOVED[self.__name__]))


def moved_module(old: str) -> ModuleType:
    """The stand-in of an old module (what importing it gives).

    Parameters
    ----------
    old : str
        A key of `MOVED`.

    Returns
    -------
    module
    """
    module = _OldModule(old, f"Moved: its names are {MOVED[old]['*']}'s (ibismc_sym.core.moved).")
    module.__path__ = []  # a package's, so that its old submodules import too
    return module


class _Loader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return moved_module(spec.name)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the names are the new homes'."""


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Loader(), is_package=True)


def install() -> None:
    """Serve the old modules from now on (idempotent; the package's face calls it)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())


def names_moved_to(old: str, new: ModuleType, names: Sequence[str]) -> Callable[[str], Any]:
    """A module `__getattr__` (PEP 562) for a module that still exists but whose `names` moved to `new`.

    Parameters
    ----------
    old : str
        The module's name.
    new : module
        Where the names went (a module the old one imports anyway).
    names : sequence of str

    Returns
    -------
    callable
        name -> the new home's object, with a DeprecationWarning; AttributeError for any other name.
    """
    def __getattr__(name: str) -> Any:
        if name not in names:
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        warnings.warn(f"{old}.{name} moved to {new.__name__}.{name}: import it from there (the old path goes "
                      "in the next release)", DeprecationWarning, stacklevel=2)
        return getattr(new, name)
    return __getattr__
