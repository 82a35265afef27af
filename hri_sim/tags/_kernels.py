"""Compiled inner loops of the decoder: the imaged model's design matrix and its Jacobian.

A fit evaluates the blurred model at a few hundred pixels some thirty times (the coarse search,
every Levenberg–Marquardt trial, the blur checks); written as whole-array NumPy expressions each
evaluation is some forty small array operations whose dispatch costs more than the arithmetic.
Here each is one pass over the pixels, compiled by Numba (cached on disk after the first run).
The functions mirror the maths documented in :mod:`hri_sim.tags.decode`, which owns the tables
and calls them; they take plain arrays and floats so that Numba compiles each once.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["blur_table", "design_matrix", "model_jacobian", "least_squares", "linear_fits", "reading_gram", "reading_rss", "spd_inverse", "refine_geometry",
           "ellipse_of", "window_pixels", "quick_fit", "ring_scores", "unclipped_blocks", "label_scratch", "label_components", "component_boxes", "lenient_boxes",
           "component_holes", "ring_spread", "outline_ellipses", "cut_rims"]

_TINY = 1e-9
# A component box's rough ellipse lies this far (px) inside the box's half-widths: the box runs
# through the outermost dark pixels, which the blurred rim darkens a little beyond its edge.
_BOX_SHRINK = 0.6
# Sums of products may be reassociated (and so vectorised); nothing else is relaxed, so NaN and
# infinity keep their meaning everywhere.
_REASSOC = {"reassoc", "contract"}


@njit(cache=True, fastmath=_REASSOC, nogil=True)
def _dot(u, v, n):
    """``sum(u[:n] * v[:n])`` (contiguous rows), vectorised."""
    acc = 0.0
    for i in range(n):
        acc += u[i] * v[i]
    return acc


@njit(cache=True, fastmath=False, nogil=True)
def _pixel_geometry(x, y, cx, cy, a, b, c, s, k1, k2, projective):
    """``(rho, u, v, dx, dy, u0, v0, w)`` of one pixel centre (see ``decode.Ellipse``)."""
    u, v, dx, dy, u0, v0, w = _plane_point(x, y, cx, cy, a, b, c, s, k1, k2, projective)
    return math.hypot(u, v), u, v, dx, dy, u0, v0, w


@njit(cache=True, fastmath=False, nogil=True)
def _plane_point(x, y, cx, cy, a, b, c, s, k1, k2, projective):
    """``(u, v, dx, dy, u0, v0, w)`` of one pixel centre: :func:`_pixel_geometry` but the radius."""
    dx = x - cx
    dy = y - cy
    u0 = (dx * c + dy * s) / a
    v0 = (-dx * s + dy * c) / b
    if projective:
        w = 1.0 + k1 * u0 + k2 * v0
        if w < 0.2:
            w = 0.2
        u = u0 / w
        v = v0 / w
    else:
        w = 1.0
        u = u0
        v = v0
    return u, v, dx, dy, u0, v0, w


@njit(cache=True, fastmath=False, nogil=True)
def _blur_index(sigma, r_dir, s_lo, s_hi, log_s0, s_scale):
    # Written so that NaN (and a radial scale of 0, or NaN, which no pixel set leaves) lands on
    # the grid too: a table index must never leave it.
    t = sigma / r_dir if r_dir > 0.0 else s_hi
    if not t > s_lo:
        t = s_lo
    if not t < s_hi:
        t = s_hi
    return (math.log(t) - log_s0) * s_scale


@njit(cache=True, fastmath=False, nogil=True)
def _frame(angle, a, k1, k2, n_r, rho_max):
    """What every pixel of a window shares: ``(cos, sin)`` of the angle, whether the perspective
    terms are on, the plane terms' scale ``max(a, 1)``, and the radius table's step and cap."""
    return (math.cos(angle), math.sin(angle), k1 != 0.0 or k2 != 0.0, a if a > 1.0 else 1.0,
            (n_r - 1) / rho_max, rho_max * 0.9999)


@njit(cache=True, fastmath=False, nogil=True)
def _radius_cell(r, r_step, rho_cap):
    """Cell and fraction of normalised radius ``r`` in a radius table; NaN lands in the last
    cell, never outside."""
    fr = (r if r < rho_cap else rho_cap) * r_step
    j = int(fr)
    return j, fr - j


@njit(cache=True, fastmath=False, nogil=True)
def _one_blur(sigma, tally, n, n_s, s_lo, s_hi, log_s0, s_scale, one_blur_spread):
    """Whether one blur serves the whole window (``tally`` from :func:`_widen`), and its cell and
    fraction in the blur table.

    The blur index falls as the radial scale r_dir grows, so its spread over the window comes from
    the extremes of r_dir alone; the one blur is taken at the window's mean radial scale."""
    _, rd_lo, rd_hi, rd_sum = tally
    spread = (_blur_index(sigma, rd_lo, s_lo, s_hi, log_s0, s_scale)
              - _blur_index(sigma, rd_hi, s_lo, s_hi, log_s0, s_scale))
    if not (n > 0 and spread < one_blur_spread):
        return False, 0, 0.0
    f = _blur_index(sigma, rd_sum / n, s_lo, s_hi, log_s0, s_scale)
    i = min(int(f), n_s - 2)
    return True, i, f - i


@njit(cache=True, fastmath=False, nogil=True)
def _pixel_radial(r, u, v, a, b, w):
    """What the design matrix and its Jacobian both need of a pixel centre besides its
    :func:`_pixel_geometry` ``(r, u, v, ..., w)`` and its radius cell: ``(cu, sv, r_dir)``, with
    ``(cu, sv)`` its direction in the disc's frame (the major axis at the centre itself) and
    ``r_dir = sqrt((a cu)² + (b sv)²) / w`` its radial pixel scale along that direction."""
    if r <= _TINY:
        cu, sv = 1.0, 0.0
    else:
        cu, sv = u / r, v / r
    r_dir = math.sqrt((a * cu) ** 2 + (b * sv) ** 2)
    return cu, sv, (r_dir if w == 1.0 else r_dir / w)  # dividing by 1 changes no bit


@njit(cache=True, fastmath=False, nogil=True)
def _widen(tally, r_dir, j):
    """``(last radius cell, least, largest and summed r_dir)`` of a window, one pixel more."""
    j_hi, rd_lo, rd_hi, rd_sum = tally
    return max(j_hi, j + 1), min(rd_lo, r_dir), max(rd_hi, r_dir), rd_sum + r_dir


#: The tally of :func:`_widen` before the first pixel.
_NO_PIXELS = (0, 1e300, 0.0, 0.0)  # j_hi, rd_lo, rd_hi, rd_sum


@njit(cache=True, fastmath=False, nogil=True)
def _radial_pass(xs, ys, cx, cy, a, b, angle, k1, k2, n_r, rho_max, geo, r_dirs, jr, wr, rho):
    """What the design matrix and its Jacobian both need of every pixel of a window (see
    :func:`_pixel_radial`): ``geo`` (7, n) rows ``(cu, sv, dx, dy, u0, v0, w)``, the radial scale
    ``r_dirs``, the radius cell ``jr`` and fraction ``wr`` (:func:`_radius_cell`), and ``rho``;
    returns the window's tally (:func:`_widen`).

    Four loops over the pixels where one would do, each the same arithmetic in the same order: with
    the radius (``hypot``, a library call) in a loop of its own, and the radius cells (an integer
    conversion) with the tally, the pass took 19 ns a pixel instead of 27."""
    c, s, projective, _, r_step, rho_cap = _frame(angle, a, k1, k2, n_r, rho_max)
    n = xs.shape[0]
    for p in range(n):
        u, v, dx, dy, u0, v0, w = _plane_point(xs[p], ys[p], cx, cy, a, b, c, s, k1, k2, projective)
        geo[0, p] = u  # the plane point, until its direction replaces it
        geo[1, p] = v
        geo[2, p] = dx
        geo[3, p] = dy
        geo[4, p] = u0
        geo[5, p] = v0
        geo[6, p] = w
    for p in range(n):
        rho[p] = math.hypot(geo[0, p], geo[1, p])
    for p in range(n):
        cu, sv, r_dir = _pixel_radial(rho[p], geo[0, p], geo[1, p], a, b, geo[6, p])
        geo[0, p] = cu
        geo[1, p] = sv
        r_dirs[p] = r_dir
    tally = _NO_PIXELS
    for p in range(n):
        j, q = _radius_cell(rho[p], r_step, rho_cap)
        jr[p] = j
        wr[p] = q
        tally = _widen(tally, r_dirs[p], j)
    return tally


@njit(cache=True, fastmath=False, nogil=True)
def _new_pass(n):
    """``(geo, r_dirs, jr, wr, bi, bt)`` arrays for a :func:`_radial_pass` over ``n`` pixels (``rho``
    is the caller's: only the design matrix reports it), and for the pixels' blur cells
    (:func:`_blur_cells`)."""
    return np.empty((7, n)), np.empty(n), np.empty(n, np.int64), np.empty(n), np.empty(n, np.int64), np.empty(n)


@njit(cache=True, fastmath=False, nogil=True)
def _blur_cells(sigma, r_dirs, n_s, s_lo, s_hi, log_s0, s_scale, bi, bt):
    """Each pixel's cell ``bi`` and fraction ``bt`` in a blur table of ``n_s`` rows, from its radial
    scale (a window one blur does not serve). The design matrix finds them and the Jacobian at
    the same geometry and blur reads them: a logarithm per pixel, made once."""
    for p in range(r_dirs.shape[0]):
        f = _blur_index(sigma, r_dirs[p], s_lo, s_hi, log_s0, s_scale)
        i = min(int(f), n_s - 2)
        bi[p] = i
        bt[p] = f - i


@njit(cache=True, fastmath=False, nogil=True)
def design_matrix(table, xs, ys, cx, cy, a, b, angle, k1, k2, sigma, rho_max, s_lo, s_hi, log_s0, s_scale,
                  one_blur_spread, X, rho):
    """Fill ``X`` (n, 3 + C) with ``[1, dx/scale, dy/scale, table columns]`` and ``rho`` (n,).

    ``table`` is (S, R, C): blurred columns per normalised blur (log-spaced) and radius. Each
    pixel's column values are interpolated bilinearly in (log blur, radius); when the blur index
    spreads less than ``one_blur_spread`` grid steps over the window, one blur (at the window's
    mean radial scale) serves every pixel, as for a nearly round disc.
    """
    geo, r_dirs, jr, wr, bi, bt = _new_pass(xs.shape[0])
    tally = _radial_pass(xs, ys, cx, cy, a, b, angle, k1, k2, table.shape[1], rho_max, geo, r_dirs, jr, wr, rho)
    _fill_design(table, a, sigma, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi, log_s0, s_scale, one_blur_spread,
                 X)


@njit(cache=True, fastmath=False, nogil=True)
def _fill_design(table, a, sigma, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi, log_s0, s_scale, one_blur_spread,
                 X):
    """:func:`design_matrix` from a window's :func:`_radial_pass`, into the first ``X.shape[1]``
    columns (a fit of fewer columns than the table's needs no more); where one blur does not serve
    the window, the pixels' blur cells are left in ``bi``, ``bt`` (:func:`_blur_cells`)."""
    n = r_dirs.shape[0]
    n_s = table.shape[0]
    n_c = X.shape[1] - 3
    scale = a if a > 1.0 else 1.0
    for p in range(n):
        X[p, 0] = 1.0
        X[p, 1] = geo[2, p] / scale
        X[p, 2] = geo[3, p] / scale
    j_hi = tally[0]
    one_blur, i, t = _one_blur(sigma, tally, n, n_s, s_lo, s_hi, log_s0, s_scale, one_blur_spread)
    if one_blur:
        # The table is first interpolated to the one blur along the rows the pixels use, then
        # each pixel along the radius.
        line = np.empty((j_hi + 1, n_c))
        for j in range(j_hi + 1):
            for k in range(n_c):
                line[j, k] = table[i, j, k] + (table[i + 1, j, k] - table[i, j, k]) * t
        for p in range(n):
            j = jr[p]
            q = wr[p]
            for k in range(n_c):
                lo = line[j, k]
                X[p, 3 + k] = lo + (line[j + 1, k] - lo) * q
    else:
        _blur_cells(sigma, r_dirs, n_s, s_lo, s_hi, log_s0, s_scale, bi, bt)
        for p in range(n):
            i = bi[p]
            t = bt[p]
            j = jr[p]
            q = wr[p]
            for k in range(n_c):
                t00 = table[i, j, k]
                t01 = table[i, j + 1, k]
                t10 = table[i + 1, j, k]
                t11 = table[i + 1, j + 1, k]
                X[p, 3 + k] = (t00 + (t01 - t00) * q) * (1.0 - t) + (t10 + (t11 - t10) * q) * t


@njit(cache=True, fastmath=False, nogil=True)
def model_jacobian(d_rho, d_logs, xs, ys, cx, cy, a, b, angle, k1, k2, sigma, beta, rho_max, s_lo, s_hi,
                   log_s0, s_scale, one_blur_spread, J):
    """Fill ``J`` (n, 8) with d(model)/d(cx, cy, a, b, angle, log sigma, k1, k2) at fixed ``beta``.

    ``beta`` is ``[offset, x slope, y slope, grey, harmonics...]`` (the first columns of the
    design matrix); ``d_rho`` and ``d_logs`` are the tables' derivatives in normalised radius and
    in log blur.
    """
    geo, r_dirs, jr, wr, bi, bt = _new_pass(xs.shape[0])
    tally = _radial_pass(xs, ys, cx, cy, a, b, angle, k1, k2, d_rho.shape[1], rho_max, geo, r_dirs, jr, wr,
                         np.empty(xs.shape[0]))
    if not _one_blur(sigma, tally, xs.shape[0], d_rho.shape[0], s_lo, s_hi, log_s0, s_scale, one_blur_spread)[0]:
        _blur_cells(sigma, r_dirs, d_rho.shape[0], s_lo, s_hi, log_s0, s_scale, bi, bt)
    _fill_jacobian(d_rho, d_logs, a, b, angle, k1, k2, sigma, beta, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi,
                   log_s0, s_scale, one_blur_spread, J)


@njit(cache=True, fastmath=False, nogil=True)
def _fill_jacobian(d_rho, d_logs, a, b, angle, k1, k2, sigma, beta, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi,
                   log_s0, s_scale, one_blur_spread, J):
    """:func:`model_jacobian` from a window's :func:`_radial_pass`, into the first ``J.shape[1]``
    columns (6 leaves the perspective terms out, which an affine refinement does not step). Where
    one blur does not serve the window, ``bi``, ``bt`` hold the pixels' blur cells
    (:func:`_blur_cells`, as the design matrix at this geometry and blur leaves them)."""
    n = r_dirs.shape[0]
    n_par = J.shape[1]
    n_s, n_r, _ = d_rho.shape
    c = math.cos(angle)
    s = math.sin(angle)
    scale = a if a > 1.0 else 1.0
    n_coef = beta.shape[0] - 3
    # The plane terms are offsets over max(a, 1), so they move with a too.
    plane_a = 1.0 / (a * a) if a > 1.0 else 0.0
    # Read before the loop over the pixels: the compiler cannot tell that J's stores leave beta be.
    beta_x = beta[1]
    beta_y = beta[2]
    slope_x = beta_x / scale
    slope_y = beta_y / scale
    j_hi = tally[0]
    one_blur, i, t = _one_blur(sigma, tally, n, n_s, s_lo, s_hi, log_s0, s_scale, one_blur_spread)
    # With one blur for the whole window, the tables' derivatives weighted by beta are one line in
    # radius: made once, each pixel interpolates it instead of every column (far fewer products).
    line_rho = np.empty(n_r)
    line_logs = np.empty(n_r)
    if one_blur:
        for j in range(j_hi + 1):
            acc_rho = 0.0
            acc_logs = 0.0
            for k in range(n_coef):
                bk = beta[3 + k]
                acc_rho += (d_rho[i, j, k] * (1.0 - t) + d_rho[i + 1, j, k] * t) * bk
                acc_logs += (d_logs[i, j, k] * (1.0 - t) + d_logs[i + 1, j, k] * t) * bk
            line_rho[j] = acc_rho
            line_logs[j] = acc_logs
    # Otherwise each pixel has a blur cell of its own; where those cells span few table rows,
    # the tables weighted by beta are made once for those rows (a plane in blur and radius),
    # and each pixel interpolates the plane instead of every column.
    i_lo = n_s
    i_hi = -1
    if not one_blur:
        for p in range(n):
            i_lo = min(i_lo, bi[p])
            i_hi = max(i_hi, bi[p])
    n_rows = i_hi - i_lo + 2
    planar = not one_blur and n > 0 and n_rows * (j_hi + 1) <= 4 * n
    plane_rho = np.empty((n_rows if planar else 0, j_hi + 1))
    plane_logs = np.empty((n_rows if planar else 0, j_hi + 1))
    if planar:
        for r in range(n_rows):
            for j in range(j_hi + 1):
                acc_rho = 0.0
                acc_logs = 0.0
                for k in range(n_coef):
                    bk = beta[3 + k]
                    acc_rho += d_rho[i_lo + r, j, k] * bk
                    acc_logs += d_logs[i_lo + r, j, k] * bk
                plane_rho[r, j] = acc_rho
                plane_logs[r, j] = acc_logs
    for p in range(n):
        cu, sv, dx, dy, u0, v0, w = geo[0, p], geo[1, p], geo[2, p], geo[3, p], geo[4, p], geo[5, p], geo[6, p]
        j = jr[p]
        q = wr[p]
        if one_blur:
            g_rho = line_rho[j] * (1.0 - q) + line_rho[j + 1] * q
            g_logs = line_logs[j] * (1.0 - q) + line_logs[j + 1] * q
        elif planar:
            r = bi[p] - i_lo
            t = bt[p]
            w00 = (1.0 - t) * (1.0 - q)
            w01 = (1.0 - t) * q
            w10 = t * (1.0 - q)
            w11 = t * q
            g_rho = (plane_rho[r, j] * w00 + plane_rho[r, j + 1] * w01 + plane_rho[r + 1, j] * w10
                     + plane_rho[r + 1, j + 1] * w11)
            g_logs = (plane_logs[r, j] * w00 + plane_logs[r, j + 1] * w01 + plane_logs[r + 1, j] * w10
                      + plane_logs[r + 1, j + 1] * w11)
        else:
            i = bi[p]
            t = bt[p]
            # Bilinear interpolation of (d_rho, d_logs)[:, :, :n_coef] @ beta[3:] at (i + t, j + q).
            g_rho = 0.0
            g_logs = 0.0
            w00 = (1.0 - t) * (1.0 - q)
            w01 = (1.0 - t) * q
            w10 = t * (1.0 - q)
            w11 = t * q
            for k in range(n_coef):
                bk = beta[3 + k]
                g_rho += (d_rho[i, j, k] * w00 + d_rho[i, j + 1, k] * w01 + d_rho[i + 1, j, k] * w10
                          + d_rho[i + 1, j + 1, k] * w11) * bk
                g_logs += (d_logs[i, j, k] * w00 + d_logs[i, j + 1, k] * w01 + d_logs[i + 1, j, k] * w10
                           + d_logs[i + 1, j + 1, k] * w11) * bk
        w2 = w * w
        # d(u0, v0) / d(cx, cy, a, b, angle), then through the projective division.
        du0_0, du0_1, du0_2, du0_3, du0_4 = -c / a, -s / a, -u0 / a, 0.0, v0 * b / a
        dv0_0, dv0_1, dv0_2, dv0_3, dv0_4 = s / b, -c / b, 0.0, -v0 / b, -u0 * a / b
        if w == 1.0:  # an affine window: dividing by w changes no bit, so the divisions are left out
            uu = 1.0 - u0 * k1
            uv = -u0 * k2
            vu = -v0 * k1
            vv = 1.0 - v0 * k2
        else:
            uu = 1.0 / w - u0 * k1 / w2
            uv = -u0 * k2 / w2
            vu = -v0 * k1 / w2
            vv = 1.0 / w - v0 * k2 / w2
        ru = cu * uu + sv * vu
        rv = cu * uv + sv * vv
        J[p, 0] = g_rho * (ru * du0_0 + rv * dv0_0) - slope_x
        J[p, 1] = g_rho * (ru * du0_1 + rv * dv0_1) - slope_y
        r_dir2 = (a * cu) ** 2 + (b * sv) ** 2
        # The blur in radius units, sigma / r_dir, also moves with the axes.
        J[p, 2] = g_rho * (ru * du0_2 + rv * dv0_2) - g_logs * (a * cu * cu) / r_dir2 - plane_a * (
            beta_x * dx + beta_y * dy)
        J[p, 3] = g_rho * (ru * du0_3 + rv * dv0_3) - g_logs * (b * sv * sv) / r_dir2
        J[p, 4] = g_rho * (ru * du0_4 + rv * dv0_4)
        J[p, 5] = g_logs
        if n_par > 6:
            radial = cu * u0 + sv * v0
            J[p, 6] = -g_rho * radial * u0 / w2
            J[p, 7] = -g_rho * radial * v0 / w2


@njit(cache=True, fastmath=False, nogil=True)
def _sample_rings(im, cx, cy, a, b, ang, rhos, cos_t, sin_t, out):
    """Bilinear samples of ``im`` on rings of one ellipse: ``out[r, k]`` at normalised radius
    ``rhos[r]`` and the angle whose cosine and sine are ``cos_t[k]``, ``sin_t[k]``. Pixel centres
    are at half-integers; samples are clamped to the image."""
    h, w = im.shape
    co = math.cos(ang)
    si = math.sin(ang)
    for r in range(rhos.shape[0]):
        rho = rhos[r]
        for k in range(cos_t.shape[0]):
            u = rho * a * cos_t[k]
            v = rho * b * sin_t[k]
            x = cx + u * co - v * si - 0.5
            y = cy + u * si + v * co - 0.5
            # Clamped so that NaN lands inside the image too.
            x = x if x > 0.0 else 0.0
            x = x if x < w - 1.001 else w - 1.001
            y = y if y > 0.0 else 0.0
            y = y if y < h - 1.001 else h - 1.001
            x0 = int(x)
            y0 = int(y)
            fx = x - x0
            fy = y - y0
            p00 = float(im[y0, x0])
            p01 = float(im[y0, x0 + 1])
            p10 = float(im[y0 + 1, x0])
            p11 = float(im[y0 + 1, x0 + 1])
            out[r, k] = (p00 * (1 - fx) + p01 * fx) * (1 - fy) + (p10 * (1 - fx) + p11 * fx) * fy


@njit(cache=True, fastmath=False, nogil=True)
def _cholesky(A, rel_tol):
    """Cholesky factor of the symmetric ``A`` in place, in its lower triangle (only that triangle is
    read). False when a pivot is not above ``rel_tol`` times its diagonal entry (not numerically
    positive definite)."""
    m = A.shape[0]
    for j in range(m):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        if not d > rel_tol * abs(A[j, j]):
            return False
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, m):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    return True


@njit(cache=True, fastmath=False, nogil=True)
def _cholesky_solve(A, b, x, rel_tol):
    """Solve ``A x = b`` for symmetric positive definite ``A`` (overwritten by its Cholesky
    factor). False, with ``x`` undefined, when a pivot is not above ``rel_tol`` times its diagonal
    entry (not numerically positive definite) or the solution is not finite."""
    if not _cholesky(A, rel_tol):
        return False
    _cholesky_substitute(A, b, x)
    for j in range(b.shape[0]):
        if not math.isfinite(x[j]):
            return False
    return True


@njit(cache=True, fastmath=False, nogil=True)
def _unit_diagonal_cholesky(A, d):
    """Scale the symmetric ``A`` in place to a unit diagonal, ``d[i] = 1 / sqrt(A[i, i])``, then
    factorise it (:func:`_cholesky`, at a relative pivot tolerance of 1e-13). False when a diagonal
    entry is not positive or the scaled matrix is not numerically positive definite."""
    m = A.shape[0]
    for j in range(m):
        if not A[j, j] > 0.0:
            return False
        d[j] = 1.0 / math.sqrt(A[j, j])
    for i in range(m):
        for j in range(m):
            A[i, j] = A[i, j] * d[i] * d[j]
    return _cholesky(A, 1e-13)


@njit(cache=True, fastmath=False, nogil=True)
def _cholesky_substitute(L, b, x):
    """Solve ``L L^T x = b`` for the Cholesky factor ``L`` (lower triangle of ``L``)."""
    m = b.shape[0]
    z = np.empty(m)
    for j in range(m):
        s = b[j]
        for k in range(j):
            s -= L[j, k] * z[k]
        z[j] = s / L[j, j]
    for j in range(m - 1, -1, -1):
        s = z[j]
        for k in range(j + 1, m):
            s -= L[k, j] * x[k]
        x[j] = s / L[j, j]


@njit(cache=True, fastmath=False, nogil=True)
def _gram(At, k, n, G):
    """``G = A^T A`` (symmetric, k by k) for the first ``k`` rows of ``At``: ``A`` transposed, so
    that every entry is one contiguous, vectorised dot product over ``n``."""
    for j in range(k):
        for i in range(j + 1):
            v = _dot(At[j], At[i], n)
            G[j, i] = v
            G[i, j] = v


@njit(cache=True, fastmath=False, nogil=True)
def least_squares(X, y, p, beta, resid):
    """Solve ``min |y - X[:, :p] beta|`` by the normal equations and a Cholesky factorisation.

    Fills ``beta`` (p,) and ``resid`` (n,); returns the residual sum of squares, or -1.0 when the
    normal matrix is not numerically positive definite (the caller then uses a pseudo-inverse).
    """
    n = X.shape[0]
    # The columns are copied out once so that every entry of the normal matrix is one contiguous
    # (vectorised) dot product.
    Xt = np.empty((p, n))
    for i in range(n):
        for j in range(p):
            Xt[j, i] = X[i, j]
    return _least_squares_t(Xt, y, p, beta, resid)


@njit(cache=True, fastmath=False, nogil=True)
def _least_squares_t(Xt, y, p, beta, resid):
    """:func:`least_squares` on the design's first ``p`` columns as the rows of ``Xt`` (the
    design transposed, as the refinement fills it)."""
    n = Xt.shape[1]
    G = np.empty((p, p))
    c = np.empty(p)
    _gram(Xt, p, n, G)
    for j in range(p):
        c[j] = _dot(Xt[j], y, n)
    if not _cholesky_solve(G, c, beta, 1e-13):
        return -1.0
    for i in range(n):
        resid[i] = y[i]
    for j in range(p):
        bj = beta[j]
        row = Xt[j]
        for i in range(n):
            resid[i] -= row[i] * bj
    return _dot(resid, resid, n)


@njit(cache=True, fastmath=False, nogil=True)
def linear_fits(table, xs, ys, y, cx, cy, a, b, angle, k1, k2, sigmas, ps, rho_max, s_lo, s_hi, log_s0, s_scale,
                one_blur_spread, Xt, rho, betas, resids, rss):
    """For each blur ``sigmas[i]`` at one geometry: the first ``ps[i]`` columns of the design matrix
    (:func:`design_matrix`, transposed into ``Xt[i, :ps[i]]``) and the least squares of ``y`` on
    them (:func:`least_squares`: ``betas[i, :ps[i]]``, ``resids[i]``, and ``rss[i]``, -1.0 where
    the normal matrix is not numerically positive definite). The geometry's radial pass (and
    ``rho``) serves every blur."""
    geo, r_dirs, jr, wr, bi, bt = _new_pass(xs.shape[0])
    tally = _radial_pass(xs, ys, cx, cy, a, b, angle, k1, k2, table.shape[1], rho_max, geo, r_dirs, jr, wr, rho)
    for i in range(sigmas.shape[0]):
        _fill_design(table, a, sigmas[i], geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi, log_s0, s_scale,
                     one_blur_spread, Xt[i, :ps[i]].T)
        rss[i] = _least_squares_t(Xt[i], y, ps[i], betas[i], resids[i])


@njit(cache=True, fastmath=False, nogil=True)
def reading_gram(table, d_rho, d_logs, xs, ys, y, cx, cy, a, b, angle, k1, k2, sigma, beta, m, rho_max, s_lo, s_hi,
                 log_s0, s_scale, one_blur_spread, G):
    """Fill ``G`` (p + m + 1 square, ``p = len(beta)``) with ``A^T A`` for ``A = [X[:, :p],
    J[:, :m], y]``: the design matrix's first ``p`` columns (:func:`design_matrix`), the model's
    Jacobian in its first ``m`` parameters at ``beta`` (:func:`model_jacobian`) and the pixels.
    One radial pass serves the design and the Jacobian, and ``A`` is filled transposed, so that
    every entry of ``G`` is one contiguous dot product."""
    n = xs.shape[0]
    p = beta.shape[0]
    At = np.empty((p + m + 1, n))
    geo, r_dirs, jr, wr, bi, bt = _new_pass(n)
    tally = _radial_pass(xs, ys, cx, cy, a, b, angle, k1, k2, table.shape[1], rho_max, geo, r_dirs, jr, wr,
                         np.empty(n))
    _fill_design(table, a, sigma, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi, log_s0, s_scale, one_blur_spread,
                 At[:p].T)
    _fill_jacobian(d_rho, d_logs, a, b, angle, k1, k2, sigma, beta, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi,
                   log_s0, s_scale, one_blur_spread, At[p:p + m].T)
    for i in range(n):
        At[p + m, i] = y[i]
    _gram(At, p + m + 1, n, G)


@njit(cache=True, fastmath=False, nogil=True)
def reading_rss(G, p, nres, m, inv_scale, out):
    """Least residual sum of squares of every reading of the first ``nres`` harmonics.

    ``G`` is the Gram matrix of ``[X[:, :p], J[:, :m], y]`` (see :func:`reading_gram`): the design
    columns ``[1, x, y, grey, harmonics...]``, the model's Jacobian in its geometry, and the
    pixels. A reading ties each harmonic's coefficient to the contrast: the model is
    ``plane + C (grey + sum_k h_k harmonic_k * inv_scale) + J dgeom`` with ``C >= 0`` and the
    geometry linearised (further harmonics left out). Reading ``c`` has bit ``k`` (MSB first) at
    ``(c >> (nres - 1 - k)) & 1``; ``out[c]`` (``2**nres`` entries) is its least residual.

    The plane and the geometry are projected out once (a Schur complement of ``G``), so each
    reading costs one quadratic form in ``1 + nres`` unknowns. False when that block is not
    numerically positive definite.
    """
    nn = 3 + m
    nw = 1 + nres
    iy = p + m
    idx = np.empty(nn, np.int64)
    for i in range(3):
        idx[i] = i
    for i in range(m):
        idx[3 + i] = p + i
    # The nuisance block, factorised at a unit diagonal (columns in pixels, radians, intensity).
    L = np.empty((nn, nn))
    for i in range(nn):
        for j in range(nn):
            L[i, j] = G[idx[i], idx[j]]
    d = np.empty(nn)
    if not _unit_diagonal_cholesky(L, d):
        return False
    # Columns whose projection is needed: grey, the harmonics, then the pixels.
    cols = np.empty(nw + 1, np.int64)
    for v in range(nw):
        cols[v] = 3 + v
    cols[nw] = iy
    B = np.empty((nw + 1, nn))
    Z = np.empty((nw + 1, nn))
    for v in range(nw + 1):
        for i in range(nn):
            B[v, i] = G[idx[i], cols[v]] * d[i]
        _cholesky_substitute(L, B[v], Z[v])
    M = np.empty((nw + 1, nw + 1))
    for u in range(nw + 1):
        for v in range(nw + 1):
            M[u, v] = G[cols[u], cols[v]] - _dot(B[u], Z[v], nn)
    r = M[nw, nw]
    if not math.isfinite(r):
        return False
    t = np.empty(nw)
    t[0] = 1.0
    for c in range(1 << nres):
        for k in range(nres):
            t[1 + k] = inv_scale if (c >> (nres - 1 - k)) & 1 else 0.0
        num = 0.0
        den = 0.0
        for u in range(nw):
            if t[u] != 0.0:
                num += t[u] * M[u, nw]
                for v in range(nw):
                    den += t[u] * M[u, v] * t[v]
        # The contrast is not negative: where the best one would be, the reading explains nothing.
        out[c] = r - num * num / den if (num > 0.0 and den > 0.0) else r
    return True


@njit(cache=True, fastmath=False, nogil=True)
def spd_inverse(G, out):
    """Inverse of the symmetric positive definite ``G`` into ``out``, by Cholesky on ``G`` scaled
    to a unit diagonal (its columns are in pixels, radians and intensities); False, with ``out``
    undefined, when ``G`` is not numerically positive definite."""
    m = G.shape[0]
    d = np.empty(m)
    A = G.copy()
    if not _unit_diagonal_cholesky(A, d):
        return False
    # L^-1 (lower triangular), then inv(A) = L^-T L^-1, then undo the scaling.
    Li = np.zeros((m, m))
    for j in range(m):
        Li[j, j] = 1.0 / A[j, j]
        for i in range(j + 1, m):
            t = 0.0
            for k in range(j, i):
                t -= A[i, k] * Li[k, j]
            Li[i, j] = t / A[i, i]
    for i in range(m):
        for j in range(i + 1):
            t = 0.0
            for k in range(i, m):
                t += Li[k, i] * Li[k, j]
            v = t * d[i] * d[j]
            out[i, j] = v
            out[j, i] = v
    for i in range(m):
        for j in range(m):
            if not math.isfinite(out[i, j]):
                return False
    return True


@njit(cache=True, fastmath=False, nogil=True)
def ellipse_of(p):
    """``(cx, cy, a, b, angle, k1, k2, sigma)`` of a parameter vector
    ``(cx, cy, a, b, angle, log sigma, k1, k2)``: axes ordered ``a >= b``, angle in [-pi/2, pi/2)."""
    a = abs(p[2])
    b = abs(p[3])
    ang = p[4]
    k1 = p[6]
    k2 = p[7]
    if b > a:  # swapping the axes turns the canonical frame by 90 degrees
        a, b, ang, k1, k2 = b, a, ang + math.pi / 2, k2, -k1
    turns = math.floor((ang + math.pi / 2) / math.pi)
    if turns % 2 != 0:  # a half turn flips both canonical axes
        k1, k2 = -k1, -k2
    ang -= turns * math.pi
    return p[0], p[1], a, b, ang, k1, k2, math.exp(p[5])


@njit(cache=True, fastmath=False, nogil=True)
def _damped_step(H, g, lam, step):
    """Solve ``(H + lam diag(diag(H) + 1e-12)) step = g`` by Cholesky; False if not positive definite."""
    m = g.shape[0]
    L = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            L[i, j] = H[i, j]
        L[i, i] += lam * (H[i, i] + 1e-12)
    return _cholesky_solve(L, g, step, 0.0)


@njit(cache=True, fastmath=False, nogil=True)
def _project_out(Xt, p, Jt, m, n, G, c, w):
    """Replace each of the first ``m`` rows of ``Jt`` (Jacobian columns, transposed) by its
    residual after least squares on the ``p`` design columns that are the rows of ``Xt``:
    ``J - X (X^T X)^-1 X^T J``. ``G``, ``c``, ``w`` are work arrays. False when ``X^T X`` is not
    numerically positive definite."""
    _gram(Xt, p, n, G)
    if not _cholesky(G, 1e-13):
        return False
    for k in range(m):
        row = Jt[k]
        for j in range(p):
            c[j] = _dot(Xt[j], row, n)
        _cholesky_substitute(G, c, w)
        for j in range(p):
            wj = w[j]
            xr = Xt[j]
            for i in range(n):
                row[i] -= xr[i] * wj
    return True


@njit(cache=True, fastmath=False, nogil=True)
def refine_geometry(table, d_rho, d_logs, xs, ys, y, p, n_free, iterations, rho_max, s_lo, s_hi, log_s0,
                    s_scale, one_blur_spread, log_sigma_lo, log_sigma_hi, k_max, project):
    """Levenberg–Marquardt on the first ``n_free`` entries of ``p`` (updated in place), with the
    linear coefficients solved at every trial. See ``decode.refine``. Returns the final residual
    sum of squares and the coefficient of the fourth column (the contrast), or ``(-1, 0)`` where
    the first least-squares solve fails (``p`` is then left as it was).

    With ``project`` the Gauss-Newton matrix is built from the Jacobian's part that the design
    cannot absorb (variable projection): the true curvature of the residual once the linear
    coefficients are solved again. Without it, the Jacobian at fixed coefficients overstates the
    curvature along the valley where the radius trades against the blur and the amplitudes, and
    the steps crawl along it (on a clean 16 px disc, 8 iterations reached a blur of 0.879 px where
    the truth was 0.850; projected, one iteration reached 0.856). The detector's first refinement
    of a candidate does not project: on discs of a few pixels the longer steps leave the
    candidate's basin (seed 0 at 12 px found 0.65 of the discs instead of 0.90), and elsewhere
    the bits read were the same. On discs of 9 px radius or more one projected iteration follows
    it, from where the crawl stopped (see ``decode.fit_tag``). The full fits of readings
    (``decode._reading_refit``) project throughout.
    """
    n = xs.shape[0]
    n_cols = 3 + table.shape[2]
    # The design and the Jacobian are filled transposed (``X`` and ``J`` are views of ``Xt`` and
    # ``Jt``), so that every entry of their normal matrices is one contiguous dot product with no
    # copy between.
    Xt = np.empty((n_cols, n))
    X = Xt.T
    beta = np.empty(n_cols)
    r = np.empty(n)
    Jt = np.empty((n_free, n))
    J = Jt.T
    G_x = np.empty((n_cols, n_cols))
    c_x = np.empty(n_cols)
    w_x = np.empty(n_cols)
    b1 = np.empty(n_cols)
    r1 = np.empty(n)
    n_r = table.shape[1]
    # The radial pass of the current geometry serves its design matrix and then its Jacobian; a
    # trial's pass becomes the current one when the trial is taken.
    cur = _new_pass(n)
    trial = _new_pass(n)
    rho = np.empty(n)  # the passes report it; the refinement does not read it
    cx, cy, a, b, ang, k1, k2, sg = ellipse_of(p)
    tally = _radial_pass(xs, ys, cx, cy, a, b, ang, k1, k2, n_r, rho_max, cur[0], cur[1], cur[2], cur[3], rho)
    _fill_design(table, a, sg, cur[0], cur[1], cur[2], cur[3], cur[4], cur[5], tally, s_lo, s_hi, log_s0, s_scale,
                 one_blur_spread, X)
    cost = _least_squares_t(Xt, y, n_cols, beta, r)
    if cost < 0:
        return -1.0, 0.0
    lam = 1e-3
    H = np.empty((n_free, n_free))
    g = np.empty(n_free)
    step = np.zeros(n_free)
    cand = np.empty(8)
    gain = 0.0
    for _ in range(iterations):
        cx, cy, a, b, ang, k1, k2, sg = ellipse_of(p)
        # The Jacobian is taken in the canonical parameters (a >= b, angle wrapped), so the
        # parameters stepped must be those: a near-round disc's axes cross during the fit.
        p[2] = a
        p[3] = b
        p[4] = ang
        p[6] = k1
        p[7] = k2
        _fill_jacobian(d_rho, d_logs, a, b, ang, k1, k2, sg, beta, cur[0], cur[1], cur[2], cur[3], cur[4], cur[5],
                       tally, s_lo, s_hi, log_s0, s_scale, one_blur_spread, J)
        # With ``project``, variable projection (Kaufman's form): the linear coefficients are
        # solved again at every trial, so only the part of each Jacobian column that the design
        # cannot absorb moves the residual.
        if project and not _project_out(Xt, n_cols, Jt, n_free, n, G_x, c_x, w_x):
            break
        _gram(Jt, n_free, n, H)
        for i in range(n_free):
            g[i] = _dot(Jt[i], r, n)
        improved = False
        for _ in range(8):
            if not _damped_step(H, g, lam, step):
                break
            for i in range(8):
                cand[i] = p[i]
            for i in range(n_free):
                cand[i] += step[i]
            cand[5] = min(max(cand[5], log_sigma_lo), log_sigma_hi)
            cand[6] = min(max(cand[6], -k_max), k_max)
            cand[7] = min(max(cand[7], -k_max), k_max)
            cx, cy, a, b, ang, k1, k2, sg = ellipse_of(cand)
            if b < 0.3 * a or a < 1.0:
                lam *= 10
                continue
            t_tally = _radial_pass(xs, ys, cx, cy, a, b, ang, k1, k2, n_r, rho_max, trial[0], trial[1], trial[2],
                                   trial[3], rho)
            _fill_design(table, a, sg, trial[0], trial[1], trial[2], trial[3], trial[4], trial[5], t_tally, s_lo,
                         s_hi, log_s0, s_scale, one_blur_spread, X)
            c1 = _least_squares_t(Xt, y, n_cols, b1, r1)
            if 0 <= c1 < cost:
                cur, trial = trial, cur
                tally = t_tally
                gain = (cost - c1) / cost
                for i in range(8):
                    p[i] = cand[i]
                for i in range(n_cols):
                    beta[i] = b1[i]
                for i in range(n):
                    r[i] = r1[i]
                cost = c1
                lam = max(lam / 10, 1e-6)
                improved = True
                break
            lam *= 10
        small = True
        for i in range(min(4, n_free)):
            if abs(step[i]) >= 0.002:
                small = False
        if not improved or (small and gain < 1e-4):
            break
    return cost, beta[3]


@njit(cache=True, fastmath=False, nogil=True)
def window_pixels(gray, x0, x1, y0, y1, cx, cy, a, b, angle, k1, k2, window, scale, stride, xs, ys, vals):
    """Pixel centres and values (times ``scale``) of ``gray[y0:y1:stride, x0:x1:stride]`` whose
    normalised radius is below ``window``, in raster order, into ``xs``, ``ys``, ``vals`` (each at
    least the box's size); returns how many."""
    c = math.cos(angle)
    s = math.sin(angle)
    projective = k1 != 0.0 or k2 != 0.0
    m = 0
    for yi in range(y0, y1, stride):
        y = yi + 0.5
        for xi in range(x0, x1, stride):
            x = xi + 0.5
            r = _pixel_geometry(x, y, cx, cy, a, b, c, s, k1, k2, projective)[0]
            if r < window:
                xs[m] = x
                ys[m] = y
                vals[m] = gray[yi, xi] * scale
                m += 1
    return m


@njit(cache=True, fastmath=False, nogil=True)
def unclipped_blocks(img, take, nbx, keep):
    """``keep[t]``: whether the 8x8 block ``take[t]`` of ``img`` (the whole blocks from its origin,
    ``nbx`` to a row, row by row) holds no pixel at or below 0 nor at or above 255: a decoded JPEG
    block not clipped (``hri_sim.tags.jpeg``), tested where it lies rather than on a copy."""
    for t in range(take.shape[0]):
        y0 = take[t] // nbx * 8
        x0 = take[t] % nbx * 8
        ok = True
        for r in range(8):
            for c in range(8):
                v = img[y0 + r, x0 + c]
                if not (v > 0 and v < 255):  # NaN too, as the least and largest value would be
                    ok = False
        keep[t] = ok


def _byte_runs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each of the 256 patterns of eight mask pixels (bit ``i``: pixel ``i`` is set), the
    number of runs of set pixels in it and each run's first and last pixel."""
    count = np.zeros(256, np.int64)
    first = np.zeros((256, 4), np.int64)
    last = np.zeros((256, 4), np.int64)
    for p in range(256):
        i = 0
        while i < 8:
            if p >> i & 1:
                j = i
                while j < 7 and p >> (j + 1) & 1:
                    j += 1
                first[p, count[p]], last[p, count[p]] = i, j
                count[p] += 1
                i = j + 1
            else:
                i += 1
    return count, first, last


_RUN_COUNT, _RUN_FIRST, _RUN_LAST = _byte_runs()


def label_scratch(runs: int) -> tuple[np.ndarray, np.ndarray]:
    """``(work, runs)`` for :func:`label_components` on a mask of at most ``runs`` runs (a mask
    has no more runs than set pixels, nor more than ``(w + 1) // 2`` a row)."""
    cap = max(int(runs), 1) + 1
    return np.empty((5, cap), np.int32), np.empty((3, cap), np.int32)


@njit(cache=True, fastmath=False, nogil=True, inline="always")
def _root(parent, i):
    """The root of run ``i``'s set (path halving)."""
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True, fastmath=False, nogil=True, inline="always")
def _add_run(y, x0, x1, nr, run_y, run_x0, run_x1, parent, p, prev_end):
    """Record run ``nr`` (row ``y``, pixels ``x0..x1``) and join it to the previous row's runs it
    touches, 8-connected (runs ``p..prev_end - 1`` are those not yet passed); the first of
    them it may still touch is returned for the row's next run."""
    run_y[nr] = y
    run_x0[nr] = x0
    run_x1[nr] = x1
    parent[nr] = nr
    while p < prev_end and run_x1[p] < x0 - 1:
        p += 1
    q = p
    while q < prev_end and run_x0[q] <= x1 + 1:
        a = _root(parent, nr)
        b = _root(parent, q)
        if a < b:
            parent[b] = a
        elif b < a:
            parent[a] = b
        q += 1
    return p


@njit(cache=True, fastmath=False, nogil=True)
def label_components(words, h, w, work, runs):
    """8-connected components of a 0/255 mask: ``(n, stats, start)``, exactly the components,
    numbering and statistics of OpenCV's ``connectedComponentsWithStatsWithAlgorithm(mask, 8,
    CV_32S, CCL_BBDT)`` (``stats`` rows ``x, y, w, h, area``, the background's row zero), as
    runs instead of a label image: the runs of component ``c`` are the columns
    ``start[c]:start[c + 1]`` of ``runs`` (rows: ``y, x0, x1``, each run's row and first and last
    pixel), in raster order.

    ``words`` is the mask's rows as ``uint64`` words (each row padded with zeros to a multiple of
    eight pixels), so the empty stretches that make up most of a top-hat mask are passed eight
    pixels at a time and the runs of the rest read from a table of byte patterns. The runs are
    joined row by row with a union-find, and the components numbered as OpenCV's block-based
    labelling numbers them: in the raster order of the first 2x2 block that holds a pixel of
    theirs. ``work`` and ``runs`` come from :func:`label_scratch` and may be reused. The
    candidates' kernels read each component's runs (:func:`outline_ellipses`,
    :func:`component_holes`, :func:`with_long_gap`), so no label image is written: on a
    640x480 top-hat mask its writes alone, to a megabyte the rest of the frame's work has pushed
    out of the caches, cost as much as the labelling.
    """
    run_y, run_x0, run_x1, parent, final = work[0], work[1], work[2], work[3], work[4]
    per_row = words.shape[0] // h
    row_start = np.empty(h + 1, np.int64)
    nr = 0
    prev_start = 0
    prev_end = 0
    low_bits = np.uint64(0x0101010101010101)
    gather = np.uint64(0x0102040810204080)
    for y in range(h):
        row_start[y] = nr
        p = prev_start
        base = y * per_row
        open_x = -1  # first pixel of a run that reached the last word's end
        for k in range(per_row):
            word = words[base + k]
            x8 = 8 * k
            if word == 0:
                if open_x >= 0:
                    p = _add_run(y, open_x, x8 - 1, nr, run_y, run_x0, run_x1, parent, p, prev_end)
                    nr += 1
                    open_x = -1
                continue
            # One bit a set byte, in pixel order (little-endian words: pixel 0 is the low byte).
            t = word | (word >> np.uint64(4))
            t = t | (t >> np.uint64(2))
            t = t | (t >> np.uint64(1))
            pattern = int(((t & low_bits) * gather) >> np.uint64(56))
            for r in range(_RUN_COUNT[pattern]):
                first = _RUN_FIRST[pattern, r]
                last = _RUN_LAST[pattern, r]
                if first == 0 and open_x >= 0:
                    x0 = open_x
                else:
                    if open_x >= 0:
                        p = _add_run(y, open_x, x8 - 1, nr, run_y, run_x0, run_x1, parent, p, prev_end)
                        nr += 1
                    x0 = x8 + first
                open_x = -1
                if last == 7:
                    open_x = x0
                else:
                    p = _add_run(y, x0, x8 + last, nr, run_y, run_x0, run_x1, parent, p, prev_end)
                    nr += 1
        if open_x >= 0:
            p = _add_run(y, open_x, w - 1, nr, run_y, run_x0, run_x1, parent, p, prev_end)
            nr += 1
        prev_start = row_start[y]
        prev_end = nr
    row_start[h] = nr
    for i in range(nr):
        parent[i] = _root(parent, i)
        final[i] = 0
    # Each pair of rows is one row of 2x2 blocks: its two rows' runs, merged by the block they
    # start in, meet the components in block order.
    nc = 0
    for by in range(0, h, 2):
        i, i_end = row_start[by], row_start[by + 1]
        j, j_end = i_end, row_start[min(by + 2, h)]
        while i < i_end or j < j_end:
            if j >= j_end or (i < i_end and run_x0[i] >> 1 <= run_x0[j] >> 1):
                r = parent[i]
                i += 1
            else:
                r = parent[j]
                j += 1
            if final[r] == 0:
                nc += 1
                final[r] = nc
    stats = np.zeros((nc + 1, 5), np.int32)
    for c in range(1, nc + 1):
        stats[c, 0] = 1 << 30
        stats[c, 1] = 1 << 30
        stats[c, 2] = -1
    start = np.zeros(nc + 2, np.int64)
    for i in range(nr):
        lab = final[parent[i]]
        final[i] = lab  # the run's own label from here on (a root's entry is read before it changes)
        y, x0, x1 = run_y[i], run_x0[i], run_x1[i]
        st = stats[lab]
        st[0] = min(st[0], x0)
        st[2] = max(st[2], x1)
        st[1] = min(st[1], y)
        st[3] = y
        st[4] += x1 - x0 + 1
        start[lab + 1] += 1
    for c in range(1, nc + 1):
        stats[c, 2] = stats[c, 2] - stats[c, 0] + 1
        stats[c, 3] = stats[c, 3] - stats[c, 1] + 1
        start[c + 1] += start[c]
    # Counting sort of the runs by label, stable, so each component's runs stay in raster order
    # (``parent`` is free again and holds each label's next slot).
    for c in range(1, nc + 1):
        parent[c] = start[c]
    for i in range(nr):
        lab = final[i]
        k = parent[lab]
        parent[lab] = k + 1
        runs[0, k] = run_y[i]
        runs[1, k] = run_x0[i]
        runs[2, k] = run_x1[i]
    return nc + 1, stats, start


@njit(cache=True, fastmath=False, nogil=True)
def component_boxes(stats, r_lo, r_hi, idx, rough):
    """Components of ``stats`` (OpenCV's ``x, y, w, h, area`` rows, background first) whose box
    could hold a disc of radius ``r_lo..r_hi``, about as wide as high and well filled: their
    indices into ``stats[1:]`` in ``idx`` and a rough ellipse ``(cx, cy, a, b, angle)`` of each box
    in ``rough``; returns how many."""
    m = 0
    for i in range(1, stats.shape[0]):
        bw = float(stats[i, 2])
        bh = float(stats[i, 3])
        area = float(stats[i, 4])
        big = max(bw, bh)
        small = min(bw, bh)
        if (big >= 2 * r_lo - 1 and big <= 2 * r_hi + 2 and small >= 0.45 * big and area >= 0.15 * bw * bh
                and area >= 6):
            idx[m] = i - 1
            rough[m, 0] = stats[i, 0] + 0.5 * bw
            rough[m, 1] = stats[i, 1] + 0.5 * bh
            rough[m, 2] = max(0.5 * big - _BOX_SHRINK, 1.0)
            rough[m, 3] = max(0.5 * small - _BOX_SHRINK, 1.0)
            rough[m, 4] = 0.0 if bw >= bh else math.pi / 2
            m += 1
    return m


@njit(cache=True, fastmath=False, nogil=True)
def joined_boxes(stats, least, most, ratio, min_area, skip, idx):
    """Components of ``stats`` (OpenCV's ``x, y, w, h, area`` rows, background first) whose box
    is at least ``least`` px both ways, at most ``most`` px either way and at least ``ratio`` as
    wide as long, of at least ``min_area`` pixels, leaving out those ``skip`` marks (``skip[i]``
    for ``stats[i + 1]``): their indices into ``stats[1:]`` in ``idx``; returns how many."""
    m = 0
    for i in range(1, stats.shape[0]):
        if skip[i - 1]:
            continue
        small = min(stats[i, 2], stats[i, 3])
        big = max(stats[i, 2], stats[i, 3])
        if small >= least and big <= most and small >= ratio * big and stats[i, 4] >= min_area:
            idx[m] = i - 1
            m += 1
    return m


@njit(cache=True, fastmath=False, nogil=True)
def with_long_gap(runs, start, stats, comps, min_gap, row_step, out):
    """Of the components ``comps`` (indices into ``stats[1:]``; their runs ``runs``, ``start`` as
    :func:`label_components` gives them), those with, on some row of their box among every
    ``row_step``-th, a run of at least ``min_gap`` other cells between two of its own: what a hole
    of a disc's size needs (a chord near its centre). Their indices in ``out``; returns how many."""
    m = 0
    for j in range(comps.shape[0]):
        label = comps[j] + 1
        y0 = stats[label, 1]
        found = False
        for k in range(start[label] + 1, start[label + 1]):
            r = runs[0, k] - y0
            if (runs[0, k - 1] == runs[0, k] and r % row_step == row_step // 2
                    and runs[1, k] - runs[2, k - 1] - 1 >= min_gap):
                found = True
                break
        if found:
            out[m] = comps[j]
            m += 1
    return m


@njit(cache=True, fastmath=False, nogil=True)
def _cross(ox, oy, ax, ay, bx, by):
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@njit(cache=True, fastmath=False, nogil=True)
def _solve_small(G, rhs, n):
    """Solve ``G x = rhs`` (``n`` x ``n``, both overwritten; ``x`` into ``rhs``) by Gaussian
    elimination with partial pivoting; False where a pivot is under 1e-12 of the matrix's
    largest entry (no LAPACK call, whose overhead is most of a 5 x 5 solve's time)."""
    big = 0.0
    for i in range(n):
        for k in range(n):
            big = max(big, abs(G[i, k]))
    if big <= 0.0:
        return False
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(G[r, c]) > abs(G[piv, c]):
                piv = r
        if abs(G[piv, c]) < 1e-12 * big:
            return False
        if piv != c:
            for k in range(n):
                G[c, k], G[piv, k] = G[piv, k], G[c, k]
            rhs[c], rhs[piv] = rhs[piv], rhs[c]
        for r in range(c + 1, n):
            f = G[r, c] / G[c, c]
            for k in range(c, n):
                G[r, k] -= f * G[c, k]
            rhs[r] -= f * rhs[c]
    for c in range(n - 1, -1, -1):
        acc = rhs[c]
        for k in range(c + 1, n):
            acc -= G[c, k] * rhs[k]
        rhs[c] = acc / G[c, c]
    return True


@njit(cache=True, fastmath=False, nogil=True)
def _vertex_least_squares(hx, hy, nv, n):
    """The linear least squares through the hull's ``nv`` vertices of the conic (``n`` = 5:
    ``A (u² - v²) + B uv + D u + E v + F = -v²``, that is ``A + C = 1``) or the circle (``n`` = 3:
    ``D u + E v + F = -(u² + v²)``), in coordinates centred on the vertices and scaled by their rms
    distance (which keeps the normal equations well conditioned): ``(solved, mx, my, scale, p)``
    with ``p`` the ``n`` coefficients."""
    p = np.zeros(n)
    if nv < 6:
        return False, 0.0, 0.0, 0.0, p
    mx = 0.0
    my = 0.0
    for v in range(nv):
        mx += hx[v]
        my += hy[v]
    mx /= nv
    my /= nv
    ss = 0.0
    for v in range(nv):
        ss += (hx[v] - mx) ** 2 + (hy[v] - my) ** 2
    sc = math.sqrt(ss / nv)
    if sc <= 0.0:
        return False, mx, my, sc, p
    G = np.zeros((n, n))
    row = np.empty(n)
    for v in range(nv):
        u = (hx[v] - mx) / sc
        w = (hy[v] - my) / sc
        if n == 5:
            row[0] = u * u - w * w
            row[1] = u * w
            row[2] = u
            row[3] = w
            row[4] = 1.0
            y = -w * w
        else:
            row[0] = u
            row[1] = w
            row[2] = 1.0
            y = -(u * u + w * w)
        for i in range(n):
            p[i] += row[i] * y
            for k in range(n):
                G[i, k] += row[i] * row[k]
    return _solve_small(G, p, n), mx, my, sc, p


@njit(cache=True, fastmath=False, nogil=True)
def _vertex_conic(hx, hy, nv, out, at):
    """The ellipse through the hull's ``nv`` vertices by least squares on the conic
    ``A u² + B uv + C v² + D u + E v + F = 0`` with ``A + C = 1`` (a normalisation that turning
    and shifting the points leave as it is; :func:`_vertex_least_squares`), into
    ``out[at:at + 5] = (cx, cy, a, b, angle)``, left 0 where the conic is no ellipse. A disc's rim
    cut by a bright finger is an arc whose hull vertices all lie on its outer edge (the hull
    bridges the gap), so this ellipse is the disc's where the hull's area moments are not."""
    for k in range(5):
        out[at + k] = 0.0
    solved, mx, my, sc, p = _vertex_least_squares(hx, hy, nv, 5)
    if not solved:
        return
    A, B, D, E, F = p[0], p[1], p[2], p[3], p[4]
    C = 1.0 - A
    det = 4.0 * A * C - B * B
    if det <= 0.0:
        return
    u0 = (B * E - 2.0 * C * D) / det
    v0 = (B * D - 2.0 * A * E) / det
    level = F + 0.5 * (D * u0 + E * v0)  # the conic at the centre
    mid = 0.5 * (A + C)
    half = math.sqrt(0.25 * (A - C) ** 2 + 0.25 * B * B)
    if level >= 0.0 or mid - half <= 0.0:
        return
    out[at] = mx + sc * u0
    out[at + 1] = my + sc * v0
    out[at + 2] = math.sqrt(-level / (mid - half)) * sc  # the major axis: the smaller eigenvalue's
    out[at + 3] = math.sqrt(-level / (mid + half)) * sc
    out[at + 4] = 0.5 * math.atan2(B, A - C) + 0.5 * math.pi


@njit(cache=True, fastmath=False, nogil=True)
def _vertex_circle(hx, hy, nv, out, at):
    """The circle through the hull's ``nv`` vertices by least squares on ``u² + v² + D u + E v +
    F = 0`` (Kåsa's fit, :func:`_vertex_least_squares`): ``out[at:at + 3] = (cx, cy, r)``, 0 where
    there is none. Two parameters fewer than the ellipse: on an arc of a little over half the rim
    the ellipse's axes trade against its centre, the circle's do not."""
    for k in range(3):
        out[at + k] = 0.0
    solved, mx, my, sc, p = _vertex_least_squares(hx, hy, nv, 3)
    if not solved:
        return
    u0 = -0.5 * p[0]
    v0 = -0.5 * p[1]
    r2 = u0 * u0 + v0 * v0 - p[2]
    if r2 <= 0.0:
        return
    out[at] = mx + sc * u0
    out[at + 1] = my + sc * v0
    out[at + 2] = math.sqrt(r2) * sc


@njit(cache=True, fastmath=False, nogil=True)
def outline_ellipses(runs, start, stats, comps, out):
    """The ellipse of each component ``comps[j]`` (an index into ``stats[1:]``; its runs in
    ``runs``, ``start`` as :func:`label_components` gives them) with the second
    moments of its convex hull, into ``out[j] = (hull vertices, cx, cy, a, b, angle)`` in pixel
    indices (a pixel's centre is at its index): the hull of the row extremes of the component's
    pixels (Andrew's monotone chain), whose area moments follow from its edges (Green's theorem).
    Fewer than three vertices, or no area, leave ``out[j, 0]`` at the vertex count and the rest 0.
    Where ``out`` has 14 columns, ``out[j, 6:11]`` is the ellipse through the hull's vertices
    (:func:`_vertex_conic`; 0 where there is none) and ``out[j, 11:14]`` the circle through them
    (``cx, cy, r``, :func:`_vertex_circle`), which a short arc determines better."""
    h_max = 1
    for j in range(comps.shape[0]):
        h_max = max(h_max, stats[comps[j] + 1, 3])
    px = np.empty(2 * h_max, np.float64)
    py = np.empty(2 * h_max, np.float64)
    hx = np.empty(4 * h_max + 2, np.float64)
    hy = np.empty(4 * h_max + 2, np.float64)
    for j in range(comps.shape[0]):
        label = comps[j] + 1
        # Row extremes, sorted by (x, y) for the chain: left ends top to bottom are not sorted by
        # x, so collect them and sort. A row's runs are in order: its first run's start and its
        # last run's end.
        n = 0
        k = start[label]
        k_end = start[label + 1]
        while k < k_end:
            y = runs[0, k]
            lo = runs[1, k]
            while k + 1 < k_end and runs[0, k + 1] == y:
                k += 1
            hi = runs[2, k]
            k += 1
            px[n] = lo
            py[n] = y
            n += 1
            if hi != lo:
                px[n] = hi
                py[n] = y
                n += 1
        for k in range(out.shape[1]):
            out[j, k] = 0.0
        if n < 3:
            out[j, 0] = n
            continue
        order = np.argsort(px[:n] * (4.0 * h_max + 8.0) + py[:n])
        # Lower hull, then upper hull.
        k = 0
        for t in range(n):
            i = order[t]
            while k >= 2 and _cross(hx[k - 2], hy[k - 2], hx[k - 1], hy[k - 1], px[i], py[i]) <= 0:
                k -= 1
            hx[k] = px[i]
            hy[k] = py[i]
            k += 1
        lower = k + 1
        for t in range(n - 2, -1, -1):
            i = order[t]
            while k >= lower and _cross(hx[k - 2], hy[k - 2], hx[k - 1], hy[k - 1], px[i], py[i]) <= 0:
                k -= 1
            hx[k] = px[i]
            hy[k] = py[i]
            k += 1
        nv = k - 1  # the last vertex repeats the first
        out[j, 0] = nv
        if out.shape[1] >= 14:
            _vertex_conic(hx, hy, nv, out[j], 6)
            _vertex_circle(hx, hy, nv, out[j], 11)
        if nv < 3:
            continue
        # Area moments of the polygon, about its first vertex (better conditioned).
        ax0 = hx[0]
        ay0 = hy[0]
        a2 = 0.0
        mx = 0.0
        my = 0.0
        mxx = 0.0
        myy = 0.0
        mxy = 0.0
        for v in range(nv):
            xa = hx[v] - ax0
            ya = hy[v] - ay0
            xb = hx[v + 1] - ax0
            yb = hy[v + 1] - ay0
            cr = xa * yb - xb * ya
            a2 += cr
            mx += (xa + xb) * cr
            my += (ya + yb) * cr
            mxx += (xa * xa + xa * xb + xb * xb) * cr
            myy += (ya * ya + ya * yb + yb * yb) * cr
            mxy += (xa * yb + 2.0 * xa * ya + 2.0 * xb * yb + xb * ya) * cr
        area = 0.5 * a2
        if area <= 0.0:
            continue
        cx = mx / (6.0 * area)
        cy = my / (6.0 * area)
        cxx = mxx / (12.0 * area) - cx * cx
        cyy = myy / (12.0 * area) - cy * cy
        cxy = mxy / (24.0 * area) - cx * cy
        mid = 0.5 * (cxx + cyy)
        half = math.sqrt(0.25 * (cxx - cyy) ** 2 + cxy * cxy)
        out[j, 1] = ax0 + cx
        out[j, 2] = ay0 + cy
        out[j, 3] = 2.0 * math.sqrt(max(mid + half, 0.0))
        out[j, 4] = 2.0 * math.sqrt(max(mid - half, 0.0))
        out[j, 5] = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)


@njit(cache=True, fastmath=False, nogil=True)
def _gap_outside(g, rows_lo, rows_hi, first, count, g_col0, g_col1, outside, r, bh):
    """Whether gap ``g`` (columns ``g_col0[g]..g_col1[g]`` of box row ``r``) touches the outside in
    the row above or below: a cell there beyond that row's component extent, in a row without the
    component, beyond the box, or in a gap already known to be outside (4-connectivity)."""
    c0 = g_col0[g]
    c1 = g_col1[g]
    for rr in (r - 1, r + 1):
        if rr < 0 or rr >= bh or rows_hi[rr] < 0:
            return True
        if c0 < rows_lo[rr] or c1 > rows_hi[rr]:
            return True
        for h in range(first[rr], first[rr] + count[rr]):
            if outside[h] and g_col0[h] <= c1 and g_col1[h] >= c0:
                return True
    return False


@njit(cache=True, fastmath=False, nogil=True)
def component_holes(runs, start, stats, comps, min_hole, out):
    """The holes of the components ``comps`` (indices into ``stats[1:]``; ``stats`` holds OpenCV's
    ``x, y, w, h, area`` rows, background first; their runs ``runs``, ``start`` as
    :func:`label_components` gives them): the pixels of a component's box that are not its
    own and that no 4-connected path of such pixels joins to the box's edge (what a closed dark
    ring encloses, whatever else lies inside it).

    For each component with at least ``min_hole`` hole pixels, a row ``(index into stats[1:],
    area, cx, cy, a, b, angle)`` of ``out`` (at least ``len(comps)`` rows): the
    filled ellipse with the second moments of all its hole pixels, each pixel a unit square (pixel
    centres at +0.5). Returns how many rows.

    Works on runs: in each row of the box, the gaps between the component's runs are the only
    cells a hole can hold; a gap is outside if it touches, above or below, a cell beyond the
    component's extent in that row or a gap already outside, which is swept to a fixed point."""
    w_max = 1
    h_max = 1
    for j in range(comps.shape[0]):
        w_max = max(w_max, stats[comps[j] + 1, 2])
        h_max = max(h_max, stats[comps[j] + 1, 3])
    rows_lo = np.empty(h_max, np.int64)
    rows_hi = np.empty(h_max, np.int64)
    first = np.empty(h_max, np.int64)
    count = np.empty(h_max, np.int64)
    cap = h_max * (w_max // 2 + 1)
    g_col0 = np.empty(cap, np.int64)
    g_col1 = np.empty(cap, np.int64)
    outside = np.empty(cap, np.bool_)
    m = 0
    for j in range(comps.shape[0]):
        label = comps[j] + 1
        x0, y0, bw, bh = stats[label, 0], stats[label, 1], stats[label, 2], stats[label, 3]
        if stats[label, 4] >= bw * bh:
            continue
        for r in range(bh):
            rows_lo[r] = -1
            rows_hi[r] = -1
            count[r] = 0
        n_gaps = 0
        k = start[label]
        k_end = start[label + 1]
        while k < k_end:
            r = runs[0, k] - y0
            first[r] = n_gaps
            rows_lo[r] = runs[1, k] - x0
            while k + 1 < k_end and runs[0, k + 1] == runs[0, k]:
                g_col0[n_gaps] = runs[2, k] + 1 - x0
                g_col1[n_gaps] = runs[1, k + 1] - 1 - x0
                n_gaps += 1
                k += 1
            rows_hi[r] = runs[2, k] - x0
            count[r] = n_gaps - first[r]
            k += 1
        if n_gaps == 0:
            continue
        for g in range(n_gaps):
            outside[g] = False
        changed = True
        while changed:
            changed = False
            for r in range(bh):
                for g in range(first[r], first[r] + count[r]):
                    if not outside[g] and _gap_outside(g, rows_lo, rows_hi, first, count, g_col0, g_col1, outside,
                                                       r, bh):
                        outside[g] = True
                        changed = True
            for r in range(bh - 1, -1, -1):
                for g in range(first[r], first[r] + count[r]):
                    if not outside[g] and _gap_outside(g, rows_lo, rows_hi, first, count, g_col0, g_col1, outside,
                                                       r, bh):
                        outside[g] = True
                        changed = True
        n = 0.0
        sx = 0.0
        sy = 0.0
        sxx = 0.0
        syy = 0.0
        sxy = 0.0
        for r in range(bh):
            fy = r + 0.5
            for g in range(first[r], first[r] + count[r]):
                if outside[g]:
                    continue
                # Cells c0..c1 at centres c + 0.5: their count, sum and sum of squares.
                c0 = float(g_col0[g])
                c1 = float(g_col1[g])
                k = c1 - c0 + 1.0
                s1 = k * (c0 + c1 + 1.0) / 2.0
                s2 = (((c1 + 1.0) * c1 * (2.0 * c1 + 1.0) - c0 * (c0 - 1.0) * (2.0 * c0 - 1.0)) / 6.0
                      + (c1 * (c1 + 1.0) - c0 * (c0 - 1.0)) / 2.0 + 0.25 * k)
                n += k
                sx += s1
                sxx += s2
                sy += k * fy
                syy += k * fy * fy
                sxy += fy * s1
        if n < min_hole:
            continue
        mx = sx / n
        my = sy / n
        cxx = sxx / n - mx * mx + 1.0 / 12.0
        cyy = syy / n - my * my + 1.0 / 12.0
        cxy = sxy / n - mx * my
        mid = 0.5 * (cxx + cyy)
        half = math.sqrt(0.25 * (cxx - cyy) ** 2 + cxy * cxy)
        out[m, 0] = label - 1
        out[m, 1] = n
        out[m, 2] = x0 + mx
        out[m, 3] = y0 + my
        out[m, 4] = 2.0 * math.sqrt(mid + half)  # a filled ellipse's variance is a^2 / 4
        out[m, 5] = 2.0 * math.sqrt(max(mid - half, 0.0))
        out[m, 6] = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
        m += 1
    return m


@njit(cache=True, fastmath=False, nogil=True)
def _mean_var(rings, r0, r1):
    """Mean and (population) variance of the samples ``rings[r0:r1, :]`` taken together."""
    n_angles = rings.shape[1]
    mean = 0.0
    for r in range(r0, r1):
        for k in range(n_angles):
            mean += rings[r, k]
    mean /= (r1 - r0) * n_angles
    var = 0.0
    for r in range(r0, r1):
        for k in range(n_angles):
            var += (rings[r, k] - mean) ** 2
    return mean, var / ((r1 - r0) * n_angles)


@njit(cache=True, fastmath=False, nogil=True)
def _angle_tables(n_angles):
    """Cosines and sines of ``n_angles`` equally spaced angles from 0, once per batch of rings."""
    cos_t = np.empty(n_angles)
    sin_t = np.empty(n_angles)
    for k in range(n_angles):
        t = 2.0 * math.pi * k / n_angles
        cos_t[k] = math.cos(t)
        sin_t[k] = math.sin(t)
    return cos_t, sin_t


@njit(cache=True, fastmath=False, nogil=True)
def _ring_stats(rings, n_sur):
    """``(contrast, spread)`` of one ellipse's ring samples (rows: the rim, ``n_sur`` surround
    rings, then code-region rings): the surround's mean less the rim's, and the largest standard
    deviation round a ring (each code ring, the rim, the surround's samples taken together)."""
    rim_mean, worst = _mean_var(rings, 0, 1)
    sur_mean, sur_var = _mean_var(rings, 1, 1 + n_sur)
    worst = max(worst, sur_var)
    for r in range(1 + n_sur, rings.shape[0]):
        worst = max(worst, _mean_var(rings, r, r + 1)[1])
    return sur_mean - rim_mean, math.sqrt(worst)


@njit(cache=True, fastmath=False, nogil=True)
def ring_scores(im, E, rhos, n_sur, n_angles, contrast, spread):
    """Ring statistics of candidate ellipses ``E[c] = (cx, cy, a, b, angle)``.

    ``rhos`` lists the normalised radii: the rim first, then ``n_sur`` surround radii, then the
    code-region radii. Fills ``contrast[c]`` (mean of the surround samples minus mean of the rim)
    and ``spread[c]`` (the largest standard deviation round a ring: each code ring, the rim, and
    the surround samples taken together).
    """
    n_r = rhos.shape[0]
    rings = np.empty((n_r, n_angles))
    cos_t, sin_t = _angle_tables(n_angles)
    for c in range(E.shape[0]):
        _sample_rings(im, E[c, 0], E[c, 1], E[c, 2], E[c, 3], E[c, 4], rhos, cos_t, sin_t, rings)
        contrast[c], spread[c] = _ring_stats(rings, n_sur)


@njit(cache=True, fastmath=False, nogil=True)
def _stray_order(rings, dev):
    """The angles (columns of ``rings``) from the nearest to their rings' medians to the
    farthest, their distances summed over the rings (into ``dev``, one per angle)."""
    n_r, n_angles = rings.shape
    dev[:] = 0.0
    for r in range(n_r):
        med = np.median(rings[r])
        for k in range(n_angles):
            dev[k] += abs(rings[r, k] - med)
    return np.argsort(dev, kind="mergesort")


@njit(cache=True, fastmath=False, nogil=True)
def _trimmed_scores(im, cx, cy, a, b, ang, rhos, n_sur, drop, cos_t, sin_t, rings, kept, dev):
    """``(contrast, spread)`` of ``ring_scores`` for one ellipse, without the ``drop`` angles
    whose samples lie farthest from their rings' medians (summed over the rings)."""
    n_r, n_angles = rings.shape
    _sample_rings(im, cx, cy, a, b, ang, rhos, cos_t, sin_t, rings)
    order = _stray_order(rings, dev)
    for j in range(n_angles - drop):
        for r in range(n_r):
            kept[r, j] = rings[r, order[j]]
    return _ring_stats(kept, n_sur)


@njit(cache=True, fastmath=False, nogil=True)
def _rim_gap(im, cx, cy, a, b, ang, rhos, stray, cos_t, sin_t, rings):
    """The gaps in the rim of one ellipse: the angles (``rings.shape[1]`` round it) at which its
    sample at ``rhos[0]`` lies nearer the surround's level (the median at ``rhos[1]``) than the
    rim's own (the median of the darker half of the rim's samples). Returns the longest run of
    adjacent such angles, and the share of them at which the surround's sample strays from its
    median by more than ``stray`` (what cuts a rim from outside, a finger, covers the surround
    beside it too; a printed letter *c* shows the paper there), 0 where there is no gap."""
    n_angles = rings.shape[1]
    _sample_rings(im, cx, cy, a, b, ang, rhos, cos_t, sin_t, rings)
    rim = np.sort(rings[0])
    dark = np.median(rim[:max(n_angles // 2, 1)])
    sur = np.median(rings[1])
    cut = 0.5 * (dark + sur)
    longest = 0
    run = 0
    for k in range(2 * n_angles):  # twice round, for a run across the start
        if rings[0, k % n_angles] > cut:
            run += 1
            longest = max(longest, run)
        else:
            run = 0
    n_gap = 0
    n_cov = 0
    for k in range(n_angles):
        if rings[0, k] > cut:
            n_gap += 1
            if abs(rings[1, k] - sur) > stray:
                n_cov += 1
    return min(longest, n_angles), (n_cov / n_gap if n_gap else 0.0)


@njit(cache=True, fastmath=False, nogil=True)
def cut_rims(im, fits, min_vertices, r_min, r_hi, min_ratio, difference, shrink, rhos, n_sur, drop, limits, noise,
             gap_rhos, n_gap_angles, max_gap, stray_k, min_covered, out, comps):
    """The rims cut into arcs among the outlines ``fits`` (``outline_ellipses``' 14 columns, raw):
    for each row, its hull vertices' ellipse and then their circle (shifted to pixel centres and
    shrunk by ``shrink`` as the outlines are), where it has at least ``min_vertices`` vertices, a
    major axis in ``[0.9 r_min, 1.15 r_hi]``, a minor one at least ``min_ratio`` of it, and lies
    farther than ``difference`` of its radius (centre or an axis) from the area moments'
    ellipse; that then passes the ring test without the ``drop`` angles that stray most (the
    rings ``rhos``, ``n_sur`` of them surround; a contrast over ``limits[0]`` and ``limits[1]``
    ``noise``, a spread under ``(limits[2] + limits[3] / a)`` times it plus ``limits[4]`` ``noise``:
    the detector's ring test), and whose rim (``gap_rhos``: rim, surround;
    ``n_gap_angles``) has no gap longer than ``max_gap`` angles and one at whose angles the
    surround strays (by 3 ``noise`` and ``stray_k`` of the contrast) at least ``min_covered`` of
    the time. Into ``out[m] = (cx, cy, a, b, angle)`` and ``comps[m]`` (its row); returns ``m``."""
    n_r = rhos.shape[0]
    rings = np.empty((n_r, 16))
    kept = np.empty((n_r, 16 - drop))
    dev = np.empty(16)
    cos_t, sin_t = _angle_tables(16)
    g_rings = np.empty((2, n_gap_angles))
    g_cos, g_sin = _angle_tables(n_gap_angles)
    m = 0
    for j in range(fits.shape[0]):
        if fits[j, 0] < min_vertices:
            continue
        mcx = fits[j, 1] + 0.5
        mcy = fits[j, 2] + 0.5
        ma = max(fits[j, 3] - shrink, 1.0)
        mb = max(fits[j, 4] - shrink, 1.0)
        for variant in range(2):
            if variant == 0:
                cx, cy, a, b, ang = fits[j, 6], fits[j, 7], fits[j, 8], fits[j, 9], fits[j, 10]
            else:
                cx, cy, a, b, ang = fits[j, 11], fits[j, 12], fits[j, 13], fits[j, 13], 0.0
            if a <= 0.0:
                continue
            cx += 0.5
            cy += 0.5
            a = max(a - shrink, 1.0)
            b = max(b - shrink, 1.0)
            if not (0.9 * r_min <= a <= 1.15 * r_hi and b >= min_ratio * a):
                continue
            if (abs(a - ma) <= difference * a and abs(b - mb) <= difference * a
                    and math.hypot(cx - mcx, cy - mcy) <= difference * a):
                continue  # a whole rim: its vertices and its area give the same ellipse
            # First the rim against the first surround ring, all angles: a cut rim is still darker.
            _sample_rings(im, cx, cy, a, b, ang, rhos[:2], cos_t, sin_t, rings)
            if not _mean_var(rings[:2], 1, 2)[0] - _mean_var(rings[:2], 0, 1)[0] > max(4.0, 2.0 * noise):
                continue
            contrast, spread = _trimmed_scores(im, cx, cy, a, b, ang, rhos, n_sur, drop, cos_t, sin_t, rings, kept,
                                               dev)
            if not (contrast > max(limits[0], limits[1] * noise)
                    and spread < (limits[2] + limits[3] / a) * contrast + limits[4] * noise):
                continue
            gap, covered = _rim_gap(im, cx, cy, a, b, ang, gap_rhos, max(3.0 * noise, stray_k * contrast), g_cos,
                                    g_sin, g_rings)
            if gap > max_gap or covered < min_covered:
                continue
            out[m, 0] = cx
            out[m, 1] = cy
            out[m, 2] = a
            out[m, 3] = b
            out[m, 4] = ang
            comps[m] = j
            m += 1
    return m


@njit(cache=True, fastmath=False, nogil=True)
def _lenient_ring(im, cx, cy, a, b, ang, noise, k_contrast, rhos, cos_t, sin_t, rings):
    """The lenient ring test of one ellipse (rings ``rhos = (rim, surround, code)``; a contrast of
    ``k_contrast`` times the noise, at least 4 grey levels): see ``lenient_boxes``. The code ring
    is sampled only if the rim and surround pass."""
    _sample_rings(im, cx, cy, a, b, ang, rhos[:2], cos_t, sin_t, rings)
    rim_mean, rim_var = _mean_var(rings, 0, 1)
    sur_mean, sur_var = _mean_var(rings, 1, 2)
    contrast = sur_mean - rim_mean
    if not contrast > max(4.0, k_contrast * noise):
        return False
    limit = 2.0 * (0.45 + 2.0 / a) * contrast + 3.0 * noise
    if not math.sqrt(max(rim_var, sur_var)) < limit:
        return False
    _sample_rings(im, cx, cy, a, b, ang, rhos[2:], cos_t, sin_t, rings)
    return math.sqrt(max(rim_var, sur_var, _mean_var(rings, 0, 1)[1])) < limit


@njit(cache=True, fastmath=False, nogil=True)
def lenient_boxes(im, rough, noise, ratio, k_tilted, rhos, out):
    """The lenient ring test of each component box ``rough[c] = (cx, cy, a, b, angle)`` (see
    ``component_boxes``), and of a box that fails it, as the tilted disc of axis ratio ``ratio``
    it could hold turned either way: ``out[c]`` is 1 where the box's own ellipse passes, 2 where
    a tilted disc in it does, else 0. An ellipse passes where its rim (``rhos[0]``) is darker
    than its surround (``rhos[1]``) by more than twice the pixel ``noise`` (``k_tilted`` times
    for a tilted disc), and at least 4 grey levels, and the standard deviation round each of its
    rings (and the code ring ``rhos[2]``) is under ``2 (0.45 + 2 / a)`` times that contrast plus
    three times the noise.

    An ellipse of semi-axes ``A >= B`` at angle ``t`` has the box half-widths ``wx, wy`` with
    ``wx^2 + wy^2 = A^2 + B^2`` and ``wx^2 - wy^2 = (A^2 - B^2) cos 2t``: for the given ratio,
    ``A`` and ``+-t`` follow (a box too elongated for it gives ``t`` 0 or 90 degrees, the box's
    own ellipse). The half-widths are the box's axes plus the ``_BOX_SHRINK`` ``component_boxes`` took
    off, and the tilted disc's axes are shrunk by as much."""
    cos_t, sin_t = _angle_tables(16)
    rings = np.empty((2, 16))
    for c in range(rough.shape[0]):
        cx, cy, a, b, ang = rough[c, 0], rough[c, 1], rough[c, 2], rough[c, 3], rough[c, 4]
        if _lenient_ring(im, cx, cy, a, b, ang, noise, 2.0, rhos, cos_t, sin_t, rings):
            out[c] = 1
            continue
        out[c] = 0
        if ang == 0.0:
            wx, wy = a + _BOX_SHRINK, b + _BOX_SHRINK
        else:
            wx, wy = b + _BOX_SHRINK, a + _BOX_SHRINK
        big = math.sqrt((wx * wx + wy * wy) / (1.0 + ratio * ratio))
        cos2t = (wx * wx - wy * wy) / (big * big * (1.0 - ratio * ratio))
        t = 0.5 * math.acos(min(max(cos2t, -1.0), 1.0))
        ta = max(big - _BOX_SHRINK, 1.0)
        tb = max(ratio * big - _BOX_SHRINK, 1.0)
        if (_lenient_ring(im, cx, cy, ta, tb, t, noise, k_tilted, rhos, cos_t, sin_t, rings)
                or _lenient_ring(im, cx, cy, ta, tb, -t, noise, k_tilted, rhos, cos_t, sin_t, rings)):
            out[c] = 2


@njit(cache=True, fastmath=False, nogil=True)
def ring_spread(im, E, rhos, n_angles, spread):
    """``spread[c]``: the standard deviation of the bilinear samples at ``n_angles`` angles on
    every ring ``rhos`` (normalised radii) of ellipse ``E[c] = (cx, cy, a, b, angle)``, all rings
    together."""
    n_r = rhos.shape[0]
    rings = np.empty((n_r, n_angles))
    cos_t, sin_t = _angle_tables(n_angles)
    for c in range(E.shape[0]):
        _sample_rings(im, E[c, 0], E[c, 1], E[c, 2], E[c, 3], E[c, 4], rhos, cos_t, sin_t, rings)
        spread[c] = math.sqrt(_mean_var(rings, 0, n_r)[1])


@njit(cache=True, fastmath=False, nogil=True)
def window_cells(xs, ys, cx, cy, a, b, angle, n_sectors, band_edges, cells):
    """``cells[i]``: pixel ``i``'s cell about the ellipse ``(cx, cy, a, b, angle)``, one of
    ``n_sectors`` equal angles (in the ellipse's own frame, its axes scaled to a circle) in each
    radial band ``band_edges[j] <= rho < band_edges[j + 1]`` (disc radii; the last band is open),
    with half as many sectors in the first band: cells ``0 .. n_sectors / 2 - 1`` there, then
    ``n_sectors`` per band."""
    ca = math.cos(angle)
    sa = math.sin(angle)
    half = n_sectors // 2
    scale = n_sectors / (2.0 * math.pi)
    for i in range(xs.shape[0]):
        dx = xs[i] - cx
        dy = ys[i] - cy
        u = (ca * dx + sa * dy) / a
        v = (-sa * dx + ca * dy) / b
        sector = int((math.atan2(v, u) + math.pi) * scale) % n_sectors
        rho = math.hypot(u, v)
        band = 0
        for j in range(1, band_edges.shape[0]):
            if rho >= band_edges[j]:
                band = j
        cells[i] = sector // 2 if band == 0 else half + (band - 1) * n_sectors + sector


@njit(cache=True, fastmath=False, nogil=True)
def cell_ratios(cells, resid, min_pixels, quantile, floor, ratio, counted):
    """Each cell's mean squared ``resid`` (pixels by ``cells``, indices below ``len(ratio)``)
    over the ``quantile`` (linear interpolation, as NumPy's default) of those of the cells with at
    least ``min_pixels`` pixels, or over ``floor`` where that is larger, in ``ratio``, and which
    cells have that many in ``counted``; returns how many do."""
    n_cells = ratio.shape[0]
    n_k = np.zeros(n_cells, np.int64)
    ss = np.zeros(n_cells)
    for i in range(cells.shape[0]):
        n_k[cells[i]] += 1
        ss[cells[i]] += resid[i] * resid[i]
    m = 0
    for c in range(n_cells):
        counted[c] = n_k[c] >= min_pixels
        ratio[c] = ss[c] / max(n_k[c], 1)
        if counted[c]:
            m += 1
    if m == 0:
        return 0
    v = np.empty(m)
    j = 0
    for c in range(n_cells):
        if counted[c]:
            v[j] = ratio[c]
            j += 1
    v.sort()
    pos = quantile * (m - 1)
    lo = int(pos)
    hi = min(lo + 1, m - 1)
    ref = max(v[lo] + (pos - lo) * (v[hi] - v[lo]), floor, 1e-300)
    for c in range(n_cells):
        ratio[c] /= ref
    return m


@njit(cache=True, fastmath=False, nogil=True)
def ring_spread_trimmed(im, E, rhos, n_angles, drop, spread):
    """As ``ring_spread``, but without the ``drop`` angles whose samples lie farthest from their
    rings' medians (summed over the rings): what a surround covered at a few angles (a finger
    across the card) spreads round its other angles."""
    n_r = rhos.shape[0]
    rings = np.empty((n_r, n_angles))
    cos_t, sin_t = _angle_tables(n_angles)
    dev = np.empty(n_angles)
    keep = n_angles - drop
    for c in range(E.shape[0]):
        _sample_rings(im, E[c, 0], E[c, 1], E[c, 2], E[c, 3], E[c, 4], rhos, cos_t, sin_t, rings)
        order = _stray_order(rings, dev)
        mean = 0.0
        for j in range(keep):
            for r in range(n_r):
                mean += rings[r, order[j]]
        mean /= keep * n_r
        var = 0.0
        for j in range(keep):
            for r in range(n_r):
                var += (rings[r, order[j]] - mean) ** 2
        spread[c] = math.sqrt(var / (keep * n_r))


@njit(cache=True, fastmath=False, nogil=True)
def quick_fit(table, gray, x0, x1, y0, y1, cx, cy, a, b, angle, k1, k2, sigma, window, scale, stride, p, rho_max,
              s_lo, s_hi, log_s0, s_scale, one_blur_spread, out):
    """One linear fit of the first ``p`` model columns over the window's pixels on a grid of
    ``stride`` (see ``decode.quick_fit``): ``out = (r2, black, contrast)``; returns False where
    the window has under 12 such pixels or the fit is degenerate."""
    size = (x1 - x0) * (y1 - y0)
    xs = np.empty(size)
    ys = np.empty(size)
    vals = np.empty(size)
    m = window_pixels(gray, x0, x1, y0, y1, cx, cy, a, b, angle, k1, k2, window, scale, stride, xs, ys, vals)
    if m < 12:
        return False
    # Only the design's first p columns, and transposed, as the least squares reads them.
    Xt = np.empty((p, m))
    geo, r_dirs, jr, wr, bi, bt = _new_pass(m)
    tally = _radial_pass(xs[:m], ys[:m], cx, cy, a, b, angle, k1, k2, table.shape[1], rho_max, geo, r_dirs, jr, wr,
                         np.empty(m))
    _fill_design(table, a, sigma, geo, r_dirs, jr, wr, bi, bt, tally, s_lo, s_hi, log_s0, s_scale, one_blur_spread,
                 Xt.T)
    beta = np.empty(p)
    resid = np.empty(m)
    rss = _least_squares_t(Xt, vals[:m], p, beta, resid)
    if rss < 0:
        return False
    mean = 0.0
    for i in range(m):
        mean += vals[i]
    mean /= m
    ss = 0.0
    for i in range(m):
        ss += (vals[i] - mean) ** 2
    out[0] = 1.0 - rss / ss if ss > 0 else 0.0
    out[1] = beta[0]
    out[2] = beta[3]
    return True


# Chebyshev coefficients of the exponentially scaled Bessel function I0(x) e^-x (Cephes math
# library, S. L. Moshier, i0.c): on [0, 8] in the variable x/2 - 2, on (8, inf) times sqrt(x) in
# 32/x - 2.
_I0E_A = np.array([
    -4.4153416464793395e-18, 3.3307945188222384e-17, -2.431279846547955e-16, 1.715391285555133e-15,
    -1.1685332877993451e-14, 7.676185498604936e-14, -4.856446783111929e-13, 2.95505266312964e-12,
    -1.726826291441556e-11, 9.675809035373237e-11, -5.189795601635263e-10, 2.6598237246823866e-09,
    -1.300025009986248e-08, 6.046995022541919e-08, -2.670793853940612e-07, 1.1173875391201037e-06,
    -4.4167383584587505e-06, 1.6448448070728896e-05, -5.754195010082104e-05, 0.00018850288509584165,
    -0.0005763755745385824, 0.0016394756169413357, -0.004324309995050576, 0.010546460394594998,
    -0.02373741480589947, 0.04930528423967071, -0.09490109704804764, 0.17162090152220877,
    -0.3046826723431984, 0.6767952744094761])
_I0E_B = np.array([
    -7.233180487874754e-18, -4.830504485944182e-18, 4.46562142029676e-17, 3.461222867697461e-17,
    -2.8276239805165836e-16, -3.425485619677219e-16, 1.7725601330565263e-15, 3.8116806693526224e-15,
    -9.554846698828307e-15, -4.150569347287222e-14, 1.54008621752141e-14, 3.8527783827421426e-13,
    7.180124451383666e-13, -1.7941785315068062e-12, -1.3215811840447713e-11, -3.1499165279632416e-11,
    1.1889147107846439e-11, 4.94060238822497e-10, 3.3962320257083865e-09, 2.266668990498178e-08,
    2.0489185894690638e-07, 2.8913705208347567e-06, 6.889758346916825e-05, 0.0033691164782556943,
    0.8044904110141088])


@njit(cache=True, fastmath=False, nogil=True)
def _chebyshev(x, coefficients):
    b0 = coefficients[0]
    b1 = 0.0
    b2 = 0.0
    for i in range(1, coefficients.shape[0]):
        b2 = b1
        b1 = b0
        b0 = x * b1 - b2 + coefficients[i]
    return 0.5 * (b0 - b2)


@njit(cache=True, fastmath=False, nogil=True)
def _i0e(x):
    """I0(x) e^-x for x >= 0: Cephes' series below 30, and beyond, the first four terms of the
    asymptotic expansion (relative error under 2e-7, the decoder's tables since they were made)."""
    if x <= 8.0:
        return _chebyshev(x / 2.0 - 2.0, _I0E_A)
    if x < 30.0:
        return _chebyshev(32.0 / x - 2.0, _I0E_B) / math.sqrt(x)
    return (1.0 + 1.0 / (8.0 * x) + 9.0 / (128.0 * x * x) + 225.0 / (3072.0 * x * x * x)) / math.sqrt(2.0 * math.pi * x)


@njit(cache=True, fastmath=False, nogil=True)
def blur_table(rho_out, r_src, dr, s_grid, src, out):
    """Fill ``out`` (S, R, C) with the radial profiles ``src`` (n_src, C), sampled at the cell
    centres ``r_src`` (width ``dr``), blurred by an isotropic Gaussian of each width in
    ``s_grid`` and sampled at ``rho_out``: ``out[i, r] = sum_j k_ij(r, r_j) src[j] / sum_j
    k_ij(r, r_j)`` with the radial kernel ``k = r'/s^2 exp(-(r - r')^2 / 2s^2) I0e(r r'/s^2) dr``.

    Every sum runs in one fixed order (a compiled loop, not a threaded BLAS product), so the
    table, and every reading made with it, is the same whatever the machine's thread count.
    Kernel weights further than 12 widths from the row's radius, below e^-72 of its peak, are
    skipped (they change no sum by as much as its last bit's 1e-12th).
    """
    n_s = s_grid.shape[0]
    n_r = rho_out.shape[0]
    n_src, n_c = src.shape
    row = np.empty(n_src)
    for i in range(n_s):
        s = s_grid[i]
        inv_s2 = 1.0 / (s * s)
        reach = 12.0 * s
        for r in range(n_r):
            rr = rho_out[r]
            total = 0.0
            for j in range(n_src):
                rp = r_src[j]
                d = rr - rp
                if abs(d) > reach:
                    row[j] = 0.0
                    continue
                w = rp * inv_s2 * math.exp(-(d * d) * 0.5 * inv_s2) * _i0e(rr * rp * inv_s2) * dr
                row[j] = w
                total += w
            for c in range(n_c):
                acc = 0.0
                for j in range(n_src):
                    acc += row[j] * src[j, c]
                out[i, r, c] = acc / total
