"""The AprilTag baseline's detector, torn down in the order the C library needs.

pupil-apriltags' ``Detector.__del__`` (1.0.4) frees each tag family (``tag36h11_destroy``) and
only then calls ``apriltag_detector_destroy``, whose ``apriltag_detector_clear_families`` calls
``quick_decode_uninit`` on every family it holds: that reads ``family->impl`` from the freed
block and writes ``NULL`` over its last 8 bytes, which in glibc's allocator are the next chunk's
``prev_size`` field. The heap is then corrupt; a later, unrelated ``malloc`` aborts the process
("mismatching next->prev_size"), when and where depends on what ran before. Detectors made by
:func:`apriltag_detector` destroy the detector first (its families still allocated), then the
families, and never run the library's ``__del__``.
"""
from __future__ import annotations

from functools import lru_cache

__all__ = ["apriltag_detector"]


@lru_cache(maxsize=None)
def _detector_class() -> type:
    # pupil-apriltags is an optional dependency (the ``bench`` extra): imported on first use.
    from pupil_apriltags import Detector

    class SafeDetector(Detector):
        """``pupil_apriltags.Detector`` whose teardown frees the detector before its families."""

        def __del__(self):
            ptr = getattr(self, "tag_detector_ptr", None)
            if ptr is None:  # construction failed, or already torn down
                return
            self.tag_detector_ptr = None
            self.libc.apriltag_detector_destroy.restype = None
            self.libc.apriltag_detector_destroy(ptr)
            for name, family in self.tag_families.items():
                destroy = getattr(self.libc, f"{name}_destroy")
                destroy.restype = None
                destroy(family)
            self.tag_families = {}

    return SafeDetector


def apriltag_detector(*, families: str = "tag36h11", nthreads: int = 1, quad_decimate: float = 1.0,
                      **options):
    """A ``pupil_apriltags.Detector`` that frees its C state safely when it is collected.

    Parameters
    ----------
    families : str, keyword-only
        Tag family, as for ``pupil_apriltags.Detector``.
    nthreads : int, keyword-only
        Worker threads of the C detector.
    quad_decimate : float, keyword-only
        Decimation before quad detection (1 = full resolution).
    **options
        Any other keyword of ``pupil_apriltags.Detector`` (``quad_sigma``, ``refine_edges``, ...).

    Returns
    -------
    pupil_apriltags.Detector
        Same ``detect`` as the library's; only its destruction differs.
    """
    return _detector_class()(families=families, nthreads=nthreads, quad_decimate=quad_decimate, **options)
