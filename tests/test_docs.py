"""The documentation's examples run and show what the code returns: every docstring example of
every module (doctest), and every Python block of the README.

In a README block, a line ``expression  # ... -> EXPECTED`` is checked: the expression's repr must
match ``EXPECTED``, where ``...`` stands for any text (doctest's ELLIPSIS). Other comments describe
and are not checked.
"""
import ast
import doctest
import importlib
import pkgutil
import re
from pathlib import Path

import pytest

import hri_sim

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
_EXPECT = re.compile(r"#.*?\s->\s(?P<want>.+?)\s*$")


def _modules_with_examples() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(hri_sim.__path__, "hri_sim."):
        spec = importlib.util.find_spec(info.name)
        if spec and spec.origin and spec.origin.endswith(".py") and ">>>" in Path(spec.origin).read_text("utf-8"):
            names.append(info.name)
    return sorted(names)


def readme_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text("utf-8"), re.DOTALL)


def run_block(source: str, name: str) -> int:
    """Run one block statement by statement; check every ``# -> EXPECTED`` line; return how many
    were checked."""
    lines = source.splitlines()
    namespace: dict = {"__name__": name}
    checker = doctest.OutputChecker()
    checked = 0
    for node in ast.parse(source).body:
        code = ast.Module(body=[node], type_ignores=[])
        match = _EXPECT.search(lines[node.end_lineno - 1]) if isinstance(node, ast.Expr) else None
        if match is None:
            exec(compile(code, name, "exec"), namespace)  # noqa: S102  (the README's own code)
            continue
        got = repr(eval(compile(ast.Expression(node.value), name, "eval"), namespace))
        want = match.group("want")
        assert checker.check_output(want + "\n", got + "\n", doctest.ELLIPSIS), (
            f"{name}, line {node.end_lineno}: {ast.unparse(node.value)} is {got}, the README says {want}")
        checked += 1
    return checked


MODULES = _modules_with_examples()


def test_the_package_has_docstring_examples_to_run():
    # The scan above must find the examples the package is known to carry, or the test below
    # would pass on nothing.
    assert {"hri_sim.tags", "hri_sim.tags.detect", "hri_sim.world", "hri_sim.envs", "hri_sim.language"} <= set(MODULES)


@pytest.mark.parametrize("module", MODULES)
def test_docstring_examples_run(module):
    result = doctest.testmod(importlib.import_module(module), verbose=False)
    assert result.attempted > 0 and result.failed == 0, result


@pytest.mark.parametrize("index", range(len(readme_blocks())))
def test_readme_python_block_runs(index):
    run_block(readme_blocks()[index], f"README.md python block {index}")


def test_readme_blocks_show_their_results():
    # The tag, language and perception examples state what they return.
    assert sum(run_block(b, f"README.md python block {i}") for i, b in enumerate(readme_blocks())
               if "-> " in b) >= 4


def test_a_wrong_result_in_a_block_is_reported():
    with pytest.raises(AssertionError, match=r"line 2: x \+ 1 is 2, the README says 3"):
        run_block("x = 1\nx + 1  # -> 3\n", "example")
    assert run_block("x = [1, 2, 3]\nx  # a list -> [1, ...]\n", "example") == 1


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_readme_contents_list_every_section_and_their_links_resolve():
    text = README.read_text("utf-8")
    headings = re.findall(r"^## (.+)$", text, re.MULTILINE)
    contents = re.search(r"^\*\*Contents\.\*\*(.*?)\n\n", text, re.MULTILINE | re.DOTALL).group(1)
    links = re.findall(r"\[([^\]]+)\]\(#([^)]+)\)", contents)
    anchors = {_anchor(h) for h in headings}
    assert all(a in anchors for _, a in links), [a for _, a in links if a not in anchors]
    # Every section after the set-up commands is listed, in order.
    assert [a for _, a in links] == [_anchor(h) for h in headings[1:]]


def test_every_stage_says_what_it_is():
    """Each sub-package opens with a sentence on its role, and the package lists them all."""
    stages = sorted(info.name for info in pkgutil.iter_modules(hri_sim.__path__) if info.ispkg)
    assert stages, "no sub-packages found"
    for name in stages:
        doc = (importlib.import_module(f"hri_sim.{name}").__doc__ or "").strip()
        first = doc.splitlines()[0] if doc else ""
        assert len(first.split()) >= 6 and "progress" not in first.lower(), f"hri_sim.{name}: {first!r}"
        assert f":mod:`hri_sim.{name}`" in hri_sim.__doc__, f"hri_sim's docstring does not list {name}"
