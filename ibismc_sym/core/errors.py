"""The command line's exit statuses, in one table, and the error types that carry them.

Every error the command line reports without a traceback is an `IbismcError` whose class
says its exit status; `EXIT_MEANINGS` says what each status means, and the command line's
help, docs/cli.md and the README are checked against it (tests/test_docs.py).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

__all__ = ["ExitStatus", "EXIT_MEANINGS", "exit_statuses_text", "exit_statuses_table", "Problem", "IbismcError",
           "ModelError", "MethodModelError", "RegularFormError", "AssumptionError", "CertificateError", "UsageError",
           "ToolError"]


class ExitStatus(enum.IntEnum):
    """What `ibismc-synth` returns."""

    OK = 0
    INTERNAL = 1
    INVALID_INPUT = 2
    METHOD = 3
    CERTIFICATE = 4
    TOOL = 5
    FILESYSTEM = 6
    TOO_LARGE = 7
    INTERRUPTED = 130
    TERMINATED = 143


EXIT_MEANINGS: dict[ExitStatus, str] = {
    ExitStatus.OK: "ok",
    ExitStatus.INTERNAL: "internal error (a defect: please report it)",
    ExitStatus.INVALID_INPUT: "invalid model file (or command-line value)",
    ExitStatus.METHOD: "no regular form or an assumption fails",
    ExitStatus.CERTIFICATE: "the certificate fails",
    ExitStatus.TOOL: "a tool or build fails (C compiler, cross compiler, emulator)",
    ExitStatus.FILESYSTEM: "file-system error (permission, disk full)",
    ExitStatus.TOO_LARGE: "too large or too slow",
    ExitStatus.INTERRUPTED: "interrupted",
    ExitStatus.TERMINATED: "terminated",
}


def exit_statuses_text() -> str:
    """Every exit status with its meaning, as one sentence: "0 ok, 1 internal error (...), ...".

    Returns
    -------
    str
    """
    return ", ".join(f"{int(s)} {m}" for s, m in EXIT_MEANINGS.items())


def exit_statuses_table(indent: str = "  ") -> str:
    """Every exit status with its meaning, one a line ("  0    ok"), as the command line's help shows them.

    Parameters
    ----------
    indent : str, optional
        What each line starts with.

    Returns
    -------
    str
    """
    return "\n".join(f"{indent}{int(s):<5}{m}" for s, m in EXIT_MEANINGS.items())


@dataclass(frozen=True)
class Problem:
    """One problem in a model file, located by the YAML node it came from.

    Parameters
    ----------
    file : str
        The model file, as the user named it.
    line, column : int
        1-based.
    where : str
        The dotted key path, e.g. "dynamics.M11".
    message : str
    """

    file: str
    line: int  # 1-based
    column: int  # 1-based
    where: str  # dotted key path, e.g. "dynamics.M11"
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}: {self.where}: {self.message}"


class IbismcError(Exception):
    """Base of the errors the command line reports without a traceback."""

    exit_status: int = ExitStatus.INTERNAL


class ModelError(IbismcError):
    """The model file is invalid; carries every problem found, not just the first.

    Parameters
    ----------
    problems : list of Problem
    """

    exit_status = ExitStatus.INVALID_INPUT

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class MethodModelError(ModelError):
    """A valid model file whose system is not in the method's class, told at its place in the file
    (a `mechanics` section whose energies give no regular form).

    Parameters
    ----------
    problems : list of Problem
    """

    exit_status = ExitStatus.METHOD


class RegularFormError(IbismcError):
    """No regular-form transformation exists for the model (docs/method.md, section 2)."""

    exit_status = ExitStatus.METHOD


class AssumptionError(IbismcError):
    """A method assumption (paper assumptions 2 to 5) fails."""

    exit_status = ExitStatus.METHOD


class CertificateError(IbismcError):
    """A Lyapunov identity of the certificate does not hold; carries the failed synthesis.

    Parameters
    ----------
    message : str
    synthesis : Synthesis, optional
        The synthesis whose certificate failed, every identity's result in it.
    """

    exit_status = ExitStatus.CERTIFICATE

    def __init__(self, message: str, synthesis: Any = None):  # Any: a Synthesis, which core cannot import
        super().__init__(message)
        self.synthesis = synthesis


class UsageError(IbismcError):
    """A command-line value that cannot be used."""

    exit_status = ExitStatus.INVALID_INPUT


class ToolError(IbismcError):
    """A tool the command needs is missing or fails (a C compiler, the cross compiler, the emulator)."""

    exit_status = ExitStatus.TOOL
