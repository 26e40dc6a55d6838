"""The package is documented, checked by numpydoc's own validator (`numpydoc.validate.validate`).

Every module has `__all__`; every public function and class of every module of the package (a
name without a leading underscore defined in that module, or one in its `__all__`) has a
docstring of its own whose numpydoc sections pass the error codes in `ENFORCED`: a summary line,
a Parameters section that documents exactly the signature's parameters in the signature's order
(for a class, its constructor's: a dataclass documents its fields there), a type for each, and a
Returns (Yields) section wherever a function returns (yields) something.

ibismc_sym/model/ and ibismc_sym/analysis/ are being rewritten: their current offenders are listed
in `KNOWN_OFFENDERS` and run as strict xfails, so that each one shows up (as XPASS, failing) once
it is fixed, and must then leave the list.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import inspect
import pkgutil
import typing

import pytest
from numpydoc.docscrape import get_doc_object
from numpydoc.validate import ERROR_MSGS, Validator, validate

import ibismc_sym

MODULES = sorted(m.name for m in pkgutil.walk_packages(ibismc_sym.__path__, "ibismc_sym.")
                 if m.name != "ibismc_sym.templates")

# The numpydoc error codes the project enforces (numpydoc.validate.ERROR_MSGS says each one).
# Left out: the style codes (capitals, final periods, one-line summaries, infinitive verbs,
# descriptions under each parameter, extended summaries, See Also, Examples).
ENFORCED = {
    "GL06",  # an unknown section name (a misspelt "Parameters" would hide the parameters)
    "GL07",  # sections out of numpydoc's order
    "GL08",  # no docstring
    "SS01",  # no summary line
    "PR01",  # a parameter of the signature is not documented
    "PR02",  # a documented parameter is not in the signature
    "PR03",  # the documented parameters are not in the signature's order
    "PR04",  # a documented parameter has no type
    "PR10",  # "name: type" (numpydoc reads the whole line as the name)
    "RT01",  # a function that returns a value has no Returns section
    "YD01",  # a generator (a context manager's too) has no Yields section
}
# Enums and protocols are never constructed by their callers: their signature is EnumMeta's
# functional API or Protocol's (*args, **kwargs), not parameters of theirs to document.
NOT_CONSTRUCTED = {"PR01", "PR02", "PR03"}

# The offenders in the two layers being rewritten (ibismc_sym/model/, ibismc_sym/analysis/) when
# this check was introduced, with the codes they fail: strict xfails, so a fix shows up.
KNOWN_OFFENDERS: dict[str, set[str]] = {}
BEING_REWRITTEN = ("ibismc_sym.model.", "ibismc_sym.analysis.")


def _public(module_name: str):
    module = importlib.import_module(module_name)
    names = [n for n in vars(module) if not n.startswith("_")]
    names += [n for n in getattr(module, "__all__", ()) if n not in names]
    for attr in names:
        obj = getattr(module, attr)
        if (inspect.isfunction(obj) or inspect.isclass(obj)) and getattr(obj, "__module__", "") == module_name:
            yield f"{module_name}.{attr}", obj


PUBLIC = dict(item for name in MODULES for item in _public(name))


def _not_constructed(obj) -> bool:
    return inspect.isclass(obj) and (issubclass(obj, enum.Enum) or getattr(obj, "_is_protocol", False))


def _own_docstring(obj) -> str | None:
    doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else obj.__doc__
    if dataclasses.is_dataclass(obj) and doc == obj.__name__ + str(inspect.signature(obj)).replace(" -> None", ""):
        return None  # what @dataclass writes where the class has no docstring
    return doc


def enforced_errors(qualname: str, obj=None) -> list[tuple[str, str]]:
    """The errors of `ENFORCED` that numpydoc's validator finds in one object's docstring.

    Parameters
    ----------
    qualname : str
        The object's import path, e.g. ``"ibismc_sym.core.errors.exit_statuses_text"``.
    obj : object, optional
        The object itself, for one that cannot be imported by name (the checker's own tests).

    Returns
    -------
    list of (str, str)
        (code, message) of each error.
    """
    result = validate(qualname) if obj is None else validate(get_doc_object(obj))
    obj = Validator._load_obj(qualname) if obj is None else obj
    codes = ENFORCED - NOT_CONSTRUCTED if _not_constructed(obj) else ENFORCED
    errors = [(c, m) for c, m in result["errors"] if c in codes]
    if _own_docstring(obj) is None and "GL08" not in {c for c, _ in errors}:
        errors.append(("GL08", ERROR_MSGS["GL08"] + " of its own"))
    return errors


def _params():
    for qualname in sorted(PUBLIC):
        marks = ()
        if qualname in KNOWN_OFFENDERS:
            marks = pytest.mark.xfail(strict=True, reason=f"being rewritten: {sorted(KNOWN_OFFENDERS[qualname])}")
        yield pytest.param(qualname, marks=marks, id=qualname)


@pytest.mark.parametrize("module", MODULES)
def test_every_module_declares_all(module):
    assert hasattr(importlib.import_module(module), "__all__"), f"{module} has no __all__"


@pytest.mark.parametrize("qualname", list(_params()))
def test_numpydoc_validates(qualname):
    errors = enforced_errors(qualname)
    assert not errors, f"{qualname}:\n" + "\n".join(f"  {code} {message}" for code, message in errors)


def test_known_offenders_are_current():
    """The list only shrinks: each entry still exists, and only the two layers being rewritten have any."""
    assert all(q.startswith(BEING_REWRITTEN) for q in KNOWN_OFFENDERS), "only model/ and analysis/ may be listed"
    gone = sorted(q for q in KNOWN_OFFENDERS if q not in PUBLIC)
    assert not gone, f"no longer public objects of the package, remove them from KNOWN_OFFENDERS: {gone}"
    for qualname, codes in KNOWN_OFFENDERS.items():
        found = {c for c, _ in enforced_errors(qualname)}
        assert found <= codes, f"{qualname} fails {sorted(found - codes)} beyond its known {sorted(codes)}"


def test_the_walk_covers_the_package():
    """Functions and classes of every layer are checked, not only what `__all__` lists."""
    layers = {q.split(".")[1] for q in PUBLIC if q.count(".") >= 2}
    assert {"core", "model", "synthesis", "codegen", "simulation", "analysis", "reports"} <= layers
    assert "ibismc_sym.pipeline.run_pipeline" in PUBLIC and "ibismc_sym.cli.main" in PUBLIC
    assert inspect.isclass(PUBLIC["ibismc_sym.synthesis.stages.Synthesis"])


def _codes(f) -> set[str]:
    return {c for c, _ in enforced_errors(f"{__name__}.{f.__name__}", f)}


def test_the_checker_finds_each_enforced_fault():
    def missing(a, b):
        """Do.

        Parameters
        ----------
        a : int
        """

    def unknown(a):
        """Do.

        Parameters
        ----------
        a : int
        c : int
        """

    def returns(a):
        """Do.

        Parameters
        ----------
        a : int
        """
        return a

    def no_summary(a):
        """
        Parameters
        ----------
        a : int
        """

    def untyped(a):
        """Do.

        Parameters
        ----------
        a
        """

    def good(a, *rest, b=1, **options):
        """Do.

        Parameters
        ----------
        a : int
        *rest : int
        b : int, optional
        **options : dict

        Returns
        -------
        int
        """
        return a

    assert "PR01" in _codes(missing)
    assert "PR02" in _codes(unknown)
    assert "RT01" in _codes(returns)
    assert "SS01" in _codes(no_summary)
    assert "PR04" in _codes(untyped)
    assert _codes(good) == set()


def test_the_checker_requires_a_dataclass_to_document_its_fields():
    @dataclasses.dataclass
    class Bare:
        a: int

    @dataclasses.dataclass
    class Attributes:
        """A pair.

        Attributes
        ----------
        a : int
        """

        a: int

    @dataclasses.dataclass
    class Documented:
        """A pair.

        Parameters
        ----------
        a : int
        """

        a: int

    assert "GL08" in _codes(Bare)
    assert _codes(Attributes) == {"PR01"}
    assert _codes(Documented) == set()


def test_an_enum_or_protocol_documents_no_parameters():
    class Colour(enum.IntEnum):
        """A colour."""

        RED = 1

    class Drawable(typing.Protocol):
        """What draws."""

        def draw(self) -> None: ...

    assert _codes(Colour) == set() and _codes(Drawable) == set()


def test_top_level_api():
    for name in ("load_model", "synthesize", "write_code", "simulate", "make_controller", "run_pipeline"):
        assert name in ibismc_sym.__all__
        assert callable(getattr(ibismc_sym, name))


def test_the_enforced_codes_are_numpydocs():
    assert ENFORCED <= set(ERROR_MSGS)
