"""The package's layers hold (docs/architecture.md): no import cycle, each layer imports only from
the layers below it, and every import is at module level but for a short list of lazy ones.

The import graph is grimp's, the one import-linter checks the contract in pyproject.toml on;
grimp reads the source files, so these tests see the working tree as it is.
"""

from __future__ import annotations

import ast
import io
import subprocess
import sys
import tokenize
from pathlib import Path

import grimp
import pytest
from importlinter.api import read_configuration

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "ibismc_sym"


def contract_layers() -> list[str]:
    """The layers of the import-linter contract in pyproject.toml, top to bottom.

    Returns
    -------
    list of str
    """
    config = read_configuration(str(ROOT / "pyproject.toml"))  # import-linter's own reading
    (contract,) = [c for c in config["contracts_options"] if c["type"] == "layers"]
    return list(contract["layers"])


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("ibismc_sym", cache_dir=None)


def import_cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (or a module importing itself).

    Parameters
    ----------
    graph : grimp.ImportGraph

    Returns
    -------
    list of list of str
        Each cycle's modules, sorted.
    """
    edges = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in sorted(graph.modules)}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []
    for start in edges:  # Tarjan's algorithm, iteratively
        if start in index:
            continue
        work = [(start, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = len(index)
                stack.append(node)
                on_stack.add(node)
            for j in range(i, len(edges[node])):
                nxt = edges[node][j]
                if nxt not in index:
                    work.append((node, j + 1))
                    work.append((nxt, 0))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1 or node in edges[node]:
                        cycles.append(sorted(component))
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
    return cycles


def test_no_import_cycle(graph):
    cycles = import_cycles(graph)
    lines = []
    for cycle in cycles:
        chain = graph.find_shortest_chain(cycle[0], cycle[1]) or ()
        back = graph.find_shortest_chain(cycle[1], cycle[0]) or ()
        lines.append(f"  {cycle}, e.g. {' -> '.join((*chain, *back[1:]))}")
    assert not cycles, "import cycles among the package's modules:\n" + "\n".join(lines)


def test_the_cycle_finder_finds_one():
    g = grimp.ImportGraph()
    for m in ("p", "p.a", "p.b", "p.c"):
        g.add_module(m)
    g.add_import(importer="p.a", imported="p.b")
    g.add_import(importer="p.b", imported="p.c")
    assert import_cycles(g) == []
    g.add_import(importer="p.c", imported="p.a")
    assert import_cycles(g) == [["p.a", "p.b", "p.c"]]


def test_the_contract_names_every_layer_of_the_package():
    """A new subpackage or top-level module cannot escape the contract by not being listed."""
    children = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    children |= {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert sorted(f"ibismc_sym.{c}" for c in children) == sorted(contract_layers())
    assert contract_layers()[0] == "ibismc_sym.cli" and contract_layers()[-1] == "ibismc_sym.core"


def test_every_subpackage_is_in_the_wheel():
    """pyproject.toml lists the packages a wheel holds: a subpackage missing there imports from a
    checkout but not from `pip install .` (ibismc_sym.cli once did)."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in PACKAGE.rglob("__init__.py")}
    assert found - listed == set(), f"subpackages missing from pyproject.toml's packages: {sorted(found - listed)}"


def test_the_layers_contract_holds():
    """`lint-imports` (import-linter) on the contract in pyproject.toml, as `make lint` runs it."""
    run = subprocess.run([sys.executable, "-c", "import sys; from importlinter.cli import lint_imports; "
                          "sys.exit(lint_imports(no_cache=True, no_logo=True))"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, f"the layers contract is broken:\n{run.stdout}{run.stderr}"
    assert "1 kept, 0 broken" in run.stdout, run.stdout


# --- every import at module level, but these -----------------------------------------------------

# (file, function) -> the modules it may import inside itself; each entry says why above it.
LAZY_IMPORTS = {
    # the package face's entry points (PEP 562 __getattr__): `import ibismc_sym` stays cheap, and
    # sympy, scipy and casadi load only when one of them is asked for
    ("ibismc_sym/__init__.py", "__getattr__"): {
        "ibismc_sym.model.loading", "ibismc_sym.synthesis.stages", "ibismc_sym.codegen",
        "ibismc_sym.controllers", "ibismc_sym.simulation.closed_loop", "ibismc_sym.pipeline",
        "ibismc_sym.analysis.identification", "ibismc_sym.reports.identify_report",
        "ibismc_sym.analysis.control_systems"},
    # matplotlib's import costs 1-2 s: only the commands that draw pay for it (bench/bench_cli.py)
    ("ibismc_sym/reports/plots.py", "_pyplot"): {"matplotlib", "matplotlib.pyplot"},
    # matplotlib again, with pyplot (see _pyplot): the outcome maps' colour map
    ("ibismc_sym/reports/plots.py", "plot_outcome_maps"): {"matplotlib.colors"},
    # dask.distributed's import costs about 1 s: only a run with --scheduler pays for it
    ("ibismc_sym/simulation/distributed.py", "_client"): {"dask.distributed"},
    ("ibismc_sym/simulation/distributed.py", "run_shards"): {"dask.distributed"},
    # mujoco is an optional extra (ibismc-sym[mujoco]): only `ibismc-synth import` and the MuJoCo closed
    # loop need it, and without it they exit 5 naming the extra
    ("ibismc_sym/model/importers/mujoco_compiled.py", "mujoco_module"): {"mujoco"},
    # python-control is an optional extra (ibismc-sym[control]): only its adapters (StateSpace,
    # NonlinearIOSystem) need it, and without it they raise a ToolError naming the extra
    ("ibismc_sym/analysis/control_systems.py", "_control"): {"control"},
    # pint and its unit registry cost about a second: only a model file or a log that writes a unit pays it
    ("ibismc_sym/model/units.py", "unit_registry"): {"pint"},
    # scipy.signal's import costs 1-1.5 s, more than sympy's: only a model with a Luenberger observer
    # pays for it, not every `ibismc-synth FILE` (bench/plant_suite.py, the import stage)
    ("ibismc_sym/estimators/luenberger.py", "_gain"): {"scipy.signal"},
    # scipy.optimize's import costs 0.5-1 s: the basic command pays it only where it needs a root
    ("ibismc_sym/analysis/tuning/search.py", "tune"): {"scipy.optimize"},
    ("ibismc_sym/analysis/linearization/equilibria.py", "_newton"): {"scipy.optimize"},
    ("ibismc_sym/synthesis/singularities.py", "_roots"): {"scipy.optimize"},
    # and the MJCF importer's equilibrium, only `ibismc-synth import`
    ("ibismc_sym/model/importers/mujoco_compiled.py", "_equilibrium"): {"scipy.optimize"},
    # and the gains' proposal, only where a file gives no gains
    ("ibismc_sym/synthesis/gain_proposal.py", "_matched"): {"scipy.optimize"},
    ("ibismc_sym/synthesis/gain_proposal.py", "_refined"): {"scipy.optimize"},
    # scipy.signal again: only `identify` (its excitation signals, the smoothed first guess) pays for it
    ("ibismc_sym/analysis/identification/excitation.py", "excitation"): {"scipy"},
    ("ibismc_sym/analysis/identification/shooting.py", "initial_nodes"): {"scipy.signal"},
    # scipy.special and scipy.optimize: only a fit of a quantized signal (its noise level) pays for them
    ("ibismc_sym/analysis/identification/quantized.py", "noise_level"): {"scipy.optimize", "scipy.special"},
}


def function_level_imports(path: Path, relative: str) -> list[tuple[str, str, str, int]]:
    """Every import inside a function (or method) of one source file.

    Parameters
    ----------
    path : pathlib.Path
        The file.
    relative : str
        Its name in the results, e.g. "ibismc_sym/reports/plots.py".

    Returns
    -------
    list of (str, str, str, int)
        (file, innermost function, module imported, line) of each.
    """
    found = []

    def visit(node: ast.AST, function: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function
            if function is not None and isinstance(child, ast.Import):
                found.extend((relative, function, a.name, child.lineno) for a in child.names)
            elif function is not None and isinstance(child, ast.ImportFrom):
                module = "." * child.level + (child.module or "")
                found.append((relative, function, module, child.lineno))
            visit(child, name)

    visit(ast.parse(path.read_text(), filename=str(path)), None)
    return found


def comment_lines(source: str) -> set[int]:
    """The lines of a source text that hold a comment.

    Parameters
    ----------
    source : str

    Returns
    -------
    set of int
    """
    return {t.start[0] for t in tokenize.generate_tokens(io.StringIO(source).readline) if t.type == tokenize.COMMENT}


def _all_function_level_imports() -> list[tuple[str, str, str, int]]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += function_level_imports(path, path.relative_to(ROOT).as_posix())
    return found


def test_every_import_is_at_module_level_but_the_lazy_ones():
    found = _all_function_level_imports()
    unexpected = [f"{f}:{line}: import {m} in {fn}()" for f, fn, m, line in found
                  if m not in LAZY_IMPORTS.get((f, fn), ())]
    assert not unexpected, ("imports inside functions (move them to the top of the module, or, if the import is "
                            "costly and most runs never need it, add it to LAZY_IMPORTS with the reason):\n  "
                            + "\n  ".join(unexpected))
    allowed = {(f, fn, m) for (f, fn), modules in LAZY_IMPORTS.items() for m in modules}
    stale = allowed - {(f, fn, m) for f, fn, m, _ in found}
    assert not stale, f"LAZY_IMPORTS entries that no longer exist, remove them: {sorted(stale)}"


def test_each_lazy_import_says_why_where_it_is():
    """A comment on the import's line or the line above, or, before it, in the same function."""
    silent = []
    for f, fn, m, line in _all_function_level_imports():
        path = ROOT / f
        source = path.read_text()
        function = next(n for n in ast.walk(ast.parse(source)) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and n.name == fn and n.lineno <= line <= n.end_lineno)
        if not comment_lines(source) & set(range(function.lineno, line + 1)):
            silent.append(f"{f}:{line}: import {m} in {fn}()")
    assert not silent, "lazy imports without a comment that says why: " + ", ".join(silent)


def test_the_import_finder_finds_them(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("import os\n\n\ndef f():\n    import json\n    from . import sibling\n\n\n"
                      "class C:\n    def g(self):\n        def h():\n            from os import path\n")
    assert function_level_imports(source, "m.py") == [("m.py", "f", "json", 5), ("m.py", "f", ".", 6),
                                                     ("m.py", "h", "os", 12)]
