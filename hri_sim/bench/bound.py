"""How many bits an ideal reader could vouch on the tags bench's frames: the decoder's yardstick.

The bench's camera chain (:mod:`hri_sim.bench.photos`) is linear in a Fourier tag's payload bits
until it adds noise: the card's reflectance is the grey code region plus each "on" bit's
harmonic, and gain and blur are linear. So on the frame of trial *j* at footprint *f* (the same
scene as :func:`hri_sim.bench.tags.measure_tags`) the noise-free image of every payload is known
exactly, by rendering each bit's harmonic alone through the same pose, gain and blur. The ideal
reader works on the decoder's window (pixels within 1.3 disc radii of the true centre) and on the
frame's real noise (the degraded frame minus the noise-free one: sensor noise, 8-bit rounding,
JPEG). It scores every payload by its residual, takes the most likely one and vouches its bits
MSB first with the decoder's rule (:func:`hri_sim.tags.decode.fit_tag`): bit *k* when every
payload that differs there is less likely by ``llr_vouch + (n - 1) ln 2`` (here *n* is the whole
payload) and the two lie ``2 z_vouch`` noise units apart, at the true noise level.

Two readers are measured:

* **known**: the pose, blur, gain, offset and background are known; only the bits are not.
* **nuisance**: the offset, a plane, the contrast, the centre, the scale, the tilt, its axis and
  the blur are unknown too, linearised at the truth (their derivatives, by rendering, are
  projected out of the pixels and of every payload's image).

Neither is a decoder (both know the truth's neighbourhood), so what they read bounds what the
pixels hold for this family, up to the linearisation. Run ``python -m hri_sim.bench.bound``.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hri_sim.bench import photos
from hri_sim.bench.tags import (
    _SCENE_HALF_EXTENT,
    PlanarMarker,
    _check_count,
    _check_footprints,
    _scene_rng,
    _value_rng,
)
from hri_sim.tags import DEFAULT_FAMILY, TagFamily
from hri_sim.tags.printing import card_half_side

__all__ = ["BoundRow", "format_bound_table", "reading_bound"]

#: Footprints (px) the bound is measured at by default.
BOUND_FOOTPRINTS = (8, 12, 16, 20, 24, 32)
# The decoder's window, in disc radii.
_WINDOW = 1.3


@dataclass(frozen=True)
class BoundRow:
    """Mean bits vouched at one footprint by the two ideal readers, and their wrong bits."""

    footprint: float
    known: float
    nuisance: float
    wrong_known: int
    wrong_nuisance: int
    noise: float  # median noise sd on the window, grey levels


def _vouched(rss: np.ndarray, codes_bits: np.ndarray, truth: np.ndarray, noise: float, threshold: float,
             z_vouch: float) -> tuple[int, int]:
    """Bits vouched and wrong bits of the most likely payload (residuals ``rss``)."""
    ml = int(np.argmin(rss))
    n = codes_bits.shape[1]
    read = wrong = 0
    for k in range(n):
        rival = float(rss[codes_bits[:, k] != codes_bits[ml, k]].min())
        llr = (rival - float(rss[ml])) / (2.0 * noise ** 2)
        if not (llr >= threshold and math.sqrt(max(llr, 0.0) / 2.0) >= z_vouch):
            break
        read += 1
        wrong += int(codes_bits[ml, k] != truth[k])
    return read, wrong


def _frame_bound(scene, value: int, fp: float, family: TagFamily, codes_bits: np.ndarray, threshold: float,
                 z_vouch: float) -> tuple[float, dict]:
    """The window's noise sd and, per reader, ``(bits vouched, wrong bits)`` on one frame."""
    n = family.payload_bits
    ss = photos.supersampling(fp)

    def render(sc, v):
        m = PlanarMarker("fourier", v, family=family)
        return photos.render_scene(sc, m.intensity, m.half_extent, ss=ss)

    cx, cy = scene.center
    r = int(0.75 * fp) + 3
    y0, y1 = max(int(cy) - r, 0), min(int(cy) + r, photos.FRAME_HEIGHT)
    x0, x1 = max(int(cx) - r, 0), min(int(cx) + r, photos.FRAME_WIDTH)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    window = (np.hypot(xx + 0.5 - cx, yy + 0.5 - cy) < _WINDOW * fp / 2).ravel()

    def crop(img):
        return img[y0:y1, x0:x1].ravel()[window]

    full = render(scene, value)
    base = render(scene, 0)
    # Each bit's harmonic alone, through the chain's gain and blur.
    D = np.array([crop(photos.optics_blur((render(scene, 1 << (n - 1 - k)) - base) * scene.gain)) for k in range(n)]).T
    clean = photos.optics_blur(full * scene.gain + scene.offset)
    noise_px = crop(photos.degrade(full, scene).astype(float) - clean)
    noise = float(np.std(noise_px))
    gained = full * scene.gain

    def derivative(**step):
        pair = []
        for sign in (1.0, -1.0):
            kw = {k: (tuple(np.add(getattr(scene, k), np.multiply(v, sign))) if isinstance(v, tuple)
                      else getattr(scene, k) + sign * v) for k, v in step.items()}
            pair.append(photos.optics_blur(render(dataclasses.replace(scene, **kw), value) * scene.gain))
        return crop((pair[0] - pair[1]) / 2.0)

    nuisance = np.column_stack([
        np.ones(int(window.sum())), (xx - cx).ravel()[window], (yy - cy).ravel()[window], crop(photos.optics_blur(gained)),
        derivative(center=(0.05, 0.0)), derivative(center=(0.0, 0.05)), derivative(footprint=0.02 * fp),
        derivative(tilt=0.02), derivative(tilt_axis=0.02),
        crop((photos.optics_blur(gained, photos.BLUR_SIGMA * 1.02) - photos.optics_blur(gained, photos.BLUR_SIGMA / 1.02)) / 2.0),
    ])
    q, _ = np.linalg.qr(nuisance)
    truth = codes_bits[value]
    diff = (codes_bits - truth).T  # each payload's bits minus the truth's, (n, 2**n)
    results = {}
    for name, (Dm, e) in (("known", (D, noise_px)),
                          ("nuisance", (D - q @ (q.T @ D), noise_px - q @ (q.T @ noise_px)))):
        resid = e[:, None] - Dm @ diff  # payload c's residual: the noise less its image's difference
        results[name] = _vouched((resid ** 2).sum(axis=0), codes_bits, truth, noise, threshold, z_vouch)
    return noise, results


def reading_bound(*, seed: int = 0, trials: int = 40, footprints: Sequence[float] = BOUND_FOOTPRINTS,
                  family: TagFamily = DEFAULT_FAMILY, llr_vouch: float = 9.0, z_vouch: float = 2.5) -> list[BoundRow]:
    """Bits the two ideal readers of the module docstring vouch on the bench's frames.

    Parameters
    ----------
    seed, trials, footprints
        As in :func:`hri_sim.bench.tags.measure_tags` (the same scenes and values).
    family : TagFamily
    llr_vouch, z_vouch : float
        The decoder's vouching thresholds (:class:`hri_sim.tags.DetectorOptions`).
    """
    fps = _check_footprints(footprints)
    trials = _check_count("trials", trials)
    n = family.payload_bits
    if n > 12:
        raise ValueError(f"family: the bound scores every payload, so at most 12 payload bits, got {n}")
    codes = np.arange(1 << n)
    codes_bits = ((codes[:, None] >> (n - 1 - np.arange(n))) & 1).astype(float)
    threshold = llr_vouch + (n - 1) * math.log(2.0)
    reach = max(_SCENE_HALF_EXTENT, card_half_side(family) / 2.0)
    rows = []
    for fp in fps:
        read = {"known": [], "nuisance": []}
        wrong = {"known": 0, "nuisance": 0}
        noises = []
        for j in range(trials):
            scene = photos.random_scene(_scene_rng(seed, fp, j), fp, half_extent=reach, max_tilt=photos.MAX_TILT)
            value = int(_value_rng(seed, "fourier", fp, j).integers(1 << n))
            noise, results = _frame_bound(scene, value, float(fp), family, codes_bits, threshold, z_vouch)
            noises.append(noise)
            for name, (k_read, k_wrong) in results.items():
                read[name].append(k_read)
                wrong[name] += k_wrong
        rows.append(BoundRow(footprint=float(fp), known=float(np.mean(read["known"])),
                             nuisance=float(np.mean(read["nuisance"])), wrong_known=wrong["known"],
                             wrong_nuisance=wrong["nuisance"], noise=float(np.median(noises))))
    return rows


def format_bound_table(rows: Sequence[BoundRow]) -> str:
    """A Markdown table of :func:`reading_bound`'s rows."""
    head = "| footprint px | " + " | ".join(f"{r.footprint:g}" for r in rows) + " |"
    sep = "|---|" + "---:|" * len(rows)

    def line(name, vals):
        return f"| {name} | " + " | ".join(vals) + " |"

    return "\n".join([
        head, sep,
        line("ideal reader, geometry known: mean bits", [f"{r.known:.2f}" for r in rows]),
        line("ideal reader, geometry linearised: mean bits", [f"{r.nuisance:.2f}" for r in rows]),
        line("wrong bits (known / linearised)", [f"{r.wrong_known} / {r.wrong_nuisance}" for r in rows]),
        line("noise sd on the window, grey levels", [f"{r.noise:.2f}" for r in rows]),
    ])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hri_sim.bench.bound", description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--trials", type=int, default=40)
    args = parser.parse_args(argv)
    print(format_bound_table(reading_bound(seed=args.seed, trials=args.trials)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
