"""The MISRA C:2012 deviation record of the generated C: which rules its files deviate from, where, why.

    record = deviations(files)            # the Deviations that apply to these generated files
    text = render_record(le, files)       # <name>_misra.md, written beside the controller

The generated controller, estimator and firmware glue have no finding of a Mandatory or a
Required rule under cppcheck's MISRA addon; of the Advisory rules they meet every one that costs
nothing at run time (explicit parentheses and comparisons, one exit a function, no comma operator,
no assignment inside an expression).  The rest are listed here, each with the files it applies to,
the constructs, and the reason.  The static-analysis gate (tests/misra_check.py) fails on an
Advisory finding that this record does not name for that file, so the record and the code cannot
drift apart.  The categories come from ibismc_sym.codegen.misra_rules.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass

from ibismc_sym.codegen.misra_rules import category
from ibismc_sym.core.templating import render
from ibismc_sym.core.version import __version__

__all__ = ["Deviation", "DEVIATIONS", "FalsePositive", "FALSE_POSITIVES", "GLUE", "covered_files", "deviations",
           "record_name", "render_record"]


@dataclass(frozen=True)
class Deviation:
    """One Advisory rule the generated files deviate from.

    Parameters
    ----------
    rule : str
        The rule number, ``"20.10"``.
    files : tuple of str
        Which generated files (shell patterns with ``<name>`` for the controller's name).
    where : str
        The constructs that deviate.
    rationale : str
        Why the rule is not met.
    """

    rule: str
    files: tuple[str, ...]
    where: str
    rationale: str

    @property
    def category(self) -> str:
        """The rule's category (`ibismc_sym.codegen.misra_rules.category`)."""
        return category(self.rule)

    def applies_to(self, fname: str, name: str) -> bool:
        """Whether the deviation covers the generated file `fname` of the controller `name`.

        Parameters
        ----------
        fname : str
            A file name relative to the controller's folder (``firmware/startup.c``).
        name : str
            The controller's name.

        Returns
        -------
        bool
        """
        return any(fnmatch.fnmatchcase(fname, f.replace("<name>", name)) for f in self.files)


_CONTROLLER = ("<name>.h", "<name>.c")
_ESTIMATOR = ("<name>_estimator.h", "<name>_estimator.c")
_SUPERVISOR = ("<name>_supervisor.h", "<name>_supervisor.c")
# The firmware glue: the processor-in-the-loop image's C around the controller (ibismc_sym.targets.firmware).
GLUE = ("firmware/startup.c", "firmware/pil_main.c", "firmware/size_main.c")

DEVIATIONS: tuple[Deviation, ...] = (
    Deviation("2.5", (*_CONTROLLER, *_ESTIMATOR),
              "the headers' status bits, sizes and output indices (<NAME>_STATUS_*, <NAME>_N_*, <NAME>_Y_*), and "
              "the libm and atanh selection macros of the precision or atanh variant not compiled",
              "the headers are the interface: their macros are for the caller's code, which the checked "
              "translation unit does not contain; one source serves both precisions, so each configuration "
              "leaves the other's macros unused"),
    Deviation("2.5", GLUE,
              "the controller's headers, included (see the controller's record), and the loop's own "
              "configuration macros of the build it is not compiled for",
              "as for the controller's headers"),
    Deviation("8.7", (*_CONTROLLER, *_ESTIMATOR),
              "the interface's functions (<name>_init, <name>_step, <name>_law, <name>_check_params, "
              "<name>_default_params, the estimator's and the measured calls)",
              "they are called from the caller's translation unit, which is not part of the generated files"),
    Deviation("1.2", ("firmware/pil_main.c", "firmware/startup.c"),
              "GCC's __asm__ (reading the stack pointer for the stack measurement; the barriers after enabling "
              "the FPU) and __attribute__((section(\".vectors\"), used)) on the vector table",
              "the stack pointer, the barrier instructions and the vector table's placement have no ISO C "
              "spelling; each is one statement, in the function that needs it (Dir 4.3)"),
    Deviation("11.4", ("firmware/pil_main.c", "firmware/startup.c"),
              "the SysTick and coprocessor access registers at their fixed addresses, the stack region painted "
              "below the stack pointer, and the linker script's section bounds taken as addresses",
              "a memory-mapped register or a linker symbol has no access from C but through an address"),
    Deviation("8.11", ("firmware/startup.c",),
              "the linker script's symbols _sidata, _sdata, _edata, _sbss, _ebss, declared as arrays of no size",
              "their extent is the linker's: the reset handler copies and clears between them"),
    Deviation("19.2", ("firmware/pil_main.c",),
              "pil_bits, a union of a float and its 32 IEEE bits, for the hex output",
              "the output sends the exact bits of each float; the union is C99's defined way to read them "
              "(memcpy between different types breaks Required rule 21.15)"),
    Deviation("20.10", ("<name>.c", "<name>_estimator.c"),
              "<NAME>_R(v), which pastes the suffix f onto a constant under -D<NAME>_SINGLE",
              "one source for both precisions with every constant a literal of the compiled precision; a "
              "cast of the double literal instead would round twice in single precision and could change "
              "a constant's last bit, and with it the outputs the tests compare to 1e-12"),
    # the swing-up supervisor (ibismc_sym.codegen.supervisor): generated only with design.swing_up
    Deviation("2.5", _SUPERVISOR,
              "the supervisor header's modes and flags (<NAME>_SUP_*), and the libm selection macros of the "
              "precision not compiled",
              "as for the controller's headers: the interface's macros are for the caller's code"),
    Deviation("8.7", _SUPERVISOR,
              "the supervisor's interface (<name>_step_supervised, <name>_sup_init, <name>_sup_default_params)",
              "they are called from the caller's translation unit, which is not part of the generated files"),
    Deviation("20.10", ("<name>_supervisor.c",),
              "<NAME>_SUP_R(v), which pastes the suffix f onto a constant under -D<NAME>_SINGLE",
              "as for <NAME>_R in <name>.c: one source for both precisions, every constant a literal of the "
              "compiled precision"),
)


@dataclass(frozen=True)
class FalsePositive:
    """A finding the addon reports that the code does not have, excused only on a line with `marker`.

    Parameters
    ----------
    rule : str
    files : tuple of str
        Shell patterns, as for `Deviation`.
    marker : str
        Text the reported line must contain.
    why : str
    """

    rule: str
    files: tuple[str, ...]
    marker: str
    why: str

    def excuses(self, fname: str, name: str, line: str) -> bool:
        """Whether the finding of this rule in `fname` at the line of text `line` is this false positive.

        Parameters
        ----------
        fname : str
        name : str
        line : str

        Returns
        -------
        bool
        """
        return self.marker in line and any(fnmatch.fnmatchcase(fname, f.replace("<name>", name)) for f in self.files)


# Rule 1.2 (Advisory, a language extension) and Dir 4.3 (assembly encapsulated in a function) are
# what the glue's two __asm__ statements are; the addon reads each as a call of an undeclared function.
FALSE_POSITIVES: tuple[FalsePositive, ...] = (
    FalsePositive("17.3", ("firmware/pil_main.c", "firmware/startup.c"), "__asm__ volatile(",
                  "GCC's __asm__ statement (reading the stack pointer; the barriers after enabling the FPU) is "
                  "not a function call; the addon reports it as a call without a declaration"),
)


def covered_files(files: list[str], name: str) -> list[str]:
    """The files a controller's record covers: its own and its estimator's C and headers.

    Parameters
    ----------
    files : list of str
        Generated file names.
    name : str
        The controller's name.

    Returns
    -------
    list of str
        Sorted.
    """
    own = {p.replace("<name>", name) for p in (*_CONTROLLER, *_ESTIMATOR)}
    return sorted(f for f in files if f in own)


def deviations(files: list[str], name: str) -> list[Deviation]:
    """The deviations that apply to some of the given generated files.

    Parameters
    ----------
    files : list of str
        File names relative to the controller's folder.
    name : str
        The controller's name.

    Returns
    -------
    list of Deviation
        In `DEVIATIONS` order.
    """
    return [d for d in DEVIATIONS if any(d.applies_to(f, name) for f in files)]


def record_name(name: str) -> str:
    """The file name of the controller's deviation record, ``<name>_misra.md``.

    Parameters
    ----------
    name : str

    Returns
    -------
    str
    """
    return f"{name}_misra.md"


def render_record(name: str, files: list[str]) -> str:
    """The deviation record of one controller's generated C, or of its firmware glue (templates/misra.md.j2).

    Parameters
    ----------
    name : str
        The controller's name.
    files : list of str
        The generated files; the record covers the controller's and the estimator's C and headers
        among them, or, where there are none (the firmware glue), all of them.

    Returns
    -------
    str
    """
    c_files = covered_files(files, name) or sorted(files)
    rows = []
    for d in deviations(c_files, name):
        covered = [f for f in c_files if d.applies_to(f, name)]
        rows.append({"rule": d.rule, "category": d.category, "files": covered,
                     "where": d.where.replace("<name>", name).replace("<NAME>", name.upper()),
                     "rationale": d.rationale.replace("<NAME>", name.upper())})
    false = [{"rule": f.rule, "category": category(f.rule), "why": f.why,
              "files": [c for c in c_files if any(fnmatch.fnmatchcase(c, p) for p in f.files)]}
             for f in FALSE_POSITIVES]
    return render("misra.md.j2", name=name, NAME=name.upper(), version=__version__, files=c_files, rows=rows,
                  false_positives=[f for f in false if f["files"]])
