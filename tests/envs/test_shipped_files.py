"""Scenarios and policies ship inside the package, so an installed hri_sim finds them anywhere."""
from pathlib import Path

import pytest

from hri_sim.envs.diver_command import scenario_path, scenarios_dir
from hri_sim.envs.policies import load_policy, policies_dir
from hri_sim.scenario.commands import _resolve

REPO = Path(__file__).resolve().parents[2]


def test_shipped_folders_are_the_repository_folders_here():
    # This checkout is installed editable: the packages map onto the folders people edit.
    assert scenarios_dir().resolve() == (REPO / "envs").resolve()
    assert policies_dir().resolve() == (REPO / "policies").resolve()


def test_names_resolve_from_any_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert scenario_path("macro") == scenarios_dir() / "macro.toml"
    assert _resolve("envs/imperative_close.toml") == scenarios_dir() / "imperative_close.toml"
    assert _resolve("imperative_close") == scenarios_dir() / "imperative_close.toml"
    assert load_policy("tag_approach_cem.json").name == "linear"  # found among the shipped policies
    with pytest.raises(FileNotFoundError, match="not found"):
        scenario_path("no_such_scenario")
    # A path that exists is taken as it is, before any shipped file of that name.
    own = tmp_path / "macro.toml"
    own.write_text((scenarios_dir() / "macro.toml").read_text())
    assert scenario_path("macro.toml") == Path("macro.toml")
