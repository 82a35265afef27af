"""The occlusion benchmark: fingers over every marker, the same ones on the same frames."""
import itertools
import math

import numpy as np
import pytest

from hri_sim.bench import photos
from hri_sim.bench.occlusion import (
    OCCLUDERS,
    Finger,
    Occluder,
    covered_fraction,
    finger_cover,
    format_occlusion_table,
    main,
    measure_occlusion,
    occlusion_frames,
)


def _disc_share(width, depth):
    """The share of the disc (diameter 1) a finger covers when its rounded tip lies inside it: a
    strip from the rim to the tip's centre, and the half-disc of the tip."""
    r, a = 0.5, width / 2.0
    start = (1.0 - depth) * r + a
    strip = a * math.sqrt(r * r - a * a) + r * r * math.asin(a / r) - 2.0 * a * start
    return (strip + math.pi * a * a / 2.0) / (math.pi * r * r)


def _square_share(width, depth):
    """The share of the unit square a finger along one of its axes covers."""
    a = width / 2.0
    start = (1.0 - depth) * 0.5 + a
    return 2.0 * a * (0.5 - start) + math.pi * a * a / 2.0


@pytest.mark.parametrize("width, depth", [(0.25, 1.0), (0.2, 0.5), (0.1, 0.3)])
def test_a_finger_covers_the_share_its_geometry_gives(width, depth):
    for angle in (0.0, 1.1, 4.0):  # a disc's share does not depend on where the finger comes from
        f = Finger(angle=angle, width=width, tip=0.5 * (1.0 - depth), grey=0.2)
        assert covered_fraction("fourier", [f]) == pytest.approx(_disc_share(width, depth), abs=2e-3)
    for angle in (0.0, math.pi / 2, math.pi):
        f = Finger(angle=angle, width=width, tip=0.5 * (1.0 - depth), grey=0.2)
        for kind in ("apriltag", "aruco"):
            assert covered_fraction(kind, [f]) == pytest.approx(_square_share(width, depth), abs=2e-3)
    # Along a diagonal the square's corner lies beyond the inscribed circle: more of it is covered.
    diagonal = Finger(angle=math.pi / 4, width=width, tip=0.5 * (1.0 - depth), grey=0.2)
    assert covered_fraction("aruco", [diagonal]) > _square_share(width, depth) + 0.01


def test_a_fingers_rounded_tip_stops_at_its_depth():
    f = Finger(angle=0.0, width=0.2, tip=0.25, grey=0.7)
    covered, value = finger_cover(np.array([0.26, 0.24, 0.36, 0.36, 1.2, 1.45, 0.5, 0.5]),
                                  np.array([0.0, 0.0, 0.095, 0.105, 0.0, 0.0, 0.0, -0.095]), [f])
    assert covered.tolist() == [True, False, True, False, True, False, True, True]
    # Its grey is its own, a little darker at the sides; 0 where there is no finger.
    assert 0.7 * 0.8 - 0.02 <= value[7] < value[6] - 0.05 and value[6] <= 0.72 and value[1] == value[5] == 0.0


def _pixel_corners_on_plane(scene):
    gx, gy = np.meshgrid(np.arange(photos.FRAME_WIDTH + 1.0), np.arange(photos.FRAME_HEIGHT + 1.0))
    hinv = np.linalg.inv(scene.homography)
    den = hinv[2, 0] * gx + hinv[2, 1] * gy + hinv[2, 2]
    return ((hinv[0, 0] * gx + hinv[0, 1] * gy + hinv[0, 2]) / den,
            (hinv[1, 0] * gx + hinv[1, 1] * gy + hinv[1, 2]) / den)


def test_every_marker_sees_the_same_fingers_on_the_same_scene():
    fingers, frames = occlusion_frames(Occluder(0.25, 1.0), seed=0, footprint=48.0, trial=1, degraded=False)
    _, plain = occlusion_frames(Occluder(fingers=0), seed=0, footprint=48.0, trial=1, degraded=False)
    scene = frames["fourier"].scene
    assert all(fr.scene == scene for fr in frames.values()) and len(fingers) == 1
    # Pixels whose four corners all lie on the (convex) finger are wholly covered by it.
    px, py = _pixel_corners_on_plane(scene)
    on = finger_cover(px, py, fingers)[0]
    whole = on[:-1, :-1] & on[1:, :-1] & on[:-1, 1:] & on[1:, 1:]
    cx, cy = (px[:-1, :-1] + px[1:, 1:]) / 2.0, (py[:-1, :-1] + py[1:, 1:]) / 2.0
    in_disc = whole & (np.hypot(cx, cy) < 0.5)
    beyond = whole & (np.maximum(abs(cx), abs(cy)) > 0.8)   # beyond every marker's card
    assert in_disc.sum() > 50 and beyond.sum() > 50
    for kind in ("apriltag", "aruco"):
        assert np.array_equal(frames[kind].image[whole], frames["fourier"].image[whole]), kind
    # The finger is drawn there, over the markers and the photo beyond them ...
    for region in (in_disc, beyond):
        diff = np.abs(frames["aruco"].image[region].astype(int) - plain["aruco"].image[region].astype(int))
        assert diff.mean() > 10
    # ... and nowhere else: away from it each frame is the plain one.
    near = finger_cover(cx, cy, [Finger(f.angle, f.width + 0.1, f.tip - 0.05, f.grey) for f in fingers])[0]
    for kind, fr in frames.items():
        assert np.array_equal(fr.image[~near], plain[kind].image[~near]), kind


def test_the_same_seed_gives_the_same_rows():
    kw = {"footprints": (24,), "occluders": (Occluder(0.15, 0.5),), "trials": 2}
    first = measure_occlusion(seed=3, **kw)
    assert measure_occlusion(seed=3, **kw) == first
    # Another seed turns the fingers, which changes how much of a square they cover.
    other = measure_occlusion(seed=4, **kw)
    assert [r.covered for r in other if r.marker == "aruco"] != [r.covered for r in first if r.marker == "aruco"]


def test_without_fingers_every_marker_is_read_and_the_rows_report_the_cover():
    heavy = Occluder(0.25, 1.0)
    rows = measure_occlusion(footprints=(48,), occluders=(Occluder(fingers=0), heavy), trials=2)
    assert [(r.occluder, r.marker) for r in rows] == [(o, m) for o in (Occluder(fingers=0), heavy)
                                                      for m in ("fourier", "apriltag", "aruco")]
    clear = rows[:3]
    for r in clear:
        assert r.covered == 0.0 and r.found == 2 and r.wrong_values == 0, r
    assert clear[0].bits == 8.0 and clear[0].wrong_bits == 0 and clear[0].others == 0
    fourier, apriltag, aruco = rows[3:]
    assert fourier.covered == pytest.approx(_disc_share(0.25, 1.0), abs=2e-3)
    # The same finger covers less of the larger square, whichever way it comes.
    assert apriltag.covered == aruco.covered and _square_share(0.25, 1.0) - 2e-3 < aruco.covered < fourier.covered
    table = format_occlusion_table(rows)
    assert table.count("\n") == len(rows) + 1
    assert "| 48 | none | Fourier tag | 2 | 0.0 % | 1.00 | 1.00 | 8.00 (0) | 0 | 0 (0) |" in table
    assert "| 48 | 1 finger, w 0.25, d 1.00 | Fourier tag | 2 | 14.9 % |" in table


def test_the_configurations_grow_in_cover():
    shares = [covered_fraction("fourier", [Finger(0.0, o.width, 0.5 * (1 - o.depth), 0.5)] * o.fingers)
              for o in OCCLUDERS[:-1]]
    # A tip on the disc's edge covers none of it (only the card around it); deeper ones more.
    assert shares[0] == shares[1] == 0.0 and all(a < b for a, b in itertools.pairwise(shares[1:]))


def test_bad_arguments_are_named(capsys):
    for kw, name in [({"width": 0.0, "depth": 0.5}, "width"), ({"width": 0.1, "depth": 1.5}, "depth"),
                     ({"width": 0.1, "depth": float("nan")}, "depth"), ({"fingers": -1}, "fingers")]:
        with pytest.raises(ValueError, match=name):
            Occluder(**kw)
    for kw, name in [({"trials": 0}, "trials"), ({"seed": -1}, "seed"), ({"footprints": ()}, "footprints"),
                     ({"footprints": (300,)}, "footprints"), ({"occluders": ()}, "occluders"),
                     ({"markers": ("qr",)}, "markers")]:
        with pytest.raises(ValueError, match=name):
            measure_occlusion(**{"trials": 1, **kw})
    with pytest.raises(ValueError, match="marker"):
        covered_fraction("qr", [])
    for argv, name in [(["--trials", "0"], "trials"), (["--footprints", "500"], "footprints"),
                       (["--seed", "-2"], "seed")]:
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2 and name in capsys.readouterr().err
