"""The model file as a positioned tree: every node with its line and column, and the problems found.

A `Node` is a scalar, mapping or sequence of the file with where it stands; a `Hole` stands for
a value whose problem is reported already; `Problems` collects located problems and raises them
as one ModelError.  `ibismc_sym.model.yaml_reader` builds the tree from the text, hostile YAML
refused; `read_model_file` reads the text, within `MAX_FILE_SIZE`.
"""

from __future__ import annotations

import os
from typing import Any, Iterable

from ibismc_sym.core.errors import ModelError, Problem

__all__ = ["MAX_FILE_SIZE", "Hole", "Node", "Problems", "REPORTED", "describe", "read_model_file"]

MAX_FILE_SIZE = 1 << 20  # bytes


class Hole:
    """A value whose problem is reported already: later readers skip it instead of saying it again."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "<reported>"


REPORTED = Hole()  # a scalar the tree could not read (an unsupported tag, an unreadable number)


class Node:
    """A YAML node that keeps its location (1-based line and column).

    Parameters
    ----------
    kind : str
        "map", "seq" or "scalar".
    value : dict of str to Node, list of Node, or a scalar
        A scalar is str, int, float, bool, None, or `REPORTED`.
    line, column : int
    plain : bool, optional
        A plain scalar on one line: offsets into its text are columns.
    tag : str, optional

    Notes
    -----
    A mapping's ``keys`` holds the node of each key itself (to locate a bad key).
    """

    __slots__ = ("kind", "value", "line", "column", "plain", "keys", "tag")

    def __init__(self, kind: str, value: Any, line: int, column: int, plain: bool = False, tag: str = ""):
        self.kind = kind
        self.value = value
        self.line = line
        self.column = column
        self.plain = plain
        self.keys: dict[str, Node] = {}
        self.tag = tag

    def data(self) -> Any:
        """The node as plain Python data (dict, list, scalars), as the schema validates it.

        Returns
        -------
        dict, list or scalar
        """
        if self.kind == "map":
            return {key: child.data() for key, child in self.value.items()}
        if self.kind == "seq":
            return [child.data() for child in self.value]
        return self.value

    def find(self, loc: Iterable[str | int]) -> Node:
        """The node at a path of keys and indices; ``"[key]"`` last means the node of the key itself.

        Parameters
        ----------
        loc : iterable of str or int
            The path from this node, as pydantic's error locations give it.

        Returns
        -------
        Node
            The deepest node on the path that exists.
        """
        node = self
        path = list(loc)
        for index, step in enumerate(path):
            if node.kind == "map" and step in node.value:
                if path[index + 1:] == ["[key]"]:
                    return node.keys[step]  # type: ignore[index]  # a map's keys are str: step is one
                node = node.value[step]
            elif node.kind == "seq" and isinstance(step, int) and 0 <= step < len(node.value):
                node = node.value[step]
            else:
                break
        return node


def describe(value: Any) -> str:
    """What a value is, in a message: "a mapping", "an integer", "the string 'x'", ...

    Parameters
    ----------
    value : Node or plain data
        A node, or the plain value of one.

    Returns
    -------
    str
    """
    if isinstance(value, Node):
        value = value.value if value.kind == "scalar" else ({} if value.kind == "map" else [])
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, bool):
        return "a boolean"
    if value is None:
        return "nothing (null)"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return f"the string {value!r}" if len(value) <= 40 else "a string"
    return type(value).__name__


class Problems:
    """The problems found in one file, each located by line and column, in the order found.

    Parameters
    ----------
    path : str
        The file's name as the problems show it.
    """

    def __init__(self, path: str):
        self.path = path
        self.items: list[Problem] = []

    def add(self, at: Node | tuple[int, int] | None, where: str, message: str) -> None:
        """Record a problem.

        Parameters
        ----------
        at : Node, (line, column) or None
            Where it is; None: the start of the file.
        where : str
            The dotted key path; "" names the whole model.
        message : str
        """
        if at is None:
            line, column = 1, 1
        elif isinstance(at, tuple):
            line, column = at
        else:
            line, column = at.line, at.column
        self.items.append(Problem(self.path, line, column, where or "model", message))

    def __len__(self) -> int:
        return len(self.items)

    def error(self) -> ModelError:
        """Every problem, sorted by line and column (found order within one place), as one error.

        Returns
        -------
        ModelError
        """
        return ModelError(sorted(self.items, key=lambda p: (p.line, p.column)))


# --- reading -------------------------------------------------------------------------------

def read_model_file(path: str | os.PathLike) -> tuple[str, str]:
    """The text of a model file, bounded in size and decoded as UTF-8.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    (str, str)
        The text, and the file's name as problems show it.

    Raises
    ------
    ModelError
        The file cannot be read, is larger than `MAX_FILE_SIZE` bytes or is not UTF-8.
    """
    shown = os.fspath(path)
    shown = shown.decode("utf-8", "replace") if isinstance(shown, bytes) else str(shown)
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_FILE_SIZE + 1)
    except OSError as error:
        raise ModelError([Problem(shown, 1, 1, "file", f"cannot read the file: {error.strerror or error}")]) from None
    if len(data) > MAX_FILE_SIZE:
        raise ModelError([Problem(shown, 1, 1, "file", f"the file is larger than {MAX_FILE_SIZE} bytes")])
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise ModelError([Problem(shown, line, column, "file",
                                  f"the file is not UTF-8 (byte {error.start})")]) from None
    return text, shown
