"""``hri-sim render`` and malformed inputs: scenario files and MJCF assets."""
from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import pytest

from hri_sim.cli import main
from hri_sim.world import WorldConfig
from hri_sim.world.builder import asset_path, build_model

ROOT = Path(__file__).resolve().parents[2]
PREVIEW = ROOT / "envs" / "preview.toml"


def test_render_writes_the_robot_and_chase_frames(tmp_path, capsys):
    for camera in ("robot", "chase"):
        out = tmp_path / f"{camera}.png"
        assert main(["render", str(PREVIEW), "--time", "1", "--camera", camera, "-o", str(out)]) == 0
        img = cv2.imread(str(out))
        assert img is not None and img.shape == (480, 640, 3)
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("text, fragments", [
    ('[world]\nwater = "murky"\n', ["[world] water", "valid presets: I, III, 1C, 5C, 9C"]),
    ("[world\n", ["not valid TOML"]),
    ('[[diver.cards]]\nvalue = 3\nt_start = 0\n', ["[[diver.cards]] #1", "missing t_end"]),
])
def test_render_reports_a_bad_scenario_in_one_line(tmp_path, capsys, text, fragments):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["render", str(bad), "-o", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err
    for f in fragments:
        assert f in err


@pytest.mark.parametrize("argv, fragment", [
    (["--camera", "front"], "cameras: robot, chase"),
    (["--time", "-1"], "--time"),
    (["--time", "1e9"], "--time must be within the scenario's duration, [0, "),
    (["-o", "frame.gif"], ".png"),
])
def test_render_reports_bad_options(tmp_path, capsys, argv, fragment):
    args = ["render", str(PREVIEW), "-o", str(tmp_path / "f.png")] + argv
    if argv[0] == "-o":
        args = ["render", str(PREVIEW), "-o", str(tmp_path / argv[1])]
    assert main(args) == 2
    assert fragment in capsys.readouterr().err


def test_render_bounds_the_time_it_renders_not_the_time_given(tmp_path, capsys):
    """``--time`` is rounded to the physics step first: a time that rounds to the scenario's end
    is rendered there, and one that rounds beyond it is refused."""
    short = tmp_path / "short.toml"
    short.write_text("[scenario]\nduration = 1.0\n")
    assert main(["render", str(short), "--time", "1.002", "-o", str(tmp_path / "end.png")]) == 0
    assert "1.0" in capsys.readouterr().out and (tmp_path / "end.png").is_file()
    assert main(["render", str(short), "--time", "1.003", "-o", str(tmp_path / "past.png")]) == 2
    assert "--time must be within the scenario's duration, [0, 1] s" in capsys.readouterr().err
    assert not (tmp_path / "past.png").exists()


def test_render_refuses_outputs_it_cannot_write_before_rendering(tmp_path, capsys):
    import os
    import subprocess
    import sys

    # A name that is not valid UTF-8 crashed the process inside OpenCV's imwrite (exit 139).
    odd = os.path.join(str(tmp_path), os.fsdecode(b"f\xff.png"))
    r = subprocess.run([sys.executable, "-m", "hri_sim.cli", "render", str(PREVIEW), "--time", "0", "-o", odd],
                       capture_output=True, text=True, errors="replace", cwd=ROOT)
    assert r.returncode == 2 and "-o" in r.stderr and "not valid UTF-8" in r.stderr and r.stderr.count("\n") == 1, r
    assert main(["render", str(PREVIEW), "-o", str(tmp_path / "none" / "f.png")]) == 2
    assert "-o: the folder" in capsys.readouterr().err and not (tmp_path / "none").exists()
    (tmp_path / "d.png").mkdir()
    assert main(["render", str(PREVIEW), "-o", str(tmp_path / "d.png")]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_render_of_a_missing_file(tmp_path, capsys):
    assert main(["render", str(tmp_path / "none.toml"), "-o", str(tmp_path / "f.png")]) == 2
    assert "not found" in capsys.readouterr().err


@pytest.fixture
def assets(tmp_path):
    d = tmp_path / "assets"
    shutil.copytree(asset_path(""), d, ignore=shutil.ignore_patterns("__init__.py", "__pycache__"))
    return d


@pytest.mark.parametrize("old, new, fragments", [
    ('<geom name="hull" type', '<geom name="hull" colour="red" type',
     ["robot.xml", "'colour' is not a valid attribute for <geom>", "valid attributes of <geom>", "rgba"]),
    ("</worldbody>", "</worldbdy>", ["robot.xml", "invalid MJCF"]),
    ('<camera name="eye"', '<camera name="front"', ["robot.xml", 'missing <camera name="eye">', "present: front, chase"]),
    ('size="0.33 0.22 0.07"', 'size="0.33 abc 0.07"', ["robot.xml", "<geom>", "'size'"]),
    ('fluidshape="ellipsoid"', "", ["robot.xml", "fluidshape"]),
])
def test_malformed_mjcf_names_file_element_and_fix(assets, old, new, fragments):
    robot = assets / "robot.xml"
    text = robot.read_text()
    assert old in text
    robot.write_text(text.replace(old, new, 1))
    with pytest.raises(ValueError) as e:
        build_model(WorldConfig(), asset_dir=assets)
    for f in fragments:
        assert f in str(e.value), (f, str(e.value))


def test_missing_asset_file(assets):
    (assets / "diver.xml").unlink()
    with pytest.raises(FileNotFoundError, match="diver.xml"):
        build_model(WorldConfig(), asset_dir=assets)


def test_render_reads_any_scenario_the_runner_reads(tmp_path):
    # Scenario files may give the diver sentences of token names; the scenario layer resolves them.
    for path in sorted((ROOT / "envs").glob("*.toml"))[:3]:
        assert main(["render", str(path), "--time", "2", "-o", str(tmp_path / f"{path.stem}.png")]) == 0


def test_render_shows_the_card_a_sentence_scripts(tmp_path):
    # imperative_close spells its cards as [[diver.sentences]] of token names: at t = 4 s the
    # second card, "take_picture", is up, and the written frame decodes to its value.
    from hri_sim.language import value_of
    from hri_sim.tags import TagDetector

    out = tmp_path / "frame.png"
    assert main(["render", str(ROOT / "envs" / "imperative_close.toml"), "--time", "4", "-o", str(out)]) == 0
    img = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    assert img.shape == (240, 320, 3)
    assert [d.value for d in TagDetector().detect(img) if d.value is not None] == [value_of("take_picture")]


@pytest.mark.parametrize("time, said", [
    ("1.003", "t = 1.005 s, --time 1.003 rounded to the physics step)"),
    ("1.0001", "t = 1 s, --time 1.0001 rounded to the physics step)"),
    ("1", "t = 1 s)"),
    ("0.3", "t = 0.3 s)"),  # 60 steps of 0.005 s, said as written
])
def test_render_says_the_time_it_rendered(tmp_path, capsys, time, said):
    # The frame is at a whole number of physics steps (0.005 s): the time printed is that one.
    scenario = tmp_path / "small.toml"
    scenario.write_text("[world]\ncamera_width = 32\ncamera_height = 32\n")
    assert main(["render", str(scenario), "--time", time, "--no-water", "-o", str(tmp_path / "f.png")]) == 0
    assert capsys.readouterr().out.rstrip().endswith(said)


def test_render_takes_the_scenarios_seed_unless_given_one(tmp_path):
    # As `hri-sim run` does: the camera noise of the scenario's own seed, --seed overriding it.
    scenario = ROOT / "envs" / "imperative_close.toml"
    text = scenario.read_text()
    assert "\nseed = 0\n" in text
    seeded = tmp_path / "seeded.toml"
    seeded.write_text(text.replace("\nseed = 0\n", "\nseed = 1\n", 1))
    frames = {}
    for name, argv in (("own", [str(seeded)]), ("given 1", [str(scenario), "--seed", "1"]),
                       ("given 0", [str(seeded), "--seed", "0"])):
        out = tmp_path / f"{name}.png"
        assert main(["render", *argv, "--time", "1", "-o", str(out)]) == 0
        frames[name] = cv2.imread(str(out))
    assert (frames["own"] == frames["given 1"]).all()
    assert not (frames["own"] == frames["given 0"]).all()
