"""Each kind is declared once and has everything it needs: a registry per kind (estimators today),
and for every registered kind its schema in the model file, its templates, its test and its doc entry.

These tests are what "adding a kind touches only its own files" rests on: a kind that forgot one
of its parts fails here, by name, and no other list needs extending.
"""

from __future__ import annotations

import re
from pathlib import Path

import jinja2
import numpy as np
import pytest

from ibismc_sym import controllers, estimators, targets
from ibismc_sym.controllers.base import Controller
from ibismc_sym.core.templating import environment
from ibismc_sym.model.schema import EstimatorSection
from ibismc_sym.simulation import engine_spec
from ibismc_sym.simulation.closed_loop import simulate

ROOT = Path(__file__).resolve().parent.parent
KINDS = list(estimators.NAMES)


def test_the_estimator_registry_finds_every_kind_module():
    modules = {p.stem for p in (ROOT / "ibismc_sym" / "estimators").glob("*.py")}
    declared = {m for m in modules if re.search(r"^KIND = EstimatorKind\(",
                                                (ROOT / "ibismc_sym" / "estimators" / f"{m}.py").read_text(), re.M)}
    assert declared == set(KINDS)
    assert [estimators.kind(k).rank for k in KINDS] == sorted(estimators.kind(k).rank for k in KINDS)


@pytest.mark.parametrize("name", KINDS)
def test_each_estimator_kind_has_its_schema(name):
    kind = estimators.kind(name)
    for setting in kind.settings:
        assert setting.name in EstimatorSection.model_fields, f"{name}.{setting.name} is not in the schema"
    assert name in EstimatorSection.__doc__


@pytest.mark.parametrize("name", KINDS)
@pytest.mark.parametrize("language", ["c", "py"])
def test_each_estimator_kind_has_its_templates(name, language):
    """templates/estimator/<template>.<language>.j2 defines the macros estimator.<language>.j2 calls."""
    kind = estimators.kind(name)
    path = f"estimator/{kind.template}.{language}.j2"
    source = environment().loader.get_source(environment(), path)[0]
    parsed = environment().parse(source)
    macros = {m.name for m in parsed.find_all(jinja2.nodes.Macro)}
    assert {"start", "hold", "update"} <= macros, f"{path} lacks {sorted({'start', 'hold', 'update'} - macros)}"
    if language == "c":
        assigned = {t.name for a in parsed.find_all(jinja2.nodes.Assign) for t in a.find_all(jinja2.nodes.Name)}
        assert {"hold_doc", "checks_estimate", "compensates_delay"} <= assigned


@pytest.mark.parametrize("name", KINDS)
def test_each_estimator_kind_has_its_test(name):
    path = ROOT / "tests" / f"test_estimator_{name}.py"
    assert path.is_file(), f"{path.name} is missing"
    assert re.search(r"^def test_", path.read_text(), re.M) and f'"{name}"' in path.read_text()


@pytest.mark.parametrize("name", KINDS)
def test_each_estimator_kind_has_its_doc_entry(name):
    text = (ROOT / "docs" / "estimators.md").read_text()
    assert re.search(rf"^## {re.escape(name)}$", text, re.M), f"docs/estimators.md has no section for {name}"
    for setting in estimators.kind(name).settings:
        section = text.split(f"## {name}\n", 1)[1].split("\n## ", 1)[0]
        assert f"`{setting.name}" in section, f"docs/estimators.md's {name} does not describe {setting.name}"


# --- the controllers ------------------------------------------------------------------------

CONTROLLERS = list(controllers.NAMES)


def test_the_controller_registry_finds_every_kind_module():
    declared = set()
    for path in (ROOT / "ibismc_sym" / "controllers").glob("*.py"):
        found = re.findall(r'ControllerKind\(\s*name="([^"]+)"|baseline_kind\("([^"]+)"', path.read_text())
        declared |= {a or b for a, b in found}
    assert declared == set(CONTROLLERS)
    assert controllers.NAMES[0] == "ibismc" and "ibismc" not in controllers.BASELINE_NAMES
    assert set(controllers.DEFAULT_COMPARE) <= set(controllers.BASELINE_NAMES)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_each_controller_kind_has_its_doc_entry(name):
    text = (ROOT / "docs" / "controllers.md").read_text()
    assert re.search(rf"^## {re.escape(name)}$", text, re.M), f"docs/controllers.md has no section for {name}"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_each_controller_kind_runs_the_closed_loop(cart_synthesis, name):
    """Built by the one make_controller, it keeps the Controller protocol for 0.3 s of the benchmark."""
    kind = controllers.kind(name)
    ctrl = controllers.make_controller(cart_synthesis, "python", kind=name)
    assert isinstance(ctrl, Controller)
    res = simulate(cart_synthesis, ctrl, duration=0.3, period=ctrl.period if kind.own_period else None)
    assert res.ok, res.message
    assert np.all(np.isfinite(res.u)) and np.max(np.abs(res.u)) > 0
    if kind.details is not None:
        assert kind.details(cart_synthesis, ctrl, res.t, res.q)
    if kind.engine_code is not None:
        assert name in engine_spec.CONTROLLERS
        code = kind.engine_code(cart_synthesis)
        assert f"{code.prefix}.c" in code.c_files and "def step_arrays" in code.python


# --- the targets ----------------------------------------------------------------------------

TARGETS = list(targets.NAMES)


def test_the_target_registry_finds_every_target():
    declared = set()
    for path in (ROOT / "ibismc_sym" / "targets").rglob("*.py"):
        declared |= set(re.findall(r'^TARGET = Target\(name="([^"]+)"', path.read_text(), re.M))
    assert declared == set(TARGETS) and TARGETS == ["firmware", "fmu"]


@pytest.mark.parametrize("name", TARGETS)
def test_each_target_has_its_doc_entry_and_test(name):
    text = (ROOT / "docs" / "targets.md").read_text()
    assert re.search(rf"^## {re.escape(name)}$", text, re.M), f"docs/targets.md has no section for {name}"
    assert (ROOT / "tests" / f"test_{name}.py").is_file()
    for option in targets.target(name).options:
        assert f"--{option.name}" in text
