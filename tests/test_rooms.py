"""What each room may hold, beyond the layers' order (tests/test_layers.py): the reports format
results and run nothing.

The analyses (ibismc_sym.analysis) and the targets run the closed loops, the batches, the
cluster, the controllers and the builds; a report module takes their results and renders them.
The import graph is grimp's, without the imports made only for type checking (a report may name
a result's type in its annotations).
"""

from __future__ import annotations

import ast
from pathlib import Path

import grimp
import pytest

REPORTS = "ibismc_sym.reports"
# What runs: the controllers, every part of the simulation but its metrics (pure functions of a
# run's record: the settling rule, Table 1's measures) and the deployment targets.  A report may
# read the controllers' registry (the package itself: each kind's title, label and line style).
ENGINES = ("ibismc_sym.controllers", "ibismc_sym.simulation", "ibismc_sym.targets")
NOT_ENGINES = {"ibismc_sym.controllers", "ibismc_sym.simulation", "ibismc_sym.simulation.metrics"}


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("ibismc_sym", cache_dir=None, exclude_type_checking_imports=True)


def engine_imports(graph, package: str = REPORTS) -> list[str]:
    """Each import of an engine by a module of `package`, as "importer -> imported".

    Parameters
    ----------
    graph : grimp.ImportGraph
    package : str, optional

    Returns
    -------
    list of str
        Sorted.
    """
    modules = {package} | set(graph.find_descendants(package))
    found = []
    for importer in sorted(modules):
        for imported in graph.find_modules_directly_imported_by(importer):
            engine = any(imported == e or imported.startswith(e + ".") for e in ENGINES)
            if engine and imported not in NOT_ENGINES:
                found.append(f"{importer} -> {imported}")
    return sorted(found)


def test_the_reports_import_no_engine(graph):
    found = engine_imports(graph)
    assert not found, ("a report module imports what runs (compute in ibismc_sym.analysis or a target, pass the "
                       "result to the report; a type for annotations goes under TYPE_CHECKING):\n  "
                       + "\n  ".join(found))


def test_the_engine_finder_finds_one():
    g = grimp.ImportGraph()
    for m in ("ibismc_sym", "ibismc_sym.reports", "ibismc_sym.reports.a", "ibismc_sym.simulation",
              "ibismc_sym.simulation.metrics", "ibismc_sym.simulation.batch", "ibismc_sym.analysis",
              "ibismc_sym.controllers", "ibismc_sym.controllers.nmpc"):
        g.add_module(m)
    g.add_import(importer="ibismc_sym.reports.a", imported="ibismc_sym.simulation.metrics")
    g.add_import(importer="ibismc_sym.reports.a", imported="ibismc_sym.analysis")
    g.add_import(importer="ibismc_sym.analysis", imported="ibismc_sym.simulation.batch")  # not a report
    assert engine_imports(g) == []
    g.add_import(importer="ibismc_sym.reports.a", imported="ibismc_sym.simulation.batch")
    g.add_import(importer="ibismc_sym.reports", imported="ibismc_sym.controllers.nmpc")
    assert engine_imports(g) == ["ibismc_sym.reports -> ibismc_sym.controllers.nmpc",
                                 "ibismc_sym.reports.a -> ibismc_sym.simulation.batch"]


# --- one source for the C interface: no regular expression reads generated code ----------------

# The package's regular expressions, each with what it reads; none reads code the tool generated
# (the FMU, the firmware and the bindings take the interface from ibismc_sym.core.interface and
# the code generators' own objects).
REGEX_USES = {
    "ibismc_sym/model/names.py": "a name the model file gives",
    "ibismc_sym/model/yaml_reader.py": "YAML 1.1's scalar forms",
    "ibismc_sym/model/importers/mujoco_compiled.py": "MJCF names made identifiers",
    "ibismc_sym/core/escaping.py": "Markdown's special characters",
    "ibismc_sym/targets/firmware/measurements.py": "gcc's -fcallgraph-info output (the stack bound)",
    "ibismc_sym/analysis/identification/logs.py": "a logged run's CSV header (a signal and its unit)",
    "ibismc_sym/reports/identify_report.py": "a run's name made a file name",
    "ibismc_sym/model/units.py": "a number and its unit as the model file writes them (`20 deg`)",
    "ibismc_sym/cli/tune_command.py": "the --grid option's N1xN2",
    "ibismc_sym/simulation/sweep_cache.py": "a model's name made a folder name of the sweep cache",
    "ibismc_sym/model/located.py": "the keys of the synthesis's own messages (`dynamics.M12: ...`)",
}


def regex_users(root) -> set[str]:
    """The package's modules that call the re module's search, match, findall, finditer, sub or compile.

    Parameters
    ----------
    root : pathlib.Path
        The checkout.

    Returns
    -------
    set of str
        Their paths relative to `root`.
    """
    found = set()
    for path in sorted((root / "ibismc_sym").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "re"
                    and node.attr in ("search", "match", "fullmatch", "findall", "finditer", "sub", "compile")):
                found.add(path.relative_to(root).as_posix())
    return found


def test_no_regular_expression_reads_generated_code():
    root = Path(__file__).resolve().parent.parent
    users = regex_users(root)
    assert users <= set(REGEX_USES), f"regular expressions in {sorted(users - set(REGEX_USES))}: read the " \
                                     "interface (ibismc_sym.core.interface, the code generators' objects) instead"
    assert set(REGEX_USES) <= users, f"stale entries: {sorted(set(REGEX_USES) - users)}"
