"""What a frame's JPEG compression can have erased: its quantisation steps, and a bit's share
of harmonic energy that survives them.

JPEG quantises the 2-D DCT of every 8x8 block of the frame, coefficient by coefficient, to a
multiple of a step ``Q[u, v]``; a coefficient under half its step becomes 0. A weak high harmonic
of a tag can lie under the half step in every coefficient of every block it covers, and then a
coarse JPEG deletes it outright: the decoder, which takes the rest of JPEG's error as noise, would
read that bit as 0 with a ratio far above its threshold (clean 32 px cards at quality 25: 7 wrong
bits in 64). Sensor noise before the compression dithers the quantiser: where its deviation
reaches half a step, a weak coefficient is rounded up as often as down and survives on average.

:func:`quantisation_steps` estimates ``Q`` from a decoded frame (its blocks aligned to the frame's
origin, as a camera or file writes them): the DCT of each decoded block lies within rounding of a
multiple of each step. The steps of the standard (IJG) luminance table scaled by a quality, which
libjpeg, OpenCV and most cameras use, are fitted to the low frequencies, where the coefficients
are many; a frame that shows no quantisation, or steps no scaled standard table has, gives None.
:func:`surviving_share` is, for an image pattern (a bit's harmonic), the share of its DCT energy
in coefficients at least half a step large or dithered by the noise.

A JPEG file needs no estimate: its header holds the tables it was coded with, and
:func:`file_steps` reads the luminance table from it (a small or flat frame, whose blocks show
too few coefficients for :func:`quantisation_steps`, is then guarded too).
"""
from __future__ import annotations

import math
import os
import struct

import numpy as np

from hri_sim.tags import _kernels

__all__ = ["GUARDED_QUALITY", "STANDARD_LUMINANCE", "block_dct", "coarse_compression", "coarsest_table", "file_steps", "guard_steps", "quantisation_steps",
           "surviving_share"]

#: The standard luminance quantisation table (ITU-T T.81, Annex K, table K.1), quality 50.
STANDARD_LUMINANCE = np.array([
    [16, 11, 10, 16, 24, 40, 51, 61], [12, 12, 14, 19, 26, 58, 60, 55], [14, 13, 16, 24, 40, 57, 69, 56],
    [14, 17, 22, 29, 51, 87, 80, 62], [18, 22, 37, 56, 68, 109, 103, 77], [24, 35, 55, 64, 81, 104, 113, 92],
    [49, 64, 78, 87, 103, 121, 120, 101], [72, 92, 95, 98, 112, 100, 103, 99]], float)

# JPEG's zig-zag order (ITU-T T.81, figure A.6): the natural (row, column) index of each of a
# coded table's 64 entries.
_ZIGZAG = sorted(((u, v) for u in range(8) for v in range(8)),
                 key=lambda uv: (uv[0] + uv[1], uv[1] if (uv[0] + uv[1]) % 2 == 0 else uv[0]))
# Start-of-frame markers (baseline, extended, progressive, lossless and their arithmetic-coded
# kin); 0xC4, 0xC8 and 0xCC share the range but are other segments.
_SOF_MARKERS = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
# EXIF orientations (TIFF tag 0x0112) whose display transposes the stored image, and those whose
# display mirrors its columns / its rows (the decoded blocks then start from the far edge).
_TRANSPOSED = frozenset({5, 6, 7, 8})
_COLUMNS_MIRRORED = frozenset({2, 3, 7, 8})  # columns taken right to left: the stored width matters
_ROWS_MIRRORED = frozenset({3, 4, 6, 7})  # rows taken bottom to top: the stored height matters

# The orthonormal 8-point DCT-II, JPEG's own scaling (its DC is 8 times the block's mean).
_k = np.arange(8)
_DCT = np.sqrt(np.where(_k == 0, 1.0, 2.0) / 8.0)[:, None] * np.cos((2 * _k[None, :] + 1) * _k[:, None] * math.pi / 16)
# Frequencies whose steps are estimated (the low ones, where a frame's coefficients are many).
_PROBE = ((0, 1), (1, 0), (1, 1), (0, 2), (2, 0), (1, 2), (2, 1), (2, 2))
# Blocks sampled from a frame, at most.
_MAX_BLOCKS = 1200
# A step q fits when this share of a frequency's clearly non-zero coefficients lies within
# _ROUNDING, or _ROUNDING_SHARE of q, of a multiple of q.
_FIT_SHARE = 0.9
_ROUNDING = 1.0
_ROUNDING_SHARE = 0.06
_MIN_COEFFICIENTS = 20
_MIN_MULTIPLES = 4
_SMALL_STEP = 6
#: The finest JPEG quality whose frames the detector's guard looks at (:func:`coarse_compression`).
#: Finer ones keep every harmonic a bit needs: no wrong bit at qualities 85-90, where dim or small
#: cards through qualities 62-82 vouched some before the guard reached them.
GUARDED_QUALITY = 84


def _blocks(img: np.ndarray, most: int | None = None) -> np.ndarray:
    """``(n, 8, 8)`` float blocks of ``img`` (whole blocks from its origin), row by row; with
    ``most``, at most that many of them evenly spread, of those not clipped when decoded (no
    pixel at 0 or 255: clipping moves a block's coefficients off their lattice)."""
    nby, nbx = img.shape[0] // 8, img.shape[1] // 8
    # The blocks as a view (no copy of the frame); only those taken are copied.
    rs, cs = img.strides[:2]
    grid = np.lib.stride_tricks.as_strided(img, (nby, nbx, 8, 8), (8 * rs, 8 * cs, rs, cs), writeable=False)
    n = nby * nbx
    take = np.arange(n) if most is None or n <= 4 * most else np.linspace(0, n - 1, 4 * most).astype(int)
    if most is not None:  # a spread sample before the clipping test, which costs per block
        keep = np.empty(len(take), bool)
        _kernels.unclipped_blocks(img, take, nbx, keep)
        take = take[keep]
        if len(take) > most:
            take = take[np.linspace(0, len(take) - 1, most).astype(int)]
    return grid[take // nbx, take % nbx].astype(np.float64)


def block_dct(img: np.ndarray, *, max_blocks: int | None = None) -> np.ndarray:
    """``(n, 8, 8)`` DCTs of the frame's 8x8 blocks aligned to its origin (level-shifted by 128,
    as JPEG codes them), at most ``max_blocks`` of them evenly spread."""
    blocks = _blocks(img)
    if max_blocks is not None and len(blocks) > max_blocks:
        blocks = blocks[np.linspace(0, len(blocks) - 1, max_blocks).astype(int)]
    return _DCT @ (blocks - 128.0) @ _DCT.T


def _step_of(c: np.ndarray) -> int | None:
    """The step (3 to 255) whose multiples the coefficients ``c`` lie on, or None (too few clear
    coefficients to tell, or none that fits: not quantised coarsely enough to see). A quantised
    coefficient that is not 0 is at least one step large, so the candidates are the magnitudes
    of the smallest clear ones."""
    c = c[np.abs(c) > 1.5]
    if len(c) < _MIN_COEFFICIENTS:
        return None
    # A lattice shows only where the coefficients spread over several of its multiples: a few
    # repeated values (a noise-free render's symmetric pattern) fit some step by chance.
    # The decoder's rounding moves a coefficient by about one, and its integer inverse DCT by a
    # few per cent of a large step (35.2 for a step of 37 at quality 15): the step is within
    # that of the smallest magnitudes.
    small = np.partition(np.abs(c), 3)[:4]
    candidates = np.array(sorted({math.floor(x * (1 + _ROUNDING_SHARE)) + k for x in small for k in (-1, 0, 1, 2)}
                                 - {-1, 0, 1, 2}), float)
    if not len(candidates):
        return None
    # Every candidate at once: each coefficient's distance from the nearest multiple.
    ratio = c[None, :] / candidates[:, None]
    r = np.abs(ratio - np.round(ratio)) * candidates[:, None]
    tol = np.maximum(_ROUNDING, _ROUNDING_SHARE * candidates)
    shares = (r <= tol[:, None]).mean(axis=1)
    best, best_key = None, None
    for i, q in enumerate(candidates.astype(int)):
        if shares[i] < _FIT_SHARE or (q < _SMALL_STEP and len(np.unique(np.round(ratio[i]))) < _MIN_MULTIPLES):
            continue
        # The step that fits most coefficients, then the one they lie nearest to the multiples
        # of (a step one too large still fits most within the tolerance), then of steps that fit
        # equally (a step's divisors do) the largest.
        key = (round(float(shares[i]), 2), -round(float(r[i].mean()), 1), int(q))
        if best_key is None or key > best_key:
            best, best_key = int(q), key
    return best


def _lowest_steps(img8: np.ndarray) -> list[tuple[tuple[int, int], int]]:
    """The steps the cheap look finds at (0, 1) and (1, 0), in a few hundred of the frame's
    blocks: ``[((u, v), step), ...]`` for those it finds."""
    if img8.ndim != 2 or min(img8.shape) < 16:
        return []
    blocks = _blocks(img8, 150)
    d = _DCT[:2] @ (blocks - 128.0) @ _DCT[:2].T
    found = [((0, 1), _step_of(d[:, 0, 1])), ((1, 0), _step_of(d[:, 1, 0]))]
    return [(uv, q) for uv, q in found if q is not None]


def _coarser_than(found, quality) -> bool:
    """Whether the lowest steps ``found`` (:func:`_lowest_steps`) are those of quality
    ``quality`` or coarser: one larger than the standard table's at ``quality + 1``."""
    if isinstance(quality, bool) or not isinstance(quality, (int, np.integer)) or not 1 <= quality <= 100:
        raise ValueError(f"quality must be an int in [1, 100] (IJG), got {quality!r}")
    finer = _ijg_table(min(int(quality) + 1, 100))
    return any(q > finer[uv] for uv, q in found)


def _coarsest_of(found) -> np.ndarray | None:
    """The standard table of the coarsest quality with the lowest steps ``found``, or None."""
    for quality in range(1, 101):  # coarsest first
        table = _ijg_table(quality)
        if all(table[uv] == q for uv, q in found):
            return None if table.max() <= 2 else table
    return None


def coarse_compression(img8: np.ndarray, *, quality: int = GUARDED_QUALITY) -> bool:
    """A cheap look at the two lowest frequencies of a few hundred of the frame's blocks:
    whether the frame was JPEG-compressed at ``quality`` or coarser (a step at (0, 1) or (1, 0)
    larger than the standard table's at ``quality + 1``), the only case in which
    :func:`quantisation_steps` is worth its cost to the detector."""
    return _coarser_than(_lowest_steps(img8), quality)


def coarsest_table(img8: np.ndarray) -> np.ndarray | None:
    """The standard table of the coarsest quality whose steps at (0, 1) and (1, 0) are those the
    cheap look finds, or None where it finds none: what the detector's guard assumes where the
    frame shows quantisation but too few coefficients for :func:`quantisation_steps` (a small
    frame, mostly flat). The coarsest such table erases the most, so the guard stops readings
    at least where the true one would (a step found at (1, 0) alone, 7, is qualities 69-72)."""
    found = _lowest_steps(img8)
    return _coarsest_of(found) if found else None


def guard_steps(img8: np.ndarray, *, quality: int = GUARDED_QUALITY) -> np.ndarray | None:
    """The steps the detector's guard reads a frame with, from its pixels: None where the cheap
    look sees no compression at ``quality`` or coarser (:func:`coarse_compression`); else the
    estimated table (:func:`quantisation_steps`), or, where too few coefficients show to
    estimate it (a small, mostly flat frame), the coarsest table with the lowest steps seen
    (:func:`coarsest_table`). The cheap look is made once."""
    found = _lowest_steps(img8)
    if not _coarser_than(found, quality):
        return None
    steps = quantisation_steps(img8)
    return steps if steps is not None else _coarsest_of(found)


def quantisation_steps(img8: np.ndarray) -> np.ndarray | None:
    """The ``(8, 8)`` luminance steps a grey uint8 frame was JPEG-compressed with, or None.

    The probed low frequencies' steps are those of :data:`STANDARD_LUMINANCE` scaled by one
    factor (the IJG quality scaling, ``floor((T s + 50) / 100)`` clipped to [1, 255]); the
    quality whose table matches most of them gives the whole table. None where fewer than three
    probed steps show, or two of at least 6 (not a JPEG, its blocks not aligned to the frame's
    origin, a frame too small or flat), where no quality's table matches two thirds of them within a step (a table of
    another kind), or where every step is at most 2 (quality near 100: nothing to erase).
    """
    if img8.ndim != 2 or min(img8.shape) < 16:
        return None
    blocks = _blocks(img8, _MAX_BLOCKS)
    d = _DCT @ (blocks - 128.0) @ _DCT.T
    found = [(u, v, q) for u, v in _PROBE if (q := _step_of(d[:, u, v])) is not None]
    # Three steps, or two large ones (a coarse JPEG leaves few coefficients beyond the lowest
    # frequencies, and a large step shows unmistakably where it shows).
    if len(found) < 3 and not (len(found) == 2 and min(q for _, _, q in found) >= _SMALL_STEP):
        return None
    need = min(3, len(found))
    # The IJG scale (percent) of every quality, and how well its table matches the probed steps:
    # most steps exactly, then most within one (an estimate from few coefficients can be a step
    # off); all but a third of them must match within one.
    scored = []
    for quality in range(1, 101):
        table = _ijg_table(quality)
        exact = sum(table[u, v] == q for u, v, q in found)
        near = sum(abs(table[u, v] - q) <= 1 for u, v, q in found)
        if 3 * near >= 2 * len(found) and near >= need:
            scored.append(((exact, near), quality))
    if not scored:
        return None
    top = max(k for k, _ in scored)
    qualities = [q for k, q in scored if k == top]
    table = _ijg_table(qualities[len(qualities) // 2])  # the middle of the qualities that match as well
    return None if table.max() <= 2 else table


def file_steps(source, *, oriented: bool = True) -> np.ndarray | None:
    """The ``(8, 8)`` luminance quantisation steps a JPEG file was coded with, from its header.

    Parameters
    ----------
    source : str, os.PathLike, bytes, bytearray or memoryview
        A JPEG file's path, or its bytes.
    oriented : bool, keyword-only
        Whether the frame is read as OpenCV's ``imread(path, IMREAD_COLOR)`` shows it, turned by
        the file's EXIF orientation (True, the default), or as stored (False:
        ``IMREAD_IGNORE_ORIENTATION`` or ``IMREAD_UNCHANGED``).

    Returns
    -------
    (8, 8) float array or None
        The table of the frame's first component (the luminance of a YCbCr or grey JPEG, which
        is what the detector's grey is: the chroma's errors cancel in it); for a JPEG coded as
        RGB (Adobe's transform 0), CMYK or YCCK, whose every channel goes into the grey, the
        largest step of any channel's table at each frequency. Indexed ``[u, v]``
        (vertical, horizontal frequency) as the decoded frame's blocks, from its origin, hold
        them; :meth:`hri_sim.tags.TagDetector.detect` takes it as ``jpeg_steps``. None where the
        bytes hold no such table: not a JPEG, a header cut short or damaged, more than 8 bits a
        sample, or an orientation that turns the frame so that its blocks no longer start at its
        origin (a mirrored side whose length is not a multiple of 8).

    Raises
    ------
    ValueError
        ``source`` is of another type, or a path that cannot be read.
    """
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
    elif isinstance(source, (str, os.PathLike)):
        try:
            with open(source, "rb") as f:
                data = f.read(2)
                if data != b"\xff\xd8":  # not a JPEG: the rest is not read
                    return None
                data += f.read()
        except OSError as exc:
            raise ValueError(f"file_steps: cannot read {os.fspath(source)!r}: {exc.strerror or exc}") from None
    else:
        raise ValueError(f"file_steps: source must be a path or the file's bytes, got {type(source).__name__}")
    try:
        header = _read_header(data)
    except (struct.error, IndexError):  # a segment runs past the end of the bytes
        return None
    if header is None:
        return None
    tables, table_ids, precision, n_components, (height, width), adobe_transform, orientation = header
    if precision != 8 or n_components not in (1, 3, 4) or not all(t in tables for t in table_ids):
        return None
    if n_components == 1 or (n_components == 3 and adobe_transform != 0):
        steps = tables[table_ids[0]]  # grey, or YCbCr: the luminance's
    else:
        # RGB (Adobe's transform 0), CMYK or YCCK: every channel goes into the grey, so a
        # coefficient is taken as kept only where every channel's step keeps it.
        steps = np.max([tables[t] for t in table_ids], axis=0)
    if steps.min() < 1:  # a step of 0 is no table (the file is damaged)
        return None
    if not oriented or orientation not in range(2, 9):
        return steps
    if (orientation in _COLUMNS_MIRRORED and width % 8) or (orientation in _ROWS_MIRRORED and height % 8):
        return None
    # A mirror negates the odd frequencies along its axis (their magnitudes, which the
    # quantisation acts on, stay); a transposition exchanges the axes.
    return steps.T.copy() if orientation in _TRANSPOSED else steps


def _read_header(data: bytes):
    """The segments of a JPEG header up to its first scan: ``(tables by id, each component's
    table id, sample precision, components, (height, width), Adobe transform or None, EXIF
    orientation or None)``, or None where ``data`` is no JPEG with a frame header."""
    if data[:2] != b"\xff\xd8":
        return None
    tables: dict[int, np.ndarray] = {}
    frame = None
    adobe_transform = None
    orientation = None
    i = 2
    while i + 4 <= len(data):
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        if marker == 0xFF:  # fill bytes before a marker
            i += 1
            continue
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # segments without a length
            i += 2
            continue
        if marker in (0xD9, 0xDA):  # end of image, start of scan: the header is over
            break
        length = struct.unpack(">H", data[i + 2:i + 4])[0]
        body = data[i + 4:i + 2 + length]
        if length < 2 or len(body) != length - 2:
            return None
        if marker == 0xDB:  # DQT: one or more tables, each entry 8 or 16 bits, zig-zag order
            j = 0
            while j < len(body):
                wide, table_id = body[j] >> 4, body[j] & 0x0F
                size = 128 if wide else 64
                values = struct.unpack(f">{64}{'H' if wide else 'B'}", body[j + 1:j + 1 + size])
                table = np.empty((8, 8))
                for (u, v), q in zip(_ZIGZAG, values):
                    table[u, v] = q
                tables[table_id] = table
                j += 1 + size
        elif marker in _SOF_MARKERS:
            precision, height, width, n_components = struct.unpack(">BHHB", body[:6])
            # Each component's table id (the first component's is the luminance of a YCbCr frame).
            ids = tuple(body[8 + 3 * k] for k in range(n_components))
            frame = (ids, precision, n_components, (height, width))
        elif marker == 0xEE and body[:5] == b"Adobe" and len(body) >= 12:
            adobe_transform = body[11]
        elif marker == 0xE1 and body[:6] == b"Exif\x00\x00" and orientation is None:
            orientation = _exif_orientation(body[6:])
        i += 2 + length
    if frame is None:
        return None
    return (tables, *frame, adobe_transform, orientation)


def _exif_orientation(tiff: bytes) -> int | None:
    """Tag 0x0112 of a TIFF structure's first directory, or None."""
    order = {b"II": "<", b"MM": ">"}.get(tiff[:2])
    if order is None:
        return None
    (offset,) = struct.unpack(order + "I", tiff[4:8])
    (count,) = struct.unpack(order + "H", tiff[offset:offset + 2])
    for k in range(count):
        entry = tiff[offset + 2 + 12 * k:offset + 14 + 12 * k]
        tag, kind = struct.unpack(order + "HH", entry[:4])
        if tag == 0x0112 and kind == 3:  # SHORT
            return struct.unpack(order + "H", entry[8:10])[0]
    return None


def _ijg_table(quality: int) -> np.ndarray:
    """The standard luminance table at an IJG ``quality`` (1-100), as libjpeg scales it (its
    ``jpeg_quality_scaling``: a whole-number percentage, ``5000 / quality`` rounded down below
    quality 50)."""
    s = 5000 // quality if quality < 50 else 200 - 2 * quality
    return np.clip(np.floor((STANDARD_LUMINANCE * s + 50) / 100), 1, 255)


def surviving_share(pattern: np.ndarray, x0: int, y0: int, steps: np.ndarray, noise: float) -> float:
    """Share of ``pattern``'s DCT energy that the quantisation ``steps`` cannot have erased.

    ``pattern`` (grey levels) covers the frame's pixels from column ``x0`` and row ``y0``, both
    multiples of 8, in whole blocks. A coefficient survives where it is at least half its step,
    or where the frame's pixel ``noise`` (grey levels; the orthonormal DCT keeps white noise's
    deviation) reaches half the step and dithers it. 1 for a pattern without energy.
    """
    if x0 % 8 or y0 % 8 or pattern.shape[0] % 8 or pattern.shape[1] % 8:
        raise ValueError(f"pattern must cover whole 8x8 blocks from a multiple of 8, got origin ({x0}, {y0}) "
                         f"and shape {pattern.shape}")
    d = block_dct(pattern + 128.0)
    energy = d ** 2
    total = float(energy.sum())
    if total <= 0:
        return 1.0
    half = steps[None] / 2.0
    survives = (np.abs(d) >= half) | (noise >= half)
    return float(energy[survives].sum()) / total
