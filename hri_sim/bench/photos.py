"""The benchmark's camera chain: planar markers warped into real photographs, then degraded.

A marker is a function of the coordinates of its own plane. :func:`render_scene` places that
plane in 3-D in front of a pinhole camera (random tilt, roll and position), and images it
exactly: every pixel integrates the marker over its own footprint on the plane, by back-projecting
a grid of ``ss x ss`` sub-pixel samples through the homography, so there is no texture
resampling and no aliasing beyond what a real sensor's pixel aperture does. The marker's card is
composited over a real photograph with its exact sub-pixel coverage. :func:`degrade` then applies
what a camera adds, in the order light meets it: gain and offset (exposure and haze), Gaussian
blur (optics), noise (sensor), 8-bit quantisation, JPEG compression. The photographs are the
natural images that ship inside scikit-image (no download), converted to grey.

Conventions: frames are ``FRAME_HEIGHT x FRAME_WIDTH`` grey; image x right, y down, origin at the
top-left corner of the top-left pixel (pixel centres at half-integers), as in
:class:`hri_sim.tags.TagDetection`. A marker's plane coordinates ``(X, Y)`` are in units of the
marker's *size* (disc diameter or square side), origin at its centre. A marker's *footprint* is
its size in pixels along its least foreshortened direction (a disc's imaged major axis); face-on
at depth ``Z`` it is ``FOCAL_PX / Z``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import cv2
import numpy as np

__all__ = [
    "PHOTO_NAMES", "FRAME_WIDTH", "FRAME_HEIGHT", "FOCAL_PX", "MAX_TILT", "BLUR_SIGMA", "NOISE_SIGMA",
    "JPEG_QUALITY", "GAIN_RANGE", "Scene", "load_photo", "background", "random_scene",
    "plane_homography", "render_scene", "optics_blur", "degrade", "supersampling",
]

#: Photographs used as backgrounds: scikit-image's bundled natural images (no network needed).
PHOTO_NAMES = (
    "astronaut", "brick", "camera", "cell", "chelsea", "clock", "coffee", "coins", "grass", "gravel",
    "hubble_deep_field", "immunohistochemistry", "moon", "motorcycle_left", "motorcycle_right",
    "page", "retina", "rocket", "text",
)
FRAME_WIDTH = 640
FRAME_HEIGHT = 480
#: Focal length of the pinhole camera, pixels (56 degrees horizontal field of view at 640 px).
FOCAL_PX = 600.0
#: Largest angle between the marker's normal and the line of sight, radians (30 degrees).
MAX_TILT = math.radians(30.0)
BLUR_SIGMA = 0.8
NOISE_SIGMA = 3.0
JPEG_QUALITY = 85
#: Range of the random gain; the offset is drawn so that [0, 255] maps inside [0, 255].
GAIN_RANGE = (0.5, 1.0)
# Pixels kept between a card's bounding circle and the frame edge.
_EDGE_PX = 3.0


@lru_cache(maxsize=None)
def load_photo(name: str) -> np.ndarray:
    """One of :data:`PHOTO_NAMES` as a read-only ``(H, W)`` uint8 grey image."""
    if name not in PHOTO_NAMES:
        raise ValueError(f"photo must be one of {', '.join(PHOTO_NAMES)}, got {name!r}")
    import skimage.data

    if name.startswith("motorcycle_"):
        left, right, _ = skimage.data.stereo_motorcycle()
        img = left if name == "motorcycle_left" else right
    else:
        img = getattr(skimage.data, name)()
    img = np.asarray(img)
    if img.ndim == 3:
        img = cv2.cvtColor(np.ascontiguousarray(img[..., :3]), cv2.COLOR_RGB2GRAY)
    img = np.ascontiguousarray(img, dtype=np.uint8)
    img.setflags(write=False)
    return img


def background(name: str, *, zoom: float = 1.0, shift: tuple[float, float] = (0.5, 0.5),
               flip: bool = False) -> np.ndarray:
    """A photo scaled to cover the frame, cropped and optionally mirrored.

    Parameters
    ----------
    name : str
        One of :data:`PHOTO_NAMES`.
    zoom : float, keyword-only
        Extra magnification (>= 1) beyond the scale that just covers the frame.
    shift : (float, float), keyword-only
        Where the crop sits in the scaled photo, 0 = left/top, 1 = right/bottom.
    flip : bool, keyword-only
        Mirror left-right.

    Returns
    -------
    (FRAME_HEIGHT, FRAME_WIDTH) float64
        Grey levels in [0, 255].
    """
    if not zoom >= 1.0:
        raise ValueError(f"zoom must be >= 1, got {zoom!r}")
    photo = load_photo(name)
    h, w = photo.shape
    scale = max(FRAME_WIDTH / w, FRAME_HEIGHT / h) * zoom
    sw, sh = max(FRAME_WIDTH, int(math.ceil(w * scale))), max(FRAME_HEIGHT, int(math.ceil(h * scale)))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    big = cv2.resize(photo, (sw, sh), interpolation=interp)
    x0 = int(round(shift[0] * (sw - FRAME_WIDTH)))
    y0 = int(round(shift[1] * (sh - FRAME_HEIGHT)))
    crop = big[y0:y0 + FRAME_HEIGHT, x0:x0 + FRAME_WIDTH].astype(np.float64)
    return crop[:, ::-1].copy() if flip else crop


@dataclass(frozen=True)
class Scene:
    """Everything random about one benchmark frame except the marker itself.

    Attributes
    ----------
    photo : str
        Background, one of :data:`PHOTO_NAMES`; ``zoom``, ``shift``, ``flip`` as in :func:`background`.
    footprint : float
        Marker size in pixels along its least foreshortened direction (disc diameter or square
        side; the imaged disc's major axis), see :func:`plane_homography`.
    center : (float, float)
        Image of the marker's centre, pixels (x, y).
    tilt, tilt_axis, roll : float
        Radians: angle between the marker's normal and the optical axis, direction in the
        marker plane of the axis it is tilted about, and rotation about its own normal.
    gain, offset : float
        Exposure applied to the whole frame: ``gain * I + offset`` (grey levels).
    noise_seed : int
        Seed of the sensor noise.
    focal_px : float
        Focal length of the camera, pixels; a long one makes the view nearly affine.
    """

    photo: str
    zoom: float
    shift: tuple[float, float]
    flip: bool
    footprint: float
    center: tuple[float, float]
    tilt: float
    tilt_axis: float
    roll: float
    gain: float
    offset: float
    noise_seed: int
    focal_px: float = FOCAL_PX

    @property
    def homography(self) -> np.ndarray:
        """(3, 3) map from marker-plane ``(X, Y, 1)`` to image ``(x, y, 1)``."""
        return plane_homography(footprint=self.footprint, center=self.center, tilt=self.tilt,
                                tilt_axis=self.tilt_axis, roll=self.roll, focal_px=self.focal_px)


def random_scene(rng: np.random.Generator, footprint: float, *, half_extent: float = 0.75,
                 max_tilt: float = MAX_TILT, photo: str | None = None) -> Scene:
    """Draw a scene: photo and crop, marker pose (tilt uniform in ``[0, max_tilt]``), exposure, noise.

    ``half_extent`` is the half-side of the largest card the scene must keep inside the frame,
    in marker sizes; the centre is uniform over the positions where it stays ``_EDGE_PX`` from
    the edge at any roll.
    """
    if not footprint > 0:
        raise ValueError(f"footprint must be > 0 pixels, got {footprint!r}")
    reach = half_extent * math.sqrt(2.0) * footprint + _EDGE_PX
    if 2 * reach >= min(FRAME_WIDTH, FRAME_HEIGHT):
        raise ValueError(f"footprint={footprint} px with a card of half-extent {half_extent} does not fit "
                         f"a {FRAME_WIDTH}x{FRAME_HEIGHT} frame")
    name = photo if photo is not None else PHOTO_NAMES[int(rng.integers(len(PHOTO_NAMES)))]
    zoom = float(rng.uniform(1.0, 1.6))
    shift = (float(rng.uniform()), float(rng.uniform()))
    flip = bool(rng.integers(2))
    center = (float(rng.uniform(reach, FRAME_WIDTH - reach)), float(rng.uniform(reach, FRAME_HEIGHT - reach)))
    tilt = float(rng.uniform(0.0, max_tilt))
    tilt_axis = float(rng.uniform(0.0, 2 * math.pi))
    roll = float(rng.uniform(0.0, 2 * math.pi))
    gain = float(rng.uniform(*GAIN_RANGE))
    offset = float(rng.uniform(0.0, 255.0 * (1.0 - gain)))
    return Scene(photo=name, zoom=zoom, shift=shift, flip=flip, footprint=float(footprint), center=center,
                 tilt=tilt, tilt_axis=tilt_axis, roll=roll, gain=gain, offset=offset,
                 noise_seed=int(rng.integers(2 ** 31)))


def plane_homography(*, footprint: float, center: tuple[float, float], tilt: float = 0.0,
                     tilt_axis: float = 0.0, roll: float = 0.0, focal_px: float = FOCAL_PX) -> np.ndarray:
    """Homography of a marker plane rotated in 3-D in front of a pinhole camera.

    The camera looks along +z (x right, y down), principal point at the frame centre. The
    marker is rolled by ``roll`` about its normal, then tilted by ``tilt`` about the in-plane
    axis at angle ``tilt_axis``, and placed on the ray through ``center`` at the depth where
    its image is ``footprint`` pixels per marker size along its least foreshortened direction
    (the largest singular value of the homography's Jacobian at the centre). A disc's image is
    then an ellipse whose major axis is ``footprint`` pixels; face-on that depth is
    ``focal_px / footprint``, while a marker tilted off the optical axis away from the image
    centre is also seen obliquely by its own line of sight, which this accounts for.

    Returns
    -------
    (3, 3) float64
        Maps plane ``(X, Y, 1)`` (marker sizes) to image ``(x, y, 1)`` (pixels), ``h[2, 2] = 1``.
    """
    c, s = math.cos(roll), math.sin(roll)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    axis = np.array([math.cos(tilt_axis), math.sin(tilt_axis), 0.0])
    rt, _ = cv2.Rodrigues(axis * tilt)
    rot = rt @ rz
    k = np.array([[focal_px, 0.0, FRAME_WIDTH / 2.0], [0.0, focal_px, FRAME_HEIGHT / 2.0], [0.0, 0.0, 1.0]])
    ray = np.array([(center[0] - FRAME_WIDTH / 2.0) / focal_px, (center[1] - FRAME_HEIGHT / 2.0) / focal_px, 1.0])
    h = k @ np.column_stack([rot[:, 0], rot[:, 1], ray])  # at depth 1
    # Jacobian of the map at the centre; it scales exactly as 1 / depth along the ray.
    jac = (h[:2, :2] - np.outer(h[:2, 2] / h[2, 2], h[2, :2])) / h[2, 2]
    depth = float(np.linalg.svd(jac, compute_uv=False)[0]) / footprint
    h = k @ np.column_stack([rot[:, 0], rot[:, 1], depth * ray])
    return h / h[2, 2]


def supersampling(footprint: float) -> int:
    """Sub-pixel samples per pixel side: enough that a marker has >= 96 samples across, 4..16."""
    return int(min(16, max(4, math.ceil(96.0 / footprint))))


def render_scene(scene: Scene, intensity: Callable[[np.ndarray, np.ndarray], np.ndarray] | None,
                 half_extent: float = 0.5, *, ss: int | None = None) -> np.ndarray:
    """The scene's photo with the marker card composited in, before any degradation.

    Parameters
    ----------
    scene : Scene
    intensity : callable or None
        ``intensity(X, Y) -> I`` in [0, 1] on the marker plane (marker sizes); ``None`` for a
        frame without a marker.
    half_extent : float
        Half-side of the square card in marker sizes; outside it the photo shows.
    ss : int, keyword-only
        Sub-pixel samples per pixel side; default :func:`supersampling` of the footprint.

    Returns
    -------
    (FRAME_HEIGHT, FRAME_WIDTH) float64
        Grey levels in [0, 255].
    """
    frame = background(scene.photo, zoom=scene.zoom, shift=scene.shift, flip=scene.flip)
    if intensity is None:
        return frame
    ss = supersampling(scene.footprint) if ss is None else int(ss)
    h = scene.homography
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * half_extent
    proj = cv2.perspectiveTransform(corners[None], h)[0]
    x0 = max(int(math.floor(proj[:, 0].min())) - 1, 0)
    x1 = min(int(math.ceil(proj[:, 0].max())) + 1, FRAME_WIDTH)
    y0 = max(int(math.floor(proj[:, 1].min())) - 1, 0)
    y1 = min(int(math.ceil(proj[:, 1].max())) + 1, FRAME_HEIGHT)
    if x1 <= x0 or y1 <= y0:
        return frame
    sub = (np.arange(ss) + 0.5) / ss
    xs = (np.arange(x0, x1)[:, None] + sub[None, :]).ravel()
    ys = (np.arange(y0, y1)[:, None] + sub[None, :]).ravel()
    gx, gy = np.meshgrid(xs, ys)
    hinv = np.linalg.inv(h)
    den = hinv[2, 0] * gx + hinv[2, 1] * gy + hinv[2, 2]
    px = (hinv[0, 0] * gx + hinv[0, 1] * gy + hinv[0, 2]) / den
    py = (hinv[1, 0] * gx + hinv[1, 1] * gy + hinv[1, 2]) / den
    inside = (np.abs(px) <= half_extent) & (np.abs(py) <= half_extent)
    value = np.zeros_like(px)
    value[inside] = intensity(px[inside], py[inside])
    ny, nx = y1 - y0, x1 - x0
    coverage = inside.reshape(ny, ss, nx, ss).mean(axis=(1, 3))
    paint = value.reshape(ny, ss, nx, ss).mean(axis=(1, 3)) * 255.0
    frame[y0:y1, x0:x1] = frame[y0:y1, x0:x1] * (1.0 - coverage) + paint
    return frame


def optics_blur(img: np.ndarray, sigma: float = BLUR_SIGMA) -> np.ndarray:
    """The chain's optics: a Gaussian blur of ``sigma`` px, reflected at the frame's border."""
    return cv2.GaussianBlur(img, (0, 0), sigmaX=sigma, sigmaY=sigma, borderType=cv2.BORDER_REFLECT)


def degrade(frame: np.ndarray, scene: Scene, *, blur_sigma: float = BLUR_SIGMA, noise_sigma: float = NOISE_SIGMA,
            jpeg_quality: int = JPEG_QUALITY) -> np.ndarray:
    """What the camera adds: exposure, optics blur, sensor noise, 8-bit quantisation, JPEG.

    Parameters
    ----------
    frame : (H, W) float
        Scene radiance as grey levels in [0, 255] (from :func:`render_scene`).
    scene : Scene
        Supplies gain, offset and the noise seed.

    Returns
    -------
    (H, W) uint8
        The decoded JPEG.
    """
    img = frame * scene.gain + scene.offset
    if blur_sigma > 0:
        img = optics_blur(img, blur_sigma)
    if noise_sigma > 0:
        img = img + np.random.default_rng(scene.noise_seed).normal(0.0, noise_sigma, img.shape)
    img8 = np.clip(np.round(img), 0, 255).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", img8, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    if not ok:
        raise RuntimeError("OpenCV failed to encode a JPEG")
    return cv2.imdecode(buf, cv2.IMREAD_GRAYSCALE)
