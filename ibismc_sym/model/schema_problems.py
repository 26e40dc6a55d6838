"""pydantic's errors on a model file, turned into located problems, and the file repaired around them.

Each error's ``loc`` is followed down the positioned tree to the node (the key's own node for an
unknown or badly named key, the mapping's for a missing one), a number's or expression's column
offset is added inside a plain scalar, and an unknown key gets the closest of the section's field
names.  Then what failed is replaced by a `ibismc_sym.model.tree.Hole` (a badly named key by a
`BadKey`), so that a second validation checks the rest of the file.
"""

from __future__ import annotations

from typing import Annotated, Any, get_args, get_origin

from pydantic import (
    BaseModel,
)

from ibismc_sym.model.names import closest
from ibismc_sym.model.tree import REPORTED, Hole, Node, Problems, describe

__all__ = ["BadKey", "report", "repaired"]


class BadKey(Hole):
    """A key whose problem is reported (a parameter or definition with a bad name), kept in place.

    Parameters
    ----------
    text : str
        The key as written.
    """

    __slots__ = ("text",)

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return f"<reported key {self.text!r}>"


def _unwrapped(annotation: Any) -> Any:
    while get_origin(annotation) is Annotated:
        annotation = get_args(annotation)[0]
    return annotation


def _fields_at(schema: type[BaseModel], loc: tuple) -> list[str]:
    """The keys the section at `loc` of `schema` allows (for "did you mean")."""
    annotation: Any = schema
    for step in loc:
        annotation = _unwrapped(annotation)
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            annotation = annotation.model_fields[step].annotation
        elif get_origin(annotation) is dict:
            annotation = get_args(annotation)[1]
        else:  # a tuple's items
            annotation = get_args(annotation)[0]
    annotation = _unwrapped(annotation)
    return list(annotation.model_fields) if isinstance(annotation, type) and issubclass(annotation, BaseModel) else []


def _where(loc: tuple) -> str:
    where = ""
    for step in loc:
        where = f"{where}[{step}]" if isinstance(step, int) else f"{where}.{step}" if where else step
    return where


def _located(schema: type[BaseModel], root: Node, error: dict) -> tuple[int, Node, tuple[int, int], str, str] | None:
    """(rank, node, (line, column), where, message) of one of pydantic's errors; None for a hole's."""
    loc, kind, context = tuple(error["loc"]), error["type"], error.get("ctx") or {}
    if kind == "missing":
        node = root.find(loc[:-1])
        return 1, node, (node.line, node.column), _where(loc[:-1]), f"missing required key '{loc[-1]}'"
    if kind == "extra_forbidden":
        node = root.find((*loc, "[key]"))
        return 0, node, (node.line, node.column), _where(loc), f"unknown key '{loc[-1]}'" + closest(
            loc[-1], _fields_at(schema, loc[:-1]))
    node = root.find(loc)
    if node.kind == "scalar" and isinstance(node.value, Hole):
        return None  # said already, where the tree could not read it
    where = _where(loc[:-1] if loc[-1:] == ("[key]",) or context.get("at_parent") else loc)
    offset = context.get("offset", 0) if node.plain else 0
    if kind == "model_file":
        message = context["message"]
    elif kind in ("model_type", "dict_type"):
        message = f"expected a mapping, got {describe(node)}"
    else:  # pragma: no cover - every type of the schema says its own
        message = error["msg"]
    return 1, node, (node.line, node.column + offset), where, message


def report(schema: type[BaseModel], root: Node, errors: list[dict], problems: Problems) -> None:
    """Add each of pydantic's errors on the file, located, to `problems`, in the order of the file.

    Parameters
    ----------
    schema : type
        The pydantic model the file was validated against (its sections, for "did you mean").
    root : Node
        The file's root.
    errors : list of dict
        pydantic's errors.
    problems : Problems
    """
    located = [found for found in (_located(schema, root, e) for e in errors) if found is not None]
    # at one place (a block mapping starts at its first key) an unknown key comes before a missing one
    located.sort(key=lambda found: (found[1].line, found[1].column, found[0]))
    for _, _, position, where, message in located:
        problems.add(position, where, message)


def _parent(data: Any, loc: tuple) -> Any:
    for step in loc[:-1]:
        data = data[step]
    return data


def repaired(data: Any, errors: list[dict]) -> Any:
    """The data with a hole wherever pass one failed (an unknown key removed, a bad key a BadKey).

    Parameters
    ----------
    data : object
        The file's data, as validated.
    errors : list of dict
        pydantic's errors on it.

    Returns
    -------
    object
        The data repaired in place (`ibismc_sym.model.tree.REPORTED` where the whole file failed).
    """
    key_errors = [e for e in errors if tuple(e["loc"])[-1:] == ("[key]",)]
    for error in [e for e in errors if e not in key_errors]:
        loc = tuple(error["loc"])
        if not loc:
            return REPORTED
        if error["type"] == "extra_forbidden":
            del _parent(data, loc)[loc[-1]]
        else:
            _parent(data, loc)[loc[-1]] = REPORTED
    for error in key_errors:
        loc = tuple(error["loc"])[:-1]
        entries = _parent(data, loc)
        items = list(entries.items())
        entries.clear()
        entries.update((BadKey(k) if k == loc[-1] else k, v) for k, v in items)
    return data
