"""TagDetector on rendered tags: round trip, graceful degradation, several tags, tilt, bad input."""
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from hri_sim.tags import DEFAULT_FAMILY, TagDetector, render_tag
from hri_sim.tags.decode import Ellipse, fit_tag

F = DEFAULT_FAMILY
DET = TagDetector()


def _card(value, size):
    return render_tag(value, size, margin=int(math.ceil(F.surround * size / 2)) + 2)


def _paste(canvas, img, x, y):
    canvas[y:y + img.shape[0], x:x + img.shape[1]] = img
    return (x + img.shape[1] / 2, y + img.shape[0] / 2)


def _truth(v):
    return format(v, f"0{F.payload_bits}b")


def test_round_trip_every_value_at_a_comfortable_size():
    tile = _card(0, 56).shape[0]
    wrong = []
    for v in range(F.max_value):
        canvas = np.full((tile + 8, tile + 8), 128, np.uint8)
        _paste(canvas, _card(v, 56), 4, 4)
        found = DET.detect(canvas)
        if len(found) != 1 or found[0].value != v:
            wrong.append((v, [(d.bits, d.value) for d in found]))
    assert not wrong, f"values not read back: {wrong[:10]}"


@pytest.mark.parametrize("size", [48, 96, 200, 300])
def test_the_centre_is_exact_whichever_pyramid_level_reads_the_disc(size):
    # Discs of radius over decode_radius (36 px) are fitted at a coarser level of the pyramid
    # (96 px: level 1, 200 and 300 px: level 2); pyrDown shifts a level's pixel grid by a quarter
    # of its pixel, which mapping the fit back to full resolution must undo.
    img = render_tag(210, size, margin=size // 4)
    (d,) = DET.detect(img)
    c = img.shape[0] / 2.0   # render_tag centres the disc; pixel corners at integers
    assert math.hypot(d.center[0] - c, d.center[1] - c) < 0.1, d.center
    assert abs(d.radius - size / 2) < 0.05 * size / 2 and d.value == 210


def test_a_family_of_more_bits_is_decoded_at_a_level_fine_enough_for_its_harmonics():
    """The coarser pyramid levels take discs over 4.5 px of radius per payload bit: a 16-bit
    family's 144 px discs whose payload sits in its highest harmonics were not reported when the
    ft8 default (36 px, level 1 at 18 px radius) served every family."""
    from hri_sim.tags import TagFamily
    from hri_sim.tags.detect import DECODE_RADIUS_PER_BIT

    assert DECODE_RADIUS_PER_BIT * F.payload_bits == 36.0 and DET.options.decode_radius is None
    f16 = TagFamily(name="ft16", payload_bits=16)
    det = TagDetector(family=f16)
    for v in (1, 2, 3, 5, 43690):
        found = det.detect(render_tag(v, 144, family=f16, margin=36))
        assert [d.value for d in found] == [v], (v, [d.bits for d in found])
    # An explicit radius is kept: at ft8's 36 px the same disc of value 1 is not read.
    assert not [d.value for d in TagDetector(family=f16, decode_radius=36).detect(
        render_tag(1, 144, family=f16, margin=36)) if d.value is not None]
    with pytest.raises(ValueError, match="decode_radius must be a finite number > 0 px"):
        TagDetector(decode_radius=0)


def test_detection_record():
    canvas = np.full((120, 160), 128, np.uint8)
    c = _paste(canvas, _card(210, 64), 30, 10)
    (d,) = DET.detect(canvas)
    assert d.bits == "11010010" and d.value == 210
    assert abs(d.center[0] - c[0]) < 0.3 and abs(d.center[1] - c[1]) < 0.3
    assert abs(d.radius - 32) < 0.5
    assert len(d.confidence) == 8 and all(0 < p <= 1 for p in d.confidence)
    assert d.to_json()["bits"] == "11010010"


def _degrade(img, rng, sigma=0.8, noise=3.0):
    out = cv2.GaussianBlur(img.astype(np.float32), (0, 0), sigma) + rng.normal(0, noise, img.shape)
    return np.clip(out, 0, 255).astype(np.uint8)


def test_graceful_order_prefix_shrinks_and_stays_correct():
    """As the footprint shrinks, the vouched prefix shrinks MSB-first and never lies."""
    rng = np.random.default_rng(0)
    for v in (210, 37, 255, 128):
        counts = []
        for size in (64, 48, 32, 24, 16, 12):
            big = _card(v, size * 4)
            small = cv2.resize(big, (big.shape[1] // 4, big.shape[0] // 4), interpolation=cv2.INTER_AREA)
            canvas = np.full((small.shape[0] + 20, small.shape[1] + 20), 128, np.uint8)
            _paste(canvas, small, 10, 10)
            found = DET.detect(_degrade(canvas, rng))
            bits = found[0].bits if found else ""
            assert _truth(v).startswith(bits), f"value {v} at {size} px: vouched {bits!r}, truth {_truth(v)}"
            counts.append(len(bits))
        assert counts[0] == F.payload_bits, f"value {v}: {counts}"
        assert counts[-1] < F.payload_bits
        # non-increasing up to one bit of noise between neighbouring sizes
        assert all(b <= a + 1 for a, b in zip(counts, counts[1:])), counts


def test_a_blurred_disc_gives_its_high_order_bits_as_the_blur_grows():
    """Blur takes the high harmonics first: as it grows the vouched prefix shrinks and stays
    correct, and the disc is still read where the blur is several pixels (it was dropped whole
    beyond max_sigma's 2 px, where ArUco still decoded a square marker of the same size)."""
    rng = np.random.default_rng(3)
    for v in (210, 99):
        for size, blurs in ((48, (1.0, 2.0, 3.0)), (96, (2.0, 4.0, 5.0))):
            img = render_tag(v, size, margin=size // 2)
            counts = []
            for s in blurs:
                found = DET.detect(_degrade(img, rng, sigma=s, noise=1.0))
                bits = found[0].bits if found else ""
                assert _truth(v).startswith(bits), f"value {v}, {size} px, blur {s}: vouched {bits!r}"
                counts.append(len(bits))
            assert all(b <= a for a, b in zip(counts, counts[1:])), (v, size, counts)
            # The blurriest still gives its MSB and more: a tenth of the radius or more in blur.
            assert counts[-1] >= 2, (v, size, counts)
            assert counts[0] == F.payload_bits, (v, size, counts)


@pytest.mark.parametrize("ratio", [-0.1, float("nan"), "0.3", True])
def test_max_blur_ratio_is_refused_by_name(ratio):
    with pytest.raises(ValueError, match="max_blur_ratio"):
        TagDetector(max_blur_ratio=ratio)


def test_without_the_relative_blur_limit_a_blurred_disc_is_not_reported():
    img = _degrade(render_tag(210, 96, margin=48), np.random.default_rng(1), sigma=5.0, noise=1.0)
    assert TagDetector(max_blur_ratio=0.0).detect(img) == []
    (d,) = DET.detect(img)
    assert _truth(210).startswith(d.bits) and len(d.bits) >= 2


def test_stricter_vouching_reads_a_prefix_of_the_default_reading():
    """Raising either vouching threshold can only shorten the reading, never change a bit."""
    rng = np.random.default_rng(5)
    strict_llr, strict_z = TagDetector(llr_vouch=60.0), TagDetector(z_vouch=4.5)
    shorter = 0
    for v in (210, 37, 99):
        for size in (32, 24, 16):
            big = _card(v, size * 4)
            small = cv2.resize(big, (big.shape[1] // 4, big.shape[0] // 4), interpolation=cv2.INTER_AREA)
            canvas = np.full((small.shape[0] + 20, small.shape[1] + 20), 128, np.uint8)
            _paste(canvas, small, 10, 10)
            img = _degrade(canvas, rng)
            base = DET.detect(img)
            base_bits = base[0].bits if base else ""
            assert _truth(v).startswith(base_bits)
            for det in (strict_llr, strict_z):
                found = det.detect(img)
                bits = found[0].bits if found else ""
                assert base_bits.startswith(bits), (v, size, bits, base_bits)
                shorter += len(bits) < len(base_bits)
    assert shorter > 0  # the thresholds bind on some of these discs


def test_several_tags_in_one_cluttered_frame():
    rng = np.random.default_rng(1)
    canvas = rng.integers(40, 220, (480, 640)).astype(np.uint8)
    canvas = cv2.GaussianBlur(canvas, (0, 0), 3)
    truth = {}
    for v, size, (x, y) in [(210, 64, (40, 40)), (77, 48, (300, 60)), (150, 96, (420, 260)), (5, 40, (80, 330))]:
        truth[v] = _paste(canvas, _card(v, size), x, y)
    found = DET.detect(canvas)
    values = sorted(d.value for d in found if d.value is not None)
    assert values == sorted(truth)
    for d in found:
        if d.value is not None:
            cx, cy = truth[d.value]
            assert math.hypot(d.center[0] - cx, d.center[1] - cy) < 1.0


@pytest.mark.parametrize("tilt_deg", [0, 30, 45, 60])
def test_tilted_tag_is_read(tilt_deg):
    v = 173
    card = _card(v, 240)
    n = card.shape[0]
    src = np.float32([[0, 0], [n, 0], [n, n], [0, n]])
    # a plane turned about the vertical axis, seen by a pinhole camera (f = 600 px) from 1.5 m
    f, z0, half = 600.0, 1.5, 0.15
    t = math.radians(tilt_deg)
    dst = []
    for sx, sy in src:
        X, Y = (sx / n - 0.5) * 2 * half, (sy / n - 0.5) * 2 * half
        Xc, Zc = X * math.cos(t), z0 + X * math.sin(t)
        dst.append([320 + f * Xc / Zc, 240 + f * Y / Zc])
    H = cv2.getPerspectiveTransform(src, np.float32(dst))
    frame = cv2.warpPerspective(card, H, (640, 480), flags=cv2.INTER_AREA, borderValue=90)
    found = DET.detect(frame)
    assert found, f"no detection at {tilt_deg} deg"
    d = found[0]
    assert _truth(v).startswith(d.bits)
    # The decoder models the plane's perspective, so a close, steep view still reads in full.
    want = 8 if tilt_deg <= 45 else 6
    assert len(d.bits) >= want, f"{tilt_deg} deg: only {d.bits!r}"
    if tilt_deg >= 30:
        assert d.axes[1] < d.axes[0] * math.cos(t) * 1.15


@pytest.mark.parametrize("tilt_axis_deg", [20, 45, 70, 135])
@pytest.mark.parametrize("footprint", [24, 48, 96])
def test_a_disc_tilted_60_degrees_about_any_axis_is_found(footprint, tilt_axis_deg):
    # The benchmark's chain (a real photo behind the card, blur, noise, JPEG), the disc on the
    # optical axis so that 60 degrees is its tilt from the line of sight. A component's box is a
    # poor ellipse for a disc squashed along a diagonal: the box is also tested as such a disc.
    from hri_sim.bench.photos import Scene, degrade, render_scene
    from hri_sim.bench.tags import PlanarMarker

    scene = Scene(photo="moon", zoom=1.0, shift=(0.5, 0.5), flip=False, footprint=footprint, center=(320.0, 240.0),
                  tilt=math.radians(60.0), tilt_axis=math.radians(tilt_axis_deg), roll=0.3, gain=1.0, offset=0.0,
                  noise_seed=footprint + tilt_axis_deg)
    marker = PlanarMarker("fourier", 173)
    found = [d for d in DET.detect(degrade(render_scene(scene, marker.intensity, marker.half_extent), scene))
             if math.hypot(d.center[0] - 320.0, d.center[1] - 240.0) < 2.0]
    assert found, f"{footprint} px tilted about {tilt_axis_deg} deg: not found"
    assert _truth(173).startswith(found[0].bits) and found[0].bits


def test_the_compiled_lenient_test_of_boxes_is_the_ring_test_of_their_ellipses():
    # lenient_boxes flags 1 exactly where the box's own ellipse passes the lenient ring test
    # computed from the ring statistics, and 2 only where it does not.
    from hri_sim.tags import _kernels
    from hri_sim.tags.detect import _LENIENT_RHOS

    rng = np.random.default_rng(2)
    img = np.full((200, 260), 150, np.uint8)
    for k in range(12):  # rings, tilted rings and blobs on a noisy ground
        centre = (int(rng.integers(20, 240)), int(rng.integers(20, 180)))
        axes = (int(rng.integers(4, 18)), int(rng.integers(3, 18)))
        cv2.ellipse(img, centre, axes, float(rng.uniform(0, 180)), 0, 360, 40, -1 if k % 3 == 0 else 2)
    img = np.clip(img + rng.normal(0, 3, img.shape), 0, 255).astype(np.uint8)
    n = 400
    rough = np.column_stack([rng.uniform(10, 250, n), rng.uniform(10, 190, n), rng.uniform(3, 20, n),
                             rng.uniform(2, 12, n), np.where(rng.random(n) < 0.5, 0.0, math.pi / 2)])
    rough[:, 3] = np.minimum(rough[:, 2], rough[:, 3])
    noise = 3.0
    flags = np.empty(n, np.int64)
    _kernels.lenient_boxes(img, rough, noise, 0.5, 3.0, _LENIENT_RHOS, flags)
    contrast, spread = np.empty(n), np.empty(n)
    _kernels.ring_scores(img, rough, _LENIENT_RHOS, 1, 16, contrast, spread)
    box = (contrast > max(4.0, 2.0 * noise)) & (spread < 2.0 * (0.45 + 2.0 / rough[:, 2]) * contrast + 3.0 * noise)
    assert np.array_equal(flags == 1, box)
    assert box.any() and (flags == 2).any() and not (flags == 2)[box].any()


@pytest.mark.parametrize("value, size, gain, offset", [
    (220, 64, 2.0, -100.0),   # read 11010010 (210) at confidence 1 before clipped pixels were left out
    (184, 48, 1.6, -40.0),    # read 185
    (141, 32, 1.6, -40.0),    # read 143
])
def test_an_overexposed_card_is_read_from_the_pixels_that_are_not_clipped(value, size, gain, offset):
    img = np.clip(np.round(render_tag(value, size, margin=size // 2).astype(float) * gain + offset), 0, 255)
    (d,) = TagDetector().detect(img.astype(np.uint8))
    assert d.value == value, (d.bits, format(value, "08b"))


def test_clipped_cards_vouch_no_wrong_bit_and_read_most_of_them():
    det = TagDetector()
    read = 0
    for gain, offset in ((1.6, -40.0), (1.0, -60.0)):   # whites above 255 / black below 0
        for value in range(3, 256, 16):
            img = np.clip(np.round(render_tag(value, 48, margin=24).astype(float) * gain + offset), 0, 255)
            for d in det.detect(img.astype(np.uint8)):
                assert format(value, "08b").startswith(d.bits), (gain, offset, value, d.bits)
                read += len(d.bits)
    assert read >= 0.9 * 8 * 32


@pytest.mark.parametrize("noise", [0.0, 2.0])
def test_a_small_overexposed_card_vouches_no_wrong_bit(noise):
    # 24 px, half the whites clipped: the outline's fit bent to the clipped values and found none,
    # so none was looked for at the refined geometry, and 200, 236 and 248 vouched a wrong bit.
    det = TagDetector()
    read = 0
    for value in (200, 236, 248, 252, 128, 60):
        rng = np.random.default_rng(value)
        img = render_tag(value, 24, margin=12).astype(float) * 1.6 - 40.0 + rng.normal(0.0, noise, (48, 48))
        for d in det.detect(np.clip(np.round(img), 0, 255).astype(np.uint8)):
            assert format(value, "08b").startswith(d.bits), (value, d.bits)
            read += len(d.bits)
    assert read >= 6 * 5


def test_partial_occlusion_keeps_the_prefix_honest():
    canvas = np.full((180, 180), 128, np.uint8)
    _paste(canvas, _card(201, 96), 16, 16)
    canvas[16:80, 120:180] = 60  # a diver's finger over part of the rim and code
    for d in DET.detect(canvas):
        assert _truth(201).startswith(d.bits)


def _fingered(value, size, *, width, depth, level, angle, seed):
    """A card of ``value`` whose disc is ``size`` px across, under a finger: a bar ``width``
    disc diameters wide coming in from beyond the card along ``angle`` (rad; a tuple of angles
    for a finger along each), its end ``depth`` radii inside the rim, of grey ``level``; then
    blur 0.8 px and noise of 3 grey levels. Returns the frame and the fraction of the disc the
    fingers cover."""
    card = _card(value, size).astype(float)
    side = card.shape[0] + 40
    img = np.full((side, side), 110.0)
    img[20:20 + card.shape[0], 20:20 + card.shape[0]] = card
    c, r = side / 2, size / 2
    yy, xx = np.mgrid[0:side, 0:side] + 0.5
    bar = np.zeros(img.shape, bool)
    for a in (angle if isinstance(angle, tuple) else (angle,)):
        along = (xx - c) * math.cos(a) + (yy - c) * math.sin(a)
        across = -(xx - c) * math.sin(a) + (yy - c) * math.cos(a)
        bar |= (along > r * (1.0 - depth)) & (np.abs(across) < width * size / 2)
    img[bar] = level
    disc = (xx - c) ** 2 + (yy - c) ** 2 < r * r
    img = cv2.GaussianBlur(img, (0, 0), 0.8) + np.random.default_rng(seed).normal(0.0, 3.0, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8), (bar & disc).sum() / disc.sum()


@pytest.mark.parametrize("angle", [0.4, 2.0, 3.6, 5.2])
def test_a_finger_over_the_rim_and_code_leaves_the_rest_of_the_disc_read(angle):
    # A bright finger over 8 % of a 48 px disc, across its rim and halfway to the centre: the
    # model fitted it as part of the disc, explained too little of the window and read nothing.
    value = 37 + int(angle * 40)
    img, covered = _fingered(value, 48, width=0.25, depth=0.5, level=190, angle=angle, seed=int(angle * 10))
    assert 0.06 < covered < 0.1
    near = [d for d in DET.detect(img) if math.dist(d.center, (img.shape[1] / 2, img.shape[0] / 2)) < 6]
    assert len(near) == 1
    assert near[0].value == value


@pytest.mark.parametrize("angle", [0.4, 2.0, 3.6, 5.2])
@pytest.mark.parametrize("width, depth", [(0.1, 0.2), (0.15, 0.5)])
def test_a_gloved_finger_joined_to_the_rim_is_read_past(angle, width, depth):
    # A dark finger narrower than the top-hat's block is part of the rim's dark component: its
    # outline and box are no disc's, and the disc was lost unless the box happened to pass. Its
    # hole is still the code region.
    value = 37 + int(angle * 40)
    img, _ = _fingered(value, 48, width=width, depth=depth, level=40, angle=angle, seed=int(angle * 10))
    centre = (img.shape[1] / 2, img.shape[0] / 2)
    near = [d for d in DET.detect(img) if math.dist(d.center, centre) < 6]
    assert len(near) == 1 and near[0].value == value
    # The search for such components is what finds it (it is an option).
    if (angle, width) in ((0.4, 0.1), (3.6, 0.15)):
        alone = TagDetector(occluded_candidates=False).detect(img)
        assert not [d for d in alone if math.dist(d.center, centre) < 6]


@pytest.mark.parametrize("angle", [0.4, 2.0, 3.6, 5.2])
@pytest.mark.parametrize("size, turn", [(48, 1.3), (48, 2.4), (64, 1.8), (32, 1.8)])
def test_two_bright_fingers_that_cut_the_rim_in_two_are_read_past(angle, size, turn):
    # Two bright fingers across the rim, halfway to the centre, cut it into two arcs: neither
    # arc's outline is a disc's, nor the hull's area moments of the larger, and the disc was
    # lost. The ellipse through the hull's vertices is the rim's (TagDetector._cut_rims).
    value = 37 + int(angle * 40)
    img, covered = _fingered(value, size, width=0.15, depth=0.5, level=190, angle=(angle, angle + turn),
                             seed=int(angle * 10))
    assert 0.07 < covered < 0.1
    centre = (img.shape[1] / 2, img.shape[0] / 2)
    near = [d for d in DET.detect(img) if math.dist(d.center, centre) < 6]
    assert len(near) == 1 and len(near[0].bits) >= (7 if size < 48 else 8)
    assert _truth(value).startswith(near[0].bits)
    # The cut rims' search is what finds it (one of these cards, by chance, is found without it).
    if (size, turn, angle) != (48, 1.3, 3.6):
        alone = TagDetector(cut_rim_candidates=False).detect(img)
        assert not [d for d in alone if math.dist(d.center, centre) < 6]


def test_fingers_that_cover_the_centre_of_a_small_disc_vouch_no_wrong_bit():
    # Fingers reaching the centre of a 24 px disc, up to a third of it covered: what the
    # occluder leaves may be too little to read, but never a wrong bit. (Read with too few
    # cells in the central band, a bright finger there made the MSB of 46 read 1.)
    read = wrong = 0
    rng = np.random.default_rng(5)
    for trial in range(24):
        value = int(rng.integers(256))
        img, _ = _fingered(value, 24, width=float(rng.choice([0.25, 0.35])), depth=1.0,
                           level=float(rng.choice([40.0, 180.0])), angle=float(rng.uniform(0, 2 * math.pi)),
                           seed=trial)
        for d in DET.detect(img):
            if math.dist(d.center, (img.shape[1] / 2, img.shape[0] / 2)) < 6:
                read += len(d.bits)
                wrong += not _truth(value).startswith(d.bits)
    assert wrong == 0
    assert read > 0  # some are read, so the test sees the occluded fits


def test_a_patch_over_the_centre_is_not_left_out_to_read_what_remains():
    # A 32 px card of value 189 under a patch of noise texture over its centre (the bench's
    # camera chain, JPEG 94), cropped round the card. Its central cells were left out, and the
    # cells round them, which the patch changes alike in every sector, read bit 3 wrong ("100").
    img = np.load(Path(__file__).with_name("centre_patch_189_32.npy"))
    for d in TagDetector().detect(img):
        assert _truth(189).startswith(d.bits), d.bits


def test_fit_tag_reports_the_pixels_it_left_out_as_covered():
    img, _ = _fingered(201, 48, width=0.25, depth=0.5, level=190, angle=1.0, seed=0)
    c = img.shape[0] / 2
    fit = fit_tag(F, img, Ellipse(c, c, 24.0, 24.0, 0.0))
    assert fit.occluded > 0 and fit.bits == _truth(201)
    clean = fit_tag(F, _fingered(201, 48, width=0.0, depth=0.0, level=190, angle=1.0, seed=0)[0],
                    Ellipse(c, c, 24.0, 24.0, 0.0))
    assert clean.occluded == 0 and clean.bits == _truth(201)
    # Asked for an occluder, the fit stops where none is left out, and is the same where one is.
    assert fit_tag(F, _fingered(201, 48, width=0.0, depth=0.0, level=190, angle=1.0, seed=0)[0],
                   Ellipse(c, c, 24.0, 24.0, 0.0), require_occluder=True) is None
    again = fit_tag(F, img, Ellipse(c, c, 24.0, 24.0, 0.0), require_occluder=True)
    assert again.occluded == fit.occluded and again.bits == fit.bits and again.confidence == fit.confidence
    with pytest.raises(ValueError, match=r"^fit_tag: require_occluder must be True or False, got 1$"):
        fit_tag(F, img, Ellipse(c, c, 24.0, 24.0, 0.0), require_occluder=1)


def test_grey_and_colour_uint8_and_float_agree():
    canvas = np.full((120, 120), 128, np.uint8)
    _paste(canvas, _card(99, 64), 10, 10)
    rgb = np.repeat(canvas[:, :, None], 3, axis=2)
    for img in (canvas, rgb, canvas.astype(np.float32) / 255.0, rgb.astype(np.float64) / 255.0):
        (d,) = DET.detect(img)
        assert d.value == 99


@pytest.mark.parametrize("image, match", [
    (np.zeros((4, 4, 4, 4), np.uint8),
     "must be \\(H, W\\) grey, \\(H, W, 1\\), \\(H, W, 3\\) RGB or \\(H, W, 4\\) RGBA"),
    (np.zeros((8, 8, 2), np.uint8), "got shape \\(8, 8, 2\\)"),
    (np.zeros((5,), np.uint8), "must be \\(H, W\\)"),
    (np.zeros((0, 10), np.uint8), "must not be empty"),
    (np.zeros((10, 10), np.int32), "dtype"),
    (np.full((10, 10), np.nan, np.float32), "NaN or inf"),
    (np.full((10, 10), 2.0, np.float32), "\\[0, 1\\]"),
    ([[0, 1], [1, 0]], "numpy array"),
])
def test_bad_images_raise_value_error_naming_the_parameter(image, match):
    with pytest.raises(ValueError, match=match) as exc:
        DET.detect(image)
    assert '"image"' in str(exc.value)


def test_a_float_image_of_either_byte_order_reads_the_same_tag():
    img = render_tag(210, 48, margin=12).astype(np.float64) / 255.0
    (a,) = TagDetector().detect(img)
    (b,) = TagDetector().detect(img.astype(">f8"))
    (c,) = TagDetector().detect(img.astype(">f4"))
    assert a.value == b.value == c.value == 210 and a.center == b.center


def test_a_float16_image_is_read_as_float32():
    # Refused before ("must be uint8 or float32/float64"), though a float image in [0, 1] is taken.
    img = render_tag(210, 48, margin=12)
    (d,) = TagDetector().detect(img.astype(np.float16) / 255)
    (e,) = TagDetector().detect(img.astype(np.float16).astype(np.float32) / 255)
    assert d.value == e.value == 210 and d.center == e.center
    with pytest.raises(ValueError, match=r"must be uint8, or float16, float32 or float64 in \[0, 1\], got dtype int16"):
        TagDetector().detect(img.astype(np.int16))


def test_a_float_image_out_of_range_shows_the_offending_extremes():
    # Before: "must lie in [0, 1], got values in [0, 1]" for a value 1e-9 above 1.
    g = render_tag(210, 48, margin=12) / 255.0
    g[0, 0] = 1 + 1e-9
    with pytest.raises(ValueError, match=r"got values in \[0\.0, 1\.000000001\] \(1 of 5184 values outside\)$"):
        DET.detect(g)
    g[0, 0], g[1, 1], g[2, 2] = -2.5e-12, 1.5, 1.25
    with pytest.raises(ValueError, match=r"got values in \[-2\.5e-12, 1\.5\] \(3 of 5184 values outside\)$"):
        DET.detect(g)


def test_grey_rgb_and_rgba_layouts_read_the_same_tag():
    grey = render_tag(37, 64, margin=16)
    rgb = np.repeat(grey[:, :, None], 3, axis=2)
    rgba = np.concatenate([rgb, np.full(grey.shape + (1,), 255, np.uint8)], axis=2)
    for img in (grey, grey[:, :, None], rgb, rgba, rgb.astype(np.float32) / 255):
        (d,) = DET.detect(img)
        assert d.value == 37, img.shape


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="z_vouch"):
        TagDetector(z_vouch=-1)
    # Accepted before, then an OverflowError in detect (z_vouch ** 2), an empty result (an
    # infinite min_radius) or a boolean taken as a bound.
    for name in ("z_vouch", "llr_vouch", "noise_inflation"):
        with pytest.raises(ValueError, match=rf"^TagDetector: {name} must be at most 1e\+06, got 1e\+155$"):
            TagDetector(**{name: 1e155})
        with pytest.raises(ValueError, match=rf"^fit_tag: {name} must be at most 1e\+06"):
            fit_tag(DEFAULT_FAMILY, np.zeros((40, 40)), Ellipse(20.0, 20.0, 8.0, 8.0, 0.0), **{name: 1e155})
    with pytest.raises(ValueError, match=r"^TagDetector: min_radius must be a finite number >= 2 \(px\), got inf$"):
        TagDetector(min_radius=float("inf"))
    with pytest.raises(ValueError, match="max_radius"):
        TagDetector(max_radius=float("inf"))
    # NumPy scalars are numbers here as everywhere, and inf keeps its meaning (report every disc).
    assert TagDetector(max_excursion_z=np.float32(3.0), max_hole_surround=np.int64(3)).options.max_excursion_z == 3.0
    assert TagDetector(max_excursion_z=math.inf).options.max_excursion_z == math.inf
    for name, value in (("min_r2", True), ("min_quick_r2", True), ("max_surround_resid", False)):
        with pytest.raises(ValueError, match=rf"^TagDetector: {name} must be a number in \[0, 1.5\], got {value}$"):
            TagDetector(**{name: value})
    with pytest.raises(ValueError, match="llr_vouch"):
        TagDetector(llr_vouch=float("nan"))
    with pytest.raises(TypeError, match="valid"):
        TagDetector(zvouch=3)
    with pytest.raises(ValueError, match="quick_retry_radii"):
        TagDetector(quick_retry_radii=[0.9])
    with pytest.raises(ValueError, match="quick_retry_radii"):
        TagDetector(quick_retry_radii=(0.2,))
    with pytest.raises(ValueError, match="max_excursion_z"):
        TagDetector(max_excursion_z=-1.0)
    with pytest.raises(ValueError, match="hole_candidates"):
        TagDetector(hole_candidates=1)
    with pytest.raises(ValueError, match="occluded_candidates"):
        TagDetector(occluded_candidates="yes")
    with pytest.raises(ValueError, match=r"^TagDetector: cut_rim_candidates must be True or False, got 1$"):
        TagDetector(cut_rim_candidates=1)
    with pytest.raises(ValueError, match="max_hole_surround"):
        TagDetector(max_hole_surround=0.0)
    for band in ((1.5, 0.5), (0.5,), [0.5, 1.5], (-1.0, 1.0), (0.5, float("inf")), (True, 2.0)):
        with pytest.raises(ValueError, match="full_fit_band"):
            TagDetector(full_fit_band=band)
    assert TagDetector(full_fit_band=None).options.full_fit_band is None
    for radius in (-1.0, float("inf"), False, None):
        with pytest.raises(ValueError, match="full_fit_radius"):
            TagDetector(full_fit_radius=radius)
    for name, bad in (("faint_noise_ratio", -0.5), ("faint_noise_ratio", float("nan")), ("faint_contrast_snr", 0.0),
                      ("faint_min_radius", True)):
        with pytest.raises(ValueError, match=name):
            TagDetector(**{name: bad})
    assert TagDetector(faint_noise_ratio=0).options.faint_noise_ratio == 0


def test_numpy_integers_are_ints_of_the_options_and_bools_are_not():
    # threshold_block=np.int64(7) was refused: "must be an odd int >= 3, got np.int64(7)".
    opts = TagDetector(threshold_block=np.int64(7)).options
    assert opts.threshold_block == 7 and type(opts.threshold_block) is int
    assert TagDetector(threshold_block=np.uint8(9)).options == TagDetector(threshold_block=9).options
    for bad in (True, np.bool_(True), np.int64(6), 7.0, 1):
        with pytest.raises(ValueError, match=r"^TagDetector: threshold_block must be an odd int >= 3, got "):
            TagDetector(threshold_block=bad)
    # The numbers of quick_retry_radii likewise (np.float32 is not a Python float), not bools.
    radii = TagDetector(quick_retry_radii=(np.float32(0.75), np.int64(1))).options.quick_retry_radii
    assert radii == (0.75, 1.0) and all(type(k) is float for k in radii)
    with pytest.raises(ValueError, match="quick_retry_radii"):
        TagDetector(quick_retry_radii=(True,))
    # The same frame reads the same through a detector built either way.
    img = render_tag(99, 64, margin=16)
    (a,), (b,) = TagDetector(threshold_block=np.int32(7)).detect(img), DET.detect(img)
    assert a.value == b.value == 99 and a.center == b.center


def test_near_the_threshold_the_full_fit_of_the_readings_decides():
    """Where a bit's linearised likelihood ratio is near what it needs, the readings are fitted in
    full and decide. On the bench's 16 px discs of seed 0 that vouches a bit more on some discs
    (the linearisation had understated the rival's residual) and a bit less on others (it had
    overstated it); none is wrong either way, and without the band nothing changes."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    full, linear = TagDetector(), TagDetector(full_fit_band=None)
    more = fewer = 0
    for fr in iter_bench_frames("fourier", footprints=(16,), trials=40, seed=0):
        a, b = score_fourier(full.detect(fr.image), fr), score_fourier(linear.detect(fr.image), fr)
        assert a.wrong_bits == 0 and b.wrong_bits == 0
        assert a.found == b.found
        more += a.bits > b.bits
        fewer += a.bits < b.bits
    assert more >= 3 and fewer >= 1, (more, fewer)


def test_on_small_discs_every_reading_fitted_in_full_reads_what_the_free_fit_condemns():
    """On a disc of a few pixels the free fit often settles in a wrong minimum of radius and blur,
    and its amplitudes then condemn the disc (unless another minimum the pixels cannot rule out
    is one a tag explains). With every reading fitted in full, the bench's 12 px discs of seeds 0
    and 1 read more bits: some of them on discs that read none before. None is wrong."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    full, linear = TagDetector(), TagDetector(full_fit_radius=0.0)
    gained = rescued = lost = 0
    frames = [fr for seed in (0, 1) for fr in iter_bench_frames("fourier", footprints=(12,), trials=40, seed=seed)]
    for fr in frames:
        a, b = score_fourier(full.detect(fr.image), fr), score_fourier(linear.detect(fr.image), fr)
        assert a.wrong_bits == 0 and b.wrong_bits == 0
        gained += max(a.bits - b.bits, 0)
        lost += max(b.bits - a.bits, 0)
        rescued += a.bits > 0 and b.found and b.bits == 0
    assert rescued >= 2 and gained >= lost + 4, (gained, lost, rescued)


def test_a_contour_too_large_is_screened_again_at_smaller_radii():
    """Where a disc's outline took in dark pixels beside the rim, the quick fit at the contour's
    radius fails; retried at smaller radii it passes, and the full fit reads correct bits. On the
    bench's seed-1 discs of 12 and 20 px the retry finds a few discs more (three), none with a
    wrong bit (outlines only: the holes of the rims find the same discs)."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    retry, no_retry = TagDetector(hole_candidates=False), TagDetector(quick_retry_radii=(), hole_candidates=False)
    gained = extra_bits = 0
    for fr in iter_bench_frames("fourier", footprints=(12, 20), trials=40, seed=1):
        with_retry, without = score_fourier(retry.detect(fr.image), fr), score_fourier(no_retry.detect(fr.image), fr)
        assert with_retry.wrong_bits == 0 and without.wrong_bits == 0
        gained += with_retry.found and not without.found
        extra_bits += with_retry.bits - without.bits
    assert gained >= 2
    assert extra_bits >= 4


def _holes_by_flood(mask_of_component):
    """Hole pixels of one component's box (True: the component), by a plain 4-connected flood of
    the other pixels from the box's edge."""
    h, w = mask_of_component.shape
    outside = np.zeros((h, w), bool)
    stack = [(y, x) for y in range(h) for x in range(w) if (y in (0, h - 1) or x in (0, w - 1))
             and not mask_of_component[y, x]]
    for y, x in stack:
        outside[y, x] = True
    while stack:
        y, x = stack.pop()
        for yy, xx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
            if 0 <= yy < h and 0 <= xx < w and not outside[yy, xx] and not mask_of_component[yy, xx]:
                outside[yy, xx] = True
                stack.append((yy, xx))
    return ~outside & ~mask_of_component


def _components(mask):
    """``(n, runs, stats, labels)``: the detector's runs of the mask's 8-connected components
    (what the candidates' kernels read) and OpenCV's labels and statistics of the same
    components, which number them alike (test_compiled_components_are_opencvs)."""
    n, runs, stats = TagDetector()._label(mask, 0)
    n_cv, labels, stats_cv, _ = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
    assert n == n_cv and np.array_equal(stats[1:], stats_cv[1:])
    return n, runs, stats_cv, labels


def test_component_holes_are_what_each_ring_encloses():
    from hri_sim.tags import _kernels

    mask = np.zeros((60, 120), np.uint8)
    cv2.circle(mask, (20, 20), 9, 255, 2)            # a closed ring...
    cv2.rectangle(mask, (28, 18), (45, 40), 255, -1)  # ...touched from outside by a dark blob
    mask[19:22, 19:22] = 255                          # a separate dark speck inside it
    cv2.ellipse(mask, (70, 25), (12, 7), 30, 0, 360, 255, 2)  # a tilted ring
    cv2.ellipse(mask, (100, 25), (9, 9), 0, 40, 360, 255, 2)  # an open ring: no hole
    n, runs, stats, labels = _components(mask)
    comps = np.arange(n - 1, dtype=np.int64)
    out = np.empty((len(comps), 7))
    m = _kernels.component_holes(*runs, stats, comps, 1.0, out)
    rows = {int(r[0]): r for r in out[:m]}
    for i in range(1, n):
        x, y, w, h, _ = stats[i]
        hole = _holes_by_flood(labels[y:y + h, x:x + w] == i)
        if not hole.any():
            assert i - 1 not in rows
            continue
        ys, xs = np.nonzero(hole)
        px, py = x + xs + 0.5, y + ys + 0.5
        area, cx, cy, a, b, _ = rows[i - 1][1:]
        assert area == hole.sum()
        assert cx == pytest.approx(px.mean()) and cy == pytest.approx(py.mean())
        lam = np.linalg.eigvalsh(np.cov(np.vstack([px, py]), bias=True) + np.eye(2) / 12)
        assert (a, b) == pytest.approx((2 * math.sqrt(lam[1]), 2 * math.sqrt(lam[0])))
    # The ring with the blob and the speck, and the tilted ring, have holes (centred on the drawn
    # centres' pixels, at +0.5); the open ring has none.
    centres = sorted((r[2], r[3]) for r in rows.values())
    assert len(centres) == 2
    assert centres[0] == pytest.approx((20.5, 20.5), abs=0.3) and centres[1] == pytest.approx((70.5, 25.5), abs=0.3)
    tilted = next(r for r in rows.values() if r[2] > 50)
    assert tilted[4] == pytest.approx(12 - 1, abs=0.6) and tilted[5] == pytest.approx(7 - 1, abs=0.6)
    assert math.degrees(tilted[6]) % 180 == pytest.approx(30, abs=3)


def test_the_hull_vertices_of_a_cut_rim_lie_on_its_ellipse():
    # A rim cut twice (two fingers across it): its larger arc's hull has the area of an arc and
    # the chords across the gaps, so its moments are no disc's; its vertices lie on the rim's
    # outer edge, and the ellipse and the circle through them are the rim's.
    from hri_sim.tags import _kernels

    mask = np.zeros((120, 240), np.uint8)
    cv2.ellipse(mask, (60, 60), (30, 22), 20, 15, 245, 255, 3)    # a tilted rim, 230 degrees of it
    cv2.ellipse(mask, (60, 60), (30, 22), 20, 275, 345, 255, 3)   # and the piece between the fingers
    cv2.ellipse(mask, (170, 60), (26, 26), 0, 100, 330, 255, 3)   # a round rim, 230 degrees of it
    n, runs, stats, _ = _components(mask)
    comps = np.arange(n - 1, dtype=np.int64)
    out = np.empty((len(comps), 14))
    _kernels.outline_ellipses(*runs, stats, comps, out)
    tilted = int(np.argmax(np.where(stats[1:, 0] < 120, stats[1:, 4], 0)))
    nv, cx, cy, a, b, _ = out[tilted, :6]
    assert math.dist((cx, cy), (60, 60)) > 3 or b < 20  # the moments are the arc's
    vcx, vcy, va, vb, vangle = out[tilted, 6:11]
    assert math.dist((vcx, vcy), (60, 60)) < 1.5 and abs(va - 31) < 1.5 and abs(vb - 23) < 1.5
    assert abs((vangle - math.radians(20) + math.pi / 2) % math.pi - math.pi / 2) < 0.1
    round_ = int(np.argmax(np.where(stats[1:, 0] > 120, stats[1:, 4], 0)))
    ccx, ccy, cr = out[round_, 11:14]
    assert math.dist((ccx, ccy), (170, 60)) < 1.0 and abs(cr - 27.5) < 1.0
    assert math.dist(out[round_, 1:3], (170, 60)) > 3  # the moments are the arc's


def test_outline_ellipses_are_the_moments_of_each_components_hull():
    from hri_sim.tags import _kernels

    mask = np.zeros((80, 160), np.uint8)
    cv2.ellipse(mask, (30, 30), (14, 9), 25, 0, 360, 255, 2)   # a tilted rim
    cv2.circle(mask, (80, 30), 10, 255, -1)                     # a filled disc
    cv2.rectangle(mask, (110, 10), (150, 20), 255, -1)           # a bar
    cv2.ellipse(mask, (125, 55), (20, 12), -40, 30, 300, 255, 3)  # an open arc
    n, runs, stats, labels = _components(mask)
    comps = np.arange(n - 1, dtype=np.int64)
    out = np.empty((len(comps), 6))
    _kernels.outline_ellipses(*runs, stats, comps, out)
    for i in range(1, n):
        ys, xs = np.nonzero(labels == i)
        ext = np.array([(xs[ys == y].min(), y) for y in np.unique(ys)] + [(xs[ys == y].max(), y) for y in np.unique(ys)],
                       np.int32)
        hull = cv2.convexHull(ext)
        mo = cv2.moments(hull.astype(np.float32))  # a polygon's area moments
        cov = np.array([[mo["mu20"], mo["mu11"]], [mo["mu11"], mo["mu02"]]]) / mo["m00"]
        lam = np.linalg.eigvalsh(cov)
        nv, cx, cy, a, b, angle = out[i - 1]
        assert nv == len(hull)
        assert (cx, cy) == pytest.approx((mo["m10"] / mo["m00"], mo["m01"] / mo["m00"]), abs=1e-9)
        assert (a, b) == pytest.approx((2 * math.sqrt(lam[1]), 2 * math.sqrt(lam[0])), rel=1e-9)
    rim = min(out, key=lambda r: math.hypot(r[1] - 30, r[2] - 30))
    assert (rim[1], rim[2]) == pytest.approx((30, 30), abs=0.3)
    assert rim[3] == pytest.approx(14 + 0.5, abs=0.7) and rim[4] == pytest.approx(9 + 0.5, abs=0.7)
    assert math.degrees(rim[5]) % 180 == pytest.approx(25, abs=2)


def test_a_rim_touching_clutter_is_found_by_its_hole():
    """Where dark background or clutter touches a disc's rim, the outline takes it in and is too
    large to screen; the hole the rim encloses still gives the disc. On the bench's seed-1 discs
    of 12 and 16 px this finds several discs more (and reads more bits), none with a wrong bit."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    outline_only = TagDetector(hole_candidates=False)
    gained = lost = extra_bits = 0
    for fr in iter_bench_frames("fourier", footprints=(12, 16), trials=40, seed=1):
        with_holes, without = score_fourier(DET.detect(fr.image), fr), score_fourier(outline_only.detect(fr.image), fr)
        assert with_holes.wrong_bits == 0 and without.wrong_bits == 0
        gained += with_holes.found and not without.found
        lost += without.found and not with_holes.found
        extra_bits += with_holes.bits - without.bits
    assert gained >= 4 and lost == 0
    assert extra_bits >= 8


def test_a_disc_too_small_for_its_hole_to_start_the_fit_is_not_read_by_it():
    """The hole of an 8 px disc is a few pixels; a fit started from its moments settled in
    another minimum of this bench disc (seed 6, trial 31) and vouched a wrong second bit, 11 for
    10. Discs under _HOLE_MIN_RADIUS are found by their outlines only."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    fr = next(f for j, f in enumerate(iter_bench_frames("fourier", footprints=(8,), trials=32, seed=6)) if j == 31)
    assert score_fourier(DET.detect(fr.image), fr).wrong_bits == 0


def test_a_fit_flattened_beyond_the_tilt_a_disc_can_have_is_not_reported():
    """In this bench frame (seed 6, 20 px, trial 27) a blob of the photo beside the tag fitted
    as a disc squashed to b/a 0.32, some 71 degrees of tilt; a fit must keep b >= 0.4 a."""
    from hri_sim.bench.tags import iter_bench_frames, score_fourier

    fr = next(f for j, f in enumerate(iter_bench_frames("fourier", footprints=(20,), trials=28, seed=6)) if j == 27)
    found = DET.detect(fr.image)
    assert score_fourier(found, fr).found
    assert len(found) == 1 and all(d.axes[1] >= 0.4 * d.axes[0] for d in found)


def test_holes_in_clutter_are_not_reported_where_the_surround_is_busy(monkeypatch):
    """Holes of the tag-free photos' clutter (letters in a line of text, mostly) make discs that
    the model fits; their surround rings are busy, where a card's is uniform grey, so none is
    reported. Without the two surround tests some would be."""
    import hri_sim.tags.detect as detect_module
    from hri_sim.bench.tags import make_free_frames

    frames = list(make_free_frames(seed=0))
    assert sum(len(DET.detect(fr.image)) for fr in frames) == 0
    monkeypatch.setattr(detect_module, "_HOLE_SURROUND_SCREEN", math.inf)
    unscreened = TagDetector(max_hole_surround=math.inf)
    assert sum(len(unscreened.detect(fr.image)) for fr in frames) >= 3


def test_holes_inside_a_disc_already_read_are_not_fitted(monkeypatch):
    """The dark rings of a payload enclose holes too, and a disc is seen at two pyramid levels;
    once a disc is read, no hole inside it is fitted again (on the environments' 320x240 frames
    such fits had taken a fifth of the detector's time)."""
    import hri_sim.tags.detect as detect_module

    fits = []
    fit_tag = detect_module.fit_tag
    monkeypatch.setattr(detect_module, "fit_tag", lambda *a, **k: fits.append(1) or fit_tag(*a, **k))
    outline_only = TagDetector(hole_candidates=False)
    for v in (85, 170, 201):
        for size in (32, 48, 64):
            canvas = np.full((120, 160), 60, np.uint8)
            card = _card(v, size)
            _paste(canvas, card, (160 - card.shape[1]) // 2, (120 - card.shape[0]) // 2)
            canvas = cv2.GaussianBlur(canvas, (0, 0), 0.8)
            fits.clear()
            assert [d.value for d in DET.detect(canvas)] == [v]
            n_with = len(fits)
            fits.clear()
            outline_only.detect(canvas)
            assert n_with == len(fits), (v, size)


def test_no_detection_in_a_uniform_or_noise_frame():
    rng = np.random.default_rng(3)
    assert DET.detect(np.full((240, 320), 128, np.uint8)) == []
    noise = rng.integers(0, 256, (240, 320)).astype(np.uint8)
    assert all(d.value is None for d in DET.detect(noise))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(hnp.arrays(np.uint8, st.tuples(st.integers(1, 90), st.integers(1, 90)),
                  elements=st.integers(0, 255)))
def test_detect_never_raises_on_valid_images(img):
    for d in DET.detect(img):
        assert len(d.confidence) == len(d.bits)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.integers(1, 70), st.integers(1, 70), st.sampled_from([(), (1,), (3,), (4,)]),
       st.sampled_from(["uint8", "float32", "float64"]), st.integers(0, 2**32 - 1))
def test_detect_never_raises_on_any_layout_and_dtype_it_takes(h, w, channels, dtype, seed):
    rng = np.random.default_rng(seed)
    img = rng.integers(0, 256, (h, w, *channels)).astype(np.uint8)
    if dtype != "uint8":
        img = (img / 255.0).astype(dtype)
    for d in DET.detect(img):
        assert len(d.confidence) == len(d.bits)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), fill=st.floats(0.0, 0.7), h=st.integers(1, 90), w=st.integers(1, 90))
def test_compiled_components_are_opencvs(seed, fill, h, w):
    """The detector's own labelling gives OpenCV's components, numbering, boxes and areas
    (background row aside) on masks of any shape and fill, each component's runs in raster order,
    and again when its run arrays are reused for a second mask."""
    rng = np.random.default_rng(seed)
    det = TagDetector()
    for _ in range(2):
        mask = np.where(rng.random((h, w)) < fill, 255, 0).astype(np.uint8)
        # Strokes too: long runs that cross the 8-pixel words and join rows.
        for _ in range(3):
            y, x0 = rng.integers(0, h), rng.integers(0, w)
            mask[y, x0:x0 + rng.integers(1, 40)] = 255
        n, (runs, start), stats = det._label(mask, 0)
        n_cv, labels_cv, expected, _ = cv2.connectedComponentsWithStatsWithAlgorithm(mask, 8, cv2.CV_32S, cv2.CCL_BBDT)
        assert n == n_cv
        assert np.array_equal(stats[1:], expected[1:])
        assert not stats[0].any()
        labels = np.zeros((h, w), np.int32)
        for c in range(1, n):
            seg = runs[:, start[c]:start[c + 1]]
            assert (np.diff(seg[0]) >= 0).all()  # rows in order
            same_row = np.diff(seg[0]) == 0
            assert (seg[1, 1:][same_row] > seg[2, :-1][same_row] + 1).all()  # in order, apart
            for y, x0, x1 in seg.T:
                labels[y, x0:x1 + 1] = c
        assert (runs[2, :start[n]] - runs[1, :start[n]] + 1).sum() == (mask > 0).sum()
        assert np.array_equal(labels, labels_cv)


def _faint_and_loud_frames():
    """A faint tag in quiet noise, and a frame of loud noise whose noise estimate alone would
    raise the faint tag's dark threshold far above its rim."""
    rng = np.random.default_rng(7)
    faint = np.full((160, 160), 128.0)
    tag = _card(150, 48).astype(float)
    y = x = (160 - tag.shape[0]) // 2
    faint[y:y + tag.shape[0], x:x + tag.shape[1]] = 128.0 + 0.3 * (tag - 128.0)
    faint = np.clip(faint + rng.normal(0, 1.5, faint.shape), 0, 255).astype(np.uint8)
    loud = np.clip(128.0 + rng.normal(0, 25, (160, 160)), 0, 255).astype(np.uint8)
    return faint, loud


def _reading(detections):
    return [(round(d.center[0], 6), round(d.center[1], 6), d.bits) for d in detections]


def test_one_detector_serves_two_threads_at_once(monkeypatch):
    """Two threads inside one detector's detect() at the same time each read their own frame as
    a thread alone does. The threads are made to overlap where it matters: the first waits, with
    its frame's state made, until the second has made its own, then reads on."""
    import threading

    det = TagDetector()
    faint, loud = _faint_and_loud_frames()
    alone = {"faint": _reading(det.detect(faint)), "loud": _reading(det.detect(loud))}
    (reading,) = alone["faint"]
    assert reading[2] and _truth(150).startswith(reading[2])  # alone, the faint tag is read

    first_in, second_in = threading.Event(), threading.Event()
    original = TagDetector._candidates

    def overlapping(self, im, level, r_lo, r_hi):
        if level == 0:
            if threading.current_thread().name == "faint":
                first_in.set()
                assert second_in.wait(30)
            else:
                assert first_in.wait(30)
                second_in.set()
        return original(self, im, level, r_lo, r_hi)

    monkeypatch.setattr(TagDetector, "_candidates", overlapping)
    got, errors = {}, []

    def run(name, img):
        try:
            got[name] = _reading(det.detect(img))
        except Exception as e:  # noqa: BLE001  (reported by the assertion below)
            errors.append(repr(e))

    threads = [threading.Thread(target=run, args=(n, img), name=n) for n, img in (("faint", faint), ("loud", loud))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors and got == alone


def test_a_detector_pickles_with_its_options():
    import pickle

    det = TagDetector(z_vouch=3.0)
    faint, _ = _faint_and_loud_frames()
    alone = _reading(det.detect(faint))  # a detector that has read a frame, its per-thread state made
    copy = pickle.loads(pickle.dumps(det))
    assert copy.options == det.options and copy.family == det.family
    assert _reading(copy.detect(faint)) == alone


@pytest.mark.parametrize("size", [12, 14, 16, 18, 20, 22, 24])
def test_sharp_small_tags_are_read(size):
    """A tag rendered sharp (render_tag's own anti-aliasing, no further blur, no noise) is found
    and read at every footprint, as a blurred one is: its contour lies inside the rim, so the fit
    also starts half a pixel further out at the least blur, and its refinement ends with a
    projected step (before, 33-75 % of the discs of 14-24 px were found, and `hri-sim tag render
    99 --size 20` did not decode)."""
    rng = np.random.default_rng(size)
    for v in rng.choice(F.max_value, 8, replace=False).tolist() + [99]:
        card = _card(v, size)
        canvas = np.full((96, 128), 128, np.uint8)
        x, y = (int(rng.integers(2, lim - card.shape[0] - 2)) for lim in (128, 96))
        cx, cy = _paste(canvas, card, x, y)
        found = [d for d in DET.detect(canvas) if math.hypot(d.center[0] - cx, d.center[1] - cy) < size / 4]
        assert len(found) == 1, (v, size, [(d.bits, d.center, d.radius) for d in DET.detect(canvas)])
        bits = found[0].bits
        assert bits == _truth(v)[:len(bits)], (v, bits)
        assert len(bits) >= (8 if size >= 20 else 2), (v, size, bits)


def test_a_payload_ring_is_not_reported_as_a_disc_of_its_own():
    """Inside a disc the detector read, a smaller disc centred on it is one of its payload rings.
    On this noise-free 18 px tag blurred by 0.65 px the tag reads no bit, and its inner ring,
    fitted as a disc of 4.4 px radius, vouched a wrong "1" and was reported instead of it."""
    canvas = np.full((120, 160), 128, np.uint8)
    cx, cy = _paste(canvas, render_tag(68, 18, margin=6), 12, 44)
    found = DET.detect(cv2.GaussianBlur(canvas, (0, 0), 0.65))
    assert [round(d.radius) for d in found] == [9], [(d.bits, d.radius) for d in found]
    assert found[0].bits == _truth(68)[:len(found[0].bits)]
    assert math.hypot(found[0].center[0] - cx, found[0].center[1] - cy) < 1.0
