"""The FMU of a model with design.swing_up runs the supervisor: through FMPy, with the plant in
Python, it swings up from hanging and catches, and its u is the host C supervisor's at every sample."""

from __future__ import annotations

import math
import shutil
import zipfile

import numpy as np
import pytest
from swing_up_support import REGION, write_code

fmpy = pytest.importorskip("fmpy", reason="FMPy is not installed (pip install -e '.[test]')")

from fmpy import read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from ibismc_sym.controllers.supervisor import wrap  # noqa: E402
from ibismc_sym.controllers.supervisor_c import CSupervisor  # noqa: E402
from ibismc_sym.core import interface  # noqa: E402
from ibismc_sym.simulation.plant import Plant  # noqa: E402
from ibismc_sym.synthesis.conditions import reference_function  # noqa: E402
from ibismc_sym.synthesis.swing_up import swing_up_law  # noqa: E402
from ibismc_sym.targets.fmu import FmuError, build_fmu  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="no host C compiler (cc)")


@pytest.fixture(scope="module")
def synthesis(examples):
    return examples("cart_pendulum_swing_up")



@pytest.fixture(scope="module")
def fmu_file(synthesis, tmp_path_factory):
    return build_fmu(synthesis, write_code(synthesis, tmp_path_factory.mktemp("sfmu") / synthesis.model.name))


def test_the_supervised_fmu_validates_and_declares_the_supervisor(fmu_file, synthesis):
    assert validate_fmu(str(fmu_file)) == []
    md = read_model_description(str(fmu_file))
    by = {v.name: v for v in md.modelVariables}
    assert {n: by[n].causality for n in ("u", "energy", "mode", "sup_flags", "status")} == dict.fromkeys(
        ("u", "energy", "mode", "sup_flags", "status"), "output")
    assert "U" not in by and by["mode"].type == "Integer"
    law = swing_up_law(synthesis.model)
    assert float(by["sup_gain"].start) == law.gain and float(by["sup_enter3"].start) == REGION.enter[2]
    assert by["sup_leave4"].causality == "parameter" and by["sup_leave4"].variability == "tunable"
    with zipfile.ZipFile(fmu_file) as z:
        assert f"sources/{synthesis.model.name}_supervisor.c" in z.namelist()


def test_a_swing_up_model_without_its_supervisor_is_refused(synthesis, tmp_path):
    with pytest.raises(FmuError, match="supervisor"):
        build_fmu(synthesis, write_code(synthesis, tmp_path / synthesis.model.name, supervisor=False))


@pytest.mark.slow
def test_fmu_swings_up_and_its_u_is_the_host_c(fmu_file, synthesis, tmp_path):
    md = read_model_description(str(fmu_file))
    zipfile.ZipFile(fmu_file).extractall(tmp_path / "u")
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(tmp_path / "u"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="sup")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    qvr, rvr = [vr[k] for k in ("x", "dx", "theta", "dtheta")], [vr[f"r{i}"] for i in range(5)]
    plant = Plant(synthesis, with_disturbance=False)
    ref_fn = reference_function(synthesis)
    host = CSupervisor(synthesis, swing_up_law(synthesis.model), REGION)
    h = synthesis.model.simulation.controller_period
    q = [0.0, 0.0, math.pi, 0.0]  # hanging at rest
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal(qvr + rvr, q + list(ref_fn(0.0)))
    fmu.exitInitializationMode()
    rows = []
    for k in range(9000):  # 9 s: the hand-over comes at 5.56 s
        t = k * h
        fmu.setReal(qvr + rvr, list(q) + list(ref_fn(t)))
        before = fmu.getReal([vr["u"]])[0]
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        u = fmu.getReal([vr["u"]])[0]
        mode, flags = fmu.getInteger([vr["mode"], vr["sup_flags"]])
        rows.append((before, u, mode, flags, host.step(q, ref_fn(t), h), host.mode, host.flags))
        q = list(plant.period(q, u, t, h))
        q[2] = wrap(q[2])
    fmu.terminate()
    fmu.freeInstance()
    before, u, mode, flags, u_c, mode_c, flags_c = (np.array(c) for c in zip(*rows))
    assert np.array_equal(before, u)  # the output at t_k does not depend on reading it before or after the step
    assert np.max(np.abs(u - u_c)) <= 1e-12 and np.array_equal(mode, mode_c) and np.array_equal(flags, flags_c)
    overs = np.flatnonzero(flags & int(interface.SupervisorFlag.HANDED_OVER))
    assert len(overs) == 1 and 5.0 < overs[0] * h < 6.5 and mode[-1] == interface.SUP_BALANCE
    assert abs(q[2]) < 0.05 and mode[0] == interface.SUP_SWING
