"""Tag card textures: the pattern of a value as the card's face shows it.

The face texture is ``CARD_TEXTURE_PX`` square. Its central ``CARD_FOOTPRINT_PX`` pixels are the
coded disc (:func:`hri_sim.tags.render_tag`), the rest the family's surround grey; MuJoCo spreads
the texture over the bounding square of the face disc, so the disc's inscribed circle clips only
surround grey. MuJoCo maps texture row 0 to the cap's -y edge, which seen from +z is an image
upside down (a mirror image); the texture is therefore flipped top to bottom before upload, so the
face shows the image exactly as :func:`render_tag` draws it. Fourier tags are symmetric under
reflection, but the cards must be right for any pattern (tests check with an asymmetric one).
Textures are cached per value (the last 64): rendering one costs tens of milliseconds, switching
to a cached one well under one.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from hri_sim.tags import DEFAULT_FAMILY, render_tag
from hri_sim.world.builder import CARD_FOOTPRINT_PX, CARD_TEXTURE_PX

__all__ = ["card_image", "card_texture", "texture_from_image"]


def card_image(value: int | None) -> np.ndarray:
    """The card face as a person sees it: ``(N, N)`` uint8 grey, N = CARD_TEXTURE_PX.

    ``None`` is the blank side: uniform surround grey.
    """
    if value is None:
        img = np.full((CARD_TEXTURE_PX, CARD_TEXTURE_PX), round(DEFAULT_FAMILY.grey * 255), np.uint8)
    else:
        margin = (CARD_TEXTURE_PX - CARD_FOOTPRINT_PX) // 2
        img = render_tag(value, CARD_FOOTPRINT_PX, margin=margin, samples=2)
    return img


def texture_from_image(image: np.ndarray) -> np.ndarray:
    """MuJoCo texture bytes (flat RGB, row 0 first) that show ``image`` upright on the face.

    Parameters
    ----------
    image : (N, N) or (N, N, 3) uint8
        The face as seen from the front, row 0 at the top.
    """
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        # A float image cast to uint8 would show 0.7 as 0 and 300 as 44: refused, not converted.
        raise ValueError(f'Parameter "image" must be a uint8 array, got '
                         f"{type(image).__name__ if not isinstance(image, np.ndarray) else image.dtype}")
    if image.shape not in ((CARD_TEXTURE_PX, CARD_TEXTURE_PX), (CARD_TEXTURE_PX, CARD_TEXTURE_PX, 3)):
        raise ValueError(f'Parameter "image" must be ({CARD_TEXTURE_PX}, {CARD_TEXTURE_PX}) or '
                         f"({CARD_TEXTURE_PX}, {CARD_TEXTURE_PX}, 3) uint8, got {image.shape}")
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    return np.ascontiguousarray(image[::-1]).ravel()


@lru_cache(maxsize=64)
def card_texture(value: int | None) -> np.ndarray:
    """Texture bytes for the card showing ``value`` (the last 64 values are cached, read-only)."""
    tex = texture_from_image(card_image(value))
    tex.setflags(write=False)
    return tex
