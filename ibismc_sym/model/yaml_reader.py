"""The YAML text read into the positioned tree (`ibismc_sym.model.tree.Node`), hostile YAML refused.

The text is read with ruamel.yaml.  Its parser's events are checked first, before anything is
built: aliases, anchors and nesting deeper than `MAX_YAML_DEPTH` are refused there (an alias
bomb never expands).  Its composer then builds the nodes from those same events, and they are
converted into `Node`s, refusing merge keys, keys that are not strings, duplicate keys and tags
other than YAML's standard scalar types.  Plain scalars are typed by the YAML 1.1 rules the
file has always been read with (unquoted ``yes``, ``no``, ``on``, ``off`` are booleans, ``1e5``
without a dot is text).  Every problem goes to a `Problems`, located by line and column.
"""

from __future__ import annotations

import copy
import re
import warnings
from typing import Any

from ruamel.yaml import YAML
from ruamel.yaml.composer import Composer
from ruamel.yaml.error import MarkedYAMLError, YAMLError
from ruamel.yaml.events import (
    AliasEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
)
from ruamel.yaml.nodes import MappingNode, ScalarNode, SequenceNode
from ruamel.yaml.reader import ReaderError
from ruamel.yaml.resolver import BaseResolver

from ibismc_sym.model.tree import REPORTED, Node, Problems

__all__ = ["MAX_YAML_DEPTH", "compose", "scalar_nodes"]


MAX_YAML_DEPTH = 20  # nesting of YAML collections (the schema needs 4)
_STR, _INT, _FLOAT, _BOOL, _NULL, _MERGE, _MAP, _SEQ = (
    "tag:yaml.org,2002:" + kind for kind in ("str", "int", "float", "bool", "null", "merge", "map", "seq"))


class _Resolver(BaseResolver):
    """The implicit types of plain scalars by YAML 1.1, as the model file has always been read."""


for _tag, _pattern, _first in [
        (_BOOL, r"""^(?:yes|Yes|YES|no|No|NO|true|True|TRUE|false|False|FALSE|on|On|ON|off|Off|OFF)$""",
         "yYnNtTfFoO"),
        (_FLOAT, r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?
                   |\.[0-9][0-9_]*(?:[eE][-+][0-9]+)?
                   |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", "-+0123456789."),
        (_INT, r"""^(?:[-+]?0b[0-1_]+
                 |[-+]?0[0-7_]+
                 |[-+]?(?:0|[1-9][0-9_]*)
                 |[-+]?0x[0-9a-fA-F_]+
                 |[-+]?[1-9][0-9_]*(?::[0-5]?[0-9])+)$""", "-+0123456789"),
        (_MERGE, r"^(?:<<)$", "<"),
        (_NULL, r"^(?: ~ |null|Null|NULL | )$", ["~", "n", "N", ""]),
        ("tag:yaml.org,2002:timestamp", r"""^(?:[0-9][0-9][0-9][0-9]-[0-9][0-9]-[0-9][0-9]
                   |[0-9][0-9][0-9][0-9] -[0-9][0-9]? -[0-9][0-9]?
                    (?:[Tt]|[ \t]+)[0-9][0-9]?
                    :[0-9][0-9] :[0-9][0-9] (?:\.[0-9]*)?
                    (?:[ \t]*(?:Z|[-+][0-9][0-9]?(?::[0-9][0-9])?))?)$""", "0123456789"),
        ("tag:yaml.org,2002:value", r"^(?:=)$", "=")]:
    _Resolver.add_implicit_resolver_base(_tag, re.compile(_pattern, re.X), list(_first))


def _sexagesimal(text: str, kind: type) -> Any:
    """A base-60 number such as 1:30 (YAML 1.1), summed from the last place as YAML 1.1 readers do."""
    places = text.split(":", 1000)
    if len(places) > 1000:
        raise ValueError("too many places")
    value, base = kind(0), 1
    for place in reversed(places):
        value += kind(place) * base
        base *= 60
    return value


def _scalar(tag: str, text: str) -> Any:
    """The value of a scalar of YAML's int, float, bool or null type (ValueError when unreadable)."""
    if tag == _NULL:
        return None
    if tag == _BOOL:
        return {"yes": True, "no": False, "true": True, "false": False, "on": True, "off": False}[text.lower()]
    text = text.replace("_", "")
    sign = -1 if text[:1] == "-" else 1
    body = text[1:] if text[:1] in "+-" else text
    if tag == _FLOAT:
        body = body.lower()
        if body == ".inf":
            return sign * float("inf")
        if body == ".nan":
            return float("nan")
        return sign * (_sexagesimal(body, float) if ":" in body else float(body))
    if body == "0":
        return 0
    if body.startswith("0b"):
        return sign * int(body[2:], 2)
    if body.startswith("0x"):
        return sign * int(body[2:], 16)
    if body[0] == "0":
        return sign * int(body, 8)
    return sign * (_sexagesimal(body, int) if ":" in body else int(body))


class _Replay:
    """The parser's side of ruamel's Composer, over events that were checked already."""

    def __init__(self, events: list):
        self._events = events
        self._next = 0

    def check_event(self, *choices: type) -> bool:
        if self._next >= len(self._events):
            return False
        return not choices or isinstance(self._events[self._next], choices)

    def peek_event(self) -> Any:
        return self._events[self._next]

    def get_event(self) -> Any:
        event = self._events[self._next]
        self._next += 1
        return event


class _Source:
    """What ruamel's Composer reads from its loader: the checked events and the resolver."""

    max_depth = 0

    def __init__(self, events: list):
        self._composer = None
        self._parser = _Replay(events)
        self._resolver = _Resolver()


def compose(text: str, problems: Problems) -> Node | None:
    """The positioned tree of a YAML text.

    Parameters
    ----------
    text : str
        The YAML text.
    problems : Problems
        Receives every problem: invalid YAML, aliases, anchors, too deep, merge keys, keys
        that are not strings, duplicate keys, unsupported tags, unreadable numbers.

    Returns
    -------
    Node or None
        The root, None where there is no document to read (empty, invalid YAML, aliases, too
        deep).  A node whose own problem is reported holds `REPORTED`.
    """
    try:
        events = _checked_events(text, problems)
        if events is None:
            return None
        with warnings.catch_warnings():  # a reused anchor: refused already, not to be printed
            warnings.simplefilter("ignore")
            root = Composer(loader=_Source(events)).get_single_node()
    except YAMLError as error:
        _yaml_error(problems, error)
        return None
    except (RecursionError, MemoryError):
        problems.add(None, "yaml", "the YAML is nested too deeply")
        return None
    if root is None:
        problems.add(None, "model", "the file is empty (expected a mapping)")
        return None
    return _convert(problems, root, "")


def _yaml_error(problems: Problems, error: YAMLError) -> None:
    mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
    at = (mark.line + 1, mark.column + 1) if mark is not None else None
    if isinstance(error, MarkedYAMLError):
        parts = [part for part in (error.context, error.problem) if part]
        message = ", ".join(parts) if parts else "invalid YAML"
    elif isinstance(error, ReaderError):
        message = f"character {chr(error.character)!r} is not allowed in YAML" \
            if isinstance(error.character, int) else str(error.reason)
    else:
        message = str(error)
    problems.add(at, "yaml", f"invalid YAML: {message}")


def _checked_events(text: str, problems: Problems) -> list | None:
    """The parser's events, with anchors and aliases refused and the nesting bounded (alias bombs).

    None where the document must not be composed: an alias, or nesting beyond `MAX_YAML_DEPTH`
    (where the scan stops at once).
    """
    events = []
    depth = 0
    ok = True
    reader = YAML(typ="safe", pure=True)
    reader.version = (1, 1)  # the parser's rules where YAML 1.2 differs, as the file has always been read
    # per open collection: [a block mapping, the number of its nodes so far] (keys and values alternate)
    open_collections: list[list] = []
    previous = None
    for event in reader.parse(text):
        if isinstance(event, ScalarEvent) and event.value == "" and event.style is None and open_collections \
                and open_collections[-1][0] and open_collections[-1][1] % 2 == 1 and isinstance(previous, ScalarEvent):
            _mark_after_colon(text, previous, event)
        if isinstance(event, (ScalarEvent, AliasEvent, MappingEndEvent, SequenceEndEvent)):
            if isinstance(event, (MappingEndEvent, SequenceEndEvent)) and open_collections:
                open_collections.pop()
            if open_collections:
                open_collections[-1][1] += 1
        elif isinstance(event, (MappingStartEvent, SequenceStartEvent)):
            open_collections.append([isinstance(event, MappingStartEvent) and not event.flow_style, 0])
        previous = event
        mark = event.start_mark
        if isinstance(event, AliasEvent):
            problems.add((mark.line + 1, mark.column + 1), "yaml", f"aliases ('*{event.anchor}') are not supported")
            ok = False
        elif getattr(event, "anchor", None) is not None:
            problems.add((mark.line + 1, mark.column + 1), "yaml", f"anchors ('&{event.anchor}') are not supported")
        if isinstance(event, (MappingStartEvent, SequenceStartEvent)):
            depth += 1
            if depth > MAX_YAML_DEPTH:
                problems.add((mark.line + 1, mark.column + 1), "yaml",
                             f"the YAML is nested too deeply (more than {MAX_YAML_DEPTH} levels)")
                return None
        elif isinstance(event, (MappingEndEvent, SequenceEndEvent)):
            depth -= 1
        events.append(event)
    return events if ok else None


def _mark_after_colon(text: str, key: Any, value: Any) -> None:
    """Place an empty value of a block mapping just after its key's ':', as YAML's reference parser
    does (ruamel.yaml marks it at the next token, which may be the next line's key)."""
    end = key.end_mark
    index = end.index
    while index < len(text) and text[index] in " \t":
        index += 1
    if index < len(text) and text[index] == ":":
        mark = copy.copy(end)
        mark.index, mark.column = index + 1, end.column + (index + 1 - end.index)
        value.start_mark = value.end_mark = mark


def _convert(problems: Problems, node: Any, where: str) -> Node:
    line, column = node.start_mark.line + 1, node.start_mark.column + 1
    tag = node.tag
    if isinstance(node, MappingNode) and tag != _MAP or isinstance(node, SequenceNode) and tag != _SEQ:
        problems.add((line, column), where, f"unsupported YAML value (tag {tag})")
        return Node("scalar", REPORTED, line, column, tag=tag)
    if isinstance(node, MappingNode):
        result = Node("map", {}, line, column, tag=tag)
        first_lines: dict[str, int] = {}
        for key_node, value_node in node.value:
            key_at = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            if key_node.tag == _MERGE:
                problems.add(key_at, where, "merge keys ('<<') are not supported")
                continue
            if not isinstance(key_node, ScalarNode) or key_node.tag != _STR:
                problems.add(key_at, where, f"keys must be strings, got {key_node.value!r} (quote it)"
                             if isinstance(key_node, ScalarNode) else "keys must be strings")
                continue
            key = key_node.value
            child_where = f"{where}.{key}" if where else key
            if key in result.value:
                problems.add(key_at, child_where, f"duplicate key '{key}' (first at line {first_lines[key]})")
                continue
            first_lines[key] = key_at[0]
            result.value[key] = _convert(problems, value_node, child_where)
            result.keys[key] = Node("scalar", key, *key_at, plain=key_node.style is None)
        return result
    if isinstance(node, SequenceNode):
        return Node("seq", [_convert(problems, item, f"{where}[{index}]") for index, item in enumerate(node.value)],
                    line, column, tag=tag)
    plain = node.style is None and node.start_mark.line == node.end_mark.line
    if tag == _STR:
        return Node("scalar", node.value, line, column, plain, tag)
    if tag in (_INT, _FLOAT, _BOOL, _NULL):
        try:
            value = _scalar(tag, node.value)
        except (ValueError, KeyError, IndexError, OverflowError):
            problems.add((line, column), where, f"cannot read the value {node.value!r}")
            value = REPORTED
        return Node("scalar", value, line, column, plain, tag)
    problems.add((line, column), where, f"unsupported YAML value (tag {tag})")
    return Node("scalar", REPORTED, line, column, plain, tag)


def scalar_nodes(text: str) -> dict[str, Node]:
    """Dotted key -> scalar node of every mapping entry of a model file's text, where it reads.

    Parameters
    ----------
    text : str
        A model file's text.

    Returns
    -------
    dict of str to Node
        Empty where the text is not a YAML mapping this module reads without a problem.
    """
    problems = Problems("")
    root = compose(text, problems)
    nodes: dict[str, Node] = {}

    def walk(node: Node, prefix: str) -> None:
        if node.kind == "map":
            for key, child in node.value.items():
                walk(child, f"{prefix}{key}.")
        elif node.kind == "scalar":
            nodes[prefix[:-1]] = node
    if root is not None and not problems.items:
        walk(root, "")
    return nodes
