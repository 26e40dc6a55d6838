"""Compile the generated C once, cache the shared library, and drive it from Python.

    c = load_c_controller(folder, "cart_pendulum")            # double
    c = load_c_controller(folder, "cart_pendulum", single=True)
    c.reset(q, ref); u = c.step(q, ref, dt=1e-3); c.U, c.sigma, c.e, c.x, c.status, c.chi, c.z

The interface is that of the generated Python module's Controller.  The library is
built with `$CC` (default cc) `-O2 -shared -fPIC -std=c99` and cached under
$XDG_CACHE_HOME/ibismc-sym/ (default ~/.cache/ibismc-sym/) by the sha256 of the
sources, the flags and the compiler's version; it is written atomically, so
parallel processes may build the same library at once.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import importlib.util
import os
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Mapping, Sequence

BASE_FLAGS = ("-O2", "-shared", "-fPIC", "-std=c99")


def cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "ibismc-sym"


def import_module_from_path(path, module_name: str | None = None):
    """Import a generated <name>.py from its file path (not put in sys.modules)."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(module_name or f"ibismc_generated_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _sources(folder_or_sources, name: str) -> dict[str, bytes]:
    if isinstance(folder_or_sources, Mapping):
        src = {k: (v.encode() if isinstance(v, str) else bytes(v)) for k, v in folder_or_sources.items()}
    else:
        folder = Path(folder_or_sources)
        src = {f"{name}.{ext}": (folder / f"{name}.{ext}").read_bytes() for ext in ("c", "h")}
    missing = {f"{name}.c", f"{name}.h"} - set(src)
    if missing:
        raise FileNotFoundError(f"missing {sorted(missing)}")
    return {k: src[k] for k in (f"{name}.c", f"{name}.h")}


@functools.lru_cache(maxsize=8)
def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([*shlex.split(cc), "--version"], capture_output=True, text=True,
                              timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def build_shared(sources: Mapping[str, bytes | str], compile_files: Sequence[str], tag: str,
                 flags: Sequence[str] = BASE_FLAGS, cc: str | None = None) -> Path:
    """Path of the cached shared library built from `sources` (file name -> text), compiling
    `compile_files` of them; the cache key is a hash of the sources, flags and compiler."""
    cc = cc or os.environ.get("CC", "cc")
    src = {k: (v.encode() if isinstance(v, str) else bytes(v)) for k, v in sources.items()}
    h = hashlib.sha256()
    for part in (cc, _compiler_version(cc), *flags, *compile_files):
        h.update(part.encode() + b"\0")
    for fname in sorted(src):
        h.update(fname.encode() + b"\0" + src[fname] + b"\0")
    cache = cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    lib = cache / f"{tag}-{h.hexdigest()[:32]}{suffix}"
    if lib.exists():
        return lib
    with tempfile.TemporaryDirectory(prefix=f"build-{tag}-", dir=cache) as tmp:
        for fname, data in src.items():
            Path(tmp, fname).write_bytes(data)
        out = Path(tmp, "lib" + suffix)
        cmd = [*shlex.split(cc), *flags, "-o", str(out), *(str(Path(tmp, f)) for f in compile_files), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        if proc.returncode != 0:
            raise RuntimeError(f"compiling {', '.join(compile_files)} failed ({' '.join(cmd)}):\n{proc.stderr}")
        os.replace(out, lib)  # atomic: a parallel build replaces an identical file
    return lib


def compile_shared(folder_or_sources, name: str, single: bool = False,
                   extra_flags: Sequence[str] = (), cc: str | None = None) -> Path:
    """Path of the cached shared library of the generated C (built if absent)."""
    flags = [*BASE_FLAGS, *([f"-D{name.upper()}_SINGLE"] if single else []), *extra_flags]
    return build_shared(_sources(folder_or_sources, name), [f"{name}.c"],
                        f"lib{name}-{'f32' if single else 'f64'}", flags, cc)


_MEMBER = re.compile(r"^\s*\w+_real\s+(\w+)(?:\[(\d+)\])?;")


def _param_fields(header: str, name: str) -> list[tuple[str, int]]:
    """(member, length) of <name>_params, read from the generated header."""
    m = re.search(r"typedef struct \{\n(.*?)\n\} " + re.escape(name) + r"_params;", header, re.S)
    if not m:
        raise ValueError(f"no {name}_params struct in {name}.h")
    fields = []
    for line in m.group(1).splitlines():
        mm = _MEMBER.match(line)
        if mm:
            fields.append((mm.group(1), int(mm.group(2) or 1)))
    return fields


class CController:
    """A generated C controller loaded with ctypes; the interface of the Python Controller."""

    N_LAW = 16

    def __init__(self, lib_path: Path, name: str, header: str, single: bool, params=None):
        real = ctypes.c_float if single else ctypes.c_double
        self.name, self.single, self.lib_path = name, single, Path(lib_path)
        self._real = real
        fields = _param_fields(header, name)

        class Params(ctypes.Structure):
            _fields_ = [(n, real * k if k > 1 else real) for n, k in fields]

        class State(ctypes.Structure):
            _fields_ = [("chi", real * 3), ("z", real)]

        class Output(ctypes.Structure):
            _fields_ = [("u", real), ("U", real), ("sigma", real), ("e", real * 4), ("x", real * 4),
                        ("b", real), ("status", ctypes.c_int)]

        self._Params = Params
        lib = ctypes.CDLL(str(lib_path))
        self._lib = lib
        P, S, O = ctypes.POINTER(Params), ctypes.POINTER(State), ctypes.POINTER(Output)
        RA = ctypes.POINTER(real)
        lib[f"{name}_default_params"].argtypes = [P]
        lib[f"{name}_default_params"].restype = None
        self._init = lib[f"{name}_init"]
        self._init.argtypes = [S, P, RA, RA]
        self._init.restype = ctypes.c_int
        self._step = lib[f"{name}_step"]
        self._step.argtypes = [S, P, RA, RA, real, O]
        self._step.restype = ctypes.c_int
        self._law = lib[f"{name}_law"]
        self._law.argtypes = [P, RA, RA, real, RA, RA]
        self._law.restype = None
        self._params = Params()
        self._default_params = lib[f"{name}_default_params"]
        self._default_params(ctypes.byref(self._params))
        self._names = []
        for n, k in fields:
            if n in ("kappa", "eta"):
                self._names += [f"{n}{i + 1}" for i in range(k)]
            else:
                self._names.append(n)
        if params:
            for key, value in params.items():
                self.set_param(key, value)
        self._state = State()
        self._out = Output()
        self._q = (real * 4)()
        self._r = (real * 5)()
        self._y = (real * self.N_LAW)()
        self._chi = (real * 3)()
        self._sp, self._pp, self._op = ctypes.byref(self._state), ctypes.byref(self._params), ctypes.byref(self._out)

    # --- parameters ------------------------------------------------------------
    @property
    def params(self) -> dict[str, float]:
        out = {}
        for n in self._names:
            m = re.fullmatch(r"(kappa|eta)(\d)", n)
            out[n] = float(getattr(self._params, m.group(1))[int(m.group(2)) - 1]) if m \
                else float(getattr(self._params, n))
        return out

    def set_defaults(self) -> None:
        """All parameters back to the model file's values (<name>_default_params)."""
        self._default_params(ctypes.byref(self._params))

    def set_param(self, key: str, value: float) -> None:
        m = re.fullmatch(r"(kappa|eta)(\d)", key)
        if key not in self._names:
            raise KeyError(f"unknown parameter {key!r}; known: {self._names}")
        if m:
            getattr(self._params, m.group(1))[int(m.group(2)) - 1] = value
        else:
            setattr(self._params, key, value)

    # --- the Controller interface --------------------------------------------------
    def reset(self, q, ref=None) -> int:
        self._q[:] = [float(v) for v in q]
        if ref is None:
            return self._init(self._sp, self._pp, self._q, None)
        self._r[:] = [float(v) for v in ref]
        return self._init(self._sp, self._pp, self._q, self._r)

    def step(self, q, ref=None, dt=0.0) -> float:
        qa = self._q
        qa[0], qa[1], qa[2], qa[3] = q
        if ref is None:
            self._step(self._sp, self._pp, qa, None, dt, self._op)
        else:
            self._r[:] = ref
            self._step(self._sp, self._pp, qa, self._r, dt, self._op)
        return self._out.u

    def law_raw(self, q, chi, z, ref) -> list[float]:
        """<name>_law at one point: the 16 outputs (x1..x4, e1..e4, sigma, b, U, u, chi', z')."""
        self._q[:] = [float(v) for v in q]
        self._chi[:] = [float(v) for v in chi]
        self._r[:] = [float(v) for v in ref]
        self._law(self._pp, self._q, self._chi, float(z), self._r, self._y)
        return list(self._y)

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
        self._state.chi[:] = [float(v) for v in value]

    @property
    def z(self) -> float:
        return self._state.z

    @z.setter
    def z(self, value) -> None:
        self._state.z = float(value)


def load_c_controller(folder_or_sources, name: str, single: bool = False, params=None,
                      extra_flags: Sequence[str] = ()) -> CController:
    """Compile (cached) and load the generated C of `name` from a folder or {filename: text}."""
    src = _sources(folder_or_sources, name)
    lib = compile_shared(src, name, single=single, extra_flags=extra_flags)
    return CController(lib, name, src[f"{name}.h"].decode(), single, params)
