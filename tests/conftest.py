"""Shared fixtures: the cart-pendulum synthesis and its generated code, built once per session.

`pytest --update-golden` rewrites the golden files in tests/golden/ from the current generators.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="rewrite the golden files (tests/golden/) instead of comparing with them")


@pytest.fixture(scope="session", autouse=True)
def _sweep_cache_of_the_session(tmp_path_factory):
    """The sweep cache of the commands the tests run (in process and as subprocesses): a folder of this
    session, never the user's."""
    import os
    folder = tmp_path_factory.mktemp("sweep-cache")
    before = os.environ.get("IBISMC_SWEEP_CACHE")
    os.environ["IBISMC_SWEEP_CACHE"] = str(folder)
    yield folder
    if before is None:
        os.environ.pop("IBISMC_SWEEP_CACHE", None)
    else:
        os.environ["IBISMC_SWEEP_CACHE"] = before


@pytest.fixture(scope="session")
def update_golden(request) -> bool:
    return bool(request.config.getoption("--update-golden"))


@pytest.fixture(scope="session")
def examples():
    """The synthesis of a bundled example by name, each synthesized once per test process."""
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.stages import synthesize
    done: dict = {}

    def get(name: str):
        if name not in done:
            done[name] = synthesize(load_model(str(ROOT / "examples" / f"{name}.yaml")))
        return done[name]
    return get


@pytest.fixture(scope="session")
def cart_synthesis(examples):
    return examples("cart_pendulum")


@pytest.fixture(scope="session")
def sim_cart():
    """tests/models/sim_cart_pendulum.yaml: the paper's benchmark with gains of a seeded search."""
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.stages import synthesize
    return synthesize(load_model(str(ROOT / "tests" / "models" / "sim_cart_pendulum.yaml")))


@pytest.fixture(scope="session")
def cart_expressions(cart_synthesis):
    from ibismc_sym.codegen.law import law_expressions
    return law_expressions(cart_synthesis)


@pytest.fixture(scope="session")
def cart_generated(cart_synthesis, tmp_path_factory) -> Path:
    """A folder with every generated file of the cart-pendulum."""
    from ibismc_sym.codegen import write_code
    folder = tmp_path_factory.mktemp("generated") / "cart_pendulum"
    folder.mkdir()
    write_code(cart_synthesis, folder)
    return folder


@pytest.fixture(scope="session")
def cart_py(cart_generated):
    from ibismc_sym.codegen.pyloader import import_module_from_path
    return import_module_from_path(cart_generated / "cart_pendulum.py")


@pytest.fixture(scope="session")
def cart_c(cart_generated):
    from ibismc_sym.codegen.cloader import load_c_controller
    return load_c_controller(cart_generated, "cart_pendulum")


@pytest.fixture(scope="session")
def cart_c_single(cart_generated):
    from ibismc_sym.codegen.cloader import load_c_controller
    return load_c_controller(cart_generated, "cart_pendulum", single=True)


@pytest.fixture(scope="session")
def cart_casadi(cart_generated):
    from ibismc_sym.codegen.casadi_export import load
    return load(cart_generated / "cart_pendulum.casadi")
