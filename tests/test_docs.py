"""The docs cannot drift from the code: the architecture's module table lists exactly the package's
modules and every module or subpackage it names exists, its diagram shows exactly the import-linter
contract's layers in order,
the exit statuses are documented as their one table (ibismc_sym.core.errors.EXIT_MEANINGS)
says, and no link leads out of the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from test_layers import contract_layers

from ibismc_sym.core.errors import EXIT_MEANINGS, ExitStatus

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))


def section(text: str, heading: str) -> str:
    """The text under a Markdown heading, up to the next heading of the same or a higher level.

    Parameters
    ----------
    text : str
    heading : str
        The heading line, e.g. "## Exit status".

    Returns
    -------
    str
    """
    level = len(heading) - len(heading.lstrip("#"))
    lines = text.splitlines()
    start = lines.index(heading) + 1
    for end in range(start, len(lines)):
        if re.match(rf"#{{1,{level}}} ", lines[end]):
            return "\n".join(lines[start:end])
    return "\n".join(lines[start:])


def table_rows(text: str) -> list[list[str]]:
    """The body rows of the first Markdown table in a text, as stripped cells.

    Parameters
    ----------
    text : str

    Returns
    -------
    list of list of str
    """
    rows = []
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            rows.append(cells)
        elif rows:
            break
    return [r for r in rows[2:]]  # the header and its rule first


# --- the architecture's module table --------------------------------------------------------------

def package_modules() -> set[str]:
    """Every module of the package, as its path under ibismc_sym/ ("core/errors.py").

    Returns
    -------
    set of str
    """
    package = ROOT / "ibismc_sym"
    return {p.relative_to(package).as_posix() for p in package.rglob("*.py")}


ARCHITECTURE = ROOT / "docs" / "architecture.md"


def readme_module_table() -> list[tuple[str, str, str]]:
    """(layer, module, job) of each row of docs/architecture.md's table "The code, module by module".

    Returns
    -------
    list of (str, str, str)
    """
    rows = table_rows(section(ARCHITECTURE.read_text(), "## The code, module by module"))
    out = []
    for row in rows:
        assert len(row) == 3, f"a row of the module table is not (layer, module, job): {row}"
        module = re.fullmatch(r"`([^`]+\.py)`", row[1])
        assert module, f"the module cell is not one `path.py`: {row[1]!r}"
        out.append((row[0], module.group(1), row[2]))
    return out


def test_the_architecture_lists_every_module_and_no_other():
    listed = [m for _, m, _ in readme_module_table()]
    duplicated = sorted({m for m in listed if listed.count(m) > 1})
    missing = sorted(package_modules() - set(listed))
    unknown = sorted(set(listed) - package_modules())
    assert not duplicated, f"docs/architecture.md's module table lists these more than once: {duplicated}"
    assert not missing, f"modules of ibismc_sym/ missing from docs/architecture.md's module table: {missing}"
    assert not unknown, f"docs/architecture.md's module table names modules that do not exist: {unknown}"


def test_the_architecture_table_puts_each_module_in_its_layer():
    """The layer column is the module's subpackage, and the layers come bottom first."""
    order = [layer.removeprefix("ibismc_sym.") for layer in reversed(contract_layers())]
    seen = []
    for layer, module, job in readme_module_table():
        assert job, f"{module} has no job in docs/architecture.md's module table"
        expected = module.split("/")[0] if "/" in module else module.removesuffix(".py")
        if module == "__init__.py":
            assert layer == "(the package face)"
            continue
        assert layer == expected, f"docs/architecture.md: {module} is in the layer {expected}, not {layer!r}"
        if not seen or seen[-1] != layer:
            seen.append(layer)
    assert seen == order, f"docs/architecture.md's module table: the layers are not bottom first as {order}"


def test_every_module_the_architecture_names_exists_and_every_subpackage_is_named():
    text = ARCHITECTURE.read_text()
    package = ROOT / "ibismc_sym"
    named = set(re.findall(r"`(?:ibismc_sym/)?((?:[a-z_]+/)*[a-z_]+\.py)`", text))
    named |= {m for m in re.findall(r"\(`([a-z_]+\.py)`", text)}
    def exists(name: str) -> bool:  # a path from the package or the checkout, or a bare module name in the package
        return (package / name).is_file() or (ROOT / name).is_file() or ("/" not in name and any(package.rglob(name)))
    missing = sorted(n for n in named if not exists(n))
    assert not missing, f"docs/architecture.md names modules that do not exist: {missing}"
    folders = sorted(p.parent.relative_to(package).as_posix() for p in package.rglob("__init__.py")
                     if p.parent != package and p.parent.name != "templates")
    unnamed = [f for f in folders if f"{f}/" not in text]
    assert not unnamed, f"docs/architecture.md leaves out the subpackages {unnamed}"


# --- the architecture's diagram -------------------------------------------------------------------

def diagram_layers() -> list[str]:
    """The layers of docs/architecture.md's Mermaid diagram, in the order it declares them.

    Returns
    -------
    list of str
    """
    text = (ROOT / "docs" / "architecture.md").read_text()
    blocks = re.findall(r"```mermaid\n(.*?)```", text, re.S)
    assert len(blocks) == 1, "docs/architecture.md has one Mermaid diagram"
    nodes = re.findall(r'^\s*(\w+)\["(ibismc_sym[\w.]*)<br/>', blocks[0], re.M)
    ids = {node: module for node, module in nodes}
    chains = [line.strip() for line in blocks[0].splitlines() if "-->" in line]
    assert len(chains) == 1, "the diagram's arrows are one chain, top to bottom"
    chain = [ids[n.strip()] for n in chains[0].split("-->")]
    assert chain == [module for _, module in nodes], "the chain of arrows follows the order of the boxes"
    return chain


def test_the_diagram_shows_the_contracts_layers_in_order():
    assert diagram_layers() == contract_layers()


def test_the_architecture_page_names_every_layer():
    text = (ROOT / "docs" / "architecture.md").read_text()
    for layer in contract_layers():
        name = layer.removeprefix("ibismc_sym.")
        assert f"**{name}**" in text, f"docs/architecture.md does not say what {name} does"


def test_the_architecture_page_is_linked():
    assert "(docs/architecture.md)" in README.read_text()
    assert "(architecture.md)" in (ROOT / "docs" / "index.md").read_text()


# --- the exit statuses -----------------------------------------------------------------------------

def _split_top_level(text: str) -> list[str]:
    """Split "0 ok, 1 internal error (a, b), 2 ..." at the commas outside parentheses that a status follows."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += {"(": 1, ")": -1}.get(ch, 0)
        if ch == "," and depth == 0 and re.match(r",\s+\d+ ", text[i:]):
            parts.append(text[start:i].strip())
            start = i + 1
    parts.append(text[start:].strip())
    return parts


def readme_exit_statuses() -> list[tuple[int, str]]:
    """(status, text) of each status the README's "Exit status:" paragraph lists.

    Returns
    -------
    list of (int, str)
    """
    paragraphs = re.split(r"\n\s*\n", README.read_text())
    (paragraph,) = [p for p in paragraphs if p.startswith("Exit status:")]
    body = " ".join(paragraph.removeprefix("Exit status:").split())
    out = []
    for part in _split_top_level(body):
        number, text = re.fullmatch(r"(\d+) (.*)", part, re.S).groups()
        out.append((int(number), text))
    return out


def cli_exit_statuses() -> list[tuple[int, str]]:
    """(status, meaning cell) of each row of docs/cli.md's exit-status table.

    Returns
    -------
    list of (int, str)
    """
    rows = table_rows(section((ROOT / "docs" / "cli.md").read_text(), "## Exit status"))
    return [(int(row[0]), row[1]) for row in rows]


def _says(text: str, meaning: str) -> bool:
    """The text starts with the meaning, as a whole: prose may follow it, not a longer word."""
    return text.startswith(meaning) and not re.match(r"\w", text[len(meaning):len(meaning) + 1])


@pytest.mark.parametrize("where,statuses", [("README.md", readme_exit_statuses), ("docs/cli.md", cli_exit_statuses)])
def test_the_exit_statuses_are_documented_as_their_table_says(where, statuses):
    documented = statuses()
    assert [n for n, _ in documented] == [int(s) for s in EXIT_MEANINGS], \
        f"{where} lists the statuses {[n for n, _ in documented]}, the table {[int(s) for s in EXIT_MEANINGS]}"
    wrong = [f"{n}: {text!r} does not start with {EXIT_MEANINGS[ExitStatus(n)]!r}"
             for n, text in documented if not _says(text, EXIT_MEANINGS[ExitStatus(n)])]
    assert not wrong, f"{where}'s exit statuses differ from ibismc_sym.core.errors.EXIT_MEANINGS:\n  " \
        + "\n  ".join(wrong)


def test_every_status_has_a_meaning():
    assert set(EXIT_MEANINGS) == set(ExitStatus)


def test_the_exit_status_readers_catch_a_wrong_meaning():
    assert _split_top_level("0 ok, 1 bad (a, 2 b), 3 c") == ["0 ok", "1 bad (a, 2 b)", "3 c"]
    assert _says("too large or too slow (the budget)", "too large or too slow")
    assert not _says("success", "ok") and not _says("oks", "ok")


# --- links ---------------------------------------------------------------------------------------

LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: p.relative_to(ROOT).as_posix())
def test_links_stay_inside_the_repository(page):
    """Every relative link resolves to a file of the repository; none is an absolute path."""
    bad = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue  # a web address, or an anchor on the same page
        path = (page.parent / target.split("#")[0]).resolve()
        if target.startswith("/") or not path.is_relative_to(ROOT) or not path.exists():
            bad.append(target)
    assert not bad, f"{page.name} links to files outside the repository or missing: {bad}"
