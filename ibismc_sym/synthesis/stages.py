"""The synthesis pipeline: model -> regular form -> assumptions -> design -> certificate."""

from __future__ import annotations

import dataclasses
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Iterator

import sympy

from ibismc_sym.core.budget import symbolic_budget, time_budget
from ibismc_sym.core.cache import per_synthesis
from ibismc_sym.core.errors import (
    AssumptionError,
    CertificateError,
    MethodModelError,
    ModelError,
    Problem,
    RegularFormError,
)
from ibismc_sym.model.loading import Model, load_model, load_model_text
from ibismc_sym.model.located import PLANT, Origin, located_problems, plain_words
from ibismc_sym.synthesis.assumptions import (
    AssumptionResult,
    Domain,
    Factorization,
    check_design_gain,
    check_equilibrium,
    check_factorization,
    check_input_channel,
    check_velocity_free,
    factorize,
    working_domain,
)
from ibismc_sym.synthesis.certificate import IdentityResult, certify
from ibismc_sym.synthesis.design import Design, check_removable, derive_design
from ibismc_sym.synthesis.display import synthesis_markdown
from ibismc_sym.synthesis.gain_proposal import GainProposal, propose_gains
from ibismc_sym.synthesis.regular_form import RegularForm, derive_regular_form

Progress = Callable[[str], None]


@dataclass(eq=False)  # identity, so derived artefacts can be cached per synthesis
class Synthesis:
    """Everything one synthesis derived from a model, in the order the stages produce it.

    Parameters
    ----------
    model : Model
        The validated model the synthesis started from.
    regular_form : RegularForm
        The regular form x1' = x2, x2' = H1, x3' = x4, x4' = H2 + G2 U (paper eq. 3-4).
    factorization : Factorization or None
        H1d = H10 + H11 H12(x3), or None where H1d does not factor (Case II then designs on the
        acceleration path; Case I does not use it).
    domain : Domain
        The working domain the assumptions and the certificate are checked on.
    assumptions : list of AssumptionResult
        The assumption checks, none of them failed.
    design : Design
        The control law (paper eq. 20-36 for Case II, eq. 7-18 for Case I).
    certificate : list of IdentityResult
        The Lyapunov identities, every one of them holding.
    timings_s : dict of str to float, optional
        Wall time of each stage in seconds ("regular form", "assumptions", "design", "gains",
        "certificate").
    gain_proposal : GainProposal or None, optional
        Where the model file gives no gains: the proposal the model's gains are (its
        `gains_source` is then "proposed").
    """

    model: Model
    regular_form: RegularForm
    factorization: Factorization | None
    domain: Domain
    assumptions: list[AssumptionResult]
    design: Design
    certificate: list[IdentityResult]
    timings_s: dict[str, float] = field(default_factory=dict)
    gain_proposal: GainProposal | None = None

    def _repr_markdown_(self) -> str:
        return synthesis_markdown(self)  # Jupyter's rich display

    def operation_count_U(self) -> int:
        """Operations of U after common-subexpression elimination (computed once).

        Returns
        -------
        int
            ``sympy.count_ops`` of the CSE temporaries and of the reduced U, summed.
        """
        return _operation_count_U(self)


@per_synthesis
def _operation_count_U(s: Synthesis) -> int:
    replacements, reduced = sympy.cse(s.design.U)
    return int(sum(sympy.count_ops(v) for _, v in replacements) + sympy.count_ops(reduced[0]))


# What to simplify when the budget runs out in a stage.
# (M11..M22 said in the file's words where it does not write them: `ibismc_sym.model.located`)
_HINTS = {
    "reading model": "a parameter or expression is too large to evaluate",
    "regular form": "simplify M11..M22 (fewer nested functions; name repeated parts in `definitions`; in "
                    "`mechanics`, drop a negligible term of the energies, e.g. a small inertia about a "
                    "rod's axis), or raise the budget",
    "assumptions": "narrow `domain` (the actuated coordinate's interval), or simplify M21 and M22",
    "design": "simplify M11 and M12 (H1 is differentiated three times): drop a "
              "negligible term (a small damping or inertia), or raise the budget",
    "gains": "give design.gains: proposing them linearizes the designed law at rest",
    "certificate": "simplify the model: the identities could not be checked in time; or raise the budget",
}


@contextmanager
def _timed(timings: dict[str, float], stage: str, progress: Progress | None,
           model: Model | None = None) -> Iterator[None]:
    if progress:
        progress(stage)
    start = time.perf_counter()
    with time_budget(stage, hint=plain_words(_HINTS.get(stage, ""), model.words if model else None)):
        yield
    timings[stage] = time.perf_counter() - start


# The model keys each assumption is about: where the user changes something.
ASSUMPTION_KEYS = {
    "A2": "dynamics.M11, dynamics.M21",
    "A3": "dynamics.M11, dynamics.M12",
    "A4": "dynamics.M11, dynamics.M12, domain",
    "A5": "dynamics.M22, domain, design.gains",
}


def _raise_on_failure(results: list[AssumptionResult]) -> None:
    failed = [r for r in results if r.status == "fail"]
    if failed:
        raise AssumptionError("\n".join(f"{ASSUMPTION_KEYS.get(r.id, 'dynamics')}: assumption {r.id} fails: {r.detail}"
                                        for r in failed))


def synthesize(model: Model, progress: Progress | None = None,
               symbolic_max_ops: int | None = None) -> Synthesis:
    """Run every stage; raises RegularFormError, AssumptionError or CertificateError.

    The stages are the regular form (paper eq. 3-4), the assumption checks, the design
    (Case II: eq. 20-36; Case I: eq. 7-18) and the certificate (the Lyapunov identities).
    They share one time budget (`ibismc_sym.core.budget.symbolic_budget`): the caller's run where
    one is open (`synthesize_file` opens one that includes reading the model), else their own.

    Parameters
    ----------
    model : Model
        The validated model.
    progress : callable, optional
        Called with the name of each stage as it starts ("regular form", "assumptions",
        "design", "certificate").
    symbolic_max_ops : int, optional
        The largest residual (``sympy.count_ops``) the certificate tries to prove exactly;
        default `ibismc_sym.synthesis.certificate.SYMBOLIC_MAX_OPS`.  Identities not proved are checked
        numerically.

    Returns
    -------
    Synthesis
        The model, its regular form, assumptions, design, certificate and stage timings.

    Raises
    ------
    RegularFormError
        The model has no regular form: M12/M22 depends on more than p2, has no closed-form real
        antiderivative G, or U does not cancel from H1.
    AssumptionError
        One of the assumptions fails; the message lists every failed one.
    CertificateError
        An identity of the certificate does not hold; the error carries the synthesis.
    BudgetExceeded
        The stages did not finish within the symbolic budget.
    """
    with symbolic_budget():
        return _in_roles(model, progress, symbolic_max_ops)


def synthesize_file(path: str, progress: Progress | None = None) -> Synthesis:
    """Read a model file and synthesize it, the reading and every stage under one time budget.

    Parameters
    ----------
    path : str
        The model file.
    progress : callable, optional
        Called with "reading model", then with the name of each stage of `synthesize` as it starts;
        where it has an ``info`` method (the command line's reporter), the file's notes go there
        (the form before 0.3 says how to write it now).

    Returns
    -------
    Synthesis
        As `synthesize` returns it.

    Raises
    ------
    ModelError
        The model file is invalid.
    RegularFormError, AssumptionError, CertificateError
        As `synthesize` raises them.
    BudgetExceeded
        Reading the file and the stages did not finish within the symbolic budget.
    """
    with symbolic_budget():
        t: dict[str, float] = {}
        with _timed(t, "reading model", progress):
            model = load_model(path)
        tell = getattr(progress, "info", None)
        if tell is not None and model.roles is not None and model.roles.note:
            at = model.origins.get("coordinates")
            tell(f"{model.path}:{at.line}:{at.column}: coordinates: note: {model.roles.note}" if at else
                 f"{model.path}: note: {model.roles.note}")
        return _in_roles(model, progress, None)


class LocatedRegularFormError(MethodModelError, RegularFormError):
    """No regular form, told at the file's keys (a RegularFormError and a ModelError both).

    Parameters
    ----------
    problems : list of Problem
    """


class LocatedAssumptionError(MethodModelError, AssumptionError):
    """An assumption fails, told at the file's keys (an AssumptionError and a ModelError both).

    Parameters
    ----------
    problems : list of Problem
    """


def _located(model: Model, error: RegularFormError | AssumptionError, prefix: str = "") -> list[Problem]:
    """The synthesis's message at the file's keys and lines, in its words."""
    problems = located_problems(model.path, model.origins, str(error), model.words)
    return [dataclasses.replace(p, message=prefix + p.message) for p in problems]


def _order_words(model: Model) -> str:
    assert model.roles is not None
    return f"with {model.roles.p1} in the p1 role and {model.roles.p2} in the p2 role: "


def _in_roles(model: Model, progress: Progress | None, symbolic_max_ops: int | None) -> Synthesis:
    """The synthesis in the model's roles; where their assumptions fail and the file lists its
    coordinates by name, in the other order (read again from the file, `ibismc_sym.model.read_roles`).

    Both failing, the error tells each order's reasons at the file's keys.
    """
    roles = model.roles
    try:
        return _synthesize(model, progress, symbolic_max_ops)
    except (RegularFormError, AssumptionError) as error:
        if isinstance(error, ModelError):  # located already
            raise
        kind = LocatedAssumptionError if isinstance(error, AssumptionError) else LocatedRegularFormError
        if roles is None or roles.by_file:
            raise kind(_located(model, error)) from None
        first = _located(model, error, _order_words(model))
        if roles.rejected or not model.source:  # the other order is known not to hold: both reasons
            plant = model.origins.get(PLANT, Origin(PLANT, 1, 1))
            raise kind(first + [Problem(model.path, plant.line, plant.column, plant.where, message)
                                for message in roles.rejected]) from None
    assert roles is not None  # the synthesis returned, or its failure was raised, otherwise
    if progress:  # the first order's reason too: a newcomer's domain may be what rejects it
        progress(f"the other order: {roles.p2} in the p1 role, {roles.p1} in the p2 role; "
                 + "; ".join(p.message for p in first))
    try:
        other = load_model_text(model.source, model.path, order=(roles.p2, roles.p1))
    except ModelError as refused:  # the other order fails its own check
        raise kind(first + refused.problems) from None
    assert other.roles is not None
    other = dataclasses.replace(other, roles=dataclasses.replace(other.roles, rejected=tuple(
        p.message for p in first)))
    try:
        return _synthesize(other, progress, symbolic_max_ops)
    except (RegularFormError, AssumptionError) as error:
        second = _located(other, error, _order_words(other))
        kind = LocatedAssumptionError if isinstance(error, AssumptionError) else LocatedRegularFormError
        raise kind(first + second) from None


def _synthesize(model: Model, progress: Progress | None, symbolic_max_ops: int | None) -> Synthesis:
    t: dict[str, float] = {}
    with _timed(t, "regular form", progress, model):
        rf = derive_regular_form(model)
    with _timed(t, "assumptions", progress, model):
        equilibrium = check_equilibrium(model, rf)
        _raise_on_failure([equilibrium])  # cheap, and the domain search below assumes it
        fact = factorize(rf)
        domain = working_domain(model, rf, fact)
        results = [equilibrium, check_velocity_free(rf),
                   check_factorization(model, rf, fact, domain),
                   check_input_channel(model, rf, domain)]
        _raise_on_failure(results)
    proposal, auto = None, model.gains_source == "auto"
    with _timed(t, "design", progress, model):
        design = derive_design(model, rf, fact, domain=domain, check=not auto)
        if not auto:
            results[3] = check_design_gain(model, rf, design.b, domain, results[3])
            _raise_on_failure(results)
    if auto:  # the checks that read the gains run on the proposed ones
        with _timed(t, "gains", progress, model):
            proposal = propose_gains(model, rf, design)
            model = dataclasses.replace(model, gains=proposal.gains, gains_source="proposed")
            check_removable(model, rf, design, fact, domain)
            results[3] = check_design_gain(model, rf, design.b, domain, results[3])
            _raise_on_failure(results)
    with _timed(t, "certificate", progress, model):
        kwargs = {} if symbolic_max_ops is None else {"max_ops": symbolic_max_ops}
        cert = certify(model, rf, design, domain, **kwargs)
    synthesis = Synthesis(model, rf, fact, domain, results, design, cert, t, proposal)
    failed = [c for c in cert if not c.holds]
    if failed:
        raise CertificateError(
            "\n".join(f"design: certificate fails: {c.identity} (largest residual {c.max_residual:.3g}, {c.method})"
                      for c in failed), synthesis)
    return synthesis


__all__ = ["LocatedAssumptionError", "LocatedRegularFormError", "Synthesis", "synthesize", "synthesize_file"]
