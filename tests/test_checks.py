"""The numeric-option checks every stage's configuration shares."""
import math
import re

import numpy as np
import pytest

from hri_sim._checks import check_count, check_number, check_time, is_finite_real, shown
from hri_sim.bench.bound import reading_bound
from hri_sim.bench.tags import iter_bench_frames, make_free_frames
from hri_sim.envs.policies import load_policy
from hri_sim.tags import TagDetector
from hri_sim.water import WaterImageModel


def test_check_number_bounds_and_message():
    assert check_number("gain", 2) == 2.0 and isinstance(check_number("gain", 2), float)
    assert check_number("gain", 0, inclusive=True) == 0.0
    for bad in (0, -1.0, math.nan, math.inf, True, "1", None):
        with pytest.raises(ValueError) as err:
            check_number("gain", bad, owner="Loops: ", unit=" (1/s)")
        assert str(err.value) == f"Loops: gain must be a finite number > 0 (1/s), got {bad!r}"
    with pytest.raises(ValueError, match=r"^gain must be a finite number >= 0, got -0.5$"):
        check_number("gain", -0.5, inclusive=True)


def test_integers_beyond_a_floats_range_are_not_finite_numbers():
    # math.isfinite raises OverflowError on them; every check refuses them by name instead.
    huge = 10 ** 400
    assert not is_finite_real(huge) and not is_finite_real(-huge)
    assert is_finite_real(10 ** 300) and is_finite_real(np.int64(3)) and is_finite_real(np.float32(0.5))
    assert not any(is_finite_real(v) for v in (True, np.True_, math.nan, -math.inf, "1", None, 1j))
    with pytest.raises(ValueError, match=r"^gain must be a finite number > 0, got an integer of 401 digits$"):
        check_number("gain", huge)
    with pytest.raises(ValueError, match=r"^t must be a finite time in seconds"):
        check_time(huge)
    assert shown(10 ** 23) == repr(10 ** 23) and shown(-(10 ** 30)) == "an integer of 31 digits"
    assert shown(10 ** 5000) == "an integer of over 4000 digits" and shown(2.5) == "2.5"


def test_check_count_bounds_and_message():
    assert check_count("frames", 3) == 3
    assert check_count("seed", 0, at_least=0) == 0
    # NumPy's integers are integers (a count read from an array); what comes back is a Python int.
    assert check_count("frames", np.int64(4)) == 4 and type(check_count("frames", np.int64(4))) is int
    for bad in (0, 2.0, True, None, np.float64(3.0), np.True_, np.int32(0)):
        with pytest.raises(ValueError, match="^" + re.escape(f"frames must be an int >= 1, got {bad!r}") + "$"):
            check_count("frames", bad)


def test_detector_options_reject_booleans_like_every_other_stage():
    with pytest.raises(ValueError, match="TagDetector: z_vouch must be a finite number > 0, got True"):
        TagDetector(z_vouch=True)


SEEDED = {
    "WaterImageModel": lambda s: WaterImageModel("I", seed=s),
    "RandomPolicy": lambda s: load_policy("random", seed=s),
    "iter_bench_frames": lambda s: next(iter_bench_frames("fourier", footprints=(12,), trials=1, seed=s)),
    "make_free_frames": lambda s: make_free_frames(seed=s),
    "reading_bound": lambda s: reading_bound(seed=s, trials=1, footprints=(12,)),
}


@pytest.mark.parametrize("name", SEEDED)
@pytest.mark.parametrize("seed", [-1, 1.5, "3"])
def test_a_seed_that_numpy_would_refuse_is_refused_by_name(name, seed):
    with pytest.raises(ValueError, match=r"seed must be an int >= 0.*got " + re.escape(repr(seed))):
        SEEDED[name](seed)
