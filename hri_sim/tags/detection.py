"""The record a tag detector returns: one per disc found in a frame."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class TagDetection:
    """One Fourier tag found in an image.

    Attributes
    ----------
    center : (float, float)
        Centre of the disc in pixels, ``(x, y)``, x right, y down, origin at the top-left
        corner of the top-left pixel.
    radius : float
        Outer radius of the coded disc in pixels (the semi-major axis when the disc is seen
        as an ellipse).
    bits : str
        The most-significant-first prefix of the payload this detection vouches for, e.g.
        ``"1101"``; ``""`` means the disc was found but no bit could be read.
    confidence : tuple of float
        One value in ``(0, 1]`` per vouched bit: the probability that the bit is right under
        the decoder's noise model.
    value : int or None
        The payload as an integer once every payload bit is vouched, else ``None``.
    axes : (float, float)
        Semi-major and semi-minor axes of the imaged disc, pixels.
    angle : float
        Orientation of the major axis, radians, from the x axis towards y.
    score : float
        Detection quality in ``[0, 1]``: how well the family's model explains the pixels.
    """

    center: tuple[float, float]
    radius: float
    bits: str
    confidence: tuple[float, ...]
    value: int | None
    axes: tuple[float, float] = (0.0, 0.0)
    angle: float = 0.0
    score: float = 0.0
    spectrum: tuple[float, ...] = field(default=(), repr=False, compare=False)
    """Fitted amplitude of every payload frequency, in units of the family's bit amplitude
    (about 1 for an "on" bit, 0 for "off"); ``nan`` where the frequency is unresolvable."""
    spectrum_std: tuple[float, ...] = field(default=(), repr=False, compare=False)
    """Standard deviation of each entry of ``spectrum``, same units."""
    perspective: tuple[float, float] = field(default=(0.0, 0.0), repr=False, compare=False)
    """The projective part ``(k1, k2)`` of the imaged disc (:class:`hri_sim.tags.decode.Ellipse`):
    a pixel maps to the disc's plane by ``q0 = R(-angle) (p - center) / axes`` and then
    ``q = q0 / (1 + k1 q0x + k2 q0y)``; ``center`` is then the image of the disc's centre, not the
    centre of its outline. ``(0, 0)`` (an affine image) on discs under 12 px radius, where the
    detector does not fit it. :func:`hri_sim.perception.estimate_pose` uses it."""

    @property
    def n_bits(self) -> int:
        """Number of vouched bits."""
        return len(self.bits)

    def to_json(self) -> dict:
        """The detection as the JSON object of ``hri-sim tag decode --json``."""
        return {
            "center": [round(float(self.center[0]), 3), round(float(self.center[1]), 3)],
            "radius": round(float(self.radius), 3),
            "bits": self.bits,
            "confidence": [round(float(c), 6) for c in self.confidence],
            "value": self.value,
        }
