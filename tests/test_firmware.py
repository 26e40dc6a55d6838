"""The controller on an emulated Cortex-M4F (QEMU mps2-an386): the processor-in-the-loop run of
the cart-pendulum against the host, the measurements, the CMake project, and the errors."""

from __future__ import annotations

import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.cli import main
from ibismc_sym.pipeline import firmware
from ibismc_sym.simulation.closed_loop import simulate
from ibismc_sym.targets import firmware as fw
from ibismc_sym.targets.firmware import measurements, toolchain

ROOT = Path(__file__).resolve().parents[1]

MISSING = [t for t in ("arm-none-eabi-gcc", "qemu-system-arm") if shutil.which(t) is None]
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(bool(MISSING), reason=f"{', '.join(MISSING)} not installed (Debian packages "
                                 "gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm)")]

# The MCU and the host build of pil_main.c compute the same IEEE binary32 operations (no FMA on
# either side); newlib's and glibc's sinf/cosf/atanhf differ by an ulp at some arguments, and the
# stable closed loop keeps such differences at a few float ulps of the state (measured 5e-7 over
# the 10 s): 1e-5 is 20 times that and still 100 times below any real disagreement.
TOL_HOST = 1e-5
# Against simulate() with the float controller the plant is in double there: binary32 RK4 rounding
# over 10,000 periods (measured 2.5e-6): the brief's 1e-4.
TOL_SIM = 1e-4


@pytest.fixture(scope="module")
def run(cart_synthesis, cart_generated, tmp_path_factory):
    folder = tmp_path_factory.mktemp("fw") / "cart_pendulum"
    shutil.copytree(cart_generated, folder)
    with warnings.catch_warnings():
        warnings.simplefilter("error", fw.FloatConditioningWarning)  # the cart's float controller is fine
        return firmware(cart_synthesis, folder)


def test_pil_trajectory_matches_the_host(run, cart_synthesis, cart_generated):
    f = run.figures
    assert run.mcu.code == 0 and f["samples"] == 10001  # 10 s at 1 ms, the model's simulation section
    assert f["rel_diff_host"] <= TOL_HOST
    # the first controller outputs and plant periods agree bit for bit: same arithmetic
    assert f["first_difference"] is None or f["first_difference"] >= 2
    # an independent reference: the float C controller on the host in simulate(), plant in double
    from ibismc_sym.codegen.cloader import load_c_controller
    sim = simulate(cart_synthesis, load_c_controller(cart_generated, "cart_pendulum", single=True))
    scale = np.max(np.abs(sim.q), axis=0)
    assert np.all(np.max(np.abs(run.mcu.q - sim.q), axis=0) <= TOL_SIM * scale)
    assert np.max(np.abs(run.mcu.u - sim.u)) <= 1e-2 * np.max(np.abs(sim.u))
    assert abs(run.mcu.q[-1, 2]) < 1e-2 and abs(run.mcu.q[0, 2] - np.pi / 4) < 1e-7  # it stabilized
    # the premise of TOL_HOST: newlib and the host's libm differ by an ulp at most, where they differ
    # log: the controller's own atanh, compiled in where <NAME>_OWN_ATANH is 1 (not the single default)
    assert set(f["libm"]) == {"atanh", "cos", "log", "sin"}
    assert all(r["n"] == fw.LIBM_GRID and r["max_ulp"] <= 1 for r in f["libm"].values())


def test_measurements(run):
    f = run.figures
    # the step carries its own copy of the law (no store and reload of its 16 values): about 4.3 KB at
    # -O2, against 3.5 KB when it called <name>_law, for a fifth fewer instructions per step; and,
    # since every function has one exit (MISRA C:2012 rule 15.5), the slow step its own copy of the
    # update, so that the fast path stays a straight line: 4.7 KB
    assert 0 < f["controller_text"] <= 4864 and f["controller_data"] == 0 and f["controller_bss"] == 0
    assert f["heap_calls"] == [] and set(f["undefined"]) <= {"sinf", "cosf", "atanhf", "tanhf", "fabsf", "sqrtf"}
    assert f["image_text"] > f["controller_linked_text"] > f["controller_text"]
    su = dict((fn, b) for fn, b, _ in f["stack_usage"])
    assert f["stack_path"][0] == "cart_pendulum_step"
    assert f["stack_static"] == sum(su[fn] for fn in f["stack_path"])
    # measured includes the libm calls' frames, so it is at least the step's own frame
    assert su["cart_pendulum_step"] <= f["stack_measured"] <= 2048
    assert 100 < f["instr_min"] <= f["instr_mean"] <= f["instr_max"] <= 1500
    text = run.report.read_text()
    for key in ("controller_text", "stack_measured", "stack_static"):
        assert str(f[key]) in text
    assert f"{f['instr_mean']:.0f}" in text and "icount" in text
    # the observed worst case over hostile inputs: at least the typical step, with its status
    assert f["fuzz_steps"] == 20000 and f["fuzz_instr_median"] <= f["fuzz_instr_max_working"] <= f["fuzz_instr_max"]
    assert f["instr_median"] <= f["fuzz_instr_max"] <= 20000 and f["fuzz_stack"] >= su["cart_pendulum_step"]
    assert f"**{f['fuzz_instr_max']:.0f}**" in text and "observed maximum" in text


def test_instruction_count_does_not_depend_on_the_icount_shift(run):
    # With shift 3 a SysTick count is 5 instructions, with shift 6 0.625: a wrong conversion of
    # counts to instructions would show as a different mean.
    other = fw.run_qemu(run.build.image, icount_shift=3)
    assert np.array_equal(other.q.view(np.uint32), run.mcu.q.view(np.uint32))  # deterministic
    mean3 = float(np.mean(measurements._instructions(other.ticks.astype(float), 3)))
    assert abs(mean3 - run.figures["instr_mean"]) <= 5.0


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_project_with_the_toolchain_file(run, tmp_path):
    project = run.build.folder / "firmware"
    build = tmp_path / "build"
    for cmd in (["cmake", "-DCMAKE_TOOLCHAIN_FILE=arm-none-eabi.cmake", "-S", str(project), "-B", str(build)],
                ["cmake", "--build", str(build)]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=project)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (build / "libcart_pendulum.a").is_file()
    again = fw.run_qemu(build / "cart_pendulum_pil.elf")
    assert np.array_equal(again.q.view(np.uint32), run.mcu.q.view(np.uint32))


def test_missing_emulator_is_a_clear_error(monkeypatch):
    real = shutil.which
    monkeypatch.setattr(toolchain.shutil, "which", lambda n: None if n == "qemu-system-arm" else real(n))
    with pytest.raises(fw.ToolMissingError, match="Debian package qemu-system-arm"):
        fw.check_tools()


def test_conditioning_warning_carries_the_measured_difference(run, cart_synthesis, monkeypatch):
    measured = run.figures["rel_diff_float_double"]
    # independently: the same two host simulations, float and double C controllers
    again = fw.float_vs_double(cart_synthesis, run.build.folder)["rel_diff"]
    assert again == measured and 0 < measured < fw.CONDITIONING_TOLERANCE
    assert fw.warn_conditioning("cart_pendulum", measured) is False
    monkeypatch.setattr(measurements, "CONDITIONING_TOLERANCE", measured / 2)  # where warn_conditioning reads it
    with pytest.warns(fw.FloatConditioningWarning, match=f"by {measured:.3g} "):
        assert fw.warn_conditioning("cart_pendulum", measured) is True


def test_cli_names_the_missing_package(tmp_path, monkeypatch, capsys):
    real = shutil.which
    monkeypatch.setattr(toolchain.shutil, "which", lambda n: None if n == "arm-none-eabi-gcc" else real(n))
    assert main(["firmware", str(ROOT / "examples" / "cart_pendulum.yaml"), "-o", str(tmp_path), "-q"]) == 5
    err = capsys.readouterr().err
    assert "Debian package gcc-arm-none-eabi" in err and "Traceback" not in err


_PLANT_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "plant.h"
int main(int argc, char **argv)
{
    float q[4], ref[5];
    int i;
    (void)argc;
    for (i = 0; i < 4; ++i) q[i] = strtof(argv[1 + i], NULL);
    plant_period(q, strtof(argv[5], NULL), strtof(argv[6], NULL), strtof(argv[7], NULL), atoi(argv[8]));
    plant_reference(strtof(argv[6], NULL), ref);
    for (i = 0; i < 4; ++i) printf("%.9g\n", (double)q[i]);
    for (i = 0; i < 5; ++i) printf("%.9g\n", (double)ref[i]);
    return 0;
}
"""


@pytest.fixture(scope="module")
def tracking_synthesis():
    """The cart with a reference and a disturbance that depend on t: plant.c's time paths."""
    from ibismc_sym.model.loading import load_model_text
    from ibismc_sym.synthesis.stages import synthesize
    text = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
    text = text.replace("reference: {x: 0}", "reference: {x: 0.1*sin(2*t)}")
    text = text.replace("disturbance: {theta: x1 + 3*sin(x3)}", "disturbance: {theta: x1 + 3*sin(x3) + cos(5*t)}")
    assert "sin(2*t)" in text and "cos(5*t)" in text
    return synthesize(load_model_text(text))


@pytest.mark.skipif(shutil.which("cc") is None, reason="no host C compiler (cc)")
def test_float_plant_and_reference_match_the_double_ones(tracking_synthesis, tmp_path):
    from ibismc_sym.codegen import write_code
    from ibismc_sym.simulation.plant import Plant
    from ibismc_sym.synthesis.conditions import reference_function
    s = tracking_synthesis
    folder = tmp_path / s.model.name
    folder.mkdir()
    write_code(s, folder)
    project = fw.write_project(s, folder)
    (project / "t.c").write_text(_PLANT_MAIN)
    exe = tmp_path / "plant"
    subprocess.run(["cc", "-O2", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    str(project / "t.c"), str(project / "plant.c"), "-lm", "-o", str(exe)], check=True)
    plant, ref_fn = Plant(s, substeps=4), reference_function(s)
    assert not ref_fn.constant
    for q, u, t in (((0.2, -0.1, 0.7, 0.3), 3.0, 1.25), ((-0.05, 0.4, -0.2, -1.1), -20.0, 7.5)):
        h = 1e-3
        args = [repr(v) for v in (*q, u, t, h)] + ["4"]
        out = [float(v) for v in subprocess.run([str(exe), *args], capture_output=True, text=True,
                                                check=True).stdout.split()]
        want = plant.period(tuple(np.float32(q).astype(float)), float(np.float32(u)), float(np.float32(t)), h)
        # float RK4 against double: a few ulps of each coordinate, and of the step's change
        assert np.allclose(out[:4], want, rtol=1e-6, atol=1e-6)
        assert np.allclose(out[4:], ref_fn(float(np.float32(t))), rtol=1e-5, atol=1e-6)
