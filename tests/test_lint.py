"""The static checks' configuration hides nothing for good: each per-file ignore of ruff in
pyproject.toml is a temporary one, for a layer being rewritten elsewhere, and goes as soon as its
file is clean (`make lint` and .ci/run run `ruff check ibismc_sym tests bench`, `lint-imports` and
`mypy`); mypy skips only the libraries without type hints, and every synthesis parameter is typed."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest
from importlinter.api import read_configuration

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: pytest's own dependency
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
BEING_REWRITTEN = ("ibismc_sym/model/", "ibismc_sym/analysis/")


def per_file_ignores() -> dict[str, list[str]]:
    """ruff's per-file ignores in pyproject.toml.

    Returns
    -------
    dict of str to list of str
        File -> the codes ignored in it.
    """
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    return config["tool"]["ruff"]["lint"].get("per-file-ignores", {})


def ruff_findings(path: str, codes: list[str]) -> list[dict]:
    """ruff's findings of the given codes in one file, with no per-file ignore applied.

    Parameters
    ----------
    path : str
        The file, relative to the repository.
    codes : list of str

    Returns
    -------
    list of dict
        ruff's JSON records.
    """
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "json",
                          "--config", "lint.per-file-ignores = {}", "--select", ",".join(codes), path],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode in (0, 1), run.stderr
    return json.loads(run.stdout)


def test_per_file_ignores_are_only_for_the_layers_being_rewritten():
    assert all(path.startswith(BEING_REWRITTEN) for path in per_file_ignores())


@pytest.mark.parametrize("path,codes", sorted(per_file_ignores().items()))
def test_each_per_file_ignore_still_hides_a_finding(path, codes):
    found = {f["code"] for f in ruff_findings(path, codes)}
    stale = sorted(set(codes) - found)
    assert not stale, f"{path} has no {stale} finding any more: remove it from [tool.ruff.lint.per-file-ignores]"


def test_the_layers_contract_is_configured():
    config = read_configuration(str(ROOT / "pyproject.toml"))
    assert [c["type"] for c in config["contracts_options"]] == ["layers"]


def test_mypy_skips_only_the_untyped_libraries():
    """No global ignore_missing_imports: an override lists the libraries without type hints, none of ours."""
    mypy = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert "ignore_missing_imports" not in mypy and mypy["packages"] == ["ibismc_sym"]
    skipped = [m for o in mypy.get("overrides", []) if o.get("ignore_missing_imports") for m in o["module"]]
    assert skipped and not [m for m in skipped if m.split(".")[0] == "ibismc_sym"], skipped


def test_make_lint_and_ci_run_mypy():
    assert "\t$(VENV)/bin/mypy\n" in (ROOT / "Makefile").read_text()
    assert "\n.venv/bin/mypy\n" in (ROOT / ".ci" / "run").read_text()


def test_every_synthesis_parameter_is_annotated():
    """`synthesis: Synthesis` (core, which may not import it, an object or Any): mypy checks what is read."""
    bare = []
    for path in sorted((ROOT / "ibismc_sym").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                args = [*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs]
                bare += [f"{path.relative_to(ROOT)}:{a.lineno} {node.name}" for a in args
                         if a.arg == "synthesis" and a.annotation is None]
    assert not bare, "synthesis parameters without an annotation: " + ", ".join(bare)
