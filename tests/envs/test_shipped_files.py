"""Scenarios and policies ship inside the package, so an installed hri_sim finds them anywhere."""
from pathlib import Path

import pytest

from hri_sim.envs.diver_command import scenario_path, scenarios_dir
from hri_sim.envs.policies import load_policy, policies_dir

REPO = Path(__file__).resolve().parents[2]


def test_shipped_folders_are_the_repository_folders_here():
    # This checkout is installed editable: the packages map onto the folders people edit.
    assert scenarios_dir().resolve() == (REPO / "envs").resolve()
    assert policies_dir().resolve() == (REPO / "policies").resolve()


def test_names_resolve_from_any_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert scenario_path("macro") == scenarios_dir() / "macro.toml"
    assert scenario_path("envs/imperative_close.toml") == scenarios_dir() / "imperative_close.toml"
    assert scenario_path("imperative_close") == scenarios_dir() / "imperative_close.toml"
    assert load_policy("tag_approach_cem.json").name == "linear"  # found among the shipped policies
    with pytest.raises(FileNotFoundError, match="not found"):
        scenario_path("no_such_scenario")
    # Only paths that stay inside the shipped folders are looked up there.
    assert scenario_path("envs/../envs/macro.toml") == scenarios_dir() / "macro.toml"
    with pytest.raises(FileNotFoundError, match=r"^scenario '\.\./README\.md' not found"):
        scenario_path("../README.md")
    with pytest.raises(FileNotFoundError, match=r"^policy file not found: \.\./README\.md"):
        load_policy("../README.md")
    # A path that exists is taken as it is, before any shipped file of that name.
    own = tmp_path / "macro.toml"
    own.write_text((scenarios_dir() / "macro.toml").read_text())
    assert scenario_path("macro.toml") == Path("macro.toml")


def test_the_commands_find_shipped_files_as_their_examples_spell_them_from_anywhere(tmp_path, monkeypatch, capsys):
    """``hri-sim render envs/preview.toml`` and ``hri-sim eval policies/NAME.json`` work outside
    the checkout as they do in it (the help's examples spell the repository's folders)."""
    from hri_sim.cli import main
    from hri_sim.world.commands import _scenario_world

    monkeypatch.chdir(tmp_path)
    (tmp_path / "envs").mkdir()  # a folder of one's own by that name does not hide them
    world, duration, _ = _scenario_world("envs/preview.toml")
    assert duration > 0 and world.cards
    assert load_policy("policies/tag_approach_cem.json").name == "linear"
    # A folder is named as one, not reported missing.
    (tmp_path / "mine").mkdir()
    for argv, what in ((["run", "mine"], "scenario 'mine' is a directory"),
                       (["render", "mine", "-o", "x.png"], "scenario 'mine' is a directory"),
                       (["eval", "mine", "--env", "hri_sim/TagApproach-v0"], "policy 'mine' is a directory")):
        assert main(argv) == 2
        assert what in capsys.readouterr().err
