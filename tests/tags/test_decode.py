"""The decoder's imaged model: its analytic Jacobian against finite differences."""
import math

import numpy as np
import pytest

from hri_sim.tags import DEFAULT_FAMILY
from hri_sim.tags.decode import Ellipse, _columns, _from_params, _model_jacobian, _params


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
