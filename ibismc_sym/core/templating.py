"""The Jinja2 environment of the code generators and reports.

The templates live in the repository's top-level templates/ folder, which the
package build maps to the package `ibismc_sym.templates` (pyproject.toml);
jinja2's PackageLoader reads them from that package, so an installed wheel finds
them as a checkout does.  The compiled templates are cached in the tool's cache folder
(`ibismc_sym.core.cbuild.cache_dir`), by the sha1 of each template's source.
"""

from __future__ import annotations

import functools
from typing import Callable, Mapping

import jinja2
import jinja2.bccache

from ibismc_sym.core.cbuild import cache_dir

__all__ = ["TEMPLATE_PACKAGE", "environment", "render"]

TEMPLATE_PACKAGE = "ibismc_sym.templates"


@functools.lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    """The shared environment: strict undefined, no autoescape (C, Python, Markdown targets).

    Returns
    -------
    jinja2.Environment
    """
    env = jinja2.Environment(
        loader=jinja2.PackageLoader(TEMPLATE_PACKAGE, ""),
        bytecode_cache=_bytecode_cache(),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )
    env.filters["chomp"] = _chomp
    return env


class _Bytecode(jinja2.FileSystemBytecodeCache):
    """jinja2's cache of compiled templates (keyed by each template's source), which a folder that
    cannot be written only leaves unfilled."""

    def dump_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        try:
            super().dump_bytecode(bucket)
        except OSError:
            pass


def _bytecode_cache() -> jinja2.BytecodeCache | None:
    """Compiling the code generators' templates costs 0.2-0.3 s a command; their compiled form is kept
    in the tool's cache folder, where it can be made."""
    folder = cache_dir() / "templates"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return _Bytecode(str(folder))


def _chomp(text: str) -> str:
    """A macro's lines without their last newline: called on a line of its own, it adds none."""
    return text[:-1] if text.endswith("\n") else text


def render(template: str, filters: Mapping[str, Callable] | None = None, **context: object) -> str:
    """Render a template by name (e.g. ``"controller.c.j2"``), with trailing blanks removed.

    Parameters
    ----------
    template : str
        Path of the template inside templates/, with ``/`` as separator.
    filters : mapping of str to callable, optional
        Extra Jinja filters for this template (e.g. a number format of a report).
    **context
        The template's variables.

    Returns
    -------
    str
        The text, each line without trailing blanks, ending in one newline.
    """
    env = environment()
    if filters:
        env = env.overlay()
        env.filters.update(filters)
    text = env.get_template(template).render(**context)
    # No trailing blanks, one final newline: byte-stable output.
    return "\n".join(line.rstrip() for line in text.splitlines()).rstrip("\n") + "\n"
