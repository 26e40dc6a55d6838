"""Load the generated C controller into Python (ctypes) behind the Controller interface.

    c = load_c_controller(folder, "cart_pendulum")            # double
    c = load_c_controller(folder, "cart_pendulum", single=True)
    c.reset(q, ref); u = c.step(q, ref, dt=1e-3); c.U, c.sigma, c.e, c.x, c.status, c.chi, c.z

The interface is that of the generated Python module's Controller.  The C
structs are laid out from ibismc_sym.core.interface and the model's parameter names
(from `<name>_interface.json`, written beside the code), never parsed from the
header.  The library is compiled once and cached (ibismc_sym.core.cbuild).

`step`, `reset` and the outputs go through a small CPython extension compiled from
templates/pyext.c.j2 with `<name>.c` (METH_FASTCALL, no ctypes conversions on the
call), when it builds; else, silently, through ctypes with the same semantics.  The
parameters stay in a ctypes `<name>_params` struct (`_params`) that both paths read.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import importlib.util
import json
import sys
import sysconfig
from pathlib import Path
from typing import Mapping, Sequence

from ibismc_sym.core import interface
from ibismc_sym.core.cbuild import BASE_FLAGS, CompileError, build_shared
from ibismc_sym.core.templating import render

__all__ = ["CController", "load_c_controller", "compile_shared", "compile_extension", "contract_file_name"]

EXTENSION_PREFIX = "_ibismc_fast_"


def contract_file_name(name: str) -> str:
    """The file beside the generated code that records its interface (model parameters, layout).

    Parameters
    ----------
    name : str
        The controller's name.

    Returns
    -------
    str
    """
    return f"{name}_interface.json"


def _sources(folder_or_sources, name: str) -> dict[str, bytes]:
    if isinstance(folder_or_sources, Mapping):
        src = {k: (v.encode() if isinstance(v, str) else bytes(v)) for k, v in folder_or_sources.items()}
    else:
        folder = Path(folder_or_sources)
        wanted = (f"{name}.c", f"{name}.h", contract_file_name(name))
        src = {f: (folder / f).read_bytes() for f in wanted if (folder / f).exists()}
    missing = {f"{name}.c", f"{name}.h", contract_file_name(name)} - set(src)
    if missing:
        raise FileNotFoundError(f"missing {sorted(missing)}")
    return src


def compile_shared(folder_or_sources, name: str, single: bool = False,
                   extra_flags: Sequence[str] = (), cc: str | None = None) -> Path:
    """The cached shared library of the generated C (built if absent).

    Parameters
    ----------
    folder_or_sources : path or mapping
        The output folder, or file name -> content.
    name : str
        The controller's name.
    single : bool, optional
        Compile with ``-D<NAME>_SINGLE`` (float).
    extra_flags : sequence of str, optional
        More compiler flags.
    cc : str, optional
        The compiler command.

    Returns
    -------
    pathlib.Path
    """
    src = _sources(folder_or_sources, name)
    flags = [*BASE_FLAGS, *([f"-D{name.upper()}_SINGLE"] if single else []), *extra_flags]
    code = {k: src[k] for k in (f"{name}.c", f"{name}.h")}
    return build_shared(code, [f"{name}.c"], f"lib{name}-{'f32' if single else 'f64'}", flags, cc)


def _extension_module(name: str) -> str:
    return f"{EXTENSION_PREFIX}{name}"


def compile_extension(folder_or_sources, name: str, single: bool = False,
                      extra_flags: Sequence[str] = (), cc: str | None = None) -> Path:
    """The cached CPython extension of the generated C (templates/pyext.c.j2 with `<name>.c`).

    Parameters
    ----------
    folder_or_sources : path or mapping
        The output folder, or file name -> content.
    name : str
        The controller's name.
    single : bool, optional
        Compile with ``-D<NAME>_SINGLE`` (float).
    extra_flags : sequence of str, optional
        More compiler flags.
    cc : str, optional
        The compiler command.

    Returns
    -------
    pathlib.Path
        The module's file; its module name is ``_ibismc_fast_<name>_f64`` (or ``_f32``).

    Raises
    ------
    CompileError
        When the compiler is missing or fails (Python's headers may be absent).
    """
    src = _sources(folder_or_sources, name)
    text = render("pyext.c.j2", name=name, NAME=name.upper(), module=_extension_module(name))
    code: dict[str, bytes | str] = {f"{name}.c": src[f"{name}.c"], f"{name}.h": src[f"{name}.h"],
                                    f"{name}_pyext.c": text}
    include = sysconfig.get_paths()["include"]
    # the same flags as compile_shared for <name>.c, so that both paths give the same bits
    flags = [*BASE_FLAGS, *([f"-D{name.upper()}_SINGLE"] if single else []), *extra_flags, f"-I{include}"]
    if sys.platform == "darwin":
        flags.append("-Wl,-undefined,dynamic_lookup")  # Python's symbols come from the interpreter
    return build_shared(code, [f"{name}.c", f"{name}_pyext.c"], f"pyext{name}-{'f32' if single else 'f64'}",
                        flags, cc)


def _load_extension(path: Path, name: str, single: bool):
    module = f"{_extension_module(name)}_{'f32' if single else 'f64'}"
    loader = importlib.machinery.ExtensionFileLoader(module, str(path))
    spec = importlib.util.spec_from_file_location(module, str(path), loader=loader)
    assert spec is not None  # a file location with a loader always gives a spec
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


def _fast_core(folder_or_sources, name: str, single: bool, extra_flags: Sequence[str], params) -> object | None:
    """The extension's Controller on the memory of `params`, or None when it cannot be built."""
    try:
        mod = _load_extension(compile_extension(folder_or_sources, name, single, extra_flags), name, single)
        return mod.Controller(ctypes.addressof(params), params, ctypes.sizeof(params))
    except (CompileError, OSError, ImportError, ValueError):
        return None


_FLOAT = {float}


def _numbers(v, n: int, what: str):
    """n floats from a sequence, refusing None, strings and booleans (as the extension does)."""
    if (type(v) is list or type(v) is tuple) and len(v) == n and set(map(type, v)) <= _FLOAT:
        return v  # the usual case, checked cheaply
    if v is None or isinstance(v, (str, bytes, bool)) or not hasattr(v, "__len__"):
        raise TypeError(f"{what} must be a sequence of {n} numbers, not {type(v).__name__}")
    if len(v) != n:
        raise ValueError(f"{what} must have {n} entries, not {len(v)}")
    return [_number(a, what) for a in v]


_NEEDS_DT = "step() needs dt, the time since the last step in s (it advances the integrators; 0 leaves them unchanged)"


def _number(v, what: str) -> float:
    if type(v) is float:
        return v
    if v is None or isinstance(v, (str, bytes, bool)):
        raise TypeError(f"{what} must hold numbers, not {type(v).__name__}")
    return float(v)


class _CtypesCore:
    """reset/step and the outputs through ctypes: the fallback of the extension, same interface."""

    def __init__(self, lib, name: str, real, params, State, Output):
        P, S, O = ctypes.POINTER(type(params)), ctypes.POINTER(State), ctypes.POINTER(Output)
        RA = ctypes.POINTER(real)
        self._init = lib[f"{name}_init"]
        self._init.argtypes = [S, P, RA, RA]
        self._init.restype = ctypes.c_int
        self._step = lib[f"{name}_step"]
        self._step.argtypes = [S, P, RA, RA, real, O]
        self._step.restype = ctypes.c_int
        self._state, self._out = State(), Output()
        self._q = (real * interface.N_Q)()
        self._r = (real * interface.N_REF)()
        self._sp, self._pp, self._op = ctypes.byref(self._state), ctypes.byref(params), ctypes.byref(self._out)

    def reset(self, q, ref=None) -> int:
        self._q[:] = _numbers(q, interface.N_Q, "q")
        if ref is None:
            return self._init(self._sp, self._pp, self._q, None)
        self._r[:] = _numbers(ref, interface.N_REF, "ref")
        return self._init(self._sp, self._pp, self._q, self._r)

    def step(self, q, ref=None, dt=None) -> float:
        self._q[:] = _numbers(q, interface.N_Q, "q")
        if dt is None:
            raise TypeError(_NEEDS_DT)
        dt = _number(dt, "dt")
        if ref is None:
            self._step(self._sp, self._pp, self._q, None, dt, self._op)
        else:
            self._r[:] = _numbers(ref, interface.N_REF, "ref")
            self._step(self._sp, self._pp, self._q, self._r, dt, self._op)
        return self._out.u

    u = property(lambda self: self._out.u)
    U = property(lambda self: self._out.U)
    sigma = property(lambda self: self._out.sigma)
    b = property(lambda self: self._out.b)
    status = property(lambda self: self._out.status)
    e = property(lambda self: list(self._out.e))
    x = property(lambda self: list(self._out.x))

    @property
    def chi(self) -> list[float]:
        return list(self._state.chi)

    @chi.setter
    def chi(self, value) -> None:
        self._state.chi[:] = _numbers(value, interface.N_CHI, "chi")

    @property
    def z(self) -> float:
        return self._state.z

    @z.setter
    def z(self, value) -> None:
        self._state.z = _number(value, "z")


def _struct(real, fields: Sequence[interface.Field], tail: Sequence[tuple[str, object]] = ()) -> type:
    members = [(f.name, real * f.length if f.length > 1 else real) for f in fields]
    return type("Struct", (ctypes.Structure,), {"_fields_": [*members, *tail]})


class CController:
    """A generated C controller loaded from Python; the interface of the Python Controller.

    Parameters
    ----------
    lib_path : path
        The shared library of `compile_shared` (ctypes: parameters, the raw law, the fallback).
    name : str
        The controller's name.
    model_parameters : sequence of str
        The model file's parameter names (the head of `<name>_params`).
    single : bool
        Whether the library is the single-precision build.
    params : mapping, optional
        Parameter values (flat names) that replace the model file's.

    Notes
    -----
    reset/step run through ctypes until `attach_fast` gives the extension's Controller.
    """

    def __init__(self, lib_path: Path, name: str, model_parameters: Sequence[str], single: bool,
                 params: Mapping[str, float] | None = None):
        real = ctypes.c_float if single else ctypes.c_double
        self.name, self.single, self.lib_path = name, single, Path(lib_path)
        self.sources: Mapping[str, bytes] | None = None  # the generated files, for the fused C loop
        self._real = real
        fields = interface.param_fields(model_parameters)
        Params = _struct(real, fields)
        State = _struct(real, interface.STATE_FIELDS)
        Output = _struct(real, interface.OUTPUT_FIELDS, [("status", ctypes.c_int)])
        self._Params = Params
        lib = ctypes.CDLL(str(lib_path))
        self._lib = lib
        P, RA = ctypes.POINTER(Params), ctypes.POINTER(real)  # type: ignore[var-annotated]  # Params: a type made at run time
        lib[f"{name}_default_params"].argtypes = [P]
        lib[f"{name}_default_params"].restype = None
        self._law = lib[f"{name}_law"]
        self._law.argtypes = [P, RA, RA, real, RA, RA]
        self._law.restype = None
        self._params = Params()
        self._default_params = lib[f"{name}_default_params"]
        self._default_params(ctypes.byref(self._params))
        # flat name -> (member, index or None)
        self._where = {flat: (f.name, i if f.length > 1 else None)
                       for f in fields for i, flat in enumerate(f.flat_names())}
        self._names = list(self._where)
        if params:
            for key, value in params.items():
                self.set_param(key, value)
        self._q = (real * interface.N_Q)()
        self._r = (real * interface.N_REF)()
        self._y = (real * interface.N_LAW)()
        self._chi = (real * interface.N_CHI)()
        self._pp = ctypes.byref(self._params)
        self._use(_CtypesCore(lib, name, real, self._params, State, Output))

    def _use(self, core) -> None:
        self._core = core
        # bound once: a call goes straight to the core (no Python frame in between)
        self.step = core.step  # type: ignore[method-assign]  # the method's fast path, on purpose
        self.reset = core.reset  # type: ignore[method-assign]

    def attach_fast(self, core) -> None:
        """Run reset/step through `core`, the extension's Controller made on `self._params`.

        Parameters
        ----------
        core : object
            ``mod.Controller(ctypes.addressof(c._params), c._params, ctypes.sizeof(c._params))``
            of the module that `compile_extension` builds.  The state is carried over.
        """
        chi, z = self.chi, self.z
        self._use(core)
        self.chi, self.z = chi, z

    @property
    def fast(self) -> bool:
        """Whether reset/step run through the CPython extension (else ctypes)."""
        return not isinstance(self._core, _CtypesCore)

    # --- parameters ------------------------------------------------------------
    @property
    def params(self) -> dict[str, float]:
        """Every parameter by flat name (``m``, ..., ``kappa1``, ..., ``state_limit``)."""
        out = {}
        for n, (member, i) in self._where.items():
            value = getattr(self._params, member)
            out[n] = float(value if i is None else value[i])
        return out

    def set_defaults(self) -> None:
        """All parameters back to the model file's values (<name>_default_params)."""
        self._default_params(ctypes.byref(self._params))

    def set_param(self, key: str, value: float) -> None:
        """Set one parameter by flat name.

        Parameters
        ----------
        key : str
            Flat name, e.g. ``"kappa1"`` or ``"u_limit"``.
        value : float
            The new value.
        """
        if key not in self._where:
            raise KeyError(f"unknown parameter {key!r}; known: {self._names}")
        member, i = self._where[key]
        if i is None:
            setattr(self._params, member, value)
        else:
            getattr(self._params, member)[i] = value

    # --- the Controller interface -----------------------------------------------------
    # _use binds the core's reset/step on the instance, which shadows these two: a call then
    # goes straight to the extension, without a Python frame in between.
    def reset(self, q, ref=None) -> int:
        """<name>_init: chi = 0, z = -e4 (sigma = 0).

        Parameters
        ----------
        q : sequence of 4 numbers
            The state.
        ref : sequence of 5 numbers, optional
            The reference and its derivatives (None: 0).

        Returns
        -------
        int
            The status bit set.
        """
        return self._core.reset(q, ref)

    def step(self, q, ref=None, dt=None) -> float:
        """<name>_step: the output from the state on entry, then the integrators advanced by dt.

        Parameters
        ----------
        q : sequence of 4 numbers
            The state.
        ref : sequence of 5 numbers, optional
            The reference and its derivatives (None: 0).
        dt : float
            The time since the last step, s (required; 0 leaves the integrators unchanged).

        Returns
        -------
        float
            u, also in `.u`; the other outputs and the status are attributes.
        """
        return self._core.step(q, ref, dt)

    def law_raw(self, q, chi, z, ref) -> list[float]:
        """<name>_law at one point: the outputs of interface.LAW_OUTPUTS, in order.

        Parameters
        ----------
        q, chi, z, ref
            The state (4), the integrators (3), z and the reference (5).

        Returns
        -------
        list of float
        """
        self._q[:] = [float(v) for v in q]
        self._chi[:] = [float(v) for v in chi]
        self._r[:] = [float(v) for v in ref]
        self._law(self._pp, self._q, self._chi, float(z), self._r, self._y)
        return list(self._y)

    u = property(lambda self: self._core.u, doc="physical input of the last step, saturated")
    U = property(lambda self: self._core.U, doc="transformed input of the last step")
    sigma = property(lambda self: self._core.sigma, doc="sliding variable of the last step")
    b = property(lambda self: self._core.b, doc="coefficient of U in sigma' at the last step")
    status = property(lambda self: interface.Status(self._core.status), doc="status bit set of the last step")
    e = property(lambda self: self._core.e, doc="e1..e4 of the last step")
    x = property(lambda self: self._core.x, doc="regular-form state of the last step")

    @property
    def chi(self) -> list[float]:
        """The integrators chi1..chi3."""
        return self._core.chi

    @chi.setter
    def chi(self, value) -> None:
        self._core.chi = value

    @property
    def z(self) -> float:
        """The integral sliding state."""
        return self._core.z

    @z.setter
    def z(self, value) -> None:
        self._core.z = value


def load_c_controller(folder_or_sources, name: str, single: bool = False,
                      params: Mapping[str, float] | None = None,
                      extra_flags: Sequence[str] = (), fast: bool = True) -> CController:
    """Compile (cached) and load the generated C of `name`.

    Parameters
    ----------
    folder_or_sources : path or mapping
        The output folder holding ``<name>.c``, ``<name>.h`` and ``<name>_interface.json``,
        or file name -> content of those three.
    name : str
        The controller's name.
    single : bool, optional
        Load the single-precision build.
    params : mapping, optional
        Parameter values (flat names) that replace the model file's.
    extra_flags : sequence of str, optional
        More compiler flags.
    fast : bool, optional
        Run reset/step through the CPython extension when it builds (default); False: ctypes.

    Returns
    -------
    CController
    """
    src = _sources(folder_or_sources, name)
    contract = json.loads(src[contract_file_name(name)])
    lib = compile_shared(src, name, single=single, extra_flags=extra_flags)
    ctrl = CController(lib, name, contract["model_parameters"], single, params)
    if fast:
        core = _fast_core(src, name, single, extra_flags, ctrl._params)
        if core is not None:
            ctrl.attach_fast(core)
    return ctrl
