"""What the helpers of the synthesis read of a finished one: the model, the regular form, the
design and the working domain.

`ibismc_sym.synthesis.stages.Synthesis` has these and more.  The helpers that the stages
themselves call (the gains' proposal reads the LQR, which reads the plant's accelerations) take
this protocol, not the Synthesis, so that no module of the synthesis imports back up to the stages.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from ibismc_sym.model.types import Model
    from ibismc_sym.synthesis.assumptions import Domain
    from ibismc_sym.synthesis.design import Design
    from ibismc_sym.synthesis.regular_form import RegularForm

__all__ = ["Derived"]


class Derived(Protocol):
    """A synthesis as its helpers read it.

    Attributes
    ----------
    model : Model
    regular_form : RegularForm
    design : Design
    domain : Domain
        The working domain.
    """

    @property
    def model(self) -> Model: ...

    @property
    def regular_form(self) -> RegularForm: ...

    @property
    def design(self) -> Design: ...

    @property
    def domain(self) -> Domain: ...
