"""Every scenario in envs/ with an [expect] table, run headless as a real episode (MuJoCo world,
rendered camera, detector, tracker, language, controller), must meet its expected outcome."""
from pathlib import Path

import pytest

from hri_sim.scenario import load_scenario, run_scenario

ENVS = Path(__file__).resolve().parents[2] / "envs"
SCENARIOS = sorted(p for p in ENVS.glob("*.toml") if load_scenario(p).expect is not None)


def test_the_required_scenarios_are_all_there():
    names = {p.stem for p in SCENARIOS}
    assert {"imperative_close", "numeric_parameter", "macro", "far_approach", "turbid",
            "out_of_grammar", "timeout", "two_tags"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_meets_its_expected_outcome(path, tmp_path):
    result = run_scenario(path, out_dir=tmp_path, video=False, plots=False)
    failed = [f"{c.name}: expected {c.expected}, got {c.got}" for c in result.checks if not c.passed]
    assert result.passed, f"{path.name}: " + "; ".join(failed)
    assert (tmp_path / "report.json").is_file()
    # The robot acted only on what it read: every executed command came from an accepted sentence.
    accepted = [c for e in result.report["events"] if e["type"] == "accepted" for c in e["commands"]]
    executed = [e["command"] for e in result.report["executed"]]
    assert executed == accepted[:len(executed)]
    # A token the language ignored ('go' after a rejected sentence) says so in its own record.
    events = result.report["events"]
    ignored = [(e["t"], e["token"], f"ignored by the language: {e['reason']}") for e in events if e["type"] == "ignored"]
    noted = [(k["t"], k["token"], k["note"]) for k in result.report["tokens"]
             if k.get("note", "").startswith("ignored")]
    assert noted == ignored
    assert all(k["used"] for k in result.report["tokens"] if k.get("note", "").startswith("ignored"))
