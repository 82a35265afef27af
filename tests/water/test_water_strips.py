"""The water model's frame is the same however it is cut into strips, and its noise is exactly the
noise table read with the generator's bytes."""
from __future__ import annotations

import numpy as np
import pytest

from hri_sim.water import WaterImageModel
from hri_sim.water import model as water_model


def _inputs(h, w, seed=0):
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    d = rng.uniform(0.0, 40.0, (h, w)).astype(np.float32)
    d[0] = np.inf
    d[1] = 0.0
    return img, d


@pytest.mark.parametrize("options", [{}, {"noise_sigma": 0.0, "shot_noise": 0.0}, {"defocus_px": 1.2},
                                     {"motion_blur_px": 3.0, "motion_blur_angle_deg": 20.0}])
def test_strips_do_not_change_the_frames(monkeypatch, options):
    img, d = _inputs(37, 53)
    whole = WaterImageModel("5C", seed=3, **options)
    want = [whole.apply(img, d) for _ in range(2)]
    monkeypatch.setattr(water_model, "_STRIP_PIXELS", 200)  # ragged strips of 3 and 4 rows
    cut = WaterImageModel("5C", seed=3, **options)
    got = [cut.apply(img, d) for _ in range(2)]
    assert len(cut._scratch.strips) > 5
    for a, b in zip(want, got):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("shape", [(16, 24), (7, 5)])  # 1152 bytes (a multiple of 8), 105 bytes (not)
@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937, np.random.SFC64])
def test_noise_is_the_table_read_with_the_generators_bytes(shape, bit_generator):
    img, d = _inputs(*shape, seed=1)
    model = WaterImageModel("III", noise_sigma=3.0, shot_noise=0.1, seed=np.random.Generator(bit_generator(9)))
    reference = np.random.Generator(bit_generator(9))
    clean = WaterImageModel("III", noise_sigma=0.0, shot_noise=0.0).apply(img, d).astype(np.intp)
    table = water_model._noise_table(3.0, 0.1)
    for _ in range(3):  # the stream runs on from frame to frame as Generator.bytes would
        raw = np.frombuffer(reference.bytes(img.size), np.uint8).reshape(img.shape)
        np.testing.assert_array_equal(model.apply(img, d), table[256 * clean + raw])
