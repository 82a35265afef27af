"""The diver can hold every card the configuration accepts, and its whole body stays in the water."""
import math

import numpy as np
import pytest

from hri_sim.scenario.spec import parse_scenario
from hri_sim.world import CardShow, UnderwaterWorld, WorldConfig, anatomy

SMALL = {"camera_width": 32, "camera_height": 32}


def _show(offset, **kw):
    return CardShow(value=1, t_start=0.0, t_end=10.0, offset=offset, **kw)


@pytest.mark.parametrize("offset", [(0.9, -0.5, 0.3), (1.2, 0.0, 0.0), (1.2, -1.2, 1.2), (0.7, -0.2, 0.1)])
def test_a_card_beyond_the_arm_s_reach_is_refused(offset):
    with pytest.raises(ValueError, match="offset"):
        WorldConfig(cards=(_show(offset),))


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.47), (0.1, -0.1, 0.0)])
def test_a_card_inside_the_torso_or_head_is_refused(offset):
    with pytest.raises(ValueError, match="into the diver's body"):
        WorldConfig(cards=(_show(offset),))


def test_a_scenario_names_the_card_and_line_of_an_unreachable_offset():
    text = ('[scenario]\nduration = 5.0\n[[diver.cards]]\nvalue = 3\nt_start = 0.0\nt_end = 1.0\n'
            '[[diver.cards]]\nvalue = 4\nt_start = 1.0\nt_end = 2.0\noffset = [0.7, -0.2, 0.1]\n')
    with pytest.raises(ValueError) as info:
        parse_scenario(text, path="envs/x.toml")
    msg = str(info.value)
    assert msg.startswith("envs/x.toml:11: [[diver.cards]] #2: offset [0.7, -0.2, 0.1] is beyond the diver's reach"), msg


@pytest.mark.parametrize("offset", [(0.45, -0.12, 0.05), (0.55, -0.25, 0.2), (0.3, -0.2, 0.2), (0.6, -0.3, 0.2)])
def test_the_glove_is_at_the_card_for_every_accepted_offset(offset):
    world = UnderwaterWorld(WorldConfig(cards=(_show(offset),), **SMALL))
    world.step([0.0, 0.0, 0.0, 0.0], 0.1)
    world._sync()
    hand = world.view_data.geom("diver/hand_r").xpos
    # The wrist holds the card low on its back, the glove behind the card's disc (its half-width).
    half_width = world.config.card_diameter / 2 * 1.6
    assert np.linalg.norm(hand - world.card_position()) < half_width


def test_the_anatomy_is_the_compiled_diver_s():
    world = UnderwaterWorld(WorldConfig(cards=(_show((0.45, -0.12, 0.05)),), **SMALL))
    d, m = world.view_data, world.model
    world._sync()
    torso = d.body("diver/torso").xpos
    r = d.body("diver/torso").xmat.reshape(3, 3)
    shoulder = d.body("diver/upper_arm_r").xpos
    assert np.allclose(r.T @ (shoulder - torso), anatomy.SHOULDER_R, atol=1e-9)
    assert anatomy.ARM_REACH == pytest.approx(0.54)
    wrist = d.body("diver/hand_r").xpos
    assert np.linalg.norm(wrist - shoulder) <= anatomy.ARM_REACH + 1e-9
    # The fins' lowest corner over the kick is no lower than anatomy.lowest_point says.
    low = math.inf
    for _ in range(40):
        world.step([0.0, 0.0, 0.0, 0.0], 0.05)
        world._sync()
        for name in ("diver/fin_r", "diver/fin_l"):
            g = d.geom(name)
            half = m.geom(name).size
            corners = [g.xpos + g.xmat.reshape(3, 3) @ (half * np.array(s))
                       for s in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).T.reshape(-1, 3)]
            low = min(low, min(c[2] for c in corners) - d.body("diver/torso").xpos[2])
    assert anatomy.lowest_point(world.config.diver_kick_hz) <= low + 1e-9
    assert low < anatomy.lowest_point(world.config.diver_kick_hz) + 0.02
    head = d.geom("diver/head")
    assert head.xpos[2] + m.geom("diver/head").size[0] - torso[2] == pytest.approx(anatomy.HEAD_TOP)


@pytest.mark.parametrize("kw", [
    {"seabed_depth": 3.0, "robot_pose": (0, 0, -1, 0), "diver_pose": (2, 0, -1.5, 180), "diver_kick_hz": 0},
    {"diver_pose": (2, 0, -9.5, 180)},
    {"diver_pose": (2, 0, -0.5, 180)},
])
def test_the_diver_s_whole_body_must_be_in_the_water(kw):
    with pytest.raises(ValueError, match="diver_pose z must be between .* whole body under water"):
        WorldConfig(**kw)


def test_a_show_s_diver_position_is_checked_with_the_whole_body():
    with pytest.raises(ValueError, match=r"cards #1: diver_pos z must be between -8.48 and -0.58"):
        WorldConfig(cards=(CardShow(value=1, t_start=0, t_end=1, diver_pos=(2.0, 0.0, -9.3)),))


def test_water_too_shallow_for_the_diver_is_refused():
    with pytest.raises(ValueError, match="too shallow for the diver"):
        WorldConfig(seabed_depth=2.0, robot_pose=(0, 0, -1, 0), diver_pose=(2, 0, -1.0, 180))


def test_step_and_set_thrusters_name_what_they_take():
    world = UnderwaterWorld(WorldConfig(**SMALL))
    with pytest.raises(ValueError, match=r"duration must be a finite number of seconds in \[0, 3600\]"):
        world.step([0.0, 0.0, 0.0, 0.0], 1e12)
    with pytest.raises(ValueError, match=r"u \(the thruster controls\) must be 6 finite numbers in \[-1, 1\].*'abc'"):
        world.set_thrusters("abc")
