"""The controller in firmware: a bare-metal Cortex-M4F image run in QEMU (processor in the loop).

    result = run_firmware(synthesis, folder)      # folder = OUTDIR/<name>, with the generated C in it

writes `folder/firmware/` (startup code, linker script, plant, closed-loop main, a CMake
toolchain file and project), builds `lib<name>.a` (the controller in single precision, the
library a firmware project links) and the image with arm-none-eabi-gcc and newlib's semihosting
library, runs the model's closed loop on QEMU's `mps2-an386` machine, compares the trajectory
with the same loop compiled for the host and with `ibismc_sym.simulation.closed_loop.simulate` of the float
controller, and measures flash, RAM, stack and instructions per step: a `FirmwareResult`, which
`ibismc_sym.reports.firmware_report` writes as `firmware.md` (`firmware` does both: the target, `TARGET`).

Instructions are counted by QEMU itself: with `-icount shift=S` the virtual clock advances
2**S ns per executed instruction, and the SysTick (clocked at the board's 25 MHz from that
virtual clock) read before and after each `<name>_step` gives the instructions it executed.

One job per module, each importing only those before it:

| module | job |
|---|---|
| `toolchain` | the cross tools and their Debian packages (`check_tools`), the flags, running a tool |
| `project` | the project's C sources and CMake files (`write_project`) |
| `building` | lib<name>.a and the images (`build`) |
| `runs` | the images on QEMU and the loop on the host, read back (`run_qemu`, `run_host`, `libm_agreement`) |
| `measurements` | flash, RAM, stack, instructions, the float controller's agreement (`measure`) |
| `swing_up` | with `design.swing_up`: the whole loop from hanging on QEMU and the host, a replay (`measure_swing_up`) |
| `run` | all of it, the `FirmwareResult` (`run_firmware`) |
"""

from ibismc_sym.targets.firmware.building import FirmwareBuild, build
from ibismc_sym.targets.firmware.measurements import (
    CONDITIONING_TOLERANCE,
    SYSTICK_HZ,
    FloatConditioningWarning,
    float_vs_double,
    measure,
    stack_static,
    warn_conditioning,
)
from ibismc_sym.targets.firmware.project import LIBM_GRID, write_project
from ibismc_sym.targets.firmware.run import RUN_STATUS, FirmwareResult, run_firmware
from ibismc_sym.targets.firmware.runs import ICOUNT_SHIFT, PilRun, libm_agreement, parse_run, run_host, run_qemu
from ibismc_sym.targets.firmware.target import TARGET, firmware
from ibismc_sym.targets.firmware.toolchain import CPU_FLAGS, FirmwareError, ToolMissingError, check_tools

__all__ = ["TARGET", "firmware", "FirmwareError", "ToolMissingError", "FloatConditioningWarning",
           "CPU_FLAGS", "ICOUNT_SHIFT", "SYSTICK_HZ", "LIBM_GRID", "RUN_STATUS", "CONDITIONING_TOLERANCE",
           "PilRun", "FirmwareBuild", "FirmwareResult", "check_tools", "write_project", "build", "run_qemu",
           "run_host", "parse_run", "libm_agreement", "stack_static", "measure", "float_vs_double",
           "warn_conditioning", "run_firmware"]
