"""The whole loop from hanging on the emulated Cortex-M4F: the firmware of a model with
design.swing_up links the supervisor, swings up and catches on QEMU, and its u is the host C's."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from swing_up_support import write_code

from ibismc_sym.codegen.law import law_expressions
from ibismc_sym.core import interface
from ibismc_sym.targets.firmware import build, write_project
from ibismc_sym.targets.firmware.project import SWING_UP_DURATION, has_swing_up
from ibismc_sym.targets.firmware.swing_up import measure_swing_up, run_swing_up_host, run_swing_up_qemu

MISSING = [t for t in ("arm-none-eabi-gcc", "qemu-system-arm", "cc") if shutil.which(t) is None]


@pytest.fixture(scope="module")
def synthesis(examples):
    return examples("cart_pendulum_swing_up")



def test_the_supervisor_goes_in_only_with_the_section_and_its_code(synthesis, cart_synthesis, tmp_path):
    bare = write_code(synthesis, tmp_path / "a", supervisor=False)
    assert not has_swing_up(synthesis, bare)  # the law's code alone (as the MISRA gate writes it)
    assert "PIL_SWING_UP" not in (write_project(synthesis, bare) / "pil_main.c").read_text()
    assert has_swing_up(synthesis, write_code(synthesis, tmp_path / "b"))
    write_code(synthesis, tmp_path / "c")
    assert not has_swing_up(cart_synthesis, tmp_path / "c")  # no design.swing_up: no supervisor wanted


@pytest.mark.slow
@pytest.mark.skipif(bool(MISSING), reason=f"{', '.join(MISSING)} not installed")
def test_firmware_swings_up_and_its_u_is_the_host_c(synthesis, tmp_path):
    name = synthesis.model.name
    folder = write_code(synthesis, tmp_path / name)
    project = write_project(synthesis, folder)
    assert "PIL_SWING_UP" in (project / "pil_main.c").read_text()
    assert f"../{name}_supervisor.c" in (project / "CMakeLists.txt").read_text()
    fb = build(folder, name)
    mcu = run_swing_up_qemu(fb)
    f = measure_swing_up(fb, mcu, run_swing_up_host(folder, name), run_swing_up_host(folder, name, replay=mcu),
                         synthesis.model.simulation.controller_period)
    # the whole loop on the MCU: from hanging (mode swing, |q_p| = pi) to balancing at the upright
    assert f["code"] == 0 and f["samples"] == round(SWING_UP_DURATION / 1e-3) + 1
    assert mcu.mode[0] == interface.SUP_SWING and abs(abs(mcu.q[0, 2]) - np.pi) < 1e-6
    assert f["hand_overs"] == 1 and f["fall_backs"] == 0 and mcu.mode[-1] == interface.SUP_BALANCE
    assert 5.0 < f["upright_s"] < 6.5 and abs(mcu.q[-1, 2]) < 0.05  # double's hand-over: 5.56 s
    # the host's C supervisor fed the MCU's states gives the MCU's u, mode and flags: the same binary32
    # arithmetic, but for newlib's and glibc's sinf/cosf, an ulp apart at some arguments
    assert f["modes_equal"] and f["flags_equal"]
    # where sigma sits within an ulp of 0 while balancing, that ulp flips the switching term
    # kappa4 kappa5 sgn(sigma) of U: those samples differ by one or two of its steps (1.5 % of them,
    # 0.0165 N at most, measured); every other sample within 1e-5 of the largest |u|
    d = dict(zip(law_expressions(synthesis).flat_param_names, law_expressions(synthesis).flat_param_defaults))
    step = float(d["kappa4"]) * float(d["kappa5"])
    assert f["replay_max_abs_du"] <= 4.0 * step and f["replay_u_bit_identical"] >= 0.5 * f["samples"]
    # and the host's own loop: bit for bit until the first such ulp, the same catch after it
    assert f["u_bit_identical"] >= 100 and f["host_samples"] == f["samples"]
    assert f["supervisor_data"] == f["supervisor_bss"] == 0 and 0 < f["supervisor_text"] <= 2048
    assert 0 < f["instr_swing"]["max"] < f["instr_balance"]["max"] <= 4000
