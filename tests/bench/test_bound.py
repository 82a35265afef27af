"""The ideal readers that bound what the tags bench's pixels hold."""
import dataclasses
import math

import cv2
import numpy as np
import pytest

from hri_sim.bench import photos
from hri_sim.bench.bound import (
    READERS,
    _thresholds,
    format_bound_table,
    main,
    pool_rows,
    reading_bound,
)
from hri_sim.tags import DEFAULT_FAMILY


def test_ideal_readers_read_more_on_larger_discs_and_never_lie():
    rows = reading_bound(seed=0, trials=3, footprints=(12, 32), calibration_samples=24)
    small, large = rows
    for r in rows:
        assert set(r.readers) == set(READERS)
        for name in READERS:
            stats = r.readers[name]
            assert stats.wrong == 0 and len(stats.bits) == 3
            assert all(0 <= b <= 8 for b in stats.bits)
        assert 2.0 < r.noise < 4.0  # sensor sigma 3, less what JPEG smooths
    for name in READERS:
        assert large.readers[name].mean >= small.readers[name].mean + 3
    table = format_bound_table(rows)
    assert "geometry linearised, JPEG's error calibrated" in table and "±" in table


def test_jpegs_error_lies_along_the_harmonics():
    """JPEG quantises the disc's own block transform, so along the first harmonics its error has
    more variance than white noise of the window's variance would (the ratio is 1 for white
    noise); the table reports it."""
    rows = reading_bound(seed=0, trials=3, footprints=(16,), calibration_samples=24)
    (row,) = rows
    assert len(row.error_ratios) == 3 and all(len(r) == 8 for r in row.error_ratios)
    assert all(0.0 < v < 10.0 for r in row.error_ratios for v in r)
    assert np.mean(row.error_ratio[:4]) > 1.2
    assert "error variance along harmonic k" in format_bound_table(rows)


def test_pooled_rows_hold_every_trial_of_each_run():
    a = reading_bound(seed=0, trials=2, footprints=(16,), calibration_samples=16)
    b = reading_bound(seed=1, trials=2, footprints=(16,), calibration_samples=16)
    (pooled,) = pool_rows([a, b])
    for name in READERS:
        assert pooled.readers[name].bits == a[0].readers[name].bits + b[0].readers[name].bits
        assert math.isclose(pooled.readers[name].mean, (a[0].readers[name].mean + b[0].readers[name].mean) / 2)
    assert len(pooled.noises) == 4
    assert pooled.error_ratios == a[0].error_ratios + b[0].error_ratios
    with pytest.raises(ValueError, match="footprints"):
        pool_rows([a, reading_bound(seed=0, trials=1, footprints=(20,), calibration_samples=16)])
    with pytest.raises(ValueError, match="at least one run"):
        pool_rows([])


def test_thresholds_follow_the_decoders_rule():
    # A face-on 12 px disc keeps 3 harmonics under the chain's blur (optics and pixel aperture),
    # so its first three bits need 9 + 2 ln 2 and each later one ln 2 more.
    drawn = photos.random_scene(np.random.default_rng(0), 12.0)
    face_on = dataclasses.replace(drawn, tilt=0.0)
    t = _thresholds(DEFAULT_FAMILY, face_on, 12.0, 9.0)
    assert np.allclose(t[:3], 9.0 + 2 * math.log(2.0))
    assert np.allclose(np.diff(t[2:]), math.log(2.0))
    # A tilted disc's mean radius is smaller, so it keeps no more harmonics.
    tilted = dataclasses.replace(drawn, tilt=math.radians(30.0))
    assert (_thresholds(DEFAULT_FAMILY, tilted, 12.0, 9.0) <= t).all()


def test_jpeg_of_the_aligned_blocks_is_the_whole_frames_jpeg_there():
    # The calibration re-encodes only the 8x8 blocks that hold the window: that is exact only if
    # JPEG quantises each block on its own, as it does for a grey frame.
    rng = np.random.default_rng(3)
    frame = cv2.GaussianBlur(np.clip(rng.normal(128, 50, (photos.FRAME_HEIGHT, photos.FRAME_WIDTH)), 0, 255)
                             .astype(np.uint8), (0, 0), 1.5)
    params = [cv2.IMWRITE_JPEG_QUALITY, photos.JPEG_QUALITY]
    whole = cv2.imdecode(cv2.imencode(".jpg", frame, params)[1], cv2.IMREAD_GRAYSCALE)
    for y0, y1, x0, x1 in ((96, 160, 200, 264), (456, 480, 600, 640), (0, 24, 0, 40)):
        part = cv2.imdecode(cv2.imencode(".jpg", np.ascontiguousarray(frame[y0:y1, x0:x1]), params)[1],
                            cv2.IMREAD_GRAYSCALE)
        assert np.array_equal(part, whole[y0:y1, x0:x1])
    # Off the block grid it is not.
    part = cv2.imdecode(cv2.imencode(".jpg", np.ascontiguousarray(frame[99:163, 203:267]), params)[1],
                        cv2.IMREAD_GRAYSCALE)
    assert not np.array_equal(part, whole[99:163, 203:267])


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="trials"):
        reading_bound(trials=0)
    with pytest.raises(ValueError, match="footprint"):
        reading_bound(footprints=(-3,))
    with pytest.raises(ValueError, match="calibration_samples must be at least 2 \\* payload_bits = 16"):
        reading_bound(calibration_samples=10)
    with pytest.raises(ValueError, match="llr_vouch"):
        reading_bound(llr_vouch=-1.0)
    with pytest.raises(SystemExit) as exc:
        main(["--seeds", "0"])
    assert exc.value.code == 2


def test_one_trial_of_one_seed_is_refused_by_the_command(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--trials", "1"])
    assert e.value.code == 2 and "--trials 1 with --seeds 1 gives no standard error" in capsys.readouterr().err
