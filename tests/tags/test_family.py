"""The tag family and its renderer: layout, golden renders, bad input."""
import numpy as np
import pytest

from hri_sim.tags import DEFAULT_FAMILY, MIN_RENDER_SIZE, TagFamily, render_tag

F = DEFAULT_FAMILY

def test_payload_and_frequencies_rise_msb_first():
    assert F.payload_bits >= 8
    assert np.all(np.diff(F.frequencies) > 0)
    assert F.frequencies[0] > 0  # the MSB is displaced from DC (paper §3.1)


def test_harmonics_are_zero_mean_and_orthogonal_over_the_area():
    u = (np.arange(20000) + 0.5) / 20000
    phi = F.basis(u)
    w = 2 * u / (2 * u).sum()
    gram = (phi * w[:, None]).T @ phi
    assert np.allclose((phi * w[:, None]).sum(0), 0, atol=2e-4)
    off = gram - np.diag(np.diag(gram))
    assert np.abs(off).max() < 1e-3 * np.diag(gram).min()


def test_every_payload_stays_printable_and_averages_grey():
    rho = np.linspace(0, 0.85, 400)
    for v in range(F.max_value):
        p = F.profile(v, rho)
        assert p.min() >= 0.0 and p.max() <= 1.0
    # the code region's area mean is the surround grey whatever the value
    u = (np.arange(4000) + 0.5) / 4000 * F.rim_inner
    for v in (1, 128, 210, 255):
        p = F.profile(v, u)
        assert abs((p * u).sum() / u.sum() - F.grey) < 2e-3


def test_render_shape_disc_and_surround():
    img = render_tag(210, 64, margin=16)
    assert img.shape == (96, 96) and img.dtype == np.uint8
    assert img[0, 0] == round(F.grey * 255)
    # the rim is black just inside the disc's edge, on every side
    for y, x in [(48, 16 + 1), (48, 96 - 16 - 2), (17, 48), (96 - 18, 48)]:
        assert img[y, x] < 20


def test_golden_render_is_stable():
    # The stored image is the family's real pattern: a change here is a change of tag format.
    stored = np.load(__file__.replace("test_family.py", "golden_ft8_210_48.npy"))
    assert np.array_equal(render_tag(210, 48, margin=12), stored), "render of 210 at 48 px differs from the stored golden image"


@pytest.mark.parametrize("value", [-1, 256, 1.5, "3", True, None])
def test_render_rejects_bad_value(value):
    with pytest.raises(ValueError, match=r"value must be"):
        render_tag(value, 64)


@pytest.mark.parametrize("size", [0, 7, -5, 8.0, "64"])
def test_render_rejects_bad_size(size):
    with pytest.raises(ValueError, match=rf"size must be an int >= {MIN_RENDER_SIZE}"):
        render_tag(3, size)


def test_family_validates_its_fields():
    with pytest.raises(ValueError, match="rim_inner"):
        TagFamily(rim_inner=0.99)
    with pytest.raises(ValueError, match="payload_bits"):
        TagFamily(payload_bits=0)
    with pytest.raises(ValueError, match="signs"):
        TagFamily(signs=(1, 1))


def test_small_family_searches_its_signs():
    f = TagFamily(name="ft4", payload_bits=4, signs=())
    assert len(f.signs) == 4 and f.signs[0] == 1
    assert 0 < f.amplitude <= 0.5


def test_families_of_different_sizes_are_not_told_apart():
    """As the TagFamily docstring warns: an ft8 detector reads an ft6 tag as the ft8 tag with the
    same leading bits and two harmonics off."""
    from hri_sim.tags import TagDetector

    ft6 = TagFamily(name="ft6", payload_bits=6)
    (d,) = TagDetector().detect(render_tag(30, 96, family=ft6, margin=24))
    assert d.bits == "01111000" and d.value == 120
    (own,) = TagDetector(family=ft6).detect(render_tag(30, 96, family=ft6, margin=24))
    assert own.bits == "011110" and own.value == 30
