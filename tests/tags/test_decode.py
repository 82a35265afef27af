"""The decoder's imaged model: its analytic Jacobian against finite differences."""
import math

import numpy as np
import pytest

from hri_sim.tags import DEFAULT_FAMILY
from hri_sim.tags.decode import (
    Ellipse,
    _columns,
    _from_params,
    _model_jacobian,
    _params,
)


@pytest.mark.parametrize("ell, sigma", [
    (Ellipse(40.3, 31.7, 14.0, 13.2, 0.3), 0.9),                 # nearly round: one blur for all
    (Ellipse(40.3, 31.7, 14.0, 7.5, -0.8, 0.12, -0.07), 1.4),    # tilted, with perspective
    (Ellipse(40.3, 31.7, 5.0, 3.0, 1.1, -0.05, 0.1), 0.6),       # small and oblique
])
def test_jacobian_matches_finite_differences(ell, sigma):
    rng = np.random.default_rng(3)
    n = 500
    reach = 1.25 * ell.a
    xs = ell.cx + rng.uniform(-reach, reach, n)
    ys = ell.cy + rng.uniform(-reach, reach, n)
    X, _ = _columns(DEFAULT_FAMILY, xs, ys, ell, sigma)
    beta = rng.normal(size=X.shape[1])
    J = _model_jacobian(DEFAULT_FAMILY, xs, ys, ell, sigma, beta)
    p0 = _params(ell, sigma)
    for k, h in enumerate((1e-4, 1e-4, 1e-4, 1e-4, 1e-5, 1e-5, 1e-5, 1e-5)):
        up, dn = p0.copy(), p0.copy()
        up[k] += h
        dn[k] -= h
        (eu, su), (ed, sd) = _from_params(up), _from_params(dn)
        fd = (_columns(DEFAULT_FAMILY, xs, ys, eu, su)[0] @ beta - _columns(DEFAULT_FAMILY, xs, ys, ed, sd)[0] @ beta)
        fd /= 2 * h
        # Compared column by column, not pixel by pixel: the tables are interpolated linearly, so
        # the model is only piecewise smooth, and their derivatives are central differences.
        # The Jacobian also leaves out how a pixel's blur (in radius units) turns with its
        # direction and the perspective: a few per cent on round discs, up to ~20 % on oblique
        # ones. A wrong sign or a missing term is off by 100 % or more.
        scale = max(np.linalg.norm(fd), 1e-12)
        assert np.linalg.norm(J[:, k] - fd) / scale < (0.1 if ell.b > 0.9 * ell.a else 0.3), k


def test_columns_are_the_family_profile_without_blur():
    ell = Ellipse(20.0, 20.0, 12.0, 12.0, 0.0)
    xs = np.array([20.0 + 12.0 * r for r in (0.2, 0.5, 0.93, 1.2)])
    ys = np.full(4, 20.0)
    X, rho = _columns(DEFAULT_FAMILY, xs, ys, ell, 0.05)
    assert np.allclose(rho, [0.2, 0.5, 0.93, 1.2])
    # Grey indicator: on in the code region and the surround, off on the black rim.
    assert np.allclose(X[:, 3], [1, 1, 0, 1], atol=0.02)
    assert np.allclose(X[:, 0], 1.0)
    assert np.allclose(X[:, 1], (xs - 20.0) / 12.0) and np.allclose(X[:, 2], 0.0)
    assert math.isclose(X[3, 1], 1.2, rel_tol=1e-9)


def test_kernels_stay_on_their_tables_with_non_finite_geometry():
    """NaN or infinite geometry gives NaN columns, never a read outside the tables (a crash)."""
    xs = np.linspace(10.0, 30.0, 50)
    ys = np.linspace(10.0, 30.0, 50)
    for ell, sigma in [(Ellipse(math.nan, 20.0, 8.0, 8.0, 0.0), 1.0), (Ellipse(20.0, 20.0, 8.0, 8.0, 0.0), math.inf),
                       (Ellipse(20.0, 20.0, math.inf, 8.0, 0.0), math.nan)]:
        X, rho = _columns(DEFAULT_FAMILY, xs, ys, ell, sigma)
        assert X.shape == (50, 3 + 1 + DEFAULT_FAMILY.payload_bits)
        J = _model_jacobian(DEFAULT_FAMILY, xs, ys, ell, sigma, np.ones(X.shape[1]))
        assert J.shape == (50, 8)


def test_fit_tag_rejects_non_finite_input_by_name():
    from hri_sim.tags import render_tag
    from hri_sim.tags.decode import fit_tag

    img = render_tag(77, 40, margin=12).astype(np.float32) / 255.0
    ell = Ellipse(32.0, 32.0, 20.0, 20.0, 0.0)
    assert fit_tag(DEFAULT_FAMILY, img, ell).bits == format(77, "08b")
    bad = img.copy()
    bad[30, 30] = np.nan
    with pytest.raises(ValueError, match="gray must be finite"):
        fit_tag(DEFAULT_FAMILY, bad, ell)
    with pytest.raises(ValueError, match="ell must have finite fields"):
        fit_tag(DEFAULT_FAMILY, img, Ellipse(math.nan, 32.0, 20.0, 20.0, 0.0))
    with pytest.raises(ValueError, match="full_fit_band"):
        fit_tag(DEFAULT_FAMILY, np.full((32, 32), 0.5), Ellipse(16, 16, 6, 6, 0.0), full_fit_band=(1.5, 0.5))
    for radius in (-1.0, math.nan, True, "7"):
        with pytest.raises(ValueError, match="full_fit_radius"):
            fit_tag(DEFAULT_FAMILY, np.full((32, 32), 0.5), Ellipse(16, 16, 6, 6, 0.0), full_fit_radius=radius)
    for name, value in (("frame_noise", -0.01), ("frame_noise", math.inf), ("faint_noise_ratio", -1.0)):
        with pytest.raises(ValueError, match=name):
            fit_tag(DEFAULT_FAMILY, img, ell, **{name: value})


def test_compiled_least_squares_and_inverse_match_numpy():
    from hri_sim.tags import _kernels

    rng = np.random.default_rng(5)
    X = rng.normal(size=(377, 12))
    y = X @ rng.normal(size=12) + 0.1 * rng.normal(size=377)
    for p in (5, 12):
        beta, resid = np.empty(p), np.empty(377)
        rss = _kernels.least_squares(X, y, p, beta, resid)
        ref = np.linalg.lstsq(X[:, :p], y, rcond=None)[0]
        assert np.allclose(beta, ref, atol=1e-10)
        assert np.allclose(resid, y - X[:, :p] @ ref, atol=1e-10)
        assert math.isclose(rss, float(resid @ resid), rel_tol=1e-12)
    J = rng.normal(size=(377, 8)) * np.array([1e3, 1e3, 1, 1, 1e-2, 1, 1, 1])  # badly scaled columns
    A = np.concatenate([X[:, :10], J], axis=1)
    G = A.T @ A
    inv = np.empty_like(G)
    assert _kernels.spd_inverse(G, inv)
    assert np.allclose(inv @ G, np.eye(18), atol=1e-8)
    # Not positive definite (two equal columns): refused, so that the caller falls back.
    A[:, 1] = A[:, 0]
    assert not _kernels.spd_inverse(A.T @ A, inv)


@pytest.mark.parametrize("ell, sigma, m", [
    (Ellipse(40.3, 31.7, 14.0, 13.2, 0.3), 0.9, 8),                 # nearly round: one blur for all
    (Ellipse(40.3, 31.7, 14.0, 7.5, -0.8, 0.12, -0.07), 1.4, 8),    # tilted, with perspective
    (Ellipse(40.3, 31.7, 5.0, 3.0, 1.1), 0.6, 6),                   # small and oblique, affine
])
def test_reading_gram_is_that_of_the_design_the_jacobian_and_the_pixels(ell, sigma, m):
    """The compiled reading Gram matrix (one radial pass for the design and the Jacobian) is
    ``A^T A`` of the design's first p columns, the Jacobian's first m and the pixels, each as its
    own kernel makes it."""
    from hri_sim.tags.decode import _reading_gram

    rng = np.random.default_rng(7)
    n = 400
    reach = 1.25 * ell.a
    xs = ell.cx + rng.uniform(-reach, reach, n)
    ys = ell.cy + rng.uniform(-reach, reach, n)
    y = rng.uniform(size=n)
    beta = rng.normal(size=9)
    X, _ = _columns(DEFAULT_FAMILY, xs, ys, ell, sigma)
    J = _model_jacobian(DEFAULT_FAMILY, xs, ys, ell, sigma, beta)
    A = np.concatenate([X[:, :9], J[:, :m], y[:, None]], axis=1)
    ref = A.T @ A
    G = _reading_gram(DEFAULT_FAMILY, xs, ys, y, ell, sigma, beta, m)
    assert np.allclose(G, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())


def test_one_blur_columns_match_the_per_pixel_blur():
    """A nearly round disc takes the one-blur path (one table slice, one line of derivatives);
    forced onto the per-pixel path (a spread threshold of 0) it gives the same columns and
    Jacobian up to the disc's ellipticity."""
    ell = Ellipse(30.0, 30.0, 10.0, 9.8, 0.2)
    rng = np.random.default_rng(8)
    xs = 30.0 + rng.uniform(-12, 12, 300)
    ys = 30.0 + rng.uniform(-12, 12, 300)
    X1, _ = _columns(DEFAULT_FAMILY, xs, ys, ell, 0.8)
    beta = rng.normal(size=X1.shape[1])
    from hri_sim.tags import _kernels
    from hri_sim.tags.decode import (
        _TABLE_AXES,
        _derivative_tables,
        _geometry_args,
        basis_table,
    )

    axes = _TABLE_AXES[:-1]
    Xp, rho = np.empty_like(X1), np.empty(300)
    _kernels.design_matrix(basis_table(DEFAULT_FAMILY), xs, ys, *_geometry_args(ell), 0.8, *axes, 0.0, Xp, rho)
    # One blur for all differs from each pixel's own by the disc's 2 % ellipticity: a few 1e-3
    # on the rim's steep edge, far less elsewhere.
    assert np.allclose(X1, Xp, atol=6e-3)
    assert np.abs(X1 - Xp).mean() < 2e-4
    J1, Jp = np.empty((300, 8)), np.empty((300, 8))
    d_rho, d_logs = _derivative_tables(DEFAULT_FAMILY)
    _kernels.model_jacobian(d_rho, d_logs, xs, ys, *_geometry_args(ell), 0.8, beta, *_TABLE_AXES, J1)
    _kernels.model_jacobian(d_rho, d_logs, xs, ys, *_geometry_args(ell), 0.8, beta, *axes, 0.0, Jp)
    assert np.allclose(J1, Jp, atol=2e-2 * np.abs(Jp).max())


def test_reading_rss_matches_each_reading_fitted_on_its_own():
    """Every reading's least residual (plane, contrast >= 0 and geometry free, each harmonic tied
    to the contrast as 0 or 1 times it) equals a least-squares fit of that reading's own model."""
    from hri_sim.tags import _kernels

    rng = np.random.default_rng(11)
    n, p, m, nres, scale = 300, 10, 6, 4, 0.5
    X = rng.normal(size=(n, p))
    J = rng.normal(size=(n, m)) * np.array([30.0, 30.0, 1.0, 1.0, 1e-2, 3.0])  # badly scaled, as in use
    truth = 0b1011
    h = np.array([(truth >> (nres - 1 - k)) & 1 for k in range(nres)], float)
    y = (X[:, :3] @ [0.2, 0.01, -0.02] + 0.3 * (X[:, 3] + X[:, 4:4 + nres] @ h / scale)
         + J @ rng.normal(scale=1e-3, size=m) + 0.05 * rng.normal(size=n))
    A = np.concatenate([X, J, y[:, None]], axis=1)  # the Gram matrix's columns, as reading_gram's
    G = A.T @ A
    out = np.empty(1 << nres)
    assert _kernels.reading_rss(G, p, nres, m, 1.0 / scale, out)
    for c in range(1 << nres):
        hc = np.array([(c >> (nres - 1 - k)) & 1 for k in range(nres)], float)
        v = X[:, 3] + X[:, 4:4 + nres] @ hc / scale
        nuisance = np.concatenate([X[:, :3], J], axis=1)
        full = np.concatenate([nuisance, v[:, None]], axis=1)
        coef = np.linalg.lstsq(full, y, rcond=None)[0]
        if coef[-1] < 0:  # the contrast may not be negative: the best is then none at all
            coef = np.linalg.lstsq(nuisance, y, rcond=None)[0]
            ref = float(((y - nuisance @ coef) ** 2).sum())
        else:
            ref = float(((y - full @ coef) ** 2).sum())
        assert math.isclose(out[c], ref, rel_tol=1e-8), (c, out[c], ref)
    assert int(np.argmin(out)) == truth
    # A nuisance block that is not positive definite (two equal columns) is refused.
    A[:, 1] = A[:, 0]
    assert not _kernels.reading_rss(A.T @ A, p, nres, m, 1.0 / scale, out)


def test_small_discs_started_at_the_truth_vouch_no_wrong_bit():
    """At 8-9 px the rim is about half a pixel wide; a sharper blur in a slightly larger disc can
    then fake the contrast that ties the bits to 0 or 1, and a reading alone once vouched wrong
    MSBs there (bench frames, seeds 0, 2, 4, 5). Started at the true centre and radius, the
    decoder must not vouch a wrong bit on these frames."""
    from hri_sim.bench.tags import iter_bench_frames
    from hri_sim.tags import TagDetector
    from hri_sim.tags.decode import fit_tag

    o = TagDetector().options
    wrong = vouched = 0
    for seed in (0, 2, 4, 5):
        for fr in iter_bench_frames("fourier", footprints=(8, 9), trials=40, seed=seed):
            r = fr.footprint / 2
            f = fit_tag(DEFAULT_FAMILY, fr.image.astype(np.float32) / 255.0,
                        Ellipse(fr.center[0], fr.center[1], r, r, 0.0), **o.fit_options())
            if f is None:
                continue
            truth = format(fr.value, f"0{DEFAULT_FAMILY.payload_bits}b")
            wrong += sum(a != b for a, b in zip(f.bits, truth))
            vouched += len(f.bits)
    assert wrong == 0, f"{wrong} wrong of {vouched} vouched bits"


def _amplitude_excess(f):
    """Each resolved amplitude's distance beyond [0, 1] in its standard errors."""
    ok = np.isfinite(f.amplitudes)
    outside = np.maximum(np.abs(f.amplitudes[ok] - 0.5) - 0.5, 0.0)
    return outside / f.amplitude_std[ok]


def test_a_later_harmonic_beyond_its_range_shortens_the_reading():
    """On 16 px bench discs the fourth (last resolvable) amplitude is the least determined, and
    on some it lies a few standard errors beyond [0, 1]. That condemned the whole disc before;
    now the reading stops before it, and what is read is the truth's prefix."""
    from hri_sim.bench.tags import iter_bench_frames
    from hri_sim.tags import TagDetector
    from hri_sim.tags.decode import fit_tag

    o = TagDetector().options
    shortened = 0
    for fr in iter_bench_frames("fourier", footprints=(16,), trials=40, seed=0):
        r = fr.footprint / 2
        f = fit_tag(DEFAULT_FAMILY, fr.image, Ellipse(fr.center[0], fr.center[1], r, r, 0.0), **o.fit_options())
        if f is None:
            continue
        truth = format(fr.value, f"0{DEFAULT_FAMILY.payload_bits}b")
        assert truth.startswith(f.bits), (fr.value, f.bits)
        z = _amplitude_excess(f)
        beyond = np.flatnonzero(z > 2.5)
        if len(beyond) and beyond[0] >= 2 and f.bits:
            assert len(f.bits) <= beyond[0]
            shortened += 1
    assert shortened >= 2


def test_an_amplitude_far_beyond_its_range_still_condemns_a_disc():
    """Two discs of the seed-5 tag-free photos fit the model with their first harmonics near 0
    or 1 and a later one 11-16 standard errors beyond [0, 1]: not a tag, so no bit is read (and
    the detector, which would otherwise report them without bits, reports nothing there)."""
    from hri_sim.bench.tags import make_free_frames
    from hri_sim.tags import TagDetector

    reporting = TagDetector(max_excursion_z=math.inf)
    found = 0
    for fr in make_free_frames(seed=5)[46:48]:
        for d in reporting.detect(fr.image):
            found += 1
            assert d.bits == "", d
        assert TagDetector().detect(fr.image) == []
    assert found >= 2


def test_excursion_z_measures_amplitudes_beyond_the_payload_range():
    from hri_sim.tags.decode import excursion_z

    nan = math.nan
    # Inside [0, 1], or beyond it by less than half a bit: no excursion.
    assert excursion_z(np.array([0.0, 1.0, 1.4, -0.45, nan]), np.array([0.1] * 5)) == 0.0
    # -1.2 is 1.2 beyond, in standard errors of 0.1: 12; the unresolved NaN is ignored.
    assert excursion_z(np.array([-1.2, 0.9, nan]), np.array([0.1, 0.1, nan])) == pytest.approx(12.0)
    assert excursion_z(np.array([0.0, 2.0]), np.array([0.1, 0.5])) == pytest.approx(2.0)
    assert excursion_z(np.array([0.0, 2.0]), np.array([0.1, 0.5]), floor=1.5) == 0.0


def test_no_tag_free_photo_yields_a_detection_with_an_impossible_amplitude():
    """Blobs of the tag-free photos that pass every other test of the detector fit a first (or
    third or fourth) harmonic far outside [0, 1], which no payload makes, and vouch no bit: none
    is reported."""
    from hri_sim.bench.tags import make_free_frames
    from hri_sim.tags import TagDetector
    from hri_sim.tags.decode import excursion_z

    reporting, det = TagDetector(max_excursion_z=math.inf), TagDetector()
    rejected = 0
    for fr in make_free_frames(seed=1):
        loose = reporting.detect(fr.image)
        kept = det.detect(fr.image)
        assert len(kept) <= len(loose)
        for d in kept:
            assert d.bits or excursion_z(np.array(d.spectrum), np.array(d.spectrum_std)) <= det.options.max_excursion_z
        rejected += len(loose) - len(kept)
    assert rejected >= 1


def _clean_disc(value: int, footprint: float, sigma: float, center=(24.23, 23.83), size: int = 48, ss: int = 8):
    """A disc blurred by an exact Gaussian of ``sigma`` px and sampled at pixel centres, in
    [0.1, 0.9]: the decoder's model with nothing left out."""
    import cv2

    g = (np.arange(size * ss) + 0.5) / ss
    X, Y = np.meshgrid(g, g)
    hi = DEFAULT_FAMILY.profile(value, np.hypot(X - center[0], Y - center[1]) / (footprint / 2))
    b = cv2.GaussianBlur(hi, (0, 0), sigma * ss)
    # Pixel centres lie halfway between two fine samples.
    im = 0.5 * (b[ss // 2 - 1::ss, ss // 2 - 1::ss] + b[ss // 2::ss, ss // 2::ss])
    return im * 0.8 + 0.1


def test_projected_refinement_converges_along_the_radius_blur_valley():
    """Started 6 % too blurred on a clean 16 px disc, the refinement with the linear coefficients
    projected out reaches the true blur within 1 % in two iterations; at fixed coefficients the
    steps crawl along the valley where the radius trades against the blur and the amplitudes."""
    from hri_sim.tags import _kernels
    from hri_sim.tags.decode import (
        _TABLE_AXES,
        WINDOW,
        _derivative_tables,
        _window_pixels,
        basis_table,
    )

    truth = Ellipse(24.23, 23.83, 8.0, 8.0, 0.0)
    im = _clean_disc(0b10110010, 16.0, 0.85)
    xs, ys, y = _window_pixels(im, truth, WINDOW)
    d_rho, d_logs = _derivative_tables(DEFAULT_FAMILY)

    def refined(project, iterations):
        p = _params(truth, 0.9)
        _kernels.refine_geometry(basis_table(DEFAULT_FAMILY), d_rho, d_logs, xs, ys, y, p, 6, iterations,
                                 *_TABLE_AXES, math.log(0.2), math.log(6.0), 0.5, project)
        return _from_params(p)

    ell, sigma = refined(True, 2)
    assert abs(sigma / 0.85 - 1) < 0.01 and abs(ell.a - 8.0) < 0.02
    _, crawled = refined(False, 2)
    assert abs(crawled / 0.85 - 1) > 0.02


def test_a_reading_fitted_in_full_converges_and_ranks_the_truth_first():
    """The full fit of one reading (its bits tied, plane, contrast, geometry and blur free): from
    two different starts near a clean disc it reaches the same residual, never more than at its
    start, and the true reading leaves the least residual of all."""
    from hri_sim.tags.decode import (
        WINDOW,
        _design,
        _reading_refit,
        _reading_tables,
        _solve,
        _window_pixels,
    )

    value, n_read = 0b10110010, 4
    truth = Ellipse(24.23, 23.83, 8.0, 8.0, 0.0)
    im = _clean_disc(value, 16.0, 0.85)
    xs, ys, y = _window_pixels(im, truth, WINDOW)
    code = value >> (8 - n_read)
    starts = [(Ellipse(24.5, 23.6, 8.3, 8.1, 0.2), 0.95), (Ellipse(24.0, 24.0, 7.7, 7.8, -0.4), 0.75)]
    got = [_reading_refit(DEFAULT_FAMILY, xs, ys, y, code, n_read, e, s, False) for e, s in starts]
    assert math.isclose(got[0], got[1], rel_tol=1e-3, abs_tol=1e-9)
    for (e, s), v in zip(starts, got):
        X, _ = _design(_reading_tables(DEFAULT_FAMILY, code, n_read)[0], xs, ys, e, s)
        resid = _solve(X, y)[1]
        assert v <= float(resid @ resid) + 1e-12
    others = [_reading_refit(DEFAULT_FAMILY, xs, ys, y, c, n_read, truth, 0.85, False)
              for c in range(1 << n_read) if c != code]
    assert min(others) > 10 * max(got[0], 1e-8)


def test_the_model_table_and_a_reading_do_not_depend_on_the_blas_thread_count():
    """The decoder's blurred model table is made once per process. Made by a threaded BLAS
    product, it differed in its last bits between one and two threads, and with it every
    detection's geometry (and, through them, episodes and training runs with the same seed)."""
    import os
    import subprocess
    import sys

    probe = ("import hashlib, numpy as np\n"
             "from hri_sim.tags import DEFAULT_FAMILY, TagDetector, render_tag\n"
             "from hri_sim.tags.decode import basis_table\n"
             "(d,) = TagDetector().detect(render_tag(210, 40, margin=20))\n"
             "print(hashlib.sha256(basis_table(DEFAULT_FAMILY).tobytes()).hexdigest(), repr(d.angle), repr(d.center))\n")
    out = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
        r = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stderr
        out.append(r.stdout)
    assert out[0] == out[1], out
