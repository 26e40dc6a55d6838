"""The whole processor-in-the-loop run: write the project, build it, run it on the emulated MCU
and on the host, compare and measure (firmware.md is `ibismc_sym.reports.firmware_report`'s)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ibismc_sym.synthesis.stages import Synthesis
from ibismc_sym.targets.firmware.building import FirmwareBuild, build
from ibismc_sym.targets.firmware.measurements import (
    CONDITIONING_TOLERANCE,
    SYSTICK_HZ,
    _agreement,
    measure,
    measure_measured,
    warn_conditioning,
)
from ibismc_sym.targets.firmware.project import libm_functions, write_project
from ibismc_sym.targets.firmware.runs import ICOUNT_SHIFT, PilRun, libm_agreement, run_host, run_qemu
from ibismc_sym.targets.firmware.swing_up import measure_swing_up, run_swing_up_host, run_swing_up_qemu
from ibismc_sym.targets.firmware.toolchain import CPU_FLAGS, OPT_FLAGS, check_tools

__all__ = ["FirmwareResult", "RUN_STATUS", "run_firmware"]

# The code of the closed loop's end line (templates/firmware/pil_main.c.j2, PilRun.code), in words.
RUN_STATUS = {0: "completed", 1: "diverged", 2: "left the domain", 3: "controller fault"}


@dataclass
class FirmwareResult:
    """What `run_firmware` built, ran and measured.

    Parameters
    ----------
    build : FirmwareBuild
    mcu : PilRun
        The run on the emulated Cortex-M4F.
    host : PilRun
        The same loop built for the host.
    figures : dict
        The measurements (instructions, cycles, memory, agreement) by name; where the model
        declares its sensors, ``measured`` holds those of the loop that reads them
        (`measure_measured`), else it is None; where the model has `design.swing_up`,
        ``swing_up`` holds those of the whole loop from hanging (`measure_swing_up`), else None.
    report : Path or None
        folder/firmware.md, once written (`ibismc_sym.pipeline.firmware`,
        `ibismc_sym.reports.firmware_report.write_firmware_report`); None before.
    measured_mcu, measured_host : PilRun or None
        The runs of the loop that reads its sensors, on the emulated MCU and on the host.
    """

    build: FirmwareBuild
    mcu: PilRun
    host: PilRun
    figures: dict
    report: Path | None = None
    measured_mcu: PilRun | None = None
    measured_host: PilRun | None = None

    @property
    def status(self) -> str:
        """How the run on the emulated MCU ended, in words (`RUN_STATUS`).

        Returns
        -------
        str
        """
        return RUN_STATUS[self.mcu.code]

    @property
    def setup(self) -> dict:
        """How the controller was built and its run measured: what firmware.md states beside the figures.

        Returns
        -------
        dict
            ``cpu_flags``, ``opt_flags`` (str), ``icount_shift`` (QEMU's -icount shift), ``systick_hz``
            (the SysTick's clock) and ``conditioning_tolerance`` (float against double).
        """
        return {"cpu_flags": " ".join(CPU_FLAGS), "opt_flags": " ".join(OPT_FLAGS), "icount_shift": ICOUNT_SHIFT,
                "systick_hz": SYSTICK_HZ, "conditioning_tolerance": CONDITIONING_TOLERANCE}


def run_firmware(synthesis: Synthesis, folder: Path) -> FirmwareResult:
    """Build, run on the emulated Cortex-M4F and on the host, compare and measure.

    Parameters
    ----------
    synthesis : Synthesis
        The synthesized controller.
    folder : Path
        OUTDIR/<name>, where the generated code is (`ibismc_sym.codegen.write_code`).

    Returns
    -------
    FirmwareResult
        Its `report` is None: `ibismc_sym.reports.firmware_report` writes firmware.md.

    Raises
    ------
    ToolMissingError
        A cross tool or the emulator is not installed.
    FirmwareError
        Building or running failed.

    Warns
    -----
    FloatConditioningWarning
        The float controller departs from the double one by more than CONDITIONING_TOLERANCE.
    """
    tools = check_tools()
    folder = Path(folder)
    name = synthesis.model.name
    write_project(synthesis, folder)
    fb = build(folder, name)
    mcu = run_qemu(fb.image, qemu=tools["qemu-system-arm"])
    host = run_host(folder, name)
    figures = {**measure(fb, mcu), **_agreement(synthesis, folder, mcu, host), "code": mcu.code,
               "libm": libm_agreement(fb, libm_functions(synthesis)), "measured": None, "swing_up": None}
    if fb.swing_up_image is not None:  # design.swing_up: the supervisor, from hanging to upright
        su = run_swing_up_qemu(fb, qemu=tools["qemu-system-arm"])
        figures["swing_up"] = measure_swing_up(fb, su, run_swing_up_host(folder, name),
                                               run_swing_up_host(folder, name, replay=su),
                                               float(synthesis.model.simulation.controller_period))
    measured_mcu = measured_host = None
    sensors = synthesis.model.sensors
    if fb.measured_image is not None and sensors is not None:  # the model's sensors: estimator and law together
        measured_mcu = run_qemu(fb.measured_image, qemu=tools["qemu-system-arm"])
        measured_host = run_host(folder, name, measured=True)
        replay = run_host(folder, name, measured=True, replay=measured_mcu)
        figures["measured"] = measure_measured(fb, measured_mcu, measured_host, replay,
                                               sensors.estimator.kind)
        figures["measured"]["status"] = RUN_STATUS[measured_mcu.code]
    warn_conditioning(name, figures["rel_diff_float_double"])
    return FirmwareResult(build=fb, mcu=mcu, host=host, figures=figures, measured_mcu=measured_mcu,
                          measured_host=measured_host)
