"""The underwater image formation model: limits, monotonicity, noise, blur, determinism, input checks."""
from __future__ import annotations

import numpy as np
import pytest

from hri_sim.water import WATER_TYPES, WaterImageModel, form_image, water_preset


def _scene(h=48, w=64, seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (h, w, 3), dtype=np.uint8)


@pytest.mark.parametrize("water", WATER_TYPES)
def test_zero_range_is_the_identity(water):
    img = _scene()
    zero = np.zeros(img.shape[:2], np.float32)
    np.testing.assert_allclose(form_image(img, zero, water), img / 255.0, atol=1e-6)
    out = WaterImageModel(water, noise_sigma=0, shot_noise=0).apply(img, zero)
    np.testing.assert_array_equal(out, img)


@pytest.mark.parametrize("water", WATER_TYPES)
@pytest.mark.parametrize("far", [np.inf, 1.0e3])
def test_large_range_is_the_veiling_light(water, far):
    img = _scene()
    rng_m = np.full(img.shape[:2], far, np.float32)
    out = form_image(img, rng_m, water)
    np.testing.assert_allclose(out, np.broadcast_to(water_preset(water).b_inf, out.shape), atol=1e-5)


def test_model_matches_the_formula_per_channel():
    img = _scene()
    d = np.linspace(0.0, 12.0, img.shape[0] * img.shape[1], dtype=np.float32).reshape(img.shape[:2])
    p = water_preset("5C")
    j = img / 255.0
    want = np.empty_like(j)
    for c in range(3):
        want[..., c] = j[..., c] * np.exp(-p.beta_d[c] * d) + p.b_inf[c] * (1 - np.exp(-p.beta_b[c] * d))
    np.testing.assert_allclose(form_image(img, d, "5C"), want, atol=2e-6)


def test_contrast_falls_with_range_and_turbidity():
    # A black/white edge at several ranges: its contrast only falls, and faster in turbid water.
    img = np.zeros((8, 8, 3), np.uint8)
    img[:, 4:] = 255
    contrasts = {}
    for water in ("I", "9C"):
        c = []
        for d in (0.5, 1.5, 3.0, 6.0, 8.0):
            out = form_image(img, np.full((8, 8), d, np.float32), water)
            c.append(float((out[:, 4:] - out[:, :4]).mean()))
        assert all(a > b for a, b in zip(c, c[1:])), (water, c)
        contrasts[water] = c
    assert all(t < c for t, c in zip(contrasts["9C"], contrasts["I"]))


def test_noise_has_the_stated_spread_and_no_bias():
    flat = np.full((120, 160, 3), 120, np.uint8)
    zero = np.zeros((120, 160), np.float32)
    for read, shot in ((3.0, 0.0), (2.0, 0.05)):
        out = WaterImageModel("I", noise_sigma=read, shot_noise=shot, seed=4).apply(flat, zero).astype(float)
        want = np.sqrt(read ** 2 + shot * 120 + 1 / 12)  # + rounding of the clean value
        assert abs(out.std() - want) < 0.03 * want
        assert abs(out.mean() - 120) < 0.05


def test_same_seed_same_frames_and_reseed_restarts():
    img, d = _scene(), np.full((48, 64), 2.0, np.float32)
    a = WaterImageModel("III", seed=7)
    b = WaterImageModel("III", seed=7)
    first = a.apply(img, d)
    np.testing.assert_array_equal(first, b.apply(img, d))
    second = a.apply(img, d)
    assert not np.array_equal(first, second)  # the noise moves on from frame to frame
    a.reseed(7)
    np.testing.assert_array_equal(a.apply(img, d), first)
    assert not np.array_equal(WaterImageModel("III", seed=8).apply(img, d), first)


def test_results_are_fresh_arrays():
    img, d = _scene(), np.full((48, 64), 1.0, np.float32)
    m = WaterImageModel("I", seed=0)
    a = m.apply(img, d)
    a_copy = a.copy()
    m.apply(img, d)
    np.testing.assert_array_equal(a, a_copy)


def test_defocus_and_motion_blur_smooth_along_the_streak():
    img = np.zeros((41, 41, 3), np.uint8)
    img[20, 20] = 255
    d = np.zeros((41, 41), np.float32)
    sharp = WaterImageModel("I", noise_sigma=0, shot_noise=0).apply(img, d)
    assert sharp[20, 20, 0] == 255
    blurred = WaterImageModel("I", noise_sigma=0, shot_noise=0, defocus_px=1.5).apply(img, d)
    assert blurred[20, 20, 0] < 255 and blurred[20, 22, 0] > 0
    streak = WaterImageModel("I", noise_sigma=0, shot_noise=0, motion_blur_px=8,
                             motion_blur_angle_deg=0).apply(img, d)[..., 0].astype(float)
    assert streak[20, 16:25].sum() > 5 * streak[16:25, 20].sum() - 255  # horizontal, not vertical
    assert abs(streak.sum() - 255) < 20  # energy kept


@pytest.mark.parametrize("kwargs, fragment", [
    ({"noise_sigma": -1}, "noise_sigma"),
    ({"shot_noise": float("nan")}, "shot_noise"),
    ({"defocus_px": "2"}, "defocus_px"),
    ({"motion_blur_angle_deg": float("inf")}, "motion_blur_angle_deg"),
    ({"noise_sigma": 1e300}, r"noise_sigma must be in \[0, 50\], got 1e\+300"),
    ({"motion_blur_px": 80.0}, r"motion_blur_px must be in \[0, 50\]"),
])
def test_bad_options_are_named(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        WaterImageModel("I", **kwargs)


def test_bad_inputs_are_named():
    m = WaterImageModel("I")
    img = _scene()
    with pytest.raises(ValueError, match='"image"'):
        m.apply(img.astype(np.float32), np.zeros((48, 64)))
    with pytest.raises(ValueError, match='"image"'):
        m.apply(img[..., 0], np.zeros((48, 64)))
    with pytest.raises(ValueError, match='"range_m" must have shape'):
        m.apply(img, np.zeros((10, 10)))
    with pytest.raises(ValueError, match='"range_m" must be >= 0'):
        m.apply(img, np.full((48, 64), -1.0))
    with pytest.raises(ValueError, match='"range_m" must be >= 0'):
        m.apply(img, np.full((48, 64), np.nan))
    for bad in (np.full((48, 64), "a"), np.full((48, 64), 1 + 0j), np.full((48, 64), 1.0, object)):
        with pytest.raises(ValueError, match='"range_m" must be a real'):
            m.apply(img, bad)
    with pytest.raises(ValueError, match="valid presets"):
        WaterImageModel("clear")
    with pytest.raises(ValueError, match='"image" must not be empty, got shape \\(0, 0, 3\\)'):
        m.apply(np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0)))
