"""Compile C sources once and cache the shared library by content.

    lib = build_shared({"plant.c": text}, ["plant.c"], "plant")

The library is built with `$CC` (default cc) and cached in the user's cache folder
of the platform (platformdirs: $XDG_CACHE_HOME/ibismc-sym on Linux, default
~/.cache/ibismc-sym) by the sha256 of the sources, the flags and the compiler's
version; it is written atomically, so parallel processes may build the same
library at once.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Mapping, Sequence

import platformdirs

__all__ = ["BASE_FLAGS", "CompileError", "cache_dir", "build_shared", "compiler_available"]

BASE_FLAGS = ("-O2", "-shared", "-fPIC", "-std=c99")


class CompileError(RuntimeError):
    """The C compiler is missing or rejected the sources (the message carries its output)."""


def cache_dir() -> Path:
    """The folder of the cached libraries.

    Returns
    -------
    pathlib.Path
        The platform's user cache folder for ibismc-sym ($XDG_CACHE_HOME/ibismc-sym on Linux).
    """
    return platformdirs.user_cache_path("ibismc-sym", appauthor=False)


def _compiler(cc: str | None) -> str:
    return cc or os.environ.get("CC", "cc")


@functools.lru_cache(maxsize=8)
def _compiler_version(cc: str) -> str:
    try:
        return subprocess.run([*shlex.split(cc), "--version"], capture_output=True, text=True,
                              timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        return ""


def compiler_available(cc: str | None = None) -> bool:
    """Whether the C compiler answers `--version`.

    Parameters
    ----------
    cc : str, optional
        The compiler command; default `$CC` or ``cc``.

    Returns
    -------
    bool
    """
    return bool(_compiler_version(_compiler(cc)))


def build_shared(sources: Mapping[str, bytes | str], compile_files: Sequence[str], tag: str,
                 flags: Sequence[str] = BASE_FLAGS, cc: str | None = None) -> Path:
    """The cached shared library built from `sources`, compiling `compile_files` of them.

    Parameters
    ----------
    sources : mapping of str to bytes or str
        File name -> content of every file the build needs (headers included).
    compile_files : sequence of str
        The names among `sources` to compile and link.
    tag : str
        Prefix of the library's file name in the cache.
    flags : sequence of str, optional
        Compiler flags (default `BASE_FLAGS`).
    cc : str, optional
        The compiler command; default `$CC` or ``cc``.

    Returns
    -------
    pathlib.Path
        The library; the cache key hashes the sources, flags and compiler version.

    Raises
    ------
    CompileError
        When the compiler is missing or fails.
    """
    cc = _compiler(cc)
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
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.SubprocessError) as err:
            raise CompileError(f"cannot run the C compiler {cc!r}: {err}") from err
        if proc.returncode != 0:
            raise CompileError(f"compiling {', '.join(compile_files)} failed ({' '.join(cmd)}):\n{proc.stderr}")
        os.replace(out, lib)  # atomic: a parallel build replaces an identical file
    return lib
