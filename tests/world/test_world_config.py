"""World configuration: scenario tables validate with errors naming the file and the field."""
from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from hri_sim.world import CardShow, WorldConfig
from hri_sim.world.config import SEABED_HALF_EXTENT

ROOT = Path(__file__).resolve().parents[2]


def test_defaults_are_the_documented_ones():
    c = WorldConfig()
    assert (c.camera_width, c.camera_height, c.card_diameter, c.water) == (640, 480, 0.20, "I")
    assert c.robot_pose[2] < 0 and c.shadows is False and c.reflections is False


def test_preview_scenario_parses():
    doc = tomllib.loads((ROOT / "envs" / "preview.toml").read_text())
    c = WorldConfig.from_dict({k: doc[k] for k in ("world", "robot", "diver") if k in doc},
                              source="envs/preview.toml")
    assert [s.value for s in c.cards] == [210, 37, 37]
    assert c.cards[1].tilt_deg == 20.0 and c.cards[2].diver_pos == (2.5, 0.5, -3.0)


def test_from_dict_maps_every_table():
    c = WorldConfig.from_dict({
        "world": {"water": "5C", "current": [0.1, 0, 0], "timestep": 0.002, "camera_width": 96,
                  "camera_height": 96, "card_diameter": 0.25, "noise_sigma": 1.0, "defocus_px": 0.5},
        "robot": {"pos": [1, 2, -4], "yaw_deg": 90, "buoyancy": 1.01},
        "diver": {"pos": [3, 2, -4], "yaw_deg": -90, "kick_hz": 0.0,
                  "cards": [{"value": 5, "t_start": 1, "t_end": 2, "offset": [0.4, 0, 0], "tilt_deg": 10,
                             "token": "stop"},
                            {"t_start": 3, "t_end": 4}]},
    }, source="x.toml")
    assert c.water == "5C" and c.current == (0.1, 0.0, 0.0) and c.timestep == 0.002
    assert c.robot_pose == (1.0, 2.0, -4.0, 90.0) and c.robot_buoyancy == 1.01
    assert c.diver_pose == (3.0, 2.0, -4.0, -90.0) and c.diver_kick_hz == 0.0
    assert c.cards[0] == CardShow(value=5, t_start=1.0, t_end=2.0, offset=(0.4, 0.0, 0.0), tilt_deg=10.0,
                                  token="stop")
    assert c.cards[1].value is None  # no value: the card's blank side


@pytest.mark.parametrize("d, fragments", [
    ({"world": {"water": "murky"}}, ["x.toml", "[world] water", "'murky'", "I, III, 1C, 5C, 9C"]),
    ({"world": {"wter": "I"}}, ["x.toml", "[world]", "'wter'", "valid keys", "water", "current"]),
    ({"expect": {}}, ["x.toml", "top level", "'expect'", "world, robot, diver"]),
    ({"world": {"current": [0, 0]}}, ["[world] current must be a list of 3 numbers"]),
    ({"world": {"timestep": 0.5}}, ["[world] timestep must be in [0.0005, 0.02], got 0.5"]),
    ({"world": {"camera_width": 64.5}}, ["[world] camera_width must be an integer"]),
    ({"world": {"shadows": "yes"}}, ["[world] shadows must be true or false"]),
    ({"robot": {"pos": [0, 0, 1]}}, ["[robot] pos z must be between"]),
    # A shallow seabed under the default poses: what to change, the seabed or the pose.
    ({"world": {"seabed_depth": 3}}, ["[robot] pos z must be between -seabed_depth + 0.5 = -2.5 and -0.5 m",
                                      "got -3; give it a z in that range, or a seabed_depth of at least 3.5 m"]),
    ({"world": {"seabed_depth": 3}, "robot": {"pos": [0, 0, -2]}},
     ["[diver] pos z must be between -1.48 and -0.58 m", "or a seabed_depth of at least 4.52 m"]),
    # A place the diver cannot swim to by the show's start (2 m at 0.4 m/s from its start pose).
    ({"diver": {"cards": [{"value": 3, "t_start": 1.0, "t_end": 3.0, "diver_pos": [4.0, 0.0, -3.0]}]}},
     ["[[diver.cards]] #1: the diver cannot be at its diver_pos/diver_yaw_deg by t_start = 1 s",
      "it arrives at 5 s; start the show at 5 s or later, or give a place nearer"]),
    # A card too large for the default grip: the card's size named as well as the offset.
    ({"world": {"card_diameter": 0.75}, "diver": {"cards": [{"value": 3, "t_start": 0, "t_end": 2}]}},
     ["offset [0.45, -0.12, 0.05] is beyond the diver's reach",
      "bring the card nearer the shoulder, or make card_diameter (0.75 m) smaller"]),
    ({"robot": {"pos": [1e9, 0, -3]}}, ["[robot] pos x must be between -400 and 400 m (over the arena's seabed), got 1e+09"]),
    ({"diver": {"pos": [0, -401, -3]}}, ["[diver] pos y must be between -400 and 400 m", "got -401"]),
    ({"diver": {"cards": [{"value": 1, "t_start": 0, "t_end": 1, "diver_pos": [500, 0, -3]}]}},
     ["[[diver.cards]] #1", "diver_pos x must be between -400 and 400 m"]),
    ({"world": {"markers": [{"value": 1, "pos": [0, 450, -5]}]}}, ["#1", "pos y must be between -400 and 400 m"]),
    ({"diver": {"pos": [0.8, 0.3, -3]}},
     ["[robot] pos must be at least 1 m from the diver's start", "got 0.854 m", "diver at (0.8, 0.3, -3)"]),
    ({"robot": {"pos": [1.2, 0.0, -3.4]}}, ["[robot] pos must be at least 1 m", "robot at (1.2, 0, -3.4)"]),
    ({"robot": {"speed": 1}}, ["[robot]", "'speed'", "pos, yaw_deg, buoyancy"]),
    ({"diver": {"cards": {"value": 1}}}, ["[diver] cards must be an array of tables"]),
    ({"diver": {"cards": [{"value": 1, "t_start": 0}]}}, ["[[diver.cards]] #1", "missing t_end"]),
    ({"diver": {"cards": [{"value": 999, "t_start": 0, "t_end": 1}]}}, ["#1", "value", "999"]),
    ({"diver": {"cards": [{"value": 1, "t_start": 2, "t_end": 1}]}}, ["#1", "t_end must be > t_start"]),
    ({"diver": {"cards": [{"value": 1, "t_start": 0, "t_end": 1, "tilt": 5}]}},
     ["#1", "'tilt'", "tilt_deg", "token"]),
    ({"diver": {"cards": [{"value": 1, "t_start": 0, "t_end": 1, "tilt_deg": 85}]}}, ["#1", "tilt_deg must be in [-80, 80], got 85"]),
    ({"diver": {"cards": [{"value": 1, "t_start": 0, "t_end": 2}, {"value": 2, "t_start": 1, "t_end": 3}]}},
     ["[[diver.cards]]", "overlap"]),
])
def test_bad_tables_name_file_field_and_what_is_allowed(d, fragments):
    with pytest.raises(ValueError) as e:
        WorldConfig.from_dict(d, source="x.toml")
    msg = str(e.value)
    assert msg.startswith("x.toml: ")
    for f in fragments:
        assert f in msg, (f, msg)


def test_seabed_extent_is_the_arena_asset_s():
    plane = ET.parse(ROOT / "assets" / "arena.xml").find(".//geom[@name='seabed']")
    half_x, half_y = (float(v) for v in plane.get("size").split()[:2])
    assert half_x == half_y == SEABED_HALF_EXTENT
    WorldConfig(robot_pose=(SEABED_HALF_EXTENT, -SEABED_HALF_EXTENT, -3.0, 0.0))  # the edge itself is allowed


def test_direct_construction_validates_too():
    with pytest.raises(ValueError, match="WorldConfig.water"):
        WorldConfig(water="II")
    with pytest.raises(ValueError, match="WorldConfig.cards must be a sequence of CardShow"):
        WorldConfig(cards=({"value": 1},))
    with pytest.raises(ValueError, match="CardShow.offset"):
        CardShow(value=1, t_start=0, t_end=1, offset=(0, 0))
    with pytest.raises(ValueError, match="CardShow.value"):
        CardShow(value=True, t_start=0, t_end=1)
    # A robot started inside the diver, or the card held out ahead of the torso.
    with pytest.raises(ValueError, match=r"^WorldConfig.robot_pose must be at least 1 m from the diver's start .*"
                                         r"got 0 m"):
        WorldConfig(robot_pose=(2.0, 0.0, -3.0, 0.0))
    assert WorldConfig(robot_pose=(1.0, 0.0, -3.0, 0.0)).robot_pose[0] == 1.0  # 1 m is allowed


def test_cards_are_sorted_and_active_half_open():
    c = WorldConfig(cards=(CardShow(value=2, t_start=5, t_end=6), CardShow(value=1, t_start=0, t_end=5)))
    assert [s.value for s in c.cards] == [1, 2]
    assert c.cards[0].active(0.0) and not c.cards[0].active(5.0) and c.cards[1].active(5.0)



def test_card_ahead_config_names_a_depth_that_is_not_a_number():
    from hri_sim.world.config import card_ahead_config

    with pytest.raises(ValueError, match="depth must be a finite number, got '3'"):
        card_ahead_config(2.0, depth="3")
