"""Pictures of a reading: detections drawn on a frame, and the paper's decode figure.

:func:`draw_detections` draws what a :class:`~hri_sim.tags.TagDetection` says on a frame (the
fitted ellipse, a centre cross, the vouched bits and the value once complete) with OpenCV; it is
cheap and returns a new array, so a video overlay can call it on every frame.

:func:`plot_reading` is the analogue of Figs. 7 and 8 of Sattar et al. (CRV 2007) in one PNG:
the frame with its detections, a zoomed crop of one tag, its radial profile, and its amplitude
spectrum with every bit's frequency marked. Where the paper plots the pixels along one line
through the centre and its FFT, the profile here is the average over every angle of the rectified
ellipse (sub-pixel radii, far less noise), and the marked amplitudes are the detector's own joint
fit of every payload harmonic (:attr:`TagDetection.spectrum`, in units of the family's bit
amplitude: about 1 for an "on" bit, 0 for "off"; ``nan`` where the blur left no signal). No
dense FFT of the profile is drawn: the payload frequencies are about half a cycle per
code-region radius apart while a transform over that radius resolves about one cycle, and the
family's harmonics are radial (Bessel) functions rather than sinusoids of a ray, so such a curve
smears neighbouring bits together and would contradict the joint fit that separates them.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from hri_sim.tags.detection import TagDetection
from hri_sim.tags.family import DEFAULT_FAMILY, TagFamily

__all__ = ["check_plot_path", "draw_detections", "plot_reading", "put_outlined_text", "radial_profile", "COLOURS"]

#: RGB colours of a detection: every bit read, some bits read, none read.
COLOURS = {"value": (40, 200, 60), "partial": (255, 190, 0), "none": (255, 60, 60)}
# Colours in the spectrum plot: vouched 1, vouched 0, not vouched.
_BIT_ON, _BIT_OFF, _BIT_UNREAD = "#1a9850", "#2166ac", "#999999"


def _as_uint8_image(image, name: str = "image") -> np.ndarray:
    """``image`` as (H, W) or (H, W, 3) uint8 (the layouts the detector takes: grey, (H, W, 1), RGB,
    RGBA), or a ValueError naming what it was."""
    arr = np.asarray(image)
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (1, 3, 4)) or min(arr.shape[:2]) < 1:
        raise ValueError(f'Parameter "{name}" must be (H, W) grey, (H, W, 1), (H, W, 3) RGB or (H, W, 4) RGBA, '
                         f"got shape {arr.shape}")
    if arr.ndim == 3:
        arr = arr[..., 0] if arr.shape[2] == 1 else arr[..., :3]
    if arr.dtype == np.uint8:
        return arr
    if np.issubdtype(arr.dtype, np.floating):
        if not np.isfinite(arr).all() or arr.min() < 0.0 or arr.max() > 1.0:
            outside = int(np.count_nonzero(~((arr >= 0.0) & (arr <= 1.0))))
            raise ValueError(f'Parameter "{name}" as float must be in [0, 1], got range '
                             f"[{float(np.nanmin(arr))!r}, {float(np.nanmax(arr))!r}] ({outside} of {arr.size} "
                             "values outside it or not finite)")
        return np.round(arr * 255.0).astype(np.uint8)
    raise ValueError(f'Parameter "{name}" must be uint8 or float in [0, 1], got dtype {arr.dtype}')


def _check_detections(detections) -> list[TagDetection]:
    dets = list(detections)
    for i, d in enumerate(dets):
        if not isinstance(d, TagDetection):
            raise ValueError(f"detections[{i}] must be a TagDetection, got {type(d).__name__}")
    return dets


def _axes_of(d: TagDetection) -> tuple[float, float]:
    a, b = d.axes
    return (float(a), float(b)) if a > 0 and b > 0 else (float(d.radius), float(d.radius))


def _status(d: TagDetection) -> str:
    return "value" if d.value is not None else ("partial" if d.bits else "none")


def _caption(d: TagDetection) -> str:
    if d.value is not None:
        return f"{d.value} [{d.bits}]"
    return d.bits if d.bits else "-"


def draw_detections(image_rgb: np.ndarray, detections: Sequence[TagDetection]) -> np.ndarray:
    """Draw each detection's ellipse, centre and reading onto a copy of the frame.

    Parameters
    ----------
    image_rgb : (H, W, 3) or (H, W) array
        uint8, or float in [0, 1]; grey frames are drawn on in colour.
    detections : sequence of TagDetection

    Returns
    -------
    (H, W, 3) uint8
        A new array; the input is not modified. Colours (:data:`COLOURS`): green when the full
        value is read, amber for a partial prefix, red for a disc with no bit read. The caption
        is the value and bits (``"210 [11010010]"``), the prefix (``"110"``) or ``"-"``.

    Examples
    --------
    >>> out = draw_detections(np.zeros((40, 40), np.uint8), [])
    >>> out.shape, out.dtype
    ((40, 40, 3), dtype('uint8'))
    """
    img = _as_uint8_image(image_rgb, "image_rgb")
    out = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB) if img.ndim == 2 else img.copy()
    out = np.ascontiguousarray(out)
    h, w = out.shape[:2]
    shift = 4  # sub-pixel drawing: coordinates in 1/16 px
    k = 1 << shift
    for d in _check_detections(detections):
        colour = COLOURS[_status(d)]
        a, b = _axes_of(d)
        # Detections put pixel centres at half-integers, OpenCV at integers.
        cx, cy = d.center[0] - 0.5, d.center[1] - 0.5
        thick = 2 if a > 30 else 1
        cv2.ellipse(out, (int(round(cx * k)), int(round(cy * k))), (max(int(round(a * k)), 1), max(int(round(b * k)), 1)),
                    math.degrees(d.angle), 0, 360, colour, thick, cv2.LINE_AA, shift)
        arm = max(3.0, 0.35 * b)
        for dx, dy in ((arm, 0.0), (0.0, arm)):
            cv2.line(out, (int(round((cx - dx) * k)), int(round((cy - dy) * k))),
                     (int(round((cx + dx) * k)), int(round((cy + dy) * k))), colour, 1, cv2.LINE_AA, shift)
        text = _caption(d)
        scale = 0.4 if a < 40 else 0.55
        (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
        tx = int(round(min(max(cx - tw / 2, 1), max(w - tw - 1, 1))))
        ty = int(round(cy - max(a, b) - 4))
        if ty - th < 1:  # no room above the disc: write below it
            ty = int(round(cy + max(a, b) + th + 4))
        ty = min(max(ty, th + 1), h - 2)
        put_outlined_text(out, text, (tx, ty), scale, colour)
    return out


def put_outlined_text(image: np.ndarray, text: str, origin: tuple[int, int], scale: float,
                      colour=(255, 255, 255), *, font: int = cv2.FONT_HERSHEY_SIMPLEX) -> None:
    """Write ``text`` on ``image`` (``(H, W, 3)`` uint8, in place) in ``colour`` with a dark
    one-pixel outline round every stroke, legible on any background.

    The outline is the text's own anti-aliased mask, dilated. (Drawing it as the same text with
    a thicker stroke does not work: OpenCV advances each glyph by the stroke's thickness, so the
    thick line runs ahead of the thin one, by 9 px over 24 characters at scale 0.35, and leaves
    dark ghosts of the last letters.) ``origin`` is the baseline's left end, as for
    ``cv2.putText``; what falls outside the image is clipped.

    Examples
    --------
    >>> img = np.full((20, 60, 3), 128, np.uint8)
    >>> put_outlined_text(img, "t 6.0 s", (2, 14), 0.4)
    >>> int(img.max()), int(img.min())   # white strokes, black outline
    (255, 0)
    """
    if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3):
        raise ValueError(f"put_outlined_text: image must be an (H, W, 3) uint8 array, got "
                         f"{getattr(image, 'shape', type(image).__name__)} {getattr(image, 'dtype', '')}".rstrip())
    (tw, th), base = cv2.getTextSize(text, font, scale, 1)
    x, y = int(origin[0]), int(origin[1])
    h, w = image.shape[:2]
    pad = 2
    x0, y0 = max(x - pad, 0), max(y - th - pad, 0)
    x1, y1 = min(x + tw + pad, w), min(y + base + pad, h)
    if x1 <= x0 or y1 <= y0:
        return
    mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.putText(mask, text, (x - x0, y - y0), font, scale, 255, 1, cv2.LINE_AA)
    halo = cv2.dilate(mask, np.ones((3, 3), np.uint8))
    roi = image[y0:y1, x0:x1].astype(np.float32)
    dark = halo[..., None] / np.float32(255)
    ink = mask[..., None] / np.float32(255)
    roi = roi * (1 - dark)
    roi = roi * (1 - ink) + np.asarray(colour, np.float32) * ink
    image[y0:y1, x0:x1] = np.clip(roi + 0.5, 0, 255).astype(np.uint8)


def check_plot_path(path) -> Path:
    """``path`` as a Path, if it can take :func:`plot_reading`'s figure: a ``.png`` file in a
    folder that exists (ValueError or FileNotFoundError otherwise). Commands call it before they
    read a video, so a bad ``--plot`` fails at once."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"path {str(path)!r}: suffix {path.suffix or '(none)'!r} is not supported; use .png")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"directory {str(path.parent)!r} for {str(path)!r} does not exist")
    return path


def radial_profile(gray: np.ndarray, detection: TagDetection, *, rho_max: float = 1.5,
                   bin_px: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean intensity against normalised radius, averaged over every angle of the rectified ellipse.

    Parameters
    ----------
    gray : (H, W) float
        Intensities in [0, 1].
    detection : TagDetection
        Supplies centre, axes and angle (a circle of ``radius`` when axes are unset).
    rho_max : float, keyword-only
        Outer normalised radius ``r / R`` of the profile.
    bin_px : float, keyword-only
        Bin width in pixels along the major axis (sub-pixel bins are fine: pixels at every
        angle fall at different radii).

    Returns
    -------
    rho, mean, std, count : (n,) arrays
        Bin centres, mean and standard deviation of the pixels in each bin, and their number;
        empty bins are left out.
    """
    a, b = _axes_of(detection)
    cx, cy = detection.center
    h, w = gray.shape
    reach = a * rho_max + 1.0
    x0, x1 = max(int(math.floor(cx - reach)), 0), min(int(math.ceil(cx + reach)), w)
    y0, y1 = max(int(math.floor(cy - reach)), 0), min(int(math.ceil(cy + reach)), h)
    if x1 <= x0 or y1 <= y0:
        e = np.zeros(0)
        return e, e, e, e
    ys, xs = np.mgrid[y0:y1, x0:x1]
    dx, dy = xs + 0.5 - cx, ys + 0.5 - cy
    c, s = math.cos(detection.angle), math.sin(detection.angle)
    rho = np.hypot((dx * c + dy * s) / a, (-dx * s + dy * c) / b).ravel()
    val = gray[y0:y1, x0:x1].ravel()
    sel = rho < rho_max
    n_bins = max(int(math.ceil(rho_max * a / bin_px)), 4)
    idx = np.minimum((rho[sel] / rho_max * n_bins).astype(int), n_bins - 1)
    cnt = np.bincount(idx, minlength=n_bins).astype(float)
    s1 = np.bincount(idx, val[sel], minlength=n_bins)
    s2 = np.bincount(idx, val[sel] ** 2, minlength=n_bins)
    ok = cnt > 0
    mean = s1[ok] / cnt[ok]
    std = np.sqrt(np.maximum(s2[ok] / cnt[ok] - mean ** 2, 0.0))
    centres = (np.arange(n_bins) + 0.5) / n_bins * rho_max
    return centres[ok], mean, std, cnt[ok]


def plot_reading(image, detections: Sequence[TagDetection], path: str | Path, *,
                 family: TagFamily = DEFAULT_FAMILY, profile: tuple[np.ndarray, np.ndarray] | None = None,
                 index: int | None = None, title: str | None = None) -> None:
    """Write the decode figure of one frame (Sattar et al., Figs. 7/8) as a PNG.

    Panels: the frame with every detection drawn (:func:`draw_detections`) and a box around the
    examined one; a zoomed crop of that tag; its radial profile (mean intensity against
    ``rho = r / R`` with the pixels' spread, rim and code-region edges marked, and the ideal
    profile of the read value when it is complete); and its amplitude spectrum: the detector's
    fitted amplitude of each payload frequency with one standard deviation, a vertical line at
    each bit's frequency coloured by its reading (green = vouched 1, blue = vouched 0, grey =
    not vouched); a cross at 0 marks a frequency the detector could not resolve.

    Parameters
    ----------
    image : (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) array
        The frame, uint8 or float in [0, 1].
    detections : sequence of TagDetection
        What the detector returned for it (may be empty: the figure then says so).
    path : str or Path
        Output file; must end in ``.png``.
    family : TagFamily, keyword-only
        The family the detections belong to (bit frequencies, rim, amplitude).
    profile : (rho, intensity) arrays, optional, keyword-only
        A radial profile to plot instead of the one measured here (intensity in [0, 1]).
    index : int, optional, keyword-only
        Which detection to examine; default the one with the most vouched bits (then the largest).
    title : str, optional, keyword-only
        Figure title.
    """
    path = check_plot_path(path)
    img = _as_uint8_image(image)
    dets = _check_detections(detections)
    if index is not None and not (isinstance(index, (int, np.integer)) and not isinstance(index, (bool, np.bool_))
                                  and 0 <= index < len(dets)):
        raise ValueError(f"index must be an int in [0, {len(dets)}) for {len(dets)} detections, got {index!r}")
    if profile is not None:
        prho, pval = (np.asarray(p, float) for p in profile)
        if prho.ndim != 1 or prho.shape != pval.shape or len(prho) < 2:
            raise ValueError(f"profile must be two 1-D arrays of equal length >= 2, got shapes "
                             f"{prho.shape} and {pval.shape}")
    gray = (cv2.cvtColor(img, cv2.COLOR_RGB2GRAY) if img.ndim == 3 else img).astype(np.float64) / 255.0
    if dets and index is None:
        index = max(range(len(dets)), key=lambda i: (dets[i].n_bits, dets[i].radius))

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse as EllipsePatch
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(12.0, 8.5), dpi=100)
    FigureCanvasAgg(fig)  # Agg: no display, no global pyplot state
    ax_frame = fig.add_subplot(2, 2, 1)
    ax_crop = fig.add_subplot(2, 2, 2)
    ax_prof = fig.add_subplot(2, 2, 3)
    ax_spec = fig.add_subplot(2, 2, 4)
    if title:
        fig.suptitle(title)
    drawn = draw_detections(img, dets)
    ax_frame.imshow(drawn, interpolation="nearest")
    ax_frame.set_title(f"frame: {len(dets)} detection{'s' if len(dets) != 1 else ''}")
    ax_frame.set_axis_off()
    if index is None:
        for ax in (ax_crop, ax_prof, ax_spec):
            ax.text(0.5, 0.5, "no tag detected", ha="center", va="center", transform=ax.transAxes)
            ax.set_axis_off()
        fig.savefig(path, format="png")
        return
    d = dets[index]
    a, b = _axes_of(d)
    cx, cy = d.center
    half = max(1.6 * a, 6.0)
    # Pixel (i, j) covers [j, j+1) x [i, i+1): imshow's extent puts the crop in frame coordinates.
    x0, x1 = max(int(math.floor(cx - half)), 0), min(int(math.ceil(cx + half)), gray.shape[1])
    y0, y1 = max(int(math.floor(cy - half)), 0), min(int(math.ceil(cy + half)), gray.shape[0])
    ax_frame.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0, y1 - y0, fill=False, edgecolor="white", lw=1.0))
    ax_crop.imshow(gray[y0:y1, x0:x1], cmap="gray", vmin=0, vmax=1, interpolation="nearest",
                   extent=(x0, x1, y1, y0))
    ax_crop.add_patch(EllipsePatch((cx, cy), 2 * a, 2 * b, angle=math.degrees(d.angle), fill=False,
                                   edgecolor=np.array(COLOURS[_status(d)]) / 255, lw=1.2))
    ax_crop.add_patch(EllipsePatch((cx, cy), 2 * a * family.rim_inner, 2 * b * family.rim_inner,
                                   angle=math.degrees(d.angle), fill=False, edgecolor="white", lw=0.6, ls="--"))
    ax_crop.plot([cx], [cy], "+", color="white", ms=8)
    ax_crop.set_title(f"tag #{index}: centre ({cx:.1f}, {cy:.1f}) px, axes {a:.1f} x {b:.1f} px, "
                      f"reads {_caption(d)}", fontsize=9)
    ax_crop.set_xlabel("x (px)")
    ax_crop.set_ylabel("y (px)")

    rho, mean, std, cnt = radial_profile(gray, d)
    if profile is not None:
        ax_prof.plot(prho, pval, ".-", color="k", ms=3, lw=0.8, label="profile")
    elif len(rho):
        ax_prof.fill_between(rho, mean - std, mean + std, color="0.8", label="spread over angle (1 sd)")
        ax_prof.plot(rho, mean, ".-", color="k", ms=3, lw=0.8, label="mean over angle")
    if d.value is not None and len(rho):
        rim = (rho > family.rim_inner + 0.06) & (rho < 0.94)
        sur = (rho > 1.1) & (rho < 1.45)
        if rim.any() and sur.any():
            black, grey = float(np.median(mean[rim])), float(np.median(mean[sur]))
            rr = np.linspace(0, 1.5, 600)
            ideal = black + (grey - black) * family.profile(d.value, rr) / family.grey
            ax_prof.plot(rr, ideal, color=_BIT_ON, lw=0.8, alpha=0.8, label=f"ideal profile of {d.value}")
    for edge, name in ((family.rim_inner, "rim"), (1.0, "edge")):
        ax_prof.axvline(edge, color="0.5", lw=0.6, ls=":")
        ax_prof.text(edge, 1.0, f" {name}", transform=ax_prof.get_xaxis_transform(), va="top", fontsize=8, color="0.4")
    ax_prof.set_xlim(0, 1.5)
    ax_prof.set_xlabel("normalised radius r / R (rectified ellipse)")
    ax_prof.set_ylabel("intensity")
    ax_prof.set_title("radial profile")
    ax_prof.legend(fontsize=8, loc="lower left")

    freqs = family.frequencies
    spec = np.asarray(d.spectrum, float) if len(d.spectrum) == family.payload_bits else np.full(len(freqs), np.nan)
    sstd = np.asarray(d.spectrum_std, float) if len(d.spectrum_std) == family.payload_bits else np.full(len(freqs), np.nan)
    top, bottom = 1.5, -0.3
    for k, fk in enumerate(freqs):
        if k < d.n_bits:
            colour = _BIT_ON if d.bits[k] == "1" else _BIT_OFF
            label = f"f{k + 1}={d.bits[k]}"
            ls = "-"
        else:
            colour, label, ls = _BIT_UNREAD, f"f{k + 1}", "--"
        ax_spec.axvline(fk, color=colour, lw=1.0, ls=ls, alpha=0.8)
        ax_spec.text(fk, 1.0, label, transform=ax_spec.get_xaxis_transform(), rotation=90, va="top",
                     ha="right", fontsize=8, color=colour)
        if np.isfinite(spec[k]):
            ax_spec.errorbar([fk], [spec[k]], yerr=[sstd[k]] if np.isfinite(sstd[k]) else None, fmt="o",
                             color=colour, ms=5, capsize=3)
            err = sstd[k] if np.isfinite(sstd[k]) else 0.0
            top = max(top, spec[k] + err + 0.2)
            bottom = min(bottom, spec[k] - err - 0.15)
        else:
            ax_spec.plot([fk], [0.0], "x", color=_BIT_UNREAD, ms=6)
    ax_spec.axhline(0.5, color="0.3", lw=0.6, ls=":")
    ax_spec.axhline(1.0, color="0.7", lw=0.5)
    ax_spec.set_ylim(max(bottom, -3.0), min(top, 4.0))
    ax_spec.set_xlim(0, float(freqs.max()) + 1.5)
    ax_spec.set_xlabel("frequency (cycles per code-region radius)")
    ax_spec.set_ylabel("amplitude (units of one bit)")
    read = f"{d.n_bits} of {family.payload_bits} bits vouched"
    ax_spec.set_title(f"amplitude spectrum (joint fit): {read}; x = unresolvable", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, format="png")
