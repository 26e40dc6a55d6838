"""docs/workflows.md's sequence from an MJCF to a settled pendulum, with MuJoCo as the plant: import,
tune, synthesize, then the generated controller runs against MuJoCo's own RK4 integration at
1 kHz (not the tool's plant), beside the LQR baseline."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.cli import main

ROOT = Path(__file__).resolve().parents[1]
XML = ROOT / "examples" / "mujoco" / "cart_pole.xml"


@pytest.fixture(scope="module")
def synthesis():
    pytest.importorskip("mujoco")
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.stages import synthesize
    return synthesize(load_model(ROOT / "examples" / "mujoco" / "cart_pole_tuned.yaml"))


def test_the_shipped_files_are_the_import_and_its_tuning(tmp_path):
    pytest.importorskip("mujoco")
    from ibismc_sym.model.importers.mjcf import import_mjcf
    def unversioned(text: str) -> list[str]:  # the header names the mujoco version it was written with
        return [line for line in text.splitlines() if not line.startswith("# Written by")]
    shipped = (ROOT / "examples" / "mujoco" / "cart_pole.yaml").read_text()
    assert unversioned(import_mjcf(XML)) == unversioned(shipped)
    tuned = (ROOT / "examples" / "mujoco" / "cart_pole_tuned.yaml").read_text()
    assert "mechanics:" in tuned and "gains:" in tuned


@pytest.mark.slow
def test_generated_controller_settles_the_mujoco_cart_pole(synthesis):
    from ibismc_sym.controllers import make_controller as make
    from ibismc_sym.controllers.ibismc import make_controller
    from ibismc_sym.simulation.mujoco import MujocoPlant, run_in_mujoco
    m = synthesis.model
    plant = MujocoPlant(XML, m.unactuated.name, m.actuated.name)
    assert plant.model.opt.timestep == 0.001
    q0 = tuple(m.simulation.initial[n] for n in m.state_names)
    run = run_in_mujoco(plant, make_controller(synthesis, backend="python"), q0, 8.0)
    assert run.settled, run
    assert run.peak_u <= m.input_limit
    lqr = run_in_mujoco(plant, make(synthesis, "python", kind="lqr"), q0, 8.0)
    assert lqr.settled, lqr


@pytest.mark.slow
def test_region_of_attraction_in_mujoco_beside_lqr(synthesis):
    from ibismc_sym.analysis.mujoco_roa import region_of_attraction
    maps = region_of_attraction(synthesis, XML, [-0.3, 0.3], [-0.4, 0.4], duration=8.0, backend="python")
    assert maps["ibismc"].shape == maps["lqr"].shape == (2, 2)
    assert maps["ibismc"].all()


@pytest.mark.slow
def test_import_then_tune_then_synthesize_from_the_command_line(tmp_path):
    pytest.importorskip("mujoco")
    model = tmp_path / "cart_pole.yaml"
    assert main(["import", str(XML), "-o", str(model), "-q"]) == 0
    os.environ.setdefault("IBISMC_SYMBOLIC_BUDGET_S", "120")
    assert main(["tune", str(model), "--budget", "5", "-o", str(tmp_path / "out"), "-q"]) == 0
    tuned = tmp_path / "out" / "cart_pole" / "tuned.yaml"
    assert "mechanics:" in tuned.read_text()
    assert main([str(tuned), "-o", str(tmp_path / "out"), "--no-simulate", "-q", "--backend", "python"]) == 0
    assert (tmp_path / "out" / "cart_pole" / "cart_pole.py").exists()


def test_a_slower_controller_holds_u_over_mujocos_own_steps():
    """period 10 ms on a 1 ms timestep: one step is ten MuJoCo steps with ctrl held, as MuJoCo's own loop."""
    mujoco = pytest.importorskip("mujoco")
    from ibismc_sym.core.errors import UsageError
    from ibismc_sym.simulation.mujoco import MujocoPlant
    plant = MujocoPlant(XML, "x", "theta", period=0.01, timestep=0.001)
    assert (plant.substeps, plant.model.opt.timestep) == (10, 0.001)
    plant.reset((0.1, 0.0, 0.2, 0.0))
    plant.step(7.0)
    model = mujoco.MjModel.from_xml_path(str(XML))
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    data = mujoco.MjData(model)
    data.qpos[:] = (0.1, 0.2)
    data.ctrl[0] = 7.0
    for _ in range(10):
        mujoco.mj_step(model, data)
    assert plant.state() == pytest.approx((data.qpos[0], data.qvel[0], data.qpos[1], data.qvel[1]), abs=1e-12)
    assert plant.state()[1] > 0.02  # ten steps of push, not one
    with pytest.raises(UsageError, match="whole number"):
        MujocoPlant(XML, "x", "theta", period=0.0025, timestep=0.001)


def test_the_domain_grid_spans_the_rail_and_the_pole_short_of_horizontal(synthesis):
    from ibismc_sym.analysis.mujoco_roa import domain_grid
    p1, p2 = domain_grid(synthesis, 9, 11)
    assert len(p1) == 9 and len(p2) == 11
    assert (p1[0], p1[-1]) == pytest.approx((-0.98 * 2.0, 0.98 * 2.0))  # the MJCF's range="-2 2" on x
    lo, hi = synthesis.domain.limits["theta"]
    assert (p2[0], p2[-1]) == pytest.approx((0.98 * lo, 0.98 * hi))
    assert 1.45 < p2[-1] < 0.98 * 3.14159 / 2  # short of the horizontal pole, where the input loses theta
    assert np.allclose(np.diff(p1), p1[1] - p1[0]) and np.allclose(np.diff(p2), p2[1] - p2[0])


def test_a_run_says_when_mujocos_end_stop_acted():
    """The rail's range="-2 2" is MuJoCo's, not the model's: a cart pushed into it is flagged, one short of it not."""
    pytest.importorskip("mujoco")
    from ibismc_sym.simulation.mujoco import MujocoPlant, run_in_mujoco

    class Push:
        def __init__(self, u):
            self.u = u

        def reset(self, q):
            return 0

        def step(self, q, ref, dt):
            return self.u
    plant = MujocoPlant(XML, "x", "theta")
    assert plant.ranges == (pytest.approx((-2.0, 2.0)), None)
    assert run_in_mujoco(plant, Push(50.0), (1.8, 0.0, 0.0, 0.0), 0.5).beyond_range
    assert not run_in_mujoco(plant, Push(50.0), (-1.8, 0.0, 0.0, 0.0), 0.5).beyond_range  # 0.5 s of 50 N: < 2 m
    assert not run_in_mujoco(plant, Push(-5.0), (1.8, 0.0, 0.0, 0.0), 0.5).beyond_range
