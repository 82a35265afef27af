"""Underwater image formation: what the robot's camera makes of a clean render and its depth.

Per pixel and colour channel ``c`` the revised model of Akkaynak & Treibitz ("A Revised
Underwater Image Formation Model", CVPR 2018) is applied to the rendered radiance ``J`` at range
``d`` (metres along the viewing ray)::

    I_c = J_c * exp(-beta_D_c * d) + B_inf_c * (1 - exp(-beta_B_c * d))

with ``beta_D``, ``beta_B``, ``B_inf`` from a :class:`~hri_sim.water.presets.WaterPreset`.
MuJoCo shades texture values linearly and writes no display gamma, so rendered values are taken
as linear radiance. The optics then blur (optional defocus and motion blur) and the sensor adds
noise with a read-noise floor and a shot-noise part whose variance grows with the signal, before
the frame is quantised to 8 bits. The noise comes from a seeded generator: the same seed gives
the same frames.

Everything runs through OpenCV's vectorised arithmetic, because this model runs on every camera
frame of every episode (budget: a few ms at 640x480), on strips of rows small enough for the CPU's
cache (a strip goes from range to 8 bits before the next one starts). The noise is drawn with one
uniformly random byte per pixel and channel, mapped through the 256 equiprobable quantiles of the
normal distribution (rescaled to unit variance) and scaled by the noise level of the pixel's
clean 8-bit value, all in one precomputed 65536-entry table: the same distribution to within
8-bit quantisation (the clean value is rounded before the noise is added, which adds 1/12 level^2
of variance), at a tenth of the cost of sampling normals and taking square roots.
"""
from __future__ import annotations

import math
from statistics import NormalDist

import cv2
import numpy as np

from hri_sim._checks import check_count, check_number, is_finite_real
from hri_sim.water.presets import WaterPreset, water_preset

__all__ = ["WaterImageModel", "form_image"]

# Exponents are clamped here: exp(-30) ~ 1e-13 is zero at 8 bits, and OpenCV's exp takes a slow
# path (about 20 times slower) when its results underflow to denormals.
_MIN_EXPONENT = -30.0


def _gauss_lut() -> np.ndarray:
    q = np.array([NormalDist().inv_cdf((k + 0.5) / 256) for k in range(256)], np.float64)
    q /= q.std()
    return q.astype(np.float32)


_GAUSS_LUT = _gauss_lut()


def _check_inputs(image: np.ndarray, range_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    image = np.asarray(image)
    range_m = np.asarray(range_m)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f'Parameter "image" must be an (H, W, 3) uint8 RGB array, got shape '
                         f"{image.shape} dtype {image.dtype}")
    if image.shape[0] == 0 or image.shape[1] == 0:
        raise ValueError(f'Parameter "image" must not be empty, got shape {image.shape}')
    if range_m.shape != image.shape[:2]:
        raise ValueError(f'Parameter "range_m" must have shape {image.shape[:2]} (the image\'s H, W), '
                         f"got {range_m.shape}")
    if range_m.dtype.kind not in "iuf":  # a string would fail in float(), a complex number lose its imaginary part
        raise ValueError(f'Parameter "range_m" must be a real (integer or float) array of metres, got dtype '
                         f"{range_m.dtype}")
    n_nan = int(np.isnan(range_m).sum()) if range_m.dtype.kind == "f" else 0
    negative = range_m < 0
    n_neg = int(negative.sum())
    if n_nan or n_neg:
        found = ([f"{n_neg} negative (the least {float(range_m[negative].min()):g})"] if n_neg else []) + \
            ([f"{n_nan} NaN"] if n_nan else [])
        raise ValueError(f'Parameter "range_m" must be >= 0 metres (+inf where no surface is seen), got '
                         f"{' and '.join(found)} of its {range_m.size} values")
    # Ranges beyond float32's are +inf, as far as the water is concerned (no surface seen).
    with np.errstate(over="ignore"):
        d = np.ascontiguousarray(range_m, dtype=np.float32)
    return np.ascontiguousarray(image), d


#: Largest value of each camera degradation (grey levels, a factor, px, px), the same for the
#: model and for a world (:class:`hri_sim.world.WorldConfig` takes its ranges from here).
DEGRADATION_MAX = {"noise_sigma": 50.0, "shot_noise": 5.0, "defocus_px": 20.0, "motion_blur_px": 50.0}

#: Pixels per strip of rows: the frame is processed strip by strip so that a strip's float
#: buffers stay in the CPU's cache between the dozen passes over it; at 640x480 whole-frame
#: passes go to main memory and cost about twice as much.
_STRIP_PIXELS = 49152

# Bit generators whose raw output is 64 uniformly random bits (MT19937's is 32 bits): for them
# ``random_raw(n // 8)`` gives exactly the bytes ``Generator.bytes(n)`` would, twice as fast.
_RAW64_BIT_GENERATORS = (np.random.PCG64, np.random.PCG64DXSM, np.random.Philox, np.random.SFC64)


class _Constants:
    """Per-channel constants of one preset, as OpenCV scalars: 4-tuples, since a bare float
    would be Scalar(x, 0, 0, 0), applied to the first channel only."""

    def __init__(self, preset: WaterPreset) -> None:
        self.clamp = (_MIN_EXPONENT,) * 3 + (0.0,)
        self.neg_beta_d = tuple(-b for b in preset.beta_d) + (0.0,)
        self.neg_beta_b = tuple(-b for b in preset.beta_b) + (0.0,)
        self.veil = tuple(255.0 * b for b in preset.b_inf) + (0.0,)
        self.neg_veil = tuple(-v for v in self.veil)


class _Scratch:
    """Reusable buffers for one frame size: allocating fresh multi-megabyte arrays on every
    frame costs more (in page faults) than the arithmetic itself."""

    def __init__(self, height: int, width: int) -> None:
        shape = (height, width, 3)
        self.shape = shape
        self.dn = np.empty(shape, np.float32)      # the model's output, digital numbers
        self.work = np.empty(shape, np.float32)    # range, then backscatter; the motion blur
        self.blur = np.empty(shape, np.float32)
        self.clean = np.empty(shape, np.uint8)
        self.index = np.empty((height, width * 3), np.uint16)
        strips = max(1, -(-height * width // _STRIP_PIXELS))
        rows = -(-height // strips)
        #: Row slices of the strips, top to bottom.
        self.strips = tuple(slice(r, min(r + rows, height)) for r in range(0, height, rows))


def _form_dn(image: np.ndarray, d: np.ndarray, k: _Constants, dn: np.ndarray, work: np.ndarray
             ) -> np.ndarray:
    """The model on 8-bit radiance into ``dn`` (float32 ``(H, W, 3)``, digital numbers, >= 0).

    ``work`` is a scratch buffer of the same shape; any row range of the arrays may be passed.
    """
    # The range in all three channels. (cv2.merge gives the same array, but reading its output
    # costs several times as much: at 96x96 the two multiplies below took 40 us instead of 8.)
    cv2.cvtColor(d, cv2.COLOR_GRAY2BGR, dst=work)
    cv2.multiply(work, k.neg_beta_d, dst=dn)
    cv2.max(dn, k.clamp, dst=dn)
    cv2.exp(dn, dst=dn)
    cv2.multiply(work, k.neg_beta_b, dst=work)
    cv2.max(work, k.clamp, dst=work)
    cv2.exp(work, dst=work)
    # J T_D + B (1 - T_B) = J T_D + (B - B T_B); work becomes the backscatter.
    cv2.multiply(work, k.neg_veil, dst=work)
    cv2.add(work, k.veil, dst=work)
    cv2.multiply(image, dn, dst=dn, dtype=cv2.CV_32F)
    return cv2.add(dn, work, dst=dn)


def form_image(image: np.ndarray, range_m: np.ndarray, water: str | WaterPreset) -> np.ndarray:
    """The noise-free model: attenuated signal plus backscatter.

    Parameters
    ----------
    image : (H, W, 3) uint8
        Rendered RGB, taken as linear radiance (255 = 1).
    range_m : (H, W) float
        Range along each pixel's ray, metres; ``+inf`` where the ray meets no surface.
    water : str or WaterPreset
        Preset name (see :data:`~hri_sim.water.presets.WATER_TYPES`) or preset.

    Returns
    -------
    (H, W, 3) float32
        Linear RGB in [0, 1]: ``image / 255`` at zero range, ``B_inf`` at infinite range.

    Examples
    --------
    >>> img = np.full((2, 2, 3), 200, np.uint8)
    >>> out = form_image(img, np.array([[0.0, 1.0], [5.0, np.inf]]), "I")
    >>> bool(np.allclose(out[0, 0], 200 / 255)), bool(np.allclose(out[1, 1], water_preset("I").b_inf))
    (True, True)
    """
    preset = water_preset(water)
    image, d = _check_inputs(image, range_m)
    dn = np.empty(image.shape, np.float32)
    _form_dn(image, d, _Constants(preset), dn, np.empty_like(dn))
    dn *= np.float32(1 / 255)
    return dn


class WaterImageModel:
    """The camera's view through water: image formation, optics blur, sensor noise, 8 bits.

    Parameters
    ----------
    water : str or WaterPreset
        Water preset name (``"I"``, ``"III"``, ``"1C"``, ``"5C"``, ``"9C"``) or preset.
    noise_sigma : float, keyword-only
        Read noise, standard deviation in digital numbers (8-bit levels), >= 0.
    shot_noise : float, keyword-only
        Shot-noise gain: the signal-dependent noise variance is ``shot_noise * I`` (DN^2, with
        ``I`` in DN), >= 0. Set both noise terms to 0 for a noise-free camera.
    defocus_px : float, keyword-only
        Standard deviation of a Gaussian defocus blur, pixels; 0 = sharp.
    motion_blur_px : float, keyword-only
        Length of a linear motion-blur streak, pixels; 0 = none.
    motion_blur_angle_deg : float, keyword-only
        Direction of the streak in the image, degrees from x (right) towards y (down).
    seed : int or numpy.random.Generator or None, keyword-only
        Source of the noise; the same seed gives the same frames.
    """

    def __init__(self, water: str | WaterPreset = "I", *, noise_sigma: float = 2.0,
                 shot_noise: float = 0.03, defocus_px: float = 0.0, motion_blur_px: float = 0.0,
                 motion_blur_angle_deg: float = 0.0,
                 seed: int | np.random.Generator | None = 0) -> None:
        self.preset = water_preset(water)
        for name, value in (("noise_sigma", noise_sigma), ("shot_noise", shot_noise),
                            ("defocus_px", defocus_px), ("motion_blur_px", motion_blur_px)):
            check_number(name, value, inclusive=True, owner="WaterImageModel: ")
            if value > (hi := DEGRADATION_MAX[name]):
                raise ValueError(f"WaterImageModel: {name} must be in [0, {hi:g}], got {value!r}")
        if not is_finite_real(motion_blur_angle_deg):
            raise ValueError(f"WaterImageModel: motion_blur_angle_deg must be finite, got {motion_blur_angle_deg!r}")
        self.noise_sigma = float(noise_sigma)
        self.shot_noise = float(shot_noise)
        self.defocus_px = float(defocus_px)
        self.motion_blur_px = float(motion_blur_px)
        self.motion_blur_angle_deg = float(motion_blur_angle_deg)
        self._kernel = _motion_kernel(self.motion_blur_px, self.motion_blur_angle_deg)
        self._noise_lut = _noise_table(self.noise_sigma, self.shot_noise)
        self._constants = _Constants(self.preset)
        self._scratch: _Scratch | None = None
        self.reseed(seed)

    def reseed(self, seed: int | np.random.Generator | None) -> None:
        """Restart the noise from ``seed``: an int >= 0, None (fresh entropy) or a Generator, used as
        is."""
        if not (seed is None or isinstance(seed, np.random.Generator)):
            check_count("seed", seed, at_least=0, unit=" (or None, or a numpy Generator)")
        self._rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self._raw64 = type(self._rng.bit_generator) in _RAW64_BIT_GENERATORS

    def _random_bytes(self, n: int) -> np.ndarray:
        """``(n,)`` uint8 uniformly random, the bytes ``Generator.bytes(n)`` returns."""
        if self._raw64 and n % 8 == 0:
            # Generator.bytes draws 32-bit words, each 64-bit draw split low half first: whole
            # 64-bit draws read little-endian are the same bytes in the same order.
            return self._rng.bit_generator.random_raw(n // 8).view("<u8").view(np.uint8)
        return np.frombuffer(self._rng.bytes(n), np.uint8)

    def apply(self, image: np.ndarray, range_m: np.ndarray) -> np.ndarray:
        """The camera frame for a clean render.

        Parameters
        ----------
        image : (H, W, 3) uint8
            Rendered RGB (linear radiance).
        range_m : (H, W) float
            Range along each pixel's ray, metres, ``+inf`` for open water.

        Returns
        -------
        (H, W, 3) uint8
            A new array. With no noise and no blur, zero range returns ``image`` unchanged.
        """
        image, d = _check_inputs(image, range_m)
        s = self._scratch
        if s is None or s.shape != image.shape:
            s = self._scratch = _Scratch(*image.shape[:2])
        h, w, _ = image.shape
        frame = np.empty(image.shape, np.uint8)
        # All of the frame's random bytes at once: the stream does not depend on the strips.
        raw = None if self._noise_lut is None else self._random_bytes(frame.size).reshape(h, w * 3)
        if self.defocus_px > 0 or self._kernel is not None:
            # The blurs need the whole frame.
            out = _form_dn(image, d, self._constants, s.dn, s.work)
            if self.defocus_px > 0:
                out = cv2.GaussianBlur(out, (0, 0), self.defocus_px, dst=s.blur, borderType=cv2.BORDER_REFLECT)
            if self._kernel is not None:
                out = cv2.filter2D(out, -1, self._kernel, dst=s.work, borderType=cv2.BORDER_REFLECT)
            for rows in s.strips:
                self._quantise(out, rows, raw, s, frame)
        else:
            # Each strip goes from range to 8 bits while its buffers are in the cache.
            for rows in s.strips:
                _form_dn(image[rows], d[rows], self._constants, s.dn[rows], s.work[rows])
                self._quantise(s.dn, rows, raw, s, frame)
        return frame

    def _quantise(self, out: np.ndarray, rows: slice, raw: np.ndarray | None, s: _Scratch,
                  frame: np.ndarray) -> None:
        """Rows ``rows`` of the float frame ``out`` (DN) to 8 bits in ``frame``, with the sensor
        noise drawn by the bytes ``raw`` ``(H, 3 W)`` (None: no noise)."""
        if raw is None:
            cv2.convertScaleAbs(out[rows], dst=frame[rows])  # round, saturate; out >= 0, so "Abs" changes nothing
            return
        h, w3 = raw.shape
        cv2.convertScaleAbs(out[rows], dst=s.clean[rows])
        # Noisy 8-bit value for every (clean value, random byte) pair: one table lookup per
        # pixel at index 256 * clean + random. (Built by shift and or rather than by merging the
        # bytes into uint16 pairs: the lookup reading what the merge just wrote costs twice as
        # much, at 96x96 some 20 us more.)
        index = s.index[rows]
        np.left_shift(s.clean.reshape(h, w3)[rows], 8, out=index, dtype=np.uint16)
        np.bitwise_or(index, raw[rows], out=index)
        # Every uint16 is a valid index, so "wrap" never wraps; unlike "raise" it writes into
        # ``frame`` without an intermediate copy.
        np.take(self._noise_lut, index, out=frame.reshape(h, w3)[rows], mode="wrap")


def _noise_table(read_sigma: float, shot: float) -> np.ndarray | None:
    """``(65536,)`` uint8: entry ``256 q + r`` is clean level ``q`` plus the noise that random byte
    ``r`` draws, rounded and saturated; None when there is no noise."""
    if read_sigma == 0 and shot == 0:
        return None
    q = np.arange(256, dtype=np.float64)
    sigma = np.sqrt(read_sigma ** 2 + shot * q)
    table = q[:, None] + sigma[:, None] * _GAUSS_LUT[None, :].astype(np.float64)
    return np.clip(np.rint(table), 0, 255).astype(np.uint8).ravel()


def _motion_kernel(length_px: float, angle_deg: float) -> np.ndarray | None:
    """Normalised line kernel of the given length (anti-aliased), or None for no blur."""
    if length_px <= 0:
        return None
    half = int(math.ceil(length_px / 2)) + 1
    size = 2 * half + 1
    k = np.zeros((size, size), np.float32)
    a = math.radians(angle_deg)
    dx, dy = math.cos(a), math.sin(a)
    steps = max(2, int(math.ceil(length_px * 4)))
    for t in np.linspace(-length_px / 2, length_px / 2, steps):
        x, y = half + t * dx, half + t * dy
        x0, y0 = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - x0, y - y0
        for (xx, yy, w) in ((x0, y0, (1 - fx) * (1 - fy)), (x0 + 1, y0, fx * (1 - fy)),
                            (x0, y0 + 1, (1 - fx) * fy), (x0 + 1, y0 + 1, fx * fy)):
            if 0 <= xx < size and 0 <= yy < size:
                k[yy, xx] += w
    return k / k.sum()
