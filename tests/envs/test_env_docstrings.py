"""The environments' class docstrings are their specification (Gymnasium's style): the Arguments
table lists every keyword of ``__init__`` with its real default, and nothing else."""
import ast
import inspect
import re

import pytest

from hri_sim.envs import DiverCommandEnv, TagApproachEnv


def _split_top_level(text: str) -> list[str]:
    """``text`` split at the commas that are not inside brackets."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "([{"
        depth -= ch in ")]}"
        if ch == "," and depth == 0:
            parts.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [*parts, cur.strip()]


def _arguments_table(cls) -> dict:
    doc = inspect.getdoc(cls)
    section = doc.split("## Arguments", 1)[1].split("\n## ", 1)[0]
    table = {}
    for row in re.findall(r"^\|(.+)\|$", section, re.MULTILINE):
        cells = [c.strip() for c in row.split("|")]
        if cells[0] in ("Argument", "") or set(cells[0]) <= {"-"}:
            continue
        names = [n.strip() for n in cells[0].split(",")]
        defaults = _split_top_level(cells[1])
        assert len(names) == len(defaults), row
        for n, d in zip(names, defaults):
            table[n] = ast.literal_eval(d)
    return table


@pytest.mark.parametrize("cls", [TagApproachEnv, DiverCommandEnv], ids=lambda c: c.__name__)
def test_the_arguments_table_is_the_signature(cls):
    table = _arguments_table(cls)
    params = {name: p.default for name, p in inspect.signature(cls.__init__).parameters.items() if name != "self"}
    assert set(table) == set(params), (set(table) ^ set(params))
    for name, default in params.items():
        assert table[name] == default, (name, table[name], default)
