"""What every written file obeys: atomic writes, and JSON numbers at digits every machine agrees on."""

from __future__ import annotations

import ast
import json
import os
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.core.outputs import NOISE_FLOOR, json_ready, json_text, write_atomic


def test_json_is_safe_rounded_and_round_off_is_zero():
    out = json_ready({"a": float("nan"), "b": np.float64(1.23456789012345), "c": [np.int64(3), np.bool_(True)]})
    assert out == {"a": None, "b": 1.23456789, "c": [3, True]}
    # a rest state solved by Newton: velocities of 1e-32 beside positions of 1e-2 are round-off
    q = json_ready([0.01174546297, 2.734820521e-32, -0.02446727294, -3.033243684e-32])
    assert q == [0.01174546297, 0.0, -0.02446727294, 0.0]
    # relative to what stands beside it, not absolute: a small quantity alone keeps its digits
    assert json_ready({"b_abs_min": 3.2e-20}) == {"b_abs_min": 3.2e-20}
    assert json_ready({"re": -8.6, "im": 5e-17})["im"] == 0.0
    assert json_ready({"big": 1.0, "small": 2 * NOISE_FLOOR})["small"] == 2 * NOISE_FLOOR
    # digits=None keeps every digit (the model file's own numbers)
    assert json_ready({"gain": 0.1234567890123456}, digits=None) == {"gain": 0.1234567890123456}
    assert json.loads(json_text({"x": [1.0, float("inf")]})) == {"x": [1.0, None]}


def test_a_write_is_whole_or_absent_and_unchanged_content_keeps_its_time(tmp_path, monkeypatch):
    path = tmp_path / "a.txt"
    assert write_atomic(path, "one\n") and path.read_text() == "one\n"
    stamp = path.stat().st_mtime_ns
    assert not write_atomic(path, b"one\n") and path.stat().st_mtime_ns == stamp

    def broken(src, dst):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError):
        write_atomic(path, "two\n")
    assert path.read_text() == "one\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]  # no temporary file left


# --- every output through ibismc_sym.core.outputs --------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ibismc_sym"

# Calls that write a file whatever their arguments: a method of any object, or a module's function.
WRITING_METHODS = {"write_text", "write_bytes", "savefig", "tofile", "to_csv", "save", "savetxt", "savez",
                   "savez_compressed", "touch"}
WRITING_FUNCTIONS = {"shutil.copy", "shutil.copy2", "shutil.copyfile", "shutil.copytree", "shutil.move",
                     "os.replace", "os.rename", "os.link", "os.symlink", "os.open", "os.mkfifo", "tempfile.mkstemp",
                     "tempfile.NamedTemporaryFile", "numpy.save", "numpy.savez", "numpy.savetxt", "json.dump",
                     "pickle.dump"}
# Calls that open a file, and which argument is the mode: they write when it holds w, a, x or +
# (or is not a literal, which this scan cannot read).
OPENERS = {"open": 1, "io.open": 1, "os.fdopen": 1, "gzip.open": 1, "bz2.open": 1, "lzma.open": 1,
           "tarfile.open": 1, "zipfile.ZipFile": 1, ".open": 0}

# (file, function) -> the writes it may make other than through write_atomic / write_json; each
# entry says why above it.
OTHER_WRITERS = {
    # a sweep chunk's arrays serialized into memory; the bytes go to write_atomic
    ("ibismc_sym/simulation/sweep_cache.py", "store"): {"numpy.savez"},
    # the run's own model file (a tuned.yaml run again) copied into the staging folder, which is
    # renamed into place whole: the staging is the atomic step
    ("ibismc_sym/pipeline.py", "_carry_model"): {"shutil.copy2"},
    # the atomic writer itself: a temporary file beside the output, renamed into place
    ("ibismc_sym/core/outputs.py", "write_atomic"): {"tempfile.mkstemp", "os.fdopen", "os.replace"},
    # the content-addressed cache of compiled code (not an output): sources in a scratch folder,
    # the library renamed into the cache
    ("ibismc_sym/core/cbuild.py", "build_shared"): {".write_bytes", "os.replace"},
    # CasADi serializes only to and from a file name: a temporary file, read back and removed
    ("ibismc_sym/codegen/casadi_export.py", "pack_functions"): {"tempfile.mkstemp"},
    ("ibismc_sym/codegen/casadi_export.py", "loads"): {"tempfile.mkstemp", "os.fdopen"},
    # the FMU's sources and model description in a temporary folder that is compiled and zipped;
    # the .fmu itself is written by write_atomic (_zip)
    ("ibismc_sym/targets/fmu.py", "build_fmu"): {".write_bytes", ".write_text", "shutil.copyfile"},
    # the zip archive is built in memory
    ("ibismc_sym/targets/fmu.py", "_zip"): {"zipfile.ZipFile"},
    # the figure is drawn into memory, then written by write_atomic
    ("ibismc_sym/reports/plots.py", "_write"): {".savefig"},
    # the staging folder of a whole result, moved into place when every stage succeeded (its files
    # were each written by write_atomic)
    ("ibismc_sym/pipeline.py", "_replace"): {"os.replace"},
    ("ibismc_sym/pipeline.py", "staged_output"): {"shutil.copytree"},
}


def _qualified(node: ast.AST, aliases: dict[str, str]) -> str | None:
    """`os.replace` for os.replace(...), `numpy.save` for np.save(...), `.write_text` for x.write_text(...)."""
    if isinstance(node, ast.Name):
        return aliases.get(node.id, node.id)
    if isinstance(node, ast.Attribute):
        if isinstance(node.value, ast.Name) and node.value.id in aliases:
            return f"{aliases[node.value.id]}.{node.attr}"
        return f".{node.attr}"
    return None


def _writes_by_mode(call: ast.Call, position: int) -> bool:
    mode = call.args[position] if len(call.args) > position else next(
        (k.value for k in call.keywords if k.arg == "mode"), None)
    if mode is None:
        return False
    if isinstance(mode, ast.Constant) and isinstance(mode.value, str):
        return any(c in mode.value for c in "wax+")
    return True


def file_writes(path: Path, relative: str) -> list[tuple[str, str, str, int]]:
    """Every call of one source file that writes a file by itself (not through ibismc_sym.core.outputs).

    Parameters
    ----------
    path : pathlib.Path
        The file.
    relative : str
        Its name in the results, e.g. "ibismc_sym/reports/plots.py".

    Returns
    -------
    list of (str, str, str, int)
        (file, innermost function or "<module>", call, line) of each.
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    aliases: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases.update({a.asname or a.name.split(".")[0]: a.name if a.asname else a.name.split(".")[0]
                            for a in node.names})
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            aliases.update({a.asname or a.name: f"{node.module}.{a.name}" for a in node.names})
    found = []

    def visit(node: ast.AST, function: str) -> None:
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function
            if isinstance(child, ast.Call):
                called = _qualified(child.func, aliases) or ""
                if (called in WRITING_FUNCTIONS or (called.startswith(".") and called[1:] in WRITING_METHODS)
                        or (called in OPENERS and _writes_by_mode(child, OPENERS[called]))):
                    found.append((relative, function, called, child.lineno))
            visit(child, name)

    visit(tree, "<module>")
    return found


def _package_writes() -> list[tuple[str, str, str, int]]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += file_writes(path, path.relative_to(ROOT).as_posix())
    return found


def test_every_output_is_written_through_core_outputs():
    found = _package_writes()
    unexpected = [f"{f}:{line}: {call}() in {fn}()" for f, fn, call, line in found
                  if call not in OTHER_WRITERS.get((f, fn), ())]
    assert not unexpected, ("files written without ibismc_sym.core.outputs.write_atomic / write_json (write the "
                            "output through them, or, if the file is not an output -- a scratch file, a cache -- "
                            "add it to OTHER_WRITERS with the reason):\n  " + "\n  ".join(unexpected))
    allowed = {(f, fn, c) for (f, fn), calls in OTHER_WRITERS.items() for c in calls}
    stale = allowed - {(f, fn, c) for f, fn, c, _ in found}
    assert not stale, f"OTHER_WRITERS entries that no longer exist, remove them: {sorted(stale)}"


def test_the_write_finder_finds_them(tmp_path):
    source = tmp_path / "m.py"
    source.write_text(
        "import os\nimport numpy as np\nfrom shutil import copyfile as cp\nfrom pathlib import Path\n\n\n"
        "def f(p, mode):\n"
        "    Path(p).write_text('x')\n"           # 8
        "    open(p, 'w')\n"                      # 9
        "    open(p)\n"                           # read
        "    open(p, 'rb')\n"                     # read
        "    open(p, mode=mode)\n"                # 12: not a literal
        "    p.open('a')\n"                       # 13
        "    p.open()\n"                          # read
        "    os.replace(p, p)\n"                  # 15
        "    np.save(p, 1)\n"                     # 16
        "    cp(p, p)\n"                          # 17
        "    os.fdopen(3, 'r+b')\n"               # 18
        "    write_atomic(p, 'x')\n"              # through core.outputs
        "\n\nclass C:\n    def g(self, fig):\n        fig.savefig('a.png')\n")  # 24
    assert file_writes(source, "m.py") == [
        ("m.py", "f", ".write_text", 8), ("m.py", "f", "open", 9), ("m.py", "f", "open", 12),
        ("m.py", "f", ".open", 13), ("m.py", "f", "os.replace", 15), ("m.py", "f", "numpy.save", 16),
        ("m.py", "f", "shutil.copyfile", 17), ("m.py", "f", "os.fdopen", 18), ("m.py", "g", ".savefig", 24)]
