"""The whole chain: a card rendered through MuJoCo and the water model, read by the tag detector."""
from __future__ import annotations

import pytest

from hri_sim.bench.sim import measure_round_trip, read_card
from hri_sim.tags import DEFAULT_FAMILY, TagDetector
from hri_sim.world import UnderwaterWorld, card_ahead_config
from hri_sim.world.config import ROBOT_CAMERA_OFFSET

VALUE = 210
TRUTH = format(VALUE, f"0{DEFAULT_FAMILY.payload_bits}b")


@pytest.fixture(scope="module")
def detector():
    return TagDetector()


def test_card_ahead_is_where_it_is_meant_to_be():
    world = UnderwaterWorld(card_ahead_config(1.5))
    pos, rot = world.camera_pose("robot")
    assert abs(pos - (0, 0, -3) - ROBOT_CAMERA_OFFSET).max() < 1e-9
    ahead = world.card_position() - pos
    assert abs(ahead @ -rot[:, 2] - 1.5) < 1e-9 and abs(ahead @ rot[:, 0]) < 1e-9
    assert abs(world.card_normal() @ rot[:, 2] - 1.0) < 1e-9   # the face looks straight at the camera
    world.close()


def test_card_1_5_m_ahead_in_clear_water_decodes_fully(detector):
    world = UnderwaterWorld(card_ahead_config(1.5, value=VALUE, water="I"), seed=0)
    d = read_card(world, detector)
    assert d is not None and d.value == VALUE and d.bits == TRUTH
    # Other noise draws: always found, never wrong, most of the payload.
    for seed in range(1, 5):
        world.reset(seed=seed)
        d = read_card(world, detector)
        assert d is not None and TRUTH.startswith(d.bits) and len(d.bits) >= 6
    world.close()


def test_prefix_shrinks_with_distance_and_turbidity_and_never_lies():
    r = measure_round_trip(value=VALUE, distances=(1.5, 3.0, 6.0, 8.0), waters=("I", "9C"), seeds=3)
    for water, row in r.mean_bits.items():
        assert r.wrong_bits[water] == 0, (water, r)
        # The mean of a few noise draws may wobble by a bit; the trend may not.
        assert all(a >= b - 1.0 for a, b in zip(row, row[1:])), (water, row)
        assert row[0] > row[-1], (water, row)
    clear, turbid = r.mean_bits["I"], r.mean_bits["9C"]
    assert clear[0] >= 7.5 and clear[-1] < 4            # full near, little at 8 m
    assert all(t <= c for t, c in zip(turbid, clear))   # turbid water never reads more
    assert turbid[1] < clear[1] - 2                     # and at 3 m clearly less


@pytest.mark.parametrize("value, water, distance, seed", [(170, "III", 7.0, 302), (240, "1C", 7.75, 302)])
def test_small_far_disc_with_a_swapped_minimum_vouches_nothing_wrong(detector, value, water, distance, seed):
    """Two renders (a disc of 5–6 px radius) where the refinement from the contour alone settles
    in a minimum with a larger radius, sharper blur and wrong low bits, which vouched a wrong
    MSB with a 2.5-sigma margin; the refinement from other starts must find the better minimum."""
    world = UnderwaterWorld(card_ahead_config(distance, value=value, water=water), seed=0)
    world.reset(seed=seed)
    d = read_card(world, detector)
    world.close()
    truth = format(value, f"0{DEFAULT_FAMILY.payload_bits}b")
    assert d is None or truth.startswith(d.bits), (d.bits, truth)


@pytest.mark.parametrize("water, seed", [("III", 3), ("I", 3), ("III", 0)])
def test_a_near_tie_with_a_sharper_minimum_no_tag_explains_still_reads(detector, water, seed):
    """A 14 px card 6 m away: a larger, sharper disc fits its pixels a little better than the
    truth, with amplitudes no payload has (1.5, 0.6, -1.0, ...). The reading is taken from the
    minimum a tag explains among those the pixels cannot tell apart, as every plausible minimum
    still scores the readings; it read no bit when the best fit alone decided (noise seed 3).
    On seed 0 the coarse search's sharp start led the refinement to that minimum, from whose
    sides the truth's was not reached: the best other start is refined too."""
    world = UnderwaterWorld(card_ahead_config(6.0, value=VALUE, water=water), seed=0)
    world.reset(seed=seed)
    d = read_card(world, detector)
    world.close()
    assert d is not None and len(d.bits) >= 3 and TRUTH.startswith(d.bits), d
