"""The haze benchmark: every detector on the same frames as veiling light takes the contrast away."""
import numpy as np
import pytest

from hri_sim.bench import photos
from hri_sim.bench.haze import VEIL, format_haze_table, haze_scene, main, measure_haze
from hri_sim.bench.tags import (
    _SCENE_HALF_EXTENT,
    BenchFrame,
    PlanarMarker,
    _scene_rng,
    _value_rng,
    score_fourier,
)
from hri_sim.tags import DEFAULT_FAMILY, TagDetector
from hri_sim.tags.printing import card_half_side

_SCENE = photos.Scene(photo="moon", zoom=1.0, shift=(0.5, 0.5), flip=False, footprint=48.0, center=(320.0, 240.0),
                      tilt=0.0, tilt_axis=0.0, roll=0.0, gain=0.8, offset=20.0, noise_seed=0)


def test_haze_scales_the_contrast_and_moves_the_level_towards_the_veil():
    hazed = haze_scene(_SCENE, 0.25)
    assert hazed.gain == pytest.approx(0.2)
    assert hazed.offset == pytest.approx(0.25 * 20.0 + 0.75 * VEIL * 255.0)
    assert haze_scene(_SCENE, 1.0) == _SCENE
    # Everything but the exposure is the scene's own.
    assert haze_scene(_SCENE, 0.5).homography.tolist() == _SCENE.homography.tolist()


@pytest.mark.parametrize("t", [0.0, -0.1, 1.5, float("nan"), "0.5", True])
def test_a_transmission_outside_0_1_is_refused_by_name(t):
    with pytest.raises(ValueError, match="transmission"):
        haze_scene(_SCENE, t)


def test_the_bench_reads_every_marker_through_haze_and_scores_the_tag_free_photos():
    rows = measure_haze(footprints=(48,), transmissions=(1.0, 0.3), trials=2)
    assert [(r.footprint, r.transmission) for r in rows] == [(48.0, 1.0), (48.0, 0.3)]
    clear, hazy = rows
    assert clear.fourier_found == clear.apriltag_decoded == clear.aruco_decoded == 2
    assert clear.fourier_bits == 8.0 and clear.fourier_wrong_bits == 0 and hazy.fourier_wrong_bits == 0
    assert 0 < hazy.fourier_bits <= clear.fourier_bits
    assert clear.free_photos == 57 and clear.false_detections == 0
    table = format_haze_table(rows)
    assert "| 48 | Fourier: mean bits vouched | 8.00 |" in table and "| tag-free photos | t = 1 | t = 0.3 |" in table


def test_bad_arguments_are_named(capsys):
    with pytest.raises(ValueError, match="transmissions"):
        measure_haze(transmissions=(1.0, 2.0), trials=1)
    with pytest.raises(ValueError, match=r"transmissions must be distinct, got \(1, 1\)"):
        measure_haze(transmissions=(1, 1), trials=1)   # tallied twice into one cell (found 2.00)
    with pytest.raises(ValueError, match="footprints"):
        measure_haze(footprints=(), trials=1)
    with pytest.raises(SystemExit) as e:
        main(["--transmissions", "0", "--trials", "1"])
    assert e.value.code == 2 and "transmissions" in capsys.readouterr().err


def _hazy_bench_frame(footprint, trial, transmission):
    reach = max(_SCENE_HALF_EXTENT, card_half_side(DEFAULT_FAMILY) / 2.0)
    scene = photos.random_scene(_scene_rng(0, footprint, trial), footprint, half_extent=reach)
    value = int(_value_rng(0, "fourier", footprint, trial).integers(DEFAULT_FAMILY.max_value))
    m = PlanarMarker("fourier", value)
    hazed = haze_scene(scene, transmission)
    image = photos.degrade(photos.render_scene(scene, m.intensity, m.half_extent), hazed)
    return BenchFrame(image=image, marker="fourier", value=value, center=scene.center, footprint=footprint,
                      scene=hazed)


def test_a_faint_disc_is_read_where_only_the_sensors_noise_is_left():
    """Through haze of transmission 0.2 a 48 px card keeps 10-20 grey levels of contrast: the
    default tests ask more of it than that, a faint disc's (its fit leaves only the pixel noise)
    do not."""
    default, strict = TagDetector(), TagDetector(faint_noise_ratio=0)
    read = missed = 0
    for trial in range(6):
        fr = _hazy_bench_frame(48.0, trial, 0.2)
        s = score_fourier(default.detect(fr.image), fr)
        assert s.wrong_bits == 0
        read += s.bits
        missed += not score_fourier(strict.detect(fr.image), fr).found
    assert read >= 20 and missed >= 5, (read, missed)


def test_a_bit_whose_free_amplitude_says_otherwise_is_not_vouched():
    """Seed 0's trial 1 at 48 px through haze of transmission 0.3: its eighth bit, 0, read as 1
    by the readings while the free amplitude was 0.22 +- 0.16; the bit now stops the reading."""
    fr = _hazy_bench_frame(48.0, 1, 0.3)
    (d,) = [d for d in TagDetector().detect(fr.image) if np.hypot(*np.subtract(d.center, fr.center)) < 12]
    truth = format(fr.value, "08b")
    assert truth == "11100110" and d.bits == truth[:len(d.bits)] and len(d.bits) >= 6
