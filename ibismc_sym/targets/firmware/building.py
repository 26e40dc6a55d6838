"""Building the firmware with arm-none-eabi-gcc: lib<name>.a (the controller in single precision,
with its stack usage and call graph), the processor-in-the-loop image, the size images, the
libm comparison image and the hostile-input image."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ibismc_sym.targets.firmware.toolchain import CPU_FLAGS, LINK_FLAGS, OPT_FLAGS, WARN_FLAGS, _run, check_tools

__all__ = ["FirmwareBuild", "build"]


@dataclass
class FirmwareBuild:
    """Paths of what `build` made, and the tools it used.

    Parameters
    ----------
    folder : Path
        OUTDIR/<name>.
    name : str
        The model's name.
    lib : Path
        lib<name>.a.
    obj : Path
        The controller's object file.
    stack_usage : Path
        gcc's -fstack-usage file of the controller.
    callgraph : Path
        gcc's call graph of the controller (-fcallgraph-info).
    image : Path
        The closed-loop image run on the emulator.
    size_images : tuple of Path
        The smallest image with the controller, and without it.
    libm_image : Path
        The image that checks newlib's libm against the host's.
    tools : dict
        Tool name -> its path and version.
    estimator_obj : Path or None
        The estimator's object file in lib<name>.a, where the model declares sensors.
    measured_image : Path or None
        The closed-loop image whose controller reads its sensors (`<name>_step_measured`).
    fuzz_image : Path or None
        The image that times the step on hostile inputs (fuzz_main.c).
    supervisor_obj : Path or None
        The swing-up supervisor's object file in lib<name>.a, where the model has `design.swing_up`.
    swing_up_image : Path or None
        The image of the whole loop from hanging (pil_main.c with -DPIL_SWING_UP).
    """

    folder: Path
    name: str
    lib: Path
    obj: Path
    stack_usage: Path
    callgraph: Path
    image: Path
    size_images: tuple[Path, Path]  # the smallest image with the controller, and without it
    libm_image: Path
    tools: dict
    estimator_obj: Path | None = None
    measured_image: Path | None = None
    fuzz_image: Path | None = None
    supervisor_obj: Path | None = None
    swing_up_image: Path | None = None


def build(folder: Path, name: str) -> FirmwareBuild:
    """Build lib<name>.a and the images with arm-none-eabi-gcc into folder/firmware/build.

    Where folder holds `<name>_estimator.c` (the model declares its sensors) the library holds
    the estimator too, and a second closed-loop image calls `<name>_step_measured`
    (pil_main.c with -DPIL_MEASURED).

    Parameters
    ----------
    folder : Path
        OUTDIR/<name> (with <name>.c/.h and the project of `write_project`).
    name : str
        The model's name.

    Returns
    -------
    FirmwareBuild
    """
    tools = check_tools(emulator=False)
    gcc = tools["arm-none-eabi-gcc"]
    folder = Path(folder).resolve()
    project = folder / "firmware"
    out = project / "build"
    out.mkdir(parents=True, exist_ok=True)
    single = f"-D{name.upper()}_SINGLE"
    common = [*CPU_FLAGS, *OPT_FLAGS, "-ffunction-sections", "-fdata-sections", single, f"-I{folder}",
              f"-I{project}"]
    obj = out / f"{name}.o"
    # -fstack-usage and the call graph of the controller alone: its worst stack path, statically
    _run([gcc, *common, *WARN_FLAGS, "-fstack-usage", "-fcallgraph-info=su", "-c", folder / f"{name}.c",
          "-o", obj], f"compiling {name}.c for the Cortex-M4F", cwd=out)
    objects = [obj]
    estimator = folder / f"{name}_estimator.c"
    est_obj = None
    if estimator.is_file():  # the model declares its sensors: the estimator goes into the library too
        est_obj = out / f"{name}_estimator.o"
        _run([gcc, *common, *WARN_FLAGS, "-c", estimator, "-o", est_obj],
             f"compiling {name}_estimator.c for the Cortex-M4F", cwd=out)
        objects.append(est_obj)
    supervisor = folder / f"{name}_supervisor.c"
    sup_obj = None
    if supervisor.is_file():  # design.swing_up: the supervisor goes into the library too
        sup_obj = out / f"{name}_supervisor.o"
        _run([gcc, *common, *WARN_FLAGS, "-c", supervisor, "-o", sup_obj],
             f"compiling {name}_supervisor.c for the Cortex-M4F", cwd=out)
        objects.append(sup_obj)
    lib = out / f"lib{name}.a"
    if lib.exists():
        lib.unlink()
    _run([tools["arm-none-eabi-ar"], "rcs", lib, *objects], "archiving", cwd=out)
    link = [*LINK_FLAGS, f"-T{project / 'mps2_an386.ld'}"]
    image = out / f"{name}_pil.elf"
    _run([gcc, *common, *link, project / "startup.c", project / "pil_main.c", project / "plant.c",
          f"-L{out}", f"-l{name}", "-lm", "-o", image], "linking the processor-in-the-loop image", cwd=out)
    measured = None
    if est_obj is not None:
        measured = out / f"{name}_pil_measured.elf"
        _run([gcc, *common, "-DPIL_MEASURED", *link, project / "startup.c", project / "pil_main.c",
              project / "plant.c", f"-L{out}", f"-l{name}", "-lm", "-o", measured],
             "linking the measured processor-in-the-loop image", cwd=out)
    swing_up = None
    if sup_obj is not None:
        swing_up = out / f"{name}_swing_up.elf"
        _run([gcc, *common, "-DPIL_SWING_UP", *link, project / "startup.c", project / "pil_main.c",
              project / "plant.c", f"-L{out}", f"-l{name}", "-lm", "-o", swing_up],
             "linking the swing-up image", cwd=out)
    sizes = []
    for tag, extra in (("with", ["-DWITH_CONTROLLER"]), ("without", [])):
        elf = out / f"size_{tag}_controller.elf"
        _run([gcc, *common, *extra, *link, project / "startup.c", project / "size_main.c", f"-L{out}",
              f"-l{name}", "-lm", "-o", elf], "linking the size images", cwd=out)
        sizes.append(elf)
    fuzz = out / f"{name}_fuzz.elf"
    _run([gcc, *common, *link, project / "startup.c", project / "fuzz_main.c", f"-L{out}", f"-l{name}", "-lm",
          "-o", fuzz], "linking the hostile-input image", cwd=out)
    libm = out / "libm_check.elf"
    _run([gcc, *common, *link, project / "startup.c", project / "libm_check.c", "-lm", "-o", libm],
         "linking the libm comparison image", cwd=out)
    return FirmwareBuild(folder=folder, name=name, lib=lib, obj=obj, stack_usage=out / f"{name}.su",
                         callgraph=out / f"{name}.ci", image=image, size_images=(sizes[0], sizes[1]),
                         libm_image=libm, tools=tools, estimator_obj=est_obj, measured_image=measured,
                         fuzz_image=fuzz, supervisor_obj=sup_obj, swing_up_image=swing_up)
