"""The environments' class docstrings are their specification (Gymnasium's style): the Arguments
table lists every keyword of ``__init__`` with its real default, and nothing else."""
import ast
import math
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


def _cells(cls, section: str) -> list[list[str]]:
    """The cells of each row of the table under ``## {section}`` of the class docstring."""
    text = inspect.getdoc(cls).split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in row.split("|")] for row in re.findall(r"^\|(.+)\|$", text, re.MULTILINE)]


def _arguments_table(cls) -> dict:
    table = {}
    for cells in _cells(cls, "Arguments"):
        if cells[0] in ("Argument", "") or set(cells[0]) <= {"-"}:
            continue
        names = [n.strip() for n in cells[0].split(",")]
        defaults = _split_top_level(cells[1])
        assert len(names) == len(defaults), cells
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


def _bound(text: str) -> float:
    """A table bound: a number, or a multiple or fraction of π (``-π/2``)."""
    text = text.replace("−", "-")
    m = re.fullmatch(r"(-?)(\d*)π(?:/(\d+))?", text)
    if m:
        sign, k, div = m.groups()
        return (-1 if sign else 1) * (int(k) if k else 1) * math.pi / (int(div) if div else 1)
    return float(text)


def _table_rows(cls, section: str) -> dict[int, tuple[float, float]]:
    """``{index: (min, max)}`` of the numbered rows of one of the docstring's tables."""
    rows = {}
    for cells in _cells(cls, section):
        if not re.fullmatch(r"\d+(-\d+)?", cells[0]):
            continue
        lo_i, _, hi_i = cells[0].partition("-")
        for i in range(int(lo_i), int(hi_i or lo_i) + 1):
            assert i not in rows, (section, i)
            rows[i] = (_bound(cells[2]), _bound(cells[3]))
    return rows


@pytest.mark.parametrize("section", ["Action Space", "Observation Space"])
@pytest.mark.parametrize("cls", [TagApproachEnv, DiverCommandEnv], ids=lambda c: c.__name__)
def test_the_action_and_observation_tables_are_the_spaces(cls, section):
    """Every action and every feature is documented, each row with the space's bounds."""
    env = cls()
    space = env.action_space if section == "Action Space" else env.observation_space
    rows = _table_rows(cls, section)
    assert sorted(rows) == list(range(space.shape[0]))
    for i, (lo, hi) in rows.items():
        got = (float(space.low[i]), float(space.high[i]))
        assert math.isclose(got[0], lo, rel_tol=1e-6) and math.isclose(got[1], hi, rel_tol=1e-6), (i, (lo, hi), got)


@pytest.mark.parametrize("section", ["Action Space", "Observation Space"])
def test_diver_commands_tables_repeat_tag_approachs_rows_word_for_word(section):
    """Each class docstring is the env's whole specification (``help(env)``), so DiverCommand's
    tables repeat the rows it shares with TagApproach; they must not drift apart."""
    numbered = [c for c in _cells(TagApproachEnv, section) if re.fullmatch(r"\d+(-\d+)?", c[0])]
    assert numbered and all(c in _cells(DiverCommandEnv, section) for c in numbered)


def test_the_first_second_read_is_the_one_the_description_states():
    """TagApproach's description counts the seeds whose card is read in full while the robot
    holds still for the first second; the count is measured here as the text says it was."""
    import numpy as np

    doc = inspect.getdoc(TagApproachEnv)
    stated = int(re.search(r"all 8 on (\d+) of\s+the 40 seeds", doc).group(1))
    env = TagApproachEnv()
    read = 0
    for seed in range(40):
        env.reset(seed=seed)
        for _ in range(10):
            _, _, term, _, info = env.step(np.zeros(4, np.float32))
            if term:
                break
        read += bool(info["is_success"])
    env.close()
    assert read == stated
