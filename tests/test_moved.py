"""The names that moved in 0.2 still import from their old homes for one release, each with a
DeprecationWarning naming the new home (ibismc_sym.core.moved), and are the very same objects."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import pytest

import ibismc_sym  # noqa: F401 -- installs the finder of the old modules
from ibismc_sym.core.moved import MOVED

OLD = sorted(MOVED)


@pytest.mark.parametrize("old", OLD)
def test_every_public_name_of_the_new_home_is_served_from_the_old_one(old):
    homes = MOVED[old]
    module = importlib.import_module(old)
    new = importlib.import_module(homes["*"])
    for name in [*getattr(new, "__all__", ()), *(n for n in homes if n != "*")]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = getattr(module, name)
        assert value is getattr(importlib.import_module(homes.get(name, homes["*"])), name)
        assert name in vars(module)  # looked up once, then kept
        assert len(caught) <= 1


def test_an_old_import_warns_once_and_names_the_new_home():
    code = ("import warnings; warnings.simplefilter('always')\n"
            "from ibismc_sym.simulation.baselines import make_baseline\n"
            "from ibismc_sym.controllers import make_baseline as new\n"
            "assert make_baseline is new\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    moved = [line for line in run.stderr.splitlines() if "moved to" in line]
    assert len(moved) == 1 and "ibismc_sym.simulation.baselines.make_baseline moved to ibismc_sym.controllers" \
        in moved[0], run.stderr


def test_no_old_module_is_still_a_file():
    for old in OLD:
        spec = importlib.machinery.PathFinder.find_spec(old.rsplit(".", 1)[-1],
                                                        importlib.import_module(old.rsplit(".", 1)[0]).__path__)
        assert spec is None or old.rsplit(".", 1)[0] in MOVED, f"{old} exists again: take it out of MOVED"


def test_an_unknown_name_of_an_old_module_is_an_attribute_error():
    module = importlib.import_module("ibismc_sym.analysis.fmu")
    with pytest.raises(AttributeError), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        module.no_such_name  # noqa: B018


@pytest.mark.parametrize("name", ["reference_chain", "reference_from_chain", "reference_function", "initial_state",
                                  "domain_checker"])
def test_the_conditions_of_a_run_still_import_from_the_closed_loop(name):
    from ibismc_sym.simulation import closed_loop
    from ibismc_sym.synthesis import conditions

    with pytest.warns(DeprecationWarning, match=f"closed_loop.{name} moved to ibismc_sym.synthesis.conditions"):
        assert getattr(closed_loop, name) is getattr(conditions, name)
