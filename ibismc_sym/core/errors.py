"""Error types, one per exit status of the command line (see ibismc_sym.cli)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Problem", "IbismcError", "ModelError", "RegularFormError", "AssumptionError",
           "CertificateError"]


@dataclass(frozen=True)
class Problem:
    """One problem in a model file, located by the YAML node it came from."""

    file: str
    line: int  # 1-based
    column: int  # 1-based
    where: str  # dotted key path, e.g. "dynamics.M11"
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}: {self.where}: {self.message}"


class IbismcError(Exception):
    """Base of the errors the command line reports without a traceback."""

    exit_status = 1


class ModelError(IbismcError):
    """The model file is invalid; carries every problem found, not just the first."""

    exit_status = 2

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class RegularFormError(IbismcError):
    """No regular-form transformation exists for the model (docs/method.md, section 2)."""

    exit_status = 3


class AssumptionError(IbismcError):
    """A method assumption (paper assumptions 2 to 5) fails."""

    exit_status = 3


class CertificateError(IbismcError):
    """A Lyapunov identity of the certificate does not hold; carries the failed synthesis."""

    exit_status = 4

    def __init__(self, message: str, synthesis=None):
        super().__init__(message)
        self.synthesis = synthesis
