"""docs/python-api.md runs: its Python blocks, in order, in one namespace, from a scratch folder
that sees the repository's examples (what a reader pasting them into a notebook would get)."""

from __future__ import annotations

import re

import pytest
from synth_models import ROOT

PAGE = ROOT / "docs" / "python-api.md"


def python_blocks(text: str) -> list[str]:
    """The ```python blocks of a Markdown page, in order.

    Parameters
    ----------
    text : str

    Returns
    -------
    list of str
    """
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


def test_the_block_finder_finds_them():
    assert python_blocks("a\n```python\nx = 1\n```\n```\nnot\n```\n```python\ny = 2\n```\n") == ["x = 1\n", "y = 2\n"]


@pytest.mark.slow
def test_the_python_api_walk_through_runs(tmp_path, monkeypatch, capsys):
    pytest.importorskip("control")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(PAGE.read_text())
    assert len(blocks) >= 7
    namespace: dict = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"{PAGE.name}, block {i + 1}", "exec"), namespace)  # noqa: S102 -- the page's own code
    out = capsys.readouterr().out
    assert "did you mean 'theta'" in out and "<dict>:" in out  # the dict's mistake, located
    assert namespace["run"].status == "ok" and namespace["response"].states.shape == (8, 301)
