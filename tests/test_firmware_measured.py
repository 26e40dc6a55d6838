"""The firmware of a model that declares its sensors: lib<name>.a holds the estimator, a second
image runs the loop with `<name>_step_measured` on QEMU, its instructions per step are reported
beside the law's, and its outputs equal the host's float build on the same measurements."""

from __future__ import annotations

import dataclasses
import math
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.cli import main
from ibismc_sym.codegen import write_code
from ibismc_sym.model.sensors import EstimatorSpec, Sensors, SignalSensor
from ibismc_sym.pipeline import firmware
from ibismc_sym.targets import firmware as fw

MISSING = [t for t in ("arm-none-eabi-gcc", "qemu-system-arm") if shutil.which(t) is None]
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(bool(MISSING), reason=f"{', '.join(MISSING)} not installed (Debian packages "
                                 "gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm)")]
ENCODERS = (SignalSensor("x", 2.275e-5, 1e-5), SignalSensor("theta", 2 * math.pi / 4096, 0.0))
# Estimator and law in one call, single precision on the FPv4-SP: the aim for Levant's
# differentiator on the cart-pendulum (measured 741 on average, 874 at most).
LEVANT_AIM = 800


@pytest.fixture(scope="module")
def run(cart_synthesis, tmp_path_factory):
    model = dataclasses.replace(cart_synthesis.model, sensors=Sensors(ENCODERS, 0, EstimatorSpec("levant")))
    synthesis = dataclasses.replace(cart_synthesis, model=model)
    folder = tmp_path_factory.mktemp("fw_measured") / "cart_pendulum"
    folder.mkdir()
    write_code(synthesis, folder)
    with warnings.catch_warnings():
        # quantized positions through a sliding-mode differentiator: float and double runs part ways
        warnings.simplefilter("ignore", fw.FloatConditioningWarning)
        return firmware(synthesis, folder)


def test_estimator_and_law_are_counted_beside_the_law(run):
    f, e = run.figures, run.figures["measured"]
    assert run.build.measured_image is not None and run.build.estimator_obj is not None
    assert e["kind"] == "levant" and e["code"] == 0 and e["samples"] == 10001
    assert e["steps_timed"] == 10000  # every sample but the first (init_measured)
    for key in ("instr_mean", "instr_median", "instr_min", "instr_max"):
        assert math.isfinite(e[key]) and e[key] > 0
    # the estimator costs something, and the pair stays within the aim
    assert f["instr_mean"] < e["instr_mean"] <= LEVANT_AIM
    assert 0 < e["estimator_text"] <= 4096 and e["estimator_data"] == 0 and e["estimator_bss"] == 0
    text = run.report.read_text()
    assert "cart_pendulum_step_measured" in text and f"{e['instr_mean']:.0f}" in text
    assert f"{f['instr_mean']:.0f}" in text


def test_outputs_equal_the_host_float_build(run):
    """On the MCU's own trajectory (the same measurements) the host's float build computes the
    same controller: the same status at every sample, u within the libm functions' ulps."""
    e = run.figures["measured"]
    assert e["replay_samples"] == e["samples"]
    assert e["replay_status_equal"] and e["replay_u_rel_diff"] <= 1e-5
    # and the first samples, before a libm ulp reaches an encoder count, are bit for bit the host's
    assert e["first_difference"] is None or e["first_difference"] >= 2
    assert np.all(np.isfinite(run.measured_mcu.u)) and abs(run.measured_mcu.q[-1, 2]) < 0.05  # it stabilized


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_project_builds_the_measured_image(run, tmp_path):
    project = run.build.folder / "firmware"
    build = tmp_path / "build"
    for cmd in (["cmake", "-DCMAKE_TOOLCHAIN_FILE=arm-none-eabi.cmake", "-S", str(project), "-B", str(build)],
                ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=project)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    again = fw.run_qemu(build / "cart_pendulum_pil_measured.elf")
    assert again.code == 0 and len(again.q) == run.figures["measured"]["samples"]


def test_measured_fmu_needs_sensors(tmp_path, capsys):
    model = Path(__file__).resolve().parents[1] / "examples" / "cart_pendulum.yaml"
    assert main(["firmware", str(model), "-o", str(tmp_path), "-q", "--measured"]) == 2
    assert "--measured needs the model's sensors" in capsys.readouterr().err
    assert not (tmp_path / "cart_pendulum").exists()
